use super::resample::systematic_counts;
use super::update::{moments, update_cell, Cell};
use super::*;
use crate::cell_mass::CellMass;
use crate::grid::GridGeometry;
use crate::label::LabelRule;
use crate::mass::Mass;
use crate::math::mahalanobis2;
use crate::tracker::{Tracker, TrackerInput};

/// 20 m × 10 m at 0.2 m: 100 × 50 cells, origin (0, 0).
pub(super) fn grid() -> GridGeometry {
    GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.2,
        width: 100,
        height: 50,
    }
}

/// Every cell measured: occupied (0.9) inside the `size`-metre square box centred at
/// `center`, free (0.6) elsewhere.
pub(super) fn scene(g: &GridGeometry, center: [f64; 2], size: f64) -> Vec<CellMass> {
    (0..g.len() as u32)
        .map(|index| {
            let (ix, iy) = g.cell_of_index(index as usize);
            let (x, y) = g.center_of(ix, iy);
            let inside = (x - center[0]).abs() < size / 2.0 && (y - center[1]).abs() < size / 2.0;
            CellMass {
                index,
                mass: if inside {
                    Mass::occupied(0.9)
                } else {
                    Mass::free(0.6)
                },
            }
        })
        .collect()
}

/// The cells of the box.
pub(super) fn box_cells(m: &[CellMass]) -> Vec<u32> {
    m.iter()
        .filter(|c| c.mass.occupied > 0.0)
        .map(|c| c.index)
        .collect()
}

pub(super) fn step(d: &mut Dogm, m: &[CellMass]) {
    d.step(&TrackerInput {
        measurement: m,
        prior: &[],
        dt: 0.1,
    });
}

/// The paper's filter (no static layer), as most tests here test it.
fn params() -> DogmParams {
    DogmParams {
        particles: 60_000,
        newborn_particles: 6_000,
        static_layer: false,
        ..DogmParams::default()
    }
}

/// The cells the default labelling rule calls dynamic.
pub(super) fn dynamic_cells(d: &Dogm) -> Vec<crate::tracker::CellVelocity> {
    LabelRule::default().dynamic_cells(d)
}

/// A 1 m box moving at (5, 0) m/s from (4, 5): the velocity the DOGM reports over the box
/// converges to the truth, and the box's cells are counted as dynamic.
#[test]
fn a_box_at_constant_velocity_is_tracked_at_its_speed() {
    let g = grid();
    let mut d = Dogm::new(g, params());
    let mut last = None;
    for k in 0..25 {
        let m = scene(&g, [4.0 + 0.5 * k as f64, 5.0], 1.0);
        step(&mut d, &m);
        last = d.velocity_of(&box_cells(&m));
    }
    let (v, spread) = last.expect("a velocity on the box");
    assert!((v[0] - 5.0).abs() < 0.5 && v[1].abs() < 0.5, "{v:?}");
    assert!(spread < 2.0, "{spread}");
    let m = scene(&g, [4.0 + 0.5 * 24.0, 5.0], 1.0);
    let cells = box_cells(&m);
    let dynamic = dynamic_cells(&d);
    let on_box = dynamic.iter().filter(|c| cells.contains(&c.index)).count();
    assert!(on_box * 2 >= cells.len(), "{on_box} of {}", cells.len());
    // Every listed cell answers the same through the per-cell queries.
    for c in &dynamic {
        assert_eq!(d.cell_velocity(c.index as usize), Some(*c));
        assert_eq!(d.dynamic_mass(c.index as usize), c.dynamic_mass);
        assert!(c.dynamic_mass > 0.0);
        let (o, f) = d.static_part(c.index as usize);
        let (mo, mf) = d.masses(c.index as usize);
        assert!((o + c.dynamic_mass - mo).abs() < 1e-12 && f == mf);
    }
    assert_eq!(d.name(), "dogm");
    assert_eq!(d.cycles(), 25);
}

/// A box that stands still for 30 cycles is tracked by particles of near-zero velocity:
/// none of its cells counts as dynamic, and its mean velocity is near zero.
#[test]
fn a_standing_box_is_not_dynamic() {
    let g = grid();
    let mut d = Dogm::new(g, params());
    let m = scene(&g, [10.0, 5.0], 1.0);
    for _ in 0..30 {
        step(&mut d, &m);
    }
    let cells = box_cells(&m);
    let (v, _) = d.velocity_of(&cells).expect("a velocity on the box");
    assert!(v[0].hypot(v[1]) < 0.3, "{v:?}");
    assert!(dynamic_cells(&d).is_empty(), "{:?}", dynamic_cells(&d));
    // Its cells hold the evidence: occupied, with most of the mass persistent.
    for &c in &cells {
        let (o, _) = d.masses(c as usize);
        assert!(o > 0.8, "{o}");
        let cell = d.occupied_cells().iter().find(|x| x.index == c).unwrap();
        assert!(
            cell.persistent > 0.9 * o && cell.newborn < 0.1 * o,
            "{cell:?}"
        );
    }
}

