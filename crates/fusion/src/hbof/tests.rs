//! The HBOF against hand-computed cycles.

use super::*;
use crate::cell_mass::CellMass;
use crate::grid::GridGeometry;
use crate::mass::Mass;
use crate::tracker::{Tracker, TrackerInput};

fn one_cell_appears(scaling: bool) -> Hbof {
    let g = GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.1,
        width: 20,
        height: 20,
    };
    let params = HbofParams {
        particles: 300,
        thesis_weight_scaling: scaling,
        ..Default::default()
    };
    let mut h = Hbof::new(g, params);
    // Cell 210 turns occupied where the grid believed it free: K_App = 0.9 · 0.8.
    let measurement = [CellMass {
        index: 210,
        mass: Mass::occupied(0.9),
    }];
    let prior = [Mass::free(0.8)];
    h.step(&TrackerInput {
        measurement: &measurement,
        prior: &prior,
        dt: 0.1,
    });
    h
}

#[test]
fn an_appearing_obstacle_becomes_unknown_velocity_particles() {
    let h = one_cell_appears(false);
    assert!((h.stats().newborn_mass - 0.72).abs() < 1e-9);
    assert_eq!(h.particles().len(), 300);
    assert!((h.dynamic_mass(210) - 0.72).abs() < 1e-5);
    let (o, e) = h.static_part(210);
    assert!((o + e + h.dynamic_mass(210) - 1.0).abs() < 1e-5);
    // Unknown velocities: uniform in ±v_max (mean near zero, spread near v_max/√3 per
    // axis), flagged, and left out of the estimate until they have been weighed once.
    let p = h.particles();
    assert!(p.unknown.iter().all(|&u| u == 1));
    let n = p.len() as f64;
    let mean = p.vx.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let sd = (p
        .vx
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    assert!(
        mean.abs() < 2.0 && (sd - 15.0 / 3f64.sqrt()).abs() < 1.5,
        "{mean} {sd}"
    );
    assert_eq!(h.cell_velocity(210), None);
    // Every other cell: unchanged static part, no particles.
    for c in (0..h.geometry().len()).filter(|&c| c != 210) {
        assert_eq!(h.dynamic_mass(c), 0.0);
        let (o, e) = h.static_part(c);
        assert!((o - 0.5).abs() < 1e-6 && (e - 0.5).abs() < 1e-6);
    }
}

#[test]
fn the_draw_follows_the_updated_weights_within_a_cell() {
    let g = GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.1,
        width: 10,
        height: 10,
    };
    let params = HbofParams {
        particles: 400,
        accel_std_mps2: 0.0,
        ..Default::default()
    };
    let mut h = Hbof::new(g, params);
    // Cell 55: two particles, weights 0.3 (vx = +1) and 0.1 (vx = −1), static 0.3/0.3.
    let mut p = Particles::default();
    p.push(0.55, 0.55, 1.0, 0.0, 0.3);
    p.push(0.55, 0.55, -1.0, 0.0, 0.1);
    h.set_particles(p);
    h.p_occ0[55] = 0.3;
    h.p_emp0[55] = 0.3;
    // An occupied measurement scales the dynamic part by ≈ 1.36 (no newborn: the prior
    // holds no free evidence); the other cells have no mass to draw.
    let z = Mass::occupied(0.9);
    let expected = update_cell(0.3, 0.3, 0.4, Some((z, Mass::VACUOUS)), 0.02);
    assert!(expected.weight_factor > 1.3);
    h.step(&TrackerInput {
        measurement: &[CellMass { index: 55, mass: z }],
        prior: &[Mass::VACUOUS],
        dt: 0.001,
    });
    let p = h.particles();
    assert_eq!(p.len(), 400);
    // Systematic resampling within the cell: 3 : 1, as the weights.
    let forward = p.vx.iter().filter(|&&v| v > 0.0).count();
    assert!((299..=301).contains(&forward), "{forward} of 400 forward");
    assert!(p.unknown.iter().all(|&u| u == 0));
    let dynamic = h.dynamic_mass(55);
    assert!(
        (dynamic - 0.4 * expected.weight_factor).abs() < 1e-5,
        "{dynamic}"
    );
    let (o, e) = h.static_part(55);
    assert!((o - expected.p_occ0).abs() < 1e-6 && (e - expected.p_emp0).abs() < 1e-6);
    assert!((o + e + dynamic - 1.0).abs() < 1e-5);
}

#[test]
fn a_one_cell_grid_is_tracked_without_trouble() {
    let g = GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.1,
        width: 1,
        height: 1,
    };
    for cross_punishment in [false, true] {
        let params = HbofParams {
            particles: 50,
            cross_punishment,
            ..Default::default()
        };
        let mut h = Hbof::new(g, params);
        let measurement = [CellMass {
            index: 0,
            mass: Mass::occupied(0.9),
        }];
        for _ in 0..3 {
            h.step(&TrackerInput {
                measurement: &measurement,
                prior: &[Mass::free(0.8)],
                dt: 0.1,
            });
            let (o, e) = h.static_part(0);
            assert!((o + e + h.dynamic_mass(0) - 1.0).abs() < 1e-5);
        }
    }
}

#[test]
fn thesis_weight_scaling_follows_the_particle_count() {
    let h = one_cell_appears(true);
    // 300 particles → raw dynamic weight 100 against a static part of 0.28.
    let dynamic = h.dynamic_mass(210);
    assert!((dynamic - 100.0 / 100.28).abs() < 1e-4, "{dynamic}");
    let (o, e) = h.static_part(210);
    assert!((o + e + dynamic - 1.0).abs() < 1e-5);
}

#[test]
fn parameters_are_validated_with_the_field_named() {
    assert!(HbofParams::default().validate("t.ron", "hbof").is_ok());
    let bad = HbofParams {
        gamma_max: 1.5,
        ..Default::default()
    };
    let e = bad.validate("t.ron", "hbof").unwrap_err().to_string();
    assert!(e.contains("t.ron") && e.contains("hbof.gamma_max"), "{e}");
    let bad = HbofParams {
        particles: 0,
        ..Default::default()
    };
    assert!(bad
        .validate("t.ron", "hbof")
        .unwrap_err()
        .to_string()
        .contains("hbof.particles"));
    for samples in [0, 65] {
        let bad = HbofParams {
            punish_samples: samples,
            ..Default::default()
        };
        let e = bad.validate("t.ron", "hbof").unwrap_err().to_string();
        assert!(e.contains("hbof.punish_samples"), "{e}");
    }
    for samples in [1, 64] {
        let ok = HbofParams {
            punish_samples: samples,
            ..Default::default()
        };
        assert!(ok.validate("t.ron", "hbof").is_ok());
    }
}
