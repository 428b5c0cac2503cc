//! Simulator tests against analytic answers: ray geometry, firing pattern, noise, mover truth,
//! determinism and the PCD round trip.

use dsgrid_sim::lidar::{Firing, Model, ELEVATIONS_DEG, LASERS};
use dsgrid_sim::{PcdCloud, Scenario, Simulator};

/// Height of VLP-16 laser `k`'s origin above the sensor's (the manual's +11.2 mm at −15° …
/// −11.2 mm at +15°).
fn lift(k: usize) -> f32 {
    Model::Vlp16.lasers()[k].vertical_offset_m
}

fn scenario(body: &str) -> Scenario {
    let text = format!("Scenario({body})");
    Scenario::from_bytes(text.as_bytes(), "test.ron").unwrap_or_else(|e| panic!("{e}"))
}

/// One level sensor at height `h` over open ground, noise-free.
fn flat(h: f32, sensor_extra: &str, objects: &str) -> Scenario {
    scenario(&format!(
        r#"name: "t", duration: 0.1, world: (objects: [{objects}]),
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", position: (0, 0, {h}), range_noise_std: 0, errors: None{sensor_extra})]"#
    ))
}

#[test]
fn level_sensor_over_flat_ground_ranges_are_h_over_sin_elevation() {
    let h = 1.9f32;
    let frame = Simulator::new(&flat(h, "", "")).frame(0);
    let scan = &frame.scans[0];
    let mut per_laser = [0usize; LASERS];
    for i in 0..scan.len() {
        let k = scan.laser[i] as usize;
        let el = ELEVATIONS_DEG[k].to_radians();
        assert!(el < 0.0, "an upward laser returned on open ground");
        // Each laser fires from its own origin, `lift` above the sensor's.
        let expected = (h + lift(k)) / (-el).sin();
        assert!(
            (scan.range[i] - expected).abs() < 1e-3,
            "laser {k}: {} vs {expected}",
            scan.range[i]
        );
        assert!(scan.points_in_world[i].z.abs() < 1e-3);
        per_laser[k] += 1;
    }
    // Every downward laser within range returns in every column; −1° reaches 109 m > 100 m.
    for (k, &count) in per_laser.iter().enumerate() {
        let el = ELEVATIONS_DEG[k];
        let in_range = el < 0.0 && (h + lift(k)) / (-el).to_radians().sin() <= 100.0;
        let columns = Firing::new(10.0).frame_cycles(0).count();
        assert_eq!(columns, 1809);
        assert_eq!(
            count,
            if in_range { columns } else { 0 },
            "laser {k} ({el}°)"
        );
    }
}

#[test]
fn wall_at_known_distance() {
    // A wall 10 m ahead, 40 m wide, 20 m tall; sensor at 1 m.
    let objects =
        r#"(name: "wall", shape: Box(center: (10.1, 0, 10), half_extents: (0.1, 20, 10)))"#;
    let frame = Simulator::new(&flat(1.0, "", objects)).frame(0);
    let scan = &frame.scans[0];
    let mut checked = 0;
    for i in 0..scan.len() {
        let p = scan.points_in_sensor[i];
        let az = scan.azimuth[i];
        let el = ELEVATIONS_DEG[scan.laser[i] as usize].to_radians();
        let (dx, dz) = (el.cos() * az.cos(), el.sin());
        if dx <= 0.0 {
            continue;
        }
        let t_wall = 10.0 / dx;
        let t_ground = if dz < 0.0 { 1.0 / -dz } else { f32::INFINITY };
        // Only rays that meet the wall's face inside its extent.
        let y = t_wall * el.cos() * az.sin();
        if t_wall < t_ground && y.abs() < 19.0 && t_wall <= 100.0 {
            assert!(
                (scan.range[i] - t_wall).abs() < 1e-3,
                "az {az}: {} vs {t_wall}",
                scan.range[i]
            );
            assert!((p.x - 10.0).abs() < 1e-3);
            checked += 1;
        }
    }
    assert!(checked > 1000, "only {checked} wall returns");
}

#[test]
fn tilted_mount_meets_the_ground_where_the_rotated_beam_does() {
    let (h, pitch) = (2.0f32, 10.0f32);
    let frame = Simulator::new(&flat(h, &format!(", pitch: {pitch}"), "")).frame(0);
    let scan = &frame.scans[0];
    let th = pitch.to_radians();
    let mut n = 0;
    for i in 0..scan.len() {
        let el = ELEVATIONS_DEG[scan.laser[i] as usize].to_radians();
        let az = scan.azimuth[i];
        // z of the beam after pitching the sensor forward-down by θ (rotation about +y).
        let z_world = -th.sin() * el.cos() * az.cos() + th.cos() * el.sin();
        let expected = (h + th.cos() * lift(scan.laser[i] as usize)) / -z_world;
        assert!(
            (scan.range[i] - expected).abs() < 2e-3 * expected.max(1.0),
            "{} vs {expected}",
            scan.range[i]
        );
        n += 1;
    }
    // The forward tilt lets upward lasers (+1°… +9°) reach the ground ahead.
    assert!(scan.laser.iter().any(|&k| ELEVATIONS_DEG[k as usize] > 0.0));
    assert!(n > 10_000);
}