/// An obstacle in a cell no particle reached is all new-born mass (ρ_b = m(O), ρ_p = 0),
/// and its births carry it into the resampled set; the resampled weights add up to the
/// occupied mass that was carried on.
#[test]
fn an_appearing_obstacle_is_new_born_and_mass_is_conserved() {
    let g = grid();
    let mut d = Dogm::new(g, params());
    let m = scene(&g, [4.0, 5.0], 1.0);
    step(&mut d, &m);
    // A second obstacle far from the first.
    let mut m2 = m.clone();
    let far = g.index_of(15.1, 2.1).unwrap();
    m2[far].mass = Mass::occupied(0.9);
    step(&mut d, &m2);
    let cell = *d
        .occupied_cells()
        .iter()
        .find(|c| c.index as usize == far)
        .unwrap();
    assert_eq!(cell.predicted, 0.0);
    assert_eq!(cell.persistent, 0.0);
    assert!(!cell.has_velocity);
    assert!((cell.newborn - d.masses(far).0).abs() < 1e-6);
    // Its free mass of the first cycle, discounted, conflicts with the occupied measurement.
    let prior = Mass::new(0.0, 0.01f64.powf(0.1) * f64::from(0.6f32));
    let post = prior.dempster(&Mass::occupied(0.9)).mass;
    assert!((d.masses(far).0 - post.occupied).abs() < 1e-6);
    assert!(post.occupied < 0.85);
    // Its particles after resampling: about ν·m(O)/W, each of weight W/ν.
    let s = d.stats();
    let p = d.particles();
    assert_eq!(p.len(), 60_000);
    let (a, b) = (d.cell_start[far] as usize, d.cell_start[far + 1] as usize);
    let expected = 60_000.0 * cell.newborn / s.resampled_mass;
    assert!(
        ((b - a) as f64 - expected).abs() <= 1.0,
        "{} {expected}",
        b - a
    );
    for i in a..b {
        assert_eq!(g.index_of(f64::from(p.x[i]), f64::from(p.y[i])), Some(far));
    }
    assert!(p.w.is_empty() && p.unknown.is_empty());
    let total = p.len() as f64 * f64::from(d.particle_weight());
    assert!((total - s.resampled_mass).abs() < 1e-6 * s.resampled_mass);
    let carried: f64 = d
        .occupied_cells()
        .iter()
        .map(|c| c.persistent + c.newborn)
        .sum();
    assert!((s.resampled_mass + s.newborn_mass_lost - carried).abs() < 1e-6 * carried);
    // The cell ranges index the particles by the cell they are in.
    for c in 0..g.len() {
        for i in d.cell_start[c] as usize..d.cell_start[c + 1] as usize {
            assert_eq!(g.index_of(f64::from(p.x[i]), f64::from(p.y[i])), Some(c));
        }
    }
}

/// A cell whose particles predict more than certainty is capped at 1 and has no new-born
/// mass; its particles all persist.
#[test]
fn a_cell_predicted_full_has_no_new_born_mass() {
    let (vx, vy) = (vec![1.0f32, 2.0, 4.0], vec![0.0f32; 3]);
    let (post, cell) = update_cell(
        7,
        Cell {
            weight: 0.5,
            vx: &vx,
            vy: &vy,
        },
        0.0,
        0.5,
        Some(Mass::occupied(0.5)),
        &DogmParams::default(),
    );
    let cell = cell.unwrap();
    assert_eq!(cell.predicted, 1.0);
    assert_eq!(cell.newborn, 0.0);
    assert_eq!(post.occupied, 1.0);
    assert!((cell.persistent - 1.0).abs() < 1e-12);
    assert!(cell.has_velocity);
    assert!((cell.mean[0] - 7.0 / 3.0).abs() < 1e-12);
}

