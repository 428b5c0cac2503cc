//! The static layer's update of one cell: predicted dynamic (the particles'), static and
//! free mass combined with the measurement on the frame {S, D, F} (static occupied, dynamic
//! occupied, free), the appearing conflict kept as new-born dynamic mass.
//!
//! Prediction, with D⁻ the particles' predicted weight in the cell (capped at 1), β = β₀^dt
//! and α = α₀^dt:
//!
//! S⁻ = min(β·S, 1 − D⁻),  F⁻ = min(α·F, 1 − D⁻ − S⁻),  Ω⁻ = 1 − D⁻ − S⁻ − F⁻.
//!
//! The measurement's occupied mass z_O is on {S, D} (a return cannot tell static from
//! moving), its free mass z_F on {F}. The conjunctive combination gives
//!
//! S* = S⁻(z_O + z_Ω) + Ω⁻·z_O,  D* = D⁻(z_O + z_Ω),  F* = F⁻(z_F + z_Ω) + Ω⁻·z_F,
//! Ω* = Ω⁻·z_Ω,  K_App = F⁻·z_O,  K_Dis = (S⁻ + D⁻)·z_F,
//!
//! which sum to 1. The *appearing* conflict K_App — occupied where free space was
//! predicted — is the evidence that something moved in, so it is kept as dynamic mass (the
//! HBOF's K_App, Eq. 3.2), not normalised away; the *disappearing* conflict K_Dis is
//! normalised away as Dempster's rule does. The occupied evidence neither the static nor
//! the dynamic prediction explains is shared between the particles and what is new:
//!
//! - the appearing conflict K_App as Nuss et al.'s Eq. (7)–(8) share all occupied mass: the
//!   part q = D⁻/(D⁻ + p_B(1 − D⁻)) raises the particles that predicted the cell occupied
//!   (they explain the appearance), the rest is new-born;
//! - the evidence on the unknown, Ω⁻·z_O, as the HBOF's Bayesian update shares it (thesis
//!   Eq. 3.10–3.11, where an occupied measurement raises static and dynamic occupancy alike,
//!   keeping their ratio): the particles take r = D⁻/(D⁻ + S⁻ + Ω⁻), the static mass the
//!   rest — so a cell seen for the first time, without particles, is static until a
//!   conflict shows motion, and a particle at the edge of the seen cannot take a newly seen
//!   cell over (the paper's q there would give it nearly all):
//!
//! S = (S* − r·Ω⁻·z_O)/(1 − K_Dis),  ρ_p = (D* + q·K_App + r·Ω⁻·z_O)/(1 − K_Dis),
//! ρ_b = (1 − q)·K_App/(1 − K_Dis),  F = F*/(1 − K_Dis),  m(O) = S + ρ_p + ρ_b.
//!
//! These shares are this project's derivation (Nuss et al. and Steyer et al. 2018 separate
//! static from dynamic mass, but the equations here are not taken from either).
//!
//! Where 1 − K_Dis vanishes (all predicted occupied, all measured free) the measurement
//! wins: F = 1. Without a measurement (z_Ω = 1) the prediction stands.

use crate::mass::Mass;

/// One cell after the static layer's update (module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Layered {
    /// Static occupied mass S.
    pub static_mass: f64,
    /// Persistent dynamic mass ρ_p.
    pub persistent: f64,
    /// New-born dynamic mass ρ_b.
    pub newborn: f64,
    /// Free mass F.
    pub free: f64,
}

impl Layered {
    /// The cell's DS masses (m(O) = S + ρ_p + ρ_b, m(F)).
    pub fn mass(&self) -> Mass {
        Mass::new(self.static_mass + self.persistent + self.newborn, self.free)
    }
}