#[test]
fn elevations_and_azimuth_steps_recovered_from_points() {
    let frame = Simulator::new(&flat(1.9, "", "")).frame(0);
    let scan = &frame.scans[0];
    let firing = Firing::new(10.0);
    for i in 0..scan.len() {
        let p = scan.points_in_sensor[i];
        let k = scan.laser[i] as usize;
        let el = (p.z - lift(k))
            .atan2((p.x * p.x + p.y * p.y).sqrt())
            .to_degrees();
        assert!((el - ELEVATIONS_DEG[k]).abs() < 1e-3);
        // The laser's origin is where the sensor puts it.
        let o = scan.origins_in_world[i] - scan.world_from_sensor.translation.vector;
        assert!((o.z - lift(k)).abs() < 1e-6 && o.x.abs() < 1e-6 && o.y.abs() < 1e-6);
        let az = p.y.atan2(p.x).rem_euclid(std::f32::consts::TAU);
        let d = (az - scan.azimuth[i]).abs();
        assert!(d.min(std::f32::consts::TAU - d) < 1e-4);
    }
    // Laser 0 of consecutive columns: one datasheet firing cycle (55.296 µs) apart,
    // 0.199° apart turning clockwise; the frame holds the 1809 cycles that fire in it.
    let col0: Vec<usize> = (0..scan.len()).filter(|&i| scan.laser[i] == 0).collect();
    assert_eq!(col0.len(), firing.frame_cycles(0).count());
    for w in col0.windows(2) {
        let (a, b) = (scan.azimuth[w[0]], scan.azimuth[w[1]]);
        let step = (a - b).rem_euclid(std::f32::consts::TAU).to_degrees();
        assert!(
            (f64::from(step) - firing.resolution_deg()).abs() < 1e-3,
            "step {step}"
        );
        let dt = scan.time_offset[w[1]] - scan.time_offset[w[0]];
        assert!((dt - 55.296e-6).abs() < 1e-7, "{dt}");
    }
    // Lasers of one sequence fire 2.304 µs apart (laser 3, +3°, sees no ground).
    let i = (0..scan.len()).find(|&i| scan.laser[i] == 2).unwrap();
    assert_eq!(scan.laser[i + 1], 4);
    assert!((scan.time_offset[i + 1] - scan.time_offset[i] - 2.0 * 2.304e-6).abs() < 1e-9);
}

#[test]
fn rotation_rate_sets_the_horizontal_resolution() {
    // 1 / (rate · 55.296 µs) cycles per turn, rounded up for the first frame.
    for (hz, steps) in [(5.0, 3617usize), (20.0, 905)] {
        let s = scenario(&format!(
            r#"name: "t", duration: 0.2, ego: (trajectory: Stationary((x: 0, y: 0))),
            sensors: [(name: "s", position: (0, 0, 1.9), rotation_hz: {hz})]"#
        ));
        let scan = Simulator::new(&s).frame(0).scans.remove(0);
        assert_eq!(scan.laser.iter().filter(|&&k| k == 0).count(), steps);
    }
}