/// The split of a partly predicted cell follows ρ_b = m(O)·p_B(1 − m_pred)/(m_pred +
/// p_B(1 − m_pred)).
#[test]
fn the_split_follows_the_birth_probability() {
    let (vx, vy) = (vec![0.0f32; 2], vec![0.0f32; 2]);
    let params = DogmParams {
        birth_probability: 0.1,
        ..DogmParams::default()
    };
    let z = Mass::occupied(0.8);
    let (post, cell) = update_cell(
        0,
        Cell {
            weight: 0.15,
            vx: &vx,
            vy: &vy,
        },
        0.4,
        0.5,
        Some(z),
        &params,
    );
    let cell = cell.unwrap();
    let pred = 2.0 * 0.15;
    let prior = Mass::new(pred, 0.2);
    assert_eq!(post, prior.dempster(&z).mass);
    let rho_b = post.occupied * 0.1 * (1.0 - pred) / (pred + 0.1 * (1.0 - pred));
    assert!((cell.newborn - rho_b).abs() < 1e-12);
    assert!((cell.persistent - (post.occupied - rho_b)).abs() < 1e-12);
}

/// Total conflict (a cell predicted certainly occupied, measured certainly free) gives
/// the measurement, and no NaN.
#[test]
fn total_conflict_gives_the_measurement() {
    let (vx, vy) = (vec![2.0f32], vec![0.0f32]);
    let (post, cell) = update_cell(
        0,
        Cell {
            weight: 1.0,
            vx: &vx,
            vy: &vy,
        },
        0.0,
        0.5,
        Some(Mass::free(1.0)),
        &DogmParams::default(),
    );
    assert_eq!(post, Mass::free(1.0));
    assert!(cell.is_none());
}

/// Without measurement the free mass decays by α₀^dt per cycle, and a cell no particle
/// reaches keeps no occupied mass.
#[test]
fn free_mass_decays_without_measurement() {
    let g = grid();
    let mut d = Dogm::new(g, params());
    let m = scene(&g, [4.0, 5.0], 1.0);
    step(&mut d, &m);
    let c = g.index_of(15.1, 8.1).unwrap();
    let f0 = d.masses(c).1;
    assert!((f0 - 0.6).abs() < 1e-6, "{f0}");
    let alpha = 0.01f64.powf(0.1);
    let mut expected = f0;
    for _ in 0..3 {
        step(&mut d, &[]);
        expected = f64::from((alpha * expected) as f32);
        assert!((d.masses(c).1 - expected).abs() < 1e-7, "{:?}", d.masses(c));
        assert_eq!(d.masses(c).0, 0.0);
    }
}

/// Systematic allocation: the counts add up to the budget and each is within one of its
/// share.
#[test]
fn systematic_counts_add_up_and_follow_the_shares() {
    let masses = [0.3, 0.0, 1.2, 0.05, 0.45];
    let total: f64 = masses.iter().sum();
    for u0 in [0.0, 0.37, 0.999] {
        let counts = systematic_counts(masses.iter().copied(), total, 101, u0);
        assert_eq!(counts.iter().sum::<usize>(), 101);
        for (&m, &c) in masses.iter().zip(&counts) {
            let share = m / total * 101.0;
            assert!((c as f64 - share).abs() < 1.0 + 1e-9, "{c} {share}");
        }
        assert_eq!(counts[1], 0);
    }
}

#[test]
fn the_mahalanobis_test_is_the_quadratic_form_and_refuses_a_singular_covariance() {
    let c = [[4.0, 1.0], [1.0, 2.0]];
    // Σ⁻¹ = [[2, −1], [−1, 4]] / 7.
    let v = [1.0, 2.0];
    let expected = (2.0 * 1.0 - 2.0 * 1.0 * 2.0 + 4.0 * 4.0) / 7.0;
    assert!((mahalanobis2(v, c).unwrap() - expected).abs() < 1e-12);
    assert_eq!(mahalanobis2(v, [[1.0, 1.0], [1.0, 1.0]]), None);
    assert_eq!(mahalanobis2(v, [[0.0; 2]; 2]), None);
}

/// The same inputs and seed give bit-identical particles and masses for 1, 2 and 3
/// threads; another seed gives other particles.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    let g = grid();
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut d = Dogm::new(
                g,
                DogmParams {
                    particles: 20_000,
                    newborn_particles: 2_000,
                    seed,
                    ..DogmParams::default()
                },
            );
            for k in 0..6 {
                step(&mut d, &scene(&g, [4.0 + 0.5 * k as f64, 5.0], 1.0));
            }
            (
                d.particles().clone(),
                d.occupied.clone(),
                d.free.clone(),
                d.static_mass.clone(),
                d.cells.clone(),
            )
        })
    };
    let one = run(1, 3);
    assert_eq!(run(2, 3), one);
    assert_eq!(run(3, 3), one);
    assert_ne!(run(2, 4).0, one.0);
}

