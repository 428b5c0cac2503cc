//! The striped accumulator: every point's scaled kernel rows added into dense per-channel
//! buffers over the scan's bounding box, in row stripes of at most [`STRIPE_CELLS`] cells,
//! read out in cell order.

use super::bpa::combine;
use super::model::{FaultTolerant, COUNT_CUTOFF, OFFSETS};
use super::spread::Spread;
use super::table::AxisKernel;
use crate::cell_mass::CellMass;
use crate::mass::Mass;

/// Reused accumulators (per thread): zero outside a call.
#[derive(Default)]
pub(super) struct Scratch {
    pub(super) channels: [Vec<f32>; 3],
    pub(super) touched: Vec<(usize, usize)>,
}

thread_local! {
    pub(super) static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// What one accumulation pass reads.
pub(super) struct Accumulation<'a> {
    pub(super) kernels: &'a [std::rc::Rc<AxisKernel>],
    pub(super) unit: &'a AxisKernel,
    pub(super) one_row: bool,
    pub(super) spreads: &'a [Spread],
    /// Columns x0..x1, rows y0..y1 of the grid.
    pub(super) bbox: (i64, i64, i64, i64),
    pub(super) stripe_rows: i64,
    pub(super) per_point: bool,
    pub(super) mean: f64,
    pub(super) ln_fa: f64,
    pub(super) row_width: usize,
}