#[test]
fn range_noise_has_the_configured_spread() {
    let sigma = 0.05f32;
    let s = scenario(&format!(
        r#"name: "t", duration: 0.5, ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", position: (0, 0, 2.0), range_noise_std: {sigma}, errors: None)]"#
    ));
    let sim = Simulator::new(&s);
    let mut residuals = Vec::new();
    for k in 0..sim.frame_count() {
        let scan = sim.frame(k).scans.remove(0);
        for i in 0..scan.len() {
            let k = scan.laser[i] as usize;
            let el = ELEVATIONS_DEG[k].to_radians();
            residuals.push(f64::from(scan.range[i] - (2.0 + lift(k)) / (-el).sin()));
        }
    }
    let n = residuals.len() as f64;
    let mean = residuals.iter().sum::<f64>() / n;
    let std = (residuals.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(n > 50_000.0);
    assert!(mean.abs() < 1e-3, "mean {mean}");
    assert!((std / f64::from(sigma) - 1.0).abs() < 0.02, "std {std}");
    // Roughly Gaussian: ~68 % within one σ.
    let within = residuals
        .iter()
        .filter(|r| r.abs() < f64::from(sigma))
        .count() as f64
        / n;
    assert!((within - 0.6827).abs() < 0.01, "{within}");
}

#[test]
fn dropout_loses_the_configured_fraction() {
    let full = Simulator::new(&flat(1.9, "", ""))
        .frame(0)
        .scans
        .remove(0)
        .len();
    let lossy = Simulator::new(&flat(1.9, ", dropout: 0.25", ""))
        .frame(0)
        .scans
        .remove(0)
        .len();
    let kept = lossy as f64 / full as f64;
    assert!((kept - 0.75).abs() < 0.02, "kept {kept}");
}

#[test]
fn mover_truth_follows_its_trajectory_definition() {
    let s = scenario(
        r#"name: "t", duration: 5.0,
        movers: [(name: "box", shape: Box(center: (0, 0, 0.5), half_extents: (0.25, 0.25, 0.5)),
            trajectory: Velocity(start: (x: 8, y: 1), vx: Sine(amplitude: 2.0, period: 20.0),
                                 vy: Cosine(amplitude: 1.5, period: 13.0, phase: 30)))],
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", position: (0, 0, 1.9))]"#,
    );
    let sim = Simulator::new(&s);
    let (w1, w2, phase) = (
        std::f64::consts::TAU / 20.0,
        std::f64::consts::TAU / 13.0,
        30f64.to_radians(),
    );
    for k in [0usize, 7, 23, 49] {
        let t = sim.frame_time(k);
        let m = &sim.mover_truth(t)[0];
        // Reference: numerical integration of the profile definition (midpoint rule).
        let steps = 20_000;
        let (mut x, mut y) = (8.0f64, 1.0f64);
        for j in 0..steps {
            let s = (j as f64 + 0.5) * t / steps as f64;
            x += 2.0 * (w1 * s).sin() * t / steps as f64;
            y += 1.5 * (w2 * s + phase).cos() * t / steps as f64;
        }
        let p = m.pose.translation.vector;
        assert!(
            (f64::from(p.x) - x).abs() < 1e-4 && (f64::from(p.y) - y).abs() < 1e-4,
            "t {t}: {p:?} vs ({x}, {y})"
        );
        assert!((f64::from(m.velocity.x) - 2.0 * (w1 * t).sin()).abs() < 1e-5);
        assert!((f64::from(m.velocity.y) - 1.5 * (w2 * t + phase).cos()).abs() < 1e-5);
        // The footprint is the 0.5 m square around the pose.
        assert_eq!(m.footprint.len(), 4);
        for c in &m.footprint {
            assert!(
                ((c.x - p.x).abs() - 0.25).abs() < 1e-5 && ((c.y - p.y).abs() - 0.25).abs() < 1e-5
            );
        }
    }
}

#[test]
fn a_mover_occludes_and_is_seen_where_it_is() {
    let s = scenario(
        r#"name: "t", duration: 1.0,
        movers: [(name: "ped", shape: Cylinder(base: (0, 0, 0), radius: 0.3, height: 1.8),
            trajectory: Waypoints(points: [(x: 5, y: -2), (x: 5, y: 2)], speed: 1.0))],
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", position: (0, 0, 1.0), range_noise_std: 0, errors: None)]"#,
    );
    let sim = Simulator::new(&s);
    for k in [0usize, 5, 9] {
        let f = sim.frame(k);
        let c = f.movers[0].pose.translation.vector;
        assert!((c.y - (-2.0 + f.time as f32)).abs() < 1e-5);
        let on_mover = f.scans[0]
            .points_in_world
            .iter()
            .filter(|p| p.z > 0.05 && ((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt() < 0.301)
            .count();
        assert!(
            on_mover > 50,
            "frame {k}: {on_mover} returns on the pedestrian"
        );
    }
}

#[test]
fn waypoint_path_rounds_corners_and_rolls_in_the_turn() {
    let s = scenario(
        r#"name: "t", duration: 12.0,
        ego: (trajectory: Waypoints(points: [(x: 0, y: 0), (x: 20, y: 0), (x: 20, y: 20)], speed: 4.0, turn_radius: 5.0),
              attitude: LateralAcceleration(gain: 1.0, max: 10.0)),
        sensors: [(name: "s", position: (0, 0, 1.9))]"#,
    );
    let sim = Simulator::new(&s);
    // Length: 15 + quarter circle (7.85 m) + 15 = 37.85 m at 4 m/s.
    let mut prev = sim.ego_pose(0.0);
    let mut max_roll = 0f64;
    for k in 1..=1200 {
        let t = k as f64 * 0.01;
        let pose = sim.ego_pose(t);
        let step = (pose.translation.vector - prev.translation.vector).norm();
        let arrival = (30.0 + 5.0 * std::f64::consts::FRAC_PI_2) / 4.0;
        if (t - arrival).abs() > 0.011 {
            let expected = if t < arrival { 0.04 } else { 0.0 };
            assert!((step - expected).abs() < 1e-4, "t {t}: step {step}");
        }
        max_roll = max_roll.max(pose.rotation.euler_angles().0);
        prev = pose;
    }
    // In the arc: a_lat = v²/r = 3.2 m/s² → 3.2° of roll.
    assert!(
        (max_roll.to_degrees() - 3.2).abs() < 1e-6,
        "{}",
        max_roll.to_degrees()
    );
    let end = sim.ego_pose(11.0).translation.vector;
    assert!((end.x - 20.0).abs() < 1e-9 && (end.y - 20.0).abs() < 1e-9);
}

#[test]
fn skew_casts_each_firing_where_the_vehicle_is_then() {
    // Driving at 10 m/s towards a wall 20 m ahead: the last firings of a revolution see the
    // wall ~1 m closer than the first ones with skew; all the same without.
    let body = |skew: bool| {
        format!(
            r#"name: "t", duration: 0.1,
            world: (objects: [(name: "wall", shape: Box(center: (20.1, 0, 10), half_extents: (0.1, 50, 10)))]),
            ego: (trajectory: Waypoints(points: [(x: 0, y: 0), (x: 15, y: 0)], speed: 10.0)),
            sensors: [(name: "s", position: (0, 0, 1.0), range_noise_std: 0, errors: None, skew: {skew})]"#
        )
    };
    for skew in [false, true] {
        let f = Simulator::new(&scenario(&body(skew))).frame(0);
        let scan = &f.scans[0];
        // Horizontal-ish rays straight ahead (laser 1, +1°) near the start and end of the sweep.
        let ahead: Vec<(f32, f32)> = (0..scan.len())
            .filter(|&i| scan.laser[i] == 1)
            .filter(|&i| {
                let a = scan.azimuth[i];
                !(0.004..=std::f32::consts::TAU - 0.004).contains(&a)
            })
            .map(|i| {
                (
                    scan.time_offset[i],
                    scan.points_in_world[i].x - scan.origins_in_world[i].x,
                )
            })
            .collect();
        let first = ahead.iter().min_by(|a, b| a.0.total_cmp(&b.0)).unwrap();
        let last = ahead.iter().max_by(|a, b| a.0.total_cmp(&b.0)).unwrap();
        let shrink = first.1 - last.1;
        let expected = if skew { 10.0 * (last.0 - first.0) } else { 0.0 };
        assert!(
            (shrink - expected).abs() < 0.01,
            "skew {skew}: {shrink} vs {expected}"
        );
        assert!(!skew || expected > 0.9);
    }
}

fn bits(frame: &dsgrid_sim::Frame) -> Vec<u32> {
    let mut out = Vec::new();
    for s in &frame.scans {
        for (p, q) in s.points_in_world.iter().zip(&s.points_in_sensor) {
            out.extend([p.x, p.y, p.z, q.x, q.y, q.z].map(f32::to_bits));
        }
        out.extend(s.range.iter().map(|r| r.to_bits()));
        out.extend(s.intensity.iter().map(|r| r.to_bits()));
    }
    out
}

#[test]
fn frames_are_bit_identical_for_any_thread_count() {
    let s = scenario(
        r#"name: "t", duration: 0.3, seed: 99,
        world: (objects: [(name: "b", shape: Box(center: (6, 2, 1), half_extents: (1, 1, 1))),
                          (name: "c", shape: Cone(base: (4, -3, 0), radius: 0.2, height: 0.5))]),
        movers: [(name: "m", shape: Capsule(a: (0, 0, 0.3), b: (0, 0, 1.5), radius: 0.3),
                  trajectory: Waypoints(points: [(x: -5, y: 5), (x: 5, y: 5)], speed: 3.0))],
        ego: (trajectory: Waypoints(points: [(x: 0, y: 0), (x: 10, y: 0)], speed: 5.0),
              pose_error: RandomWalk(position_std: 0.1, yaw_std: 0.5)),
        sensors: [(name: "sa", position: (1, 0.5, 1.9), pitch: 3, yaw: 20, dropout: 0.1, skew: true, intensity: Incidence),
                  (name: "sb", position: (1, -0.5, 1.9), pitch: 3, yaw: -20, dropout: 0.05)]"#,
    );
    let sim = Simulator::new(&s);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            (0..sim.frame_count())
                .map(|k| sim.frame(k))
                .collect::<Vec<_>>()
        })
    };
    let (one, four) = (run(1), run(4));
    assert_eq!(one.len(), 3);
    for (a, b) in one.iter().zip(&four) {
        assert_eq!(bits(a), bits(b));
        assert_eq!(a, b);
    }
    // A different seed changes the noise.
    let mut other = s.clone();
    other.seed = 100;
    assert_ne!(bits(&Simulator::new(&other).frame(0)), bits(&one[0]));
    // Frames computed out of order equal frames computed in order.
    assert_eq!(sim.frame(2), one[2]);
}

