//! The fault-tolerant model's settings and the constants of its tabulated kernel.

use super::params::FaultTolerantParams;
use crate::sensor_model::Vlp16Params;

/// Counts (in points) below which a cell's support is no measurement: a cell whose n_O and
/// n_G are both under 10⁻⁴ of a point is left out (its m(O) would be below 2·10⁻⁴). It
/// must stay far below the kernel's peak weight per cell, (res / (σ√(2π)))², or a lone
/// far point with a wide kernel (σ = 0.5 m: 0.6 % of the point in its peak cell at 0.1 m)
/// would vanish; the kernel's own truncation at `radius_sigmas` bounds its extent.
pub const COUNT_CUTOFF: f64 = 1e-4;

/// Sub-cell positions per axis at which the kernel weights are tabulated.
pub const OFFSETS: usize = 64;

/// Width of the range bands in which σ(r) is evaluated (at the band's centre), metres.
pub const RANGE_BAND: f64 = 0.5;

/// Most accumulator cells held at once; larger bounding boxes are processed in stripes.
pub const STRIPE_CELLS: usize = 1 << 22;

/// The fault-tolerant model: see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultTolerant {
    /// The kernel's parameters.
    pub params: FaultTolerantParams,
    /// The underlying VLP-16 model (α_FA, α_MD, free space): the pipeline's
    /// `sensor_model`, so both models always share one set of sensor parameters.
    pub model: Vlp16Params,
}
