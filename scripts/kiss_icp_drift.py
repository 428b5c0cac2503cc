#!/usr/bin/env python3
"""Runs KISS-ICP (Vizzo et al. 2023; `pip install kiss-icp`, default settings) on the clouds of
one sensor of a `dsgrid simulate` folder and compares its trajectory with the sensor's true
one (the clouds' VIEWPOINT). Prints one CSV line:
folder,sensor,frames,true_path_m,estimated_path_m,ratio,final_position_error_m,end_displacement_ratio
(the last is |estimated end − start| / |true end − start|: 1 when the client tracks the drive)
With DROP_BELOW_Z_M, returns below that world height are left out (the ground ablation).

The clouds are read by this script's own PCD parser (binary, the fields dsgrid writes);
timestamps are the `time` field, normalised per scan as KISS-ICP's datasets do.
"""
import pathlib
import sys

import numpy as np
from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP


def read_pcd(path):
    raw = path.read_bytes()
    end = raw.index(b"DATA binary\n") + len(b"DATA binary\n")
    header = raw[:end].decode()
    fields, sizes, types, viewpoint = None, None, None, None
    for line in header.splitlines():
        key, *rest = line.split()
        if key == "FIELDS":
            fields = rest
        elif key == "SIZE":
            sizes = [int(s) for s in rest]
        elif key == "TYPE":
            types = rest
        elif key == "VIEWPOINT":
            viewpoint = [float(v) for v in rest]
    kinds = {("F", 4): "<f4", ("U", 2): "<u2", ("U", 4): "<u4", ("F", 8): "<f8"}
    dtype = np.dtype([(f, kinds[(t, s)]) for f, s, t in zip(fields, sizes, types)])
    data = np.frombuffer(raw[end:], dtype=dtype)
    return data, viewpoint


def rotation(qw, qx, qy, qz):
    return np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )


def main(folder, sensor, drop_ground_below=None):
    files = sorted(pathlib.Path(folder, "pcd").glob(f"*_{sensor}.pcd"))
    if not files:
        sys.exit(f"{folder}/pcd: no clouds of sensor {sensor!r}")
    config = KISSConfig()
    config.mapping.voxel_size = config.data.max_range / 100.0  # KISS-ICP's own default rule
    odometry = KissICP(config)
    truth, estimate = [], []
    first = None
    for f in files:
        data, vp = read_pcd(f)
        points = np.stack([data["x"], data["y"], data["z"]], axis=1).astype(np.float64)
        t = data["time"].astype(np.float64)
        if drop_ground_below is not None:
            # The ablation of the issue: the same client without the ground returns.
            world_z = points @ rotation(*vp[3:7])[2] + vp[2]
            keep = world_z >= drop_ground_below
            points, t = points[keep], t[keep]
        span = t.max() - t.min() if len(t) else 0.0
        stamps = (t - t.min()) / span if span > 0 else np.zeros_like(t)
        odometry.register_frame(points, stamps)
        pose = np.eye(4)
        pose[:3, :3] = rotation(*vp[3:7])
        pose[:3, 3] = vp[:3]
        if first is None:
            first = pose
        # True pose relative to the first scan's sensor frame: what odometry estimates.
        truth.append((np.linalg.inv(first) @ pose)[:3, 3])
        estimate.append(odometry.last_pose[:3, 3].copy())
    truth, estimate = np.array(truth), np.array(estimate)
    length = lambda p: float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
    true_len, est_len = length(truth), length(estimate)
    error = float(np.linalg.norm(truth[-1] - estimate[-1]))
    reach = float(np.linalg.norm(estimate[-1] - estimate[0]) / max(np.linalg.norm(truth[-1] - truth[0]), 1e-9))
    print(
        f"{folder},{sensor},{len(files)},{true_len:.2f},{est_len:.2f},"
        f"{est_len / max(true_len, 1e-9):.3f},{error:.2f},{reach:.3f}"
    )


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit("usage: kiss_icp_drift.py SIMULATE_FOLDER SENSOR [DROP_BELOW_Z_M]")
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]) if len(sys.argv) == 4 else None)