#[test]
fn a_reseeded_simulator_is_the_one_compiled_with_that_seed() {
    // Everything a seed draws: relief, pose error, body vibration, dropout, the error
    // model's noise (the units' errors come from their own seed and are kept).
    let s = scenario(
        r#"name: "t", duration: 0.2, seed: 7,
        world: (ground: (relief: Some((rms: 0.02, wavelength: 2))),
                objects: [(name: "b", shape: Box(center: (6, 2, 1), half_extents: (1, 1, 1)))]),
        ego: (trajectory: Waypoints(points: [(x: 0, y: 0), (x: 10, y: 0)], speed: 5.0),
              pose_error: RandomWalk(position_std: 0.1, yaw_std: 0.5),
              attitude: Suspension((vibration: Some((rms_deg: 0.03, band_hz: (8, 20)))))),
        sensors: [(name: "sa", position: (1, 0.5, 1.9), pitch: 3, yaw: 20, dropout: 0.1),
                  (name: "sb", position: (1, -0.5, 1.9), pitch: 3, yaw: -20)]"#,
    );
    let sim = Simulator::new(&s);
    let mut other = s.clone();
    other.seed = 8;
    let fresh = Simulator::new(&other);
    let reseeded = sim.reseeded(8);
    for k in 0..fresh.frame_count() {
        assert_eq!(bits(&reseeded.frame(k)), bits(&fresh.frame(k)), "frame {k}");
        assert_eq!(reseeded.frame(k), fresh.frame(k));
    }
    assert_ne!(bits(&reseeded.frame(0)), bits(&sim.frame(0)));
    // Back to the first seed: the first simulator again.
    assert_eq!(bits(&reseeded.reseeded(7).frame(1)), bits(&sim.frame(1)));
}

