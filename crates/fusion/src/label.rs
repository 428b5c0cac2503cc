//! The one rule that calls a cell *dynamic*, for every tracker alike.
//!
//! **The concept.** A cell-level tracker estimates, per cell, how much of its occupancy
//! moves and with which velocity; which cells a user should treat as moving objects is a
//! decision taken on those estimates, not a part of either filter. Two trackers compared
//! with two different decisions are not compared at all (a tracker can win by its
//! threshold), so the decision lives here, outside them, and takes the same three tests for
//! every tracker:
//!
//! 1. the cell's *moving occupied mass* — each tracker's own: the HBOF's dynamic occupancy
//!    P(occupied, v ≠ 0), the DS-DOGM's persistent dynamic mass ρ_p — is at least
//!    [`LabelRule::min_moving_mass`] τ;
//! 2. its mean velocity v̄ is far from zero in its own covariance Σ: the Mahalanobis
//!    distance √(v̄ᵀΣ⁻¹v̄) is at least [`LabelRule::min_mahalanobis`] d (a singular Σ —
//!    hypotheses that do not spread — fails: one or a few identical particles are no
//!    evidence of motion);
//! 3. the speed |v̄| is at least [`LabelRule::min_speed_mps`] v_min.
//!
//! The trackers offer every cell with moving mass and a velocity
//! ([`Tracker::moving_cells`]); [`LabelRule::dynamic_cells`] keeps the dynamic ones.
//! Sweeping τ with d and v_min fixed gives a tracker's precision–recall curve.

use serde::{Deserialize, Serialize};

use crate::error::FusionError;
use crate::math::mahalanobis2;
use crate::rules::{Rules, Validate};
use crate::tracker::{CellVelocity, Tracker};

/// Which cells are dynamic (module documentation). Defaults: τ = 0.3, d = 2 (the squared
/// distance 4 of Nuss et al.'s demonstration), v_min = 0.5 m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LabelRule {
    /// Least moving occupied mass τ of a dynamic cell (default 0.3, in (0, 1)).
    pub min_moving_mass: f64,
    /// Least Mahalanobis distance d of its mean velocity from zero (default 2.0; 0: no test).
    pub min_mahalanobis: f64,
    /// Least speed of its mean velocity, m/s (default 0.5; 0: no test).
    pub min_speed_mps: f64,
}

impl Default for LabelRule {
    fn default() -> Self {
        LabelRule {
            min_moving_mass: 0.3,
            min_mahalanobis: 2.0,
            min_speed_mps: 0.5,
        }
    }
}

impl LabelRule {
    /// Whether `cell` is dynamic under the rule.
    pub fn is_dynamic(&self, cell: &CellVelocity) -> bool {
        let [vx, vy] = cell.mean;
        cell.dynamic_mass >= self.min_moving_mass
            && vx.hypot(vy) >= self.min_speed_mps
            && (self.min_mahalanobis <= 0.0
                || mahalanobis2(cell.mean, cell.covariance)
                    .is_some_and(|m| m >= self.min_mahalanobis * self.min_mahalanobis))
    }

    /// The dynamic cells of `cells`, in their order.
    pub fn select(&self, mut cells: Vec<CellVelocity>) -> Vec<CellVelocity> {
        cells.retain(|c| self.is_dynamic(c));
        cells
    }

    /// The cells of `tracker` the rule calls dynamic, in cell order: [`LabelRule::select`]
    /// of its [`Tracker::moving_cells`], the same decision for every tracker.
    pub fn dynamic_cells(&self, tracker: &dyn Tracker) -> Vec<CellVelocity> {
        self.select(tracker.moving_cells())
    }

    /// Checks the ranges ([`Validate`]); the error names `prefix.field` in `file`.
    pub fn validate(&self, file: &str, prefix: &str) -> Result<(), FusionError> {
        Rules { file }.component(self, prefix)
    }
}

impl Validate for LabelRule {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        r.open01(self.min_moving_mass, &format!("{field}.min_moving_mass"))?;
        r.check(
            (0.0..=1e3).contains(&self.min_mahalanobis),
            &format!("{field}.min_mahalanobis"),
            "a distance in [0, 1000]",
            self.min_mahalanobis,
        )?;
        r.check(
            (0.0..=100.0).contains(&self.min_speed_mps),
            &format!("{field}.min_speed_mps"),
            "a speed in [0, 100] m/s",
            self.min_speed_mps,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(mass: f64, mean: [f64; 2], var: f64) -> CellVelocity {
        CellVelocity {
            index: 0,
            dynamic_mass: mass,
            mean,
            covariance: [[var, 0.0], [0.0, var]],
        }
    }

    /// Each test decides at its bound: mass τ, distance d, speed v_min; a singular
    /// covariance fails the distance test, and a zero d skips it.
    #[test]
    fn each_test_decides_at_its_bound() {
        let rule = LabelRule::default();
        // 1 m/s with σ = 0.5 m/s: distance 2 (the bound), speed 1.
        assert!(rule.is_dynamic(&cell(0.3, [1.0, 0.0], 0.25)));
        assert!(!rule.is_dynamic(&cell(0.299, [1.0, 0.0], 0.25)));
        assert!(!rule.is_dynamic(&cell(0.3, [1.0, 0.0], 0.26)));
        // Speed 0.49 m/s, distance 9.8: only the speed fails.
        assert!(!rule.is_dynamic(&cell(0.9, [0.0, 0.49], 0.0025)));
        assert!(rule.is_dynamic(&cell(0.9, [0.0, 0.5], 0.0025)));
        assert!(!rule.is_dynamic(&cell(0.9, [3.0, 0.0], 0.0)));
        // d is a distance: at d = 3 the squared bound is 9 (1 m/s at σ² 0.1 passes, at σ
        // 0.35 not).
        let three = LabelRule {
            min_mahalanobis: 3.0,
            ..rule
        };
        assert!(three.is_dynamic(&cell(0.9, [1.0, 0.0], 0.1)));
        assert!(!three.is_dynamic(&cell(0.9, [1.0, 0.0], 0.1225)));
        let no_distance = LabelRule {
            min_mahalanobis: 0.0,
            ..rule
        };
        assert!(no_distance.is_dynamic(&cell(0.9, [3.0, 0.0], 0.0)));
        let kept = rule.select(vec![cell(0.9, [3.0, 0.0], 0.1), cell(0.1, [3.0, 0.0], 0.1)]);
        assert_eq!(kept.len(), 1);
        assert_eq!(kept[0].dynamic_mass, 0.9);
    }

    #[test]
    fn the_ranges_are_checked() {
        assert!(LabelRule::default().validate("t.ron", "label").is_ok());
        for bad in [
            LabelRule {
                min_moving_mass: 0.0,
                ..Default::default()
            },
            LabelRule {
                min_mahalanobis: -1.0,
                ..Default::default()
            },
            LabelRule {
                min_speed_mps: f64::NAN,
                ..Default::default()
            },
        ] {
            let e = bad.validate("t.ron", "label").unwrap_err().to_string();
            assert!(e.contains("t.ron") && e.contains("label."), "{e}");
        }
    }
}
