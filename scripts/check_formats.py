#!/usr/bin/env python3
"""Checks the recording formats `dsgrid simulate --format pcd,pcap,kitti,mcap` writes with the
field's own readers: the PCD clouds with pypcd4 (fields, types, point count, VIEWPOINT), the
pcap with velodyne_decoder (an independent Velodyne decoder: it parses the capture, the packets
and applies Velodyne's own calibration of the model the packets name — VLP-16, HDL-32E or
VLP-32C, with each laser's vertical and azimuth offsets), the KITTI folder with numpy and the ROS 2 bag
with Foxglove's mcap-ros2-support (MCAP records, ros2msg schemas, CDR), the last three
against the PCD clouds and poses.csv of the same run as pypcd4 and csv read them.

usage: check_formats.py SIMULATE_FOLDER
Exits non-zero, naming what differs, when a check fails.
"""
import csv
import pathlib
import sys

import numpy as np
import velodyne_decoder as vd
from mcap_ros2.reader import read_ros2_messages
from pypcd4 import PointCloud

EPOCH_S = 1_767_225_600.0  # dsgrid's capture time of scenario time 0 (pcap_export::EPOCH_S)
# The product byte of a data packet (its last) and the model velodyne_decoder calibrates for.
MODELS = {0x22: (vd.Model.VLP16, 16), 0x21: (vd.Model.HDL32E, 32), 0x28: (vd.Model.VLP32C, 32)}


def pcap_model(path):
    """The model a classic pcap's first data packet names: (velodyne_decoder model, lasers)."""
    b = pathlib.Path(path).read_bytes()
    product = b[24 + 16 + 42 + 1205]
    if product not in MODELS:
        fail(f"{path}: product id 0x{product:02x} of no known model")
    return MODELS[product]


def read_pcd(path):
    """The cloud as pypcd4 reads it, checked against what dsgrid writes."""
    pc = PointCloud.from_path(path)
    if pc.fields != ("x", "y", "z", "intensity", "ring", "time"):
        fail(f"{path}: fields {pc.fields}")
    if [np.dtype(t).name for t in pc.types] != ["float32"] * 4 + ["uint16", "float32"]:
        fail(f"{path}: types {pc.types}")
    quaternion = np.array(pc.metadata.viewpoint[3:])
    if abs(np.linalg.norm(quaternion) - 1.0) > 1e-4:
        fail(f"{path}: VIEWPOINT quaternion {quaternion} is not a unit quaternion")
    a = pc.numpy(("x", "y", "z", "intensity", "ring", "time"))
    if len(a) != pc.points:
        fail(f"{path}: {len(a)} points read, POINTS says {pc.points}")
    return {
        "x": a[:, 0], "y": a[:, 1], "z": a[:, 2], "intensity": a[:, 3],
        "ring": a[:, 4].astype(np.uint16), "time": a[:, 5],
    }


def viewpoint(path):
    """The 4 × 4 pose of a PCD's VIEWPOINT (tx ty tz qw qx qy qz) as pypcd4 reads it."""
    tx, ty, tz, qw, qx, qy, qz = PointCloud.from_path(path).metadata.viewpoint
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
        [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
        [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)],
    ]
    m[:3, 3] = [tx, ty, tz]
    return m


def fail(message):
    print(f"FAIL: {message}")
    sys.exit(1)


