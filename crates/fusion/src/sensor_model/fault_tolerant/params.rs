//! The fault-tolerant model's parameters: the pose uncertainty and the kernel's radius.

use serde::{Deserialize, Serialize};

use super::MAX_RANGE;

/// Parameters of the fault-tolerant model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultTolerantParams {
    /// Standard deviation σ₀ of the position uncertainty in metres (default 0.1).
    pub sigma: f64,
    /// Standard deviation σ_θ of the heading uncertainty in degrees (default 0): σ grows
    /// with the range r as √(σ₀² + (r·σ_θ)²).
    pub heading_sigma_deg: f64,
    /// Kernel radius in standard deviations (default 3).
    pub radius_sigmas: f64,
}

impl Default for FaultTolerantParams {
    fn default() -> Self {
        FaultTolerantParams {
            sigma: 0.1,
            heading_sigma_deg: 0.0,
            radius_sigmas: 3.0,
        }
    }
}

impl FaultTolerantParams {
    /// σ of a point at horizontal range `r` metres from its sensor.
    pub fn sigma_at(&self, r: f64) -> f64 {
        let t = r.clamp(0.0, MAX_RANGE) * self.heading_sigma_deg.to_radians();
        (self.sigma * self.sigma + t * t).sqrt()
    }
}
