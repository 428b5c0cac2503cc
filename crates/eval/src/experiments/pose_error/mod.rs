//! Does the fault-tolerant model pay at long range? (thesis §2.2.3)
//!
//! The thesis says the fault-tolerant model is worth its cost only "for very large
//! measurement distances, as small heading errors result in position errors of multiple
//! cells". Here it is answered in 2-D on the bundled `pose_error` scene: a stationary rig
//! whose pose estimate has an independent Gaussian error every frame (position σ₀, heading
//! σ_θ, read from the scenario), boxes and poles at 12–60 m. Both DS pipelines get the same
//! cubic-filtered points; the fault-tolerant one spreads each point with
//! σ(r) = √(σ₀² + (r·σ_θ)²), the misplacement the pose error causes at the point's range r.
//! Scored per frame in 10 m range bands around the vehicle: the occupied cells a noise-free
//! sensor with the exact pose sees (the thesis-style truth) that the map reads OCC, and the
//! false obstacle cells — read OCC where that truth is not OCC and no object stands (the
//! analytic truth).

use dsgrid_fusion::{CellState, Pipeline, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

use crate::metrics::ds_states;
use crate::output::{f, sig, Claim, ExperimentReport, OutDir, Progress};
use crate::plot::{write_panels, LineChart, Series, PALETTE};
use crate::render::{self, View};
use crate::truth::{analytic_static, IdealFusion};
use crate::verdict::{Effect, Verdict};
use crate::{bridge, EvalError};
use rayon::prelude::*;

mod bands;
use bands::write_seeds;
pub use bands::{BandScore, Scores, BANDS, MODELS};

/// The pose error of the scenario as (σ₀ in m, σ_θ in °).
pub fn pose_sigmas(scenario: &Scenario) -> (f64, f64) {
    let (p, y) = scenario.ego.pose_error.stds().unwrap_or((0.0, 0.0));
    (f64::from(p), f64::from(y))
}

/// Runs both pipelines over `frames` frames (all when `None`) and writes the folder.
pub fn run(
    scenario: &Scenario,
    config: &PipelineConfig,
    frames: Option<usize>,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let m = map_both(scenario, config, frames, progress)?;
    write_tables(out, &m.ft_config, &m.scores, &m.per_frame)?;
    let view = write_figures(
        out,
        &m.sim,
        &m.scores,
        &m.pipelines,
        &m.last_points,
        m.truth.ego,
    )?;
    out.write("config.ron", &m.ft_config.to_ron())?;
    out.write("scenario.ron", &scenario.to_ron())?;
    // The claim over the scene's next seeds too (in parallel; each run its own).
    let others: Vec<Scores> = (1..SEEDS)
        .into_par_iter()
        .map(|k| {
            let mut s = scenario.clone();
            s.seed = s.seed.wrapping_add(k);
            map_both(&s, config, frames, &|_, _, _| {}).map(|o| o.scores)
        })
        .collect::<Result<_, _>>()?;
    let per_seed: Vec<Scores> = std::iter::once(m.scores).chain(others).collect();
    write_seeds(out, scenario.seed, &per_seed)?;
    Ok(report(out, scenario, m.n, &m.ft_config, &per_seed, view))
}

/// One run of both pipelines over a scenario, scored: what [`run`] writes and draws, and
/// what each of the claim's seeds contributes.
struct Mapped {
    sim: Simulator,
    n: usize,
    ft_config: PipelineConfig,
    pipelines: [Pipeline; 2],
    truth: BandTruth,
    scores: Scores,
    per_frame: Rows,
    last_points: Vec<nalgebra::Point3<f32>>,
}

/// Simulates `scenario` and runs the plain and the fault-tolerant pipeline over `frames`
/// frames (all when `None`), scoring every frame.
fn map_both(
    scenario: &Scenario,
    config: &PipelineConfig,
    frames: Option<usize>,
    progress: Progress<'_>,
) -> Result<Mapped, EvalError> {
    let sim = Simulator::new(scenario);
    let g = crate::drive::mapping::scene_geometry(
        &sim,
        config.grid.resolution,
        crate::drive::mapping::margin::POSE_ERROR,
    );
    let n = frames.map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let (plain_config, ft_config) = model_configs(scenario, config, g.resolution)?;
    let mut pipelines = [
        Pipeline::new(&plain_config, g),
        Pipeline::new(&ft_config, g),
    ];
    let truth = BandTruth::new(scenario, &sim, &plain_config, g, n);
    let (scores, per_frame, last_points) =
        score_frames(scenario, &sim, &mut pipelines, &truth, n, progress);
    Ok(Mapped {
        sim,
        n,
        ft_config,
        pipelines,
        truth,
        scores,
        per_frame,
        last_points,
    })
}

/// The plain and the fault-tolerant pipeline: both on cubic-filtered points, the second
/// spreading each point with σ(r) from the scenario's pose error.
fn model_configs(
    scenario: &Scenario,
    config: &PipelineConfig,
    resolution: f64,
) -> Result<(PipelineConfig, PipelineConfig), EvalError> {
    let (sigma0, sigma_yaw) = pose_sigmas(scenario);
    let mut plain_config = *config;
    plain_config.ground.method = dsgrid_fusion::ground::GroundMethod::Cubic;
    plain_config.use_fault_tolerant = false;
    let mut ft_config = plain_config;
    ft_config.use_fault_tolerant = true;
    // A pose without error still gets the smallest kernel the grid can resolve.
    ft_config.fault_tolerant.sigma = sigma0.max(0.25 * resolution);
    ft_config.fault_tolerant.heading_sigma_deg = sigma_yaw;
    ft_config.validate("pose_error")?;
    Ok((plain_config, ft_config))
}

/// What every cell is scored against: its truth state and its range band.
struct BandTruth {
    /// OCC where a noise-free sensor with the exact pose sees it, EMP where the scene has
    /// no object, else unknown.
    states: Vec<CellState>,
    /// The band of every cell (None: outside all bands).
    band: Vec<Option<usize>>,
    /// The vehicle's position.
    ego: nalgebra::Vector3<f64>,
}

impl BandTruth {
    fn new(
        scenario: &Scenario,
        sim: &Simulator,
        plain_config: &PipelineConfig,
        g: dsgrid_fusion::GridGeometry,
        n: usize,
    ) -> BandTruth {
        let band = plain_config.ground.band;
        // Occupied: what a noise-free sensor with the exact pose sees occupied after the whole
        // run (the thesis-style truth; the scene stands still, so it is one map). False: read
        // OCC where that truth is not OCC and the scene geometry has no object.
        let mut ideal = IdealFusion::new(scenario, plain_config, g);
        let mut visible = Vec::new();
        for k in 0..n {
            visible = ideal.step(k);
        }
        let analytic = analytic_static(sim, &band, &g);
        let truth: Vec<CellState> = visible
            .iter()
            .zip(&analytic)
            .map(|(v, a)| match (v, a) {
                (CellState::Occupied, _) => CellState::Occupied,
                (_, CellState::Empty) => CellState::Empty,
                _ => CellState::Unknown,
            })
            .collect();
        let ego = sim.ego_pose(sim.frame_time(0)).translation.vector;
        // Band of every cell (None: outside all bands).
        let cell_band: Vec<Option<usize>> = (0..g.len())
            .map(|i| {
                let (ix, iy) = g.cell_of_index(i);
                let (x, y) = g.center_of(ix, iy);
                let r = (x - ego.x).hypot(y - ego.y);
                BANDS.iter().position(|&(a, b)| r >= a && r < b)
            })
            .collect();
        BandTruth {
            states: truth,
            band: cell_band,
            ego,
        }
    }
}

/// Per-frame rows of `per_frame.csv`.
type Rows = Vec<Vec<String>>;

/// Both pipelines over `n` frames, scored per frame in every band: the mean scores, the
/// per-frame rows, and the last frame's points.
fn score_frames(
    scenario: &Scenario,
    sim: &Simulator,
    pipelines: &mut [Pipeline; 2],
    truth: &BandTruth,
    n: usize,
    progress: Progress<'_>,
) -> (Scores, Rows, Vec<nalgebra::Point3<f32>>) {
    let (truth, cell_band) = (&truth.states, &truth.band);
    let mut scores = [[BandScore::default(); BANDS.len()]; 2];
    for (i, b) in cell_band.iter().enumerate() {
        if let (Some(b), CellState::Occupied) = (b, truth[i]) {
            for s in &mut scores {
                s[*b].truth_occ += 1;
            }
        }
    }
    let mut per_frame = Vec::new();
    let mut last_points = Vec::new();
    for k in 0..n {
        let frame = sim.frame(k);
        let clouds = bridge::estimated_scans(&frame);
        for p in pipelines.iter_mut() {
            for (points, origin) in &clouds {
                p.add_scan(points, origin);
            }
            p.end_cycle();
        }
        for (m, p) in pipelines.iter().enumerate() {
            let states = ds_states(p.grid());
            let mut occ = [0u64; BANDS.len()];
            let mut false_occ = [0u64; BANDS.len()];
            for ((s, t), b) in states.iter().zip(truth).zip(cell_band) {
                if let (Some(b), CellState::Occupied) = (b, s) {
                    match t {
                        CellState::Occupied => occ[*b] += 1,
                        CellState::Empty => false_occ[*b] += 1,
                        CellState::Unknown => {}
                    }
                }
            }
            for b in 0..BANDS.len() {
                scores[m][b].occ_occ += occ[b] as f64 / n as f64;
                scores[m][b].false_occ += false_occ[b] as f64 / n as f64;
                per_frame.push(vec![
                    k.to_string(),
                    f(frame.time, 3),
                    MODELS[m].to_string(),
                    f(BANDS[b].0, 0),
                    f(BANDS[b].1, 0),
                    occ[b].to_string(),
                    false_occ[b].to_string(),
                ]);
            }
        }
        if k + 1 == n {
            last_points = clouds.iter().flat_map(|c| c.0.iter().copied()).collect();
        }
        progress(&scenario.name, k as u64 + 1, n as u64);
    }
    (scores, per_frame, last_points)
}

/// `per_frame.csv` and `bands.csv`.
fn write_tables(
    out: &OutDir,
    ft_config: &PipelineConfig,
    scores: &[[BandScore; BANDS.len()]; 2],
    per_frame: &[Vec<String>],
) -> Result<(), EvalError> {
    out.csv(
        "per_frame.csv",
        &[
            "frame",
            "time_s",
            "model",
            "band_from_m",
            "band_to_m",
            "occ_occ_cells",
            "false_obstacle_cells",
        ],
        per_frame,
    )?;
    let mut rows = Vec::new();
    for (m, name) in MODELS.iter().enumerate() {
        for (b, s) in scores[m].iter().enumerate() {
            let centre = 0.5 * (BANDS[b].0 + BANDS[b].1);
            rows.push(vec![
                name.to_string(),
                f(BANDS[b].0, 0),
                f(BANDS[b].1, 0),
                f(ft_config.fault_tolerant.sigma_at(centre), 3),
                s.truth_occ.to_string(),
                f(s.occ_occ, 2),
                f(s.recall(), 4),
                f(s.false_occ, 2),
            ]);
        }
    }
    out.csv(
        "bands.csv",
        &[
            "model",
            "band_from_m",
            "band_to_m",
            "kernel_sigma_m",
            "truth_occ_cells",
            "mean_occ_occ_cells",
            "occ_recall",
            "mean_false_obstacle_cells",
        ],
        &rows,
    )?;
    Ok(())
}

/// The band figure and the two close-up maps; returns the distance of the farthest object
/// (the maps' centre).
fn write_figures(
    out: &OutDir,
    sim: &Simulator,
    scores: &[[BandScore; BANDS.len()]; 2],
    pipelines: &[Pipeline; 2],
    last_points: &[nalgebra::Point3<f32>],
    ego: nalgebra::Vector3<f64>,
) -> Result<(f64, usize), EvalError> {
    let centres: Vec<f64> = BANDS.iter().map(|b| 0.5 * (b.0 + b.1)).collect();
    let series = |q: &dyn Fn(&BandScore) -> f64| -> Vec<Series> {
        MODELS
            .iter()
            .enumerate()
            .map(|(m, name)| Series {
                label: (*name).into(),
                points: centres
                    .iter()
                    .zip(&scores[m])
                    .map(|(c, s)| (*c, q(s)))
                    .collect(),
                color: PALETTE[m],
                dashed: false,
            })
            .collect()
    };
    let charts = [
        LineChart {
            title: "truly occupied cells read OCC (share)".into(),
            x_label: "range band centre (m)".into(),
            y_label: "OCC/OCC ÷ truth OCC".into(),
            series: series(&|s| s.recall()),
            ..Default::default()
        },
        LineChart {
            title: "false obstacle cells per frame".into(),
            x_label: "range band centre (m)".into(),
            y_label: "cells".into(),
            series: series(&|s| s.false_occ),
            ..Default::default()
        },
    ];
    write_panels(&out.stem("bands"), &charts, 2, (560, 400))?;
    // The farthest object, close up.
    let (fx, fy) = sim
        .scene()
        .objects()
        .iter()
        .map(|o| {
            let c = o.aabb.center();
            (f64::from(c.x), f64::from(c.y))
        })
        .max_by(|a, b| {
            (a.0 - ego.x)
                .hypot(a.1 - ego.y)
                .total_cmp(&(b.0 - ego.x).hypot(b.1 - ego.y))
        })
        .unwrap_or((ego.x, ego.y));
    let far_range = (fx - ego.x).hypot(fy - ego.y);
    let view = View {
        center_x: fx,
        center_y: fy,
        size_m: 8.0,
        scale: 6,
    };
    for (m, name) in MODELS.iter().enumerate() {
        let img = render::render(pipelines[m].grid(), last_points, &view);
        let resolution = pipelines[m].grid().geometry().resolution;
        crate::map_figure::write_maps(
            &out.path(&format!("map_{name}.png")),
            &[(name, &img)],
            (&view, resolution),
            &[],
        )?;
    }
    let half = view.size_m / 2.0;
    let in_view = last_points
        .iter()
        .filter(|p| (f64::from(p.x) - fx).abs() <= half && (f64::from(p.y) - fy).abs() <= half)
        .count();
    out.csv(
        "map_view.csv",
        &[
            "center_x_m",
            "center_y_m",
            "size_m",
            "range_from_vehicle_m",
            "last_frame_points_in_view",
        ],
        &[vec![
            f(fx, 2),
            f(fy, 2),
            f(view.size_m, 1),
            f(far_range, 1),
            in_view.to_string(),
        ]],
    )?;
    Ok((far_range, in_view))
}

/// The report entry: captions, headline numbers and the claim from the scores.
fn report(
    out: &OutDir,
    scenario: &Scenario,
    n: usize,
    ft_config: &PipelineConfig,
    per_seed: &[Scores],
    (far_range, in_view): (f64, usize),
) -> ExperimentReport {
    let scores = &per_seed[0];
    let (sigma0, sigma_yaw) = pose_sigmas(scenario);
    let centres: Vec<f64> = BANDS.iter().map(|b| 0.5 * (b.0 + b.1)).collect();
    let band_text = |b: usize| {
        format!(
            "{}–{} m: {:.0} % / {:.0} % found, {:.0} / {:.0} false cells",
            BANDS[b].0,
            BANDS[b].1,
            100.0 * scores[0][b].recall(),
            100.0 * scores[1][b].recall(),
            scores[0][b].false_occ,
            scores[1][b].false_occ
        )
    };
    let all_bands = (0..BANDS.len())
        .map(band_text)
        .collect::<Vec<_>>()
        .join("; ");
    let mut headline = Vec::new();
    for (m, name) in MODELS.iter().enumerate() {
        for (b, s) in scores[m].iter().enumerate() {
            headline.push((
                format!(
                    "{name}, {}–{} m: truly occupied cells read OCC, %",
                    BANDS[b].0, BANDS[b].1
                ),
                f(100.0 * s.recall(), 1),
            ));
            headline.push((
                format!(
                    "{name}, {}–{} m: mean false obstacle cells",
                    BANDS[b].0, BANDS[b].1
                ),
                f(s.false_occ, 1),
            ));
        }
    }
    ExperimentReport {
        id: out.id.clone(),
        title: "Fault-tolerant model against a heading error (2-D)".into(),
        figures: vec![
            out.figure(
                "bands",
                "—",
                &format!(
                    "Pose error σ₀ = {} m, σ_θ = {}° per frame; plain / fault-tolerant (kernel σ(r) = √(σ₀² + (r·σ_θ)²), {:.2}–{:.2} m over the bands) by range band: {all_bands}.",
                    sig(sigma0),
                    sig(sigma_yaw),
                    ft_config.fault_tolerant.sigma_at(centres[0]),
                    ft_config.fault_tolerant.sigma_at(centres[BANDS.len() - 1])
                ),
            ),
            out.figure(
                "map_plain",
                "—",
                &format!("Final plain DS map, 8 m around the farthest object ({far_range:.1} m away); the last frame's {in_view} points in the view in green (map_view.csv)."),
            ),
            out.figure(
                "map_fault_tolerant",
                "—",
                "Final fault-tolerant DS map, the same view.",
            ),
        ],
        headline,
        notes: vec![format!(
            "Scene: {} ({} frames). Occupied truth: what a noise-free sensor with the exact pose sees occupied; false obstacles: OCC where that truth is not and no object stands. Bands by distance from the vehicle.",
            scenario.name, n
        )],
        claims: claims(per_seed),
        skipped: None,
    }
}

/// An effect on a share in points: "+8.1 ± 1.2".
fn points(e: &Effect) -> String {
    if e.seeds > 1 {
        format!("{:+.1} ± {:.1}", 100.0 * e.value, 100.0 * e.half_width)
    } else {
        format!("{:+.1}", 100.0 * e.value)
    }
}

/// The seeds the claim is decided over: the scene with its own seed and the next four (other
/// pose errors, sensor noise and relief). Measured by `scripts/seed_spread.py` when the claim
/// was decided on one run: over five seeds the far band's gain is 2.2 ± 1.8 points (mean ±
/// std) against a margin of 2 — one run cannot decide it.
pub const SEEDS: u64 = 5;

/// The smallest gain in the share of truly occupied cells found that counts: 2 points.
pub const GAIN_MARGIN: f64 = 0.02;

/// The thesis's claim, checked from the band scores over the whole range it speaks of. It
/// holds when, in the farthest band, the fault-tolerant model finds a larger share of the
/// truly occupied cells than the plain one by at least [`GAIN_MARGIN`] *and* the cells it
/// gains there outnumber the false obstacle cells it adds there, while its gain in the
/// nearest band is less than half of the farthest's ("pays only at large distances"); a
/// real far gain with a near gain as large, or paid for with more false cells than it
/// finds, holds partly. It does not hold where the far share falls by the margin, or where
/// the model gains by the margin near but not far (it pays, and not at large distances);
/// with both gains inside ±margin the two models are no different; undecided otherwise.
pub fn claims(per_seed: &[Scores]) -> Vec<Claim> {
    let (near, far) = (0, BANDS.len() - 1);
    let over = |q: &dyn Fn(&Scores) -> f64| -> Vec<f64> { per_seed.iter().map(q).collect() };
    let gain_of = |s: &Scores, b: usize| s[1][b].recall() - s[0][b].recall();
    let cost_of = |s: &Scores, b: usize| s[1][b].false_occ - s[0][b].false_occ;
    let mean = |v: Vec<f64>| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let gain = |b: usize| mean(over(&|s| gain_of(s, b)));
    let cost = |b: usize| mean(over(&|s| cost_of(s, b)));
    // Cells gained per frame in the far band against the false cells added there.
    let gained = mean(over(&|s| gain_of(s, far) * s[0][far].truth_occ as f64));
    let far_effect = Effect::over_seeds(&over(&|s| gain_of(s, far)), GAIN_MARGIN);
    let near_effect = Effect::over_seeds(&over(&|s| gain_of(s, near)), GAIN_MARGIN);
    let pays = gained > cost(far);
    let only_far = gain(near) < 0.5 * gain(far);
    let parts =
        [near, far].map(|b| format!("share found gained at {}–{} m", BANDS[b].0, BANDS[b].1));
    let verdict = match (far_effect.verdict(), near_effect.verdict()) {
        (Verdict::Holds, _) if pays && only_far => Verdict::Holds,
        (Verdict::Holds, _) => Verdict::Partly,
        (Verdict::DoesNotHold, _) | (_, Verdict::Holds) => Verdict::DoesNotHold,
        (Verdict::NoDifferent, Verdict::NoDifferent) => Verdict::NoDifferent,
        _ => Verdict::Undecided,
    };
    vec![Claim {
        claim: "the fault-tolerant model pays only at large distances (heading errors)".into(),
        figure: "§2.2.3".into(),
        measured: format!(
            "share of occupied cells found, fault-tolerant minus plain, over {} seeds of the scene (95 % interval): {} points at {}–{} m, {} at {}–{} m (margin {:.0}); at {}–{} m {:+.1} cells found against {:+.1} false obstacle cells per frame ({:+.1} at {}–{} m)",
            per_seed.len(),
            points(&near_effect),
            BANDS[near].0,
            BANDS[near].1,
            points(&far_effect),
            BANDS[far].0,
            BANDS[far].1,
            100.0 * GAIN_MARGIN,
            BANDS[far].0,
            BANDS[far].1,
            gained,
            cost(far),
            cost(near),
            BANDS[near].0,
            BANDS[near].1,
        ),
        verdict,
        effects: vec![
            (parts[0].clone(), near_effect),
            (parts[1].clone(), far_effect),
        ],
    }]
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "pose_error",
        title: "Fault-tolerant model against a heading error (2-D)",
        thesis: "§2.2.3",
        runs: "scenario pose_error (20 frames when quick)",
        order: 40,
        run: |ctx: &crate::experiments::Context<'_>| {
            run(&ctx.scenario("pose_error")?, &ctx.config, ctx.frames(20), &ctx.out, ctx.progress)
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Band scores with the given recalls (truly occupied cells 1,000 per band) and false
    /// obstacle cells, plain then fault-tolerant.
    fn scores(recall: [[f64; 2]; 2], false_occ: [[f64; 2]; 2]) -> [[BandScore; BANDS.len()]; 2] {
        let mut s = [[BandScore::default(); BANDS.len()]; 2];
        for m in 0..2 {
            for (b, band) in [0, BANDS.len() - 1].into_iter().enumerate() {
                s[m][band] = BandScore {
                    truth_occ: 1000,
                    occ_occ: 1000.0 * recall[m][b],
                    false_occ: false_occ[m][b],
                };
            }
        }
        s
    }

    #[test]
    fn the_rule_needs_a_real_far_gain_that_pays_for_its_false_cells() {
        let v = |r, c| claims(&[scores(r, c)])[0].verdict;
        // Near +1 point, far +10 (100 cells), 20 false cells more far: holds.
        assert_eq!(
            v([[0.5, 0.3], [0.51, 0.4]], [[5.0, 5.0], [6.0, 25.0]]),
            Verdict::Holds
        );
        // Fewer cells everywhere (−2 near, −1 far): the far gain is below zero but
        // within the margin, so it cannot hold (the old rule read "holds" here).
        assert_eq!(
            v([[0.5, 0.3], [0.48, 0.29]], [[5.0, 5.0], [5.0, 5.0]]),
            Verdict::Undecided
        );
        // −5 points far: does not hold.
        assert_eq!(
            v([[0.5, 0.3], [0.5, 0.25]], [[5.0, 5.0], [5.0, 5.0]]),
            Verdict::DoesNotHold
        );
        // +10 far bought with 150 false cells against 100 found: partly.
        assert_eq!(
            v([[0.5, 0.3], [0.51, 0.4]], [[5.0, 5.0], [6.0, 155.0]]),
            Verdict::Partly
        );
        // +10 far but +8 near: not "only far": partly.
        assert_eq!(
            v([[0.5, 0.3], [0.58, 0.4]], [[5.0, 5.0], [6.0, 25.0]]),
            Verdict::Partly
        );
        // +1.5 far, nothing near: both within the margin, no different.
        assert_eq!(
            v([[0.5, 0.3], [0.5, 0.315]], [[5.0, 5.0], [5.0, 5.0]]),
            Verdict::NoDifferent
        );
        // Over seeds: far gains 0, +4, 0, +4, +2 points (mean +2, its interval straddling
        // the margin), nothing near: undecided.
        let far = |g: f64| scores([[0.5, 0.3], [0.5, 0.3 + g]], [[5.0, 5.0], [5.0, 5.0]]);
        let spread: Vec<Scores> = [0.0, 0.04, 0.0, 0.04, 0.02].map(far).to_vec();
        assert_eq!(claims(&spread)[0].verdict, Verdict::Undecided);
        assert_eq!(claims(&spread)[0].effects[1].1.seeds, 5);
        // The same five seeds all at +4 far, no near gain, 40 cells found for 0 false: holds.
        assert_eq!(claims(&[far(0.04); 5])[0].verdict, Verdict::Holds);
        // +8.1 near, +0.5 far (the run): it pays near, not far — does not hold.
        assert_eq!(
            v([[0.5, 0.3], [0.581, 0.305]], [[5.0, 5.0], [5.0, 5.0]]),
            Verdict::DoesNotHold
        );
    }
}
