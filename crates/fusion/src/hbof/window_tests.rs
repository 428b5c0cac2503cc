//! The HBOF on a grid that follows the vehicle ([`crate::window`]).

use super::*;
use crate::cell_mass::CellMass;
use crate::grid::GridGeometry;
use crate::mass::Mass;
use crate::tracker::{Tracker, TrackerInput};

/// 20 m × 10 m at 0.2 m: 100 × 50 cells, origin (0, 0).
fn grid() -> GridGeometry {
    GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.2,
        width: 100,
        height: 50,
    }
}

/// The mass of every cell of `g`: occupied (0.9) inside the 0.9 m square box centred at
/// `center`, free (0.6) elsewhere (a box edge between cell centres, so no rounding of a
/// moving origin changes which cells it covers).
fn scene(g: &GridGeometry, center: [f64; 2]) -> Vec<Mass> {
    (0..g.len())
        .map(|index| {
            let (ix, iy) = g.cell_of_index(index);
            let (x, y) = g.center_of(ix, iy);
            if (x - center[0]).abs() < 0.45 && (y - center[1]).abs() < 0.45 {
                Mass::occupied(0.9)
            } else {
                Mass::free(0.6)
            }
        })
        .collect()
}

/// One cycle on the grid where it is now: the box at `now`, the prior the scene with the
/// box at `before`.
fn step(h: &mut Hbof, now: [f64; 2], before: [f64; 2]) {
    let g = *Tracker::geometry(h);
    let measurement: Vec<CellMass> = scene(&g, now)
        .into_iter()
        .enumerate()
        .map(|(index, mass)| CellMass {
            index: index as u32,
            mass,
        })
        .collect();
    h.step(&TrackerInput {
        measurement: &measurement,
        prior: &scene(&g, before),
        dt: 0.1,
    });
}

/// The local cells of the box at `center` on `g`.
fn box_cells(g: &GridGeometry, center: [f64; 2]) -> Vec<u32> {
    let m = scene(g, center);
    (0..g.len() as u32)
        .filter(|&c| m[c as usize].occupied > 0.0)
        .collect()
}

fn params(particles: usize) -> HbofParams {
    HbofParams {
        particles,
        ..HbofParams::default()
    }
}

/// The box moving at (3, 0) m/s at `k`.
fn box_at(k: usize) -> [f64; 2] {
    [6.0 + 0.3 * k as f64, 5.0]
}

/// The grid follows a vehicle driving at (2, 1) m/s — a cell a frame in x — past a box
/// moving at (3, 0) m/s: the HBOF's estimate on the box converges to the box's velocity in
/// the world as it does on a grid that stands still, and the grid's centre stays within
/// half a cell of the vehicle.
#[test]
fn a_moving_box_is_tracked_in_the_world_while_the_grid_follows_the_vehicle() {
    let mut moving = Hbof::new(grid(), params(30_000));
    // A standing grid as large as the drive.
    let wide = GridGeometry {
        width: 250,
        ..grid()
    };
    let mut still = Hbof::new(wide, params(30_000));
    for k in 1..40 {
        let ego = [10.0 + 0.2 * k as f64, 5.0 + 0.1 * k as f64];
        moving.follow(ego[0], ego[1]);
        let g = *Tracker::geometry(&moving);
        let cx = g.origin_x + g.width as f64 * g.resolution / 2.0;
        let cy = g.origin_y + g.height as f64 * g.resolution / 2.0;
        assert!((cx - ego[0]).abs() <= 0.1 + 1e-9 && (cy - ego[1]).abs() <= 0.1 + 1e-9);
        step(&mut moving, box_at(k), box_at(k - 1));
        step(&mut still, box_at(k), box_at(k - 1));
    }
    let g = *Tracker::geometry(&moving);
    assert!(g.origin_x > 7.5 && g.origin_y > 3.5, "{g:?}");
    let cells = box_cells(&g, box_at(39));
    assert!(cells.len() >= 16, "{}", cells.len());
    let (v, _) = moving.velocity_of(&cells).expect("a velocity on the box");
    let (w, _) = still
        .velocity_of(&box_cells(&wide, box_at(39)))
        .expect("a velocity on the box");
    assert!((v[0] - 3.0).abs() < 0.5 && v[1].abs() < 0.5, "{v:?}");
    assert!(
        (v[0] - w[0]).abs() < 0.4 && (v[1] - w[1]).abs() < 0.4,
        "{v:?} {w:?}"
    );
    // The box is dynamic; the cells far from it are not.
    let dynamic = crate::label::LabelRule::default().dynamic_cells(&moving);
    assert!(dynamic.iter().any(|c| cells.contains(&c.index)));
    for c in &dynamic {
        let (ix, iy) = g.cell_of_index(c.index as usize);
        let (x, y) = g.center_of(ix, iy);
        assert!(
            (x - box_at(39)[0]).abs() < 2.0 && (y - 5.0).abs() < 1.0,
            "{x} {y}"
        );
    }
}

