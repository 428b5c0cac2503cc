#!/usr/bin/env python3
"""Checks dsgrid's OctoMap baseline against OctoMap itself (octomap-python, the binding of
the C++ library) on the same simulated scans.

    check_octomap.py SIM_DIR RUN_DIR NAME [MIN_AGREEMENT]

SIM_DIR is `dsgrid simulate SCENARIO --format pcd` (clouds in the sensor frame, the true
sensor pose in VIEWPOINT), RUN_DIR `dsgrid run SCENARIO --poses truth` (so the run placed
the scans with the same poses). Every scan goes into one OcTree with `insertPointCloud`
from its sensor's origin, frame by frame in the scenario's sensor order, with the run's
log-odds parameters. The tree's voxels lying wholly inside the run's obstacle band are
projected to 2-D as octomap_server does (a column is occupied when one of its voxels is,
free when one was observed and none is occupied) and compared cell by cell with the run's
`maps/octomap_occupancy.npy` (> 50 occupied, 0..50 free, -1 unknown). Prints the agreement
on the cells both observed, the agreement on the cells either calls occupied (almost all
observed cells are free, so the pooled agreement alone would pass with most occupied cells
wrong), and the cells only one observed; fails when either agreement is below
MIN_AGREEMENT (default 0.99), when fewer than 100 cells are occupied for either, or when
more than 1 % of the cells are observed by one only.
"""
import glob
import math
import os
import re
import sys

import numpy as np
import octomap
from pypcd4 import PointCloud


def fail(message):
    print(f"FAIL: {message}")
    sys.exit(1)


def number(text, key, file):
    m = re.search(rf"\b{key}:\s*([-0-9.eE+]+)", text)
    if not m:
        fail(f"{file}: no `{key}`")
    return float(m.group(1))


def rotation(qw, qx, qy, qz):
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
        [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
        [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)],
    ])


