//! When does cross-punishment help, and what does it do? (thesis §3.4)
//!
//! The thesis proposes cross-punishment (Eq. 3.16) to shorten the convergence time and
//! shows one step response (Fig. 4.11). Here the step response is varied along the axes
//! on which convergence could be slow enough for it to matter — the particle count N, the
//! object's speed, its size (the 0.5 m box and a 4.5 m × 1.8 m car) — and a scene where two
//! objects pass each other closely (`scenarios/crossing.ron`). Each condition runs the
//! sweep files' Monte-Carlo seeds (100) in three variants: without cross-punishment, with it as dsgrid does it
//! by default (each cell's punished weight is redistributed in the cell, `Reshape`), and as
//! the thesis describes it (the punished weight is lost, `Lose`). The Monte-Carlo is two
//! bundled sweep files run through `dsgrid sweep`'s runner (`sweeps/cross_punishment.ron`,
//! the conditions as one linked axis, and `sweeps/cross_punishment_crossing.ron`), every
//! run's samples kept: a seed's trackers on one scene (the particle counts at 5 m/s, the
//! three variants) run on one simulation and grid, and the 0.5 m box at 5 m/s and
//! N = 30,000 that the three axes share is one condition.
//!
//! Measured per condition and variant: the convergence time of every run (the first time
//! after which that run's velocity error stays below 0.5 m/s; the run's length when it
//! never does) — median and quartiles over the runs —, the RMS-error convergence time over
//! the runs (as `step_response`), and what cross-punishment did per cycle: particles
//! punished, cells touched, share of the particle weight moved. Once per condition the
//! hashed candidate search is checked against the exhaustive O(N²) reference on a sample of
//! particles: the share of truly colliding particles it finds.

use dsgrid_fusion::hbof::{exhaustive_gamma, hashed_gammas, Hbof, HbofParams};
use dsgrid_fusion::tracker::Tracker;
use rayon::prelude::*;

use crate::cost::Meter;
use crate::drive::tracking::{
    quantile, run_convergence, step_statistics, track_on, Sample, CONVERGED_MPS,
};
use crate::output::{f, Claim, ExperimentReport, OutDir, Progress, Verdict};
use crate::plot::{write_panels, LineChart, OffScale, Series, PALETTE};
use crate::sweep::Sweep;
use crate::EvalError;

/// The three variants, in table order.
pub const VARIANTS: [&str; 3] = ["off", "reshape", "lose"];

/// The axes the figure plots, one panel each.
pub const PLOTTED: [&str; 3] = ["particles", "speed", "size"];

/// The bundled sweeps this experiment runs: the step-response conditions, the two-object
/// scene.
pub const SWEEPS: [&str; 2] = ["cross_punishment", "cross_punishment_crossing"];

/// The speed (m/s) and object length (m) that the particle axis is run at, and the two
/// other axes share.
const REFERENCE: (f64, f64) = (5.0, 0.5);

/// One condition of the sweep: a row of the tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// Which axis it belongs to: "particles", "speed", "size" or "crossing".
    pub axis: &'static str,
    /// The swept value (particles, m/s, object length in m; 0 for crossing).
    pub value: f64,
    /// Human label.
    pub label: String,
}

/// What one run of one variant gives.
#[derive(Debug, Clone, Default)]
struct VariantRun {
    /// `samples[mover][frame]`.
    samples: Vec<Vec<Sample>>,
    /// Mean per cycle: punished particles, punished cells, weight moved / total weight.
    punishment: [f64; 3],
}

/// A condition of one sweep: the sweep (index into [`SWEEPS`]), the value index of its
/// first axis (the crossing sweep has one), and what its resolved inputs are — particles,
/// speed (m/s) and object length (m) of its first mover.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    sweep: usize,
    condition: usize,
    particles: usize,
    speed: f64,
    length: f64,
}