/// An empty first scan places nothing; the first scan with occupied mass places the
/// particles, in proportion to the measured occupied mass.
#[test]
fn particles_are_placed_on_the_first_occupied_measurement() {
    let g = grid();
    let mut d = Dogm::new(g, params());
    step(&mut d, &[]);
    assert!(d.particles().is_empty());
    let m = scene(&g, [4.0, 5.0], 1.0);
    step(&mut d, &m);
    assert_eq!(d.particles().len(), 60_000);
    // They were placed before that cycle's prediction, so they predict the box: every cell
    // of it has predicted mass and a persistent part (predicted by nothing, all of it
    // would be new-born), and a third of their weight (1 × p_S) is still on the box after
    // moving at up to 6 m/s.
    let cells = box_cells(&m);
    let on_box: Vec<&OccupiedCell> = d
        .occupied_cells()
        .iter()
        .filter(|c| cells.contains(&c.index))
        .collect();
    assert_eq!(on_box.len(), cells.len());
    let predicted: f64 = on_box.iter().map(|c| c.predicted).sum();
    assert!((0.3..0.99).contains(&predicted), "{predicted}");
    assert!(on_box
        .iter()
        .all(|c| c.predicted > 0.0 && c.persistent > 0.0 && c.has_velocity));
    // All of them on the box (they were placed there and resampled from there).
    let p = d.particles();
    let near = (0..p.len())
        .filter(|&i| {
            let c = g.index_of(f64::from(p.x[i]), f64::from(p.y[i])).unwrap() as u32;
            cells.contains(&c)
        })
        .count();
    assert!(near as f64 > 0.97 * p.len() as f64, "{near}");
}

/// A cell without particles takes the shortcut for a measurement without occupied mass;
/// the shortcut gives what Dempster's rule gives, and an occupied measurement still goes
/// through the rule.
#[test]
fn a_cell_without_particles_combines_as_dempsters_rule_does() {
    let params = DogmParams::default();
    for (free_before, z) in [
        (0.7, Some(Mass::free(0.5))),
        (0.0, Some(Mass::free(0.9))),
        (0.4, None),
        (0.6, Some(Mass::occupied(0.8))),
        (0.3, Some(Mass::new(0.2, 0.5))),
    ] {
        let alpha = 0.6;
        let (post, cell) = update_cell(
            3,
            Cell {
                weight: 0.25,
                vx: &[],
                vy: &[],
            },
            free_before,
            alpha,
            z,
            &params,
        );
        let prior = Mass::new(0.0, alpha * free_before);
        let expected = z.map_or(prior, |z| prior.dempster(&z).mass);
        for (a, b) in [
            (post.occupied, expected.occupied),
            (post.free, expected.free),
            (post.unknown, expected.unknown),
        ] {
            assert!((a - b).abs() < 1e-12, "{post:?} {expected:?}");
        }
        // Occupied mass without particles is all new-born.
        assert_eq!(cell.is_some(), expected.occupied > 0.0);
        if let Some(c) = cell {
            assert_eq!((c.persistent, c.has_velocity), (0.0, false));
            assert!((c.newborn - expected.occupied).abs() < 1e-12);
        }
    }
}

/// The pooled velocity distribution of several cells is the moments of the union of their
/// persistent particles: cell A's particles at vx 1 and 3 (ρ_p 0.4), cell B's at 5 (0.2)
/// give mean 3 and variance 8/3.
#[test]
fn pooled_velocities_are_the_moments_of_the_union() {
    let mut d = Dogm::new(grid(), params());
    let cell = |index, persistent, mean: f64, var| OccupiedCell {
        index,
        predicted: persistent,
        persistent,
        newborn: 0.0,
        mean: [mean, 0.5],
        covariance: [[var, 0.0], [0.0, 0.0]],
        has_velocity: true,
    };
    d.cells = vec![cell(4, 0.4, 2.0, 1.0), cell(9, 0.2, 5.0, 0.0)];
    let (mean, cov) = d.velocity_distribution(&[9, 4, 77]).unwrap();
    assert!((mean[0] - 3.0).abs() < 1e-12 && (mean[1] - 0.5).abs() < 1e-12);
    assert!((cov[0][0] - 8.0 / 3.0).abs() < 1e-12, "{cov:?}");
    assert!(cov[1][1].abs() < 1e-12 && cov[0][1].abs() < 1e-12);
    let (_, spread) = d.velocity_of(&[4, 9]).unwrap();
    assert!((spread - (8.0f64 / 3.0).sqrt()).abs() < 1e-12);
    assert_eq!(d.velocity_distribution(&[77]), None);
    // Moving mass ρ_p and a velocity; dynamic only where the labelling rule says so.
    assert_eq!(d.dynamic_mass(4), 0.4);
    assert_eq!(d.cell_velocity(4).map(|v| v.mean), Some([2.0, 0.5]));
    assert_eq!(d.moving_cells().len(), 2);
    // Neither is dynamic: both covariances are singular (no spread in vy).
    assert!(dynamic_cells(&d).is_empty());
    d.cells[0].covariance[1][1] = 0.25;
    // Cell 4 now: 2.06 m/s, distance ≥ 2 along x alone, mass 0.4.
    let dynamic: Vec<u32> = dynamic_cells(&d).iter().map(|c| c.index).collect();
    assert_eq!(dynamic, vec![4]);
}

