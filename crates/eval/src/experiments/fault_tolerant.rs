//! The fault-tolerant sensor model in 1-D (thesis §2.2.3, Fig. 2.3–2.4, SPEC §3.3).
//!
//! A line of 0.1 m cells from 0 to 5 m, a 10 cm obstacle at 2.5 m, 200 frames. Every frame
//! the whole measurement is shifted by one pose error drawn from N(0, 0.5 m): one ground
//! point per cell, five obstacle points. Without the kernel the obstacle's evidence lands
//! wherever the pose error puts it; with the kernel (σ = 0.5 m) each point's count is spread
//! over the cells it may belong to, so evidence accumulates at the true position, slowly.

use dsgrid_fusion::ground::Label;
use dsgrid_fusion::sensor_model::{
    FaultTolerant, FaultTolerantParams, ScanInput, SensorModel, Vlp16Model,
};
use dsgrid_fusion::{CellState, EvidentialGrid, GridGeometry, PipelineConfig};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::output::{f, ExperimentReport, OutDir};
use crate::plot::{write_panels, HeatMap};
use crate::EvalError;

/// Frames of the experiment.
pub const FRAMES: usize = 200;
/// Standard deviation of the per-frame position error, metres.
pub const SIGMA: f64 = 0.5;

/// m(O) per frame and cell for one model.
pub struct Run {
    /// `occupied[frame][cell]`.
    pub occupied: Vec<Vec<f64>>,
    /// `state[frame][cell]`.
    pub states: Vec<Vec<CellState>>,
}

fn geometry() -> GridGeometry {
    GridGeometry {
        origin_x: 0.0,
        origin_y: -0.05,
        resolution: 0.1,
        width: 50,
        height: 1,
    }
}

/// Runs one model over `frames` frames with the shared seed.
pub fn simulate(model: &dyn SensorModel, beta: f64, frames: usize, seed: u64) -> Run {
    let g = geometry();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut grid = EvidentialGrid::new(g, beta);
    let mut run = Run {
        occupied: Vec::new(),
        states: Vec::new(),
    };
    let origin = [Point3::new(0.0f32, 0.0, 1.9)];
    let mut out = Vec::new();
    for _ in 0..frames {
        let bias = SIGMA * rng.sample::<f64, _>(StandardNormal);
        let mut points = Vec::new();
        let mut labels = Vec::new();
        for c in 0..g.width {
            if c == 25 {
                continue;
            }
            points.push(Point3::new((0.05 + 0.1 * c as f64 + bias) as f32, 0.0, 0.0));
            labels.push(Label::Ground);
        }
        for k in 0..5 {
            points.push(Point3::new(
                (2.51 + 0.02 * k as f64 + bias) as f32,
                0.0,
                0.5,
            ));
            labels.push(Label::Obstacle);
        }
        let scan = ScanInput {
            points: &points,
            labels: &labels,
            origins: &origin,
            ground_z: 0.0,
        };
        model.measure(&scan, &g, &mut out);
        grid.fuse(&out);
        grid.decay();
        run.occupied
            .push((0..g.width).map(|i| grid.mass_at(i).occupied).collect());
        run.states
            .push((0..g.width).map(|i| grid.state_at(i)).collect());
    }
    run
}

/// First frame from which the true obstacle cell stays OCC to the end (None: never).
pub fn settled_frame(run: &Run) -> Option<usize> {
    let n = run.states.len();
    let last_bad = (0..n)
        .rev()
        .find(|&k| run.states[k][25] != CellState::Occupied);
    match last_bad {
        None => Some(0),
        Some(k) if k + 1 < n => Some(k + 1),
        _ => None,
    }
}

