//! The evidential grid following the vehicle: on a drive that never turns back it holds
//! exactly what a standing grid covering the whole drive holds in the same cells; cells
//! that leave are forgotten; memory stays flat however long the drive.

use dsgrid_fusion::evidential::EvidentialGrid;
use dsgrid_fusion::{CellMass, GridGeometry, Mass};
use proptest::prelude::*;

/// 15 m × 10 m at 0.1 m: 150 × 100 cells, three tiles by two.
fn window() -> GridGeometry {
    GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.1,
        width: 150,
        height: 100,
    }
}

/// The world cell centres of `g`'s cells.
fn centre(g: &GridGeometry, index: usize) -> (f64, f64) {
    let (ix, iy) = g.cell_of_index(index);
    g.center_of(ix, iy)
}

/// A cycle's measurement on `g`: `cells` (a share of the grid picked by the seeds), masses
/// of each kind.
fn measurement(g: &GridGeometry, cells: &[(u32, u8)]) -> Vec<CellMass> {
    let mut out: Vec<CellMass> = cells
        .iter()
        .map(|&(pick, kind)| {
            let index = pick % g.len() as u32;
            let mass = match kind % 3 {
                0 => Mass::occupied(0.2 + f64::from(kind) / 400.0),
                1 => Mass::free(0.3 + f64::from(kind) / 500.0),
                _ => Mass::new(0.3, 0.25),
            };
            CellMass { index, mass }
        })
        .collect();
    out.sort_by_key(|c| c.index);
    out.dedup_by_key(|c| c.index);
    out
}

/// A drive that moves right and down, by steps of up to 3 m and 2 m (beyond the grid's
/// edge now and then), each step with a measurement.
/// One step of a drive: the move (right, down), metres, and the measurement's picks.
type Step = ((f64, f64), Vec<(u32, u8)>);

fn drive() -> impl Strategy<Value = Vec<Step>> {
    let step = (0.0f64..3.0, 0.0f64..2.0);
    let cells = prop::collection::vec((any::<u32>(), any::<u8>()), 0..300);
    prop::collection::vec((step, cells), 1..25)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Every cell, the export, the listing of observed cells and the count of them equal a
    /// standing grid's over the same world cells; the tiles held never exceed the ring.
    #[test]
    fn a_grid_that_never_turns_back_equals_a_standing_grid(drive in drive()) {
        let w = window();
        let standing_g = GridGeometry {
            origin_x: -1.0,
            origin_y: -60.0,
            resolution: 0.1,
            width: 900,
            height: 720,
        };
        let mut moving = EvidentialGrid::new(w, 0.9);
        let mut standing = EvidentialGrid::new(standing_g, 0.9);
        let (mut x, mut y) = (7.5, 5.0);
        for ((dx, dy), cells) in &drive {
            x += dx;
            y -= dy;
            moving.follow(x, y);
            let g = *moving.geometry();
            let z = measurement(&g, cells);
            let mut same: Vec<CellMass> = z
                .iter()
                .map(|c| {
                    let (cx, cy) = centre(&g, c.index as usize);
                    CellMass {
                        index: standing_g.index_of(cx, cy).unwrap() as u32,
                        mass: c.mass,
                    }
                })
                .collect();
            same.sort_by_key(|c| c.index);
            moving.fuse(&z);
            standing.fuse(&same);
            moving.decay();
            standing.decay();
            prop_assert!(moving.allocated_tiles() <= 4 * 3);
        }
        let g = *moving.geometry();
        let at = |i: usize| {
            let (cx, cy) = centre(&g, i);
            standing_g.index_of(cx, cy).unwrap()
        };
        let exported = moving.to_occupancy_grid();
        let standing_export = standing.to_occupancy_grid();
        let mut observed = 0;
        for i in 0..g.len() {
            prop_assert_eq!(moving.mass_at(i), standing.mass_at(at(i)), "cell {}", i);
            prop_assert_eq!(exported[i], standing_export[at(i)]);
            observed += usize::from(standing.mass_at(at(i)) != Mass::VACUOUS);
        }
        let mut listed = Vec::new();
        moving.for_each_observed(|i, m| listed.push((i, m)));
        prop_assert!(listed.iter().all(|&(i, m)| m == standing.mass_at(at(i))));
        prop_assert_eq!(listed.len(), moving.observed_cells());
        // Written and vacuous cells aside (a measurement can leave a cell vacuous), the
        // listing holds every cell with mass.
        prop_assert!(listed.len() >= observed);
        let mut cols = Vec::new();
        moving.for_each_observed_in(20..=90, 10..=60, |i, _| cols.push(i));
        let want: Vec<usize> = listed
            .iter()
            .map(|&(i, _)| i)
            .filter(|i| (20..=90).contains(&(i % 150)) && (10..=60).contains(&(i / 150)))
            .collect();
        cols.sort_unstable();
        let mut want = want;
        want.sort_unstable();
        prop_assert_eq!(cols, want);
    }
}

/// Out 3 m and back: the cells that left are unknown when they come back; those that
/// stayed keep their mass.
#[test]
fn cells_that_leave_are_forgotten() {
    let mut grid = EvidentialGrid::new(window(), 0.98);
    let g = window();
    let all: Vec<CellMass> = (0..g.len() as u32)
        .map(|index| CellMass {
            index,
            mass: Mass::occupied(0.7),
        })
        .collect();
    grid.fuse(&all);
    grid.follow(7.5 + 3.0, 5.0);
    assert_eq!(grid.observed_cells(), g.len() - 30 * 100);
    grid.follow(7.5, 5.0);
    assert_eq!(*grid.geometry(), g);
    for i in 0..g.len() {
        let m = grid.mass_at(i);
        if i % 150 < 30 {
            assert_eq!(m, Mass::VACUOUS, "{i}");
        } else {
            // Stored in single precision.
            assert!(
                (m.occupied - 0.7).abs() < 1e-6 && m.free == 0.0,
                "{i} {m:?}"
            );
        }
    }
    let exported = grid.to_occupancy_grid();
    assert!(exported
        .iter()
        .enumerate()
        .all(|(i, &v)| (v == -1) == (i % 150 < 30)));
}

/// A 1 km drive at 0.5 m a step with every cell measured each step: the tiles held stay at
/// the ring's twelve, and the memory at what the first steps took.
#[test]
fn memory_stays_flat_over_a_kilometre() {
    let mut grid = EvidentialGrid::new(window(), 0.98);
    let mut peak_early = 0;
    for k in 0..2_000 {
        grid.follow(7.5 + 0.5 * k as f64, 5.0 + 0.1 * (k % 7) as f64);
        let g = *grid.geometry();
        let z: Vec<CellMass> = (0..g.len() as u32)
            .step_by(3)
            .map(|index| CellMass {
                index,
                mass: Mass::free(0.4),
            })
            .collect();
        grid.fuse(&z);
        grid.decay();
        if k < 200 {
            peak_early = peak_early.max(grid.memory_bytes());
        } else {
            assert!(grid.memory_bytes() <= peak_early, "{k}");
        }
        assert!(grid.allocated_tiles() <= 12);
    }
    assert!(grid.geometry().origin_x > 990.0);
}
