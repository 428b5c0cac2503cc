//! The dynamic experiments of SPEC §5 (thesis §4.3): HBOF velocity tracking on simulated
//! movers against their ground-truth velocity.
//!
//! - `moving_box` (Fig. 4.7): tracked vx, vy of a 0.5 m box against its sine/cosine
//!   references, RMSE over the run and outside the zero-crossing windows;
//! - `pedestrians` (Fig. 4.8–4.10): speed and heading of three pedestrians, map renderings
//!   with per-cell and clustered velocity arrows;
//! - `step_response` (Fig. 4.11): Monte-Carlo runs with and without cross-punishment, the
//!   RMS error and the run-to-run spread of the estimate over time, convergence times;
//! - `particle_sweep`: velocity error and cycle time against the particle count N.
//!
//! An object's estimate is the weight-averaged velocity of the particles in the cells of its
//! ground-truth footprint (SPEC §5); where those cells hold no particle the tracker has not
//! detected motion and the estimate is zero. The tracker's measurement comes from the DS
//! sensor model with beam-swept free space on (see `FreeSpaceParams`): with ground-point
//! free evidence alone most cells stay unmeasured and wrong velocities are never refuted.

use std::time::Instant;

use dsgrid_fusion::cluster::{cluster_velocities, connected_components};
use dsgrid_fusion::hbof::{Hbof, HbofParams, Tracker};
use dsgrid_fusion::sensor_model::FreeSpaceParams;
use dsgrid_fusion::{CellState, FusionError, GridGeometry, PipelineConfig};
use dsgrid_sim::{Frame, MoverTruth, Scenario, Simulator};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::dynamic::{cells_in_polygon, DynamicMapper};
use crate::output::{f, Claim, ExperimentReport, FigureEntry, OutDir, Progress, Verdict};
use crate::plot::{write_figure, write_panels, LineChart, Series, PALETTE};
use crate::render::{self, View};
use crate::{bridge, EvalError};

/// Settings of one dynamic experiment (files `configs/<experiment>.ron`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    /// Tracker parameters.
    pub hbof: HbofParams,
    /// Beam-swept free space given to the sensor model.
    pub free_space: FreeSpaceParams,
    /// Extent (x, y) of the tracking grid, metres (default (30, 30)).
    pub grid_size: (f64, f64),
    /// World (x, y) of the grid centre, metres (default (10, 0)).
    pub grid_center: (f64, f64),
    /// Monte-Carlo runs per variant (step_response; default 100).
    pub runs: usize,
    /// Particle counts of the sweep (particle_sweep).
    pub particle_sweep: Vec<usize>,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        TrackingConfig {
            hbof: HbofParams::default(),
            free_space: FreeSpaceParams::default(),
            grid_size: (30.0, 30.0),
            grid_center: (10.0, 0.0),
            runs: 100,
            particle_sweep: vec![5_000, 10_000, 20_000, 50_000, 100_000, 200_000],
        }
    }
}

/// The bundled tracker settings: (experiment, RON text).
pub const BUNDLED_CONFIGS: &[(&str, &str)] = &[
    (
        "moving_box",
        include_str!("../../../../configs/moving_box.ron"),
    ),
    (
        "pedestrians",
        include_str!("../../../../configs/pedestrians.ron"),
    ),
    (
        "step_response",
        include_str!("../../../../configs/step_response.ron"),
    ),
];

impl TrackingConfig {
    /// Parses and validates RON text; `file` names the source in errors.
    pub fn from_str(text: &str, file: &str) -> Result<TrackingConfig, FusionError> {
        let c: TrackingConfig = dsgrid_fusion::config::parse_ron(text, file)?;
        c.hbof.validate(file, "hbof")?;
        let bad = |field: &str, message: String| FusionError::Config {
            file: file.to_string(),
            field: field.to_string(),
            message,
        };
        let edge_ok = |e: f64| e > 0.0 && e <= 2_000.0;
        if !(edge_ok(c.grid_size.0) && edge_ok(c.grid_size.1)) {
            return Err(bad(
                "grid_size",
                format!(
                    "expected extents in (0, 2000] m, found ({}, {})",
                    c.grid_size.0, c.grid_size.1
                ),
            ));
        }
        dsgrid_fusion::config::check_center(c.grid_center.0, c.grid_center.1, file, "grid_center")?;
        dsgrid_fusion::config::check_free_space(&c.free_space, file, "free_space")?;
        if c.runs == 0 || c.runs > 100_000 {
            return Err(bad(
                "runs",
                format!("expected a count in 1..=100000, found {}", c.runs),
            ));
        }
        if c.particle_sweep.iter().any(|&n| n == 0 || n > 100_000_000) {
            return Err(bad("particle_sweep", "expected counts in 1..=10⁸".into()));
        }
        Ok(c)
    }

