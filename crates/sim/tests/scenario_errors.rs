//! One test per class of scenario error: each is a message naming the file and the position
//! or field path, never a panic.

use dsgrid_sim::{Scenario, ScenarioError};
use proptest::prelude::*;

const VALID: &str = r#"Scenario(
    name: "ok",
    duration: 1.0,
    world: (objects: [(name: "house", shape: Box(center: (10, 0, 2), half_extents: (2, 2, 2)))]),
    movers: [(name: "walker", shape: Cylinder(base: (0, 0, 0), radius: 0.3, height: 1.8),
              trajectory: Waypoints(points: [(x: 5, y: -3), (x: 5, y: 3)], speed: 1.0))],
    ego: (trajectory: Stationary((x: 0, y: 0))),
    sensors: [(name: "lidar", position: (0, 0, 1.9))],
)"#;

fn load(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_bytes(text.as_bytes(), "scene.ron")
}

/// The error message of an invalid scenario.
fn error(text: &str) -> String {
    match load(text) {
        Ok(_) => panic!("accepted an invalid scenario:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn with(from: &str, to: &str) -> String {
    assert!(VALID.contains(from), "{from}");
    VALID.replacen(from, to, 1)
}

#[test]
fn the_reference_scenario_is_valid() {
    let s = load(VALID).unwrap();
    assert_eq!(s.sensors[0].rotation_hz, 10.0);
    assert_eq!(s.sensors[0].range_noise_std, 0.0035);
    assert_eq!(s.sensors[0].min_range, 0.5);
    assert_eq!(
        s.sensors[0].errors,
        Some(dsgrid_sim::scenario::SensorErrors::default())
    );
    assert_eq!(s.frame_count(), 10);
}

#[test]
fn syntax_error_names_file_line_and_column() {
    let e = error(&with("duration: 1.0,", "duration: 1.0"));
    assert!(e.starts_with("scene.ron:4:5:"), "{e}");
    assert!(e.to_lowercase().contains("expected"), "{e}");
}

#[test]
fn unknown_field_is_rejected_with_the_expected_names() {
    let e = error(&with(
        "position: (0, 0, 1.9)",
        "position: (0, 0, 1.9), rotaton_hz: 10",
    ));
    assert!(e.starts_with("scene.ron:8:"), "{e}");
    assert!(e.contains("rotaton_hz") && e.contains("rotation_hz"), "{e}");
}

#[test]
fn negative_and_zero_sizes() {
    let e = error(&with("half_extents: (2, 2, 2)", "half_extents: (2, -1, 2)"));
    assert!(
        e.contains("world.objects[0].shape.half_extents.y: expected a size > 0, found -1"),
        "{e}"
    );
    let e = error(&with("radius: 0.3", "radius: 0"));
    assert!(
        e.contains("movers[0].shape.radius: expected a size > 0"),
        "{e}"
    );
}

#[test]
fn rotation_rate_outside_5_to_20_hz() {
    let e = error(&with(
        "position: (0, 0, 1.9)",
        "position: (0, 0, 1.9), rotation_hz: 25",
    ));
    assert!(
        e.contains("sensors[0].rotation_hz: expected a rotation rate in [5, 20] Hz"),
        "{e}"
    );
    // Beyond single precision: the infinity is explained, as in every scenario field.
    let e = error(&with(
        "position: (0, 0, 1.9)",
        "position: (0, 0, 1.9), rotation_hz: 1e308",
    ));
    assert!(
        e.contains("rotation_hz: expected a rotation rate in [5, 20] Hz (VLP-16), found inf (this field is single precision"),
        "{e}"
    );
}

#[test]
fn sensor_below_the_ground() {
    let e = error(&with("position: (0, 0, 1.9)", "position: (0, 0, -0.5)"));
    assert!(
        e.contains("sensors[0].position.z: a sensor must be above the ground"),
        "{e}"
    );
}

#[test]
fn mover_starting_inside_a_static_object() {
    let e = error(&with(
        "(x: 5, y: -3), (x: 5, y: 3)",
        "(x: 10, y: 0), (x: 5, y: 3)",
    ));
    assert!(
        e.contains("movers[0].trajectory: mover \"walker\" overlaps static object \"house\" (world.objects[0]) at t = 0 s"),
        "{e}"
    );
}

/// Issue 10: the geometric rules look at the whole run, not only at t = 0.
#[test]
fn geometry_is_checked_over_the_whole_run() {
    // The walker reaches the house after 4 s of a 6 s run.
    let e = error(
        &with("(x: 5, y: -3), (x: 5, y: 3)", "(x: 3, y: 0), (x: 12, y: 0)")
            .replace("duration: 1.0", "duration: 6.0"),
    );
    assert!(
        e.contains(
            "mover \"walker\" overlaps static object \"house\" (world.objects[0]) at t = 4."
        ),
        "{e}"
    );
    // The ego drives into the house.
    let e = error(
        &with(
            "Stationary((x: 0, y: 0))",
            "Waypoints(points: [(x: 0, y: 1), (x: 20, y: 0)], speed: 5)",
        )
        .replace("duration: 1.0", "duration: 4.0")
        .replace(
            "(x: 5, y: -3), (x: 5, y: 3)",
            "(x: -5, y: -3), (x: -5, y: 3)",
        ),
    );
    assert!(
        e.contains("ego.trajectory: the ego drives through static object \"house\"")
            && e.contains("sensors[0].position: the sensor is inside static object \"house\""),
        "{e}"
    );
    // A mover walks through the stationary rig's sensor.
    let e = error(
        &with("(x: 5, y: -3), (x: 5, y: 3)", "(x: 0, y: -3), (x: 0, y: 3)")
            .replace("duration: 1.0", "duration: 4.0")
            .replace("(0, 0, 1.9)", "(0, 0, 1.0)"),
    );
    assert!(
        e.contains(
            "sensors[0].position: the sensor is inside mover \"walker\" (movers[0]) at t = 2."
        ) && e.contains("ego.trajectory: the ego drives through mover \"walker\""),
        "{e}"
    );
    // Roll from lateral acceleration in a tight turn puts a low side sensor under ground.
    let e = error(
        &with(
            "Stationary((x: 0, y: 0))",
            "Waypoints(points: [(x: -20, y: -20), (x: -20, y: -10), (x: -30, y: -10)], speed: 8, turn_radius: 3)",
        )
        .replace("duration: 1.0", "duration: 3.0")
        .replace("position: (0, 0, 1.9)", "position: (0, -1.5, 0.05)")
        .replace(
            "ego: (trajectory:",
            "ego: (attitude: LateralAcceleration(gain: 2, max: 20), trajectory:",
        ),
    );
    assert!(
        e.contains(
            "sensors[0].position: the ego's roll and pitch put the sensor below the ground at t = "
        ),
        "{e}"
    );
}

#[test]
fn duplicate_names() {
    let e = error(&with("name: \"walker\"", "name: \"house\""));
    assert!(
        e.contains(
            "movers[0].name: duplicate name \"house\" (first used at world.objects[0].name)"
        ),
        "{e}"
    );
}

#[test]
fn every_violation_is_reported_at_once() {
    let text = with("radius: 0.3", "radius: -1").replace("duration: 1.0", "duration: -2");
    let e = error(&text);
    assert!(
        e.contains("duration:") && e.contains("movers[0].shape.radius"),
        "{e}"
    );
}

#[test]
fn empty_binary_and_non_utf8_files() {
    assert!(error("").contains("empty file"));
    assert!(error("  \n\t ").contains("empty file"));
    let e = Scenario::from_bytes(&[0x53, 0xff, 0xfe, 0x00, 0x01], "blob.bin")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("blob.bin: not a text file"), "{e}");
    let e = Scenario::from_bytes(b"\x00\x01\x02\x03", "zeros.bin")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("zeros.bin:1:1:"), "{e}");
}

