//! When does cross-punishment help, and what does it do? (thesis §3.4)
//!
//! The thesis proposes cross-punishment (Eq. 3.16) to shorten the convergence time and
//! shows one step response (Fig. 4.11). Here the step response is varied along the axes
//! on which convergence could be slow enough for it to matter — the particle count N, the
//! object's speed, its size (the 0.5 m box and a 4.5 m × 1.8 m car) — and a scene where two
//! objects pass each other closely (`scenarios/crossing.ron`). Each condition runs `runs`
//! Monte-Carlo seeds in three variants: without cross-punishment, with it as dsgrid does it
//! by default (each cell's punished weight is redistributed in the cell, `Reshape`), and as
//! the thesis describes it (the punished weight is lost, `Lose`). One simulation per seed
//! feeds all three trackers, through one grid (it does not depend on the trackers);
//! the conditions on one scene (the particle counts, and the 0.5 m box at 5 m/s that the
//! three axes share) run on one simulation and grid per seed, each distinct tracker once.
//!
//! Measured per condition and variant: the convergence time of every run (the first time
//! after which that run's velocity error stays below 0.5 m/s; the run's length when it
//! never does) — median and quartiles over the runs —, the RMS-error convergence time over
//! the runs (as `step_response`), and what cross-punishment did per cycle: particles
//! punished, cells touched, share of the particle weight moved. Once per condition the
//! hashed candidate search is checked against the exhaustive O(N²) reference on a sample of
//! particles: the share of truly colliding particles it finds.

use dsgrid_fusion::hbof::{exhaustive_gamma, hashed_gammas, Hbof, HbofParams, PunishMode};
use dsgrid_fusion::tracker::{Tracker, TrackerSpec};
use dsgrid_fusion::{GridGeometry, PipelineConfig};
use dsgrid_sim::Scenario;
use rayon::prelude::*;

use super::tracking::{convergence_time, step_statistics, track_on, Sample, TrackingConfig};
use crate::cost::Meter;
use crate::output::{f, Claim, ExperimentReport, OutDir, Progress, Verdict};
use crate::plot::{write_panels, LineChart, OffScale, Series, PALETTE};
use crate::EvalError;

/// The three variants, in table order.
pub const VARIANTS: [&str; 3] = ["off", "reshape", "lose"];

/// The axes the figure plots, one panel each.
pub const PLOTTED: [&str; 3] = ["particles", "speed", "size"];

/// Convergence limit, m/s.
pub const LIMIT: f64 = 0.5;

/// Particle counts swept (speed 5 m/s, 0.5 m box).
pub const PARTICLES: [usize; 4] = [5_000, 15_000, 30_000, 100_000];
/// Speeds swept, m/s (N = 30,000, 0.5 m box).
pub const SPEEDS: [f64; 4] = [1.0, 5.0, 10.0, 15.0];

/// One condition of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// Which axis it belongs to: "particles", "speed", "size" or "crossing".
    pub axis: &'static str,
    /// The swept value (particles, m/s, object length in m; 0 for crossing).
    pub value: f64,
    /// Human label.
    pub label: String,
    /// The scene.
    pub scenario: Scenario,
    /// Tracker particles.
    pub particles: usize,
    /// The tracking grid.
    pub geometry: GridGeometry,
}

/// A step-response scene: an object of half extents `half` (m) at rest at (4, y), moving
/// in +x at `speed` from t = 0 for `motion` seconds.
pub(crate) fn step_scene(
    speed: f64,
    half: [f64; 3],
    y: f64,
    motion: f64,
) -> Result<Scenario, EvalError> {
    let text = format!(
        r#"Scenario(
    name: "cross_punishment_step",
    duration: {duration},
    start_time: -1.0,
    seed: 5,
    movers: [(
        name: "object",
        shape: Box(center: (0, 0, {hz}), half_extents: ({hx}, {hy}, {hz})),
        trajectory: Velocity(start: (x: 4.0, y: {y}), vx: Step(t0: 0.0, after: {speed}), vy: Constant(0.0)),
    )],
    ego: (trajectory: Stationary((x: 0, y: 0))),
    sensors: [
        (name: "front_left", position: (1.2, 0.7, 1.9), pitch: 4.0, yaw: 20.0),
        (name: "front_right", position: (1.2, -0.7, 1.9), pitch: 4.0, yaw: -20.0),
    ],
)"#,
        duration = 1.0 + motion,
        hx = half[0],
        hy = half[1],
        hz = half[2],
    );
    Ok(Scenario::from_bytes(
        text.as_bytes(),
        "cross_punishment step scene",
    )?)
}