def main(folder):
    folder = pathlib.Path(folder)
    times = {}
    with open(folder / "poses.csv") as f:
        for row in csv.DictReader(f):
            times[int(row["frame"])] = float(row["time_s"])
    sensors = sorted({p.stem.split("_", 1)[1] for p in (folder / "pcd").glob("*.pcd")})
    if not sensors:
        fail(f"{folder}/pcd: no cloud (the checks need the PCD clouds: --format pcd,…)")
    for sensor in sensors:
        # dsgrid's clouds: every return with its absolute firing time.
        ours = []
        for k in sorted(times):
            cloud = read_pcd(folder / "pcd" / f"{k:06d}_{sensor}.pcd")
            ours.append((cloud, times[k]))
        xyz = np.concatenate([np.stack([c["x"], c["y"], c["z"]], 1) for c, _ in ours])
        ring = np.concatenate([c["ring"] for c, _ in ours]).astype(int)
        t = np.concatenate([c["time"].astype(np.float64) + t0 for c, t0 in ours])
        inten = np.concatenate([c["intensity"] for c, _ in ours])
        if not (folder / "pcap").is_dir():
            continue
        # velodyne_decoder's clouds of the capture.
        pcap = folder / "pcap" / f"{sensor}.pcap"
        model, lasers = pcap_model(pcap)
        config = vd.Config(model=model)
        decoded = list(vd.read_pcap(str(pcap), config, as_pcl_structs=True))
        if not decoded:
            fail(f"{sensor}.pcap: velodyne_decoder found no scan")
        d = np.concatenate([p for _, p in decoded])
        d_t = np.concatenate([np.full(len(p), s.device - EPOCH_S) + p["time"] for s, p in decoded])
        d_xyz = np.stack([d["x"], d["y"], d["z"]], 1).astype(np.float64)
        # Match every return by ring and firing time (lasers of one ring fire ≥ 46 µs apart).
        matched, worst, gaps = 0, 0.0, []
        for r in range(lasers):
            mine = np.flatnonzero(ring == r)
            theirs = np.flatnonzero(d["ring"] == r)
            order = theirs[np.argsort(d_t[theirs])]
            pos = np.searchsorted(d_t[order], t[mine])
            for i, p in zip(mine, pos):
                best = None
                for q in (p - 1, p):
                    if 0 <= q < len(order) and abs(d_t[order[q]] - t[i]) < 2e-6:
                        best = order[q]
                if best is None:
                    continue
                matched += 1
                gap = float(np.linalg.norm(d_xyz[best] - xyz[i]))
                gaps.append(gap)
                if abs(float(d["intensity"][best]) - round(float(inten[i]))) > 0.5:
                    fail(f"{sensor}: intensity {d['intensity'][best]} decoded for {inten[i]}")
        gaps = np.array(gaps)
        share = matched / len(xyz)
        print(
            f"{sensor} ({model.name}): {len(xyz)} returns written, {len(d)} decoded by velodyne_decoder, "
            f"{share:.4%} matched by ring and firing time; position difference median "
            f"{np.median(gaps) * 1000:.1f} mm, 99th percentile {np.quantile(gaps, 0.99) * 1000:.1f} mm, "
            f"max {gaps.max() * 1000:.1f} mm"
        )
        if share < 0.999:
            fail(f"{sensor}: only {share:.3%} of the returns decoded at their firing time")
        if len(d) > len(xyz):
            fail(f"{sensor}: {len(d)} points decoded, more than the {len(xyz)} written")
        # The 2 mm (VLP-32C: 4 mm) distance steps and 0.01° azimuth steps; both place each
        # laser at its own vertical offset.
        if np.quantile(gaps, 0.99) > 0.01 or gaps.max() > 0.03:
            fail(f"{sensor}: decoded positions differ by up to {gaps.max():.3f} m")
        # KITTI: the same points, reflectance = intensity / 255, one pose per scan.
        kitti = folder / "kitti" / sensor
        if not kitti.is_dir():
            continue
        for k, (cloud, _) in enumerate(ours):
            b = np.fromfile(kitti / "velodyne" / f"{k:06d}.bin", dtype="<f4").reshape(-1, 4)
            mine = np.stack([cloud["x"], cloud["y"], cloud["z"], cloud["intensity"] / 255.0], 1)
            if b.shape != mine.shape or np.abs(b - mine).max() > 1e-6:
                fail(f"{kitti}/velodyne/{k:06d}.bin differs from the PCD cloud")
        poses = np.loadtxt(kitti / "poses.txt").reshape(-1, 12)
        stamps = np.loadtxt(kitti / "times.txt").reshape(-1)
        if len(poses) != len(ours) or len(stamps) != len(ours):
            fail(f"{kitti}: {len(poses)} poses and {len(stamps)} times for {len(ours)} scans")
        if np.abs(poses[0] - np.array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0])).max() > 1e-6:
            fail(f"{kitti}/poses.txt: the first pose is not the identity")
        # Each pose is the sensor's true pose relative to its first scan: the PCD's
        # VIEWPOINT (the true sensor pose, as pypcd4 reads it) composed with the first's
        # inverse.
        views = [viewpoint(folder / "pcd" / f"{k:06d}_{sensor}.pcd") for k in sorted(times)]
        first_inv = np.linalg.inv(views[0])
        worst = max(np.abs((first_inv @ v)[:3, :4].reshape(-1) - p).max() for v, p in zip(views, poses))
        if worst > 1e-4:
            fail(f"{kitti}/poses.txt: differs from the PCD viewpoints relative to the first by {worst:.2e}")
        if abs(stamps[0]) > 1e-9 or np.abs(np.diff(stamps) - np.diff([times[k] for k in sorted(times)])).max() > 1e-6:
            fail(f"{kitti}/times.txt: not the frame times of poses.csv from the first")
        print(f"{sensor}: KITTI folder of {len(ours)} scans matches the PCD clouds")
    if (folder / "bag").is_dir():
        check_bag(folder, sensors, times)
    print("ok")