#[test]
fn huge_numbers_nan_and_infinity() {
    let e = error(&with("duration: 1.0", "duration: 1e400"));
    assert!(e.contains("duration"), "{e}");
    let e = error(&with("center: (10, 0, 2)", "center: (1e30, 0, 2)"));
    assert!(
        e.contains("world.objects[0].shape.center.x: expected a magnitude of at most"),
        "{e}"
    );
    let e = error(&with("center: (10, 0, 2)", "center: (NaN, 0, 2)"));
    assert!(
        e.contains("center.x: expected a finite number, found NaN"),
        "{e}"
    );
    let e = error(&with("speed: 1.0", "speed: inf"));
    assert!(e.contains("movers[0].trajectory.speed"), "{e}");
    let e = error(&with(
        "name: \"ok\",",
        "name: \"ok\", seed: 99999999999999999999999,",
    ));
    assert!(e.starts_with("scene.ron:2:"), "{e}");
}

/// Issue 30: a finite time beyond the limit says the limit; a reversal says no radius works;
/// a single-precision field given a number beyond its range says so.
#[test]
fn messages_name_the_limit_and_what_to_do() {
    let e = error(&with(
        "duration: 1.0,",
        "duration: 1.0, start_time: 1000000,",
    ));
    assert!(
        e.contains("start_time: expected a time within ±86400 s (a day) of t = 0, found 1000000"),
        "{e}"
    );
    let e = error(&with(
        "(x: 5, y: -3), (x: 5, y: 3)], speed: 1.0",
        "(x: 5, y: -3), (x: 5, y: 3)], speed: 1.0, depart: -1e6",
    ));
    assert!(
        e.contains("trajectory.depart: expected a time within ±86400 s") && e.contains("-1000000"),
        "{e}"
    );
    let e = error(&with(
        "(x: 5, y: -3), (x: 5, y: 3)], speed: 1.0",
        "(x: 5, y: -3), (x: 5, y: 5), (x: 5, y: -3)], speed: 1.0, turn_radius: 1.0",
    ));
    assert!(
        e.contains("turn_radius: waypoint 1 turns the path straight back (180°): no arc of any radius rounds a reversal"),
        "{e}"
    );
    assert!(!e.contains("e16") && !e.contains("0000000"), "{e}");
    let e = error(&with("center: (10, 0, 2)", "center: (1e308, 0, 2)"));
    assert!(
        e.contains("center.x: expected a finite number of magnitude at most")
            && e.contains("single precision")
            && e.contains("1e308"),
        "{e}"
    );
}