#[test]
fn pcd_round_trip_keeps_every_point() {
    let objects = r#"(name: "b", shape: Box(center: (6, 2, 1), half_extents: (1, 1, 1)))"#;
    let s = scenario(&format!(
        r#"name: "t", duration: 0.1, world: (objects: [{objects}]),
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", position: (0, 0, 1.9), pitch: 5, intensity: Incidence, range_noise_std: 0.02)]"#
    ));
    let scan = Simulator::new(&s).frame(0).scans.remove(0);
    let dir = std::env::temp_dir().join(format!("dsgrid-pcd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scan.pcd");
    let cloud = PcdCloud::from_scan(&scan);
    cloud.write(&path).unwrap();
    let back = PcdCloud::read(&path).unwrap();
    assert_eq!(back, cloud);
    assert_eq!(back.points.len(), scan.len());
    assert_eq!(back.points[10].ring, u16::from(scan.ring[10]));
    assert!((back.viewpoint.translation.vector.z - 1.9).abs() < 1e-6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn returns_lie_on_a_rough_sloped_cambered_ground_and_the_car_rides_it() {
    // A 2 % slope along x, a crowned road along x, 2 cm relief; the car drives up the slope.
    let s = scenario(
        r#"name: "t", duration: 0.3, seed: 5,
        world: (ground: (slope: (0.02, 0), camber: Some((center: (0, 0), half_width: 4)),
                         relief: Some((rms: 0.02, wavelength: 2))),
                objects: [(name: "wall", shape: Box(center: (0, 12, 1.5), half_extents: (30, 0.1, 1.5)),
                           reflectivity: 0.8)]),
        ego: (trajectory: Waypoints(points: [(x: 0, y: 1), (x: 50, y: 1)], speed: 5)),
        sensors: [(name: "s", position: (0, 0, 1.9), range_noise_std: 0, errors: None)]"#,
    );
    let sim = Simulator::new(&s);
    let ground = sim.scene().ground();
    for k in 0..sim.frame_count() {
        let frame = sim.frame(k);
        // base_link on the ground between the rear wheels; the body in the plane of its four
        // wheel contacts (wheelbase 2.7 m, track 1.6 m): about −atan(0.02) of pitch up the
        // slope and −atan(0.02) of roll on the crown's left half, plus the relief's share.
        let p = frame.ego_true.translation.vector;
        let (x, y) = (f64::from(p.x), f64::from(p.y));
        let h = |dx: f64, dy: f64| ground.height(x + dx, y + dy).0;
        let (rl, rr, fl, fr) = (h(0.0, 0.8), h(0.0, -0.8), h(2.7, 0.8), h(2.7, -0.8));
        assert!((f64::from(p.z) - (rl + rr) / 2.0).abs() < 1e-5);
        let (roll, pitch, _) = frame.ego_true.rotation.euler_angles();
        let pitch_wheels = -((fl + fr - rl - rr) / 5.4).atan();
        let roll_wheels = ((fl + rl - fr - rr) / 3.2).atan();
        assert!((f64::from(pitch) - pitch_wheels).abs() < 1e-5, "{pitch}");
        assert!((f64::from(roll) - roll_wheels).abs() < 1e-5, "{roll}");
        assert!((f64::from(pitch) + 0.02f64.atan()).abs() < 0.02, "{pitch}");
        assert!((f64::from(roll) + 0.02f64.atan()).abs() < 0.03, "{roll}");
        let scan = &frame.scans[0];
        let (mut on_ground, mut on_wall) = (0, 0);
        let (mut ground_sum, mut wall_sum) = (0.0, 0.0);
        for i in 0..scan.len() {
            let q = scan.points_in_world[i];
            let (h, _) = ground.height(f64::from(q.x), f64::from(q.y));
            if (q.y - 11.9).abs() < 1e-3 {
                on_wall += 1;
                // White paint (0.8) seen at incidence θ: 100 · 0.8 · |cos θ|.
                assert!(scan.intensity[i] <= 80.0);
                wall_sum += scan.intensity[i];
            } else if (f64::from(q.z) - h).abs() < 1e-3 {
                on_ground += 1;
                // Asphalt (0.12) at incidence θ within the calibrated 50 m.
                assert!(scan.intensity[i] <= 12.0, "{}", scan.intensity[i]);
                ground_sum += scan.intensity[i];
            }
        }
        // Every return is on the ground or on the wall's face (the search's tolerance is
        // 0.5 mm; the wall is taller than the sensor, so its top is never seen).
        assert!(
            on_ground > 10_000 && on_wall > 1_000,
            "{on_ground} {on_wall}"
        );
        assert_eq!(on_ground + on_wall, scan.len());
        // Materials tell apart: the wall reads brighter than the road on average.
        assert!(wall_sum / on_wall as f32 > 3.0 * ground_sum / on_ground as f32);
    }
    // The relief is there: ground heights above the smooth surface spread by ~2 cm.
    let frame = sim.frame(0);
    let dev: Vec<f64> = frame.scans[0]
        .points_in_world
        .iter()
        .map(|q| f64::from(q.z) - ground.smooth(f64::from(q.x), f64::from(q.y)).0)
        .filter(|d| d.abs() < 0.2)
        .collect();
    let rms = (dev.iter().map(|d| d * d).sum::<f64>() / dev.len() as f64).sqrt();
    assert!(rms > 0.01 && rms < 0.03, "{rms}");
}

#[test]
fn the_sensors_see_their_own_vehicle_body() {
    let body = "body: Some(Box(center: (1.2, 0, 0.75), half_extents: (2.3, 0.9, 0.75)))";
    let s = scenario(&format!(
        r#"name: "t", duration: 0.2,
        ego: (trajectory: Waypoints(points: [(x: 0, y: 0), (x: 20, y: 0)], speed: 3), {body}),
        sensors: [(name: "s", position: (1.2, 0.7, 1.9), pitch: 4, range_noise_std: 0, errors: None)]"#
    ));
    let sim = Simulator::new(&s);
    for k in 0..sim.frame_count() {
        let frame = sim.frame(k);
        let scan = &frame.scans[0];
        let inv = frame.ego_true.inverse();
        let on_body: Vec<usize> = (0..scan.len())
            .filter(|&i| {
                let p = inv * scan.points_in_world[i];
                (p.x - 1.2).abs() <= 2.301 && p.y.abs() <= 0.901 && (p.z - 0.75).abs() <= 0.751
            })
            .collect();
        // The roof and bonnet hide the near ground: thousands of returns on the body, all
        // within 3.6 m of the sensor (its farthest corner).
        assert!(on_body.len() > 1_000, "{}", on_body.len());
        assert!(on_body.iter().all(|&i| scan.range[i] < 3.6));
    }
    // A sensor inside the body is an error that names it.
    let bad = format!(
        r#"Scenario(name: "t", duration: 0.2,
        ego: (trajectory: Stationary((x: 0, y: 0)), {body}),
        sensors: [(name: "s", position: (1.2, 0.7, 1.2))])"#
    );
    let e = Scenario::from_bytes(bad.as_bytes(), "b.ron")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("sensors[0].position") && e.contains("ego.body"),
        "{e}"
    );
}

#[test]
fn pcap_packets_carry_the_firing_cycles_as_a_vlp16_sends_them() {
    use dsgrid_formats::velodyne::DataPacket;
    use dsgrid_sim::pcap_export::{cycles_per_packet, PcapStream};
    let s = flat(1.9, "", "");
    let sim = Simulator::new(&s);
    let mut stream = PcapStream::new(Vec::new(), 0, sim.firing(), 0.0).unwrap();
    let cycles = sim.firing().frame_cycles(0);
    let scan = sim.frame(0).scans.remove(0);
    stream.add_scan(&scan, cycles.end - cycles.start).unwrap();
    let bytes = stream.finish().unwrap();
    // 1809 cycles in 76 packets (75 full, the last partly filled) of 16 + 42 + 1206 bytes.
    let packets = (cycles.end - cycles.start).div_ceil(cycles_per_packet(&sim.firing())) as usize;
    assert_eq!(packets, 76);
    assert_eq!(bytes.len(), 24 + packets * (16 + 42 + 1206));
    let mut distances = 0;
    let mut previous: Option<DataPacket> = None;
    for k in 0..packets {
        let o = 24 + k * 1264;
        let p = DataPacket::decode(&bytes[o + 16 + 42..o + 1264]).unwrap();
        // The record's capture time: the end of its packet's last firing cycle.
        let sec = u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let usec = u32::from_le_bytes(bytes[o + 4..o + 8].try_into().unwrap());
        let epoch_us = dsgrid_sim::pcap_export::EPOCH_S as u64 * 1_000_000;
        let end = epoch_us + (((k + 1) * 24) as f64 * 55.296).round() as u64;
        assert_eq!(u64::from(sec) * 1_000_000 + u64::from(usec), end);
        // Blocks two cycles apart: 2 × 0.199° clockwise.
        for w in p.blocks.windows(2) {
            let step = (i32::from(w[1].azimuth) - i32::from(w[0].azimuth)).rem_euclid(36_000);
            assert!((39..=41).contains(&step), "packet {k}: {step}");
        }
        if let Some(q) = previous {
            // 24 cycles of 55.296 µs: 1327 µs from packet to packet.
            let dt = p.timestamp_us - q.timestamp_us;
            assert!((1327..=1328).contains(&dt), "{dt}");
        }
        // On flat open ground the −15° laser (channel 0 and 16) returns at (1.9 + 11.2 mm) / sin 15°.
        for b in &p.blocks[..if k + 1 == packets { 4 } else { 12 }] {
            for ch in [0, 16] {
                let d = f64::from(b.distance[ch]) * 0.002;
                let expected = (1.9 + f64::from(lift(0))) / 15f64.to_radians().sin();
                assert!((d - expected).abs() < 0.002, "{d}");
                distances += 1;
            }
            // Upward lasers see nothing: distance 0.
            assert_eq!(b.distance[1], 0);
        }
        previous = Some(p);
    }
    // 75 × 24 cycles, and the last packet's first 4 blocks (8 of its 9 cycles).
    assert_eq!(distances, 75 * 24 + 8);
}

#[test]
fn simulate_pcap_read_back_gives_the_returns_within_the_formats_resolution() {
    for model in Model::ALL {
        pcap_read_back(model, ", errors: None", 0.0);
    }
    // With the error model the blocks carry the jittered, encoder-biased azimuths; the
    // decoder interpolates a block's second sequence between two blocks' jitters, and
    // extrapolates the last block's (up to 4 σ · √1.5 of the 0.004° jitter more).
    pcap_read_back(Model::Vlp16, "", 4.0 * 0.004 * 1.5f32.sqrt());
}

/// A drive of a simulated `model` written as pcap and decoded gives every return back: its
/// time, laser, range (to half the model's distance unit), azimuth and reflectivity.
fn pcap_read_back(model: Model, errors: &str, jitter_deg: f32) {
    use dsgrid_formats::pcap::PcapReader;
    use dsgrid_formats::velodyne::{DataPacket, Decoder};
    use dsgrid_sim::pcap_export::PcapStream;
    let objects = r#"(name: "wall", shape: Box(center: (8, 2, 2), half_extents: (0.2, 6, 2), yaw: 30)),
                     (name: "pole", shape: Cylinder(base: (-5, -3, 0), radius: 0.3, height: 4))"#;
    let s = scenario(&format!(
        r#"name: "t", duration: 0.3, world: (ground: (relief: Some((rms: 0.02, wavelength: 2))),
           objects: [{objects}]),
        ego: (trajectory: Waypoints(points: [(x: 0, y: 0), (x: 9, y: 9)], speed: 4)),
        sensors: [(name: "s", model: "{model}", position: (0, 0, 1.9), pitch: 3{errors})]"#
    ));
    let sim = Simulator::new(&s);
    assert_eq!(sim.firing().model, model);
    let mut stream = PcapStream::new(Vec::new(), 0, sim.firing(), 0.0).unwrap();
    let mut written = Vec::new();
    for k in 0..sim.frame_count() {
        let cycles = sim.firing().frame_cycles(k);
        let frame = sim.frame(k);
        let scan = &frame.scans[0];
        stream.add_scan(scan, cycles.end - cycles.start).unwrap();
        for i in 0..scan.len() {
            let t_us = (frame.time + f64::from(scan.time_offset[i])) * 1e6;
            written.push((
                t_us,
                scan.laser[i],
                scan.range[i],
                scan.azimuth[i],
                scan.intensity[i],
            ));
        }
    }
    let bytes = stream.finish().unwrap();
    let mut reader = PcapReader::new(&bytes).unwrap();
    let mut read = Vec::new();
    let decoder = Decoder::new(model);
    while let Some(d) = reader.next_datagram() {
        let packet = DataPacket::decode(d.payload).unwrap();
        assert_eq!(packet.product, model.product_id());
        decoder.returns(&packet, Default::default(), &mut read);
    }
    assert!(!reader.truncated() && reader.foreign() == 0);
    // Scenario time 0 is 2026-01-01 00:00 UTC: the top of an hour.
    assert_eq!(read.len(), written.len(), "{model}");
    assert!(written.len() > 20_000, "{model}: {}", written.len());
    let half_unit = model.distance_unit_m() / 2.0;
    for (r, w) in read.iter().zip(&written) {
        assert!((r.time_us - w.0).abs() < 0.6, "{} vs {}", r.time_us, w.0);
        assert_eq!(r.laser, w.1);
        assert!((f64::from(r.distance) - f64::from(w.2)).abs() <= half_unit + 1e-6);
        let da = (r.azimuth - w.3).abs();
        // Block azimuths are whole 0.01° (±0.005°); a firing's is interpolated from its
        // block's and the next (the last block's step extrapolated from the one before:
        // up to 0.005° + 0.81 · 0.01°).
        assert!(
            da.min(std::f32::consts::TAU - da).to_degrees() <= 0.0131 + jitter_deg,
            "{model}: {da}"
        );
        assert_eq!(f32::from(r.reflectivity), w.4.round());
    }
}