impl FaultTolerant {
    /// Spreads every point into the accumulators, stripe by stripe, and reads each stripe
    /// out into `out` in cell order (clearing what it read).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn accumulate(
        &self,
        a: &Accumulation<'_>,
        obstacle: &mut [f32],
        ground: &mut [f32],
        ln_md: &mut [f32],
        touched: &mut [(usize, usize)],
        out: &mut Vec<CellMass>,
    ) {
        let (x0, x1, y0, y1) = a.bbox;
        let bw = (x1 - x0) as usize;
        let (kernels, spreads, per_point, stripe_rows) =
            (a.kernels, a.spreads, a.per_point, a.stripe_rows);
        let ykernel = |k: usize| if a.one_row { a.unit } else { &kernels[k] };
        let mut sy0 = y0;
        while sy0 < y1 {
            let sy1 = (sy0 + stripe_rows).min(y1);
            for s in spreads {
                let kx = &kernels[s.kernel];
                let ky = ykernel(s.kernel);
                let (hx, hy) = (kx.half as i64, ky.half as i64);
                if s.iy + hy < sy0 || s.iy - hy >= sy1 {
                    continue;
                }
                let wx = kx.row(s.qx);
                let wy = ky.row(s.qy);
                let chords = ky.chords(s.qy);
                // The disc: per kernel row, the kernel columns inside it; normalised over
                // the whole disc so the point counts once.
                let inv_total = if a.one_row {
                    // A 1-D grid: the cells whose centres lie within the radius, as in
                    // the exact kernel.
                    let (lo, hi) = kx.within(s.qx, kx.radius);
                    let t = kx.sum(s.qx, lo, hi);
                    if t > 0.0 {
                        1.0 / t
                    } else {
                        0.0
                    }
                } else {
                    kx.inv_total[s.qx * OFFSETS + s.qy]
                };
                if inv_total == 0.0 {
                    continue;
                }
                // Columns of the kernel inside the grid.
                let gx0 = (x0 - (s.ix - hx)).max(0) as usize;
                let gx1 = (x1 - (s.ix - hx)).max(0) as usize;
                let ky0 = (sy0 - (s.iy - hy)).max(0) as usize;
                let ky1 = ((sy1 - (s.iy - hy)).max(0) as usize).min(wy.len());
                let c = &s.counts;
                let (value, channel) = if c.obstacle > 0.0 {
                    (c.obstacle * inv_total, &mut *obstacle)
                } else {
                    (c.ground * inv_total, &mut *ground)
                };
                let ln_value = c.ln_alpha_md * inv_total;
                let table = if kx.spans.is_empty() || a.one_row {
                    &[][..]
                } else {
                    let w = kx.width();
                    &kx.spans[(s.qx * OFFSETS + s.qy) * w..][..w]
                };
                for k in ky0..ky1 {
                    let (lo, hi) = if let Some(&(lo, hi)) = table.get(k) {
                        (usize::from(lo), usize::from(hi))
                    } else {
                        let ch = if a.one_row { kx.radius } else { chords[k] };
                        if ch < 0.0 {
                            continue;
                        }
                        kx.within(s.qx, ch)
                    };
                    let (lo, hi) = (lo.max(gx0), hi.min(gx1));
                    if lo >= hi {
                        continue;
                    }
                    let c0 = (s.ix - hx + lo as i64 - x0) as usize;
                    let c1 = c0 + (hi - lo);
                    let row = (s.iy - hy + k as i64 - sy0) as usize;
                    let base = row * bw;
                    let t = &mut touched[row];
                    *t = (t.0.min(c0), t.1.max(c1));
                    let wyk = wy[k];
                    let scale = (value * f64::from(wyk)) as f32;
                    for (a, &wk) in channel[base + c0..base + c1].iter_mut().zip(&wx[lo..hi]) {
                        *a += scale * wk;
                    }
                    if per_point && c.ground > 0.0 {
                        let scale = (ln_value * f64::from(wyk)) as f32;
                        for (a, &wk) in ln_md[base + c0..base + c1].iter_mut().zip(&wx[lo..hi]) {
                            *a += scale * wk;
                        }
                    }
                }
            }
            // Read the touched part of each row out in cell order, and clear it.
            self.read_out(
                a,
                (sy0, sy1),
                [&mut *obstacle, &mut *ground, &mut *ln_md],
                touched,
                out,
            );
            sy0 = sy1;
        }
    }

    /// Reads the touched part of each row of stripe `sy0..sy1` out into `out` in cell order,
    /// and clears it.
    fn read_out(
        &self,
        a: &Accumulation<'_>,
        (sy0, sy1): (i64, i64),
        [obstacle, ground, ln_md]: [&mut [f32]; 3],
        touched: &mut [(usize, usize)],
        out: &mut Vec<CellMass>,
    ) {
        let bw = (a.bbox.1 - a.bbox.0) as usize;
        let (x0, per_point) = (a.bbox.0, a.per_point);
        for (row, t) in touched.iter_mut().enumerate().take((sy1 - sy0) as usize) {
            let (lo, hi) = *t;
            if lo >= hi {
                continue;
            }
            let base = row * bw;
            let gy = (sy0 as usize + row) * a.row_width + x0 as usize;
            let cut = COUNT_CUTOFF as f32;
            for col in lo..hi {
                let k = base + col;
                let (o, gr) = (obstacle[k], ground[k]);
                if o < cut && gr < cut {
                    continue;
                }
                let ln = if per_point { ln_md[k] } else { 0.0 };
                let mass = self.bpa_fast(f64::from(o), f64::from(gr), f64::from(ln), a);
                out.push(CellMass {
                    index: (gy + col) as u32,
                    mass,
                });
            }
            obstacle[base + lo..base + hi].fill(0.0);
            ground[base + lo..base + hi].fill(0.0);
            if per_point {
                ln_md[base + lo..base + hi].fill(0.0);
            }
            *t = (usize::MAX, 0);
        }
    }

    /// [`FaultTolerant::bpa`] of counts at or above the cut-off, with ln α_FA precomputed.
    fn bpa_fast(&self, obstacle: f64, ground: f64, ln_alpha_md: f64, a: &Accumulation<'_>) -> Mass {
        let ln_md = if a.per_point {
            ln_alpha_md
        } else {
            ground * a.mean
        };
        combine(obstacle, a.ln_fa, ln_md)
    }
}
