//! A recording (VLP-16 pcaps + a TUM poses file, or a ROS 2 bag's clouds and `/tf`) mapped
//! by `recording::map` gives the map the same simulated scans give through the pipeline
//! directly; KITTI poses of a sensor give `base_link` through the mount.

use std::io::Write;

use dsgrid_eval::drive::recording;
use dsgrid_eval::{bridge, scenarios};
use dsgrid_fusion::{CellState, Pipeline, PipelineConfig};
use dsgrid_sim::pcap_export::{PcapStream, EPOCH_S};
use dsgrid_sim::Simulator;

/// Mapping without tracker or bag.
fn options(config: &PipelineConfig, margin: f64) -> recording::MapOptions<'_> {
    recording::MapOptions {
        config,
        margin,
        tracker: None,
        bag: None,
    }
}

/// Appends the TUM line of a frame's true `base_link` pose.
fn tum_line(tum: &mut String, frame: &dsgrid_sim::Frame) {
    let p = frame.ego_true.translation.vector;
    let q = frame.ego_true.rotation.quaternion().coords;
    tum.push_str(&format!(
        "{:.6} {} {} {} {} {} {} {}\n",
        EPOCH_S + frame.time,
        p.x,
        p.y,
        p.z,
        q.x,
        q.y,
        q.z,
        q.w
    ));
}