#[test]
fn waypoint_rules() {
    let e = error(&with("(x: 5, y: -3), (x: 5, y: 3)", "(x: 5, y: -3)"));
    assert!(
        e.contains("movers[0].trajectory.points: expected at least 2 waypoints"),
        "{e}"
    );
    let e = error(&with(
        "(x: 5, y: -3), (x: 5, y: 3)",
        "(x: 5, y: -3), (x: 5, y: -3)",
    ));
    assert!(e.contains("points[1]: expected a waypoint distinct"), "{e}");
    let e = error(&with(
        "(x: 5, y: -3), (x: 5, y: 3)], speed: 1.0",
        "(x: 5, y: -3), (x: 5, y: 3), (x: 6, y: 3)], speed: 1.0, turn_radius: 4.0",
    ));
    assert!(
        e.contains("movers[0].trajectory.turn_radius: the arcs rounding waypoints"),
        "{e}"
    );
}

#[test]
fn sensors_share_one_rotation_rate_and_ranges_are_ordered() {
    let e = error(&with(
        "sensors: [(name: \"lidar\", position: (0, 0, 1.9))]",
        "sensors: [(name: \"a\", position: (0, 0, 1.9)), (name: \"b\", position: (0, 1, 1.9), rotation_hz: 20, min_range: 5, max_range: 2)]",
    ));
    assert!(
        e.contains("sensors[1].rotation_hz: all sensors share one rotation rate"),
        "{e}"
    );
    assert!(
        e.contains("sensors[1].max_range: expected a range in (min_range = 5"),
        "{e}"
    );
    let e = error(&with(
        "sensors: [(name: \"lidar\", position: (0, 0, 1.9))]",
        "sensors: []",
    ));
    assert!(e.contains("sensors: expected at least one sensor"), "{e}");
}

#[test]
fn a_sensor_inside_an_object() {
    let e = error(&with(
        "Stationary((x: 0, y: 0))",
        "Stationary((x: 10, y: 0))",
    ));
    assert!(
        e.contains("sensors[0].position: the sensor is inside static object \"house\" (world.objects[0]) at t = 0 s"),
        "{e}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed), ..ProptestConfig::default() })]

    /// Arbitrary bytes never panic.
    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = Scenario::from_bytes(&bytes, "fuzz.ron");
    }

    /// Mutating one number of a valid file to anything never panics, and whatever is
    /// accepted simulates without panicking or producing NaN.
    #[test]
    fn mutated_numbers_never_panic(pos in 0usize..40, value in prop_oneof![
        Just("NaN".to_string()), Just("-inf".to_string()), Just("1e38".to_string()),
        Just("-0".to_string()), Just("0".to_string()), (-1e6f64..1e6).prop_map(|v| format!("{v}")),
    ]) {
        let spans: Vec<(usize, usize)> = {
            let b = VALID.as_bytes();
            let mut out = Vec::new();
            let mut i = 0;
            while i < b.len() {
                if b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric()) {
                    let j = (i..b.len()).find(|&j| !(b[j].is_ascii_digit() || b[j] == b'.')).unwrap_or(b.len());
                    out.push((i, j));
                    i = j;
                } else {
                    i += 1;
                }
            }
            out
        };
        let (a, b) = spans[pos % spans.len()];
        let text = format!("{}{}{}", &VALID[..a], value, &VALID[b..]);
        if let Ok(s) = Scenario::from_bytes(text.as_bytes(), "m.ron") {
            let sim = dsgrid_sim::Simulator::new(&s);
            let f = sim.frame(sim.frame_count() - 1);
            for scan in &f.scans {
                prop_assert!(scan.points_in_world.iter().all(|p| p.coords.iter().all(|v| v.is_finite())));
            }
        }
    }
}