/// The cells a shift brings in are unknown (½, ½) without particles; the others keep their
/// static part, dynamic mass and velocity, now at their new indices; the particles of the
/// cells that left carry no weight and are gone after the next cycle.
#[test]
fn cells_that_enter_the_moving_grid_are_unknown() {
    let mut h = Hbof::new(grid(), params(20_000));
    let g = grid();
    for k in 1..8 {
        step(
            &mut h,
            [1.0 + 0.3 * k as f64, 5.0],
            [0.7 + 0.3 * k as f64, 5.0],
        );
    }
    // The box is at (3.1, 5): 4 m right of the start the grid's first 20 columns leave.
    let box_cell = g.index_of(3.1, 5.1).unwrap();
    let kept = (
        h.static_part(box_cell),
        h.dynamic_mass(box_cell),
        h.cell_velocity(box_cell).map(|v| (v.mean, v.covariance)),
    );
    assert!(kept.1 > 0.1, "{kept:?}");
    let far = g.index_of(12.1, 7.1).unwrap();
    let far_kept = h.static_part(far);
    assert!(far_kept.1 > 0.6, "{far_kept:?}");
    h.follow(11.0, 5.0);
    let moved = *Tracker::geometry(&h);
    assert!((moved.origin_x - 1.0).abs() < 1e-9 && moved.origin_y == 0.0);
    let at = moved.index_of(3.1, 5.1).unwrap();
    assert_eq!(h.static_part(at), kept.0);
    assert_eq!(h.dynamic_mass(at), kept.1);
    assert_eq!(h.cell_velocity(at).map(|v| (v.mean, v.covariance)), kept.2);
    assert_eq!(h.static_part(moved.index_of(12.1, 7.1).unwrap()), far_kept);
    for iy in 0..moved.height {
        for ix in moved.width - 5..moved.width {
            let c = iy * moved.width + ix;
            assert_eq!(h.static_part(c), (0.5, 0.5));
            assert_eq!(h.dynamic_mass(c), 0.0);
            assert_eq!(h.cell_velocity(c), None);
        }
    }
    // 4 m further: the box leaves on the left; the particles there weigh nothing at once,
    // and none outside the grid is left after a cycle.
    fn weight_left_of(h: &Hbof, edge: f64) -> (usize, f64) {
        let p = h.particles();
        let left: Vec<usize> = (0..p.len()).filter(|&i| f64::from(p.x[i]) < edge).collect();
        let w = left.iter().map(|&i| f64::from(p.w[i])).sum();
        (left.len(), w)
    }
    let (n, w) = weight_left_of(&h, 5.0);
    assert!(n > 0 && w > 0.0, "{n} {w}");
    h.follow(15.0, 5.0);
    assert!((Tracker::geometry(&h).origin_x - 5.0).abs() < 1e-9);
    assert_eq!(weight_left_of(&h, 5.0), (n, 0.0));
    let g = *Tracker::geometry(&h);
    step(&mut h, [-20.0, 5.0], [-20.0, 5.0]);
    let p = h.particles();
    assert!(
        (0..p.len()).all(|i| g.index_of(f64::from(p.x[i]), f64::from(p.y[i])).is_some()),
        "a particle outside the grid"
    );
    assert!(crate::label::LabelRule::default()
        .dynamic_cells(&h)
        .is_empty());
}

/// Before the grid first moves, following the point it is centred on changes nothing:
/// the same particles and masses as a tracker that never follows.
#[test]
fn following_without_a_shift_changes_nothing() {
    let mut a = Hbof::new(grid(), params(10_000));
    let mut b = Hbof::new(grid(), params(10_000));
    for k in 1..6 {
        a.follow(10.0, 5.0);
        step(&mut a, box_at(k), box_at(k - 1));
        step(&mut b, box_at(k), box_at(k - 1));
    }
    assert_eq!(a.window().offsets(), (0, 0));
    assert_eq!(a.particles(), b.particles());
    assert_eq!((&a.p_occ0, &a.p_emp0), (&b.p_occ0, &b.p_emp0));
}

/// With the grid moving, results are bit-identical for 1 and 3 threads.
#[test]
fn a_moving_grid_gives_the_same_results_for_any_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut h = Hbof::new(grid(), params(20_000));
            for k in 1..9 {
                h.follow(10.0 + 0.3 * k as f64, 5.0 - 0.2 * k as f64);
                step(&mut h, box_at(k), box_at(k - 1));
            }
            (
                h.particles().clone(),
                h.p_occ0.clone(),
                h.p_emp0.clone(),
                h.moving_cells(),
            )
        })
    };
    assert_eq!(run(3), run(1));
}