def check_bag(folder, sensors, times):
    """The bag's clouds are the PCD clouds; its /tf is poses.csv; /tf_static has the mounts."""
    bag = folder / "bag" / "simulation.mcap"
    truth = {}
    with open(folder / "poses.csv") as f:
        for row in csv.DictReader(f):
            truth[int(row["frame"])] = [float(row[f"true_{a}_m"]) for a in "xyz"]
    clouds = {s: [] for s in sensors}
    tfs, statics, markers = [], [], []
    for m in read_ros2_messages(str(bag)):
        topic = m.channel.topic
        if topic == "/tf":
            tfs.append(m.ros_msg)
        elif topic == "/tf_static":
            statics.append(m.ros_msg)
        elif topic == "/movers":
            markers.append((m.log_time_ns, m.ros_msg))
        elif topic.endswith("/points"):
            clouds[topic[1:-len("/points")]].append(m.ros_msg)
    dtype = np.dtype({"names": ["x", "y", "z", "intensity", "ring", "time"],
                      "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<f4"],
                      "offsets": [0, 4, 8, 12, 16, 18], "itemsize": 22})
    for s in sensors:
        if len(clouds[s]) != len(times):
            fail(f"{bag}: {len(clouds[s])} clouds of {s} for {len(times)} frames")
        for k, msg in enumerate(clouds[s]):
            got = np.frombuffer(bytes(msg.data), dtype=dtype)
            want = read_pcd(folder / "pcd" / f"{k:06d}_{s}.pcd")
            if msg.header.frame_id != s or msg.point_step != 22 or len(got) != len(want["x"]):
                fail(f"{bag}: cloud {k} of {s}: frame {msg.header.frame_id}, {len(got)} points")
            for field in dtype.names:
                if not np.array_equal(got[field], want[field]):
                    fail(f"{bag}: cloud {k} of {s}: field {field} differs from the PCD")
    if len(tfs) != len(times):
        fail(f"{bag}: {len(tfs)} /tf messages for {len(times)} frames")
    for k, msg in enumerate(tfs):
        t = next(t for t in msg.transforms if t.child_frame_id == "base_link")
        p = t.transform.translation
        if t.header.frame_id != "map" or np.abs(np.array([p.x, p.y, p.z]) - truth[k]).max() > 1e-5:
            fail(f"{bag}: /tf {k} is not poses.csv's true pose")
    mounted = sorted(t.child_frame_id for m in statics for t in m.transforms)
    if mounted != sensors:
        fail(f"{bag}: /tf_static mounts {mounted}, expected {sensors}")
    # Movers: per frame one closed footprint per mover of movers.csv, named.
    movers = {}
    with open(folder / "movers.csv") as f:
        for row in csv.DictReader(f):
            movers.setdefault(int(row["frame"]), []).append((row["name"], float(row["x_m"]), float(row["y_m"])))
    if len(markers) != len(movers):
        fail(f"{bag}: {len(markers)} /movers messages for {len(movers)} frames with movers")
    for k, (_, msg) in enumerate(markers):
        names = [m.text for m in msg.markers]
        if names != [n for n, _, _ in movers[k]]:
            fail(f"{bag}: /movers {k} names {names}")
        for m, (_, x, y) in zip(msg.markers, movers[k]):
            cx = np.mean([p.x for p in m.points[:-1]])
            cy = np.mean([p.y for p in m.points[:-1]])
            # The footprints are symmetric about the mover's pose (a box's corners, a
            # cylinder's polygon): their vertices' mean is the pose to float32 rounding.
            if m.points[0] != m.points[-1] or np.hypot(cx - x, cy - y) > 1e-3:
                fail(f"{bag}: /movers {k}: {m.text}'s footprint is centred "
                     f"{np.hypot(cx - x, cy - y):.4f} m from its pose in movers.csv")
    print(f"bag: {len(times)} frames of {len(sensors)} clouds, /tf, /tf_static and "
          f"{len(markers)} /movers messages match the run")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: check_formats.py SIMULATE_FOLDER")
    main(sys.argv[1])
