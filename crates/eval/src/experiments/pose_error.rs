//! Does the fault-tolerant model pay at long range? (issue 9, thesis §2.2.3)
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
use crate::output::{f, Claim, ExperimentReport, OutDir, Progress, Verdict};
use crate::plot::{write_panels, LineChart, Series, PALETTE};
use crate::render::{self, View};
use crate::truth::{analytic_static, IdealFusion};
use crate::{bridge, EvalError};

/// Range bands scored, metres from the vehicle: [10, 20), …, [50, 60].
pub const BANDS: [(f64, f64); 5] = [
    (10.0, 20.0),
    (20.0, 30.0),
    (30.0, 40.0),
    (40.0, 50.0),
    (50.0, 60.0),
];

/// The two pipelines, in table order.
pub const MODELS: [&str; 2] = ["plain", "fault_tolerant"];

/// Per band and model, what was measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BandScore {
    /// Cells of the band that the noise-free, exact-pose fusion sees OCC.
    pub truth_occ: u64,
    /// Mean over frames of truly occupied cells read as OCC.
    pub occ_occ: f64,
    /// Mean over frames of truly empty cells read as OCC.
    pub false_occ: f64,
}

impl BandScore {
    /// OCC/OCC as a share of the truly occupied cells.
    pub fn recall(&self) -> f64 {
        self.occ_occ / self.truth_occ.max(1) as f64
    }
}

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
    let sim = Simulator::new(scenario);
    let g = super::mapping::scene_geometry(
        &sim,
        config.grid.resolution,
        super::mapping::margin::POSE_ERROR,
    );
    let n = frames.map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let (sigma0, sigma_yaw) = pose_sigmas(scenario);
    let mut plain_config = *config;
    plain_config.ground.method = dsgrid_fusion::ground::GroundMethod::Cubic;
    plain_config.use_fault_tolerant = false;
    let mut ft_config = plain_config;
    ft_config.use_fault_tolerant = true;
    // A pose without error still gets the smallest kernel the grid can resolve.
    ft_config.fault_tolerant.sigma = sigma0.max(0.25 * g.resolution);
    ft_config.fault_tolerant.heading_sigma_deg = sigma_yaw;
    ft_config.validate("pose_error")?;
    let mut pipelines = [
        Pipeline::new(&plain_config, g),
        Pipeline::new(&ft_config, g),
    ];
    let band = config.ground.band;
    // Occupied: what a noise-free sensor with the exact pose sees occupied after the whole
    // run (the thesis-style truth; the scene stands still, so it is one map). False: read
    // OCC where that truth is not OCC and the scene geometry has no object.
    let mut ideal = IdealFusion::new(scenario, &plain_config, g);
    let mut visible = Vec::new();
    for k in 0..n {
        visible = ideal.step(k);
    }
    let analytic = analytic_static(&sim, &band, &g);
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
        for p in &mut pipelines {
            for (points, origin) in &clouds {
                p.add_scan(points, origin);
            }
            p.end_cycle();
        }
        for (m, p) in pipelines.iter().enumerate() {
            let states = ds_states(p.grid());
            let mut occ = [0u64; BANDS.len()];
            let mut false_occ = [0u64; BANDS.len()];
            for ((s, t), b) in states.iter().zip(&truth).zip(&cell_band) {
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
        &per_frame,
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
        let img = render::render(pipelines[m].grid(), &last_points, &view);
        render::write_png(&out.path(&format!("map_{name}.png")), &img)?;
    }
    out.write("config.ron", &ft_config.to_ron())?;
    out.write("scenario.ron", &scenario.to_ron())?;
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
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Fault-tolerant model against a heading error (2-D)".into(),
        figures: vec![
            out.figure(
                "bands",
                "—",
                &format!(
                    "Pose error σ₀ = {sigma0} m, σ_θ = {sigma_yaw}° per frame; plain / fault-tolerant (kernel σ(r) = √(σ₀² + (r·σ_θ)²), {:.2}–{:.2} m over the bands) by range band: {all_bands}.",
                    ft_config.fault_tolerant.sigma_at(centres[0]),
                    ft_config.fault_tolerant.sigma_at(centres[BANDS.len() - 1])
                ),
            ),
            out.figure(
                "map_plain",
                "—",
                &format!("Final plain DS map, 8 m around the farthest object ({far_range:.1} m away), the last frame's points in green."),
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
        claims: claims(&scores),
    })
}

/// The thesis's claim, checked from the band scores: the fault-tolerant model's gain in
/// truly occupied cells found grows from the nearest band to the farthest, and at the
/// nearest band it is less than half of the farthest's ("pays only at large distances").
pub fn claims(scores: &[[BandScore; BANDS.len()]; 2]) -> Vec<Claim> {
    let gain = |b: usize| scores[1][b].recall() - scores[0][b].recall();
    let cost = |b: usize| scores[1][b].false_occ - scores[0][b].false_occ;
    let (near, far) = (0, BANDS.len() - 1);
    let grows = gain(far) > gain(near);
    let only_far = grows && gain(near) < 0.5 * gain(far);
    let verdict = if only_far {
        Verdict::Holds
    } else if grows {
        Verdict::Partly
    } else {
        Verdict::DoesNotHold
    };
    vec![Claim {
        claim: "the fault-tolerant model pays only at large distances (heading errors)".into(),
        figure: "§2.2.3".into(),
        measured: format!(
            "share of occupied cells found, fault-tolerant minus plain: {:+.1} points at {}–{} m, {:+.1} at {}–{} m; false obstacle cells {:+.0} and {:+.0} per frame",
            100.0 * gain(near),
            BANDS[near].0,
            BANDS[near].1,
            100.0 * gain(far),
            BANDS[far].0,
            BANDS[far].1,
            cost(near),
            cost(far)
        ),
        verdict,
    }]
}