/// Runs both models and writes heat maps, CSVs and the delay.
pub fn run(
    config: &PipelineConfig,
    frames: usize,
    out: &OutDir,
) -> Result<ExperimentReport, EvalError> {
    let plain = Vlp16Model {
        params: config.sensor_model,
    };
    let ft = FaultTolerant {
        params: FaultTolerantParams {
            model: config.sensor_model,
            sigma: SIGMA,
            radius_sigmas: 3.0,
        },
    };
    let beta = config.decay.beta;
    let runs = [
        simulate(&plain, beta, frames, 11),
        simulate(&ft, beta, frames, 11),
    ];
    let names = ["plain", "fault_tolerant"];
    let mut maps = Vec::new();
    for (run, name) in runs.iter().zip(names) {
        let rows: Vec<Vec<String>> = run
            .occupied
            .iter()
            .enumerate()
            .map(|(k, row)| {
                std::iter::once(k.to_string())
                    .chain(row.iter().map(|v| f(*v, 5)))
                    .collect()
            })
            .collect();
        let header: Vec<String> = std::iter::once("frame".to_string())
            .chain((0..50).map(|c| format!("m_occ_x{:.2}_m", 0.05 + 0.1 * c as f64)))
            .collect();
        out.csv(
            &format!("m_occupied_{name}.csv"),
            &header.iter().map(String::as_str).collect::<Vec<_>>(),
            &rows,
        )?;
        let transpose = |v: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            (0..50).map(|c| v.iter().map(|r| r[c]).collect()).collect()
        };
        maps.push(HeatMap {
            title: format!("m(O), {name}"),
            x_label: "frame".into(),
            y_label: "x (m)".into(),
            x_range: (0.0, frames as f64),
            y_range: (0.0, 5.0),
            values: transpose(&run.occupied),
            value_range: (0.0, 1.0),
        });
        let occ: Vec<Vec<f64>> = run
            .states
            .iter()
            .map(|r| {
                r.iter()
                    .map(|s| f64::from(u8::from(*s == CellState::Occupied)))
                    .collect()
            })
            .collect();
        maps.push(HeatMap {
            title: format!("obstacle cells (OCC), {name}"),
            x_label: "frame".into(),
            y_label: "x (m)".into(),
            x_range: (0.0, frames as f64),
            y_range: (0.0, 5.0),
            values: transpose(&occ),
            value_range: (0.0, 1.0),
        });
    }
    write_panels(&out.stem("fault_tolerant"), &maps, 2, (560, 420))?;
    let false_occ = |run: &Run| {
        run.states
            .iter()
            .map(|r| {
                r.iter()
                    .enumerate()
                    .filter(|(c, s)| *c != 25 && **s == CellState::Occupied)
                    .count()
            })
            .sum::<usize>() as f64
            / run.states.len().max(1) as f64
    };
    let delay = |run: &Run| settled_frame(run).map_or("never".to_string(), |k| k.to_string());
    out.csv(
        "summary.csv",
        &[
            "model",
            "settled_frame",
            "mean_false_obstacle_cells",
            "final_m_occ_true_cell",
        ],
        &runs
            .iter()
            .zip(names)
            .map(|(r, n)| {
                vec![
                    n.to_string(),
                    delay(r),
                    f(false_occ(r), 3),
                    f(r.occupied.last().map_or(0.0, |v| v[25]), 4),
                ]
            })
            .collect::<Vec<_>>(),
    )?;
    out.write("config.ron", &config.to_ron())?;
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Fault-tolerant sensor model (1-D)".into(),
        figures: vec![out.figure(
            "fault_tolerant",
            "Fig. 2.3, 2.4",
            "m(O) over (frame, x) and the OCC cells, without (top) and with (bottom) the kernel: without it the obstacle smears over ±1 m; with it evidence builds at 2.5 m after a delay.",
        )],
        headline: vec![
            ("plain: frame from which the obstacle stays OCC".into(), delay(&runs[0])),
            ("fault-tolerant: frame from which the obstacle stays OCC".into(), delay(&runs[1])),
            ("plain: mean false obstacle cells".into(), f(false_occ(&runs[0]), 2)),
            ("fault-tolerant: mean false obstacle cells".into(), f(false_occ(&runs[1]), 2)),
        ],
        notes: vec!["The thesis observes a ~20-frame delay with the fault-tolerant model.".into()],
    })
}
