//! A recording (VLP-16 pcaps + a TUM poses file) mapped by `recording::map` gives the map the
//! same simulated scans give through the pipeline directly.

use std::io::Write;

use dsgrid_eval::{bridge, recording, scenarios};
use dsgrid_fusion::{CellState, Pipeline, PipelineConfig};
use dsgrid_sim::pcap_export::{PcapStream, EPOCH_S};
use dsgrid_sim::Simulator;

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
    for k in 0..sim.frame_count() {
        let c = sim.firing().frame_cycles(k);
        let frame = sim.frame(k);
        for (s, scan) in streams.iter_mut().zip(&frame.scans) {
            s.add_scan(scan, c.end - c.start).unwrap();
        }
        tum_line(&mut tum, &frame);
        frames.push(frame);
    }
    // A last pose one frame on, so the last revolution lies inside the poses' span.
    tum_line(&mut tum, &sim.frame(sim.frame_count()));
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
    let mapped = recording::map(&loaded, &config, loaded_geometry_margin).unwrap();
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
    let _ = std::fs::remove_dir_all(&dir);
}
