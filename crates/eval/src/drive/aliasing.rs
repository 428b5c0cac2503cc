//! The moving grid's alternative, measured: a grid that turns with the vehicle.
//!
//! A vehicle-centred grid can either stay axis-aligned in the world and move by whole
//! cells (dsgrid's, [`dsgrid_fusion::window`]) or turn and slide with the vehicle. The
//! second must resample its cells at every step — each new cell centre falls between four
//! old ones — and every resampling blurs: the thesis's "aliasing effects occur and have to
//! be solved for every map update". [`aliasing`] carries the static world's exact
//! occupancy (1 under an object in the obstacle band, 0 elsewhere) through a drive's poses
//! both ways, with no measurement on the way, and compares what arrives with the exact
//! occupancy at the last pose: all the difference is aliasing. A drive longer than the grid
//! leaves no cell in view throughout, so the drive is cut into stretches of `horizon` steps
//! and each stretch is carried from its own first pose; the counts add up over stretches.
//!
//! - *Rotating*: a grid in the vehicle's frame, resampled each step from the previous
//!   step's grid by bilinear interpolation (nearest-neighbour moves edges by up to half a
//!   cell a step instead of blurring them; both are measured).
//! - *Axis-aligned*: an [`EvidentialGrid`] that follows the vehicle ([`EvidentialGrid::follow`]),
//!   the occupancy written once as masses, no decay.
//!
//! Only cells that stayed in view from the first pose to the last are compared.

use dsgrid_fusion::ground::Band;
use dsgrid_fusion::{CellMass, CellState, EvidentialGrid, GridGeometry, Mass};
use dsgrid_sim::world::{Placed, Ray};
use nalgebra::{Isometry3, Point3, Vector3};

/// How a grid carried through a drive compares with the exact occupancy at its end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Carried {
    /// Cells compared (in view all along).
    pub cells: u64,
    /// Mean |carried − exact| occupancy over them.
    pub mean_error: f64,
    /// Share of the occupied cells (exact) carried below ½: objects blurred away.
    pub lost: f64,
    /// Share of the free cells (exact) carried to ½ or more: ghosts.
    pub ghosts: f64,
}

/// The comparison of the ways to carry a grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aliasing {
    /// Steps each stretch is carried through (the last may be shorter).
    pub horizon: usize,
    /// Stretches of the drive.
    pub stretches: usize,
    /// A grid turning with the vehicle, bilinear resampling.
    pub rotating_bilinear: Carried,
    /// A grid turning with the vehicle, nearest-neighbour resampling.
    pub rotating_nearest: Carried,
    /// The axis-aligned grid moving by whole cells.
    pub aligned: Carried,
}

/// 1 where the vertical through (`x`, `y`) meets one of `solids` inside `band`, else 0.
fn exact(solids: &[Placed], band: &Band, x: f64, y: f64) -> f32 {
    let (lo, hi) = (
        band.ground_z + band.ground_max,
        band.ground_z + band.obstacle_max,
    );
    let (xf, yf) = (x as f32, y as f32);
    let hit = solids.iter().any(|s| {
        xf >= s.aabb.mins.x
            && xf <= s.aabb.maxs.x
            && yf >= s.aabb.mins.y
            && yf <= s.aabb.maxs.y
            && s.aabb.maxs.z >= lo
            && s.aabb.mins.z <= hi
            && s.cast(&Ray::new(Point3::new(xf, yf, lo), Vector3::z()), hi - lo)
                .is_some()
    });
    f32::from(u8::from(hit))
}

/// Counts of a comparison, added over stretches.
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    cells: u64,
    err: f64,
    occ: u64,
    lost: u64,
    free: u64,
    ghosts: u64,
}

impl Tally {
    /// Adds the comparison of `carried` (NaN where a cell left the view) with `truth`.
    fn add(&mut self, carried: &[f32], truth: &[f32]) {
        for (&c, &t) in carried.iter().zip(truth) {
            if c.is_nan() {
                continue;
            }
            self.cells += 1;
            self.err += f64::from((c - t).abs());
            if t >= 0.5 {
                self.occ += 1;
                self.lost += u64::from(c < 0.5);
            } else {
                self.free += 1;
                self.ghosts += u64::from(c >= 0.5);
            }
        }
    }

    fn carried(&self) -> Carried {
        let share = |a: u64, b: u64| {
            if b == 0 {
                f64::NAN
            } else {
                a as f64 / b as f64
            }
        };
        Carried {
            cells: self.cells,
            mean_error: if self.cells == 0 {
                f64::NAN
            } else {
                self.err / self.cells as f64
            },
            lost: share(self.lost, self.occ),
            ghosts: share(self.ghosts, self.free),
        }
    }
}

