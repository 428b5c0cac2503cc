//! Seeds drawn until a claim is decided.
//!
//! A Monte-Carlo claim need not run a fixed number of seeds: it can draw them in batches
//! ([`Sequential::batch`], 10) and stop at the first batch where its effect's interval
//! decides it — wholly at or beyond +margin (holds), at or beyond −margin (does not hold),
//! or wholly inside ±margin (no different) — up to a cap ([`Sequential::cap`], 40), where
//! a claim still straddling a margin is "undecided at n = cap". Looking after every batch
//! is looking several times: each look's interval is widened so that the chance of any look
//! deciding wrongly stays at 5 % (Bonferroni: each of the K = ⌈cap / batch⌉ looks at the
//! two-sided level 1 − 0.05 / K, Student's t with n − 1 degrees of freedom). A fixed count
//! (`reproduce --full`) is one look at 95 %.

use std::ops::Range;

use crate::verdict::{Effect, Verdict};

/// Batches and cap of a sequential decision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sequential {
    /// Seeds drawn per look.
    pub batch: usize,
    /// Most seeds drawn.
    pub cap: usize,
}

/// What a sequential decision drew and decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The effect over the seeds drawn, its half-width at the corrected level.
    pub effect: Effect,
    /// Looks taken (batches drawn).
    pub looks: usize,
    /// Whether the cap was reached without a decision.
    pub capped: bool,
}

impl Sequential {
    /// Batches of 10 seeds, at most 40.
    pub const DEFAULT: Sequential = Sequential { batch: 10, cap: 40 };

    /// The most looks: ⌈cap / batch⌉.
    pub fn looks(&self) -> usize {
        self.cap.div_ceil(self.batch.max(1))
    }

    /// The effect of `values` against `margin` with its interval at this plan's corrected
    /// level (1 − 0.05 / looks, two-sided).
    pub fn effect(&self, values: &[f64], margin: f64) -> Effect {
        let p = 1.0 - 0.025 / self.looks().max(1) as f64;
        Effect::over_seeds_at(values, margin, |df| t_quantile(p, df as f64))
    }

    /// Draws batches of per-seed effects — `draw(seeds)` returns one value per seed index of
    /// the range, in order — until the interval decides the claim or the cap is reached.
    pub fn run(&self, margin: f64, mut draw: impl FnMut(Range<usize>) -> Vec<f64>) -> Decision {
        let batch = self.batch.max(1);
        let mut values = Vec::new();
        let mut looks = 0;
        while values.len() < self.cap {
            let from = values.len();
            let to = (from + batch).min(self.cap);
            let drawn = draw(from..to);
            debug_assert_eq!(drawn.len(), to - from);
            values.extend(drawn);
            looks += 1;
            let effect = self.effect(&values, margin);
            if effect.verdict() != Verdict::Undecided {
                return Decision {
                    effect,
                    looks,
                    capped: false,
                };
            }
        }
        Decision {
            effect: self.effect(&values, margin),
            looks,
            capped: true,
        }
    }
}