/// The predicted free mass is what the predicted occupied mass leaves at most: 0.8
/// occupied and a discounted 0.45 free become (0.8, 0.2).
#[test]
fn the_predicted_free_mass_is_capped_by_the_occupied() {
    let (vx, vy) = (vec![1.0f32, 1.0], vec![0.0f32; 2]);
    let (post, _) = update_cell(
        0,
        Cell {
            weight: 0.4,
            vx: &vx,
            vy: &vy,
        },
        0.9,
        0.5,
        None,
        &DogmParams::default(),
    );
    let o = 0.8;
    assert!((post.occupied - o).abs() < 1e-12);
    assert!((post.free - (1.0 - o)).abs() < 1e-12 && post.unknown.abs() < 1e-12);
}

/// Moments of equal weights: (1, 2) once and (3, −2) three times give the mean (2.5, −1)
/// and the covariance [[0.75, −1.5], [−1.5, 3]]; no particle, no moments.
#[test]
fn moments_are_the_mean_and_covariance() {
    let (mean, c) = moments(&[1.0, 3.0, 3.0, 3.0], &[2.0, -2.0, -2.0, -2.0]).unwrap();
    assert!(
        (mean[0] - 2.5).abs() < 1e-12 && (mean[1] + 1.0).abs() < 1e-12,
        "{mean:?}"
    );
    let expected = [[0.75, -1.5], [-1.5, 3.0]];
    for i in 0..2 {
        for j in 0..2 {
            assert!((c[i][j] - expected[i][j]).abs() < 1e-12, "{c:?}");
        }
    }
    assert_eq!(moments(&[], &[]), None);
}

/// A covariance is singular for the test when its determinant is below 10⁻¹² of the
/// variances' product: with variances 10 and a determinant of 5·10⁻¹¹ (a relative 5·10⁻¹³)
/// there is no distance; at 10⁻⁹ relative there is.
#[test]
fn the_singularity_test_is_relative_to_the_variances() {
    let b = (100.0f64 - 5e-11).sqrt();
    assert_eq!(mahalanobis2([1.0, 0.0], [[10.0, b], [b, 10.0]]), None);
    let b = (100.0f64 - 1e-7).sqrt();
    assert!(mahalanobis2([1.0, 0.0], [[10.0, b], [b, 10.0]]).is_some());
}

/// The grid follows a vehicle driving diagonally at 2 m/s (a cell a frame on each axis at
/// 0.2 m and 10 Hz) for 50 frames past a standing box: the box stays where it is in the
/// world — its cells occupied, its velocity near zero, none of it dynamic, its particles on
/// it — and the grid's centre stays within half a cell of the vehicle.
#[test]
fn a_standing_box_stays_put_while_the_grid_follows_the_vehicle() {
    let mut d = Dogm::new(grid(), params());
    let target = [16.0, 7.0];
    // A box edge between cell centres, so that no rounding of the moving origin changes
    // which cells the box covers.
    const SIZE: f64 = 0.9;
    for k in 0..50 {
        let ego = [10.0 + 0.2 * k as f64, 5.0 + 0.1 * k as f64];
        d.follow(ego[0], ego[1]);
        let g = *d.geometry();
        let cx = g.origin_x + g.width as f64 * g.resolution / 2.0;
        let cy = g.origin_y + g.height as f64 * g.resolution / 2.0;
        assert!((cx - ego[0]).abs() <= 0.1 + 1e-9 && (cy - ego[1]).abs() <= 0.1 + 1e-9);
        step(&mut d, &scene(&g, target, SIZE));
    }
    let g = *d.geometry();
    // 49 shifts in x and about half as many in y since the start at (0, 0).
    assert!(g.origin_x > 9.6 && g.origin_y > 4.6, "{g:?}");
    let m = scene(&g, target, SIZE);
    let cells = box_cells(&m);
    assert_eq!(cells.len(), 16);
    let (v, _) = d.velocity_of(&cells).expect("a velocity on the box");
    assert!(v[0].hypot(v[1]) < 0.3, "{v:?}");
    assert!(dynamic_cells(&d).is_empty(), "{:?}", dynamic_cells(&d));
    for &c in &cells {
        assert!(d.masses(c as usize).0 > 0.8, "{:?}", d.masses(c as usize));
    }
    // The particles sit on the box in the world, as many as on a grid that stands still.
    let on_box = |d: &Dogm| {
        let p = d.particles();
        let near = (0..p.len())
            .filter(|&i| {
                let (x, y) = (f64::from(p.x[i]), f64::from(p.y[i]));
                (x - target[0]).abs() < 0.6 && (y - target[1]).abs() < 0.6
            })
            .count();
        near as f64 / p.len() as f64
    };
    let mut fixed = Dogm::new(g, params());
    for _ in 0..50 {
        step(&mut fixed, &scene(&g, target, SIZE));
    }
    let (moving, still) = (on_box(&d), on_box(&fixed));
    assert!(
        moving > 0.9 && (moving - still).abs() < 0.01,
        "{moving} {still}"
    );
}

