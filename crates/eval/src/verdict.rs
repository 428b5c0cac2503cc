//! Verdicts as rules with margins.
//!
//! **The concept.** A claim of the thesis says that one quantity beats another ("the
//! fault-tolerant model finds more cells far away", "the estimate lags around a turn").
//! dsgrid decides it from an *effect*: the measured difference, signed so that a positive
//! value is the claim's direction, in the claim's own unit. The effect is compared with a
//! *margin* — the smallest difference the experiment can tell from chance (its run-to-run
//! spread) or the smallest that matters. Four outcomes: the effect's interval wholly beyond
//! +margin, the claim **holds**; wholly beyond −margin, the opposite is seen and it **does
//! not hold**; wholly inside ±margin, the two sides are **no different** (a result: any
//! difference is smaller than what matters); straddling a margin, the run cannot tell and
//! the claim is **undecided** — the verdict says so instead of reading a coin toss as a
//! result.
//!
//! Where the effect is near the run-to-run spread it is measured over several seeds
//! ([`Effect::over_seeds`]): then its 95 % interval is the mean's; one run's interval is its
//! value alone. Each claim's text states the effect, its interval and the margin
//! ([`Effect::describe`]), so a reader sees why the verdict is what it is.

/// How a claim of the thesis fares in dsgrid's measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The measured numbers agree with the claim, beyond the margin.
    Holds,
    /// Part of the claim holds, part does not (the measured text says which).
    Partly,
    /// The measured numbers contradict the claim, beyond the margin.
    DoesNotHold,
    /// The effect's interval lies wholly within ±margin: the difference the claim names is
    /// smaller than what matters.
    NoDifferent,
    /// The effect's interval straddles a margin: this run cannot tell.
    Undecided,
}

impl Verdict {
    /// The verdict in words, as the report and the tests read it.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Partly => "partly",
            Verdict::DoesNotHold => "does not hold",
            Verdict::NoDifferent => "no different (within the margin)",
            Verdict::Undecided => "undecided (the interval straddles the margin)",
        }
    }

    /// `Holds` when `ok`, else `DoesNotHold`: for facts without a spread (a count, an
    /// order of events), not for comparisons of noisy measures.
    pub fn of(ok: bool) -> Verdict {
        if ok {
            Verdict::Holds
        } else {
            Verdict::DoesNotHold
        }
    }

    /// The verdict of a claim made of several parts: all holding holds; some holding (or
    /// partly) is partly; otherwise all no different is no different, any undecided is
    /// undecided, and the rest — contradicted, or contradicted and no different — does not
    /// hold (the claim is borne out nowhere).
    pub fn all(parts: &[Verdict]) -> Verdict {
        let every = |v: Verdict| parts.iter().all(|&p| p == v);
        let any = |v: Verdict| parts.contains(&v);
        if parts.is_empty() {
            Verdict::Undecided
        } else if every(Verdict::Holds) {
            Verdict::Holds
        } else if any(Verdict::Holds) || any(Verdict::Partly) {
            Verdict::Partly
        } else if every(Verdict::NoDifferent) {
            Verdict::NoDifferent
        } else if any(Verdict::Undecided) {
            Verdict::Undecided
        } else {
            Verdict::DoesNotHold
        }
    }
}

/// A measured effect (positive in the claim's direction) with its 95 % interval and the
/// margin it must clear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Effect {
    /// The effect: the mean over seeds, or the one run's value.
    pub value: f64,
    /// Half-width of its 95 % interval (0 for one run).
    pub half_width: f64,
    /// Seeds it was measured over.
    pub seeds: usize,
    /// The margin: beyond ±margin the effect decides the claim.
    pub margin: f64,
}

impl Effect {
    /// One run's effect against `margin`.
    pub fn single(value: f64, margin: f64) -> Effect {
        Effect {
            value,
            half_width: 0.0,
            seeds: 1,
            margin,
        }
    }

