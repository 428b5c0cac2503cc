//! The exact kernel: the truncated Gaussian over a point's disc of cells, computed per point
//! without tables — the reference the fast path is tested against.

use super::model::FaultTolerant;
use crate::grid::GridGeometry;
use crate::math::erf;

impl FaultTolerant {
    /// The exact kernel weights (no tabulation) of a point at `(x, y)` with standard
    /// deviation `sigma`, as `(cell index, weight)` into `out`: the Gaussian over the cells
    /// whose centres lie within `radius_sigmas`·σ of the point (a disc), renormalised over
    /// the disc, so they sum to 1, less only where the disc reaches past the grid's edge.
    /// The reference the fast path is tested against.
    pub fn kernel(
        &self,
        geometry: &GridGeometry,
        x: f64,
        y: f64,
        sigma: f64,
        out: &mut Vec<(u32, f64)>,
    ) {
        out.clear();
        let s = sigma.max(1e-9);
        let r = self.params.radius_sigmas * s;
        let res = geometry.resolution;
        // A point whose disc misses the grid (or that is not finite) adds nothing.
        let (w, h) = (geometry.width as f64 * res, geometry.height as f64 * res);
        let (u, v) = (x - geometry.origin_x, y - geometry.origin_y);
        if !(u > -r - res && u < w + r + res)
            || (geometry.height > 1 && !(v > -r - res && v < h + r + res))
        {
            return;
        }
        // Cells around the point on one axis, unclipped: (index, centre offset, weight).
        let axis = |c: f64, origin: f64| -> Vec<(i64, f64, f64)> {
            let u = c - origin;
            let lo = ((u - r) / res).floor() as i64;
            let hi = ((u + r) / res).floor() as i64;
            let w = axis_weights(u, s, r, res, lo..=hi);
            (lo..=hi)
                .zip(w)
                .map(|(k, w)| (k, (k as f64 + 0.5) * res - u, w))
                .collect()
        };
        let xs = axis(x, geometry.origin_x);
        let ys = if geometry.height == 1 {
            // A 1-D grid: the whole kernel falls on its single row, no disc.
            vec![(0i64, 0.0, 1.0)]
        } else {
            axis(y, geometry.origin_y)
        };
        let mut cells = Vec::new();
        for &(iy, dy, wy) in &ys {
            for &(ix, dx, wx) in &xs {
                // (A cell in the disc overlaps the ±r box by at least half a cell on
                // each axis, so its weights are positive.)
                if dx * dx + dy * dy <= r * r {
                    cells.push((ix, iy, wx * wy));
                }
            }
        }
        let total: f64 = cells.iter().map(|c| c.2).sum();
        let (w, h) = (geometry.width as i64, geometry.height as i64);
        if total <= 0.0 {
            return;
        }
        for (ix, iy, wt) in cells {
            if (0..w).contains(&ix) && (0..h).contains(&iy) {
                out.push(((iy * w + ix) as u32, wt / total));
            }
        }
    }
}

/// Weights of the cells `cells` (cell k spans [k·res, (k+1)·res)) under a Gaussian centred
/// at `c`: the probability of each cell's part of [c − radius, c + radius]. Not renormalised
/// here: both the exact kernel and the tables renormalise over the disc.
pub(super) fn axis_weights(
    c: f64,
    sigma: f64,
    radius: f64,
    res: f64,
    cells: std::ops::RangeInclusive<i64>,
) -> Vec<f64> {
    // erf of the standardised offset, clipped to the window: Φ(b) − Φ(a) = ½(erf_b − erf_a).
    let erf_at =
        |v: f64| erf((v.clamp(c - radius, c + radius) - c) / (sigma * std::f64::consts::SQRT_2));
    cells
        .map(|k| {
            let a = k as f64 * res;
            (0.5 * (erf_at(a + res) - erf_at(a))).max(0.0)
        })
        .collect()
}
