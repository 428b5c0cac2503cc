#!/usr/bin/env python3
"""Checks the ROS 2 bag of `dsgrid run SCENARIO --bag` with Foxglove's mcap-ros2-support
(it decodes every message from the `ros2msg` schema text in the bag, not from dsgrid's code)
against the run's own CSVs:

- /map/<algorithm> (nav_msgs/OccupancyGrid): one per second and at the last frame; size and
  resolution those of the run's grid; per map the unknown (-1) and occupied (> 50) cells are
  those the run's confusion.csv counts for that algorithm at that frame;
- /cells and /tracking/cells (PointCloud2): cell centres on the map's lattice, masses in
  [0, 1] with m(O) + m(F) <= 1; the tracker's dynamic cells are the arrows of the same frame;
- /tracking/velocities and /tracking/clusters (MarkerArray): one per frame, arrows of two
  points, closed footprints, a velocity arrow per footprint;
- the maps users take away (SCENARIO/maps/): per algorithm ALG_occupancy.npy (numpy) is the
  last /map/ALG message's data; ALG.pgm + ALG.yaml the map_server pair of the same size and
  resolution whose every pixel, read as map_server reads it (trinary mode, the YAML's
  negate and thresholds, the image's top row the map's last), gives the cell's state in the
  array (occupied > 50, free 0..50, unknown -1); the DS grids' ALG_masses.npy hold m(O),
  m(F) in [0, 1] whose committed occupancy 100 m(O)/(m(O) + m(F)) is the exported value (to
  rounding).

usage: check_run_bag.py RUN_FOLDER SCENARIO_NAME [--tracking]
With --tracking (a scenario with movers) the tracking topics must be in the bag; without it
they must not be. Exits non-zero, naming what differs, when a check fails.
"""
import collections
import csv
import pathlib
import sys

import numpy as np
from mcap_ros2.reader import read_ros2_messages

EPOCH_S = 1_767_225_600.0  # dsgrid's time of scenario time 0 (pcap_export::EPOCH_S)


def fail(message):
    print(f"FAIL: {message}")
    sys.exit(1)


def cloud(msg, names):
    if [f.name for f in msg.fields] != names or any(f.datatype != 7 for f in msg.fields):
        fail(f"cloud fields {[f.name for f in msg.fields]}, expected float32 {names}")
    a = np.frombuffer(bytes(msg.data), dtype="<f4").reshape(-1, len(names))
    if len(a) != msg.width * msg.height:
        fail(f"cloud of {len(a)} points, width × height {msg.width * msg.height}")
    return a