def main(sim_dir, run_dir, name, min_agreement):
    maps = os.path.join(run_dir, name, "maps")
    ours = np.load(os.path.join(maps, "octomap_occupancy.npy"))
    yaml = open(os.path.join(maps, "octomap.yaml")).read()
    res = number(yaml, "resolution", "octomap.yaml")
    origin = [float(v) for v in re.search(r"origin: \[([^\]]*)\]", yaml).group(1).split(",")]
    height, width = ours.shape
    config_path = os.path.join(run_dir, name, "config.ron")
    config = open(config_path).read()
    ground_z = number(config, "ground_z", config_path)
    lo = ground_z + number(config, "ground_max", config_path)
    hi = ground_z + number(config, "obstacle_max", config_path)
    log_odds = config[config.index("log_odds:"):]
    p = {k: number(log_odds, k, config_path) for k in ("p_hit", "p_miss", "p_min", "p_max")}
    if abs(origin[0] / res - round(origin[0] / res)) > 1e-6 or abs(origin[1] / res - round(origin[1] / res)) > 1e-6:
        fail(f"octomap.yaml: origin {origin[:2]} is not on OctoMap's voxel lattice ({res} m)")

    tree = octomap.OcTree(res)
    tree.setProbHit(p["p_hit"])
    tree.setProbMiss(p["p_miss"])
    tree.setClampingThresMin(p["p_min"])
    tree.setClampingThresMax(p["p_max"])
    # The scenario's sensor order: the order their names first appear in scenario.ron's
    # sensor list.
    scenario = open(os.path.join(sim_dir, "scenario.ron")).read()
    sensors_text = scenario[scenario.index("sensors:"):]
    files = sorted(glob.glob(os.path.join(sim_dir, "pcd", "*.pcd")))
    if not files:
        fail(f"{sim_dir}/pcd: no clouds")
    frames = {}
    for f in files:
        frame, sensor = os.path.basename(f)[:-4].split("_", 1)
        frames.setdefault(int(frame), {})[sensor] = f
    order = lambda s: sensors_text.index(f'"{s}"')
    scans = 0
    for k in sorted(frames):
        for sensor in sorted(frames[k], key=order):
            pc = PointCloud.from_path(frames[k][sensor])
            xyz = pc.numpy(("x", "y", "z")).astype(np.float64)
            tx, ty, tz, qw, qx, qy, qz = pc.metadata.viewpoint
            world = xyz @ rotation(qw, qx, qy, qz).T + np.array([tx, ty, tz])
            world = world.astype(np.float32).astype(np.float64)
            tree.insertPointCloud(world, np.array([tx, ty, tz], dtype=np.float64))
            scans += 1

    # Project the voxels wholly inside [lo, hi] (a pruned leaf covers several voxels).
    k0 = math.ceil((lo - 1e-9 * res) / res)
    k1 = math.floor((hi + 1e-9 * res) / res)
    occupied = np.zeros((height, width), bool)
    observed = np.zeros((height, width), bool)
    bbx_min = np.array([origin[0], origin[1], k0 * res + 0.25 * res])
    bbx_max = np.array([origin[0] + width * res, origin[1] + height * res, k1 * res - 0.25 * res])
    leaves = 0
    for leaf in tree.begin_leafs_bbx(bbx_min, bbx_max):
        leaves += 1
        c = leaf.getCoordinate()
        size = leaf.getSize()
        n = max(1, int(round(size / res)))
        occ = tree.isNodeOccupied(leaf)
        x0 = int(math.floor((c[0] - size / 2 - origin[0]) / res + 0.5))
        y0 = int(math.floor((c[1] - size / 2 - origin[1]) / res + 0.5))
        z0 = int(math.floor((c[2] - size / 2) / res + 0.5))
        zs = [z for z in range(z0, z0 + n) if k0 <= z < k1]
        if not zs:
            continue
        xa, xb = max(x0, 0), min(x0 + n, width)
        ya, yb = max(y0, 0), min(y0 + n, height)
        if xa >= xb or ya >= yb:
            continue
        observed[ya:yb, xa:xb] = True
        if occ:
            occupied[ya:yb, xa:xb] = True
    theirs = np.where(occupied, 1, np.where(observed, 0, -1))
    mine = np.where(ours > 50, 1, np.where(ours >= 0, 0, -1))
    both = (theirs >= 0) & (mine >= 0)
    agree = int((both & (theirs == mine)).sum())
    n_both = int(both.sum())
    only_ours = int(((mine >= 0) & (theirs < 0)).sum())
    only_theirs = int(((theirs >= 0) & (mine < 0)).sum())
    occ_occ = int((both & (theirs == 1) & (mine == 1)).sum())
    occ_free = int((both & (theirs == 1) & (mine == 0)).sum())
    free_occ = int((both & (theirs == 0) & (mine == 1)).sum())
    agreement = agree / max(n_both, 1)
    either_occ = occ_occ + occ_free + free_occ
    occ_agreement = occ_occ / max(either_occ, 1)
    print(f"OctoMap {octomap.__name__} on {scans} scans ({leaves} leaves in the band): "
          f"{n_both} cells observed by both, agreement {agreement:.5f} "
          f"({occ_occ} both occupied; OctoMap occupied, dsgrid free {occ_free}; "
          f"OctoMap free, dsgrid occupied {free_occ}; agreement on the {either_occ} cells either "
          f"calls occupied {occ_agreement:.5f}); observed by dsgrid only {only_ours}, "
          f"by OctoMap only {only_theirs}")
    if n_both < 1000:
        fail(f"only {n_both} cells observed by both")
    if agreement < min_agreement:
        fail(f"agreement {agreement:.5f} below {min_agreement}")
    if min(occ_occ + occ_free, occ_occ + free_occ) < 100:
        fail(f"{occ_occ + occ_free} cells occupied for OctoMap, {occ_occ + free_occ} for dsgrid: "
             f"too few to check the occupied cells")
    if occ_agreement < min_agreement:
        fail(f"agreement on the {either_occ} cells either calls occupied {occ_agreement:.5f} "
             f"below {min_agreement} ({occ_free} occupied for OctoMap only, {free_occ} for dsgrid only)")
    if (only_ours + only_theirs) > 0.01 * n_both:
        fail(f"{only_ours} + {only_theirs} cells observed by one only (> 1 % of {n_both})")
    print("OK: dsgrid's OctoMap baseline agrees with OctoMap")


if __name__ == "__main__":
    if len(sys.argv) not in (4, 5):
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]) if len(sys.argv) == 5 else 0.99)