/// The grid of `width × height` cells of `resolution` centred at `center` of the vehicle's
/// frame at `pose`: the world point of cell (ix, iy)'s centre.
fn rotating_centre(
    pose: &Isometry3<f64>,
    (width, height, resolution): (usize, usize, f64),
    center: [f64; 2],
    ix: usize,
    iy: usize,
) -> (f64, f64) {
    let lx = center[0] + (ix as f64 + 0.5 - width as f64 / 2.0) * resolution;
    let ly = center[1] + (iy as f64 + 0.5 - height as f64 / 2.0) * resolution;
    let p = pose.transform_point(&Point3::new(lx, ly, 0.0));
    (p.x, p.y)
}

/// One resampling step of the rotating grid: `prev` at pose `from` onto pose `to`.
fn resample(
    prev: &[f32],
    (from, to): (&Isometry3<f64>, &Isometry3<f64>),
    size: (usize, usize, f64),
    center: [f64; 2],
    bilinear: bool,
) -> Vec<f32> {
    let (w, h, res) = size;
    let inv = from.inverse();
    let mut out = vec![f32::NAN; w * h];
    for iy in 0..h {
        for ix in 0..w {
            let (x, y) = rotating_centre(to, size, center, ix, iy);
            let l = inv.transform_point(&Point3::new(x, y, 0.0));
            // Continuous cell coordinates in the previous grid (cell centres at k + ½).
            let u = (l.x - center[0]) / res + w as f64 / 2.0 - 0.5;
            let v = (l.y - center[1]) / res + h as f64 / 2.0 - 0.5;
            let at = |i: i64, j: i64| -> f32 {
                if i < 0 || j < 0 || i >= w as i64 || j >= h as i64 {
                    f32::NAN
                } else {
                    prev[j as usize * w + i as usize]
                }
            };
            out[iy * w + ix] = if bilinear {
                let (i, j) = (u.floor(), v.floor());
                let (fx, fy) = (u - i, v - j);
                let (i, j) = (i as i64, j as i64);
                // The four neighbours by weight; one of weight zero (a centre on a cell's
                // row or column) is not read, so the grid's edge stays in view.
                let mut sum = 0.0f64;
                for (di, dj, wt) in [
                    (0, 0, (1.0 - fx) * (1.0 - fy)),
                    (1, 0, fx * (1.0 - fy)),
                    (0, 1, (1.0 - fx) * fy),
                    (1, 1, fx * fy),
                ] {
                    if wt > 1e-9 {
                        sum += wt * f64::from(at(i + di, j + dj));
                    }
                }
                sum as f32
            } else {
                at(u.round() as i64, v.round() as i64)
            };
        }
    }
    out
}

/// Carries the exact occupancy of `solids` through `poses` (the vehicle's, at least one)
/// on a `geometry`-sized grid centred at `center` of the vehicle's frame, both ways, in
/// stretches of `horizon` steps (module documentation).
pub fn aliasing(
    solids: &[Placed],
    band: &Band,
    poses: &[Isometry3<f64>],
    geometry: &GridGeometry,
    center: [f64; 2],
    horizon: usize,
) -> Aliasing {
    let horizon = horizon.max(1);
    let mut tallies = [Tally::default(); 3];
    let mut stretches = 0;
    let mut start = 0;
    loop {
        let end = (start + horizon).min(poses.len() - 1);
        let [a, b, c] = stretch(solids, band, &poses[start..=end], geometry, center);
        tallies[0].add(&a.0, &a.1);
        tallies[1].add(&b.0, &b.1);
        tallies[2].add(&c.0, &c.1);
        stretches += 1;
        if end + 1 >= poses.len() {
            break;
        }
        start = end;
    }
    Aliasing {
        horizon,
        stretches,
        rotating_bilinear: tallies[0].carried(),
        rotating_nearest: tallies[1].carried(),
        aligned: tallies[2].carried(),
    }
}

