//! The tabulated kernel: per-axis Gaussian weights, their prefix sums and the disc's
//! half-chords for [`OFFSETS`] sub-cell positions, built once per (σ, radius, cell edge) and
//! kept in a per-thread cache.

use super::exact::axis_weights;
use super::model::OFFSETS;

/// Weights of a truncated Gaussian along one axis, for the cells `−half..=half` around the
/// point's cell, tabulated per sub-cell offset, with what the disc truncation needs.
pub(super) struct AxisKernel {
    pub(super) half: usize,
    /// The truncation radius in cells (infinite for the unit kernel).
    pub(super) radius: f64,
    /// `OFFSETS` rows of `2·half + 1` weights.
    weights: Vec<f32>,
    /// `OFFSETS` rows of `2·half + 2` prefix sums of the weights.
    prefix: Vec<f64>,
    /// `OFFSETS` rows of `2·half + 1` half-chords of the disc, in cells: for a point at that
    /// offset, how far along the other axis the disc reaches at the centre of that cell;
    /// negative where the cell's centre is outside the disc.
    chord: Vec<f64>,
    /// `OFFSETS × OFFSETS` reciprocals of the disc's total weight for a point at offsets
    /// (qx, qy) (2-D kernels only).
    pub(super) inv_total: Vec<f64>,
    /// `OFFSETS × OFFSETS` rows of `2·half + 1` column ranges of the disc (what
    /// [`AxisKernel::within`] gives) for kernels up to [`TABULATED_WIDTH`] cells wide; empty
    /// for wider ones, which compute them per point.
    pub(super) spans: Vec<(u8, u8)>,
}

/// Widest kernel (cells) whose disc column ranges are tabulated (64² × 31 × 2 bytes = 254 kB).
const TABULATED_WIDTH: usize = 31;

/// Offset of sub-cell slot `q` inside its cell, in cells.
pub(super) fn offset(q: usize) -> f64 {
    (q as f64 + 0.5) / OFFSETS as f64
}

impl AxisKernel {
    /// The table for σ, truncation radius `radius` and cell edge `res`.
    pub(super) fn new(sigma: f64, radius: f64, res: f64) -> AxisKernel {
        let half = (radius / res).ceil() as usize + 1;
        let width = 2 * half + 1;
        let mut weights = Vec::with_capacity(OFFSETS * width);
        let mut prefix = Vec::with_capacity(OFFSETS * (width + 1));
        let mut chord = Vec::with_capacity(OFFSETS * width);
        let r = radius / res;
        for q in 0..OFFSETS {
            let row = axis_weights(
                offset(q) * res,
                sigma,
                radius,
                res,
                -(half as i64)..=half as i64,
            );
            let mut sum = 0.0;
            prefix.push(0.0);
            for &w in &row {
                let w = f64::from(w as f32);
                sum += w;
                prefix.push(sum);
            }
            weights.extend(row.iter().map(|&w| w as f32));
            for k in 0..width {
                let d = k as f64 - half as f64 + 0.5 - offset(q);
                let r2 = r * r - d * d;
                chord.push(if r2 >= 0.0 { r2.sqrt() } else { -1.0 });
            }
        }
        let mut kernel = AxisKernel {
            half,
            radius: r,
            weights,
            prefix,
            chord,
            inv_total: Vec::new(),
            spans: Vec::new(),
        };
        let tabulate = width <= TABULATED_WIDTH;
        let mut inv_total = Vec::with_capacity(OFFSETS * OFFSETS);
        let mut spans = Vec::with_capacity(if tabulate {
            OFFSETS * OFFSETS * width
        } else {
            0
        });
        for qx in 0..OFFSETS {
            for qy in 0..OFFSETS {
                let mut total = 0.0;
                for k in 0..width {
                    let ch = kernel.chords(qy)[k];
                    let (lo, hi) = if ch < 0.0 {
                        (0, 0)
                    } else {
                        kernel.within(qx, ch)
                    };
                    total += f64::from(kernel.row(qy)[k]) * kernel.sum(qx, lo, hi);
                    if tabulate {
                        spans.push((lo as u8, hi as u8));
                    }
                }
                inv_total.push(if total > 0.0 { 1.0 / total } else { 0.0 });
            }
        }
        kernel.inv_total = inv_total;
        kernel.spans = spans;
        kernel
    }

    /// The kernel of a 1-D grid's single row: all weight on it, no disc.
    pub(super) fn unit() -> AxisKernel {
        AxisKernel {
            half: 0,
            radius: f64::INFINITY,
            weights: vec![1.0; OFFSETS],
            prefix: (0..OFFSETS).flat_map(|_| [0.0, 1.0]).collect(),
            chord: vec![f64::INFINITY; OFFSETS],
            inv_total: Vec::new(),
            spans: Vec::new(),
        }
    }

    pub(super) fn width(&self) -> usize {
        2 * self.half + 1
    }

    pub(super) fn row(&self, q: usize) -> &[f32] {
        let w = self.width();
        &self.weights[q * w..(q + 1) * w]
    }

    pub(super) fn chords(&self, q: usize) -> &[f64] {
        let w = self.width();
        &self.chord[q * w..(q + 1) * w]
    }

    /// Σ of the weights of offset `q` over the cells `lo..hi`.
    pub(super) fn sum(&self, q: usize, lo: usize, hi: usize) -> f64 {
        let p = &self.prefix[q * (self.width() + 1)..];
        p[hi] - p[lo]
    }

    /// Kernel cells (indices into a row) whose centres lie within `chord` cells of a point
    /// at offset `q` along this axis.
    pub(super) fn within(&self, q: usize, chord: f64) -> (usize, usize) {
        if chord.is_infinite() {
            return (0, self.width());
        }
        // Both bounds are ≥ 0 here, where truncation is floor: i32 conversions are single
        // instructions on baseline x86-64, unlike floor(), ceil() and usize ↔ f64.
        let c = offset(q) - 0.5 + self.half as f64;
        let v = (c - chord).max(0.0);
        let t = v as i32;
        let lo = t + i32::from(f64::from(t) < v);
        let hi = ((c + chord + 1.0).max(0.0) as i32).min(self.width() as i32);
        (lo.min(hi) as usize, hi as usize)
    }
}

/// Kernels built for earlier scans, by (σ, radius, cell edge) bits: a scan reuses them.
type KernelCache = Vec<((u64, u64, u64), std::rc::Rc<AxisKernel>)>;

/// Most kernels kept per thread (201 range bands of one model fit).
const CACHED_KERNELS: usize = 512;

thread_local! {
    static KERNELS: std::cell::RefCell<KernelCache> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The kernel for σ, `radius` and `res`, from the cache or built.
pub(super) fn cached_kernel(sigma: f64, radius: f64, res: f64) -> std::rc::Rc<AxisKernel> {
    let key = (sigma.to_bits(), radius.to_bits(), res.to_bits());
    KERNELS.with_borrow_mut(|cache| {
        if let Some((_, k)) = cache.iter().find(|(k, _)| *k == key) {
            return k.clone();
        }
        if cache.len() >= CACHED_KERNELS {
            cache.clear();
        }
        let k = std::rc::Rc::new(AxisKernel::new(sigma, radius, res));
        cache.push((key, k.clone()));
        k
    })
}