/// The grid over a step scene's path.
pub(crate) fn path_grid(speed: f64, motion: f64, y: f64, resolution: f64) -> GridGeometry {
    let x1 = 4.0 + speed * motion + 4.0;
    GridGeometry::centered((1.0 + x1) / 2.0, y, x1 - 1.0, 10.0, resolution)
}

/// Every condition of the sweep; `crossing` is the bundled two-object scene; particle
/// counts above `max_particles` are capped (smoke tests).
pub fn conditions(
    tc: &TrackingConfig,
    crossing: &Scenario,
    resolution: f64,
    max_particles: usize,
) -> Result<Vec<Condition>, EvalError> {
    let base_n = 30_000usize.min(max_particles);
    let motion = |v: f64| (40.0 / v).min(3.5);
    let box_half = [0.25, 0.25, 0.5];
    let mut out = Vec::new();
    for n in PARTICLES {
        let n = n.min(max_particles);
        out.push(Condition {
            axis: "particles",
            value: n as f64,
            label: format!("N = {n}"),
            scenario: step_scene(5.0, box_half, 2.0, motion(5.0))?,
            particles: n,
            geometry: path_grid(5.0, motion(5.0), 2.0, resolution),
        });
    }
    for v in SPEEDS {
        out.push(Condition {
            axis: "speed",
            value: v,
            label: format!("{v} m/s"),
            scenario: step_scene(v, box_half, 2.0, motion(v))?,
            particles: base_n,
            geometry: path_grid(v, motion(v), 2.0, resolution),
        });
    }
    for (length, half, y) in [(0.5, box_half, 2.0), (4.5, [2.25, 0.9, 0.75], 3.0)] {
        out.push(Condition {
            axis: "size",
            value: length,
            label: format!("{length} m object"),
            scenario: step_scene(5.0, half, y, motion(5.0))?,
            particles: base_n,
            geometry: path_grid(5.0, motion(5.0), y, resolution),
        });
    }
    out.push(Condition {
        axis: "crossing",
        value: 0.0,
        label: "two objects passing".into(),
        scenario: crossing.clone(),
        particles: base_n,
        geometry: tc.geometry(),
    });
    Ok(out)
}

/// What one run of one variant gives.
#[derive(Debug, Clone, Default)]
struct VariantRun {
    /// `samples[mover][frame]`.
    samples: Vec<Vec<Sample>>,
    /// Per frame: (punished particles, punished cells, weight moved / total weight).
    punishment: Vec<(f64, f64, f64)>,
}

/// One seed's result: the three variants and the hash recall (found, colliding) if asked.
type SeedResult = ([VariantRun; 3], Option<(usize, usize)>);

/// Conditions that differ at most in their particle count: one scene and one grid. The
/// particle, speed and size axes all pass through the 0.5 m box at 5 m/s: its scene runs
/// once per seed for every count, and the conditions that are the same (N = 30,000 at
/// 5 m/s) share one result.
struct Group {
    /// The scene and grid (those of the group's first condition).
    condition: usize,
    /// The particle counts run, each once.
    counts: Vec<usize>,
    /// Per condition of the group: (condition, index of its count in `counts`).
    members: Vec<(usize, usize)>,
}

/// The conditions grouped by scene and grid, in order of first appearance.
fn groups(conds: &[Condition]) -> Vec<Group> {
    let mut out: Vec<Group> = Vec::new();
    for (i, c) in conds.iter().enumerate() {
        let same = |g: &Group| {
            let first = &conds[g.condition];
            first.scenario == c.scenario && first.geometry == c.geometry
        };
        let g = match out.iter().position(same) {
            Some(g) => &mut out[g],
            None => {
                out.push(Group {
                    condition: i,
                    counts: Vec::new(),
                    members: Vec::new(),
                });
                out.last_mut().expect("pushed")
            }
        };
        let k = match g.counts.iter().position(|&n| n == c.particles) {
            Some(k) => k,
            None => {
                g.counts.push(c.particles);
                g.counts.len() - 1
            }
        };
        g.members.push((i, k));
    }
    out
}

