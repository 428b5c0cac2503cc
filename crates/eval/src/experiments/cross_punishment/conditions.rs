//! The experiment's conditions and variants, their runs read from the sweeps, and what
//! each condition and variant gives.

use dsgrid_fusion::hbof::{exhaustive_gamma, hashed_gammas, Hbof, HbofParams};
use dsgrid_fusion::tracker::Tracker;
use rayon::prelude::*;

use crate::cost::Meter;
use crate::drive::tracking::{
    quantile, run_convergence, step_statistics, track_on, Sample, CONVERGED_MPS,
};
use crate::output::f;
use crate::sweep::Sweep;
use crate::verdict::Effect;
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
pub(super) const REFERENCE: (f64, f64) = (5.0, 0.5);

/// One condition of the sweep: a row of the tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// Which axis it belongs to: "particles", "speed", "size" or "crossing".
    pub axis: &'static str,
    /// The swept value (particles, m/s, object length in m; 0 for crossing).
    pub value: f64,
    /// Human label.
    pub label: String,
    /// The runs it reads: (sweep, condition of that sweep). Conditions of several axes
    /// that share it (the 0.5 m box at 5 m/s and the reference N) are one condition.
    pub runs_of: (usize, usize),
}

/// What one run of one variant gives.
#[derive(Debug, Clone, Default)]
pub(super) struct VariantRun {
    /// `samples[mover][frame]`.
    pub(super) samples: Vec<Vec<Sample>>,
    /// Mean per cycle: punished particles, punished cells, weight moved / total weight.
    pub(super) punishment: [f64; 3],
}

/// A condition of one sweep: the sweep (index into [`SWEEPS`]), the value index of its
/// first axis (the crossing sweep has one), and what its resolved inputs are — particles,
/// speed (m/s) and object length (m) of its first mover.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Point {
    pub(super) sweep: usize,
    pub(super) condition: usize,
    pub(super) particles: usize,
    pub(super) speed: f64,
    pub(super) length: f64,
}

/// Point `p` of one of the two sweeps as (condition, variant): the variant is the value
/// index of the last axis, the condition that of the first when there are two (the
/// crossing sweep has the variants alone: one condition).
pub(super) fn condition_and_variant(sweep: &Sweep, p: usize) -> (usize, usize) {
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
pub(super) fn points(sweeps: &[Sweep; 2]) -> Result<Vec<Point>, EvalError> {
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
pub(super) type AxisRule<'a> = (
    &'static str,
    &'a dyn Fn(&Point) -> bool,
    &'a dyn Fn(&Point) -> f64,
);

/// The table's conditions from the sweeps' points: per axis one row per value (the first
/// point with it, in value order) among the points at the other axes' reference (5 m/s,
/// the 0.5 m box, and the particle count most conditions share), then the crossing scene.
pub(super) fn conditions(points: &[Point]) -> Vec<(Condition, Point)> {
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
                    runs_of: (p.sweep, p.condition),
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
                runs_of: (p.sweep, p.condition),
            },
            *p,
        ));
    }
    out
}

/// Every run of one sweep, per condition and variant, in seed order, from its tables.
pub(super) fn runs_of(
    sweep: &Sweep,
    dir: &std::path::Path,
) -> Result<Vec<[Vec<VariantRun>; 3]>, EvalError> {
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
pub(super) fn recall_of(
    sweep: &Sweep,
    point: &Point,
    meter: &Meter,
) -> Result<(usize, usize), EvalError> {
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
pub(super) const RECALL_SAMPLE: usize = 1_000;

/// (particles the hash punishes, particles that collide) among an evenly spaced sample of
/// the tracker's particles — before this cycle's motion, as they stand after the draw.
pub(super) fn hash_recall(tracker: &Hbof, params: &HbofParams) -> (usize, usize) {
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
pub(super) const QUANTILES: [f64; 3] = [0.5, 0.25, 0.75];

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
    /// The convergence time it saves against the variant without cross-punishment, paired
    /// per run (one simulation for the three): the mean of `off − this` over the runs, a run
    /// that never converges counted at its end + one frame, with its 95 % interval, against
    /// a margin of one frame ([`SAVED_MARGIN_S`]). Zero for `off` itself.
    pub saved: Effect,
}

/// The margin of the time saved: one frame, s (less is no difference on frame times).
pub const SAVED_MARGIN_S: f64 = 0.1 - 1e-9;

/// Per-run convergence times of one variant, s (the run's end + one frame where never).
pub(super) fn run_times(mine: &[VariantRun]) -> Vec<f64> {
    mine.iter().map(|r| run_convergence(&r.samples)).collect()
}

/// One variant's numbers over a condition's runs, `times` their convergence times
/// ([`run_times`]); `off`: the per-run times without cross-punishment, paired with these.
pub(super) fn summarize_variant(
    mine: &[VariantRun],
    (times, off): (&[f64], &[f64]),
    runs: usize,
) -> VariantResult {
    let saved: Vec<f64> = off.iter().zip(times).map(|(a, b)| a - b).collect();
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
        quartiles: QUANTILES.map(|q| quantile(times, q)),
        never,
        runs,
        rms_convergence,
        punishment: (mean(0), mean(1), mean(2)),
        saved: Effect::over_seeds(&saved, SAVED_MARGIN_S),
    }
}

/// Per condition and variant: the table the figure and claims read, the rows of
/// `conditions.csv`, and the rows of `hash_recall.csv`.
#[allow(clippy::type_complexity)]
pub(super) fn tabulate(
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
        let times = mine.each_ref().map(|m| run_times(m));
        for (v, variant) in VARIANTS.iter().enumerate() {
            let res = summarize_variant(&mine[v], (&times[v], &times[0]), runs);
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
                f(res.saved.value, 3),
                f(res.saved.half_width, 3),
                res.saved.verdict().as_str().into(),
                format!("{}:{}", SWEEPS[c.runs_of.0], c.runs_of.1),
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
