//! HBOF on simulated data: a box moving at 3 m/s is tracked; invariants and determinism.

use dsgrid_eval::bridge;
use dsgrid_eval::dynamic::{cells_in_polygon, DynamicMapper};
use dsgrid_fusion::dogm::DogmParams;
use dsgrid_fusion::hbof::{Hbof, HbofParams};
use dsgrid_fusion::tracker::Tracker;
use dsgrid_fusion::trackers::TrackerSpec;
use dsgrid_fusion::{GridGeometry, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

/// The box scenario; `skew` as the sensors' setting.
fn box_scenario(skew: bool) -> Scenario {
    let text = r#"Scenario(name: "box3", duration: 2.0, seed: 3,
        movers: [(name: "box", shape: Box(center: (0, 0, 0.5), half_extents: (0.25, 0.25, 0.5)),
                  trajectory: Velocity(start: (x: 4.0, y: 3.0), vx: Constant(3.0), vy: Constant(0.0)))],
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "l", position: (1.2, 0.7, 1.9), pitch: 4, yaw: 20, skew: SKEW),
                  (name: "r", position: (1.2, -0.7, 1.9), pitch: 4, yaw: -20, skew: SKEW)])"#;
    let text = text.replace("SKEW", if skew { "true" } else { "false" });
    Scenario::from_bytes(text.as_bytes(), "box3.ron").unwrap()
}