/// The standard normal quantile Φ⁻¹(p), 0 < p < 1 (Acklam's rational approximation,
/// relative error below 1.2 · 10⁻⁹).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Student's t quantile at probability `p` with `df` degrees of freedom, by the
/// Cornish–Fisher expansion about the normal quantile (Abramowitz & Stegun 26.7.5; within
/// 0.01 of the exact value for df ≥ 9 at the levels used here).
pub fn t_quantile(p: f64, df: f64) -> f64 {
    let z = normal_quantile(p);
    let (z2, v) = (z * z, df);
    let g1 = (z2 + 1.0) * z / 4.0;
    let g2 = ((5.0 * z2 + 16.0) * z2 + 3.0) * z / 96.0;
    let g3 = (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) * z / 384.0;
    let g4 = ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) * z / 92160.0;
    z + g1 / v + g2 / (v * v) + g3 / (v * v * v) + g4 / (v * v * v * v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_the_exact_values() {
        // Exact values (mpmath: the regularized incomplete beta inverted).
        let exact = [
            (0.975, 9.0, 2.262157162798205),
            (0.99375, 9.0, 3.110934823179476),
            (0.975, 19.0, 2.093024054408309),
            (0.99375, 19.0, 2.758585899055035),
            (0.99375, 29.0, 2.6631957225927674),
            (0.99375, 39.0, 2.618863731860828),
        ];
        for (p, df, t) in exact {
            let q = t_quantile(p, df);
            assert!((q - t).abs() < 0.01, "t({p}, {df}) = {q}, exact {t}");
        }
        assert!((normal_quantile(0.975) - 1.959963984540054).abs() < 1e-8);
        assert!((normal_quantile(0.01) + 2.3263478740408408).abs() < 1e-8);
        assert!((normal_quantile(0.5)).abs() < 1e-12);
    }

    /// A seeded stream of values: mean `mean`, spread ±`spread` (uniform).
    fn values(mean: f64, spread: f64) -> impl FnMut(Range<usize>) -> Vec<f64> {
        move |seeds: Range<usize>| {
            seeds
                .map(|k| {
                    let u = ((k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64
                        / (1u64 << 53) as f64;
                    mean + spread * (2.0 * u - 1.0)
                })
                .collect()
        }
    }

    #[test]
    fn a_clear_effect_stops_at_the_first_batch_and_a_marginal_one_runs_to_the_cap() {
        let plan = Sequential::DEFAULT;
        assert_eq!(plan.looks(), 4);
        let clear = plan.run(0.1, values(1.0, 0.2));
        assert_eq!((clear.looks, clear.capped), (1, false));
        assert_eq!(clear.effect.seeds, 10);
        assert_eq!(clear.effect.verdict(), Verdict::Holds);
        // "Does not hold" and "no different" decide too: both stop at the first look.
        let against = plan.run(0.1, values(-1.0, 0.2));
        assert_eq!(against.effect.verdict(), Verdict::DoesNotHold);
        assert_eq!((against.looks, against.capped), (1, false));
        let none = plan.run(0.5, values(0.0, 0.2));
        assert_eq!(none.effect.verdict(), Verdict::NoDifferent);
        assert_eq!((none.looks, none.capped), (1, false));
        // A cap that is not a multiple of the batch: the last batch is shorter.
        let odd = Sequential { batch: 10, cap: 25 };
        assert_eq!(odd.looks(), 3);
        let d = odd.run(0.1, values(0.1, 0.5));
        assert_eq!((d.effect.seeds, d.looks, d.capped), (25, 3, true));
        // On the margin: never decided; all 40 seeds drawn.
        let marginal = plan.run(0.1, values(0.1, 0.5));
        assert_eq!((marginal.looks, marginal.capped), (4, true));
        assert_eq!(marginal.effect.seeds, 40);
        assert_eq!(marginal.effect.verdict(), Verdict::Undecided);
    }

    #[test]
    fn the_interval_is_widened_for_the_looks() {
        let v: Vec<f64> = values(0.0, 1.0)(0..10);
        let one_look = Sequential { batch: 10, cap: 10 }.effect(&v, 0.1);
        let four = Sequential::DEFAULT.effect(&v, 0.1);
        assert_eq!(one_look.value, four.value);
        // 3.11 / 2.26: the Bonferroni level of four looks at 9 degrees of freedom.
        let ratio = four.half_width / one_look.half_width;
        assert!((ratio - 3.1109 / 2.2622).abs() < 0.01, "{ratio}");
        // One look at 95 % is the fixed-count interval.
        let fixed = Effect::over_seeds(&v, 0.1);
        assert!((one_look.half_width - fixed.half_width).abs() < 0.01 * fixed.half_width);
    }

    #[test]
    fn a_later_batch_can_decide_what_the_first_could_not() {
        // Mean 0.5 against a margin of 0.1 with a wide spread: undecided after 10, decided
        // before the cap.
        let d = Sequential::DEFAULT.run(0.1, values(0.5, 0.9));
        assert!(d.looks > 1 && !d.capped, "{d:?}");
        assert_eq!(d.effect.verdict(), Verdict::Holds);
        assert_eq!(d.effect.seeds, 10 * d.looks);
    }
}