/// Issue 10: a field that failed its own rule is not used by a later rule (no bogus second
/// error, no panic), and numbers print readably.
#[test]
fn failed_fields_are_not_reused_and_numbers_read_well() {
    for start in ["NaN", "inf", "1e308", "-1e308"] {
        let text = with(
            "duration: 1.0,",
            &format!("duration: 1.0, start_time: {start},"),
        );
        let e = error(&text);
        assert!(
            e.contains("start_time: expected a time within ±86400 s (a day) of t = 0, found"),
            "{e}"
        );
        assert_eq!(e.matches("\n  - ").count(), 1, "one error only: {e}");
        assert!(e.len() < 200, "{e}");
    }
    let e = error(&with(
        "sensors: [(name: \"lidar\", position: (0, 0, 1.9))]",
        "sensors: [(name: \"a\", position: (0, 0, 1.9), rotation_hz: NaN, min_range: NaN), (name: \"b\", position: (0, 0, 1.5), rotation_hz: NaN)]",
    ));
    assert!(!e.contains("expected NaN"), "{e}");
    assert!(!e.contains("share one rotation rate"), "{e}");
    assert!(
        e.contains("sensors[0].min_range: expected a range in [0, 100] m, found NaN")
            && !e.contains("max_range"),
        "{e}"
    );
    let e = error(&with(
        "half_extents: (2, 2, 2)",
        "half_extents: (1e20, 2, 2)",
    ));
    assert!(e.contains("found 1e20") && e.len() < 200, "{e}");
    let e = error(&VALID.replace("duration: 1.0,", "duration: 1.0, seed: 7.5,"));
    assert!(e.contains("this field takes a whole number"), "{e}");
    let bom = format!("\u{feff}{VALID}");
    assert!(load(&bom).is_ok());
}

/// The README's scenario example is a scenario `dsgrid check` accepts, and optional fields
/// may be written with or without `Some(…)`.
#[test]
fn the_readme_example_loads_and_optionals_need_no_some() {
    let readme = include_str!("../../../README.md");
    let start = readme
        .find("## Scenario format")
        .expect("the README's scenario section");
    let block = &readme[start..];
    let open = block.find("```ron\n").expect("a ron block") + "```ron\n".len();
    let text = &block[open..open + block[open..].find("```").unwrap()];
    let s = Scenario::from_bytes(text.as_bytes(), "README.md").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.name, "demo");
    assert!(s.world.ground.relief.is_some() && !s.world.ground.curbs.is_empty());
    for speed in ["1.2", "Some(1.2)"] {
        let t = format!(
            r#"Scenario(name: "t", duration: 0.2,
            ego: (trajectory: Waypoints(points: [(x: 0, y: 0), (x: 5, y: 0, speed: {speed})], speed: 1)),
            sensors: [(name: "s", position: (0, 0, 1.9))])"#
        );
        let s =
            Scenario::from_bytes(t.as_bytes(), "t.ron").unwrap_or_else(|e| panic!("{speed}: {e}"));
        // The resolved scenario written back reads back the same.
        let again = Scenario::from_bytes(s.to_ron().as_bytes(), "again.ron").unwrap();
        assert_eq!(again, s);
    }
}

