//! The fault-tolerant model's parameters: the pose uncertainty and the kernel's radius.

use serde::{Deserialize, Serialize};

use crate::sensor_model::vlp16::MAX_RANGE;

use crate::error::FusionError;
use crate::rules::{Rules, Validate};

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

impl Validate for FaultTolerantParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let ft = self;
        let f = |name: &str| format!("{field}.{name}");
        r.positive(ft.sigma, &f("sigma"))?;
        r.check(
            (0.0..=5.0).contains(&ft.heading_sigma_deg),
            &f("heading_sigma_deg"),
            "an angle in [0, 5]°",
            ft.heading_sigma_deg,
        )?;
        r.positive(ft.radius_sigmas, &f("radius_sigmas"))?;
        let radius = ft.radius_sigmas * ft.sigma_at(crate::sensor_model::MAX_RANGE);
        r.check(
            radius <= 10.0,
            &f("radius_sigmas"),
            &format!(
                "a kernel radius radius_sigmas·σ(100 m) ≤ 10 m (σ(100 m) = {:.3} m)",
                ft.sigma_at(crate::sensor_model::MAX_RANGE)
            ),
            ft.radius_sigmas,
        )
    }
}
