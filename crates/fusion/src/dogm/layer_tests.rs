//! The DS-DOGM with its static layer (the default): what stands is static mass, what moves
//! is carried by particles born where occupied evidence meets predicted free space.

use super::tests::{box_cells, dynamic_cells, grid, scene, step, wall_with};
use super::*;
use crate::cell_mass::CellMass;
use crate::mass::Mass;
use crate::tracker::Tracker;

fn layered() -> DogmParams {
    DogmParams {
        particles: 20_000,
        newborn_particles: 2_000,
        ..DogmParams::default()
    }
}

/// A box standing for 30 cycles is static mass: no particle is ever born (nothing occupied
/// appears where free space was predicted), its cells hold static mass near the
/// measurement's fixed point, and no cell is a candidate for the labelling rule.
#[test]
fn a_standing_box_is_static_mass_without_particles() {
    let g = grid();
    let mut d = Dogm::new(g, layered());
    let m = scene(&g, [10.0, 5.0], 1.0);
    for _ in 0..30 {
        step(&mut d, &m);
    }
    assert!(d.particles().is_empty());
    assert!(d.moving_cells().is_empty());
    for &c in &box_cells(&m) {
        let (o, f) = d.masses(c as usize);
        assert!(o > 0.9 && f == 0.0, "{o} {f}");
        assert_eq!(d.static_mass(c as usize), o);
        assert_eq!(d.static_part(c as usize), (o, 0.0));
        assert_eq!(d.dynamic_mass(c as usize), 0.0);
    }
    // Free space is free mass: 0.6 measured each cycle onto α·F.
    let (o, f) = d.masses(0);
    assert!(o == 0.0 && f > 0.6, "{o} {f}");
    let total: f64 = (0..g.len()).map(|c| d.static_mass(c)).sum();
    assert!(total > 15.0);
}

/// A box moving at (5, 0) m/s from (4, 5): first seen it is static; where it moves into
/// free space particles are born, and the velocity over the box converges to the truth;
/// the labelling rule calls most of its cells dynamic and no cell away from it.
#[test]
fn a_moving_box_is_born_from_the_appearing_conflict_and_tracked() {
    let g = grid();
    let mut d = Dogm::new(g, layered());
    let first = scene(&g, [4.0, 5.0], 1.0);
    step(&mut d, &first);
    assert!(d.particles().is_empty());
    assert_eq!(d.stats().newborn_mass, 0.0);
    let mut last = None;
    for k in 1..25 {
        let m = scene(&g, [4.0 + 0.5 * k as f64, 5.0], 1.0);
        step(&mut d, &m);
        if k == 1 {
            assert!(d.stats().newborn_mass > 1.0, "{:?}", d.stats());
        }
        last = d.velocity_of(&box_cells(&m));
    }
    let (v, _) = last.expect("a velocity on the box");
    assert!((v[0] - 5.0).abs() < 0.5 && v[1].abs() < 0.5, "{v:?}");
    // Inside the box, where nothing appears, the particles carry the mass on: cells with
    // persistent mass and no births.
    assert!(d
        .occupied_cells()
        .iter()
        .any(|c| c.newborn == 0.0 && c.persistent > 0.3 && c.has_velocity));
    let m = scene(&g, [4.0 + 0.5 * 24.0, 5.0], 1.0);
    let cells = box_cells(&m);
    let dynamic = dynamic_cells(&d);
    let on_box = dynamic.iter().filter(|c| cells.contains(&c.index)).count();
    assert!(on_box * 2 >= cells.len(), "{on_box} of {}", cells.len());
    for c in &dynamic {
        let (ix, iy) = g.cell_of_index(c.index as usize);
        let (x, y) = g.center_of(ix, iy);
        assert!((x - 16.0).abs() < 1.5 && (y - 5.0).abs() < 1.0, "{x} {y}");
        // The static part and the dynamic mass are the DS masses' occupied part.
        let (o, _) = d.static_part(c.index as usize);
        let (mo, _) = d.masses(c.index as usize);
        assert!((o + c.dynamic_mass - mo).abs() < 1e-6);
    }
}

/// A cell measured free after it was static loses its static mass by the disappearing
/// conflict; left unmeasured, static and free mass decay by β₀^dt and α₀^dt.
#[test]
fn static_mass_is_refuted_by_free_space_and_decays_unmeasured() {
    let g = grid();
    let mut d = Dogm::new(g, layered());
    let cell = |mass| vec![CellMass { index: 7, mass }];
    step(&mut d, &cell(Mass::occupied(0.9)));
    assert!((d.static_mass(7) - 0.9).abs() < 1e-6);
    step(&mut d, &[]);
    let beta = 0.5f64.powf(0.1);
    assert!((d.static_mass(7) - 0.9 * beta).abs() < 1e-6);
    step(&mut d, &cell(Mass::free(0.9)));
    // S⁻ = 0.9β², K_Dis = 0.9·S⁻: S = 0.1·S⁻/(1 − K_Dis).
    let s = 0.9 * beta * beta;
    let expected = 0.1 * s / (1.0 - 0.9 * s);
    assert!(
        (d.static_mass(7) - expected).abs() < 1e-6,
        "{}",
        d.static_mass(7)
    );
    let (_, f) = d.masses(7);
    assert!((f - 0.9 * (1.0 - s) / (1.0 - 0.9 * s)).abs() < 1e-6, "{f}");
    assert!(d.particles().is_empty());
}

/// Structure along the drive is static mass: with the grid following at 2 and 10 m/s, no
/// wall cell-frame is called dynamic, measured all around or only 7 m around the vehicle.
#[test]
fn structure_along_the_drive_is_static_mass() {
    for range in [100.0, 7.0] {
        for v in [2.0, 10.0] {
            let (on, _, seen) = wall_with(layered(), v, range);
            assert!(seen > 1_000, "{seen}");
            assert!(on * 1000 < seen, "{v} m/s, {range} m: {on} of {seen}");
        }
    }
}

/// The paper's filter and the static layer are two filters: on the same moving box the
/// paper's spends its particles on the whole scene's occupied mass, the layer's only where
/// the box moved into free space.
#[test]
fn the_static_layer_spends_particles_only_on_motion() {
    let g = grid();
    let mass = |static_layer: bool| {
        let mut d = Dogm::new(
            g,
            DogmParams {
                static_layer,
                ..layered()
            },
        );
        let standing = box_cells(&scene(&g, [15.0, 5.0], 2.0));
        for k in 0..10 {
            let mut m = scene(&g, [4.0 + 0.5 * k as f64, 5.0], 1.0);
            for &c in &standing {
                m[c as usize].mass = Mass::occupied(0.9);
            }
            step(&mut d, &m);
        }
        let on_standing: f64 = standing.iter().map(|&c| d.dynamic_mass(c as usize)).sum();
        (d.stats().persistent_mass, on_standing)
    };
    // The standing 2 m box (100 cells) holds ~90 of the paper's persistent mass, none of
    // the layer's.
    let (paper, paper_standing) = mass(false);
    let (layer, layer_standing) = mass(true);
    assert!(paper_standing > 80.0, "{paper_standing}");
    assert_eq!(layer_standing, 0.0);
    assert!(layer > 5.0 && paper > layer + 80.0, "{paper} {layer}");
}