/// One stretch: (carried, exact) for the rotating grid by bilinear and by nearest
/// resampling and for the axis-aligned grid.
fn stretch(
    solids: &[Placed],
    band: &Band,
    poses: &[Isometry3<f64>],
    geometry: &GridGeometry,
    center: [f64; 2],
) -> [(Vec<f32>, Vec<f32>); 3] {
    let size = (geometry.width, geometry.height, geometry.resolution);
    let (w, h, _) = size;
    let rotating_truth = |pose: &Isometry3<f64>| -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (x, y) = rotating_centre(pose, size, center, i % w, i / w);
                exact(solids, band, x, y)
            })
            .collect()
    };
    let first = &poses[0];
    let last = &poses[poses.len() - 1];
    let end_truth = rotating_truth(last);
    let mut carried = [rotating_truth(first), rotating_truth(first)];
    for pair in poses.windows(2) {
        for (k, bilinear) in [(0, true), (1, false)] {
            carried[k] = resample(&carried[k], (&pair[0], &pair[1]), size, center, bilinear);
        }
    }
    // The axis-aligned grid: follows the same centre points by whole cells.
    let at = |pose: &Isometry3<f64>| {
        let p = pose.transform_point(&Point3::new(center[0], center[1], 0.0));
        (p.x, p.y)
    };
    let mut grid = EvidentialGrid::new(*geometry, 1.0);
    let (x0, y0) = at(first);
    grid.follow(x0, y0);
    let g = *grid.geometry();
    let written: Vec<CellMass> = (0..g.len() as u32)
        .map(|index| {
            let (ix, iy) = g.cell_of_index(index as usize);
            let (x, y) = g.center_of(ix, iy);
            CellMass {
                index,
                mass: if exact(solids, band, x, y) > 0.5 {
                    Mass::occupied(0.9)
                } else {
                    Mass::free(0.9)
                },
            }
        })
        .collect();
    grid.fuse(&written);
    for pose in &poses[1..] {
        let (x, y) = at(pose);
        grid.follow(x, y);
    }
    let g = *grid.geometry();
    let (mut aligned, mut aligned_truth) = (vec![f32::NAN; g.len()], vec![0.0; g.len()]);
    for i in 0..g.len() {
        let (ix, iy) = g.cell_of_index(i);
        let (x, y) = g.center_of(ix, iy);
        aligned_truth[i] = exact(solids, band, x, y);
        aligned[i] = match grid.state_at(i) {
            CellState::Occupied => 1.0,
            CellState::Empty => 0.0,
            CellState::Unknown => f32::NAN,
        };
    }
    let [bilinear, nearest] = carried;
    [
        (bilinear, end_truth.clone()),
        (nearest, end_truth),
        (aligned, aligned_truth),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use dsgrid_sim::scenario::Shape;

    fn boxes() -> Vec<Placed> {
        [
            (8.0, 3.0, 2.25, 0.9, 0.0),
            (15.0, -4.0, 0.5, 0.5, 30.0),
            (20.0, 6.0, 3.0, 0.3, 0.0),
        ]
        .iter()
        .map(|&(x, y, hx, hy, yaw)| {
            Placed::from_shape(&Shape::Box {
                center: [x, y, 0.75],
                half_extents: [hx, hy, 0.75],
                yaw,
            })
        })
        .collect()
    }

    fn geometry() -> GridGeometry {
        GridGeometry::centered(0.0, 0.0, 30.0, 24.0, 0.1)
    }

    /// [`aliasing`] of the test boxes on the test grid, centred 5 m ahead.
    fn carry(poses: &[Isometry3<f64>], horizon: usize) -> Aliasing {
        aliasing(
            &boxes(),
            &Band::default(),
            poses,
            &geometry(),
            [5.0, 0.0],
            horizon,
        )
    }

    /// A drive of 20 steps, 0.7 m a step, turning left by 3° a step.
    fn poses() -> Vec<Isometry3<f64>> {
        let (mut x, mut y, mut yaw) = (0.0f64, 0.0f64, 0.0f64);
        (0..21)
            .map(|k| {
                if k > 0 {
                    yaw += 3f64.to_radians();
                    x += 0.7 * yaw.cos();
                    y += 0.7 * yaw.sin();
                }
                Isometry3::new(Vector3::new(x, y, 0.0), Vector3::z() * yaw)
            })
            .collect()
    }

    /// Moving by whole cells carries the map exactly; resampling a turning grid blurs it
    /// (bilinear) or shifts its edges (nearest), and both lose part of the objects.
    #[test]
    fn whole_cells_carry_the_map_exactly_and_a_turning_grid_aliases() {
        let a = carry(&poses(), 20);
        assert_eq!((a.horizon, a.stretches), (20, 1));
        assert!(a.aligned.cells > 20_000, "{:?}", a.aligned);
        assert_eq!(
            (a.aligned.mean_error, a.aligned.lost, a.aligned.ghosts),
            (0.0, 0.0, 0.0)
        );
        for r in [a.rotating_bilinear, a.rotating_nearest] {
            assert!(r.cells > 20_000, "{r:?}");
            assert!(r.mean_error > 0.005 && r.lost > 0.02, "{r:?}");
        }
    }

    /// Stretches of a drive longer than the grid each compare their own cells: 10-step
    /// stretches of the 20-step drive add up to more cells than one stretch of 20.
    #[test]
    fn stretches_add_their_counts() {
        let whole = carry(&poses(), 20);
        let cut = carry(&poses(), 10);
        assert_eq!(cut.stretches, 2);
        assert!(cut.aligned.cells > whole.aligned.cells);
        assert_eq!(cut.aligned.mean_error, 0.0);
        assert!(cut.rotating_bilinear.mean_error > 0.0);
    }

    /// A vehicle standing still resamples its grid onto itself: no aliasing either way.
    #[test]
    fn a_standing_vehicle_aliases_nothing() {
        let still = vec![Isometry3::new(Vector3::new(1.0, 2.0, 0.0), Vector3::z() * 0.3); 6];
        let a = carry(&still, 2);
        assert_eq!(a.stretches, 3);
        for r in [a.rotating_bilinear, a.rotating_nearest, a.aligned] {
            assert!(
                r.mean_error < 1e-6 && r.lost == 0.0 && r.ghosts == 0.0,
                "{r:?}"
            );
            assert_eq!(r.cells, 3 * geometry().len() as u64);
        }
    }
}
