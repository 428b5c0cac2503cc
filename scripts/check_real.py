"""dsgrid's decode of real Velodyne captures against velodyne_decoder's.

Usage: check_real.py REAL_DIR RUNS_DIR [REFERENCE.csv]

REAL_DIR holds the captures (../shared/real: pcaps, and ROS 2 bags of the drivers'
`velodyne_msgs/msg/VelodyneScan` packets); RUNS_DIR/<capture>/bag/run.mcap is the bag
of `dsgrid run <capture>.ron --bag`, whose `/lidar/points` clouds are dsgrid's decode of
the capture, one per revolution, the points in the sensor frame with their ring and their
firing time after the cloud's stamp. velodyne_decoder (an independent C++ decoder, with
each model's calibration and the lasers' vertical offsets) decodes the same capture; every
return is matched by ring and firing time (within 2 µs) and the positions compared. Fails
unless all returns are matched both ways (99.9 %) and the positions agree within 1 cm at
the 99th percentile. With REFERENCE.csv it also writes, per capture, the returns each
decoder gives and the position differences — what `dsgrid reproduce --only real_data`
reports when DSGRID_DECODE_REFERENCE names that file.
"""

import pathlib
import re
import sys
import tempfile

import numpy as np
import velodyne_decoder as vd
from mcap_ros2.reader import read_ros2_messages

# Capture → velodyne_decoder's model. VeloView's 2014 capture carries the HDL-32E's
# product id on VLP-16 data, which velodyne_decoder refuses even when told the model
# ("Expected model ID <34> in packet, got <33>"): it reads a copy whose data packets say
# 0x22, nothing else changed. dsgrid reads the file as it is.
# The run `<name>_pcapng` read the capture rewritten as pcapng by dpkt (to_pcapng.py).
CAPTURES = {
    "veloview_vlp16_test_90deg_50frames": vd.Model.VLP16,
    "mrpt_sample_velodyne_vlp16_gps": vd.Model.VLP16,
    "mrpt_sample_velodyne_vlp16_gps_pcapng": vd.Model.VLP16,
    "rust_lidar_utils_vlp16_example": vd.Model.VLP16,
    "rust_lidar_utils_hdl32e_driving": vd.Model.HDL32E,
}
# Bags of VelodyneScan packets → (model, topic): each message's packets decoded by
# velodyne_decoder's ScanDecoder; the dual-return VLP-16 run maps `returns: Both`.
BAGS = {
    "nebula_vlp16_dual": (vd.Model.VLP16, "/velodyne_packets"),
    "nebula_vlp32c": (vd.Model.VLP32C, "/sensing/lidar/front/velodyne_packets"),
}
# What the bag's clouds hold per point (sim::mcap_export: VelodynePoint, 22 bytes).
POINT = np.dtype({"names": ["x", "y", "z", "intensity", "ring", "time"],
                  "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<f4"],
                  "offsets": [0, 4, 8, 12, 16, 18], "itemsize": 22})


# Returns at least this far are reported apart (outdoors, where an azimuth's rounding shows).
FAR_M = 50.0


def rounded(p):
    """A point with its azimuth rounded to 0.01°, as velodyne_decoder rounds each firing's
    (its frame's azimuth differs from the sensor's by a multiple of 90°, so rounding either
    is rounding both)."""
    x, y = float(p[0]), float(p[1])
    theta = np.degrees(np.arctan2(y, x))
    d = np.radians(np.round(theta * 100.0) / 100.0 - theta)
    c, s = np.cos(d), np.sin(d)
    return np.array([c * x - s * y, s * x + c * y, float(p[2])])


def fail(message):
    print(f"FAIL: {message}")
    sys.exit(1)


def clock_shift(report):
    """µs dsgrid added to the sensor's clock to time the scans on the capture's (its
    report says so where the sensor's clock runs free), else 0."""
    m = re.search(r"scans timed on the capture's clock \(shifted (-?\d+) µs\)", report.read_text())
    return int(m.group(1)) if m else 0


