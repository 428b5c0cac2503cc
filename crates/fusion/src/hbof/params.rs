//! The HBOF's parameters, their defaults and their range rules.

use serde::{Deserialize, Serialize};

use crate::error::FusionError;
use crate::rules::{Rules, Validate};

/// Parameters of the HBOF tracker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HbofParams {
    /// Total particles N drawn per cycle (default 200,000).
    pub particles: usize,
    /// Transition probability ε between occupied and empty per cycle (default 0.02; the
    /// thesis uses 0.01–0.05).
    pub epsilon: f64,
    /// Standard deviation of the Gaussian acceleration per axis, m/s² (default 2.0).
    #[serde(alias = "accel_std")]
    pub accel_std_mps2: f64,
    /// Largest speed per axis of new particles, m/s (default 15 [1.1.3]).
    #[serde(alias = "v_max")]
    pub v_max_mps: f64,
    /// Punish particles on a collision course (Eq. 3.16; default false).
    pub cross_punishment: bool,
    /// What happens to the weight cross-punishment takes away (default `Reshape`).
    pub punish_mode: PunishMode,
    /// Weight factor of a collision at t = 0, in (0, 1] (default 0.5).
    pub gamma_max: f64,
    /// Collision horizon T_max in seconds (default 1.0).
    #[serde(alias = "t_max")]
    pub t_max_s: f64,
    /// Neighbours in the space-time hash bucket each particle is tested against, per
    /// sample time, in the cross-punishment search (default 4: the two before and the two
    /// after; an odd count acts as the next even one).
    pub punish_candidates: usize,
    /// Sample times K per sign of the space-time hash, τ = ±T_max·k/K for k = 1..K
    /// (default 4). Fewer is cheaper and finds fewer collisions: each sample time costs
    /// one pass that buckets every particle and one of pair tests.
    pub punish_samples: usize,
    /// The thesis's weight scaling before normalisation (§3.3.2): a cell's new particles
    /// get raw weights summing to count / 3 (each 1/N scaled by N/3) and the cell is then
    /// normalised with its static part, so a cell that drew ≥ 3 particles becomes mostly
    /// dynamic whatever its mass was — the dynamic mass then follows the particle count,
    /// not the evidence. Default false: plain normalisation, the new weights sum to the
    /// cell's dynamic mass (Eq. 3.12).
    pub thesis_weight_scaling: bool,
    /// Seed of every random draw (default 0).
    pub seed: u64,
}

impl HbofParams {
    /// Checks every range rule ([`Validate`]); the error names `prefix.field` in `file`.
    pub fn validate(&self, file: &str, prefix: &str) -> Result<(), FusionError> {
        Rules { file }.component(self, prefix)
    }
}

impl Default for HbofParams {
    fn default() -> Self {
        HbofParams {
            particles: 200_000,
            epsilon: 0.02,
            accel_std_mps2: 2.0,
            v_max_mps: 15.0,
            cross_punishment: false,
            punish_mode: PunishMode::Reshape,
            gamma_max: 0.5,
            t_max_s: 1.0,
            punish_candidates: 4,
            punish_samples: 4,
            thesis_weight_scaling: false,
            seed: 0,
        }
    }
}

/// Where the weight taken by cross-punishment goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PunishMode {
    /// Each cell's weights are rescaled afterwards so its dynamic mass is unchanged: the
    /// punishment reshapes the cell's velocity distribution only (dsgrid's default).
    Reshape,
    /// The punished weight is lost: the cell's update renormalises it with the static part
    /// (Eq. 3.12), as the thesis describes (§3.4: γ "multiplied with every particle").
    Lose,
}

impl Validate for HbofParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let f = |name: &str| format!("{field}.{name}");
        r.check(
            (1..=100_000_000).contains(&self.particles),
            &f("particles"),
            "a count in 1..=10⁸",
            self.particles as f64,
        )?;
        r.check(
            (0.0..0.5).contains(&self.epsilon),
            &f("epsilon"),
            "a probability in [0, 0.5)",
            self.epsilon,
        )?;
        r.check(
            (0.0..=100.0).contains(&self.accel_std_mps2),
            &f("accel_std_mps2"),
            "an acceleration in [0, 100] m/s²",
            self.accel_std_mps2,
        )?;
        r.check(
            self.v_max_mps > 0.0 && self.v_max_mps <= 100.0,
            &f("v_max_mps"),
            "a speed in (0, 100] m/s",
            self.v_max_mps,
        )?;
        r.check(
            self.gamma_max > 0.0 && self.gamma_max <= 1.0,
            &f("gamma_max"),
            "a factor in (0, 1]",
            self.gamma_max,
        )?;
        r.check(
            self.t_max_s > 0.0 && self.t_max_s <= 10.0,
            &f("t_max_s"),
            "a time in (0, 10] s",
            self.t_max_s,
        )?;
        r.check(
            self.punish_candidates <= 1024,
            &f("punish_candidates"),
            "a count ≤ 1024",
            self.punish_candidates as f64,
        )?;
        r.check(
            (1..=64).contains(&self.punish_samples),
            &f("punish_samples"),
            "a count in 1..=64",
            self.punish_samples as f64,
        )
    }
}
