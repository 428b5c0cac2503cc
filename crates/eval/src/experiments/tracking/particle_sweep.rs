//! `particle_sweep`: velocity error and cycle time against the particle count N.

use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::plot::{write_panels, LineChart, PALETTE};
use crate::sweep::Sweep;
use crate::EvalError;

use crate::drive::tracking::*;

/// The bundled sweep file this experiment runs (`sweeps/particle_sweep.ron`).
const SWEEP: &str = "particle_sweep";

/// Velocity error and cycle time against the particle count, on `pedestrians`: the
/// bundled sweep run into `out`'s `sweep/` folder (its items one after another, each cycle
/// timed alone), then drawn.
pub fn particle_sweep(
    sweep: &Sweep,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let table = crate::sweep::run::run_in(sweep, out, progress)?;
    let resolved = sweep.resolve(0, 0)?;
    let (pipeline, tc) = (
        resolved.tracker.pipeline(&resolved.config),
        &resolved.tracker,
    );
    let (n_col, e_col, t_col) = (
        table.require("hbof.particles")?,
        table.require("velocity_rmse_mps")?,
        table.require("cycle_ms")?,
    );
    let mut rows = Vec::new();
    let mut err_pts = Vec::new();
    let mut ms_pts = Vec::new();
    for (k, r) in table.rows.iter().enumerate() {
        let (n, err, ms) = (
            table.value(k, n_col),
            table.value(k, e_col),
            table.value(k, t_col),
        );
        rows.push(vec![r[n_col].clone(), f(err, 4), f(ms, 3)]);
        err_pts.push((n, err));
        ms_pts.push((n, ms));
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
        markers: true,
        ..Default::default()
    };
    e.reference_lines = vec![];
    let t = LineChart {
        title: "Tracker cycle time against particle count".into(),
        x_label: "particles N".into(),
        y_label: "cycle time (ms)".into(),
        series: vec![series("HBOF step", ms_pts, PALETTE[1])],
        log_x: true,
        // On a log scale the cycle times stay apart from the 100 ms frame budget.
        log_y: true,
        markers: true,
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
        skipped: None,
    })
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "particle_sweep",
        title: "Velocity error and cycle time against the particle count",
        thesis: "—",
        runs: "the bundled sweep sweeps/particle_sweep.ron: scenario pedestrians at each particle count N, one after another (2,000 and 10,000 on 2 s when quick)",
        order: 130,
        run: |ctx: &crate::experiments::Context<'_>| {
            let (sweep, _) = ctx.bundled_sweep(SWEEP, |file, scenario| {
                if ctx.quick {
                    // 20 frames at 10 Hz, two counts.
                    scenario.duration = scenario.duration.min(2.0);
                    file.axes[0].values = vec![ron::Value::from(2_000u32), ron::Value::from(10_000u32)];
                }
            })?;
            particle_sweep(&sweep, &ctx.out, ctx.progress)
        },
    }
}
