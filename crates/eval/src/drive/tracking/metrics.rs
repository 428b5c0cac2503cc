//! The tracking metrics, one definition each: the velocity error and its RMS, the NEES and
//! its χ² bounds, quantiles, the lag behind a reference, the per-frame spread over
//! Monte-Carlo runs, and the 0.5 m/s threshold of convergence.
//!
//! **Three convergences**, side by side below, because they measure different things:
//! [`step_convergence`] per mover from its own last velocity step (a sweep's
//! `convergence_s`), [`run_convergence`] of one run with every mover at once (never = its
//! last time + 0.1 s), and [`rms_convergence`] of the RMS error over an ensemble of runs.
//! All three use [`CONVERGED_MPS`].

use super::track::Sample;

/// The velocity error below which a mover counts as converged, m/s (the thesis's 0.5 m/s).
pub const CONVERGED_MPS: f64 = 0.5;

/// A sample's velocity error, m/s.
pub fn velocity_error(s: &Sample) -> f64 {
    (s.estimate[0] - s.truth[0]).hypot(s.estimate[1] - s.truth[1])
}

/// Root mean square of `values` (NaN for none).
pub fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in values {
        s += v * v;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// Mean of `v` (0 for none).
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Population standard deviation of `v` (0 for none).
pub fn std_dev(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// The `q`-quantile of `v` (sorted copy, nearest rank).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    s[((q * (s.len() - 1) as f64).round() as usize).min(s.len() - 1)]
}

/// `velocity_rmse_mps` of every mover's samples: the RMS velocity error over each mover's
/// frames after its first second (NaN when there are none).
pub fn rmse_of(samples: &[Vec<Sample>]) -> f64 {
    rms(samples
        .iter()
        .filter_map(|mover| Some((mover.first()?.time, mover)))
        .flat_map(|(first, mover)| mover.iter().filter(move |s| s.time >= first + 1.0))
        .map(velocity_error))
}

/// **Convergence of each mover from its own last step**, seconds (the sweep's
/// `convergence_s`): per mover, from its last velocity step (its first frame if it has
/// none) to the first frame after the last one whose error is at or above
/// [`CONVERGED_MPS`]; the worst mover's. NaN when a mover's last frame is still off.
pub fn step_convergence(samples: &[Vec<Sample>]) -> f64 {
    let mut convergence = 0.0f64;
    for mover in samples {
        let Some(first) = mover.first() else {
            continue;
        };
        // Counted from the mover's last velocity step (its first frame if it has none),
        // to the first frame after the last one at or above the limit.
        let step = mover
            .windows(2)
            .rposition(|w| {
                let d = (w[1].truth[0] - w[0].truth[0]).hypot(w[1].truth[1] - w[0].truth[1]);
                d > CONVERGED_MPS
            })
            .map_or(first.time, |k| mover[k + 1].time);
        let since = match mover
            .iter()
            .rposition(|s| velocity_error(s) >= CONVERGED_MPS)
        {
            None => Some(first.time),
            Some(k) => mover.get(k + 1).map(|s| s.time),
        };
        // To the nanosecond: frame times are sums of floats (0.9000000000000001 is 0.9).
        convergence = match since {
            Some(t) => convergence.max(((t - step).max(0.0) * 1e9).round() / 1e9),
            None => f64::NAN,
        };
        if convergence.is_nan() {
            break;
        }
    }
    convergence
}

/// **Convergence of a run, all movers at once**, seconds (`cross_punishment`,
/// `dynamic_comparison`): the first time t ≥ 0 after which every mover's error stays below
/// [`CONVERGED_MPS`]; the run's last time + 0.1 s (one frame) when never.
pub fn run_convergence(samples: &[Vec<Sample>]) -> f64 {
    let frames = samples.iter().map(Vec::len).min().unwrap_or(0);
    let mut since = None;
    let mut last = 0.0;
    for k in 0..frames {
        let t = samples[0][k].time;
        if t < 0.0 {
            continue;
        }
        last = t;
        let ok = samples.iter().all(|m| {
            let s = &m[k];
            velocity_error(s) < CONVERGED_MPS
        });
        if ok {
            since.get_or_insert(t);
        } else {
            since = None;
        }
    }
    since.unwrap_or(last + 0.1)
}

/// Per-frame statistics over the runs of one step-response variant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSpread {
    /// Frame time, s.
    pub time: f64,
    /// RMS over runs of the vx error, m/s.
    pub rms_vx: f64,
    /// RMS over runs of the vy error, m/s.
    pub rms_vy: f64,
    /// Standard deviation over runs of the vx estimate, m/s.
    pub std_vx: f64,
    /// Standard deviation over runs of the vy estimate, m/s.
    pub std_vy: f64,
    /// Mean particle spread, m/s.
    pub spread: f64,
}