/// One seed of a group of conditions, every particle count and variant on one simulation
/// and one grid (it does not depend on the trackers: each tracker is bit for bit what it
/// would be alone); per count its result. `recall_at` asks for the hash's recall on each
/// count's `on` tracker's particles at that frame.
fn run_seed(
    conds: &[Condition],
    (group, base): (&Group, &dsgrid_sim::Simulator),
    pipeline: &PipelineConfig,
    hbof: &HbofParams,
    seed: u64,
    recall_at: Option<usize>,
    meter: &Meter,
) -> Vec<SeedResult> {
    let c = &conds[group.condition];
    let sim = meter.task("simulate", || {
        base.reseeded(c.scenario.seed.wrapping_add(seed))
    });
    let params = |n: usize, cp: bool, mode: PunishMode| HbofParams {
        particles: n,
        cross_punishment: cp,
        punish_mode: mode,
        seed: hbof.seed.wrapping_add(seed),
        ..*hbof
    };
    // Per count the three variants: off, reshape, lose.
    let trackers: Vec<HbofParams> = group
        .counts
        .iter()
        .flat_map(|&n| {
            [
                params(n, false, PunishMode::Reshape),
                params(n, true, PunishMode::Reshape),
                params(n, true, PunishMode::Lose),
            ]
        })
        .collect();
    let specs: Vec<TrackerSpec> = trackers.iter().map(|&p| TrackerSpec::Hbof(p)).collect();
    // Per tracker and frame: (punished particles, punished cells, weight moved / total).
    let mut punishment = vec![Vec::new(); trackers.len()];
    let mut recall = vec![None; group.counts.len()];
    // The trackers track_on makes from HBOF parameters are HBOFs: their cross-punishment
    // statistics and particles are there to read.
    fn as_hbof(t: &dyn Tracker) -> &Hbof {
        t.as_hbof().expect("track_on runs HBOFs")
    }
    let runs = track_on(
        &sim,
        pipeline,
        &specs,
        c.geometry,
        None,
        &mut |k, _, _, mapper| {
            for (p, tracker) in punishment.iter_mut().zip(&mapper.trackers) {
                let st = as_hbof(tracker.as_ref()).stats();
                p.push((
                    st.punished as f64,
                    st.punished_cells as f64,
                    if st.particle_weight > 0.0 {
                        st.punished_weight / st.particle_weight
                    } else {
                        0.0
                    },
                ));
            }
            if recall_at == Some(k) {
                for (i, r) in recall.iter_mut().enumerate() {
                    let t = 3 * i + 1;
                    *r = Some(hash_recall(
                        as_hbof(mapper.trackers[t].as_ref()),
                        &trackers[t],
                    ));
                }
            }
        },
        Some(meter),
    );
    let mut variants = runs
        .into_iter()
        .zip(punishment)
        .map(|(run, punishment)| VariantRun {
            samples: run.samples,
            punishment,
        });
    recall
        .into_iter()
        .map(|r| {
            let mut next = || variants.next().unwrap_or_default();
            ([next(), next(), next()], r)
        })
        .collect()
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

/// Convergence time of one run's samples (all movers): the first time t ≥ 0 after which
/// every mover's error stays below [`LIMIT`]; the run's last time + one frame when never.
pub(crate) fn run_convergence(samples: &[Vec<Sample>]) -> f64 {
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
            (s.estimate[0] - s.truth[0]).hypot(s.estimate[1] - s.truth[1]) < LIMIT
        });
        if ok {
            since.get_or_insert(t);
        } else {
            since = None;
        }
    }
    since.unwrap_or(last + 0.1)
}

/// The `q`-quantile of `v` (sorted copy, nearest rank).
pub(crate) fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    s[((q * (s.len() - 1) as f64).round() as usize).min(s.len() - 1)]
}

/// The quantiles kept per condition and variant, in `quartiles` order.
const QUANTILES: [f64; 3] = [0.5, 0.25, 0.75];

/// Whether the `q`-quantile of a variant's runs (nearest rank, as [`quantile`]) is a run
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

