//! Timing (thesis §4.4, Fig. 4.14–4.15): a locally fixed 1 km × 200 m map at resolutions
//! from 0.1 m to 10 m, fed with the two-sensor `urban_static` drive; the mean duration of
//! every task per call. Cyclic tasks: decay (lazy as dsgrid does it, and the dense pass the
//! thesis ran) and "get grid" (the export pass). Sensor tasks: ground separation (cubic and
//! RANSAC), sensor model, fusion. The thesis's real-time budget is 100 ms per cycle.
//!
//! Measured on whatever machine runs it, single pipeline thread (the export and the dense
//! decay use all cores); compare rows within one run, not across machines.

use std::time::Instant;

use dsgrid_fusion::ground::{CubicFilter, GroundSeparator, RansacPlane};
use dsgrid_fusion::sensor_model::{ScanInput, SensorModel, Vlp16Model};
use dsgrid_fusion::{EvidentialGrid, GridGeometry, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::plot::{write_figure, LineChart, Series, PALETTE};
use crate::{bridge, EvalError};

/// The thesis's largest locally fixed map (§4.4: 1 km × 200 m), metres.
pub const THESIS_MAP_M: (f64, f64) = (1000.0, 200.0);
/// World (x, y) of the corner of [`THESIS_MAP_M`], metres: the urban_static drive lies
/// inside the map.
pub const THESIS_MAP_ORIGIN_M: (f64, f64) = (-400.0, -100.0);

/// Resolutions of Fig. 4.14–4.15, metres.
pub const RESOLUTIONS: [f64; 9] = [0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0];

/// Mean milliseconds per call of every task at one resolution.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskTimes {
    /// Cell edge, metres.
    pub resolution: f64,
    /// Cells of the map.
    pub cells: usize,
    /// Cubic ground separation per scan.
    pub ground_cubic_ms: f64,
    /// RANSAC ground separation per scan.
    pub ground_ransac_ms: f64,
    /// Sensor model per scan.
    pub sensor_model_ms: f64,
    /// Fusion per scan.
    pub fusion_ms: f64,
    /// Lazy decay per cycle.
    pub decay_lazy_ms: f64,
    /// Dense decay pass per cycle (the thesis's method).
    pub decay_dense_ms: f64,
    /// Export ("get grid") per call.
    pub get_grid_ms: f64,
    /// Grid memory after the drive, MB.
    pub memory_mb: f64,
}

fn ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// Times every task at every resolution over `frames` frames of `scenario`.
pub fn measure(
    scenario: &Scenario,
    config: &PipelineConfig,
    frames: Option<usize>,
    progress: Progress<'_>,
) -> Vec<TaskTimes> {
    let sim = Simulator::new(scenario);
    let n = frames.map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let clouds: Vec<Vec<bridge::WorldScan>> = (0..n)
        .map(|k| {
            progress("timing: simulate", k as u64 + 1, n as u64);
            bridge::estimated_scans(&sim.frame(k))
        })
        .collect();
    let cubic = CubicFilter {
        band: config.ground.band,
    };
    let ransac = RansacPlane {
        params: config.ground.ransac,
        band: config.ground.band,
    };
    let model = Vlp16Model {
        params: config.sensor_model,
    };
    let (export_every, dense_every) = (10, 20);
    RESOLUTIONS
        .iter()
        .enumerate()
        .map(|(ri, &res)| {
            let (w, h) = THESIS_MAP_M;
            let g = GridGeometry {
                origin_x: THESIS_MAP_ORIGIN_M.0,
                origin_y: THESIS_MAP_ORIGIN_M.1,
                resolution: res,
                width: (w / res).round() as usize,
                height: (h / res).round() as usize,
            };
            let mut grid = EvidentialGrid::new(g, config.decay.beta);
            let mut t = TaskTimes {
                resolution: res,
                cells: g.len(),
                ..Default::default()
            };
            let (mut scans, mut exports, mut denses) = (0usize, 0usize, 0usize);
            let mut labels = Vec::new();
            let mut ransac_labels = Vec::new();
            let mut measurement = Vec::new();
            for (k, frame) in clouds.iter().enumerate() {
                for (points, origin) in frame {
                    let s = Instant::now();
                    cubic.separate(points, &mut labels);
                    t.ground_cubic_ms += ms(s);
                    let s = Instant::now();
                    ransac.separate(points, &mut ransac_labels);
                    t.ground_ransac_ms += ms(s);
                    let scan = ScanInput {
                        points,
                        labels: &labels,
                        origins: origin,
                        ground_z: config.ground.band.ground_z,
                    };
                    let s = Instant::now();
                    model.measure(&scan, &g, &mut measurement);
                    t.sensor_model_ms += ms(s);
                    let s = Instant::now();
                    grid.fuse(&measurement);
                    t.fusion_ms += ms(s);
                    scans += 1;
                }
                if k % dense_every == dense_every - 1 {
                    // The thesis's dense pass, in place of this cycle's lazy step.
                    let s = Instant::now();
                    grid.decay_dense();
                    grid.decay();
                    t.decay_dense_ms += ms(s);
                    denses += 1;
                } else {
                    let s = Instant::now();
                    grid.decay();
                    t.decay_lazy_ms += ms(s);
                }
                if k % export_every == 0 {
                    let s = Instant::now();
                    std::hint::black_box(grid.to_occupancy_grid());
                    t.get_grid_ms += ms(s);
                    exports += 1;
                }
                progress(
                    &format!("timing: {res} m"),
                    (ri * n + k) as u64 + 1,
                    (RESOLUTIONS.len() * n) as u64,
                );
            }
            let per = |v: f64, c: usize| v / c.max(1) as f64;
            t.ground_cubic_ms = per(t.ground_cubic_ms, scans);
            t.ground_ransac_ms = per(t.ground_ransac_ms, scans);
            t.sensor_model_ms = per(t.sensor_model_ms, scans);
            t.fusion_ms = per(t.fusion_ms, scans);
            t.decay_lazy_ms = per(t.decay_lazy_ms, n - denses);
            t.decay_dense_ms = per(t.decay_dense_ms, denses);
            t.get_grid_ms = per(t.get_grid_ms, exports);
            t.memory_mb = grid.memory_bytes() as f64 / 1e6;
            t
        })
        .collect()
}

