//! `step_response` (thesis Fig. 4.11): Monte-Carlo runs with and without cross-punishment, RMS error and run-to-run spread over time, convergence times.

use std::time::Instant;

use crate::output::{f, Claim, ExperimentReport, OutDir, Progress};
use crate::plot::{write_figure, PALETTE};
use crate::sweep::Sweep;
use crate::verdict::{Effect, Verdict};
use crate::EvalError;

use crate::drive::tracking::*;

/// The bundled sweep this experiment runs (`sweeps/step_response.ron`).
const SWEEP: &str = "step_response";

/// Thesis Fig. 4.11: Monte-Carlo step response with and without cross-punishment — the
/// bundled sweep (seeds × the `hbof.cross_punishment` axis, a seed's two trackers on one
/// simulation and grid, every run's samples kept) run into `out`'s `sweep/` folder, then
/// aggregated over the runs frame by frame.
pub fn step_response(
    sweep: &Sweep,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let started = Instant::now();
    let table = crate::sweep::run::run_in(sweep, out, progress)?;
    let seconds = started.elapsed().as_secs_f64();
    let series = crate::sweep::table::read_series(
        &out.path("sweep").join(crate::sweep::table::SERIES),
        sweep.items(),
    )?;
    let (item, cp) = (
        table.require("item")?,
        table.require("hbof.cross_punishment")?,
    );
    // Per variant (off, on) the object's samples of every run, in seed order.
    let mut runs: [Vec<Vec<Sample>>; 2] = Default::default();
    for (k, row) in table.rows.iter().enumerate() {
        let on = usize::from(row[cp] == "true");
        let object = series
            .get(table.value(k, item) as usize)
            .and_then(|movers| movers.first())
            .cloned()
            .unwrap_or_default();
        runs[on].push(object);
    }
    let n = runs[0].len();
    let stats = [step_statistics(&runs[0]), step_statistics(&runs[1])];
    let resolved = sweep.resolve(0, 0)?;
    let tc = &resolved.tracker;
    write_settings(
        out,
        &tc.pipeline(&resolved.config),
        tc,
        Some(&resolved.scenario),
    )?;
    write_sigma(out, &stats)?;
    let conv = [
        rms_convergence(&stats[0], CONVERGED_MPS),
        rms_convergence(&stats[1], CONVERGED_MPS),
    ];
    let conv1 = [
        rms_convergence(&stats[0], 1.0),
        rms_convergence(&stats[1], 1.0),
    ];
    write_convergence(out, n, conv, conv1)?;
    write_figures(out, &stats, n)?;
    Ok(report(out, n, conv, conv1, seconds))
}

/// "never" or the time in seconds.
fn show(c: Option<f64>) -> String {
    c.map_or("never".to_string(), |t| f(t, 2))
}

/// `sigma.csv`: per frame the RMS error, the spread over runs and the particles' spread of
/// both variants.
fn write_sigma(out: &OutDir, stats: &[Vec<StepSpread>; 2]) -> Result<(), EvalError> {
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
    )
}

/// `convergence.csv`: both variants' convergence times to 0.5 and 1 m/s.
fn write_convergence(
    out: &OutDir,
    runs: usize,
    conv: [Option<f64>; 2],
    conv1: [Option<f64>; 2],
) -> Result<(), EvalError> {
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
    )
}

/// The σ_vx and σ_vy figures.
fn write_figures(out: &OutDir, stats: &[Vec<StepSpread>; 2], runs: usize) -> Result<(), EvalError> {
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
            &format!("Step response: {name} error (RMS) and spread (std) over {runs} runs"),
            &format!("{name}: RMS error, std (m/s)"),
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
    Ok(())
}

/// The smallest gain in convergence time that counts: one frame (0.1 s; the times are frame
/// times, so less than a frame is no difference).
pub const CONVERGENCE_MARGIN_S: f64 = 0.1 - 1e-9;

/// The claim from both convergence times: the time saved, `off − on`, against one frame. A
/// variant that never converges loses to one that does; neither converging is undecided.
pub fn convergence_verdict(conv: [Option<f64>; 2]) -> Verdict {
    match conv {
        [Some(off), Some(on)] => Effect::single(off - on, CONVERGENCE_MARGIN_S).verdict(),
        [None, Some(_)] => Verdict::Holds,
        [Some(_), None] => Verdict::DoesNotHold,
        [None, None] => Verdict::Undecided,
    }
}

/// The report entry.
fn report(
    out: &OutDir,
    runs: usize,
    conv: [Option<f64>; 2],
    conv1: [Option<f64>; 2],
    seconds: f64,
) -> ExperimentReport {
    let caption = |name: &str| {
        format!("The {name} error after the object starts at 5 m/s in +x, {runs} runs per variant: dark curves are the RMS error of the estimate against the truth over the runs, light curves the standard deviation of the estimate over the runs (the spread Fig. 4.11 plots); the dashed line is the 0.5 m/s convergence limit.")
    };
    ExperimentReport {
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
                "RMS error over {runs} runs stays below 0.5 m/s from {} s without, {} s with (margin one frame)",
                show(conv[0]),
                show(conv[1])
            ),
            verdict: convergence_verdict(conv), effects: Vec::new(), }],
        skipped: None,
    }
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "step_response",
        title: "Step response with and without cross-punishment",
        thesis: "Fig. 4.11",
        runs: "the bundled sweep sweeps/step_response.ron: scenario step_response, 100 Monte-Carlo runs with and without cross-punishment (4 when quick)",
        order: 110,
        run: |ctx: &crate::experiments::Context<'_>| {
            let (sweep, _) = ctx.bundled_sweep(SWEEP, |file, _| {
                if ctx.quick {
                    file.seeds = 4;
                }
            })?;
            step_response(&sweep, &ctx.out, ctx.progress)
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame faster holds, equal is no different, a frame slower does not hold; never
    /// converging loses; neither converging is undecided.
    #[test]
    fn convergence_is_decided_by_one_frame() {
        assert_eq!(convergence_verdict([Some(1.2), Some(1.1)]), Verdict::Holds);
        assert_eq!(
            convergence_verdict([Some(1.2), Some(1.2)]),
            Verdict::NoDifferent
        );
        assert_eq!(
            convergence_verdict([Some(1.2), Some(1.15)]),
            Verdict::NoDifferent
        );
        assert_eq!(
            convergence_verdict([Some(1.1), Some(1.2)]),
            Verdict::DoesNotHold
        );
        assert_eq!(convergence_verdict([None, Some(3.0)]), Verdict::Holds);
        assert_eq!(convergence_verdict([Some(3.0), None]), Verdict::DoesNotHold);
        assert_eq!(convergence_verdict([None, None]), Verdict::Undecided);
    }
}