    /// The claim "`lower` is below `higher`", as the share of `higher` by which it is
    /// below (0.25: a quarter lower), against a margin given as such a share.
    pub fn lower(lower: f64, higher: f64, margin: f64) -> Effect {
        Effect::single(
            (higher - lower) / higher.abs().max(f64::MIN_POSITIVE),
            margin,
        )
    }

    /// The mean of `values` (one per seed) with Student's t 95 % interval.
    pub fn over_seeds(values: &[f64], margin: f64) -> Effect {
        Effect::over_seeds_at(values, margin, t95)
    }

    /// The mean of `values` with the interval `t(df)` standard errors wide either side (`t`:
    /// the quantile of the level wanted at `df` degrees of freedom; no interval for one value).
    pub fn over_seeds_at(values: &[f64], margin: f64, t: impl Fn(usize) -> f64) -> Effect {
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n.max(1) as f64;
        let half_width = if n < 2 {
            0.0
        } else {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            t(n - 1) * (var / n as f64).sqrt()
        };
        Effect {
            value: mean,
            half_width,
            seeds: n,
            margin,
        }
    }

    /// Holds when the interval lies wholly at or above +margin, does not hold when wholly
    /// at or below −margin, no different when wholly inside (−margin, +margin), undecided
    /// when it straddles a margin (and when the effect is not a number).
    pub fn verdict(&self) -> Verdict {
        let (lo, hi) = (self.value - self.half_width, self.value + self.half_width);
        if !(lo.is_finite() && hi.is_finite()) {
            Verdict::Undecided
        } else if lo >= self.margin {
            Verdict::Holds
        } else if hi <= -self.margin {
            Verdict::DoesNotHold
        } else if lo > -self.margin && hi < self.margin {
            Verdict::NoDifferent
        } else {
            Verdict::Undecided
        }
    }

    /// An effect made by [`Effect::lower`] in words: "99.7 % lower (margin 33 %)", or
    /// "12.0 % higher (margin 10 %)" where it goes the other way.
    pub fn describe_share(&self) -> String {
        let word = if self.value >= 0.0 { "lower" } else { "higher" };
        format!(
            "{:.1} % {word} (margin {:.0} %)",
            100.0 * self.value.abs(),
            100.0 * self.margin
        )
    }

    /// "+1.23 ± 0.40 s over 5 seeds (margin 0.10)", `digits` after the point.
    pub fn describe(&self, unit: &str, digits: usize) -> String {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        let spread = if self.seeds > 1 {
            format!(
                " ± {:.digits$}{unit} over {} seeds",
                self.half_width, self.seeds
            )
        } else {
            unit.clone()
        };
        format!(
            "{:+.digits$}{spread} (margin {:.digits$})",
            self.value, self.margin
        )
    }
}