/// Runs the measurement and writes `timing.csv` and both figures.
pub fn run(
    scenario: &Scenario,
    config: &PipelineConfig,
    frames: Option<usize>,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let times = measure(scenario, config, frames, progress);
    write_table(out, &times)?;
    out.write("config.ron", &config.to_ron())?;
    write_figures(out, &times)?;
    Ok(report(out, &times))
}

/// `timing.csv`: per resolution each task's mean duration and the map's memory.
fn write_table(out: &OutDir, times: &[TaskTimes]) -> Result<(), EvalError> {
    let rows: Vec<Vec<String>> = times
        .iter()
        .map(|t| {
            vec![
                f(t.resolution, 2),
                t.cells.to_string(),
                f(t.ground_cubic_ms, 4),
                f(t.ground_ransac_ms, 4),
                f(t.ground_ransac_ms - t.ground_cubic_ms, 4),
                f(t.sensor_model_ms, 4),
                f(t.fusion_ms, 4),
                format!("{:.6}", t.decay_lazy_ms),
                f(t.decay_dense_ms, 4),
                f(t.get_grid_ms, 4),
                f(t.memory_mb, 2),
            ]
        })
        .collect();
    out.csv(
        "timing.csv",
        &[
            "resolution_m",
            "cells",
            "ground_cubic_ms",
            "ground_ransac_ms",
            "ransac_extra_ms",
            "sensor_model_ms",
            "fusion_ms",
            "decay_lazy_ms",
            "decay_dense_ms",
            "get_grid_ms",
            "memory_mb",
        ],
        &rows,
    )
}

/// Thesis Figs. 4.14 (cyclic tasks) and 4.15 (sensor tasks) against the resolution.
fn write_figures(out: &OutDir, times: &[TaskTimes]) -> Result<(), EvalError> {
    let curve = |label: &str, i: usize, q: fn(&TaskTimes) -> f64| Series {
        label: label.into(),
        points: times.iter().map(|t| (t.resolution, q(t))).collect(),
        color: PALETTE[i],
        dashed: false,
    };
    let budget = vec![(100.0, "100 ms real-time budget".to_string())];
    write_figure(
        &out.stem("fig4_14_cyclic"),
        (900, 560),
        &LineChart {
            title: "Cyclic tasks, 1 km × 200 m map".into(),
            x_label: "resolution (m)".into(),
            y_label: "mean duration (ms)".into(),
            series: vec![
                curve("decay, lazy (dsgrid)", 0, |t| t.decay_lazy_ms),
                curve("decay, dense pass (thesis)", 1, |t| t.decay_dense_ms),
                curve("get grid (export)", 2, |t| t.get_grid_ms),
            ],
            reference_lines: budget.clone(),
            log_y: true,
            log_x: true,
            ..Default::default()
        },
    )?;
    write_figure(
        &out.stem("fig4_15_sensor"),
        (900, 560),
        &LineChart {
            title: "Sensor tasks per scan (~16,000 points), 1 km × 200 m map".into(),
            x_label: "resolution (m)".into(),
            y_label: "mean duration (ms)".into(),
            series: vec![
                curve("ground separation, cubic", 0, |t| t.ground_cubic_ms),
                curve("ground separation, RANSAC", 1, |t| t.ground_ransac_ms),
                curve("sensor model", 2, |t| t.sensor_model_ms),
                curve("fusion", 3, |t| t.fusion_ms),
            ],
            reference_lines: budget,
            log_y: true,
            log_x: true,
            ..Default::default()
        },
    )?;
    Ok(())
}

