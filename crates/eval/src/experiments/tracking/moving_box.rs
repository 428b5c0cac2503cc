//! `moving_box` (thesis Fig. 4.7): tracked vx, vy of a 0.5 m box against its sine/cosine references.

use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;

use crate::output::{f, Claim, ExperimentReport, OutDir, Progress};
use crate::plot::{write_panels, PALETTE};
use crate::verdict::{Effect, Verdict};
use crate::EvalError;
use rayon::prelude::*;

use crate::drive::tracking::*;

/// The share by which the error away from zero velocity must be below the error near it
/// for "worst near zero" (20 %).
pub const NEAR_ZERO_MARGIN: f64 = 0.2;

/// Thesis Fig. 4.7: the moving box.
pub fn moving_box(
    scenario: &Scenario,
    base: &PipelineConfig,
    tc: &TrackingConfig,
    frames: Option<usize>,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let pipeline = tc.pipeline(base);
    let g = tc.geometry();
    let run = track(
        scenario,
        &pipeline,
        tc.spec(),
        g,
        frames,
        &mut |k, n, _, _| {
            progress("moving_box", k as u64 + 1, n as u64);
        },
    );
    let s = &run.samples[0];
    write_settings(out, &pipeline, tc, Some(scenario))?;
    write_velocity(out, s)?;
    write_figure(out, s, tc.tracker.title())?;
    let errors = [0, 1].map(|axis| AxisErrors::of(s, axis, 0));
    let (lagged, lag) = lag_removed(s);
    // The claim over the scene's next seeds too, each tracked on its own (in parallel).
    let others: Vec<[AxisErrors; 2]> = (1..SEEDS)
        .into_par_iter()
        .map(|k| {
            let mut sc = scenario.clone();
            sc.seed = sc.seed.wrapping_add(k);
            let run = track(&sc, &pipeline, tc.spec(), g, frames, &mut |_, _, _, _| {});
            lag_removed(&run.samples[0]).0
        })
        .collect();
    let per_seed: Vec<[AxisErrors; 2]> = std::iter::once(lagged).chain(others).collect();
    write_seeds(out, scenario.seed, &per_seed)?;
    let lagged = per_seed[0];
    let detected = s.iter().filter(|x| x.detected).count() as f64 / s.len().max(1) as f64;
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Moving box: velocity tracking".into(),
        figures: vec![out.figure("velocity", "Fig. 4.7", &caption(&errors, lag, &lagged))],
        headline: vec![
            ("RMSE vx after 1 s, m/s".into(), f(errors[0].all, 3)),
            ("RMSE vy after 1 s, m/s".into(), f(errors[1].all, 3)),
            (
                "RMSE vx outside zero crossings (|vx| > 0.5), m/s".into(),
                f(errors[0].elsewhere, 3),
            ),
            (
                "RMSE vy outside zero crossings (|vy| > 0.5), m/s".into(),
                f(errors[1].elsewhere, 3),
            ),
            (
                "frames with particles on the box".into(),
                f(100.0 * detected, 1) + " %",
            ),
            (
                LAG_HEADLINE.into(),
                lag.map_or("not measured (run too short)".into(), |l| f(l, 2)),
            ),
            ("mean tracker cycle, ms".into(), f(mean(&run.cycle_ms), 2)),
        ],
        notes: vec![],
        claims: claim(&per_seed, lag).into_iter().collect(),
        skipped: None,
    })
}

/// The seeds the claim is decided over: the scene with its own seed and the next four (other
/// sensor noise and particles). Measured by `scripts/seed_spread.py` when it was decided on
/// one run: over five seeds vx's share is 0.32 ± 0.06 (mean ± std) against a margin of 0.2,
/// 2.2 std — too near for one run to decide.
pub const SEEDS: u64 = 5;

