//! A case's row per tracker: RMSE, lag, convergence, classification, NEES, cycle time.

use super::cases::*;
use super::runs::*;
use crate::drive::tracking::*;

/// One tracker's numbers on one case.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Case id.
    pub case: &'static str,
    /// Tracker id.
    pub tracker: &'static str,
    /// Runs.
    pub runs: usize,
    /// Velocity RMSE, m/s.
    pub rmse: f64,
    /// Lag of the estimate, s (continuous cases; the mean over movers).
    pub lag: Option<f64>,
    /// Convergence time per run, s (step cases; [`run_convergence`]: the first time after
    /// which the error stays below [`CONVERGED_MPS`], the run's end + one frame where it never
    /// does), and whether each converged: within [`Case::within_s`] of the step.
    pub convergence: Vec<(f64, bool)>,
    /// Classification counts.
    pub counts: Counts,
    /// The case's convergence bound, s ([`Case::within_s`]).
    pub within_s: f64,
    /// Scores against what the sensor saw, and per object (the `scores` module).
    pub scores: super::scores::Scores,
    /// NEES values of the scored, detected samples with a regular covariance.
    pub nees: Vec<f64>,
    /// Mean tracker cycle, ms.
    pub cycle_ms: f64,
    /// Median over runs of the velocity spread on the object at 1 s after the start.
    pub spread_1s: f64,
    /// Share of the DS map's OCC cells at each run's end within one cell of the truth's
    /// (over the runs; NaN without OCC cells).
    pub map_precision: f64,
}

impl Row {
    pub(super) fn of(c: &Case, tracker: &'static str, runs: &[TrackerRun], dt: f64) -> Row {
        let scored = || {
            runs.iter()
                .flat_map(|r| r.samples.iter().flatten())
                .filter(|s| s.time >= SCORED_FROM_S)
        };
        let rmse = rms(scored().map(velocity_error));
        let lag = (!c.step)
            .then(|| {
                let lags: Vec<f64> = runs[0]
                    .samples
                    .iter()
                    .filter_map(|m| {
                        let end = m.last()?.time;
                        let margin = MAX_LAG_S + dt;
                        turn_lag(m, (SCORED_FROM_S + margin, end - margin), dt)
                    })
                    .collect();
                (!lags.is_empty()).then(|| mean(&lags))
            })
            .flatten();
        let convergence = if c.step {
            runs.iter()
                .map(|r| {
                    let t = run_convergence(&r.samples);
                    let end = r
                        .samples
                        .first()
                        .and_then(|m| m.last())
                        .map_or(0.0, |s| s.time);
                    (t, t <= end && t <= c.within_s + 1e-9)
                })
                .collect()
        } else {
            Vec::new()
        };
        let mut counts = Counts::default();
        let mut scores = super::scores::Scores::default();
        for r in runs {
            counts.merge(&r.counts);
            scores.merge(&r.scores);
        }
        let (near, all) = runs
            .iter()
            .fold((0, 0), |a, r| (a.0 + r.map_occ.0, a.1 + r.map_occ.1));
        let spreads: Vec<f64> = runs
            .iter()
            .filter_map(|r| {
                let m = r.samples.first()?;
                m.iter()
                    .find(|s| s.time >= SCORED_FROM_S - 1e-9)
                    .map(|s| s.spread)
            })
            .collect();
        let cycles: Vec<f64> = runs
            .iter()
            .flat_map(|r| r.cycle_ms.iter().copied())
            .collect();
        Row {
            case: c.id,
            tracker,
            runs: runs.len(),
            rmse,
            lag,
            convergence,
            within_s: c.within_s,
            counts,
            scores,
            nees: scored().filter_map(nees).collect(),
            cycle_ms: mean(&cycles),
            spread_1s: quantile(&spreads, 0.5),
            map_precision: near as f64 / all as f64,
        }
    }

    /// Median convergence time over the runs that converged, s (NaN without).
    pub fn median_converged(&self) -> f64 {
        let t: Vec<f64> = self
            .convergence
            .iter()
            .filter(|c| c.1)
            .map(|c| c.0)
            .collect();
        quantile(&t, 0.5)
    }

    /// Runs that converged (within [`Row::within_s`] of the step, staying so).
    pub fn converged(&self) -> usize {
        self.runs - self.never()
    }

    /// Runs whose object found converged within [`Row::within_s`] of the step (and stayed
    /// so to the run's end, [`super::scores::MoverScore::converged_by`]).
    pub fn object_converged(&self) -> usize {
        self.scores
            .movers
            .iter()
            .filter(|m| m.converged_by(self.within_s))
            .count()
    }

    /// Runs that did not converge within [`Row::within_s`] of the step.
    pub fn never(&self) -> usize {
        self.convergence.iter().filter(|c| !c.1).count()
    }

    /// Quantile `q` of the convergence times, never-converged runs counted as their end.
    pub fn convergence_quantile(&self, q: f64) -> f64 {
        let t: Vec<f64> = self.convergence.iter().map(|c| c.0).collect();
        quantile(&t, q)
    }

    /// Mean NEES (NaN without samples).
    pub fn nees_mean(&self) -> f64 {
        if self.nees.is_empty() {
            f64::NAN
        } else {
            mean(&self.nees)
        }
    }
}