    /// The bundled settings of an experiment.
    pub fn bundled(experiment: &str) -> Result<TrackingConfig, FusionError> {
        let (_, text) = BUNDLED_CONFIGS
            .iter()
            .find(|(id, _)| *id == experiment)
            .copied()
            .unwrap_or(("", ""));
        TrackingConfig::from_str(text, &format!("configs/{experiment}.ron"))
    }

    /// Pretty RON (written next to every result).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("a config always serialises")
    }

    /// The tracking grid at `resolution`.
    pub fn geometry(&self, resolution: f64) -> GridGeometry {
        GridGeometry::centered(
            self.grid_center.0,
            self.grid_center.1,
            self.grid_size.0,
            self.grid_size.1,
            resolution,
        )
    }

    /// The pipeline with the free-space sweep switched on.
    pub fn pipeline(&self, base: &PipelineConfig) -> PipelineConfig {
        let mut c = *base;
        c.sensor_model.free_space = Some(self.free_space);
        c
    }
}

/// The window around Back's turn in `pedestrians`, seconds.
pub const TURN: (f64, f64) = (7.5, 9.5);

/// One mover in one frame: truth and estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Frame time, seconds.
    pub time: f64,
    /// True velocity (vx, vy), m/s.
    pub truth: [f64; 2],
    /// Estimated velocity, m/s (zero where no particle is on the object).
    pub estimate: [f64; 2],
    /// Whether particles were on the object.
    pub detected: bool,
    /// Weighted RMS spread of the object's particle velocities, m/s.
    pub spread: f64,
}

impl Sample {
    /// The tracker's estimate on a mover's ground-truth footprint at `time`.
    pub fn of(time: f64, truth: &MoverTruth, tracker: &Hbof, geometry: &GridGeometry) -> Sample {
        let cells = cells_in_polygon(&truth.footprint, geometry);
        let est = tracker.velocity_of(&cells);
        Sample {
            time,
            truth: [f64::from(truth.velocity.x), f64::from(truth.velocity.y)],
            estimate: est.map_or([0.0, 0.0], |e| e.0),
            detected: est.is_some(),
            spread: est.map_or(0.0, |e| e.1),
        }
    }
}

/// Result of one tracked run.
pub struct TrackRun {
    /// `samples[mover][frame]`.
    pub samples: Vec<Vec<Sample>>,
    /// Tracker cycle wall time per frame, ms.
    pub cycle_ms: Vec<f64>,
}

/// Runs the simulator and the dynamic pipeline over `frames` frames (all without), calling
/// `visit(k, n, frame, mapper)` after frame k of n.
pub fn track(
    scenario: &Scenario,
    pipeline: &PipelineConfig,
    hbof: HbofParams,
    geometry: GridGeometry,
    frames: Option<usize>,
    visit: &mut dyn FnMut(usize, usize, &Frame, &DynamicMapper),
) -> TrackRun {
    let sim = Simulator::new(scenario);
    let n = frames.map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let dt = 1.0 / f64::from(scenario.rotation_hz());
    let mut mapper = DynamicMapper::new(pipeline, hbof, geometry, dt);
    let mut samples = vec![Vec::with_capacity(n); scenario.movers.len()];
    let mut cycle_ms = Vec::with_capacity(n);
    for k in 0..n {
        let frame = sim.frame(k);
        let scans = bridge::estimated_scans(&frame);
        mapper.add_frame(&scans);
        cycle_ms.push(mapper.last_step_ms);
        for (m, truth) in frame.movers.iter().enumerate() {
            samples[m].push(Sample::of(frame.time, truth, &mapper.tracker, &geometry));
        }
        visit(k, n, &frame, &mapper);
    }
    TrackRun { samples, cycle_ms }
}