/// One run's errors with the estimate's lag removed, and the lag: the estimate follows the
/// sine late, and "worst near zero" is judged with that lag removed (the estimate at t
/// against the reference at t − lag), or a lag alone would read as it.
fn lag_removed(s: &[Sample]) -> ([AxisErrors; 2], Option<f64>) {
    let dt = s.get(1).map_or(0.1, |b| b.time - s[0].time);
    let end = s.last().map_or(0.0, |x| x.time);
    let lag = turn_lag(s, (1.0 + MAX_LAG_S + dt, end - MAX_LAG_S - dt), dt);
    let shift = lag.map_or(0, |l| (l / dt).round() as i64);
    ([0, 1].map(|axis| AxisErrors::of(s, axis, shift)), lag)
}

/// `seeds.csv`: per seed and axis the lag-removed RMS errors near zero and elsewhere, and the
/// share by which the error elsewhere is lower (the claim's effect per seed).
fn write_seeds(out: &OutDir, first: u64, per_seed: &[[AxisErrors; 2]]) -> Result<(), EvalError> {
    let rows: Vec<Vec<String>> = per_seed
        .iter()
        .enumerate()
        .flat_map(|(k, e)| {
            e.iter().enumerate().map(move |(axis, a)| {
                vec![
                    first.wrapping_add(k as u64).to_string(),
                    ["vx", "vy"][axis].to_string(),
                    f(a.near, 4),
                    f(a.elsewhere, 4),
                    f(a.share(), 4),
                ]
            })
        })
        .collect();
    out.csv(
        "seeds.csv",
        &[
            "seed",
            "axis",
            "near_zero_rmse_mps",
            "elsewhere_rmse_mps",
            "elsewhere_lower_share",
        ],
        &rows,
    )
}

/// The headline row of the estimate's lag, s (the tests read it).
pub const LAG_HEADLINE: &str = "lag of the estimate behind the reference, s";

/// One axis's RMS velocity errors after the first second (the tracker starts with no
/// particles): over all samples, within ±0.5 m/s of zero true velocity (where the cells
/// tend to the static state, thesis §4.3.1), and elsewhere — the estimate of frame k
/// against the reference of frame k − `shift` (0: no lag removed).
#[derive(Debug, Clone, Copy)]
struct AxisErrors {
    all: f64,
    near: f64,
    elsewhere: f64,
}

impl AxisErrors {
    fn of(s: &[Sample], axis: usize, shift: i64) -> Self {
        let pairs = || {
            (0..s.len()).filter_map(move |k| {
                let j = usize::try_from(k as i64 - shift).ok()?;
                let reference = s.get(j)?.truth[axis];
                (s[k].time >= 1.0).then_some((s[k].estimate[axis], reference))
            })
        };
        let rms_of =
            |keep: &dyn Fn(f64) -> bool| rms(pairs().filter(|p| keep(p.1)).map(|(e, t)| e - t));
        Self {
            all: rms_of(&|_| true),
            near: rms_of(&|v| v.abs() <= 0.5),
            elsewhere: rms_of(&|v| v.abs() > 0.5),
        }
    }

    /// The share by which the error elsewhere is below the error near zero.
    fn share(&self) -> f64 {
        Effect::lower(self.elsewhere, self.near, NEAR_ZERO_MARGIN).value
    }

    /// Whether the run crossed zero on this axis and also left it (a short run may not).
    fn measured(&self) -> bool {
        self.near.is_finite() && self.elsewhere.is_finite()
    }
}

/// `velocity.csv`: per frame the true and estimated velocity, the particles' spread and
/// whether particles were on the box.
fn write_velocity(out: &OutDir, s: &[Sample]) -> Result<(), EvalError> {
    let rows: Vec<Vec<String>> = s
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let mut row = vec![i.to_string(), f(x.time, 3)];
            row.extend(velocity_cells(x));
            row
        })
        .collect();
    let mut header = vec!["frame", "time_s"];
    header.extend(VELOCITY_COLUMNS);
    out.csv("velocity.csv", &header, &rows)
}