/// Point `p` of one of the two sweeps as (condition, variant): the variant is the value
/// index of the last axis, the condition that of the first when there are two (the
/// crossing sweep has the variants alone: one condition).
fn condition_and_variant(sweep: &Sweep, p: usize) -> (usize, usize) {
    let at = sweep.point(p);
    let last = sweep.dims.len() - 1;
    let condition = if sweep.dims[0] == sweep.dims[last] {
        0
    } else {
        at[0]
    };
    (condition, at[last])
}

/// The conditions of the two sweeps, each at its first variant, seed 0.
fn points(sweeps: &[Sweep; 2]) -> Result<Vec<Point>, EvalError> {
    let mut out = Vec::new();
    for (s, sweep) in sweeps.iter().enumerate() {
        for p in 0..sweep.points() {
            let (condition, variant) = condition_and_variant(sweep, p);
            if variant != 0 {
                continue;
            }
            let r = sweep.resolve(p, 0)?;
            let mover = r.scenario.movers.first();
            let length = match mover.map(|m| &m.shape) {
                Some(dsgrid_sim::scenario::Shape::Box { half_extents, .. }) => {
                    2.0 * f64::from(half_extents[0])
                }
                _ => f64::NAN,
            };
            let speed = match mover.map(|m| &m.trajectory) {
                Some(dsgrid_sim::scenario::Trajectory::Velocity {
                    vx: dsgrid_sim::scenario::Profile::Step { after, .. },
                    ..
                }) => f64::from(*after),
                _ => f64::NAN,
            };
            out.push(Point {
                sweep: s,
                condition,
                particles: r.tracker.hbof.particles,
                speed,
                length,
            });
        }
    }
    Ok(out)
}

/// An axis of the table: its name, which points are on it, and their value on it.
type AxisRule<'a> = (
    &'static str,
    &'a dyn Fn(&Point) -> bool,
    &'a dyn Fn(&Point) -> f64,
);

/// The table's conditions from the sweeps' points: per axis one row per value (the first
/// point with it, in value order) among the points at the other axes' reference (5 m/s,
/// the 0.5 m box, and the particle count most conditions share), then the crossing scene.
fn conditions(points: &[Point]) -> Vec<(Condition, Point)> {
    let (v0, l0) = REFERENCE;
    let steps: Vec<usize> = points
        .iter()
        .filter(|p| p.sweep == 0)
        .map(|p| p.particles)
        .collect();
    let base_n = steps
        .iter()
        .copied()
        .max_by_key(|n| (steps.iter().filter(|m| *m == n).count(), *n))
        .unwrap_or(0);
    let same = |a: f64, b: f64| (a - b).abs() < 1e-9;
    let mut out: Vec<(Condition, Point)> = Vec::new();
    let axes: [AxisRule<'_>; 3] = [
        (
            "particles",
            &|p| same(p.speed, v0) && same(p.length, l0),
            &|p| p.particles as f64,
        ),
        (
            "speed",
            &|p| p.particles == base_n && same(p.length, l0),
            &|p| p.speed,
        ),
        (
            "size",
            &|p| p.particles == base_n && same(p.speed, v0),
            &|p| p.length,
        ),
    ];
    for (axis, member, value) in axes {
        let mut rows: Vec<(f64, Point)> = Vec::new();
        for p in points.iter().filter(|p| p.sweep == 0 && member(p)) {
            if !rows.iter().any(|(v, _)| same(*v, value(p))) {
                rows.push((value(p), *p));
            }
        }
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (v, p) in rows {
            let label = match axis {
                "particles" => format!("N = {}", p.particles),
                "speed" => format!("{v} m/s"),
                _ => format!("{v} m object"),
            };
            out.push((
                Condition {
                    axis,
                    value: v,
                    label,
                },
                p,
            ));
        }
    }
    for p in points.iter().filter(|p| p.sweep == 1) {
        out.push((
            Condition {
                axis: "crossing",
                value: 0.0,
                label: "two objects passing".into(),
            },
            *p,
        ));
    }
    out
}

