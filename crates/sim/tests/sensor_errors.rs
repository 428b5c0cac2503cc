//! The simulator's sensor error model against what it promises: fixed errors that repeat
//! every revolution and belong to the unit, white noise that does not repeat, weak echoes
//! lost, mixed points at depth edges closer than the mixing length and none at farther ones,
//! points placed at the azimuth the sensor reports.

use dsgrid_sim::{Frame, Scenario, Simulator};

fn scenario(body: &str) -> Scenario {
    let text = format!("Scenario({body})");
    Scenario::from_bytes(text.as_bytes(), "test.ron").unwrap_or_else(|e| panic!("{e}"))
}

/// A standing sensor 1.4 m up in a 7 m × 6 m room, `frames` revolutions, `sensor` appended
/// to its fields.
fn room(seed: u64, frames: usize, sensor: &str) -> Scenario {
    scenario(&format!(
        r#"name: "room", duration: {d}, seed: {seed},
        world: (objects: [
            (name: "n", shape: Box(center: (0, 3.2, 1.5), half_extents: (4, 0.2, 1.5))),
            (name: "s", shape: Box(center: (0, -3.2, 1.5), half_extents: (4, 0.2, 1.5))),
            (name: "e", shape: Box(center: (3.7, 0, 1.5), half_extents: (0.2, 3, 1.5))),
            (name: "w", shape: Box(center: (-3.7, 0, 1.5), half_extents: (0.2, 3, 1.5)))]),
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "lidar", position: (0, 0, 1.4){sensor})]"#,
        d = frames as f64 * 0.1
    ))
}

fn frames(s: &Scenario) -> Vec<Frame> {
    let sim = Simulator::new(s);
    (0..sim.frame_count()).map(|k| sim.frame(k)).collect()
}

/// Per (frame, laser, column), the range: the same rays in two runs of one scenario.
fn ranges(frames: &[Frame]) -> std::collections::HashMap<(usize, u8, u16), f32> {
    let mut out = std::collections::HashMap::new();
    for f in frames {
        let s = &f.scans[0];
        for i in 0..s.len() {
            out.insert((f.index, s.laser[i], s.column[i]), s.range[i]);
        }
    }
    out
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

/// Per (laser, column) on the walls, the residuals against the ideal sensor over the frames.
fn residuals(real: &[Frame], ideal: &[Frame]) -> Vec<Vec<f64>> {
    let (r, t) = (ranges(real), ranges(ideal));
    let mut cells = std::collections::BTreeMap::new();
    for ((k, laser, col), truth) in &t {
        // The walls only (the floor's grazing rings are noisier by design), away from the
        // corners' depth edges.
        if *laser % 2 == 0 || !(2.0..4.5).contains(truth) {
            continue;
        }
        if let Some(m) = r.get(&(*k, *laser, *col)) {
            cells
                .entry((*laser, *col))
                .or_insert_with(Vec::new)
                .push(f64::from(m - truth));
        }
    }
    cells
        .into_values()
        .filter(|v| v.len() == real.len())
        .collect()
}

#[test]
fn fixed_errors_repeat_every_revolution_and_belong_to_the_unit() {
    let n = 6;
    let ideal = frames(&room(1, n, ", range_noise_std: 0, errors: None"));
    let real = frames(&room(1, n, ""));
    let cells = residuals(&real, &ideal);
    assert!(cells.len() > 5000, "{}", cells.len());
    // Between revolutions: the white part, 3.5 mm + 1.25 mm/m at ~3.5 m, × √(1 + (0.4 tan θ)²)
    // at the walls' mostly moderate incidence: 7.9–9.5 mm.
    let mut spread: Vec<f64> = cells.iter().map(|c| mean_std(c).1).collect();
    spread.sort_by(f64::total_cmp);
    let white = spread[spread.len() / 2];
    assert!((0.0070..0.0095).contains(&white), "white {white}");
    // Per cell the mean over revolutions: the fixed part, bias (8.8 mm) and pattern
    // (7.5 mm): about 11.6 mm across cells, and most of the residual's variance.
    let means: Vec<f64> = cells.iter().map(|c| mean_std(c).0).collect();
    let fixed = mean_std(&means).1;
    assert!((0.008..0.015).contains(&fixed), "fixed {fixed}");
    let all: Vec<f64> = cells.iter().flatten().copied().collect();
    let total = mean_std(&all).1;
    let repeating = (fixed * fixed - white * white / n as f64) / (total * total);
    assert!(repeating > 0.5, "repeating share {repeating}");
    // Another seed draws new white noise but keeps the unit: the fixed part correlates.
    let other = frames(&room(2, n, ""));
    let unit2 = frames(&room(1, n, ", errors: Some((unit_seed: 2))"));
    let corr = |b: &[Frame]| {
        let c2 = residuals(b, &ideal);
        let m2: Vec<f64> = c2.iter().map(|c| mean_std(c).0).collect();
        let k = means.len().min(m2.len());
        let (a, b) = (&means[..k], &m2[..k]);
        let (ma, sa) = mean_std(a);
        let (mb, sb) = mean_std(b);
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - ma) * (y - mb))
            .sum::<f64>()
            / (k as f64 - 1.0)
            / (sa * sb)
    };
    let same_unit = corr(&other);
    let new_unit = corr(&unit2);
    assert!(same_unit > 0.8, "same unit {same_unit}");
    assert!(new_unit.abs() < 0.3, "other unit {new_unit}");
}