def main(folder, name, tracking):
    folder = pathlib.Path(folder)
    bag = folder / "bag" / "run.mcap"
    frames = {}  # time -> frame
    counts = collections.defaultdict(dict)  # (frame, algorithm) -> (occupied, unknown)
    with open(folder / name / "confusion.csv") as f:
        for row in csv.DictReader(f):
            if row["truth"] != "thesis":
                continue
            k = int(row["frame"])
            frames[round(float(row["time_s"]), 3)] = k
            occ = sum(int(row[f"truth_{t}_algo_occ_cells"]) for t in ("occ", "emp", "unk"))
            unk = sum(int(row[f"truth_{t}_algo_unk_cells"]) for t in ("occ", "emp", "unk"))
            counts[k][row["algorithm"]] = (occ, unk)
    n = len(frames)
    by_topic = collections.defaultdict(list)
    for m in read_ros2_messages(str(bag)):
        t = round(m.log_time_ns * 1e-9 - EPOCH_S, 3)
        by_topic[m.channel.topic].append((t, m.ros_msg))
    algorithms = sorted(next(iter(counts.values())))
    maps = [f"/map/{a}" for a in algorithms]
    missing = [t for t in maps + ["/cells", "/tf"] if t not in by_topic]
    if missing:
        fail(f"{bag}: no {missing}; topics {sorted(by_topic)}")
    grid = None
    for a in algorithms:
        stamps = []
        for t, msg in by_topic[f"/map/{a}"]:
            k = frames.get(t)
            if k is None:
                fail(f"{bag}: /map/{a} at {t} s is not a frame of the run")
            stamps.append(k)
            info = msg.info
            shape = (info.width, info.height, round(info.resolution, 6),
                     round(info.origin.position.x, 4), round(info.origin.position.y, 4))
            grid = grid or shape
            if shape != grid or len(msg.data) != info.width * info.height:
                fail(f"{bag}: /map/{a} frame {k}: grid {shape}, {len(msg.data)} values; expected {grid}")
            v = np.array(msg.data, dtype=np.int8)
            if v.min() < -1 or v.max() > 100:
                fail(f"{bag}: /map/{a} frame {k}: values outside -1..100")
            occ, unk = counts[k][a]
            lo = int((v > 50).sum())
            if lo != occ or int((v == -1).sum()) != unk:
                fail(f"{bag}: /map/{a} frame {k}: {lo} occupied and {(v == -1).sum()} unknown "
                     f"cells; confusion.csv counts {occ} and {unk}")
        if stamps[-1] != n - 1 or stamps[0] != 0 or len(stamps) < min(n, 2):
            fail(f"{bag}: /map/{a} at frames {stamps} (expected 0, one per second, {n - 1})")
    width, height, res, x0, y0 = grid

    def on_lattice(a):
        i = (a[:, 0] - x0) / res - 0.5
        j = (a[:, 1] - y0) / res - 0.5
        inside = (i > -0.51) & (i < width) & (j > -0.51) & (j < height)
        return inside.all() and np.abs(i - np.round(i)).max() < 1e-2 and np.abs(j - np.round(j)).max() < 1e-2

    for t, msg in by_topic["/cells"]:
        a = cloud(msg, ["x", "y", "z", "m_occupied", "m_free"])
        if not on_lattice(a) or a[:, 3:].min() < 0 or (a[:, 3] + a[:, 4]).max() > 1 + 1e-5:
            fail(f"{bag}: /cells at {t} s: off the lattice or masses outside [0, 1]")
    tracking_topics = ["/tracking/velocities", "/tracking/clusters", "/tracking/cells"]
    present = [t for t in tracking_topics if t in by_topic]
    if tracking and len(present) != len(tracking_topics):
        fail(f"{bag}: a run with movers, but the tracking topics {sorted(set(tracking_topics) - set(present))} are missing")
    if not tracking and present:
        fail(f"{bag}: a run without movers, but tracking topics {present} are in the bag")
    arrows = {t: msg for t, msg in by_topic.get("/tracking/velocities", [])}
    if tracking:
        clusters = by_topic["/tracking/clusters"]
        if len(arrows) != n or len(clusters) != n:
            fail(f"{bag}: {len(arrows)} /tracking/velocities and {len(clusters)} /tracking/clusters for {n} frames")
        for t, msg in arrows.items():
            if any(m.type != 0 or len(m.points) != 2 for m in msg.markers):
                fail(f"{bag}: /tracking/velocities at {t} s: a marker that is not a two-point arrow")
        for t, msg in clusters:
            rings = [m for m in msg.markers if m.ns == "footprints"]
            heads = [m for m in msg.markers if m.ns == "velocities"]
            if len(rings) != len(heads) or any(r.type != 4 or r.points[0] != r.points[-1] for r in rings):
                fail(f"{bag}: /tracking/clusters at {t} s: footprints and velocities do not pair")
        for t, msg in by_topic["/tracking/cells"]:
            a = cloud(msg, ["x", "y", "z", "m_occupied", "m_free", "vx", "vy", "dynamic_mass"])
            if (a[:, 7] > 0).sum() != len(arrows[t].markers):
                fail(f"{bag}: /tracking/cells at {t} s: {(a[:, 7] > 0).sum()} dynamic cells, "
                     f"{len(arrows[t].markers)} arrows")
        print(f"tracking: {n} frames of arrows and clusters, {len(by_topic['/tracking/cells'])} cell layers")
    check_map_files(folder / name / "maps", algorithms, by_topic, grid)
    print(f"run bag: {len(by_topic[maps[0]])} maps of {len(algorithms)} algorithms match confusion.csv; "
          f"{len(by_topic['/cells'])} cell layers on the lattice")
    print("ok")


