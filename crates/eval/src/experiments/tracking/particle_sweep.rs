//! `particle_sweep`: velocity error and cycle time against the particle count N.

use dsgrid_fusion::hbof::HbofParams;
use dsgrid_fusion::tracker::TrackerSpec;
use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;

use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::plot::{write_panels, LineChart, PALETTE};
use crate::EvalError;

use super::*;

/// Velocity error and cycle time against the particle count, on `pedestrians`.
pub fn particle_sweep(
    scenario: &Scenario,
    base: &PipelineConfig,
    tc: &TrackingConfig,
    counts: &[usize],
    frames: Option<usize>,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let pipeline = tc.pipeline(base);
    let g = tc.geometry();
    let mut rows = Vec::new();
    let mut err_pts = Vec::new();
    let mut ms_pts = Vec::new();
    // One simulation and one grid feed a tracker per count, stepped one after another
    // (each cycle timed alone).
    let hbofs: Vec<TrackerSpec> = counts
        .iter()
        .map(|&n| {
            TrackerSpec::Hbof(HbofParams {
                particles: n,
                ..tc.hbof
            })
        })
        .collect();
    let sim = dsgrid_sim::Simulator::new(scenario);
    let runs = track_on(
        &sim,
        &pipeline,
        &hbofs,
        g,
        frames,
        &mut |k, n, _, _| progress("particle_sweep", k as u64 + 1, n as u64),
        None,
    );
    for (&n, run) in counts.iter().zip(&runs) {
        let err = rms(run
            .samples
            .iter()
            .flatten()
            .filter(|x| x.time >= 1.0)
            .map(|x| (x.estimate[0] - x.truth[0]).hypot(x.estimate[1] - x.truth[1])));
        let ms = mean(&run.cycle_ms);
        rows.push(vec![n.to_string(), f(err, 4), f(ms, 3)]);
        err_pts.push((n as f64, err));
        ms_pts.push((n as f64, ms));
    }
    write_settings(out, &pipeline, tc, None)?;
    out.csv(
        "sweep.csv",
        &["particles", "rms_velocity_error_mps", "mean_cycle_ms"],
        &rows,
    )?;
    let mut e = LineChart {
        title: "Velocity error against particle count (pedestrians)".into(),
        x_label: "particles N".into(),
        y_label: "RMS velocity error (m/s)".into(),
        series: vec![series("three pedestrians, after 1 s", err_pts, PALETTE[0])],
        log_x: true,
        ..Default::default()
    };
    e.reference_lines = vec![];
    let t = LineChart {
        title: "Tracker cycle time against particle count".into(),
        x_label: "particles N".into(),
        y_label: "cycle time (ms)".into(),
        series: vec![series("HBOF step", ms_pts, PALETTE[1])],
        log_x: true,
        reference_lines: vec![(100.0, "100 ms (10 Hz)".into())],
        ..Default::default()
    };
    write_panels(&out.stem("sweep"), &[e, t], 2, (700, 480))?;
    let best = rows
        .iter()
        .map(|r| format!("N = {}: {} m/s, {} ms", r[0], r[1], r[2]))
        .collect::<Vec<_>>()
        .join("; ");
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Particle count: accuracy against cost".into(),
        figures: vec![out.figure(
            "sweep",
            "—",
            "RMS velocity error of the three pedestrians (left) and the mean HBOF cycle time (right) against the particle count N: choose the smallest N where the error has levelled off.",
        )],
        headline: vec![("error and cycle time per N".into(), best)],
        notes: vec![],
        claims: Vec::new(),
    })
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "particle_sweep",
        title: "Velocity error and cycle time against the particle count",
        thesis: "—",
        runs: "scenario pedestrians at each particle count of its tracker config (2,000 and 10,000, 20 frames, when quick)",
        order: 130,
        run: |ctx: &crate::experiments::Context<'_>| {
            let tc = ctx.tracker("pedestrians")?;
            let counts = if ctx.quick { vec![2_000, 10_000] } else { tc.particle_sweep.clone() };
            particle_sweep(&ctx.scenario("pedestrians")?, &ctx.config, &tc, &counts, ctx.frames(20), &ctx.out, ctx.progress)
        },
    }
}
