//! The fault-tolerant sensor model (thesis §2.2.3, Eq. 2.14; METHOD.md §3.3).
//!
//! **The concept.** A point is only as well placed as the pose it was transformed with. With
//! a position uncertainty of density P(x, μ), a point does not count for one cell but for
//! every cell in proportion to the probability that it belongs there:
//! n(C) = ∫∫_C Σ_i P(x, z_i) dx. Here P is an isotropic Gaussian truncated to a disc of
//! radius `radius_sigmas`·σ (the cells whose centres lie in it) and renormalised over the
//! disc, so a point still counts once (less where the disc reaches past the grid's edge). σ may grow with range:
//! σ(r) = √(σ₀² + (r·σ_θ)²) for a heading error σ_θ, which moves a point at range r by
//! about r·σ_θ.
//!
//! **The measurement** of a cell is the Dempster combination of its obstacle support
//! (m(O) = 1 − α_FA^{n_O}) and its ground support (m(F) = 1 − α_MD^{n_G}), both with
//! fractional counts. The integer model's case 4 ("a cell with both counts is an obstacle")
//! is not used: with a kernel nearly every cell near an obstacle has some n_O > 0, and
//! case 4 would throw its ground evidence away (the correction of METHOD.md §3.3). Cells whose
//! counts are both below [`COUNT_CUTOFF`] give no measurement. With `model.free_space` set,
//! the swept free space is added as in the plain model (cells with obstacle support keep
//! it; the others combine both free masses).
//!
//! **Speed.** The Gaussian is separable. Its weights along each axis, their prefix sums and
//! the disc's half-chords are tabulated once per scan for [`OFFSETS`] sub-cell positions of
//! the point (the point is placed at the centre of its 1/64-cell slot: at most res/128 off,
//! 0.8 mm at 0.1 m cells) and, with a heading error, per 0.5 m range band. Each point then
//! adds, row by row of the disc, a scaled table row into a dense accumulator over the scan's bounding box (in row stripes of at most
//! [`STRIPE_CELLS`] cells, so memory stays bounded), and the touched part of each row is
//! read out in cell order. Accumulation runs in point order: the result is deterministic.
//!
//! Files: `params.rs` (σ₀, σ_θ, the radius), `exact.rs` (the exact kernel, the reference),
//! `table.rs` (the tabulated per-axis kernels and their cache), `spread.rs` (points → cells,
//! slots and kernel tables), `accumulate.rs` (the striped accumulator), `bpa.rs` (counts →
//! mass).

mod accumulate;
mod bpa;
mod exact;
mod model;
mod params;
mod spread;
mod table;
#[cfg(test)]
mod tests;

pub use model::{FaultTolerant, COUNT_CUTOFF, OFFSETS, RANGE_BAND, STRIPE_CELLS};
pub use params::FaultTolerantParams;

use super::scan::{ScanInput, SensorModel};
use super::vlp16::mean_ln;
use crate::cell_mass::CellMass;
use crate::grid::GridGeometry;
use accumulate::{Accumulation, SCRATCH};
use table::AxisKernel;

impl SensorModel for FaultTolerant {
    fn measure(&self, scan: &ScanInput<'_>, g: &GridGeometry, out: &mut Vec<CellMass>) {
        out.clear();
        let model = &self.model;
        let (kernels, spreads) = self.prepare(scan, g);
        if spreads.is_empty() {
            crate::sensor_model::free_space::add_free_space(
                model.free_space.as_ref(),
                scan,
                g,
                out,
            );
            return;
        }
        let unit = AxisKernel::unit();
        let one_row = g.height == 1;
        let ykernel = |k: usize| if one_row { &unit } else { &kernels[k] };
        let (w, h) = (g.width as i64, g.height as i64);
        // Bounding box of all kernels, clipped to the grid.
        let (mut x0, mut x1, mut y0, mut y1) = (w, 0i64, h, 0i64);
        for s in &spreads {
            let hx = kernels[s.kernel].half as i64;
            let hy = ykernel(s.kernel).half as i64;
            x0 = x0.min((s.ix - hx).max(0));
            x1 = x1.max((s.ix + hx + 1).min(w));
            y0 = y0.min((s.iy - hy).max(0));
            y1 = y1.max((s.iy + hy + 1).min(h));
        }
        let bw = (x1 - x0) as usize;
        let stripe_rows = (STRIPE_CELLS / bw).max(1) as i64;
        let per_point = matches!(model.alpha_md, crate::sensor_model::AlphaMdMode::PerPoint);
        let mean = mean_ln(model, scan, g);
        let rows = (stripe_rows.min(y1 - y0)) as usize;
        let ln_fa = model.alpha_fa.ln();
        SCRATCH.with_borrow_mut(|scratch| {
            let [obstacle, ground, ln_md] = &mut scratch.channels;
            for (c, on) in [
                (&mut *obstacle, true),
                (&mut *ground, true),
                (&mut *ln_md, per_point),
            ] {
                // Cleared after each use, so only growth needs zeroing.
                if on && c.len() < rows * bw {
                    c.resize(rows * bw, 0.0);
                }
            }
            let touched = &mut scratch.touched;
            touched.clear();
            touched.resize(rows, (usize::MAX, 0));
            self.accumulate(
                &Accumulation {
                    kernels: &kernels,
                    unit: &unit,
                    one_row,
                    spreads: &spreads,
                    bbox: (x0, x1, y0, y1),
                    stripe_rows,
                    per_point,
                    mean,
                    ln_fa,
                    row_width: g.width,
                },
                obstacle,
                ground,
                ln_md,
                touched,
                out,
            );
        });
        crate::sensor_model::free_space::add_free_space(model.free_space.as_ref(), scan, g, out);
    }
}