/// Every run of one sweep, per condition and variant, in seed order, from its tables.
fn runs_of(sweep: &Sweep, dir: &std::path::Path) -> Result<Vec<[Vec<VariantRun>; 3]>, EvalError> {
    let table = crate::sweep::table::read(&dir.join("results.csv"))?;
    let mut series =
        crate::sweep::table::read_series(&dir.join(crate::sweep::table::SERIES), sweep.items())?;
    let cols = [
        table.require("item")?,
        table.require("point")?,
        table.require("punished_particles")?,
        table.require("punished_cells")?,
        table.require("punished_weight_share")?,
    ];
    let conditions = sweep.length_of(0).max(1);
    let mut out: Vec<[Vec<VariantRun>; 3]> = (0..conditions).map(|_| Default::default()).collect();
    for k in 0..table.rows.len() {
        let (c, v) = condition_and_variant(sweep, table.value(k, cols[1]) as usize);
        if v >= 3 {
            continue;
        }
        out[c][v].push(VariantRun {
            samples: series
                .get_mut(table.value(k, cols[0]) as usize)
                .map(std::mem::take)
                .unwrap_or_default(),
            punishment: [
                table.value(k, cols[2]),
                table.value(k, cols[3]),
                table.value(k, cols[4]),
            ],
        });
    }
    Ok(out)
}

/// The hash's recall (found, colliding) on the `reshape` tracker of `point`'s condition,
/// seed 0, 1 s after the step (frame 20): its tracker alone on the condition's scene, bit
/// for bit the sweep's run of it.
fn recall_of(sweep: &Sweep, point: &Point, meter: &Meter) -> Result<(usize, usize), EvalError> {
    let p = (0..sweep.points())
        .find(|&p| condition_and_variant(sweep, p) == (point.condition, 1))
        .unwrap_or(0);
    let r = sweep.resolve(p, 0)?;
    let sim = dsgrid_sim::Simulator::new(&r.scenario);
    let mut recall = (0, 0);
    track_on(
        &sim,
        &r.tracker.pipeline(&r.config),
        &[r.tracker.spec()],
        r.tracker.tracking_grid(),
        Some(21),
        &mut |k, _, _, mapper| {
            if k == 20 {
                if let Some(h) = mapper.trackers[0].as_any().downcast_ref::<Hbof>() {
                    recall = hash_recall(h, &r.tracker.hbof);
                }
            }
        },
        Some(meter),
    );
    Ok(recall)
}

/// Particles sampled for the recall check.
const RECALL_SAMPLE: usize = 1_000;

/// (particles the hash punishes, particles that collide) among an evenly spaced sample of
/// the tracker's particles — before this cycle's motion, as they stand after the draw.
fn hash_recall(tracker: &Hbof, params: &HbofParams) -> (usize, usize) {
    let p = tracker.particles();
    let g = tracker.geometry();
    let hashed = hashed_gammas(p, g, params);
    let step = (p.len() / RECALL_SAMPLE).max(1);
    let sample: Vec<usize> = (0..p.len()).step_by(step).collect();
    let exact: Vec<f32> = sample
        .par_iter()
        .map(|&i| exhaustive_gamma(p, i, g, params))
        .collect();
    let colliding = exact.iter().filter(|&&e| e < 1.0).count();
    let found = sample
        .iter()
        .zip(&exact)
        .filter(|(&i, &e)| e < 1.0 && hashed[i] < 1.0)
        .count();
    (found, colliding)
}

/// The quantiles kept per condition and variant, in `quartiles` order.
const QUANTILES: [f64; 3] = [0.5, 0.25, 0.75];

/// Whether the `q`-quantile of a variant's runs (by nearest rank) is a run
/// that never converged (those sort last: their time is the run's end).
pub fn quantile_never(r: &VariantResult, q: f64) -> bool {
    r.runs > 0 && ((q * (r.runs - 1) as f64).round() as usize) >= r.runs - r.never
}

/// The numbers of one condition and variant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariantResult {
    /// Median, first and third quartile of the per-run convergence times, s.
    pub quartiles: [f64; 3],
    /// Runs that never converged.
    pub never: usize,
    /// Runs of this condition and variant.
    pub runs: usize,
    /// RMS-error convergence time over the runs (None: never).
    pub rms_convergence: Option<f64>,
    /// Mean per cycle of particles punished, cells touched, weight share moved.
    pub punishment: (f64, f64, f64),
}