/// Writes the resolved settings next to a result: `config.ron` (pipeline), `tracker.ron`
/// and, where given, `scenario.ron`.
fn write_settings(
    out: &OutDir,
    pipeline: &PipelineConfig,
    tc: &TrackingConfig,
    scenario: Option<&Scenario>,
) -> Result<(), EvalError> {
    out.write("config.ron", &pipeline.to_ron())?;
    out.write("tracker.ron", &tc.to_ron())?;
    if let Some(s) = scenario {
        out.write("scenario.ron", &s.to_ron())?;
    }
    Ok(())
}

fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in values {
        s += v * v;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

fn series(label: &str, points: Vec<(f64, f64)>, color: (u8, u8, u8)) -> Series {
    Series {
        label: label.into(),
        points,
        color,
    }
}

fn chart(title: &str, y: &str, series: Vec<Series>) -> LineChart {
    LineChart {
        title: title.into(),
        x_label: "time (s)".into(),
        y_label: y.into(),
        series,
        ..Default::default()
    }
}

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
    let g = tc.geometry(pipeline.grid.resolution);
    let run = track(
        scenario,
        &pipeline,
        tc.hbof,
        g,
        frames,
        &mut |k, n, _, _| {
            progress("moving_box", k as u64 + 1, n as u64);
        },
    );
    let s = &run.samples[0];
    write_settings(out, &pipeline, tc, Some(scenario))?;
    let rows: Vec<Vec<String>> = s
        .iter()
        .enumerate()
        .map(|(i, x)| {
            vec![
                i.to_string(),
                f(x.time, 3),
                f(x.truth[0], 4),
                f(x.truth[1], 4),
                f(x.estimate[0], 4),
                f(x.estimate[1], 4),
                f(x.spread, 4),
                u8::from(x.detected).to_string(),
            ]
        })
        .collect();
    out.csv(
        "velocity.csv",
        &[
            "frame",
            "time_s",
            "true_vx_mps",
            "true_vy_mps",
            "est_vx_mps",
            "est_vy_mps",
            "particle_spread_mps",
            "detected",
        ],
        &rows,
    )?;
    // RMSE after the first second (the tracker starts with no particles), and outside the
    // zero-crossing windows: samples whose true component is within ±0.5 m/s of zero are
    // left out, where the cells tend to the static state (thesis §4.3.1).
    let settled: Vec<&Sample> = s.iter().filter(|x| x.time >= 1.0).collect();
    let err = |axis: usize, outside: bool| {
        rms(settled
            .iter()
            .filter(|x| !outside || x.truth[axis].abs() > 0.5)
            .map(|x| x.estimate[axis] - x.truth[axis]))
    };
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
                    "HBOF estimate",
                    s.iter().map(|x| (x.time, x.estimate[axis])).collect(),
                    PALETTE[axis],
                ),
            ],
        )
    });
    write_panels(&out.stem("velocity"), &panels, 1, (1000, 380))?;
    let detected = s.iter().filter(|x| x.detected).count() as f64 / s.len().max(1) as f64;
    // Near the zero crossings: the samples the "outside" error leaves out.
    let near = |axis: usize| {
        rms(settled
            .iter()
            .filter(|x| x.truth[axis].abs() <= 0.5)
            .map(|x| x.estimate[axis] - x.truth[axis]))
    };
    let worst_near = (0..2).all(|a| near(a) > err(a, true));
    // A run too short to cross zero on both axes says nothing either way.
    let measured = (0..2).all(|a| near(a).is_finite() && err(a, true).is_finite());
    let claim = measured.then(|| Claim {
        claim: "velocity estimates are worst near zero velocity (the cells turn static)".into(),
        figure: "Fig. 4.7".into(),
        measured: format!(
            "RMS error within ±0.5 m/s of zero / elsewhere after 1 s: vx {:.3} / {:.3} m/s, vy {:.3} / {:.3} m/s",
            near(0),
            err(0, true),
            near(1),
            err(1, true)
        ),
        verdict: Verdict::of(worst_near),
    });
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Moving box: velocity tracking".into(),
        figures: vec![out.figure(
            "velocity",
            "Fig. 4.7",
            &format!(
                "Tracked vx (top) and vy (bottom) of the 0.5 m box against the sine/cosine references.{}",
                if measured {
                    format!(
                        " After 1 s the RMS error is {:.3} m/s (vx) and {:.3} m/s (vy) within ±0.5 m/s of the zero crossings, {:.3} and {:.3} m/s elsewhere.",
                        near(0),
                        near(1),
                        err(0, true),
                        err(1, true)
                    )
                } else {
                    String::new()
                }
            ),
        )],
        headline: vec![
            ("RMSE vx after 1 s, m/s".into(), f(err(0, false), 3)),
            ("RMSE vy after 1 s, m/s".into(), f(err(1, false), 3)),
            ("RMSE vx outside zero crossings (|vx| > 0.5), m/s".into(), f(err(0, true), 3)),
            ("RMSE vy outside zero crossings (|vy| > 0.5), m/s".into(), f(err(1, true), 3)),
            ("frames with particles on the box".into(), f(100.0 * detected, 1) + " %"),
            ("mean tracker cycle, ms".into(), f(mean(&run.cycle_ms), 2)),
        ],
        notes: vec![],
        claims: claim.into_iter().collect(),
    })
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn heading_deg(v: [f64; 2]) -> f64 {
    v[1].atan2(v[0]).to_degrees()
}