/// Student's t quantile for a two-sided 95 % interval with `df` degrees of freedom.
fn t95(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => T[df - 1],
        _ => 1.96,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_run_is_decided_by_its_margin() {
        assert_eq!(Effect::single(0.3, 0.2).verdict(), Verdict::Holds);
        assert_eq!(Effect::single(0.2, 0.2).verdict(), Verdict::Holds);
        assert_eq!(Effect::single(0.19, 0.2).verdict(), Verdict::NoDifferent);
        assert_eq!(Effect::single(-0.19, 0.2).verdict(), Verdict::NoDifferent);
        assert_eq!(Effect::single(-0.2, 0.2).verdict(), Verdict::DoesNotHold);
        assert_eq!(Effect::single(f64::NAN, 0.2).verdict(), Verdict::Undecided);
        assert_eq!(Effect::single(0.0, 0.0).verdict(), Verdict::Holds);
    }

    #[test]
    fn over_seeds_the_whole_interval_must_clear_the_margin() {
        // Mean 1, sample sd 0.1581, n = 5: half-width 2.776·0.1581/√5 = 0.1963.
        let e = Effect::over_seeds(&[0.8, 0.9, 1.0, 1.1, 1.2], 0.5);
        assert!((e.value - 1.0).abs() < 1e-12);
        assert!((e.half_width - 2.776 * (0.025f64).sqrt() / 5f64.sqrt()).abs() < 1e-12);
        assert_eq!(e.verdict(), Verdict::Holds);
        // The same spread around 0.6: the interval reaches below the margin.
        let e = Effect::over_seeds(&[0.4, 0.5, 0.6, 0.7, 0.8], 0.5);
        assert_eq!(e.verdict(), Verdict::Undecided);
        // Around 0 it lies wholly inside ±0.5: no different; around −0.6 it straddles −0.5.
        let e = Effect::over_seeds(&[-0.2, -0.1, 0.0, 0.1, 0.2], 0.5);
        assert_eq!(e.verdict(), Verdict::NoDifferent);
        let e = Effect::over_seeds(&[-0.4, -0.5, -0.6, -0.7, -0.8], 0.5);
        assert_eq!(e.verdict(), Verdict::Undecided);
        // An interval that reaches a margin exactly is not inside it.
        let touching = |value: f64| Effect {
            value,
            half_width: 0.25,
            seeds: 5,
            margin: 0.5,
        };
        assert_eq!(touching(-0.25).verdict(), Verdict::Undecided);
        assert_eq!(touching(0.25).verdict(), Verdict::Undecided);
        assert_eq!(touching(0.0).verdict(), Verdict::NoDifferent);
        let e = Effect::over_seeds(&[-0.8, -0.9, -1.0, -1.1, -1.2], 0.5);
        assert_eq!(e.verdict(), Verdict::DoesNotHold);
        assert_eq!(Effect::over_seeds(&[2.0], 0.5).verdict(), Verdict::Holds);
        assert!(
            e.describe("s", 2).contains("over 5 seeds"),
            "{}",
            e.describe("s", 2)
        );
    }

    #[test]
    fn relative_effects_are_shares_of_the_larger_side() {
        assert_eq!(Effect::lower(75.0, 100.0, 0.2).value, 0.25);
        assert_eq!(Effect::lower(75.0, 100.0, 0.2).verdict(), Verdict::Holds);
        assert_eq!(
            Effect::lower(90.0, 100.0, 0.2).verdict(),
            Verdict::NoDifferent
        );
        assert_eq!(
            Effect::lower(130.0, 100.0, 0.2).verdict(),
            Verdict::DoesNotHold
        );
        assert_eq!(Effect::lower(0.0, 0.0, 0.2).verdict(), Verdict::NoDifferent);
        assert_eq!(
            Effect::lower(75.0, 100.0, 0.2).describe_share(),
            "25.0 % lower (margin 20 %)"
        );
        assert_eq!(
            Effect::lower(130.0, 100.0, 0.1).describe_share(),
            "30.0 % higher (margin 10 %)"
        );
    }

    #[test]
    fn parts_combine_into_one_verdict() {
        use Verdict::*;
        assert_eq!(Verdict::all(&[Holds, Holds]), Holds);
        assert_eq!(Verdict::all(&[DoesNotHold, DoesNotHold]), DoesNotHold);
        assert_eq!(Verdict::all(&[Undecided, Undecided]), Undecided);
        assert_eq!(Verdict::all(&[NoDifferent, NoDifferent]), NoDifferent);
        assert_eq!(Verdict::all(&[NoDifferent, Undecided]), Undecided);
        assert_eq!(Verdict::all(&[NoDifferent, DoesNotHold]), DoesNotHold);
        assert_eq!(Verdict::all(&[Partly, DoesNotHold]), Partly);
        assert_eq!(Verdict::all(&[Holds, Undecided]), Partly);
        assert_eq!(Verdict::all(&[Holds, DoesNotHold]), Partly);
        assert_eq!(Verdict::all(&[]), Undecided);
    }
}