#[test]
fn the_bag_holds_a_cloud_per_sensor_and_frame_and_the_poses() {
    use dsgrid_sim::mcap_export::McapStream;
    let s = flat(1.9, "", "");
    let sim = Simulator::new(&s);
    let mut bag = McapStream::new(std::io::Cursor::new(Vec::new()), &sim).unwrap();
    let frame = sim.frame(0);
    bag.add_frame(&frame).unwrap();
    let bytes = bag.finish().unwrap().into_inner();
    // Read with Foxglove's MCAP reader.
    let mut topics = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(
            (
                m.channel.message_encoding.as_str(),
                schema.encoding.as_str()
            ),
            ("cdr", "ros2msg")
        );
        *topics.entry(m.channel.topic.clone()).or_insert(0) += 1;
        if m.channel.topic == "/s/points" {
            assert_eq!(schema.name, "sensor_msgs/msg/PointCloud2");
            // The cloud's bytes end with its points: 22 per return, then is_dense.
            assert!(m.data.len() > 22 * frame.scans[0].len());
            assert_eq!(*m.data.last().unwrap(), 1);
        }
    }
    let expected: std::collections::BTreeMap<String, i32> =
        [("/s/points", 1), ("/tf", 1), ("/tf_static", 1)]
            .map(|(t, n)| (t.to_string(), n))
            .into();
    assert_eq!(topics, expected);
}