/// The figure: vx and vy, each estimate against its reference.
fn write_figure(out: &OutDir, s: &[Sample], tracker: &str) -> Result<(), EvalError> {
    let panels = [0usize, 1].map(|axis| {
        let name = ["vx", "vy"][axis];
        chart(
            &format!("Moving box: {name}"),
            &format!("{name} (m/s)"),
            vec![
                series(
                    "reference",
                    s.iter().map(|x| (x.time, x.truth[axis])).collect(),
                    PALETTE[7],
                ),
                series(
                    &format!("{tracker} estimate"),
                    s.iter().map(|x| (x.time, x.estimate[axis])).collect(),
                    PALETTE[axis],
                ),
            ],
        )
    });
    write_panels(&out.stem("velocity"), &panels, 1, (1000, 380))?;
    Ok(())
}

/// The caption, with the errors near and away from zero where the run measured both, as
/// measured and with the lag removed.
fn caption(e: &[AxisErrors; 2], lag: Option<f64>, lagged: &[AxisErrors; 2]) -> String {
    let mut text =
        "Tracked vx (top) and vy (bottom) of the 0.5 m box against the sine/cosine references."
            .to_string();
    if e.iter().all(AxisErrors::measured) {
        text += &format!(
            " After 1 s the RMS error is {:.3} m/s (vx) and {:.3} m/s (vy) within ±0.5 m/s of the zero crossings, {:.3} and {:.3} m/s elsewhere.",
            e[0].near, e[1].near, e[0].elsewhere, e[1].elsewhere
        );
        if let Some(l) = lag.filter(|_| lagged.iter().all(AxisErrors::measured)) {
            text += &format!(
                " The estimate lags the reference by {l:.2} s; with the lag removed, {:.3} and {:.3} m/s near zero, {:.3} and {:.3} m/s elsewhere.",
                lagged[0].near, lagged[1].near, lagged[0].elsewhere, lagged[1].elsewhere
            );
        }
    }
    text
}

