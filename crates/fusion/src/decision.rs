//! Decision rules: how a cell's masses become one of the three states a planner reads.
//!
//! The grid keeps m(O), m(F) and m(Ω); what it *says* about a cell depends on the rule that
//! reads them, and the rule matters as much as the fusion: the thesis's argmax calls a cell
//! free only once m(F) exceeds m(Ω), so a cell needs several ground points before it is
//! free, where a Bayesian grid calls it free after one. The static ablation
//! (`dsgrid-eval`'s `ds_vs_bayes`) measures each rule on the same grids.

use serde::{Deserialize, Serialize};

use crate::mass::{CellState, Mass};

/// A rule from masses to a state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum Decision {
    /// The thesis's rule: the largest of m(O), m(F), m(Ω); ties are UNK ([`Mass::state`]).
    #[default]
    Argmax,
    /// The pignistic probability BetP(O) = m(O) + m(Ω)/2 against 1/2 (Smets): OCC when
    /// m(O) > m(F), EMP when m(F) > m(O), UNK when they are equal (a vacuous cell). The
    /// rule a Bayesian grid's p > 1/2 corresponds to.
    Pignistic,
    /// Belief above a threshold: OCC when Bel(O) = m(O) exceeds it and m(F), EMP when
    /// Bel(F) = m(F) exceeds it and m(O), else UNK.
    Belief {
        /// The belief a state needs, in [0, 1).
        threshold: f64,
    },
}

impl Decision {
    /// The state `m` reads as under this rule.
    pub fn state(&self, m: &Mass) -> CellState {
        let (o, f) = (m.occupied, m.free);
        match *self {
            Decision::Argmax => m.state(),
            Decision::Pignistic => {
                if o > f {
                    CellState::Occupied
                } else if f > o {
                    CellState::Empty
                } else {
                    CellState::Unknown
                }
            }
            Decision::Belief { threshold } => {
                if o > threshold && o > f {
                    CellState::Occupied
                } else if f > threshold && f > o {
                    CellState::Empty
                } else {
                    CellState::Unknown
                }
            }
        }
    }

    /// A short name for tables: `argmax`, `pignistic`, `belief_0.25`.
    pub fn name(&self) -> String {
        match self {
            Decision::Argmax => "argmax".into(),
            Decision::Pignistic => "pignistic".into(),
            Decision::Belief { threshold } => format!("belief_{threshold}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use CellState::*;

    fn m(o: f64, f: f64) -> Mass {
        Mass::new(o, f)
    }

    #[test]
    fn each_rule_at_its_boundaries() {
        let bel = Decision::Belief { threshold: 0.25 };
        // (mass, argmax, pignistic, belief 0.25)
        let cases = [
            (Mass::VACUOUS, Unknown, Unknown, Unknown),
            (m(0.0, 0.085), Unknown, Empty, Unknown),
            (m(0.0, 0.26), Unknown, Empty, Empty),
            (m(0.0, 0.25), Unknown, Empty, Unknown),
            (m(0.0, 0.51), Empty, Empty, Empty),
            (m(0.3, 0.3), Unknown, Unknown, Unknown),
            (m(0.3, 0.31), Unknown, Empty, Empty),
            (m(0.31, 0.3), Unknown, Occupied, Occupied),
            (m(0.26, 0.0), Unknown, Occupied, Occupied),
            (m(0.2, 0.1), Unknown, Occupied, Unknown),
            (m(0.6, 0.1), Occupied, Occupied, Occupied),
            (m(0.1, 0.6), Empty, Empty, Empty),
            (m(0.45, 0.46), Empty, Empty, Empty),
        ];
        for (mass, a, p, b) in cases {
            assert_eq!(Decision::Argmax.state(&mass), a, "argmax {mass:?}");
            assert_eq!(Decision::Pignistic.state(&mass), p, "pignistic {mass:?}");
            assert_eq!(bel.state(&mass), b, "belief {mass:?}");
        }
        assert_eq!(bel.name(), "belief_0.25");
        assert_eq!(Decision::Pignistic.name(), "pignistic");
        assert_eq!(Decision::default(), Decision::Argmax);
    }
}