/// Runs the two sweeps into `out`'s `sweep/` and `sweep_crossing/` folders, the hash's
/// recall check on seed 0 of each condition, and writes the experiment's tables, figure
/// and report.
pub fn run(
    sweeps: &[Sweep; 2],
    out: &OutDir,
    progress: Progress<'_>,
    meter: &Meter,
) -> Result<ExperimentReport, EvalError> {
    let dirs = [out.path("sweep"), out.path("sweep_crossing")];
    let claim = crate::sweep::folder::Claim {
        resume: false,
        force: true,
    };
    let total = (sweeps[0].items() + sweeps[1].items()) as u64;
    let mut runs = Vec::new();
    let mut before = 0u64;
    for (sweep, dir) in sweeps.iter().zip(&dirs) {
        meter.phase("sweep", || {
            crate::sweep::run::run_metered(
                sweep,
                dir,
                claim,
                None,
                &|k, _| progress(&out.id, before + k, total),
                Some(meter),
            )
        })?;
        runs.push(runs_of(sweep, dir)?);
        before += sweep.items() as u64;
    }
    let points = points(sweeps)?;
    let conds = conditions(&points);
    let n = sweeps[0].file.seeds;
    let mut rows = Vec::new();
    for (c, p) in conds {
        let recall = meter.phase("recall", || recall_of(&sweeps[p.sweep], &p, meter))?;
        rows.push((c, &runs[p.sweep][p.condition], recall));
    }
    let (table, summary_rows, recall_rows) = tabulate(&rows, n);
    // The base files (the crossing sweep's first point is the base tracker config).
    let base = sweeps[1].resolve(0, 0)?;
    meter.phase("write", || -> Result<(), EvalError> {
        write_tables(out, &summary_rows, &recall_rows)?;
        out.write("tracker.ron", &base.tracker.to_ron())?;
        out.write("config.ron", &base.tracker.pipeline(&base.config).to_ron())?;
        out.write("crossing.ron", &base.scenario.to_ron())
    })?;
    meter.phase("draw", || write_figure(out, &table))?;
    Ok(report(out, &table, &recall_rows, n))
}

/// One variant's numbers over a condition's runs.
fn summarize_variant(mine: &[VariantRun], runs: usize) -> VariantResult {
    let times: Vec<f64> = mine.iter().map(|r| run_convergence(&r.samples)).collect();
    let end = mine
        .first()
        .and_then(|r| r.samples.first())
        .and_then(|m| m.last())
        .map_or(0.0, |s| s.time + 0.1);
    let never = times.iter().filter(|&&t| t >= end - 1e-9).count();
    // Every mover of every run counts as one sample of the RMS statistics.
    let all: Vec<Vec<Sample>> = mine
        .iter()
        .flat_map(|r| r.samples.iter().cloned())
        .collect();
    let rms_convergence =
        crate::drive::tracking::rms_convergence(&step_statistics(&all), CONVERGED_MPS);
    let k = mine.len().max(1) as f64;
    let mean = |i: usize| mine.iter().map(|r| r.punishment[i]).sum::<f64>() / k;
    VariantResult {
        quartiles: QUANTILES.map(|q| quantile(&times, q)),
        never,
        runs,
        rms_convergence,
        punishment: (mean(0), mean(1), mean(2)),
    }
}