def ours(bag):
    xyz, ring, t = [], [], []
    for m in read_ros2_messages(str(bag)):
        if m.channel.topic != "/lidar/points":
            continue
        msg = m.ros_msg
        p = np.frombuffer(bytes(msg.data), dtype=POINT)
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        xyz.append(np.stack([p["x"], p["y"], p["z"]], 1).astype(np.float64))
        ring.append(p["ring"].astype(np.int64))
        t.append(stamp + p["time"].astype(np.float64))
    if not xyz:
        fail(f"{bag}: no /lidar/points clouds")
    return np.concatenate(xyz), np.concatenate(ring), np.concatenate(t)


def with_product(pcap, product, out):
    """A copy of a classic little-endian pcap whose data packets carry `product`."""
    b = bytearray(pcap.read_bytes())
    if b[:4] != bytes([0xD4, 0xC3, 0xB2, 0xA1]):
        fail(f"{pcap}: expected a little-endian classic pcap")
    at = 24
    while at + 16 <= len(b):
        n = int.from_bytes(b[at + 8:at + 12], "little")
        frame = at + 16
        if n == 42 + 1206 and int.from_bytes(b[frame + 36:frame + 38], "big") == 2368:
            b[frame + 42 + 1205] = product
        at = frame + n
    out.write_bytes(bytes(b))
    return out


def theirs(pcap, model):
    if pcap.stem.startswith("veloview_"):
        pcap = with_product(pcap, 0x22, pathlib.Path(tempfile.mkdtemp()) / pcap.name)
    config = vd.Config(model=model)
    config.min_range = 0.0
    config.max_range = 1000.0
    scans = list(vd.read_pcap(str(pcap), config, as_pcl_structs=True))
    if not scans:
        fail(f"{pcap}: velodyne_decoder found no scan")
    d = np.concatenate([p for _, p in scans])
    t = np.concatenate([np.full(len(p), s.device) + p["time"] for s, p in scans])
    xyz = np.stack([d["x"], d["y"], d["z"]], 1).astype(np.float64)
    return xyz, d["ring"].astype(np.int64), t, []


def theirs_bag(bag, model, topic):
    """velodyne_decoder's decode of every VelodyneScan message of `topic`."""
    config = vd.Config(model=model)
    config.min_range = 0.0
    config.max_range = 1000.0
    decoder = vd.ScanDecoder(config)
    xyz, ring, t, spliced = [], [], [], []
    for m in read_ros2_messages(str(bag)):
        if m.channel.topic != topic:
            continue
        packets = vd.PacketVector()
        for p in m.ros_msg.packets:
            stamp = p.stamp.sec + p.stamp.nanosec * 1e-9
            data = bytes(p.data)
            packets.append(vd.VelodynePacket(stamp, data))
            # A packet whose block azimuths jump (nebula's VLP-32C bag ends each message's
            # field of view inside a packet): velodyne_decoder turns all of its blocks at
            # the packet's mean rate, dsgrid each block at its own (the jump left out).
            az = np.array([int.from_bytes(data[b * 100 + 2:b * 100 + 4], "little") for b in range(12)])
            if np.any(np.mod(np.diff(az), 36000) > 200):
                toh = int.from_bytes(data[1200:1204], "little") * 1e-6
                spliced.append(stamp - stamp % 3600 + toh)
        stamp, d = decoder.decode(packets, as_pcl_structs=True)
        xyz.append(np.stack([d["x"], d["y"], d["z"]], 1).astype(np.float64))
        ring.append(d["ring"].astype(np.int64))
        t.append(stamp.device + d["time"].astype(np.float64))
    if not xyz:
        fail(f"{bag}: no {topic} messages")
    return np.concatenate(xyz), np.concatenate(ring), np.concatenate(t), spliced