/// Runs the sweep (`runs` seeds per condition, particle counts capped at `max_particles`)
/// and writes its folder.
pub fn run(
    crossing: &Scenario,
    base: &PipelineConfig,
    tc: &TrackingConfig,
    (runs, max_particles): (usize, usize),
    out: &OutDir,
    progress: Progress<'_>,
    meter: &Meter,
) -> Result<ExperimentReport, EvalError> {
    let pipeline = tc.pipeline(base);
    let conds = conditions(tc, crossing, tc.grid.resolution, max_particles)?;
    let results = run_seeds(&conds, &pipeline, tc, runs, progress, meter);
    let (table, summary_rows, recall_rows) = tabulate(&conds, &results, runs);
    meter.phase("write", || -> Result<(), EvalError> {
        write_tables(out, &summary_rows, &recall_rows)?;
        out.write("tracker.ron", &tc.to_ron())?;
        out.write("config.ron", &pipeline.to_ron())?;
        out.write("crossing.ron", &crossing.to_ron())
    })?;
    meter.phase("draw", || write_figure(out, &table))?;
    Ok(report(out, &table, &recall_rows, runs))
}

/// Every condition's `runs` seeds (in parallel), grouped by condition; run 0 of each also
/// checks the hash's recall 1 s after the step (frame 20).
fn run_seeds(
    conds: &[Condition],
    pipeline: &PipelineConfig,
    tc: &TrackingConfig,
    runs: usize,
    progress: Progress<'_>,
    meter: &Meter,
) -> Vec<Vec<SeedResult>> {
    let groups = groups(conds);
    // Each group's scene compiled once; a seed draws again only what it changes.
    let bases: Vec<dsgrid_sim::Simulator> = groups
        .iter()
        .map(|g| dsgrid_sim::Simulator::new(&conds[g.condition].scenario))
        .collect();
    let jobs: Vec<(usize, usize)> = (0..groups.len())
        .flat_map(|g| (0..runs).map(move |r| (g, r)))
        .collect();
    let done = std::sync::atomic::AtomicU64::new(0);
    let results: Vec<Vec<SeedResult>> = jobs
        .par_iter()
        .map(|&(g, r)| {
            let res = run_seed(
                conds,
                (&groups[g], &bases[g]),
                pipeline,
                &tc.hbof,
                r as u64,
                (r == 0).then_some(20),
                meter,
            );
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress("cross_punishment", k, jobs.len() as u64);
            res
        })
        .collect();
    let mut grouped: Vec<Vec<SeedResult>> = (0..conds.len()).map(|_| Vec::new()).collect();
    for ((g, _), res) in jobs.into_iter().zip(results) {
        for &(c, k) in &groups[g].members {
            grouped[c].push(res[k].clone());
        }
    }
    grouped
}

/// One variant's numbers over a condition's runs.
fn summarize_variant(mine: &[SeedResult], v: usize, runs: usize) -> VariantResult {
    let times: Vec<f64> = mine
        .iter()
        .map(|r| run_convergence(&r.0[v].samples))
        .collect();
    let end = mine
        .first()
        .and_then(|r| r.0[v].samples[0].last())
        .map_or(0.0, |s| s.time + 0.1);
    let never = times.iter().filter(|&&t| t >= end - 1e-9).count();
    // Every mover of every run counts as one sample of the RMS statistics.
    let all: Vec<Vec<Sample>> = mine
        .iter()
        .flat_map(|r| r.0[v].samples.iter().cloned())
        .collect();
    let rms_convergence = convergence_time(&step_statistics(&all), LIMIT);
    let frames = mine
        .iter()
        .map(|r| r.0[v].punishment.len())
        .sum::<usize>()
        .max(1) as f64;
    let sum = mine
        .iter()
        .flat_map(|r| r.0[v].punishment.iter())
        .fold((0.0, 0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1, a.2 + p.2));
    VariantResult {
        quartiles: QUANTILES.map(|q| quantile(&times, q)),
        never,
        runs,
        rms_convergence,
        punishment: (sum.0 / frames, sum.1 / frames, sum.2 / frames),
    }
}