def check_map_files(maps, algorithms, by_topic, grid):
    width, height, res, x0, y0 = grid
    for a in algorithms:
        occupancy = np.load(maps / f"{a}_occupancy.npy")
        last = np.array(by_topic[f"/map/{a}"][-1][1].data, dtype=np.int8).reshape(height, width)
        if occupancy.dtype != np.int8 or occupancy.shape != (height, width) or not np.array_equal(occupancy, last):
            fail(f"{maps}/{a}_occupancy.npy: {occupancy.dtype} {occupancy.shape} is not the last /map/{a}")
        fields = dict(line.split(": ", 1) for line in (maps / f"{a}.yaml").read_text().splitlines())
        origin = [float(v) for v in fields["origin"].strip("[]").split(",")]
        if (fields["image"] != f"{a}.pgm" or abs(float(fields["resolution"]) - res) > 1e-9
                or abs(origin[0] - x0) > 1e-3 or abs(origin[1] - y0) > 1e-3):
            fail(f"{maps}/{a}.yaml: {fields}, expected {a}.pgm at {res} m from ({x0}, {y0})")
        pgm = (maps / f"{a}.pgm").read_bytes()
        header = f"P5\n{width} {height}\n255\n".encode()
        if not pgm.startswith(header) or len(pgm) != len(header) + width * height:
            fail(f"{maps}/{a}.pgm: not a {width} × {height} map_server image")
        # map_server's trinary reading: p = (255 - pixel) / 255 (1 - that with negate),
        # occupied above occupied_thresh, free below free_thresh, unknown between.
        if fields.get("mode", "trinary").strip() != "trinary":
            fail(f"{maps}/{a}.yaml: mode {fields['mode']}, expected trinary")
        pixels = np.frombuffer(pgm[len(header):], dtype=np.uint8).reshape(height, width)[::-1]
        p = (255.0 - pixels) / 255.0
        if int(fields.get("negate", "0")) != 0:
            p = 1.0 - p
        read = np.where(p > float(fields["occupied_thresh"]), 1,
                        np.where(p < float(fields["free_thresh"]), 0, -1))
        state = np.where(occupancy > 50, 1, np.where(occupancy >= 0, 0, -1))
        wrong = int((read != state).sum())
        if wrong:
            iy, ix = np.argwhere(read != state)[0]
            fail(f"{maps}/{a}.pgm: {wrong} pixels read by map_server differ from {a}_occupancy.npy "
                 f"(first at cell ({ix}, {iy}): pixel {pixels[iy, ix]}, value {occupancy[iy, ix]})")
        counts = {s: int((state == v).sum()) for s, v in (("occupied", 1), ("free", 0), ("unknown", -1))}
        if counts["occupied"] == 0 or counts["free"] == 0:
            fail(f"{maps}/{a}.pgm: {counts}: a map with no occupied or no free cell checks nothing")
        if a.startswith("ds_"):
            m = np.load(maps / f"{a}_masses.npy")
            if m.dtype != np.float32 or m.shape != (height, width, 2) or m.min() < 0 or (m.sum(axis=2) > 1 + 1e-5).any():
                fail(f"{maps}/{a}_masses.npy: {m.dtype} {m.shape}, masses outside [0, 1]")
            known = occupancy >= 0
            committed = m[..., 0] + m[..., 1]
            value = np.round(100 * m[..., 0][known] / committed[known])
            if np.abs(value - occupancy[known]).max() > 1:
                fail(f"{maps}/{a}_masses.npy: masses do not give the exported occupancy")
    print(f"maps: {len(algorithms)} algorithms as npy, pgm + yaml (every pixel as map_server reads it); "
          f"the DS masses match their export")


if __name__ == "__main__":
    args = sys.argv[1:]
    tracking = "--tracking" in args
    args = [a for a in args if a != "--tracking"]
    if len(args) != 2:
        sys.exit("usage: check_run_bag.py RUN_FOLDER SCENARIO_NAME [--tracking]")
    main(args[0], args[1], tracking)