def main(real, runs, reference=None):
    real, runs = pathlib.Path(real), pathlib.Path(runs)
    rows = ["capture,dsgrid_returns,velodyne_decoder_returns,matched_share,median_mm,p99_mm,max_mm"]
    inputs = [(n, lambda n=n, m=m: theirs(real / f"{n.removesuffix('_pcapng')}.pcap", m))
              for n, m in CAPTURES.items()]
    inputs += [(n, lambda n=n, m=m, tp=tp: theirs_bag(real / f"{n}.mcap", m, tp))
               for n, (m, tp) in BAGS.items()]
    for name, decode in inputs:
        xyz, ring, t = ours(runs / name / "bag" / "run.mcap")
        # On the sensor's own clock, as velodyne_decoder's device times are.
        shift = clock_shift(runs / name / "report.md")
        t = t - shift * 1e-6
        d_xyz, d_ring, d_t, spliced = decode()
        # Returns of spliced packets are matched but their positions not compared.
        compared = np.ones(len(t), bool)
        for start in spliced:
            compared &= ~((t >= start - 1e-6) & (t < start + 0.0007))
        matched, gaps, far, far_rounded = 0, [], [], []
        for r in np.unique(np.concatenate([ring, d_ring])):
            mine = np.flatnonzero(ring == r)
            other = np.flatnonzero(d_ring == r)
            order = other[np.argsort(d_t[other])]
            pos = np.searchsorted(d_t[order], t[mine])
            for i, p in zip(mine, pos):
                # Of the returns fired within 2 µs (a dual-return firing has two), the nearest.
                near = [order[q] for q in range(p - 2, p + 2)
                        if 0 <= q < len(order) and abs(d_t[order[q]] - t[i]) < 2e-6]
                if near:
                    matched += 1
                    if compared[i]:
                        q = min(near, key=lambda q: float(np.linalg.norm(d_xyz[q] - xyz[i])))
                        gaps.append(float(np.linalg.norm(d_xyz[q] - xyz[i])))
                        if np.linalg.norm(xyz[i]) >= FAR_M:
                            far.append(gaps[-1])
                            far_rounded.append(float(np.linalg.norm(d_xyz[q] - rounded(xyz[i]))))
        gaps = np.array(gaps) if gaps else np.array([np.inf])
        share = matched / max(len(xyz), len(d_xyz))
        print(
            (f"{name} (sensor clock {-shift * 1e-6:+.3f} s from the capture's): " if shift else f"{name}: ")
            + f"dsgrid {len(xyz)} returns, velodyne_decoder {len(d_xyz)}; "
            f"{share:.4%} matched by ring and firing time; position difference median "
            f"{np.median(gaps) * 1000:.2f} mm, p99 {np.quantile(gaps, 0.99) * 1000:.2f} mm, "
            f"max {gaps.max() * 1000:.2f} mm"
            + (f" ({len(spliced)} spliced packets, {np.sum(~compared)} returns, not compared)" if spliced else "")
        )
        if far:
            # Far returns: the difference is velodyne_decoder's rounding of each firing's
            # azimuth to 0.01° (its sin/cos tables), up to 0.005° × range; dsgrid's own
            # azimuths rounded the same way agree with its points.
            print(f"  beyond {FAR_M:.0f} m ({len(far)} returns): p99 {np.quantile(far, 0.99) * 1000:.2f} mm; "
                  f"dsgrid's azimuths rounded to 0.01° as velodyne_decoder rounds them: p99 "
                  f"{np.quantile(far_rounded, 0.99) * 1000:.2f} mm")
            if np.quantile(far_rounded, 0.99) > 0.001:
                fail(f"{name}: beyond {FAR_M:.0f} m the positions differ by more than "
                     "velodyne_decoder's rounding of the azimuth explains")
        rows.append(f"{name},{len(xyz)},{len(d_xyz)},{share:.6f},{np.median(gaps) * 1000:.3f},"
                    f"{np.quantile(gaps, 0.99) * 1000:.3f},{gaps.max() * 1000:.3f}")
        if share < 0.999:
            fail(f"{name}: only {share:.3%} of the returns matched")
        if np.quantile(gaps, 0.99) > 0.01:
            fail(f"{name}: positions differ by {np.quantile(gaps, 0.99):.4f} m at the 99th percentile")


    if reference:
        pathlib.Path(reference).write_text("\n".join(rows) + "\n")


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    main(*sys.argv[1:])