fn run(threads: usize, params: HbofParams, skew: bool) -> (Vec<Option<[f64; 2]>>, DynamicMapper) {
    let s = box_scenario(skew);
    let sim = Simulator::new(&s);
    let g = GridGeometry::centered(10.0, 0.0, 30.0, 30.0, 0.1);
    let mut config = PipelineConfig::default();
    config.sensor_model.free_space = Some(Default::default());
    let mut mapper = DynamicMapper::new(&config, TrackerSpec::Hbof(params), g, 0.1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut estimates = Vec::new();
    pool.install(|| {
        for k in 0..sim.frame_count() {
            let f = sim.frame(k);
            let scans = bridge::estimated_scans(&f);
            mapper.add_frame(&scans);
            let cells = cells_in_polygon(&f.movers[0].footprint, &g);
            let v = mapper.tracker().velocity_of(&cells);
            estimates.push(v.map(|v| v.0));
        }
    });
    (estimates, mapper)
}

/// The HBOF behind a tracker these tests made from HBOF parameters.
fn hbof(t: &dyn Tracker) -> &Hbof {
    t.as_any()
        .downcast_ref::<dsgrid_fusion::hbof::Hbof>()
        .expect("an HBOF")
}

#[test]
fn a_box_at_3_mps_is_tracked_within_half_a_metre_per_second_after_one_second() {
    let params = HbofParams {
        particles: 40_000,
        seed: 1,
        ..Default::default()
    };
    // With the world frozen at the frame time (skew off) the box is tracked within
    // 0.5 m/s from 1 s on. With skew (the default) its points are fired along the 0.1 s
    // sweep while the tracker takes them at the frame time, and the estimate settles a
    // frame later (measured: 0.51 m/s at 1.0 s, 0.33 at 1.1 s).
    let (frozen, _) = run(2, params, false);
    let (est, mapper) = run(2, params, true);
    for (series, from) in [(&frozen, 10), (&est, 11)] {
        for (k, e) in series.iter().enumerate().skip(from) {
            let v = e.unwrap_or_else(|| panic!("frame {k}: no particles on the box"));
            let err = ((v[0] - 3.0).powi(2) + v[1].powi(2)).sqrt();
            assert!(err < 0.5, "frame {k}: estimate {v:?}, error {err:.2} m/s");
        }
    }
    // The particle total stays N.
    assert_eq!(hbof(mapper.tracker()).particles().len(), 40_000);
    // p_occ0 + p_emp0 + Σw = 1 in every cell.
    let g = *mapper.tracker().geometry();
    for c in 0..g.len() {
        let (o, e) = mapper.tracker().static_part(c);
        let sum = o + e + mapper.tracker().dynamic_mass(c);
        assert!((sum - 1.0).abs() < 1e-3, "cell {c}: {sum}");
    }
}

#[test]
fn tracking_is_identical_for_any_thread_count() {
    for cross_punishment in [false, true] {
        let params = HbofParams {
            particles: 10_000,
            cross_punishment,
            seed: 5,
            ..Default::default()
        };
        let (a, ma) = run(1, params, true);
        let (b, mb) = run(3, params, true);
        assert_eq!(a, b, "cross-punishment {cross_punishment}");
        assert_eq!(
            hbof(ma.tracker()).particles(),
            hbof(mb.tracker()).particles()
        );
    }
}

#[test]
fn trackers_sharing_one_grid_are_those_run_alone() {
    // Three variants on one simulation and one grid, as cross_punishment and step_response
    // run them, against each on a mapper of its own: bit for bit.
    let variants: Vec<HbofParams> = [(false, 0), (true, 0), (true, 1)]
        .iter()
        .map(|&(cross_punishment, lose)| HbofParams {
            particles: 8_000,
            cross_punishment,
            punish_mode: if lose == 1 {
                dsgrid_fusion::hbof::PunishMode::Lose
            } else {
                dsgrid_fusion::hbof::PunishMode::Reshape
            },
            seed: 9,
            ..Default::default()
        })
        .collect();
    let s = box_scenario(true);
    let sim = Simulator::new(&s);
    let g = GridGeometry::centered(10.0, 0.0, 30.0, 30.0, 0.1);
    let config = PipelineConfig::default();
    let specs: Vec<TrackerSpec> = variants.iter().map(|&v| TrackerSpec::Hbof(v)).collect();
    let mut shared = DynamicMapper::from_specs(&config, &specs, g, 0.1);
    let mut alone: Vec<DynamicMapper> = specs
        .iter()
        .map(|&v| DynamicMapper::new(&config, v, g, 0.1))
        .collect();
    for k in 0..12 {
        let scans = bridge::estimated_scans(&sim.frame(k));
        shared.add_frame(&scans);
        for m in &mut alone {
            m.add_frame(&scans);
        }
    }
    for (t, m) in shared.trackers.iter().zip(&alone) {
        assert_eq!(hbof(t.as_ref()).particles(), hbof(m.tracker()).particles());
        assert_eq!(hbof(t.as_ref()).stats(), hbof(m.tracker()).stats());
        assert_eq!(t.moving_cells(), m.tracker().moving_cells());
    }
    // The variants differ (else the comparison proves nothing).
    assert_ne!(
        hbof(shared.trackers[0].as_ref()).particles(),
        hbof(shared.trackers[1].as_ref()).particles()
    );
    assert_ne!(
        hbof(shared.trackers[1].as_ref()).particles(),
        hbof(shared.trackers[2].as_ref()).particles()
    );
    assert!((0..g.len()).all(|i| shared.grid().mass_at(i) == alone[2].grid().mass_at(i)));
}

#[test]
fn bundled_tracker_configs_parse_and_bad_ones_name_the_field() {
    use dsgrid_eval::drive::tracking::{TrackingConfig, BUNDLED_CONFIGS};
    for (id, _) in BUNDLED_CONFIGS {
        let c = TrackingConfig::bundled(id).unwrap();
        assert!(c.hbof.particles >= 10_000, "{id}");
    }
    assert_eq!(TrackingConfig::bundled("step_response").unwrap().runs, 100);
    let e = TrackingConfig::from_str("TrackingConfig(hbof: (particls: 5))", "x.ron")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("x.ron:1:") && e.contains("particls"), "{e}");
    let e = TrackingConfig::from_str("TrackingConfig(hbof: (t_max: -1.0))", "x.ron")
        .unwrap_err()
        .to_string();
    assert!(e.contains("hbof.t_max"), "{e}");
    let e = TrackingConfig::from_str("TrackingConfig(grid: (size_x: 0.0))", "x.ron")
        .unwrap_err()
        .to_string();
    assert!(e.contains("grid.size_x"), "{e}");
    // The grid is written as the pipeline's; the old tuples are refused by name.
    let e = TrackingConfig::from_str("TrackingConfig(grid_size: (20.0, 10.0))", "x.ron")
        .unwrap_err()
        .to_string();
    assert!(e.contains("grid_size"), "{e}");
    // Which tracker runs, and its section.
    let c = TrackingConfig::from_str(
        "TrackingConfig(tracker: Hbof, hbof: (particles: 1234), grid: (resolution: 0.2, size_x: 8.0, size_y: 6.0, center_x: 1.0, center_y: -2.0))",
        "x.ron",
    )
    .unwrap();
    assert_eq!(c.spec().particles(), 1234);
    assert_eq!(
        c.spec(),
        TrackerSpec::Hbof(HbofParams {
            particles: 1234,
            ..Default::default()
        })
    );
    assert_eq!(
        c.geometry(),
        GridGeometry::centered(1.0, -2.0, 8.0, 6.0, 0.2)
    );
    let e = TrackingConfig::from_str("TrackingConfig(tracker: Kalman)", "x.ron")
        .unwrap_err()
        .to_string();
    assert!(e.contains("Kalman"), "{e}");
    // The DS-DOGM: its own section, built as the tracker named, its rules checked.
    let c = TrackingConfig::from_str(
        "TrackingConfig(tracker: Dogm, dogm: (particles: 5000, newborn_particles: 500), grid: (resolution: 0.2, size_x: 8.0, size_y: 6.0))",
        "x.ron",
    )
    .unwrap();
    let dogm = DogmParams {
        particles: 5000,
        newborn_particles: 500,
        ..Default::default()
    };
    assert_eq!(c.spec(), TrackerSpec::Dogm(dogm));
    assert_eq!(c.spec().particles(), 5500);
    assert_eq!(c.spec().build(c.geometry()).name(), "dogm");
    for (field, value) in [
        ("persistence", "0.0"),
        ("birth_probability", "1.0"),
        ("free_discount", "NaN"),
        ("velocity_noise", "-1.0"),
        ("static_discount", "inf"),
    ] {
        let e = TrackingConfig::from_str(
            &format!("TrackingConfig(tracker: Dogm, dogm: ({field}: {value}))"),
            "x.ron",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(&format!("dogm.{field}")), "{e}");
    }
}