/// Aggregates runs (`runs[r][frame]`) frame by frame.
pub fn step_statistics(runs: &[Vec<Sample>]) -> Vec<StepSpread> {
    let frames = runs.iter().map(Vec::len).min().unwrap_or(0);
    (0..frames)
        .map(|k| {
            let at: Vec<&Sample> = runs.iter().map(|r| &r[k]).collect();
            let ex: Vec<f64> = at.iter().map(|s| s.estimate[0]).collect();
            let ey: Vec<f64> = at.iter().map(|s| s.estimate[1]).collect();
            StepSpread {
                time: at[0].time,
                rms_vx: rms(at.iter().map(|s| s.estimate[0] - s.truth[0])),
                rms_vy: rms(at.iter().map(|s| s.estimate[1] - s.truth[1])),
                std_vx: std_dev(&ex),
                std_vy: std_dev(&ey),
                spread: mean(&at.iter().map(|s| s.spread).collect::<Vec<_>>()),
            }
        })
        .collect()
}

/// **Convergence of the ensemble's RMS error**, seconds (`step_response`): over
/// Monte-Carlo runs aggregated by [`step_statistics`], the first time t ≥ 0 after which
/// the RMS velocity error stays below `limit` ([`CONVERGED_MPS`] in every experiment);
/// None if it never settles.
pub fn rms_convergence(stats: &[StepSpread], limit: f64) -> Option<f64> {
    let ok = |s: &StepSpread| s.rms_vx.hypot(s.rms_vy) < limit;
    let mut since = None;
    for s in stats.iter().filter(|s| s.time >= 0.0) {
        if ok(s) {
            since.get_or_insert(s.time);
        } else {
            since = None;
        }
    }
    since
}

/// Largest lag tried, seconds either way.
pub const MAX_LAG_S: f64 = 1.5;

/// The lag of the velocity estimate behind the reference within `window` (seconds): the
/// shift τ, a whole number of frames in ±[`MAX_LAG_S`], that minimises the mean squared
/// difference between the estimate at t and the reference at t − τ over the window's
/// frames (positive: the estimate follows late). `None` when the window holds no frame
/// with a reference τ earlier.
pub fn turn_lag(samples: &[Sample], window: (f64, f64), dt: f64) -> Option<f64> {
    let max = (MAX_LAG_S / dt).round() as i64;
    let inside: Vec<usize> = (0..samples.len())
        .filter(|&k| (window.0..=window.1).contains(&samples[k].time))
        .collect();
    let cost = |tau: i64| -> Option<f64> {
        let pairs: Vec<f64> = inside
            .iter()
            .filter_map(|&k| {
                let j = usize::try_from(k as i64 - tau).ok()?;
                let (e, t) = (samples[k].estimate, samples.get(j)?.truth);
                Some((e[0] - t[0]).powi(2) + (e[1] - t[1]).powi(2))
            })
            .collect();
        (pairs.len() == inside.len() && !pairs.is_empty())
            .then(|| pairs.iter().sum::<f64>() / pairs.len() as f64)
    };
    (-max..=max)
        .filter_map(|tau| cost(tau).map(|c| (tau, c)))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.abs().cmp(&b.0.abs())))
        .map(|(tau, _)| tau as f64 * dt)
}

/// The single-sample 95 % bound of a 2-dof χ² variable (−2 ln 0.05).
pub const CHI2_2DOF_95: f64 = 5.991_464_547_107_979;

/// (v̂ − v)ᵀΣ⁻¹(v̂ − v) of a detected sample; None where Σ is singular
/// ([`dsgrid_fusion::math::mahalanobis2`]).
pub fn nees(s: &Sample) -> Option<f64> {
    if !s.detected {
        return None;
    }
    let e = [s.estimate[0] - s.truth[0], s.estimate[1] - s.truth[1]];
    dsgrid_fusion::math::mahalanobis2(e, s.covariance)
}

/// The χ² 95 % interval of the mean of `k` independent 2-dof χ² samples: χ²(2k) quantiles
/// by the Wilson–Hilferty approximation, divided by k.
pub fn nees_bounds(k: usize) -> (f64, f64) {
    let dof = 2.0 * k as f64;
    let q = |z: f64| {
        let a = 2.0 / (9.0 * dof);
        dof * (1.0 - a + z * a.sqrt()).powi(3) / k as f64
    };
    (q(-1.959_963_984_540_054), q(1.959_963_984_540_054))
}
