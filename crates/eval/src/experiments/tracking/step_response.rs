//! `step_response` (thesis Fig. 4.11): Monte-Carlo runs with and without cross-punishment, RMS error and run-to-run spread over time, convergence times.

use std::time::Instant;

use dsgrid_fusion::hbof::HbofParams;
use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;
use rayon::prelude::*;

use crate::output::{f, Claim, ExperimentReport, OutDir, Progress, Verdict};
use crate::plot::{write_figure, PALETTE};
use crate::EvalError;

use super::*;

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

/// First time t ≥ 0 after which the RMS velocity error stays below `limit` (None if it
/// never settles).
pub fn convergence_time(stats: &[StepSpread], limit: f64) -> Option<f64> {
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

/// Thesis Fig. 4.11: Monte-Carlo step response with and without cross-punishment.
pub fn step_response(
    scenario: &Scenario,
    base: &PipelineConfig,
    tc: &TrackingConfig,
    runs: usize,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let pipeline = tc.pipeline(base);
    let g = tc.geometry(pipeline.grid.resolution);
    let started = Instant::now();
    let jobs: Vec<(bool, usize)> = [false, true]
        .iter()
        .flat_map(|&cp| (0..runs).map(move |r| (cp, r)))
        .collect();
    let done = std::sync::atomic::AtomicU64::new(0);
    let results: Vec<Vec<Sample>> = jobs
        .par_iter()
        .map(|&(cp, r)| {
            let mut s = scenario.clone();
            s.seed = scenario.seed.wrapping_add(r as u64);
            let hbof = HbofParams {
                cross_punishment: cp,
                seed: tc.hbof.seed.wrapping_add(r as u64),
                ..tc.hbof
            };
            let run = track(&s, &pipeline, hbof, g, None, &mut |_, _, _, _| {});
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress("step_response", k, jobs.len() as u64);
            run.samples.into_iter().next().unwrap_or_default()
        })
        .collect();
    let seconds = started.elapsed().as_secs_f64();
    let (off, on) = results.split_at(runs);
    let stats = [step_statistics(off), step_statistics(on)];
    write_settings(out, &pipeline, tc, Some(scenario))?;
    let rows: Vec<Vec<String>> = stats[0]
        .iter()
        .zip(&stats[1])
        .map(|(a, b)| {
            let mut r = vec![f(a.time, 3)];
            for s in [a, b] {
                r.extend([
                    f(s.rms_vx, 4),
                    f(s.rms_vy, 4),
                    f(s.std_vx, 4),
                    f(s.std_vy, 4),
                    f(s.spread, 4),
                ]);
            }
            r
        })
        .collect();
    out.csv(
        "sigma.csv",
        &[
            "time_s",
            "off_rms_error_vx_mps",
            "off_rms_error_vy_mps",
            "off_std_vx_mps",
            "off_std_vy_mps",
            "off_particle_spread_mps",
            "on_rms_error_vx_mps",
            "on_rms_error_vy_mps",
            "on_std_vx_mps",
            "on_std_vy_mps",
            "on_particle_spread_mps",
        ],
        &rows,
    )?;
    let conv = [
        convergence_time(&stats[0], 0.5),
        convergence_time(&stats[1], 0.5),
    ];
    let conv1 = [
        convergence_time(&stats[0], 1.0),
        convergence_time(&stats[1], 1.0),
    ];
    let show = |c: Option<f64>| c.map_or("never".to_string(), |t| f(t, 2));
    out.csv(
        "convergence.csv",
        &[
            "variant",
            "runs",
            "convergence_time_0.5mps_s",
            "convergence_time_1.0mps_s",
        ],
        &[
            vec![
                "cross_punishment_off".into(),
                runs.to_string(),
                show(conv[0]),
                show(conv1[0]),
            ],
            vec![
                "cross_punishment_on".into(),
                runs.to_string(),
                show(conv[1]),
                show(conv1[1]),
            ],
        ],
    )?;
    for (axis, name) in ["vx", "vy"].iter().enumerate() {
        let pick = |s: &StepSpread, rmse: bool| match (axis, rmse) {
            (0, true) => s.rms_vx,
            (0, false) => s.std_vx,
            (_, true) => s.rms_vy,
            (_, false) => s.std_vy,
        };
        let curve = |v: usize, rmse: bool| -> Vec<(f64, f64)> {
            stats[v]
                .iter()
                .filter(|s| s.time >= 0.0)
                .map(|s| (s.time, pick(s, rmse)))
                .collect()
        };
        let mut c = chart(
            &format!("Step response: σ_{name} over {runs} runs"),
            &format!("σ_{name} (m/s)"),
            vec![
                series(
                    "RMS error, without cross-punishment",
                    curve(0, true),
                    PALETTE[0],
                ),
                series(
                    "RMS error, with cross-punishment",
                    curve(1, true),
                    PALETTE[1],
                ),
                series(
                    "std over runs, without",
                    curve(0, false),
                    lighten(PALETTE[0]),
                ),
                series("std over runs, with", curve(1, false), lighten(PALETTE[1])),
            ],
        );
        c.reference_lines = vec![(0.5, "0.5 m/s".into())];
        write_figure(&out.stem(&format!("sigma_{name}")), (1000, 520), &c)?;
    }
    let caption = |name: &str| {
        format!("σ_{name}(t) after the object starts at 5 m/s in +x, {runs} runs per variant: dark curves are the RMS error of the estimate against the truth over the runs, light curves the standard deviation of the estimate over the runs (the spread Fig. 4.11 plots); the dashed line is the 0.5 m/s convergence limit.")
    };
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Step response with and without cross-punishment".into(),
        figures: vec![
            out.figure("sigma_vx", "Fig. 4.11", &caption("vx")),
            out.figure("sigma_vy", "Fig. 4.11", &caption("vy")),
        ],
        headline: vec![
            ("convergence time without cross-punishment, s".into(), show(conv[0])),
            ("convergence time with cross-punishment, s".into(), show(conv[1])),
            ("time the error stays below 1 m/s, without / with, s".into(), format!("{} / {}", show(conv1[0]), show(conv1[1]))),
            ("Monte-Carlo runs per variant".into(), runs.to_string()),
            ("wall time of all runs, s".into(), f(seconds, 1)),
        ],
        notes: vec!["Convergence time: the first time after which the RMS velocity error over the runs stays below 0.5 m/s (also 1 m/s; step_response/convergence.csv); \"never\" when it does not settle by the end of the run.".into()],
        claims: vec![Claim {
            claim: "cross-punishment shortens the step response's convergence".into(),
            figure: "Fig. 4.11".into(),
            measured: format!(
                "RMS error over {runs} runs stays below 0.5 m/s from {} s without, {} s with",
                show(conv[0]),
                show(conv[1])
            ),
            verdict: Verdict::of(match (conv[0], conv[1]) {
                (Some(off), Some(on)) => on < off - 0.1 + 1e-9,
                (None, Some(_)) => true,
                _ => false,
            }),
        }],
    })
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "step_response",
        title: "Step response with and without cross-punishment",
        thesis: "Fig. 4.11",
        runs: "scenario step_response, Monte-Carlo runs with and without cross-punishment (4 when quick)",
        order: 110,
        timed: false,
        run: |ctx: &crate::experiments::Context<'_>| {
            let tc = ctx.tracker("step_response")?;
            let runs = if ctx.quick { 4 } else { tc.runs };
            step_response(&ctx.scenario("step_response")?, &ctx.config, &tc, runs, &ctx.out, ctx.progress)
        },
    }
}
