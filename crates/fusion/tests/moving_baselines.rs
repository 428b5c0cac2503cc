//! The Bayesian baselines following the vehicle (`LogOddsGrid::follow`,
//! `OctoMapGrid::follow`): on a drive that never turns back each holds exactly what a
//! standing grid covering the whole drive holds in the same cells, voxel for voxel, and
//! moves on the same window as the DS map.

use dsgrid_fusion::baseline::{LogOddsGrid, LogOddsParams, Misses, OctoMapGrid};
use dsgrid_fusion::ground::{Band, Label};
use dsgrid_fusion::sensor_model::ScanInput;
use dsgrid_fusion::{EvidentialGrid, GridGeometry};
use nalgebra::Point3;
use proptest::prelude::*;

/// 150 × 100 cells of 0.125 m (binary-exact, so a world point falls in the same lattice
/// cell whichever grid's origin it is measured from).
fn window() -> GridGeometry {
    GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.125,
        width: 150,
        height: 100,
    }
}

/// A grid on the same lattice covering every window of the drives below.
fn standing() -> GridGeometry {
    GridGeometry {
        origin_x: -1.0,
        origin_y: -60.0,
        resolution: 0.125,
        width: 720,
        height: 600,
    }
}

/// One step of a drive: the move (right, down), metres, and the scan's returns as
/// (forward, left, height) picks in [0, 1).
type Step = ((f64, f64), Vec<(f64, f64, f64)>);

fn drive() -> impl Strategy<Value = Vec<Step>> {
    let step = (0.0f64..3.0, 0.0f64..2.0);
    let returns = prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 0..200);
    prop::collection::vec((step, returns), 1..16)
}

/// The scan at (`x`, `y`): returns within 8 m × 5 m of the sensor 1.9 m up (inside the
/// window), a third of them ground, the others in or above the obstacle band.
fn scan(x: f64, y: f64, picks: &[(f64, f64, f64)]) -> (Vec<Point3<f32>>, Vec<Label>, Point3<f32>) {
    let band = Band::default();
    let points: Vec<Point3<f32>> = picks
        .iter()
        .map(|&(u, v, z)| {
            let h = if z < 0.33 { 0.05 } else { 3.0 * z - 0.9 };
            Point3::new(
                (x + 16.0 * u - 8.0) as f32,
                (y + 10.0 * v - 5.0) as f32,
                h as f32,
            )
        })
        .collect();
    let labels = points.iter().map(|p| band.label(p.z)).collect();
    (points, labels, Point3::new(x as f32, y as f32, 1.9))
}

/// The standing grid's index of the moving grid's cell `index`.
fn same_cell(g: &GridGeometry, index: usize) -> usize {
    let (ix, iy) = g.cell_of_index(index);
    let (cx, cy) = g.center_of(ix, iy);
    standing()
        .index_of(cx, cy)
        .expect("the standing grid covers the drive")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    /// Every cell's probability and state (log-odds with beams and with forgetting, and
    /// OctoMap's every voxel) equal a standing grid's over the same world cells, and the
    /// windows are the DS map's.
    #[test]
    fn baselines_that_never_turn_back_equal_standing_ones(drive in drive()) {
        let (w, s, band) = (window(), standing(), Band::default());
        let params = LogOddsParams { misses: Misses::Beams, forgetting: 0.95, ..Default::default() };
        let mut lo = (LogOddsGrid::new(w, params), LogOddsGrid::new(s, params));
        let mut om = (OctoMapGrid::new(w, &band, &params), OctoMapGrid::new(s, &band, &params));
        let mut ds = EvidentialGrid::new(w, 0.9);
        let (mut x, mut y) = (9.375, 6.25);
        for ((dx, dy), picks) in &drive {
            x += dx;
            y -= dy;
            lo.0.follow(x, y);
            om.0.follow(x, y);
            ds.follow(x, y);
            prop_assert_eq!(lo.0.geometry(), ds.geometry());
            prop_assert_eq!(om.0.geometry(), ds.geometry());
            let (points, labels, origin) = scan(x, y, picks);
            let input = ScanInput { points: &points, labels: &labels, origins: &[origin], ground_z: 0.0 };
            for grid in [&mut lo.0, &mut lo.1] {
                grid.update(&input);
                grid.end_cycle();
            }
            om.0.update(&input);
            om.1.update(&input);
        }
        let g = *lo.0.geometry();
        let layers = om.0.layers().1;
        prop_assert!(layers > 0);
        for i in 0..g.len() {
            let j = same_cell(&g, i);
            prop_assert_eq!(lo.0.probability(i), lo.1.probability(j), "log-odds cell {}", i);
            prop_assert_eq!(lo.0.state(i), lo.1.state(j));
            prop_assert_eq!(om.0.state(i), om.1.state(j), "OctoMap cell {}", i);
            for layer in 0..layers {
                prop_assert_eq!(om.0.voxel(i, layer), om.1.voxel(j, layer));
            }
        }
    }
}

/// Out 3 m and back: the cells that left are unobserved when they come back; those that
/// stayed keep their evidence.
#[test]
fn cells_that_leave_are_forgotten() {
    let (w, band, params) = (window(), Band::default(), LogOddsParams::default());
    let mut lo = LogOddsGrid::new(w, params);
    let mut om = OctoMapGrid::new(w, &band, &params);
    // An obstacle return in every cell, from a sensor above it.
    let points: Vec<Point3<f32>> = (0..w.len())
        .map(|i| {
            let (ix, iy) = w.cell_of_index(i);
            let (cx, cy) = w.center_of(ix, iy);
            Point3::new(cx as f32, cy as f32, 1.0)
        })
        .collect();
    let labels = vec![Label::Obstacle; points.len()];
    let origins: Vec<Point3<f32>> = points.iter().map(|p| Point3::new(p.x, p.y, 1.9)).collect();
    let input = ScanInput {
        points: &points,
        labels: &labels,
        origins: &origins,
        ground_z: 0.0,
    };
    lo.update(&input);
    om.update(&input);
    let (cx, cy) = (9.375, 6.25);
    lo.follow(cx + 3.0, cy);
    om.follow(cx + 3.0, cy);
    lo.follow(cx, cy);
    om.follow(cx, cy);
    assert_eq!(*lo.geometry(), w);
    assert_eq!(*om.geometry(), w);
    use dsgrid_fusion::CellState::{Occupied, Unknown};
    for i in 0..w.len() {
        let left = i % 150 < 24;
        let want = if left { Unknown } else { Occupied };
        assert_eq!((lo.state(i), om.state(i)), (want, want), "cell {i}");
    }
}