/// The cells a shift brings in are vacuous, with no velocity; the others keep their
/// masses, now at their new indices.
#[test]
fn cells_that_enter_the_moving_grid_are_vacuous() {
    let mut d = Dogm::new(grid(), params());
    let g = *d.geometry();
    let m = scene(&g, [15.0, 5.0], 1.0);
    for _ in 0..5 {
        step(&mut d, &m);
    }
    let box_cell = g.index_of(15.1, 5.1).unwrap();
    let kept = d.masses(box_cell);
    assert!(kept.0 > 0.5);
    let velocity = |d: &Dogm, c: usize| d.cell_velocity(c).map(|v| (v.mean, v.covariance));
    let kept_velocity = velocity(&d, box_cell);
    assert!(kept_velocity.is_some());
    // 1 m right: five columns enter on the right, the box moves five cells left; then
    // 0.6 m up: three rows enter at the top.
    d.follow(11.0, 5.0);
    let h = *d.geometry();
    assert!((h.origin_x - g.origin_x - 1.0).abs() < 1e-9);
    let at = h.index_of(15.1, 5.1).unwrap();
    assert_eq!(d.masses(at), kept);
    assert_eq!(velocity(&d, at), kept_velocity);
    d.follow(11.0, 5.6);
    let at = d.geometry().index_of(15.1, 5.1).unwrap();
    assert_eq!(velocity(&d, at), kept_velocity);
    d.follow(11.0, 5.0);
    let h = *d.geometry();
    for iy in 0..h.height {
        for ix in h.width - 5..h.width {
            let c = iy * h.width + ix;
            assert_eq!(d.masses(c), (0.0, 0.0));
            assert_eq!(d.cell_velocity(c), None);
        }
    }
    // A cell left of the entering columns kept its free mass.
    let (_, free) = d.masses(h.index_of(h.origin_x + 18.5, 2.1).unwrap());
    assert!(free > 0.3, "{free}");
}

/// The measurement reordered by slot holds every entry once, at its slot, in slot order.
#[test]
fn the_measurement_is_taken_in_slot_order() {
    use super::update::in_slot_order;
    let mut w = crate::window::Window::new(grid());
    let sparse: Vec<CellMass> = (0..grid().len() as u32)
        .filter(|i| i % 7 == 0 || i % 11 == 3)
        .map(|index| CellMass {
            index,
            mass: Mass::occupied(f64::from(index % 13) / 13.0),
        })
        .collect();
    assert!(matches!(
        in_slot_order(&w, &sparse),
        std::borrow::Cow::Borrowed(_)
    ));
    w.center_on(12.3, 3.1);
    assert_ne!(w.offsets(), (0, 0));
    let reordered = in_slot_order(&w, &sparse);
    assert_eq!(reordered.len(), sparse.len());
    assert!(reordered.windows(2).all(|p| p[0].index < p[1].index));
    let mut expected: Vec<(u32, u64)> = sparse
        .iter()
        .map(|m| (w.slot(m.index as usize) as u32, m.mass.occupied.to_bits()))
        .collect();
    expected.sort_unstable();
    let got: Vec<(u32, u64)> = reordered
        .iter()
        .map(|m| (m.index, m.mass.occupied.to_bits()))
        .collect();
    assert_eq!(got, expected);
}

/// With the grid moving, results are still bit-identical for 1 and 3 threads.
#[test]
fn a_moving_grid_gives_the_same_results_for_any_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut d = Dogm::new(
                grid(),
                DogmParams {
                    particles: 20_000,
                    newborn_particles: 2_000,
                    ..DogmParams::default()
                },
            );
            for k in 0..8 {
                d.follow(10.0 + 0.3 * k as f64, 5.0 - 0.2 * k as f64);
                let g = *d.geometry();
                step(&mut d, &scene(&g, [12.0 + 0.5 * k as f64, 5.0], 1.0));
            }
            (
                d.particles().clone(),
                d.occupied.clone(),
                d.free.clone(),
                d.static_mass.clone(),
                dynamic_cells(&d),
            )
        })
    };
    assert_eq!(run(3), run(1));
}