/// "Worst near zero": on each axis, with the estimate's lag removed (the errors of the
/// estimate against the reference `lag` earlier), the error elsewhere at least
/// [`NEAR_ZERO_MARGIN`] lower than near zero, over the seeds (`per_seed`, the first the run
/// drawn) — a lag alone makes the error largest where the reference changes fastest, at
/// the zero crossings of a sine. A run too short to cross zero on both axes says nothing
/// either way.
fn claim(per_seed: &[[AxisErrors; 2]], lag: Option<f64>) -> Option<Claim> {
    let measured: Vec<&[AxisErrors; 2]> = per_seed
        .iter()
        .filter(|e| e.iter().all(AxisErrors::measured))
        .collect();
    let e = measured.first()?;
    let effects = [0, 1].map(|axis| {
        let shares: Vec<f64> = measured.iter().map(|e| e[axis].share()).collect();
        Effect::over_seeds(&shares, NEAR_ZERO_MARGIN)
    });
    const PARTS: [&str; 2] = [
        "vx: error elsewhere lower than near zero, share",
        "vy: error elsewhere lower than near zero, share",
    ];
    let share = |e: &Effect| {
        format!(
            "{:.1} ± {:.1} % lower over {} seeds (margin {:.0} %)",
            100.0 * e.value,
            100.0 * e.half_width,
            e.seeds,
            100.0 * e.margin
        )
    };
    Some(Claim {
        claim: "velocity estimates are worst near zero velocity (the cells turn static)".into(),
        figure: "Fig. 4.7".into(),
        measured: format!(
            "with the estimate's lag ({}) removed, RMS error within ±0.5 m/s of zero / elsewhere after 1 s in the first run: vx {:.3} / {:.3} m/s, vy {:.3} / {:.3} m/s; elsewhere, over the seeds (seeds.csv): vx {}, vy {}",
            lag.map_or("not measured".to_string(), |l| format!("{l:.2} s")),
            e[0].near,
            e[0].elsewhere,
            e[1].near,
            e[1].elsewhere,
            share(&effects[0]),
            share(&effects[1])
        ),
        verdict: Verdict::all(&[effects[0].verdict(), effects[1].verdict()]),
        effects: vec![(PARTS[0].into(), effects[0]), (PARTS[1].into(), effects[1])],
    })
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "moving_box",
        title: "Moving box: velocity tracking",
        thesis: "Fig. 4.7",
        runs: "scenario moving_box with its tracker config (40 frames when quick)",
        order: 90,
        run: |ctx: &crate::experiments::Context<'_>| {
            moving_box(
                &ctx.scenario("moving_box")?,
                &ctx.config,
                &ctx.tracker("moving_box")?,
                ctx.frames(40),
                &ctx.out,
                ctx.progress,
            )
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sine and its estimate `delay` frames late, plus `bump` m/s of error where the
    /// reference is within 0.5 m/s of zero.
    fn samples(delay: usize, bump: f64) -> Vec<Sample> {
        let truth = |k: usize| {
            let t = 0.1 * k as f64;
            [2.0 * (0.5 * t).sin(), 2.0 * (0.5 * t).cos()]
        };
        (0..300usize)
            .map(|k| {
                let late = truth(k.saturating_sub(delay));
                let near = |v: f64| if v.abs() <= 0.5 { bump } else { 0.0 };
                Sample {
                    time: 0.1 * k as f64,
                    truth: truth(k),
                    estimate: [late[0] + near(late[0]), late[1] + near(late[1])],
                    detected: true,
                    spread: 0.0,
                    covariance: [[0.0; 2]; 2],
                }
            })
            .collect()
    }

    fn verdict(s: &[Sample]) -> Verdict {
        let lag = turn_lag(s, (1.0 + MAX_LAG_S + 0.1, 29.9 - MAX_LAG_S - 0.1), 0.1);
        let shift = lag.map_or(0, |l| (l / 0.1).round() as i64);
        claim(&[[0, 1].map(|a| AxisErrors::of(s, a, shift))], lag)
            .unwrap()
            .verdict
    }

    /// A lag alone makes the raw error largest near the zero crossings, yet with the lag
    /// removed the errors are equal: the claim is no different, not "holds"; an error that
    /// is really larger near zero holds.
    #[test]
    fn a_lag_alone_does_not_make_the_estimate_worst_near_zero() {
        let lagged = samples(7, 0.0);
        let raw = [0, 1].map(|a| AxisErrors::of(&lagged, a, 0));
        assert!(raw.iter().all(|e| e.near > 1.2 * e.elsewhere));
        assert_eq!(verdict(&lagged), Verdict::NoDifferent);
        assert_eq!(verdict(&samples(7, 0.4)), Verdict::Holds);
    }

    /// Over seeds: the same near-zero error in every seed holds; seeds that disagree (a
    /// near-zero error in some, none in others) leave the claim undecided.
    #[test]
    fn the_claim_is_decided_over_the_seeds() {
        let errors = |bump: f64| {
            let s = samples(7, bump);
            lag_removed(&s).0
        };
        let all = [errors(0.4); 5];
        assert_eq!(claim(&all, Some(0.7)).unwrap().verdict, Verdict::Holds);
        assert_eq!(claim(&all, Some(0.7)).unwrap().effects[0].1.seeds, 5);
        // Both axes must hold: vx worst near zero, vy not (no different) is partly.
        let axes = |vy_near: f64| {
            [
                AxisErrors {
                    all: 0.7,
                    near: 1.0,
                    elsewhere: 0.5,
                },
                AxisErrors {
                    all: 0.7,
                    near: vy_near,
                    elsewhere: 0.5,
                },
            ]
        };
        assert_eq!(
            claim(&[axes(1.0); 5], None).unwrap().verdict,
            Verdict::Holds
        );
        assert_eq!(
            claim(&[axes(0.5); 5], None).unwrap().verdict,
            Verdict::Partly
        );
        // The error higher away from zero than near it on both axes: does not hold.
        let better_near = AxisErrors {
            all: 0.4,
            near: 0.25,
            elsewhere: 0.5,
        };
        assert_eq!(
            claim(&[[better_near; 2]; 5], None).unwrap().verdict,
            Verdict::DoesNotHold
        );
        let mixed = [
            errors(0.4),
            errors(0.0),
            errors(0.4),
            errors(0.0),
            errors(0.2),
        ];
        assert_eq!(
            claim(&mixed, Some(0.7)).unwrap().verdict,
            Verdict::Undecided
        );
    }
}