#[test]
fn a_recorded_drive_maps_as_its_simulation_does() {
    let mut scenario = scenarios::bundled("urban_static").unwrap().unwrap();
    scenario.duration = 2.0;
    let sim = Simulator::new(&scenario);
    let dir = std::env::temp_dir().join(format!("dsgrid-recording-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The recording: one pcap per sensor, the true base_link poses as TUM.
    let mut streams: Vec<PcapStream<Vec<u8>>> = (0..scenario.sensors.len())
        .map(|k| PcapStream::new(Vec::new(), k, sim.firing(), scenario.start_time).unwrap())
        .collect();
    let mut tum = String::from("# t x y z qx qy qz qw\n");
    let config = PipelineConfig::default();
    let loaded_geometry_margin = 40.0;
    let mut frames = Vec::new();
    // The same drive as a ROS 2 bag, and the first sensor's KITTI poses and times.
    let mut bag =
        dsgrid_sim::mcap_export::McapStream::new(std::io::Cursor::new(Vec::new()), &sim).unwrap();
    let (mut kitti_poses, mut kitti_times) = (String::new(), String::new());
    for k in 0..sim.frame_count() {
        let c = sim.firing().frame_cycles(k);
        let frame = sim.frame(k);
        for (s, scan) in streams.iter_mut().zip(&frame.scans) {
            s.add_scan(scan, c.end - c.start).unwrap();
        }
        tum_line(&mut tum, &frame);
        bag.add_frame(&frame).unwrap();
        let first = frames.first().unwrap_or(&frame).scans[0].world_from_sensor;
        dsgrid_sim::kitti_export::pose_line(
            &mut kitti_poses,
            &first,
            &frame.scans[0].world_from_sensor,
        );
        kitti_times.push_str(&format!("{:.6}\n", frame.time - scenario.start_time));
        frames.push(frame);
    }
    // A last pose one frame on, so the last revolution lies inside the poses' span.
    let after = sim.frame(sim.frame_count());
    tum_line(&mut tum, &after);
    bag.add_frame(&after).unwrap();
    std::fs::write(dir.join("drive.mcap"), bag.finish().unwrap().into_inner()).unwrap();
    std::fs::write(dir.join("poses.txt"), &kitti_poses).unwrap();
    std::fs::write(dir.join("times.txt"), &kitti_times).unwrap();
    std::fs::write(dir.join("poses.tum"), &tum).unwrap();
    let mut sensors = String::new();
    for (s, stream) in scenario.sensors.iter().zip(streams) {
        let file = format!("{}.pcap", s.name);
        std::fs::File::create(dir.join(&file))
            .unwrap()
            .write_all(&stream.finish().unwrap())
            .unwrap();
        sensors.push_str(&format!(
            "(name: \"{}\", pcap: \"{file}\", position: ({}, {}, {}), roll: {}, pitch: {}, yaw: {}),",
            s.name, s.position[0], s.position[1], s.position[2], s.roll, s.pitch, s.yaw
        ));
    }
    let file = dir.join("drive.ron");
    std::fs::write(
        &file,
        format!("Recording(name: \"drive\", sensors: [{sensors}], poses: Tum(\"poses.tum\"))"),
    )
    .unwrap();
    let loaded = recording::load(&file).unwrap();
    let mapped = recording::map(&loaded, options(&config, loaded_geometry_margin)).unwrap();
    assert_eq!(mapped.unposed, vec![0, 0]);
    assert!(
        mapped
            .scans
            .iter()
            .all(|&n| n == frames.len() || n == frames.len() + 1),
        "{:?}",
        mapped.scans
    );
    // The same scans through the pipeline directly, on the same grid.
    let g = *mapped.grid.geometry();
    let mut direct = Pipeline::new(&config, g);
    for frame in &frames {
        for (points, origin) in bridge::estimated_scans(frame) {
            direct.add_scan(&points, &origin);
        }
        direct.end_cycle();
    }
    let occupied = |grid: &dsgrid_fusion::EvidentialGrid| -> Vec<usize> {
        (0..g.len())
            .filter(|&i| grid.state_at(i) == CellState::Occupied)
            .collect()
    };
    let (a, b) = (occupied(&mapped.grid), occupied(direct.grid()));
    let common = a.iter().filter(|i| b.binary_search(i).is_ok()).count();
    let union = a.len() + b.len() - common;
    assert!(b.len() > 1_000, "{}", b.len());
    eprintln!(
        "occupied cells: {common} common of {union} ({} from the recording, {} direct)",
        a.len(),
        b.len()
    );
    // Distances in 2 mm steps, azimuths in 0.01°, revolutions cut by azimuth: nearly the
    // same cells.
    assert!(
        common * 100 >= union * 98,
        "{common} common of {union} ({} vs {})",
        a.len(),
        b.len()
    );
    // The bag: clouds per sensor and the poses from /tf, mapped to the same cells.
    let mut bag_sensors = String::new();
    for s in &scenario.sensors {
        bag_sensors.push_str(&format!(
            "(name: \"{0}\", bag: (file: \"drive.mcap\", topic: \"/{0}/points\"), position: ({1}, {2}, {3}), roll: {4}, pitch: {5}, yaw: {6}),",
            s.name, s.position[0], s.position[1], s.position[2], s.roll, s.pitch, s.yaw
        ));
    }
    let bag_file = dir.join("bag.ron");
    std::fs::write(
        &bag_file,
        format!("Recording(name: \"bag\", sensors: [{bag_sensors}], poses: Bag(file: \"drive.mcap\", topic: \"/tf\"))"),
    )
    .unwrap();
    let from_bag = recording::map(
        &recording::load(&bag_file).unwrap(),
        options(&config, loaded_geometry_margin),
    )
    .unwrap();
    assert_eq!(from_bag.unposed, vec![0, 0]);
    assert_eq!(from_bag.scans, vec![frames.len() + 1; 2]);
    let gb = *from_bag.grid.geometry();
    assert!(
        (gb.width, gb.height) == (g.width, g.height)
            && (gb.origin_x - g.origin_x).abs() < 1e-6
            && (gb.origin_y - g.origin_y).abs() < 1e-6,
        "the same poses (as float32 in the bag) give the same grid: {gb:?} against {g:?}"
    );
    // The bag holds the frame after the last too (for its pose): so does this direct map.
    // No pose follows that frame's start, so the recording keeps its first pose over its
    // sweep: placed here with that one pose too.
    let mut direct_after = Pipeline::new(&config, g);
    let mut last = after.clone();
    for scan in &mut last.scans {
        scan.sensor_path.clear();
    }
    for frame in frames.iter().chain([&last]) {
        for (points, origin) in bridge::estimated_scans(frame) {
            direct_after.add_scan(&points, &origin);
        }
        direct_after.end_cycle();
    }
    let b = occupied(direct_after.grid());
    let c = occupied(&from_bag.grid);
    let common_bag = c.iter().filter(|i| b.binary_search(i).is_ok()).count();
    eprintln!("bag: {common_bag} common of {} / {}", c.len(), b.len());
    assert!(
        common_bag * 100 >= (c.len() + b.len() - common_bag) * 98,
        "{common_bag} of {} / {}",
        c.len(),
        b.len()
    );
    // A topic that is not there is an error listing the bag's topics.
    std::fs::write(
        &bag_file,
        format!("Recording(name: \"bag\", sensors: [{bag_sensors}], poses: Bag(file: \"drive.mcap\", topic: \"/odom\"))"),
    )
    .unwrap();
    let e = recording::load(&bag_file).err().unwrap().to_string();
    assert!(
        e.contains("drive.mcap")
            && e.contains("/odom")
            && e.contains("/tf (tf2_msgs/msg/TFMessage"),
        "{e}"
    );
    // KITTI poses of the first sensor relative to its first scan: base_link follows through
    // the mount, in the frame of that first sensor pose.
    let kitti_file = dir.join("kitti.ron");
    let start = EPOCH_S + scenario.start_time;
    std::fs::write(
        &kitti_file,
        format!("Recording(name: \"kitti\", sensors: [{sensors}], poses: Kitti(poses: \"poses.txt\", times: \"times.txt\", start_time: {start}, sensor: \"{}\"))", scenario.sensors[0].name),
    )
    .unwrap();
    let kitti = recording::load(&kitti_file).unwrap();
    let s0 = frames[0].scans[0].world_from_sensor.cast::<f64>();
    for f in frames.iter().step_by(7) {
        let got = kitti.poses.at(EPOCH_S + f.time).unwrap();
        let want = s0.inverse() * f.ego_true.cast::<f64>();
        let d = (got.translation.vector - want.translation.vector).norm();
        let a = got.rotation.angle_to(&want.rotation);
        assert!(d < 1e-4 && a < 1e-5, "frame {}: {d} m, {a} rad", f.index);
    }
    // Odometry on the recording's own scans: base_link relative to the first frame.
    let odo_file = dir.join("odometry.ron");
    std::fs::write(
        &odo_file,
        format!("Recording(name: \"odo\", sensors: [{sensors}], poses: Odometry)"),
    )
    .unwrap();
    let odo = recording::load(&odo_file).unwrap();
    let first = frames[0].ego_true.cast::<f64>().inverse();
    for f in [&frames[5], &frames[12], &frames[19]] {
        // The pose of the revolution that starts with the frame: its first return's time,
        // within a few µs of the frame's (the last one's may fall just before it).
        let t = odo
            .poses
            .times()
            .iter()
            .copied()
            .min_by(|a, b| {
                (a - EPOCH_S - f.time)
                    .abs()
                    .total_cmp(&(b - EPOCH_S - f.time).abs())
            })
            .unwrap();
        assert!((t - EPOCH_S - f.time).abs() < 1e-4, "{t}");
        let got = odo.poses.at(t).unwrap();
        let want = first * f.ego_true.cast::<f64>();
        let d = (got.translation.vector - want.translation.vector).norm();
        // Measured 0.17 m at frame 12 (2.8 m driven): the early frames, as on the direct scans.
        assert!(d < 0.3, "frame {}: {d} m from the truth", f.index);
    }
    let mapped_odo = recording::map(&odo, options(&config, loaded_geometry_margin)).unwrap();
    assert!(occupied(&mapped_odo.grid).len() > 1_000);
    // `dsgrid run` on the recording writes the map and says what is left out.
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let headline = recording::write(&loaded, &mapped, &out).unwrap();
    for f in ["map.pgm", "map.yaml", "map.png", "summary.csv", "report.md"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert!(headline
        .iter()
        .any(|(q, v)| q == "occupied cells" && v == &a.len().to_string()));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("no ground truth") && report.contains("from 2 sensors"),
        "{report}"
    );
    assert!(recording::is_recording(
        "// a drive\n  Recording(name: \"x\")"
    ));
    assert!(!recording::is_recording("Scenario(name: \"x\")"));
    // Errors name the file and the line.
    std::fs::write(
        dir.join("poses.tum"),
        "1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n",
    )
    .unwrap();
    let e = recording::load(&file).err().unwrap().to_string();
    assert!(
        e.contains("poses.tum") && e.contains("line 2") && e.contains("increase"),
        "{e}"
    );
    // A sensor needs exactly one source of data.
    std::fs::write(
        &file,
        "Recording(name: \"d\", sensors: [(name: \"s\", position: (0, 0, 2))], poses: Tum(\"p.tum\"))",
    )
    .unwrap();
    let e = recording::load(&file).err().unwrap().to_string();
    assert!(
        e.contains("drive.ron")
            && e.contains("sensors[0] (s): expected exactly one of pcap and bag"),
        "{e}"
    );
    // A model that is none of the three, named with what is expected.
    std::fs::write(
        &file,
        "Recording(name: \"d\", sensors: [(name: \"s\", pcap: \"a.pcap\", model: Some(\"VLP-64\"), position: (0, 0, 2))], poses: Tum(\"p.tum\"))",
    )
    .unwrap();
    let e = recording::load(&file).err().unwrap().to_string();
    assert!(
        e.contains("sensors[0].model: \"VLP-64\", expected \"VLP-16\", \"HDL-32E\" or \"VLP-32C\""),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn height_auto_finds_the_mount_a_simulated_capture_was_made_with() {
    // A sensor 1.7 m up, rolled 2° and pitched −3°, among boxes and a low platform (which
    // must not be taken for the ground), over flat ground.
    let text = r#"Scenario(name: "mount", duration: 0.3,
        world: (objects: [
            (name: "wall", shape: Box(center: (9, 0, 2), half_extents: (0.2, 8, 2))),
            (name: "car", shape: Box(center: (3, -4, 0.75), half_extents: (2.2, 0.9, 0.75))),
            (name: "platform", shape: Box(center: (-5, 3, 0.2), half_extents: (2, 2, 0.2))),
        ]),
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "lidar", position: (0.5, 0, 1.7), roll: 2, pitch: -3, yaw: 10)])"#;
    let scenario = dsgrid_sim::Scenario::from_bytes(text.as_bytes(), "mount.ron").unwrap();
    let sim = Simulator::new(&scenario);
    let mut stream = PcapStream::new(Vec::new(), 0, sim.firing(), scenario.start_time).unwrap();
    for k in 0..sim.frame_count() {
        let frame = sim.frame(k);
        stream
            .add_scan(&frame.scans[0], sim.columns_of(0, k))
            .unwrap();
    }
    let dir = std::env::temp_dir().join(format!("dsgrid-mount-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("lidar.pcap"), stream.finish().unwrap()).unwrap();
    std::fs::write(
        dir.join("still.tum"),
        format!(
            "{} 0 0 0 0 0 0 1\n{} 0 0 0 0 0 0 1\n",
            EPOCH_S - 1.0,
            EPOCH_S + 10.0
        ),
    )
    .unwrap();
    let recording = |height: &str| {
        let path = dir.join("mount.ron");
        std::fs::write(
            &path,
            format!(
                r#"Recording(name: "mount", sensors: [(name: "lidar", pcap: "lidar.pcap",
                   position: (0.5, 0, 9.9), roll: 7, pitch: 7, yaw: 10{height})],
                   poses: Tum("still.tum"))"#
            ),
        )
        .unwrap();
        recording::load(&path)
    };
    let loaded = recording(", height: Auto").unwrap();
    let m = loaded.mounts[0].unwrap();
    let s = &loaded.recording.sensors[0];
    // The estimate replaces the written height, roll and pitch; yaw stays.
    assert_eq!(
        (s.position[2], s.roll, s.pitch, s.yaw),
        (m.height, m.roll_deg, m.pitch_deg, 10.0)
    );
    // The simulated range noise (σ 15 mm) and the packets' 2 mm steps stay in the fit.
    assert!((m.height - 1.7).abs() < 0.01, "{m:?}");
    assert!((m.roll_deg - 2.0).abs() < 0.2, "{m:?}");
    assert!((m.pitch_deg + 3.0).abs() < 0.2, "{m:?}");
    assert!(m.rms < 0.025 && m.inliers > 10_000, "{m:?}");
    // Without Auto the file's mount stands.
    let given = recording("").unwrap();
    assert_eq!(given.mounts, vec![None]);
    assert_eq!(given.recording.sensors[0].position[2], 9.9);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 30: every float field of a recording file — a sensor's mount, the KITTI poses'
/// start time — refuses NaN and ±∞ with an error naming the field, before any capture or
/// pose file is read.
#[test]
fn every_float_field_of_a_recording_refuses_nan_and_infinities() {
    use dsgrid_io::syntax::{float_fields, with_float};
    let dir = std::env::temp_dir().join(format!("dsgrid-rec-floats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("drive.ron");
    let text = "Recording(\n    name: \"d\",\n    sensors: [\n        (\n            name: \"s\",\n            pcap: \"a.pcap\",\n            position: (0.5, -0.25, 1.75),\n            roll: 0.5,\n            pitch: 1.5,\n            yaw: -2.5,\n        ),\n    ],\n    poses: Kitti(\n        poses: \"p.txt\",\n        times: \"t.txt\",\n        start_time: 0.5,\n    ),\n)";
    let floats = float_fields(text);
    assert_eq!(floats.len(), 7, "{floats:?}");
    for f in &floats {
        for bad in ["NaN", "inf", "-inf"] {
            std::fs::write(&file, with_float(text, f, bad)).unwrap();
            let e = recording::load(&file).err().map(|e| e.to_string());
            let e = e.unwrap_or_else(|| panic!("{}: {bad} accepted", f.field));
            assert!(
                e.contains("drive.ron") && e.contains(&f.field) && e.contains(bad),
                "{}: {bad}: {e}",
                f.field
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 45: `poses: Odometry` on the real captures. The HDL-32E drive (GPRMC ≈ 15 m/s):
/// the mean speed over the revolutions within 5 % of the GPRMC mean and no pair of
/// revolutions, the first (from a partial revolution) included, more than 15 % off it;
/// the static VeloView VLP-16: a mean drift below KISS-ICP's 0.33 m/s there. The captures'
/// folder is `../shared/real` (or DSGRID_REAL_DATA); without it the test says so and passes.
#[test]
fn odometry_on_real_captures_keeps_pace_with_gprmc_and_stands_still() {
    let Some(real) = dsgrid_eval::drive::recording::shared_captures() else {
        eprintln!("NOTICE: the real captures are absent: odometry on them not checked");
        return;
    };
    let real = std::fs::canonicalize(real).unwrap();
    let dir = std::env::temp_dir().join(format!("dsgrid-odometry-real-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let speeds = |capture: &str| -> (Vec<f64>, recording::Loaded) {
        let file = dir.join(format!("{capture}.ron"));
        std::fs::write(
            &file,
            format!(
                "Recording(name: \"r\", sensors: [(name: \"lidar\", pcap: \"{}\", position: (0, 0, 1.9), height: Auto)], poses: Odometry)",
                real.join(capture).display()
            ),
        )
        .unwrap();
        let loaded = recording::load(&file).unwrap();
        let (t, p) = (loaded.poses.times(), loaded.poses.poses());
        let v = (1..t.len())
            .map(|k| {
                (p[k].translation.vector - p[k - 1].translation.vector).norm() / (t[k] - t[k - 1])
            })
            .collect();
        (v, loaded)
    };
    let (drive, loaded) = speeds("rust_lidar_utils_hdl32e_driving.pcap");
    // The GPRMC speeds of the capture's position packets.
    let config = dsgrid_fusion::PipelineConfig::recording();
    let mapped = recording::map(&loaded, options(&config, 5.0)).unwrap();
    let gps: Vec<f64> = mapped.captures[0]
        .positions
        .iter()
        .filter(|p| p.rmc.valid)
        .map(|p| p.rmc.speed_mps)
        .collect();
    assert!(gps.len() > 50, "{}", gps.len());
    let gprmc = gps.iter().sum::<f64>() / gps.len() as f64;
    assert!((14.8..15.2).contains(&gprmc), "{gprmc}");
    let mean = drive.iter().sum::<f64>() / drive.len() as f64;
    assert!(drive.len() >= 5, "{drive:?}");
    assert!(
        (mean / gprmc - 1.0).abs() < 0.05,
        "mean {mean:.2} m/s against GPRMC {gprmc:.2}: {drive:.2?}"
    );
    for (k, v) in drive.iter().enumerate() {
        assert!(
            (v / gprmc - 1.0).abs() < 0.15,
            "pair {k}: {v:.2} m/s against GPRMC {gprmc:.2}: {drive:.2?}"
        );
    }
    // The trajectory the run writes is these poses, at the revolutions' starts.
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    recording::write(&loaded, &mapped, &out).unwrap();
    let tum = recording::Poses::tum(
        &std::fs::read_to_string(out.join("poses.tum")).unwrap(),
        &out.join("poses.tum"),
    )
    .unwrap();
    let fused = mapped.revolutions.iter().filter(|r| r.sensor == 0).count();
    assert_eq!(tum.times().len(), fused);
    for (t, p) in tum.times().iter().zip(tum.poses()) {
        let want = loaded.poses.at(*t).unwrap();
        assert!((p.translation.vector - want.translation.vector).norm() < 1e-5);
    }
    let (still, _) = speeds("veloview_vlp16_test_90deg_50frames.pcap");
    let drift = still.iter().sum::<f64>() / still.len() as f64;
    assert!(
        still.len() >= 40 && drift < 0.33,
        "{drift:.3} m/s: {still:.2?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