/// Per condition and variant: the table the figure and claims read, the rows of
/// `conditions.csv`, and the rows of `hash_recall.csv`.
#[allow(clippy::type_complexity)]
fn tabulate(
    rows: &[(Condition, &[Vec<VariantRun>; 3], (usize, usize))],
    runs: usize,
) -> (
    Vec<(Condition, Vec<VariantResult>)>,
    Vec<Vec<String>>,
    Vec<Vec<String>>,
) {
    let mut table = Vec::new();
    let mut summary_rows = Vec::new();
    let mut recall_rows = Vec::new();
    for (c, mine, (found, colliding)) in rows {
        let mut per_variant = Vec::new();
        for (v, variant) in VARIANTS.iter().enumerate() {
            let res = summarize_variant(&mine[v], runs);
            summary_rows.push(vec![
                c.axis.to_string(),
                f(c.value, 2),
                c.label.clone(),
                variant.to_string(),
                runs.to_string(),
                f(res.quartiles[0], 2),
                f(res.quartiles[1], 2),
                f(res.quartiles[2], 2),
                res.never.to_string(),
                res.rms_convergence.map_or("never".into(), |t| f(t, 2)),
                f(res.punishment.0, 1),
                f(res.punishment.1, 1),
                f(res.punishment.2, 5),
            ]);
            per_variant.push(res);
        }
        recall_rows.push(vec![
            c.axis.to_string(),
            f(c.value, 2),
            c.label.clone(),
            colliding.to_string(),
            found.to_string(),
            f(*found as f64 / (*colliding).max(1) as f64, 4),
        ]);
        table.push((c.clone(), per_variant));
    }
    (table, summary_rows, recall_rows)
}

/// `conditions.csv` and `hash_recall.csv`.
fn write_tables(
    out: &OutDir,
    summary_rows: &[Vec<String>],
    recall_rows: &[Vec<String>],
) -> Result<(), EvalError> {
    out.csv(
        "conditions.csv",
        &[
            "axis",
            "value",
            "condition",
            "variant",
            "runs",
            "median_convergence_s",
            "q25_convergence_s",
            "q75_convergence_s",
            "runs_never_converged",
            "rms_convergence_s",
            "mean_punished_particles",
            "mean_punished_cells",
            "mean_weight_share_moved",
        ],
        summary_rows,
    )?;
    out.csv(
        "hash_recall.csv",
        &[
            "axis",
            "value",
            "condition",
            "colliding_particles_in_sample",
            "found_by_hash",
            "recall",
        ],
        recall_rows,
    )
}

/// The conditions figure: convergence time against each swept axis.
fn write_figure(out: &OutDir, table: &[(Condition, Vec<VariantResult>)]) -> Result<(), EvalError> {
    // One figure: median convergence time (quartiles as thin lines) per swept axis.
    let mut charts = Vec::new();
    for (&axis, (x_label, log_x)) in PLOTTED.iter().zip([
        ("particles N", true),
        ("speed (m/s)", false),
        ("object length (m)", false),
    ]) {
        let rows: Vec<&(Condition, Vec<VariantResult>)> =
            table.iter().filter(|(c, _)| c.axis == axis).collect();
        let mut series = Vec::new();
        let mut off_scale = Vec::new();
        for (v, name) in VARIANTS.iter().enumerate() {
            // Only quantiles of runs that converged are times; the others are off scale.
            let pts = |q: usize| -> Vec<(f64, f64)> {
                rows.iter()
                    .filter(|(_, r)| !quantile_never(&r[v], QUANTILES[q]))
                    .map(|(c, r)| (c.value, r[v].quartiles[q]))
                    .collect()
            };
            series.push(Series {
                label: format!("{name}: median"),
                points: pts(0),
                color: PALETTE[v],
            });
            series.push(Series {
                label: format!("{name}: quartiles"),
                points: pts(1),
                color: crate::drive::tracking::lighten(PALETTE[v]),
            });
            series.push(Series {
                label: String::new(),
                points: pts(2),
                color: crate::drive::tracking::lighten(PALETTE[v]),
            });
            for (c, r) in rows.iter().filter(|(_, r)| quantile_never(&r[v], 0.5)) {
                off_scale.push(OffScale {
                    x: c.value,
                    label: format!(
                        "{name}, {}: never converged in {} of {} runs",
                        c.label, r[v].never, r[v].runs
                    ),
                    color: PALETTE[v],
                });
            }
        }
        charts.push(LineChart {
            title: format!("convergence time to {CONVERGED_MPS} m/s against {axis}"),
            x_label: x_label.into(),
            y_label: "s".into(),
            series,
            log_x,
            markers: true,
            off_scale,
            ..Default::default()
        });
    }
    write_panels(&out.stem("conditions"), &charts, 3, (520, 400))
}