/// A static wall along the drive (y ∈ [7.7, 8.3] m, longer than the grid; 300 of the grid's
/// cells), the grid following the vehicle along it at `v` m/s for 60 frames, every cell
/// within `range` metres of the vehicle measured: the wall's cell-frames counted as dynamic
/// over frames 20–59, their mean vx, and the wall's measured cell-frames.
fn wall_along_the_drive(v: f64, young_cycles: u32, range: f64) -> (usize, f64, usize) {
    let p = DogmParams {
        young_cycles,
        ..params()
    };
    wall_with(p, v, range)
}

/// [`wall_along_the_drive`] with the tracker's parameters `p`.
pub(super) fn wall_with(p: DogmParams, v: f64, range: f64) -> (usize, f64, usize) {
    let mut d = Dogm::new(grid(), p);
    let (mut count, mut sum_vx, mut seen) = (0usize, 0.0, 0usize);
    for k in 0..60 {
        let ego = 10.0 + v * 0.1 * k as f64;
        d.follow(ego, 5.0);
        let g = *d.geometry();
        let on_wall = |index: usize| {
            let (ix, iy) = g.cell_of_index(index);
            let (x, y) = g.center_of(ix, iy);
            ((y - 8.0).abs() < 0.3, (x - ego).hypot(y - 5.0) <= range)
        };
        let m: Vec<CellMass> = (0..g.len() as u32)
            .filter_map(|index| {
                let (wall, in_range) = on_wall(index as usize);
                let mass = if wall {
                    Mass::occupied(0.9)
                } else {
                    Mass::free(0.6)
                };
                in_range.then_some(CellMass { index, mass })
            })
            .collect();
        step(&mut d, &m);
        if k >= 20 {
            for c in dynamic_cells(&d) {
                if on_wall(c.index as usize).0 {
                    count += 1;
                    sum_vx += c.mean[0];
                }
            }
            seen += m.iter().filter(|c| c.mass.occupied > 0.0).count();
        }
    }
    (count, sum_vx / count.max(1) as f64, seen)
}

/// Structure along the drive stays static while the grid follows the vehicle: with young
/// cells (the default) under 1 % of the wall's measured cell-frames are called dynamic at
/// 2 and 10 m/s, whether the whole grid is measured (the edge of the known is the grid's
/// leading edge) or only 7 m around the vehicle (the sensor's range); without
/// (`young_cycles: 0`, as the paper's filter) the particles that move with that edge take
/// the wall over, moving forward — at 10 m/s most of it. Standing still, no cell enters and
/// the two are the same filter.
#[test]
fn structure_along_the_drive_stays_static_while_the_grid_follows() {
    for range in [100.0, 7.0] {
        for v in [2.0, 10.0] {
            let (on, _, seen) = wall_along_the_drive(v, 10, range);
            let (off, vx, _) = wall_along_the_drive(v, 0, range);
            let at = format!("{v} m/s, range {range} m");
            assert!(on * 100 < seen, "{at}: {on} of {seen} dynamic");
            assert!(
                off > 5 * on.max(20),
                "{at}: {off} without young cells, {on} with"
            );
            assert!(vx > 0.2 * v, "{at}: mean vx {vx} without young cells");
            if v == 10.0 {
                assert!(off * 2 > seen, "{at}: {off} of {seen}");
            }
        }
        // Standing still no cell enters: the two filters are one, and the wall static.
        let (on, _, seen) = wall_along_the_drive(0.0, 10, range);
        assert_eq!(on, wall_along_the_drive(0.0, 0, range).0);
        assert!(
            on * 100 < seen,
            "standing, range {range} m: {on} of {seen} dynamic"
        );
    }
}