#[test]
fn a_capture_reads_back_as_its_revolutions_and_bad_packets_are_named() {
    use dsgrid_formats::pcap::{PcapWriter, HEADERS};
    use dsgrid_formats::recording::{read_capture, ReadOptions};
    use dsgrid_sim::pcap_export::{endpoint, PcapStream};
    let s = scenario(
        r#"name: "t", duration: 0.3, world: (objects: [(name: "wall", shape: Box(center: (8, 2, 2), half_extents: (0.2, 6, 2)))]),
        ego: (trajectory: Stationary((x: 0, y: 0))), sensors: [(name: "s", position: (0, 0, 1.9))]"#,
    );
    let sim = Simulator::new(&s);
    let mut stream = PcapStream::new(Vec::new(), 0, sim.firing(), 0.0).unwrap();
    let mut counts = Vec::new();
    for k in 0..sim.frame_count() {
        let c = sim.firing().frame_cycles(k);
        let scan = sim.frame(k).scans.remove(0);
        counts.push(scan.len());
        stream.add_scan(&scan, c.end - c.start).unwrap();
    }
    let bytes = stream.finish().unwrap();
    let capture = read_capture(&bytes, &ReadOptions::default()).unwrap();
    let read: Vec<usize> = capture.scans.iter().map(Vec::len).collect();
    // One scan per simulated revolution; the first cycle of a turn fires within 0.2° of the
    // front, so its lasers may decode on either side of the cut (azimuths are whole 0.01°):
    // a turn may gain or lose up to one cycle's 16 returns, and the last may spill into a
    // short tail.
    assert_eq!(read.iter().sum::<usize>(), counts.iter().sum::<usize>());
    assert!(
        read.len() == counts.len() || (read.len() == counts.len() + 1 && read[counts.len()] <= 16),
        "{read:?}"
    );
    for (r, c) in read.iter().zip(&counts) {
        assert!(r.abs_diff(*c) <= 16, "{read:?} vs {counts:?}");
    }
    assert_eq!(
        (capture.foreign, capture.position_packets, capture.truncated),
        (0, 0, false)
    );
    // Another sensor's packets are left out by its address.
    assert!(read_capture(
        &bytes,
        &ReadOptions {
            source: Some([192, 168, 1, 202]),
            ..Default::default()
        }
    )
    .unwrap()
    .scans
    .is_empty());
    // A datagram to another port and a position packet are counted, a cut-off record too.
    let mut w = PcapWriter::new(Vec::new()).unwrap();
    w.write_udp(1, &endpoint(0), 9999, &[0; 10]).unwrap();
    w.write_udp(2, &endpoint(0), 8308, &[0; 512]).unwrap();
    let mut extra = w.finish().unwrap();
    extra.extend_from_slice(&bytes[24..]);
    extra.extend_from_slice(&bytes[24..24 + 100]);
    let c = read_capture(&extra, &ReadOptions::default()).unwrap();
    assert_eq!((c.foreign, c.position_packets, c.truncated), (1, 1, true));
    // A corrupt block flag in the third data packet: named by record and byte.
    let mut bad = bytes.clone();
    let record = 24 + 2 * (16 + HEADERS + 1206);
    let at = record + 16 + HEADERS + 3 * 100;
    bad[at] = 0;
    let strict = ReadOptions {
        strict: true,
        ..Default::default()
    };
    let e = read_capture(&bad, &strict).unwrap_err().to_string();
    assert_eq!(
        e,
        format!("packet 2 (byte {at}): block 3 (byte 300) does not start with the flag 0xFFEE")
    );
    // Read as VeloView reads it: the packet skipped and counted, its reason kept, the
    // rest decoded (one packet's returns fewer).
    let lenient = read_capture(&bad, &ReadOptions::default()).unwrap();
    assert_eq!((lenient.corrupt, lenient.packets), (1, capture.packets - 1));
    assert_eq!(lenient.skipped[0].offset, at);
    assert!(lenient.summary().iter().any(|l| l.contains("1 corrupt")));
    let returns =
        |c: &dsgrid_formats::recording::Capture| c.scans.iter().map(Vec::len).sum::<usize>();
    assert!(returns(&lenient) < returns(&capture));
    assert_eq!(capture.model, dsgrid_formats::velodyne::Model::Vlp16);
}