/// Updates one cell (module documentation): `dynamic` the particles' predicted weight D⁻
/// (≤ 1), `before` its (static, free) masses after the last cycle, `discounts` (β, α) for
/// this cycle's dt, `measured` the measurement's mass if the cell was measured, `pb` the
/// birth probability p_B.
pub(super) fn combine(
    pb: f64,
    dynamic: f64,
    (static_before, free_before): (f64, f64),
    (beta, alpha): (f64, f64),
    measured: Option<Mass>,
) -> Layered {
    let d = dynamic.clamp(0.0, 1.0);
    let s = (beta * static_before).clamp(0.0, 1.0 - d);
    let f = (alpha * free_before).clamp(0.0, (1.0 - d - s).max(0.0));
    let Some(z) = measured else {
        return Layered {
            static_mass: s,
            persistent: d,
            newborn: 0.0,
            free: f,
        };
    };
    let u = (1.0 - d - s - f).max(0.0);
    let (zo, zf, zu) = (z.occupied, z.free, z.unknown);
    if s + d == 0.0 {
        // Nothing occupied predicted (most cells): no disappearing conflict, nothing to
        // normalise, no particle to share with — the general case's numbers without its
        // division.
        return Layered {
            static_mass: u * zo,
            persistent: 0.0,
            newborn: f * zo,
            free: f * (zf + zu) + u * zf,
        };
    }
    let norm = 1.0 - (s + d) * zf;
    if norm <= 1e-12 {
        return Layered {
            static_mass: 0.0,
            persistent: 0.0,
            newborn: 0.0,
            free: 1.0,
        };
    }
    let inv = 1.0 / norm;
    // s + d > 0 here, so r never divides by zero; q's floor keeps a p_B of 0 (which the
    // rules refuse) from 0/0 where d = 0.
    let q = d / (d + pb * (1.0 - d)).max(f64::MIN_POSITIVE);
    let r = d / (d + s + u);
    let (appearing, first_seen) = (f * zo, u * zo);
    Layered {
        static_mass: (s * (zo + zu) + (1.0 - r) * first_seen) * inv,
        persistent: (d * (zo + zu) + q * appearing + r * first_seen) * inv,
        newborn: (1.0 - q) * appearing * inv,
        free: (f * (zf + zu) + u * zf) * inv,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PB: f64 = 0.02;

    fn sum(l: &Layered) -> f64 {
        l.static_mass + l.persistent + l.newborn + l.free
    }

    /// Occupied evidence on an unknown cell is static; on predicted free space it is
    /// new-born; on predicted dynamic mass it stays dynamic — each by the combination's
    /// products, normalised by the disappearing conflict only.
    #[test]
    fn occupied_evidence_goes_where_the_prediction_says() {
        let z = Some(Mass::new(0.8, 0.0));
        let unknown = combine(PB, 0.0, (0.0, 0.0), (1.0, 1.0), z);
        assert!((unknown.static_mass - 0.8).abs() < 1e-12 && unknown.newborn == 0.0);
        let free = combine(PB, 0.0, (0.0, 0.9), (1.0, 1.0), z);
        // K_App = 0.9·0.8; S* = Ω⁻·z_O = 0.1·0.8; F* = F⁻·z_Ω = 0.9·0.2.
        assert!((free.newborn - 0.72).abs() < 1e-12, "{free:?}");
        assert!((free.static_mass - 0.08).abs() < 1e-12);
        assert!((free.free - 0.18).abs() < 1e-12);
        let moving = combine(PB, 0.6, (0.3, 0.5), (1.0, 1.0), z);
        // S⁻ = 0.3, F⁻ = min(0.5, 0.1) = 0.1, Ω⁻ = 0: D* = 0.6, S* = 0.3, K_App = 0.08, of
        // which q = 0.6/(0.6 + 0.02·0.4) raises the particles, the rest is new-born.
        let q = 0.6 / 0.608;
        assert!(
            (moving.persistent - (0.6 + q * 0.08)).abs() < 1e-12,
            "{moving:?}"
        );
        assert!((moving.static_mass - 0.3).abs() < 1e-12);
        assert!((moving.newborn - (1.0 - q) * 0.08).abs() < 1e-12);
        // Particles predicted into an unknown cell take the share r = D⁻/(D⁻ + S⁻ + Ω⁻)
        // = 0.2 of what it shows, the static mass the rest.
        let into_unknown = combine(PB, 0.2, (0.0, 0.0), (1.0, 1.0), z);
        assert!((into_unknown.persistent - (0.2 + 0.2 * 0.64)).abs() < 1e-12);
        assert!((into_unknown.static_mass - 0.8 * 0.64).abs() < 1e-12);
        assert_eq!(into_unknown.newborn, 0.0);
        // All four predicted: D⁻ 0.2, S⁻ 0.3, F⁻ 0.1, Ω⁻ 0.4; q = 0.2/0.216 of K_App = 0.08,
        // r = 0.2/0.9 of Ω⁻·z_O = 0.32.
        let mixed = combine(PB, 0.2, (0.3, 0.1), (1.0, 1.0), z);
        let (q, r) = (0.2 / 0.216, 0.2 / 0.9);
        assert!(
            (mixed.persistent - (0.2 + q * 0.08 + r * 0.32)).abs() < 1e-12,
            "{mixed:?}"
        );
        assert!((mixed.static_mass - (0.3 + (1.0 - r) * 0.32)).abs() < 1e-12);
        assert!((mixed.newborn - (1.0 - q) * 0.08).abs() < 1e-12);
        assert!((mixed.free - 0.1 * 0.2).abs() < 1e-12);
        // With the unknown Ω⁻·z_Ω (no disappearing conflict here) the masses sum to one.
        for (l, rest) in [
            (unknown, 0.2),
            (free, 0.02),
            (moving, 0.0),
            (into_unknown, 0.16),
            (mixed, 0.08),
        ] {
            assert!((sum(&l) + rest - 1.0).abs() < 1e-12, "{l:?}");
        }
    }

    /// Free evidence on occupied mass is the disappearing conflict, normalised away; the
    /// masses then sum to one with the unknown; total conflict gives the measurement.
    #[test]
    fn free_evidence_removes_occupied_mass_by_dempsters_normalisation() {
        let z = Some(Mass::new(0.0, 0.5));
        let l = combine(PB, 0.2, (0.6, 0.0), (1.0, 1.0), z);
        // K_Dis = 0.8·0.5 = 0.4; S = 0.6·0.5/0.6, ρ_p = 0.2·0.5/0.6, F = Ω⁻·0.5/0.6.
        assert!((l.static_mass - 0.5).abs() < 1e-12, "{l:?}");
        assert!((l.persistent - 1.0 / 6.0).abs() < 1e-12);
        assert!((l.free - 0.2 * 0.5 / 0.6).abs() < 1e-12);
        let unknown = 0.2 * 0.5 / 0.6;
        assert!((sum(&l) + unknown - 1.0).abs() < 1e-12);
        let total = combine(PB, 0.5, (0.5, 0.0), (1.0, 1.0), Some(Mass::new(0.0, 1.0)));
        assert_eq!(
            total,
            Layered {
                static_mass: 0.0,
                persistent: 0.0,
                newborn: 0.0,
                free: 1.0
            }
        );
    }

    /// Without a measurement the discounted prediction stands: static by β, free by α, the
    /// free mass no more than what the occupied leaves.
    #[test]
    fn unmeasured_cells_decay() {
        let l = combine(PB, 0.25, (0.5, 0.8), (0.5, 0.5), None);
        assert_eq!(
            l,
            Layered {
                static_mass: 0.25,
                persistent: 0.25,
                newborn: 0.0,
                free: 0.4
            }
        );
        let capped = combine(PB, 0.9, (0.5, 0.8), (1.0, 1.0), None);
        assert!((capped.static_mass - 0.1).abs() < 1e-12 && capped.free == 0.0);
        let mass = combine(PB, 0.25, (0.5, 0.8), (0.5, 0.5), None).mass();
        assert!((mass.occupied - 0.5).abs() < 1e-12 && (mass.free - 0.4).abs() < 1e-12);
        // m(O) is all three occupied parts.
        let parts = Layered {
            static_mass: 0.1,
            persistent: 0.2,
            newborn: 0.3,
            free: 0.25,
        };
        let m = parts.mass();
        assert!((m.occupied - 0.6).abs() < 1e-12 && (m.unknown - 0.15).abs() < 1e-12);
    }
}
