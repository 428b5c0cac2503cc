//! Points → spreads: each point's cell, sub-cell slot, kernel table and unit counts, for
//! the points whose kernel reaches the grid.

use super::model::{FaultTolerant, OFFSETS, RANGE_BAND};
use super::table::{cached_kernel, AxisKernel};
use crate::grid::GridGeometry;
use crate::sensor_model::vlp16::point_counts;
use crate::sensor_model::vlp16::MAX_RANGE;
use crate::sensor_model::{Counts, ScanInput};

/// One point ready for accumulation.
pub(super) struct Spread {
    /// Cell of the point (may lie outside the grid).
    pub(super) ix: i64,
    pub(super) iy: i64,
    /// Sub-cell offsets.
    pub(super) qx: usize,
    pub(super) qy: usize,
    /// Kernel table index.
    pub(super) kernel: usize,
    /// Unit counts of the point: which channel and how much.
    pub(super) counts: Counts,
}

/// Sub-cell slot of a coordinate `f` in cells.
pub(super) fn slot(f: f64) -> (i64, usize) {
    let i = f.floor();
    let q = (((f - i) * OFFSETS as f64) as usize).min(OFFSETS - 1);
    (i as i64, q)
}

impl FaultTolerant {
    /// Kernel tables for every σ level the scan needs, and the points to spread.
    pub(super) fn prepare(
        &self,
        scan: &ScanInput<'_>,
        g: &GridGeometry,
    ) -> (Vec<std::rc::Rc<AxisKernel>>, Vec<Spread>) {
        let p = &self.params;
        let area = g.cell_area();
        let res = g.resolution;
        let one_row = g.height == 1;
        let by_range = p.heading_sigma_deg > 0.0;
        let levels = if by_range {
            (MAX_RANGE / RANGE_BAND).ceil() as usize + 1
        } else {
            1
        };
        let mut table: Vec<Option<usize>> = vec![None; levels];
        let mut kernels: Vec<std::rc::Rc<AxisKernel>> = Vec::new();
        let mut spreads = Vec::with_capacity(scan.points.len());
        for (i, pt) in scan.points.iter().enumerate() {
            let Some(counts) = point_counts(&self.model, scan, i, 1.0, area) else {
                continue;
            };
            let level = if by_range {
                let o = scan.origin(i);
                let r = f64::from((pt.x - o.x).hypot(pt.y - o.y));
                ((r / RANGE_BAND) as usize).min(levels - 1)
            } else {
                0
            };
            let k = *table[level].get_or_insert_with(|| {
                let sigma = p.sigma_at((level as f64 + 0.5) * RANGE_BAND).max(1e-9);
                kernels.push(cached_kernel(sigma, p.radius_sigmas * sigma, res));
                kernels.len() - 1
            });
            let fx = (f64::from(pt.x) - g.origin_x) / res;
            let fy = if one_row {
                0.5
            } else {
                (f64::from(pt.y) - g.origin_y) / res
            };
            // The kernel spans the cells floor(f) ± half: it reaches the grid exactly when
            // −half ≤ f < n + half. Tested on the float, so a point that is not finite or
            // far away is skipped before any cell arithmetic could overflow.
            let hx = kernels[k].half as f64;
            let hy = if one_row { 0.0 } else { hx };
            let reaches =
                fx >= -hx && fx < g.width as f64 + hx && fy >= -hy && fy < g.height as f64 + hy;
            if !reaches {
                continue;
            }
            let (ix, qx) = slot(fx);
            let (iy, qy) = if one_row { (0, 0) } else { slot(fy) };
            spreads.push(Spread {
                ix,
                iy,
                qx,
                qy,
                kernel: k,
                counts,
            });
        }
        (kernels, spreads)
    }
}