/// The report entry: the caption's findings, headline, notes and claims.
fn report(
    out: &OutDir,
    table: &[(Condition, Vec<VariantResult>)],
    recall_rows: &[Vec<String>],
    runs: usize,
) -> ExperimentReport {
    // The figure plots the swept axes; the two-object scene is a single point, in the notes.
    let (plotted, single): (Vec<_>, Vec<_>) = findings(table)
        .into_iter()
        .zip(table)
        .partition(|(_, (c, _))| PLOTTED.contains(&c.axis));
    let sentences: Vec<String> = plotted.into_iter().map(|(s, _)| s).collect();
    let single: Vec<String> = single.into_iter().map(|(s, _)| s).collect();
    let recall_text = recall_rows
        .iter()
        .map(|r| format!("{}: {} of {}", r[2], r[4], r[3]))
        .collect::<Vec<_>>()
        .join(", ");
    let mut headline = Vec::new();
    for (c, r) in table {
        headline.push((
            format!("{}: median convergence off / reshape / lose", c.label),
            format!(
                "{} / {} / {}",
                median_text(&r[0]),
                median_text(&r[1]),
                median_text(&r[2])
            ),
        ));
    }
    ExperimentReport {
        id: out.id.clone(),
        title: "Cross-punishment: conditions, variants, what it does".into(),
        figures: vec![out.figure(
            "conditions",
            "Fig. 4.11 (extended)",
            &format!("Per-run convergence time to {CONVERGED_MPS} m/s ({runs} runs per point): median (dark) and quartiles (light) of the runs that converged, without cross-punishment, with it reshaping each cell (dsgrid) and with the punished weight lost (thesis); markers are the measured conditions (no line through fewer than three); a condition whose median run never converges is a triangle at the top edge, its count in the legend. {}", sentences.join(" ")),
        )],
        headline,
        notes: vec![
            format!("The hashed candidate search against the exhaustive reference, on {RECALL_SAMPLE} sampled particles 1 s after the step in run 0 (colliding particles found by the hash): {recall_text}."),
            colliding_sentence(recall_rows),
            format!("Not in the figure: {}", single.join(" ")),
            "The thesis multiplies the weights of colliding particles by γ (Eq. 3.16) and normalises each cell afterwards (Eq. 3.12): the punished weight is lost to the cell's static part. That is the `lose` variant; dsgrid's default `reshape` keeps each cell's dynamic mass. Per cycle: conditions.csv (particles punished, cells, share of the weight moved).".into(),
        ],
        claims: claims(table),
    }
}

/// How selective the collision criterion is, from the recall rows (sample size, colliding).
fn colliding_sentence(rows: &[Vec<String>]) -> String {
    let shares: Vec<f64> = rows
        .iter()
        .filter_map(|r| r[3].parse::<f64>().ok())
        .map(|c| c / RECALL_SAMPLE as f64)
        .collect();
    if shares.is_empty() {
        return String::new();
    }
    let lo = shares.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = shares.iter().copied().fold(0.0, f64::max);
    let reading = if lo >= 0.9 {
        "nearly every particle crosses some other (the unknown-velocity particles of a new object spread uniformly over ±v_max), so Eq. 3.16 does not single out the wrong velocities: it lowers almost all of them alike"
    } else {
        "the criterion separates colliding from non-colliding particles"
    };
    format!(
        "By the exhaustive test, {:.0}–{:.0} % of the sampled particles are on a collision course with at least one other particle within T_max: {reading}.",
        100.0 * lo,
        100.0 * hi
    )
}

/// The median convergence time in words: "never in k of n runs" when more than half of the
/// runs never converge (the median is then the run's end, not a time).
pub fn median_text(v: &VariantResult) -> String {
    if 2 * v.never > v.runs {
        format!("never in {} of {} runs", v.never, v.runs)
    } else {
        format!("{:.2} s", v.quartiles[0])
    }
}

