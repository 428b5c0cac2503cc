//! Dempster–Shafer masses on the frame of discernment {O, F} (METHOD.md §3.1, thesis §2.1).
//!
//! A cell's belief is a mass triple m = (m(O), m(F), m(Ω)) with Ω = {O, F} meaning "unknown",
//! m(∅) = 0 and m(O) + m(F) + m(Ω) = 1. Two independent pieces of evidence are combined by
//! the conjunctive rule (Eq. 2.9); the mass that falls on ∅ is the conflict K, which
//! Dempster's rule (Eq. 2.10) removes by normalising with 1 − K.
//!
//! Total conflict (K = 1, only possible when one source says O with certainty and the other
//! F) has no normalised result; here it is an outcome, not an error: the newest evidence
//! wins and the combination says so ([`Combination::total_conflict`]). No operation produces
//! NaN, and masses stay in [0, 1] summing to 1.

use serde::{Deserialize, Serialize};

/// A basic probability assignment over {O, F, Ω}.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mass {
    /// m(O): evidence for occupied.
    pub occupied: f64,
    /// m(F): evidence for free.
    pub free: f64,
    /// m(Ω): mass not committed to either.
    pub unknown: f64,
}

/// Cell state: the argmax of the masses (METHOD.md §3.5 erratum), ties → unknown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CellState {
    /// m(O) is the largest mass.
    Occupied,
    /// m(F) is the largest mass.
    Empty,
    /// m(Ω) is the largest mass, or no mass is strictly largest.
    Unknown,
}

/// The unnormalised result of the conjunctive rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conjunction {
    /// m∩(O).
    pub occupied: f64,
    /// m∩(F).
    pub free: f64,
    /// m∩(Ω).
    pub unknown: f64,
    /// m∩(∅) = K, the conflict.
    pub conflict: f64,
}

/// The result of Dempster's rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Combination {
    /// The combined, normalised mass.
    pub mass: Mass,
    /// The conflict K of the two sources.
    pub conflict: f64,
    /// Whether K = 1: the sources contradict each other completely and `mass` is the
    /// second (newest) source unchanged.
    pub total_conflict: bool,
}

/// Below this 1 − K the combination counts as total conflict.
const TOTAL_CONFLICT_EPS: f64 = 1e-12;

impl Default for Mass {
    fn default() -> Self {
        Mass::VACUOUS
    }
}

impl Mass {
    /// Total ignorance: m(Ω) = 1. The neutral element of Dempster's rule.
    pub const VACUOUS: Mass = Mass {
        occupied: 0.0,
        free: 0.0,
        unknown: 1.0,
    };

    /// A mass from m(O) and m(F); m(Ω) = 1 − m(O) − m(F). Inputs are clamped to a valid
    /// triple (each in [0, 1], sum ≤ 1; NaN counts as 0), so the result is always valid.
    pub fn new(occupied: f64, free: f64) -> Mass {
        let o = clamp01(occupied);
        let f = clamp01(free).min(1.0 - o);
        Mass {
            occupied: o,
            free: f,
            unknown: (1.0 - o - f).max(0.0),
        }
    }

    /// Evidence only for occupied: (m, 0, 1 − m).
    pub fn occupied(m: f64) -> Mass {
        Mass::new(m, 0.0)
    }

    /// Evidence only for free: (0, m, 1 − m).
    pub fn free(m: f64) -> Mass {
        Mass::new(0.0, m)
    }

    /// Bel(O) = m(O).
    pub fn belief_occupied(&self) -> f64 {
        self.occupied
    }

    /// Pl(O) = m(O) + m(Ω).
    pub fn plausibility_occupied(&self) -> f64 {
        self.occupied + self.unknown
    }

    /// Bel(F) = m(F).
    pub fn belief_free(&self) -> f64 {
        self.free
    }

    /// Pl(F) = m(F) + m(Ω).
    pub fn plausibility_free(&self) -> f64 {
        self.free + self.unknown
    }

    /// Whether this is the vacuous mass.
    pub fn is_vacuous(&self) -> bool {
        self.occupied == 0.0 && self.free == 0.0
    }

    /// Conjunctive combination with `other` (Eq. 2.9), unnormalised.
    pub fn conjunctive(&self, other: &Mass) -> Conjunction {
        let (a, b) = (self, other);
        Conjunction {
            occupied: a.occupied * b.occupied + a.occupied * b.unknown + a.unknown * b.occupied,
            free: a.free * b.free + a.free * b.unknown + a.unknown * b.free,
            unknown: a.unknown * b.unknown,
            conflict: a.occupied * b.free + a.free * b.occupied,
        }
    }

    /// Dempster's rule (Eq. 2.10): `self` is the prior (grid), `measurement` the new source.
    pub fn dempster(&self, measurement: &Mass) -> Combination {
        let c = self.conjunctive(measurement);
        let norm = 1.0 - c.conflict;
        if norm < TOTAL_CONFLICT_EPS {
            return Combination {
                mass: *measurement,
                conflict: 1.0,
                total_conflict: true,
            };
        }
        Combination {
            mass: Mass::new(c.occupied / norm, c.free / norm),
            conflict: c.conflict,
            total_conflict: false,
        }
    }