fn angle_diff_deg(a: f64, b: f64) -> f64 {
    (a - b + 540.0).rem_euclid(360.0) - 180.0
}

/// Thesis Fig. 4.8–4.10: three pedestrians.
pub fn pedestrians(
    scenario: &Scenario,
    base: &PipelineConfig,
    tc: &TrackingConfig,
    frames: Option<usize>,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let pipeline = tc.pipeline(base);
    let g = tc.geometry(pipeline.grid.resolution);
    let view = View {
        center_x: 10.0,
        center_y: 0.0,
        size_m: 16.0,
        scale: 4,
    };
    let mut images = Vec::new();
    let mut clusters_rows = Vec::new();
    let threshold = tc.hbof.dynamic_threshold;
    let run = track(
        scenario,
        &pipeline,
        tc.hbof,
        g,
        frames,
        &mut |k, n, frame, mapper| {
            let cells = mapper.tracker.cell_velocities();
            let clusters = cluster_velocities(&cells, &g);
            let occupied: Vec<u32> = crate::metrics::ds_states(mapper.grid())
                .iter()
                .enumerate()
                .filter(|(_, s)| **s == CellState::Occupied)
                .map(|(i, _)| i as u32)
                .collect();
            let objects = connected_components(&occupied, &g).len();
            clusters_rows.push(vec![
                k.to_string(),
                f(frame.time, 3),
                clusters.len().to_string(),
                objects.to_string(),
            ]);
            // The map renderings at mid-run.
            if k == n / 2 {
                let points: Vec<_> = frame
                    .scans
                    .iter()
                    .flat_map(|s| bridge::estimated_world_points(s).0)
                    .collect();
                let base_img = render::render(mapper.grid(), &points, &view);
                let mut per_cell = base_img.clone();
                for c in cells.iter().filter(|c| c.dynamic_mass > threshold) {
                    let (ix, iy) = g.cell_of_index(c.index as usize);
                    let (x, y) = g.center_of(ix, iy);
                    let to = (x + 0.5 * c.mean[0], y + 0.5 * c.mean[1]);
                    render::draw_arrow(
                        &mut per_cell,
                        &view,
                        g.resolution,
                        (x, y),
                        to,
                        render::ARROW,
                        false,
                    );
                }
                let mut clustered = base_img;
                for c in &clusters {
                    let (x, y) = (c.centroid[0], c.centroid[1]);
                    let to = (x + 2.0 * c.velocity[0], y + 2.0 * c.velocity[1]);
                    render::draw_arrow(
                        &mut clustered,
                        &view,
                        g.resolution,
                        (x, y),
                        to,
                        render::ARROW,
                        true,
                    );
                }
                images.push(per_cell);
                images.push(clustered);
            }
            progress("pedestrians", k as u64 + 1, n as u64);
        },
    );
    write_settings(out, &pipeline, tc, Some(scenario))?;
    let names: Vec<String> = scenario.movers.iter().map(|m| m.name.clone()).collect();
    let mut rows = Vec::new();
    for (m, s) in run.samples.iter().enumerate() {
        for (i, x) in s.iter().enumerate() {
            let (ts, es) = (
                x.truth[0].hypot(x.truth[1]),
                x.estimate[0].hypot(x.estimate[1]),
            );
            rows.push(vec![
                i.to_string(),
                f(x.time, 3),
                names[m].clone(),
                f(ts, 4),
                f(es, 4),
                f(heading_deg(x.truth), 2),
                f(heading_deg(x.estimate), 2),
                f(x.spread, 4),
                u8::from(x.detected).to_string(),
            ]);
        }
    }
    out.csv(
        "velocity.csv",
        &[
            "frame",
            "time_s",
            "pedestrian",
            "true_speed_mps",
            "est_speed_mps",
            "true_heading_deg",
            "est_heading_deg",
            "particle_spread_mps",
            "detected",
        ],
        &rows,
    )?;
    out.csv(
        "clusters.csv",
        &["frame", "time_s", "dynamic_clusters", "static_map_objects"],
        &clusters_rows,
    )?;
    let mut speed = Vec::new();
    let mut heading = Vec::new();
    let mut headline = Vec::new();
    for (m, s) in run.samples.iter().enumerate() {
        let c = PALETTE[m % PALETTE.len()];
        speed.push(series(
            &format!("{} reference", names[m]),
            s.iter()
                .map(|x| (x.time, x.truth[0].hypot(x.truth[1])))
                .collect(),
            lighten(c),
        ));
        speed.push(series(
            &format!("{} HBOF", names[m]),
            s.iter()
                .map(|x| (x.time, x.estimate[0].hypot(x.estimate[1])))
                .collect(),
            c,
        ));
        heading.push(series(
            &format!("{} reference", names[m]),
            s.iter().map(|x| (x.time, heading_deg(x.truth))).collect(),
            lighten(c),
        ));
        heading.push(series(
            &format!("{} HBOF", names[m]),
            s.iter()
                .filter(|x| x.detected)
                .map(|x| (x.time, heading_deg(x.estimate)))
                .collect(),
            c,
        ));
        let settled: Vec<&Sample> = s.iter().filter(|x| x.time >= 1.0).collect();
        let speed_err = rms(settled
            .iter()
            .map(|x| x.estimate[0].hypot(x.estimate[1]) - x.truth[0].hypot(x.truth[1])));
        let heading_err = rms(settled
            .iter()
            .filter(|x| x.detected)
            .map(|x| angle_diff_deg(heading_deg(x.estimate), heading_deg(x.truth))));
        headline.push((
            format!("{}: RMS speed error after 1 s, m/s", names[m]),
            f(speed_err, 3),
        ));
        headline.push((
            format!("{}: RMS heading error after 1 s, °", names[m]),
            f(heading_err, 1),
        ));
    }
    write_figure(
        &out.stem("speed"),
        (1000, 500),
        &chart("Pedestrian speed", "speed (m/s)", speed),
    )?;
    write_figure(
        &out.stem("heading"),
        (1000, 500),
        &chart("Pedestrian heading", "heading (°)", heading),
    )?;
    // Rise time: the first time the speed estimate reaches 80 % of the reference.
    let rise: Vec<String> = run
        .samples
        .iter()
        .zip(&names)
        .map(|(s, name)| {
            let t = s
                .iter()
                .find(|x| {
                    let ts = x.truth[0].hypot(x.truth[1]);
                    ts > 0.0 && x.estimate[0].hypot(x.estimate[1]) >= 0.8 * ts
                })
                .map_or("never".to_string(), |x| format!("{:.1} s", x.time));
            format!("{name} {t}")
        })
        .collect();
    // The turn of the last pedestrian (Back) near t = 8 s.
    let turn = run.samples.last().map(|s| {
        let err = |keep: &dyn Fn(f64) -> bool| {
            rms(s
                .iter()
                .filter(|x| x.time >= 1.0 && keep(x.time))
                .map(|x| x.estimate[0].hypot(x.estimate[1]) - x.truth[0].hypot(x.truth[1])))
        };
        (
            err(&|t| (TURN.0..=TURN.1).contains(&t)),
            err(&|t| !(TURN.0..=TURN.1).contains(&t)),
        )
    });
    let turn_text = match turn {
        Some((a, b)) if a.is_finite() && b.is_finite() => format!(
            " Around {}'s turn ({}–{} s) its RMS speed error is {a:.2} m/s, {b:.2} m/s elsewhere after 1 s.",
            names.last().map_or("", String::as_str),
            TURN.0,
            TURN.1
        ),
        _ => String::new(),
    };
    let mut claims = Vec::new();
    if let Some((a, b)) = turn.filter(|(a, b)| a.is_finite() && b.is_finite()) {
        claims.push(Claim {
            claim: "quick direction changes are tracked with a lag".into(),
            figure: "Fig. 4.9".into(),
            measured: format!(
                "{}'s RMS speed error {a:.2} m/s around its turn ({}–{} s), {b:.2} m/s elsewhere",
                names.last().map_or("", String::as_str),
                TURN.0,
                TURN.1
            ),
            verdict: Verdict::of(a > b),
        });
    }
    let mut figures = vec![
        out.figure("speed", "Fig. 4.9", &format!("Speed of {}: estimate (dark) against reference (light). The estimates first reach 80 % of the reference at: {}.{turn_text}", names.join(", "), rise.join(", "))),
        out.figure("heading", "Fig. 4.9", "Heading of the three pedestrians (estimate only where particles sit on the pedestrian): Front walks +y (90°), Middle −y (−90°), Back turns."),
    ];
    if images.len() == 2 {
        render::write_png(&out.path("cell_velocities.png"), &images[0])?;
        render::write_png(&out.path("clustered_velocities.png"), &images[1])?;
        figures.push(FigureEntry {
            png: format!("{}/cell_velocities.png", out.id),
            thesis: "Fig. 4.8".into(),
            caption: "The map at mid-run with the mean velocity of every dynamic cell as a green line (0.5 s of motion).".into(),
        });
        figures.push(FigureEntry {
            png: format!("{}/clustered_velocities.png", out.id),
            thesis: "Fig. 4.10".into(),
            caption: "The same frame with the velocity distributions clustered to one arrow per object (2 s of motion).".into(),
        });
    }
    headline.push(("mean tracker cycle, ms".into(), f(mean(&run.cycle_ms), 2)));
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Pedestrians: speed and heading".into(),
        figures,
        headline,
        notes: vec!["Per-frame cluster counts (dynamic clusters and objects on the static obstacle map): pedestrians/clusters.csv.".into()],
        claims,
    })
}