#[test]
fn the_32_laser_models_fire_their_manuals_lasers_from_their_origins() {
    for (model, cycle_us, columns, step_us) in [
        (Model::Hdl32e, 46.08, 2171, 1.152),
        (Model::Vlp32c, 55.296, 1809, 2.304),
    ] {
        let h = 1.9f32;
        let s = flat(h, &format!(r#", model: "{model}""#), "");
        let scan = Simulator::new(&s).frame(0).scans.remove(0);
        let firing = Firing::of(model, 10.0);
        assert_eq!(firing.lasers(), 32);
        assert!((firing.cycle_s() * 1e6 - cycle_us).abs() < 1e-9);
        assert_eq!(firing.frame_cycles(0).count(), columns, "{model}");
        let lasers = model.lasers();
        let mut per_laser = [0usize; 32];
        for i in 0..scan.len() {
            let k = scan.laser[i] as usize;
            let l = lasers[k];
            let el = l.elevation_deg.to_radians();
            assert!(el < 0.0, "{model}: laser {k} upward on open ground");
            let expected = (h + l.vertical_offset_m) / (-el).sin();
            assert!((scan.range[i] - expected).abs() < 1e-3, "{model} laser {k}");
            assert!(scan.points_in_world[i].z.abs() < 1e-3);
            // The point lies along the laser's direction from its origin.
            let p = scan.points_in_sensor[i];
            let az = p.y.atan2(p.x).rem_euclid(std::f32::consts::TAU);
            let d = (az - scan.azimuth[i]).abs();
            assert!(d.min(std::f32::consts::TAU - d) < 1e-4);
            assert_eq!(u16::from(scan.ring[i]), model.ring(k));
            per_laser[k] += 1;
        }
        // Every downward laser within 100 m returns once per column.
        for (k, l) in lasers.iter().enumerate() {
            let reach = (h + l.vertical_offset_m) / (-l.elevation_deg.to_radians()).sin();
            let in_range = l.elevation_deg < 0.0 && reach <= 100.0;
            assert_eq!(
                per_laser[k],
                if in_range { columns } else { 0 },
                "{model} {k}"
            );
        }
        // Consecutive lasers of a column fire at the manual's spacing: the HDL-32E's one
        // after the other, the VLP-32C's in pairs.
        let slot = |laser: usize| match model {
            Model::Vlp32c => laser / 2,
            _ => laser,
        } as f64;
        let lasers_of_col0: Vec<usize> = (0..scan.len()).filter(|&i| scan.column[i] == 0).collect();
        assert!(lasers_of_col0.len() > 10);
        for w in lasers_of_col0.windows(2) {
            let (a, b) = (scan.laser[w[0]] as usize, scan.laser[w[1]] as usize);
            let dt = f64::from(scan.time_offset[w[1]] - scan.time_offset[w[0]]);
            let expected = (slot(b) - slot(a)) * step_us * 1e-6;
            assert!((dt - expected).abs() < 1e-9, "{model}: lasers {a}, {b}");
        }
    }
}

#[test]
fn an_unknown_model_is_refused_naming_the_known_ones() {
    let text = r#"Scenario(name: "t", duration: 0.1, ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", model: "HDL-64E", position: (0, 0, 1.9))])"#;
    let e = Scenario::from_bytes(text.as_bytes(), "t.ron")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown Velodyne model `HDL-64E`")
            && e.contains("VLP-16, HDL-32E, VLP-32C")
            && e.contains("t.ron:2"),
        "{e}"
    );
}