    /// Decay (METHOD.md §3.4, corrected Eq. 2.15) applied `cycles` times with factor `beta`:
    /// m(O) ← βⁿ m(O), m(F) ← βⁿ m(F), m(Ω) ← 1 − m(O) − m(F).
    pub fn decayed(&self, beta: f64, cycles: u32) -> Mass {
        if cycles == 0 {
            return *self;
        }
        let k = beta.powi(cycles.min(i32::MAX as u32) as i32);
        Mass::new(self.occupied * k, self.free * k)
    }

    /// Decay once by a precomputed factor βⁿ.
    pub fn scaled(&self, factor: f64) -> Mass {
        Mass::new(self.occupied * factor, self.free * factor)
    }

    /// The cell state: argmax of the three masses, ties → [`CellState::Unknown`].
    pub fn state(&self) -> CellState {
        let (o, f, u) = (self.occupied, self.free, self.unknown);
        if o > f && o > u {
            CellState::Occupied
        } else if f > o && f > u {
            CellState::Empty
        } else {
            CellState::Unknown
        }
    }
}

/// The conflict measure Con = log(1 / (1 − K)) (Eq. 2.7); +∞ for total conflict.
pub fn conflict_measure(k: f64) -> f64 {
    if k >= 1.0 {
        f64::INFINITY
    } else {
        -(1.0 - k.max(0.0)).ln()
    }
}