/// A lighter shade of `c` (for secondary curves).
pub fn lighten(c: (u8, u8, u8)) -> (u8, u8, u8) {
    let l = |x: u8| x + (255 - x) / 2;
    (l(c.0), l(c.1), l(c.2))
}

/// Per-frame statistics over the runs of one step-response variant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepStats {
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

fn std_dev(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Aggregates runs (`runs[r][frame]`) frame by frame.
pub fn step_statistics(runs: &[Vec<Sample>]) -> Vec<StepStats> {
    let frames = runs.iter().map(Vec::len).min().unwrap_or(0);
    (0..frames)
        .map(|k| {
            let at: Vec<&Sample> = runs.iter().map(|r| &r[k]).collect();
            let ex: Vec<f64> = at.iter().map(|s| s.estimate[0]).collect();
            let ey: Vec<f64> = at.iter().map(|s| s.estimate[1]).collect();
            StepStats {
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
pub fn convergence_time(stats: &[StepStats], limit: f64) -> Option<f64> {
    let ok = |s: &StepStats| s.rms_vx.hypot(s.rms_vy) < limit;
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
        let pick = |s: &StepStats, rmse: bool| match (axis, rmse) {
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
        notes: vec!["Convergence time: the first time after which the RMS velocity error over the runs stays below 0.5 m/s (also 1 m/s; step_response/convergence.csv); \"never\" when it does not settle by the end of the run. Each frame the 0.5 m object advances 5 cells, so half its footprint is new cells whose appearing conflict creates unknown-velocity particles; their zero-mean velocities pull the footprint estimate down in bursts.".into()],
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
    let g = tc.geometry(pipeline.grid.resolution);
    let mut rows = Vec::new();
    let mut err_pts = Vec::new();
    let mut ms_pts = Vec::new();
    for (i, &n) in counts.iter().enumerate() {
        let hbof = HbofParams {
            particles: n,
            ..tc.hbof
        };
        let run = track(scenario, &pipeline, hbof, g, frames, &mut |_, _, _, _| {});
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
        progress("particle_sweep", i as u64 + 1, counts.len() as u64);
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

impl TrackingConfig {
    /// Reads and validates a tracker settings file.
    pub fn load(path: &std::path::Path) -> Result<TrackingConfig, FusionError> {
        let text = dsgrid_fusion::io::read_text(path)?;
        TrackingConfig::from_str(&text, &path.display().to_string())
    }
}

/// Tracks every mover of a user scenario (`dsgrid run`): per frame and mover the true and
/// estimated velocity into `tracking.csv`, speed over time into `speed.png/svg`, the RMS
/// velocity error per mover as headline. The grid is `geometry` (the scene's), unless
/// `tc` was given with its own extent.
pub fn movers(
    scenario: &Scenario,
    base: &PipelineConfig,
    tc: &TrackingConfig,
    geometry: GridGeometry,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    crate::dynamic::check_budget(
        &geometry,
        tc.hbof.particles,
        "grid_size, grid_center and hbof.particles",
    )?;
    let pipeline = tc.pipeline(base);
    // The merged config passes the same rules as any other.
    pipeline.validate("the pipeline config with the tracker's free_space")?;
    let run = track(
        scenario,
        &pipeline,
        tc.hbof,
        geometry,
        None,
        &mut |k, n, _, _| {
            progress("tracking", k as u64 + 1, n as u64);
        },
    );
    write_settings(out, &pipeline, tc, None)?;
    let mut rows = Vec::new();
    let mut speed = Vec::new();
    let mut headline = Vec::new();
    for (m, s) in run.samples.iter().enumerate() {
        let name = &scenario.movers[m].name;
        for (i, x) in s.iter().enumerate() {
            rows.push(vec![
                i.to_string(),
                f(x.time, 3),
                name.clone(),
                f(x.truth[0], 4),
                f(x.truth[1], 4),
                f(x.estimate[0], 4),
                f(x.estimate[1], 4),
                f(x.spread, 4),
                u8::from(x.detected).to_string(),
            ]);
        }
        let c = PALETTE[m % PALETTE.len()];
        speed.push(series(
            &format!("{name} reference"),
            s.iter()
                .map(|x| (x.time, x.truth[0].hypot(x.truth[1])))
                .collect(),
            lighten(c),
        ));
        speed.push(series(
            &format!("{name} HBOF"),
            s.iter()
                .map(|x| (x.time, x.estimate[0].hypot(x.estimate[1])))
                .collect(),
            c,
        ));
        let err = rms(s
            .iter()
            .filter(|x| x.time >= s[0].time + 1.0)
            .map(|x| (x.estimate[0] - x.truth[0]).hypot(x.estimate[1] - x.truth[1])));
        headline.push((
            format!("{name}: RMS velocity error after the first second, m/s"),
            if err.is_nan() {
                "— (the run ends within its first second)".into()
            } else {
                f(err, 3)
            },
        ));
    }
    out.csv(
        "tracking.csv",
        &[
            "frame",
            "time_s",
            "mover",
            "true_vx_mps",
            "true_vy_mps",
            "est_vx_mps",
            "est_vy_mps",
            "particle_spread_mps",
            "detected",
        ],
        &rows,
    )?;
    write_figure(
        &out.stem("speed"),
        (1000, 500),
        &chart(
            "Mover speed: HBOF estimate against truth",
            "speed (m/s)",
            speed,
        ),
    )?;
    headline.push(("mean tracker cycle, ms".into(), f(mean(&run.cycle_ms), 2)));
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: format!("{}: velocity tracking", scenario.name),
        figures: vec![out.figure(
            "speed",
            "Fig. 4.9",
            "Speed of every mover: HBOF estimate (dark) against the scenario's truth (light).",
        )],
        headline,
        notes: vec![format!("Per frame and mover: {}/tracking.csv.", out.id)],
        claims: Vec::new(),
    })
}