/// A cell that entered the moving grid: at its first measurement (two cycles after it
/// entered) the particles predicted into it carry nothing and its occupied mass is all
/// new-born; for `young_cycles` cycles after that the unexplained part is all new-born
/// (p_B = 1); then the birth probability applies again. With `young_cycles: 0` it is the
/// paper's split from the first measurement on.
#[test]
fn a_cell_is_young_from_its_first_measurement_after_it_enters() {
    for young in [0u32, 3] {
        let p = DogmParams {
            young_cycles: young,
            ..params()
        };
        let mut d = Dogm::new(grid(), p);
        let g0 = *d.geometry();
        // A box moving at 5 m/s into the band that will enter, all cells measured.
        let boxed = |d: &Dogm, k: usize| scene(d.geometry(), [17.0 + 0.5 * k as f64, 5.0], 1.0);
        for k in 0..5 {
            let m = boxed(&d, k);
            step(&mut d, &m);
        }
        // One metre on: five columns enter, the box about to reach them.
        d.follow(g0.origin_x + 11.0, g0.origin_y + 5.0);
        let g = *d.geometry();
        assert_eq!(g.origin_x, g0.origin_x + 1.0);
        let entered = (g.width - 1) + 25 * g.width; // the last column, mid-height
        let with_cell = |d: &Dogm, k: usize, cell: bool| {
            let mut m = boxed(d, k);
            if !cell {
                m.retain(|c| c.index as usize != entered);
            }
            m
        };
        // Not measured in the cycle it enters, nor the next: not yet young.
        for k in 5..7 {
            let m = with_cell(&d, k, false);
            step(&mut d, &m);
            if k == 5 {
                // The box's cells were in the first grid: never young, their particles
                // carry their mass on across the shift.
                for c in box_cells(&m) {
                    let c = *d.cell(c as usize).expect("the box is occupied");
                    assert!(c.predicted > 0.1 && c.persistent > c.newborn, "{c:?}");
                }
            }
        }
        for (age, k) in (0u32..6).zip(7..) {
            let mut m = with_cell(&d, k, true);
            m.iter_mut()
                .find(|c| c.index as usize == entered)
                .unwrap()
                .mass = Mass::occupied(0.9);
            step(&mut d, &m);
            let c = *d.cell(entered).expect("occupied");
            let post = c.persistent + c.newborn;
            assert!((d.masses(entered).0 - post).abs() < 1e-6, "{c:?}");
            let pb = if age < young {
                1.0
            } else {
                p.birth_probability
            };
            let unexplained = pb * (1.0 - c.predicted);
            let newborn = post * unexplained / (c.predicted + unexplained);
            assert!(
                (c.newborn - newborn).abs() < 1e-9,
                "young {young}, age {age}: {c:?}"
            );
            if age == 0 && young > 0 {
                assert_eq!((c.predicted, c.persistent), (0.0, 0.0), "{c:?}");
            }
        }
    }
}

/// One prediction of 200,000 particles at one state: x moves by v·dt, each coordinate takes
/// its own N(0, σ²) noise (σ_x on positions, σ_v on velocities), the four uncorrelated, and
/// each particle's key is its new cell.
#[test]
fn the_prediction_moves_at_constant_velocity_with_independent_noise() {
    let g = grid();
    let params = DogmParams {
        position_noise_m: 0.05,
        velocity_noise_mps: 0.3,
        ..params()
    };
    let mut d = Dogm::new(g, params);
    let n = 200_000;
    for _ in 0..n {
        d.particles.push(10.0, 5.0, 2.0, -1.0, 1.0);
    }
    crate::particles::storage::resize_motion(&mut d.particles, n);
    super::predict::predict(&mut d, 0.1);
    let p = &d.particles;
    let columns = [
        (&p.x, 10.2, 0.05),
        (&p.y, 4.9, 0.05),
        (&p.vx, 2.0, 0.3),
        (&p.vy, -1.0, 0.3),
    ];
    // Every pair's moments: both means and variances, and their correlation.
    let nf = n as f64;
    for (k, &(a, mean_a, sigma_a)) in columns.iter().enumerate() {
        for &(b, mean_b, sigma_b) in &columns[k + 1..] {
            let (mean, cov) = moments(a, b).unwrap();
            for (m, want, var, sigma) in [
                (mean[0], mean_a, cov[0][0], sigma_a),
                (mean[1], mean_b, cov[1][1], sigma_b),
            ] {
                assert!(
                    (m - want).abs() < 5.0 * sigma / nf.sqrt(),
                    "mean {m} vs {want}"
                );
                assert!(
                    (var / (sigma * sigma) - 1.0).abs() < 0.02,
                    "variance {var} vs {}",
                    sigma * sigma
                );
            }
            let r = cov[0][1] / (sigma_a * sigma_b);
            assert!(
                r.abs() < 5.0 / nf.sqrt(),
                "correlation {r} ({mean_a}, {mean_b})"
            );
        }
    }
    for i in 0..n {
        let cell = g
            .index_of(f64::from(p.x[i]), f64::from(p.y[i]))
            .map_or(u32::MAX, |c| c as u32);
        assert_eq!(d.scratch.cells.cells[i], cell, "particle {i}");
    }
}
