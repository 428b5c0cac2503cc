//! Counts → mass: a cell's fractional obstacle and ground support combined by Dempster's
//! rule.

use super::model::{FaultTolerant, COUNT_CUTOFF};
use crate::mass::Mass;
use crate::sensor_model::Counts;

impl FaultTolerant {
    /// The measurement of one cell's fractional counts: the Dempster combination of its
    /// obstacle support and its ground support (module documentation); `mean_ln_alpha_md` is
    /// ln α_MD in `Mean` mode. Vacuous when both counts are below [`COUNT_CUTOFF`].
    pub fn bpa(&self, c: &Counts, mean_ln_alpha_md: f64) -> Mass {
        if c.obstacle < COUNT_CUTOFF && c.ground < COUNT_CUTOFF {
            return Mass::VACUOUS;
        }
        let m = &self.model;
        let ln_md = match m.alpha_md {
            crate::sensor_model::AlphaMdMode::Mean { .. } => c.ground * mean_ln_alpha_md,
            crate::sensor_model::AlphaMdMode::PerPoint => c.ln_alpha_md,
        };
        combine(c.obstacle, m.alpha_fa.ln(), ln_md)
    }
}

/// The Dempster combination of the obstacle support 1 − α_FA^{n_O} (from n_O and ln α_FA)
/// and the ground support 1 − e^{ln_md} (ln_md = ln α_MD^{n_G}); a zero count's support is
/// vacuous and skipped. Both supports stay below certainty, so their conflict stays below 1.
pub(super) fn combine(obstacle: f64, ln_alpha_fa: f64, ln_md: f64) -> Mass {
    const CAP: f64 = 1.0 - 1e-9;
    let free = (-ln_md.exp_m1()).min(CAP);
    if obstacle == 0.0 {
        return Mass::free(free);
    }
    let occupied = (-(obstacle * ln_alpha_fa).exp_m1()).min(CAP);
    if ln_md == 0.0 {
        return Mass::occupied(occupied);
    }
    Mass::occupied(occupied).dempster(&Mass::free(free)).mass
}