/// One sentence per condition, from its numbers.
pub fn findings(table: &[(Condition, Vec<VariantResult>)]) -> Vec<String> {
    table
        .iter()
        .map(|(c, r)| {
            let (off, on, lose) = (r[0].quartiles[0], r[1].quartiles[0], r[2].quartiles[0]);
            let verdict = |x: f64| {
                if x < off - 0.05 {
                    "faster"
                } else if x > off + 0.05 {
                    "slower"
                } else {
                    "no different"
                }
            };
            let time = median_text;
            format!(
                "{}: {} without, {} reshaping ({}), {} losing weight ({}).",
                c.label,
                time(&r[0]),
                time(&r[1]),
                verdict(on),
                time(&r[2]),
                verdict(lose)
            )
        })
        .collect()
}

/// The thesis's claim (Fig. 4.11: cross-punishment improves the convergence time), checked
/// in every condition: holds if the median is shorter by at least one frame (0.1 s; medians
/// are whole frames or halves, so the comparison allows for rounding)
/// everywhere with either variant, partly if somewhere, otherwise not.
pub fn claims(table: &[(Condition, Vec<VariantResult>)]) -> Vec<Claim> {
    let better = |r: &[VariantResult]| {
        let off = r[0].quartiles[0];
        let frame = 0.1 - 1e-9;
        r[1].quartiles[0] <= off - frame || r[2].quartiles[0] <= off - frame
    };
    let n = table.iter().filter(|(_, r)| better(r)).count();
    let verdict = if n == table.len() && n > 0 {
        Verdict::Holds
    } else if n > 0 {
        Verdict::Partly
    } else {
        Verdict::DoesNotHold
    };
    let which = table
        .iter()
        .filter(|(_, r)| better(r))
        .map(|(c, _)| c.label.clone())
        .collect::<Vec<_>>();
    vec![Claim {
        claim: "cross-punishment improves the convergence time".into(),
        figure: "Fig. 4.11".into(),
        measured: format!(
            "median convergence shorter by at least one frame in {n} of {} conditions{}",
            table.len(),
            if which.is_empty() {
                String::new()
            } else {
                format!(" ({})", which.join(", "))
            }
        ),
        verdict,
    }]
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "cross_punishment",
        title: "Cross-punishment: conditions, variants, what it does",
        thesis: "Fig. 4.11, §3.4",
        runs: "the bundled sweeps sweeps/cross_punishment.ron (the step-response object over N, speed and size) and sweeps/cross_punishment_crossing.ron (scenario crossing), 100 runs per condition (2 runs at a tenth of the particles when quick)",
        order: 120,
        run: |ctx: &crate::experiments::Context<'_>| {
            // Quick: 2 seeds, a tenth of every particle count the conditions set (the
            // crossing scene runs at the quick tracker config's).
            let load = |name: &str| {
                ctx.bundled_sweep(name, |file, _| {
                    if ctx.quick {
                        file.seeds = 2;
                        let first = &mut file.axes[0];
                        if first.path == "hbof.particles" {
                            for v in first.values.iter_mut() {
                                if let Ok(n) = v.clone().into_rust::<u64>() {
                                    *v = ron::Value::from(n / 10);
                                }
                            }
                        }
                    }
                })
                .map(|(sweep, _)| sweep)
            };
            let sweeps = [load(SWEEPS[0])?, load(SWEEPS[1])?];
            run(&sweeps, &ctx.out, ctx.progress, &ctx.meter)
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(runs: usize, never: usize) -> VariantResult {
        VariantResult {
            quartiles: [0.0; 3],
            never,
            runs,
            rms_convergence: None,
            punishment: (0.0, 0.0, 0.0),
        }
    }

    /// The bundled sweep's conditions are the documented ones: each point's scene is the
    /// step scene of its speed and size (1 s at rest, min(40 m / v, 3.5 s) of motion) on
    /// the bundled step_response scene, its grid the path's, its variants off, reshape and
    /// lose; the table takes the 0.5 m box at 5 m/s and N = 30,000 once for all three axes.
    #[test]
    fn the_bundled_conditions_are_the_step_scenes_and_share_the_reference() {
        use crate::drive::tracking::{path_grid, step_scene};
        use dsgrid_fusion::hbof::PunishMode;
        let tc = crate::drive::tracking::TrackingConfig::bundled("step_response").unwrap();
        let config = dsgrid_fusion::PipelineConfig::default();
        let load = |name: &str, scenario: &str| {
            let file =
                crate::sweep::SweepFile::parse(crate::sweep::bundled(name).unwrap(), name).unwrap();
            let scenario = crate::scenarios::bundled(scenario).unwrap().unwrap();
            Sweep::on(file, name.into(), &scenario, &config, &tc).unwrap()
        };
        let sweeps = [
            load(SWEEPS[0], "step_response"),
            load(SWEEPS[1], "crossing"),
        ];
        let motion = |v: f64| (40.0 / v).min(3.5);
        for p in 0..sweeps[0].points() {
            let r = sweeps[0].resolve(p, 0).unwrap();
            let m = &r.scenario.movers[0];
            let dsgrid_sim::scenario::Shape::Box {
                half_extents: h, ..
            } = m.shape
            else {
                panic!("a box")
            };
            let dsgrid_sim::scenario::Trajectory::Velocity {
                start,
                vx: dsgrid_sim::scenario::Profile::Step { after, .. },
                ..
            } = &m.trajectory
            else {
                panic!("a step")
            };
            let (v, y) = (f64::from(*after), f64::from(start.y));
            let want = step_scene(v, h.map(f64::from), y, motion(v)).unwrap();
            assert_eq!(r.scenario.duration, want.duration, "point {p}");
            assert_eq!(r.scenario.movers, want.movers, "point {p}");
            assert_eq!(r.scenario.sensors, want.sensors, "point {p}");
            assert_eq!(
                r.tracker.geometry(),
                path_grid(v, motion(v), y, 0.1),
                "point {p}"
            );
            let variant = (r.tracker.hbof.cross_punishment, r.tracker.hbof.punish_mode);
            let want = [
                (false, PunishMode::Reshape),
                (true, PunishMode::Reshape),
                (true, PunishMode::Lose),
            ][p % 3];
            assert_eq!(variant, want, "point {p}");
        }
        let conds = conditions(&points(&sweeps).unwrap());
        let rows: Vec<(&str, String, usize)> = conds
            .iter()
            .map(|(c, p)| (c.axis, c.label.clone(), p.sweep * 100 + p.condition))
            .collect();
        let want = [
            ("particles", "N = 5000", 0),
            ("particles", "N = 15000", 1),
            ("particles", "N = 30000", 2),
            ("particles", "N = 100000", 3),
            ("speed", "1 m/s", 4),
            ("speed", "5 m/s", 2),
            ("speed", "10 m/s", 5),
            ("speed", "15 m/s", 6),
            ("size", "0.5 m object", 2),
            ("size", "4.5 m object", 7),
            ("crossing", "two objects passing", 100),
        ]
        .map(|(a, l, k)| (a, l.to_string(), k));
        assert_eq!(rows, want);
    }

    /// A quantile is off scale exactly when its nearest-rank run is one that never
    /// converged (they sort last).
    #[test]
    fn quantiles_of_runs_that_never_converged_are_off_scale() {
        assert!(quantile_never(&result(100, 99), 0.5));
        assert!(!quantile_never(&result(100, 0), 0.75));
        // 25 never: the 75 % quantile (index 74) is the last run that converged.
        assert!(!quantile_never(&result(100, 25), 0.75));
        assert!(quantile_never(&result(100, 26), 0.75));
        // The median's nearest rank is round(49.5) = 50: 49 never leave it a time.
        assert!(!quantile_never(&result(100, 49), 0.5));
        assert!(quantile_never(&result(100, 50), 0.5));
        assert!(!quantile_never(&result(0, 0), 0.5));
    }
}
