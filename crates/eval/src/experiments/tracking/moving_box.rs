//! `moving_box` (thesis Fig. 4.7): tracked vx, vy of a 0.5 m box against its sine/cosine references.

use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;

use crate::output::{f, Claim, ExperimentReport, OutDir, Progress};
use crate::plot::{write_panels, PALETTE};
use crate::verdict::{Effect, Verdict};
use crate::EvalError;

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
    let errors = [0, 1].map(|axis| AxisErrors::of(s, axis));
    let detected = s.iter().filter(|x| x.detected).count() as f64 / s.len().max(1) as f64;
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Moving box: velocity tracking".into(),
        figures: vec![out.figure("velocity", "Fig. 4.7", &caption(&errors))],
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
            ("mean tracker cycle, ms".into(), f(mean(&run.cycle_ms), 2)),
        ],
        notes: vec![],
        claims: claim(&errors).into_iter().collect(),
        skipped: None,
    })
}

/// One axis's RMS velocity errors after the first second (the tracker starts with no
/// particles): over all samples, within ±0.5 m/s of zero true velocity (where the cells
/// tend to the static state, thesis §4.3.1), and elsewhere.
struct AxisErrors {
    all: f64,
    near: f64,
    elsewhere: f64,
}

impl AxisErrors {
    fn of(s: &[Sample], axis: usize) -> Self {
        let settled = || s.iter().filter(|x| x.time >= 1.0);
        let rms_of = |keep: &dyn Fn(f64) -> bool| {
            rms(settled()
                .filter(|x| keep(x.truth[axis]))
                .map(|x| x.estimate[axis] - x.truth[axis]))
        };
        Self {
            all: rms_of(&|_| true),
            near: rms_of(&|v| v.abs() <= 0.5),
            elsewhere: rms_of(&|v| v.abs() > 0.5),
        }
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

/// The caption, with the errors near and away from zero where the run measured both.
fn caption(e: &[AxisErrors; 2]) -> String {
    let mut text =
        "Tracked vx (top) and vy (bottom) of the 0.5 m box against the sine/cosine references."
            .to_string();
    if e.iter().all(AxisErrors::measured) {
        text += &format!(
            " After 1 s the RMS error is {:.3} m/s (vx) and {:.3} m/s (vy) within ±0.5 m/s of the zero crossings, {:.3} and {:.3} m/s elsewhere.",
            e[0].near, e[1].near, e[0].elsewhere, e[1].elsewhere
        );
    }
    text
}

/// "Worst near zero": on each axis the error elsewhere at least [`NEAR_ZERO_MARGIN`] lower
/// than near zero. A run too short to cross zero on both axes says nothing either way.
fn claim(e: &[AxisErrors; 2]) -> Option<Claim> {
    if !e.iter().all(AxisErrors::measured) {
        return None;
    }
    let effects = e
        .each_ref()
        .map(|a| Effect::lower(a.elsewhere, a.near, NEAR_ZERO_MARGIN));
    Some(Claim {
        claim: "velocity estimates are worst near zero velocity (the cells turn static)".into(),
        figure: "Fig. 4.7".into(),
        measured: format!(
            "RMS error within ±0.5 m/s of zero / elsewhere after 1 s: vx {:.3} / {:.3} m/s (elsewhere {}), vy {:.3} / {:.3} m/s ({})",
            e[0].near,
            e[0].elsewhere,
            effects[0].describe_share(),
            e[1].near,
            e[1].elsewhere,
            effects[1].describe_share()
        ),
        verdict: Verdict::all(&[effects[0].verdict(), effects[1].verdict()]),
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