fn clamp01(v: f64) -> f64 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: &Mass, b: &Mass, eps: f64) -> bool {
        (a.occupied - b.occupied).abs() < eps
            && (a.free - b.free).abs() < eps
            && (a.unknown - b.unknown).abs() < eps
    }

    fn valid(m: &Mass) -> bool {
        [m.occupied, m.free, m.unknown]
            .iter()
            .all(|v| (0.0..=1.0).contains(v))
            && (m.occupied + m.free + m.unknown - 1.0).abs() < 1e-6
    }

    #[test]
    fn worked_dempster_example() {
        // Prior m1 = (0.6, 0.1, 0.3), measurement m2 = (0.2, 0.5, 0.3).
        // Conjunctive:  O = 0.6·0.2 + 0.6·0.3 + 0.3·0.2 = 0.12 + 0.18 + 0.06 = 0.36
        //               F = 0.1·0.5 + 0.1·0.3 + 0.3·0.5 = 0.05 + 0.03 + 0.15 = 0.23
        //               Ω = 0.3·0.3 = 0.09
        //               K = 0.6·0.5 + 0.1·0.2 = 0.30 + 0.02 = 0.32   (0.36+0.23+0.09+0.32 = 1)
        // Dempster:     O = 0.36/0.68 = 0.529412, F = 0.23/0.68 = 0.338235, Ω = 0.09/0.68 = 0.132353
        // Con = ln(1/0.68) = 0.385662
        let c = Mass::new(0.6, 0.1).dempster(&Mass::new(0.2, 0.5));
        assert!((c.conflict - 0.32).abs() < 1e-12);
        assert!(close(
            &c.mass,
            &Mass {
                occupied: 0.36 / 0.68,
                free: 0.23 / 0.68,
                unknown: 0.09 / 0.68
            },
            1e-12
        ));
        assert!((c.mass.occupied - 0.529412).abs() < 1e-6);
        assert!((conflict_measure(c.conflict) - 0.385662).abs() < 1e-6);
        assert!(!c.total_conflict);
    }

    #[test]
    fn total_conflict_is_an_outcome_without_nan() {
        let c = Mass::occupied(1.0).dempster(&Mass::free(1.0));
        assert!(c.total_conflict);
        assert_eq!(c.mass, Mass::free(1.0));
        assert_eq!(c.conflict, 1.0);
        assert_eq!(conflict_measure(1.0), f64::INFINITY);
    }

    #[test]
    fn states_and_belief_functions() {
        let m = Mass::new(0.5, 0.2);
        assert_eq!(m.state(), CellState::Occupied);
        assert!((m.plausibility_occupied() - 0.8).abs() < 1e-12);
        assert!((m.plausibility_free() - 0.5).abs() < 1e-12);
        assert_eq!(Mass::new(0.1, 0.6).state(), CellState::Empty);
        assert_eq!(Mass::VACUOUS.state(), CellState::Unknown);
        assert_eq!(Mass::new(0.4, 0.4).state(), CellState::Unknown); // tie O = F
        assert_eq!(Mass::new(0.45, 0.1).state(), CellState::Unknown); // tie O = Ω
                                                                      // Bel(Ω) = 1 always: the literal Eq. 2.16 would never say occupied.
        assert!(Mass::new(0.45, 0.1).unknown > 0.0);
    }

    /// Eq. 2.9 term by term on a case where every product differs (a wrong operand or
    /// operator in any term changes a component), and the F = Ω tie of `state`.
    #[test]
    fn conjunctive_terms_and_the_free_tie() {
        let (a, b) = (Mass::new(0.5, 0.2), Mass::new(0.1, 0.7));
        // a = (0.5, 0.2, 0.3), b = (0.1, 0.7, 0.2)
        let c = a.conjunctive(&b);
        let o = 0.5 * 0.1 + 0.5 * 0.2 + 0.3 * 0.1; // 0.18
        let f = 0.2 * 0.7 + 0.2 * 0.2 + 0.3 * 0.7; // 0.39
        let u = 0.3 * 0.2; // 0.06
        let k = 0.5 * 0.7 + 0.2 * 0.1; // 0.37
        for (got, want) in [
            (c.occupied, o),
            (c.free, f),
            (c.unknown, u),
            (c.conflict, k),
        ] {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert!((c.occupied + c.free + c.unknown + c.conflict - 1.0).abs() < 1e-12);
        // Swapped: the same (the rule is commutative term by term).
        let d = b.conjunctive(&a);
        assert!((d.occupied - o).abs() < 1e-12 && (d.free - f).abs() < 1e-12);
        // Ties (binary fractions, so the sums are exact): F = Ω is UNK, F just above Ω
        // is EMP, O just above both OCC, O = Ω UNK.
        assert_eq!(Mass::new(0.25, 0.375).state(), CellState::Unknown);
        assert_eq!(Mass::new(0.25, 0.38).state(), CellState::Empty);
        assert_eq!(Mass::new(0.38, 0.25).state(), CellState::Occupied);
        assert_eq!(Mass::new(0.375, 0.25).state(), CellState::Unknown);
        assert_eq!(Mass::new(0.0, 0.5).state(), CellState::Unknown);
        assert_eq!(Mass::new(0.5, 0.0).state(), CellState::Unknown);
        // Belief and plausibility of each state.
        let m = Mass::new(0.3, 0.45);
        assert!((m.belief_occupied() - 0.3).abs() < 1e-12);
        assert!((m.belief_free() - 0.45).abs() < 1e-12);
        assert!((m.plausibility_occupied() - 0.55).abs() < 1e-12);
        assert!((m.plausibility_free() - 0.7).abs() < 1e-12);
        assert!(Mass::VACUOUS.is_vacuous() && !m.is_vacuous() && !Mass::free(0.1).is_vacuous());
        assert!(!Mass::occupied(0.1).is_vacuous());
    }

    #[test]
    fn decay_preserves_the_sum() {
        let m = Mass::new(0.7, 0.2).decayed(0.98, 1);
        assert!((m.occupied - 0.686).abs() < 1e-12 && (m.free - 0.196).abs() < 1e-12);
        assert!((m.unknown - (1.0 - 0.98 + 0.98 * 0.1)).abs() < 1e-12);
    }

    fn mass() -> impl Strategy<Value = Mass> {
        (0.0f64..=1.0, 0.0f64..=1.0).prop_map(|(a, b)| Mass::new(a, b * (1.0 - a)))
    }

    proptest! {
        #![proptest_config(proptest::test_runner::Config { rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed), ..proptest::test_runner::Config::default() })]
        #[test]
        fn fusions_and_decays_stay_valid(ops in prop::collection::vec((mass(), any::<bool>(), 0u32..5), 1..60)) {
            let mut m = Mass::VACUOUS;
            for (z, decay, n) in ops {
                m = if decay { m.decayed(0.98, n) } else { m.dempster(&z).mass };
                prop_assert!(valid(&m), "{m:?}");
            }
        }

        #[test]
        fn dempster_is_commutative(a in mass(), b in mass()) {
            let (x, y) = (a.dempster(&b), b.dempster(&a));
            if !x.total_conflict {
                prop_assert!(close(&x.mass, &y.mass, 1e-9));
                prop_assert!((x.conflict - y.conflict).abs() < 1e-12);
            }
        }

        #[test]
        fn dempster_is_associative(a in mass(), b in mass(), c in mass()) {
            let ab = a.dempster(&b);
            let bc = b.dempster(&c);
            let left = ab.mass.dempster(&c);
            let right = a.dempster(&bc.mass);
            // Away from (near-)total conflict, where normalisation amplifies rounding.
            if ab.conflict < 0.99 && bc.conflict < 0.99 && left.conflict < 0.99 && right.conflict < 0.99 {
                prop_assert!(close(&left.mass, &right.mass, 1e-6), "{:?} vs {:?}", left.mass, right.mass);
            }
        }

        #[test]
        fn vacuous_is_the_identity(a in mass()) {
            prop_assert!(close(&a.dempster(&Mass::VACUOUS).mass, &a, 1e-12));
            prop_assert!(close(&Mass::VACUOUS.dempster(&a).mass, &a, 1e-12));
        }

        #[test]
        fn extreme_inputs_never_give_nan(o in prop_oneof![Just(0.0), Just(1.0), Just(f64::NAN), -1.0f64..2.0],
                                         f in prop_oneof![Just(0.0), Just(1.0), Just(f64::NAN), -1.0f64..2.0],
                                         z in mass()) {
            let m = Mass::new(o, f);
            prop_assert!(valid(&m));
            let c = m.dempster(&z);
            prop_assert!(valid(&c.mass) && !c.conflict.is_nan());
            prop_assert!(valid(&z.dempster(&m).mass));
        }
    }
}