/// The report entry: captions from the measured times, the finest resolution's headline.
fn report(out: &OutDir, times: &[TaskTimes]) -> ExperimentReport {
    let fine = times.first().copied().unwrap_or_default();
    let (cyclic, sensor) = (cyclic_caption(times), sensor_caption(times));
    ExperimentReport {
        id: out.id.clone(),
        title: "Timing".into(),
        figures: vec![
            out.figure("fig4_14_cyclic", "Fig. 4.14", &cyclic),
            out.figure("fig4_15_sensor", "Fig. 4.15", &sensor),
        ],
        headline: vec![
            (
                "0.1 m: ground separation cubic / RANSAC per scan, ms".into(),
                format!("{:.3} / {:.3}", fine.ground_cubic_ms, fine.ground_ransac_ms),
            ),
            (
                "0.1 m: sensor model + fusion per scan, ms".into(),
                format!("{:.3} + {:.3}", fine.sensor_model_ms, fine.fusion_ms),
            ),
            (
                "0.1 m: decay lazy / dense per cycle, ms".into(),
                format!("{:.6} / {:.2}", fine.decay_lazy_ms, fine.decay_dense_ms),
            ),
            (
                "0.1 m: get grid (20 M cells), ms".into(),
                f(fine.get_grid_ms, 2),
            ),
            (
                "0.1 m: map memory after the drive, MB".into(),
                f(fine.memory_mb, 1),
            ),
        ],
        notes: vec![],
        claims: Vec::new(),
        skipped: None,
    }
}

/// Fig. 4.14's caption from the run's times: the lazy and dense decay and get grid at the
/// finest and coarsest resolution, and how get grid stands to the 100 ms line.
pub fn cyclic_caption(times: &[TaskTimes]) -> String {
    let (Some(fine), Some(coarse)) = (times.first(), times.last()) else {
        return "Cyclic tasks against resolution (log scale).".into();
    };
    let over: Vec<String> = times
        .iter()
        .filter(|t| t.get_grid_ms >= 100.0)
        .map(|t| format!("{} m", f(t.resolution, 2)))
        .collect();
    let line = if over.is_empty() {
        "under the 100 ms line at every resolution".to_string()
    } else {
        format!("at or over the 100 ms line at {}", over.join(", "))
    };
    format!(
        "Cyclic tasks against resolution (log scale). Lazy decay: {} ms per cycle at {} m, {} ms at {} m; the dense pass (the thesis's method, here over the allocated tiles only): {} ms and {} ms; get grid {} ms and {} ms, {line}.",
        f(fine.decay_lazy_ms, 6),
        f(fine.resolution, 2),
        f(coarse.decay_lazy_ms, 6),
        f(coarse.resolution, 2),
        f(fine.decay_dense_ms, 2),
        f(coarse.decay_dense_ms, 2),
        f(fine.get_grid_ms, 2),
        f(coarse.get_grid_ms, 2),
    )
}

/// Fig. 4.15's caption from the run's times: the sensor model at the finest and coarsest
/// resolution, and the least and most RANSAC adds over the cubic filter (`ransac_extra_ms`).
pub fn sensor_caption(times: &[TaskTimes]) -> String {
    let (Some(fine), Some(coarse)) = (times.first(), times.last()) else {
        return "Sensor tasks per scan against resolution.".into();
    };
    let extra: Vec<f64> = times
        .iter()
        .map(|t| t.ground_ransac_ms - t.ground_cubic_ms)
        .collect();
    let lo = extra.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = extra.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!(
        "Sensor tasks per scan against resolution. The sensor model takes {} ms at {} m and {} ms at {} m; RANSAC takes {}–{} ms more than the cubic filter per scan (ransac_extra_ms in timing.csv).",
        f(fine.sensor_model_ms, 3),
        f(fine.resolution, 2),
        f(coarse.sensor_model_ms, 3),
        f(coarse.resolution, 2),
        f(lo, 3),
        f(hi, 3),
    )
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "timing",
        title: "Timing",
        thesis: "Fig. 4.14, 4.15",
        runs: "urban_static on a 1 km × 200 m map at nine resolutions (20 frames when quick)",
        order: 140,
        run: |ctx: &crate::experiments::Context<'_>| {
            run(&ctx.scenario("urban_static")?, &ctx.config, ctx.frames(20), &ctx.out, ctx.progress)
        },
    }
}