#[test]
fn an_error_models_field_out_of_bounds_is_named_and_the_rest_keep_their_defaults() {
    let e = error(&with(
        r#"position: (0, 0, 1.9))"#,
        r#"position: (0, 0, 1.9), errors: Some((pattern_m: -0.01)))"#,
    ));
    assert!(
        e.contains("sensors[0].errors.pattern_m") && e.contains("expected a pattern spread"),
        "{e}"
    );
    let e = error(&with(
        r#"position: (0, 0, 1.9))"#,
        r#"position: (0, 0, 1.9), errors: Some((detection_power: inf)))"#,
    ));
    assert!(e.contains("sensors[0].errors.detection_power"), "{e}");
    let s = load(&with(
        r#"position: (0, 0, 1.9))"#,
        r#"position: (0, 0, 1.9), errors: Some((unit_seed: 7, mixing_length_m: 0.5)))"#,
    ))
    .unwrap();
    let e = s.sensors[0].errors.as_ref().unwrap();
    assert_eq!((e.unit_seed, e.mixing_length_m), (7, 0.5));
    assert_eq!(
        e.pattern_m,
        dsgrid_sim::scenario::SensorErrors::default().pattern_m
    );
    let s = load(&with(
        r#"position: (0, 0, 1.9))"#,
        r#"position: (0, 0, 1.9), errors: None)"#,
    ))
    .unwrap();
    assert_eq!(s.sensors[0].errors, None);
}

/// Issue 30: every float field of a scenario refuses NaN and ±∞ with an error naming it:
/// bundled scenarios that between them write every kind of field (a static world with
/// relief and curbs, movers on waypoints and velocity profiles, a sensor error model) are
/// written out as RON, each float value replaced in turn, and read back.
#[test]
fn every_float_field_refuses_nan_and_infinities() {
    use dsgrid_io::syntax::{float_fields, with_float};
    let mut wrong = Vec::new();
    let mut walked = 0;
    for name in ["urban_static", "traffic", "sim_to_real", "step_response"] {
        let path = format!("{}/../../scenarios/{name}.ron", env!("CARGO_MANIFEST_DIR"));
        let s = Scenario::load(std::path::Path::new(&path)).unwrap();
        let text = ron::ser::to_string_pretty(&s, ron::ser::PrettyConfig::default()).unwrap();
        assert!(load(&text).is_ok(), "{name} does not read back");
        for f in float_fields(&text) {
            walked += 1;
            for bad in ["NaN", "inf", "-inf"] {
                match load(&with_float(&text, &f, bad)) {
                    Ok(_) => wrong.push(format!("{name}: {}: {bad} accepted", f.field)),
                    Err(e) if !e.to_string().contains(&f.field) => {
                        wrong.push(format!("{name}: {}: {bad} refused by {e}", f.field))
                    }
                    Err(_) => {}
                }
            }
            // 1e308 is infinite in a single-precision field: wherever a message says
            // "found inf", it says why (issue 45: 15 fields did not).
            if let Err(e) = load(&with_float(&text, &f, "1e308")) {
                let e = e.to_string();
                if e.contains("found inf") && !e.contains("single precision") {
                    wrong.push(format!("{name}: {}: 1e308 refused by {e}", f.field));
                }
            }
        }
    }
    assert!(walked > 200, "{walked}");
    wrong.dedup();
    assert!(wrong.is_empty(), "{} cases: {wrong:#?}", wrong.len());
}

/// A field path sets one field of a resolved scenario: a mover's velocity step, a sensor's
/// pitch, a tuple element; a value the rules refuse is the scenario's own error.
#[test]
fn a_field_path_sets_one_field_of_a_scenario() {
    use dsgrid_io::field_path::set;
    let path = format!(
        "{}/../../scenarios/crossing.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    let s = Scenario::load(std::path::Path::new(&path)).unwrap();
    let text = ron::ser::to_string_pretty(&s, ron::ser::PrettyConfig::default()).unwrap();
    let t = set(&text, "movers[0].trajectory.vx.after", "7.5").unwrap();
    let t = set(&t, "sensors[1].pitch", "2.0").unwrap();
    let t = set(&t, "sensors[0].position[2]", "1.7").unwrap();
    let got = load(&t).unwrap();
    let mut want = s.clone();
    match &mut want.movers[0].trajectory {
        dsgrid_sim::scenario::Trajectory::Velocity { vx, .. } => {
            *vx = dsgrid_sim::scenario::Profile::Step {
                t0: 0.0,
                before: 0.0,
                after: 7.5,
            }
        }
        other => panic!("{other:?}"),
    }
    want.sensors[1].pitch = 2.0;
    want.sensors[0].position[2] = 1.7;
    assert_eq!(got, want);
    let e = error(&set(&text, "movers[0].trajectory.vx.after", "1000").unwrap());
    assert!(e.contains("movers[0].trajectory.vx.after"), "{e}");
    let e = set(&text, "movers[0].trajectory.vy.after", "1").unwrap_err();
    assert!(
        e.message
            .contains("movers[0].trajectory.vy is Constant(0.0)"),
        "{e}"
    );
}