/// Per condition and variant: the table the figure and claims read, the rows of
/// `conditions.csv`, and the rows of `hash_recall.csv`.
#[allow(clippy::type_complexity)]
fn tabulate(
    conds: &[Condition],
    results: &[Vec<SeedResult>],
    runs: usize,
) -> (
    Vec<(Condition, Vec<VariantResult>)>,
    Vec<Vec<String>>,
    Vec<Vec<String>>,
) {
    let mut table = Vec::new();
    let mut summary_rows = Vec::new();
    let mut recall_rows = Vec::new();
    for (c, mine) in conds.iter().zip(results) {
        let mut per_variant = Vec::new();
        for (v, variant) in VARIANTS.iter().enumerate() {
            let res = summarize_variant(mine, v, runs);
            let never = res.never;
            summary_rows.push(vec![
                c.axis.to_string(),
                f(c.value, 2),
                c.label.clone(),
                variant.to_string(),
                runs.to_string(),
                f(res.quartiles[0], 2),
                f(res.quartiles[1], 2),
                f(res.quartiles[2], 2),
                never.to_string(),
                res.rms_convergence.map_or("never".into(), |t| f(t, 2)),
                f(res.punishment.0, 1),
                f(res.punishment.1, 1),
                f(res.punishment.2, 5),
            ]);
            per_variant.push(res);
        }
        if let Some((found, colliding)) = mine.first().and_then(|r| r.1) {
            recall_rows.push(vec![
                c.axis.to_string(),
                f(c.value, 2),
                c.label.clone(),
                colliding.to_string(),
                found.to_string(),
                f(found as f64 / colliding.max(1) as f64, 4),
            ]);
        }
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
                color: super::tracking::lighten(PALETTE[v]),
            });
            series.push(Series {
                label: String::new(),
                points: pts(2),
                color: super::tracking::lighten(PALETTE[v]),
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
            title: format!("convergence time to {LIMIT} m/s against {axis}"),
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
            &format!("Per-run convergence time to {LIMIT} m/s ({runs} runs per point): median (dark) and quartiles (light) of the runs that converged, without cross-punishment, with it reshaping each cell (dsgrid) and with the punished weight lost (thesis); markers are the measured conditions (no line through fewer than three); a condition whose median run never converges is a triangle at the top edge, its count in the legend. {}", sentences.join(" ")),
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
        runs: "scenario crossing and the step-response object over N, speed and size, 100 runs per condition (2 runs of at most 10,000 particles when quick)",
        order: 120,
        run: |ctx: &crate::experiments::Context<'_>| {
            let tc = ctx.tracker("step_response")?;
            let (runs, cap) = if ctx.quick { (2, 10_000) } else { (tc.runs, usize::MAX) };
            run(&ctx.scenario("crossing")?, &ctx.config, &tc, (runs, cap), &ctx.out, ctx.progress, &ctx.meter)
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

    /// The particle axis, the speed axis at 5 m/s and the size axis at 0.5 m are one scene
    /// and grid: one group running each count once; every other condition is its own.
    #[test]
    fn conditions_on_one_scene_share_a_group_and_equal_ones_a_tracker() {
        let tc = TrackingConfig::bundled("step_response").unwrap();
        let crossing = crate::scenarios::bundled("crossing").unwrap().unwrap();
        let conds = conditions(&tc, &crossing, 0.1, usize::MAX).unwrap();
        let gs = groups(&conds);
        assert_eq!(gs.len(), 6);
        let box5 = &gs[0];
        assert_eq!(box5.counts, PARTICLES);
        let label = |&(c, k): &(usize, usize)| (conds[c].label.clone(), box5.counts[k]);
        let members: Vec<(String, usize)> = box5.members.iter().map(label).collect();
        assert_eq!(
            members,
            [
                ("N = 5000".to_string(), 5_000),
                ("N = 15000".to_string(), 15_000),
                ("N = 30000".to_string(), 30_000),
                ("N = 100000".to_string(), 100_000),
                ("5 m/s".to_string(), 30_000),
                ("0.5 m object".to_string(), 30_000),
            ]
        );
        // Each condition in exactly one group, under its own particle count.
        let mut seen = vec![0; conds.len()];
        for g in &gs {
            for &(c, k) in &g.members {
                seen[c] += 1;
                assert_eq!(g.counts[k], conds[c].particles);
                assert_eq!(conds[c].scenario, conds[g.condition].scenario);
                assert_eq!(conds[c].geometry, conds[g.condition].geometry);
            }
        }
        assert!(seen.iter().all(|&n| n == 1), "{seen:?}");
        assert!(gs[1..].iter().all(|g| g.members.len() == 1));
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