#[test]
fn weak_echoes_are_lost_where_the_ground_grazes_far_away() {
    // Open asphalt (12 %), the sensor 1.9 m up: the −7° ring meets it at 15.6 m (echo
    // 1.6 × the threshold: 95 % detected), the −5° ring at 22 m (1.16 ×: 69 %), the −3° ring
    // at 36 m (0.48 ×: under 1 %).
    let s = scenario(
        r#"name: "t", duration: 0.2, ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", position: (0, 0, 1.9))]"#,
    );
    let f = frames(&s);
    let columns = f[0].scans[0].column.iter().max().copied().unwrap_or(0) as f64 + 1.0;
    let share =
        |ring: u8| f[0].scans[0].ring.iter().filter(|&&r| r == ring).count() as f64 / columns;
    assert!(
        share(0) > 0.99 && share(4) > 0.9,
        "{} {}",
        share(0),
        share(4)
    );
    assert!((0.55..0.8).contains(&share(5)), "{}", share(5));
    assert!(share(6) < 0.05, "{}", share(6));
    let mut ideal = s.clone();
    ideal.sensors[0].errors = None;
    let g = frames(&ideal);
    let ideal_share = g[0].scans[0].ring.iter().filter(|&&r| r == 6).count() as f64 / columns;
    assert!(ideal_share > 0.99, "{ideal_share}");
}

/// A board 2 m ahead in front of a wall `behind` m further; the returns' x between the two
/// surfaces (more than 0.1 m from either), over `n` revolutions.
fn between(behind: f32, errors: &str, n: usize) -> usize {
    let wall = 2.0 + behind;
    let s = scenario(&format!(
        r#"name: "edge", duration: {d},
        world: (objects: [
            (name: "board", shape: Box(center: (2, 0, 1.5), half_extents: (0.01, 0.5, 1.5))),
            (name: "wall", shape: Box(center: ({w}, 0, 1.5), half_extents: (0.1, 6, 1.5)))]),
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", position: (0, 0, 1.4){errors})]"#,
        d = n as f64 * 0.1,
        w = wall + 0.1
    ));
    frames(&s)
        .iter()
        .map(|f| {
            let sc = &f.scans[0];
            (0..sc.len())
                .filter(|&i| {
                    let p = sc.points_in_sensor[i];
                    p.x > 2.1 && p.x < wall - 0.1 && p.y.abs() < 1.0 && p.z > -1.3
                })
                .count()
        })
        .sum()
}

#[test]
fn depth_edges_give_mixed_points_within_the_mixing_length_and_none_beyond() {
    // 0.6 m behind the board (< the 0.9 m mixing length): the beams at its two edges that
    // the footprint splits merge into points between the surfaces — a few per laser and
    // revolution.
    let mixed = between(0.6, "", 4);
    assert!(mixed >= 4 * 16, "{mixed}");
    assert_eq!(between(0.6, ", range_noise_std: 0, errors: None", 4), 0);
    // 4 m behind: two echoes, the stronger reported — no point in between.
    assert_eq!(between(4.0, "", 4), 0);
    // The footprint is the divergence plus the aperture: either alone still splits beams,
    // neither (a beam without width) none.
    let only = |fields: &str| between(0.6, &format!(", errors: Some(({fields}))"), 4);
    assert!(only("beam_divergence_mrad: 0") > 0);
    assert!(only("beam_aperture_m: 0") > 0);
    assert_eq!(only("beam_divergence_mrad: 0, beam_aperture_m: 0"), 0);
}

#[test]
fn points_sit_at_the_reported_azimuth_which_carries_the_encoders_error() {
    let f = frames(&room(1, 2, ""));
    let s = &f[1].scans[0];
    assert_eq!(
        s.azimuth_error.len(),
        1 + usize::from(*s.column.iter().max().unwrap())
    );
    for i in (0..s.len()).step_by(97) {
        let p = s.points_in_sensor[i];
        let az = p.y.atan2(p.x).rem_euclid(std::f32::consts::TAU);
        let d = (az - s.azimuth[i]).abs();
        assert!(
            d.min(std::f32::consts::TAU - d) < 1e-4,
            "{az} vs {}",
            s.azimuth[i]
        );
    }
    // The encoder's error (0.0136°) and jitter (0.004°): their spread over the revolution.
    let deg: Vec<f64> = s
        .azimuth_error
        .iter()
        .map(|&e| f64::from(e).to_degrees())
        .collect();
    let (_, std) = mean_std(&deg);
    assert!((0.008..0.025).contains(&std), "{std}");
    // Without the model the azimuth is the rotation's.
    let g = frames(&room(1, 2, ", errors: None"));
    assert!(g[1].scans[0].azimuth_error.is_empty());
}

#[test]
fn the_calibrated_reading_carries_the_lasers_gains_and_a_constant_stays_constant() {
    let f = frames(&room(1, 2, ", intensity: Constant(77)"));
    assert!(f[1].scans[0].intensity.iter().all(|&v| v == 77.0));
    // The walls (60 %) read by each laser: medians that differ by the unit's gains.
    let g = frames(&room(1, 2, ""));
    let s = &g[1].scans[0];
    let mut medians: Vec<f32> = (0..16u8)
        .map(|l| {
            let mut v: Vec<f32> = (0..s.len())
                .filter(|&i| s.laser[i] == l && (2.0..4.0).contains(&s.range[i]))
                .map(|i| s.intensity[i])
                .collect();
            v.sort_by(f32::total_cmp);
            v[v.len() / 2]
        })
        .collect();
    medians.sort_by(f32::total_cmp);
    assert!(medians[15] - medians[0] > 10.0, "{medians:?}");
    let ideal = frames(&room(1, 2, ", errors: None"));
    let t = &ideal[1].scans[0];
    let walls: Vec<f32> = (0..t.len())
        .filter(|&i| t.laser[i] == 15 && (2.0..4.0).contains(&t.range[i]))
        .map(|i| t.intensity[i])
        .collect();
    assert!(walls.iter().all(|&v| v <= 60.0), "100 ρ cos θ ≤ 60");
}
