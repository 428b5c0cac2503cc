//! The fault-tolerant sensor model in 1-D (thesis §2.2.3, Fig. 2.3–2.4, METHOD.md §3.3).
//!
//! A line of 0.1 m cells from 0 to 5 m, a 10 cm obstacle at 2.5 m (cell 25, 2.5–2.6 m),
//! 200 frames. Every frame the whole measurement is shifted by one pose error drawn from
//! N(0, σ): one ground point per cell, five obstacle points. Without the kernel the
//! obstacle's evidence lands wherever the pose error puts it; with the kernel (its σ equal
//! to the pose error's) each point's count is spread over the cells it may belong to.
//!
//! The thesis runs σ = 0.5 m and reads its figure as "a more uniform distribution" with
//! "the obstacle invisible for the first 20 frames". Measured here, per σ ∈ {0.1, 0.25,
//! 0.5} m and model: the first frame from which the true cell stays OCC, the width of the
//! OCC run around it, the false obstacle cells, and the frame-to-frame change of the m(O)
//! profile (lower: steadier, "more uniform").

use dsgrid_fusion::ground::Label;
use dsgrid_fusion::sensor_model::{
    FaultTolerant, FaultTolerantParams, ScanInput, SensorModel, Vlp16Model,
};
use dsgrid_fusion::{CellState, EvidentialGrid, GridGeometry, PipelineConfig};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::output::{f, Claim, ExperimentReport, OutDir};
use crate::plot::{write_panels, HeatMap, LineChart, OffScale, Series, PALETTE};
use crate::verdict::{Effect, Verdict};
use crate::EvalError;

/// Frames of the experiment.
pub const FRAMES: usize = 200;
/// Standard deviation of the per-frame position error in the thesis's figure, metres.
pub const SIGMA: f64 = 0.5;
/// The pose errors swept (the kernel's σ equal to each), metres.
pub const SIGMAS: [f64; 3] = [0.1, 0.25, 0.5];
/// The cell holding the obstacle.
pub const OBSTACLE_CELL: usize = 25;
/// Cells of the line.
pub const CELLS: usize = 50;
/// Seed of the pose errors (the same sequence, scaled, for every σ).
pub const SEED: u64 = 11;

/// m(O) per frame and cell for one model.
pub struct Run {
    /// `occupied[frame][cell]`.
    pub occupied: Vec<Vec<f64>>,
    /// `state[frame][cell]`.
    pub states: Vec<Vec<CellState>>,
}

/// What the report and the tests read of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// First frame from which the true obstacle cell stays OCC to the end (None: never).
    pub settled: Option<usize>,
    /// Mean over frames of the width of the OCC run containing the true cell (0 when the
    /// true cell is not OCC), metres.
    pub occ_width_m: f64,
    /// Mean over frames of OCC cells other than the true one.
    pub false_cells: f64,
    /// Mean over frames of Σ_x |m(O)_k(x) − m(O)_{k−1}(x)|: how much the profile moves.
    pub frame_change: f64,
    /// m(O) of the true cell in the last frame.
    pub final_m_occ: f64,
}

fn geometry() -> GridGeometry {
    GridGeometry {
        origin_x: 0.0,
        origin_y: -0.05,
        resolution: 0.1,
        width: CELLS,
        height: 1,
    }
}

/// Runs one model over `frames` frames, the scene shifted by N(0, `sigma`) per frame.
pub fn simulate(model: &dyn SensorModel, beta: f64, frames: usize, sigma: f64, seed: u64) -> Run {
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
        let bias = sigma * rng.sample::<f64, _>(StandardNormal);
        let mut points = Vec::new();
        let mut labels = Vec::new();
        for c in 0..g.width {
            if c == OBSTACLE_CELL {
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
        .find(|&k| run.states[k][OBSTACLE_CELL] != CellState::Occupied);
    match last_bad {
        None => Some(0),
        Some(k) if k + 1 < n => Some(k + 1),
        _ => None,
    }
}

/// The numbers of one run.
pub fn summarize(run: &Run) -> Summary {
    let n = run.states.len().max(1) as f64;
    let occ = |s: &CellState| *s == CellState::Occupied;
    let width = |r: &[CellState]| -> f64 {
        if !occ(&r[OBSTACLE_CELL]) {
            return 0.0;
        }
        let lo = (0..OBSTACLE_CELL).rev().take_while(|&c| occ(&r[c])).count();
        let hi = (OBSTACLE_CELL + 1..r.len())
            .take_while(|&c| occ(&r[c]))
            .count();
        0.1 * (lo + hi + 1) as f64
    };
    let frame_change = run
        .occupied
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(&w[1])
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>()
        })
        .sum::<f64>()
        / (run.occupied.len().saturating_sub(1).max(1)) as f64;
    Summary {
        settled: settled_frame(run),
        occ_width_m: run.states.iter().map(|r| width(r)).sum::<f64>() / n,
        false_cells: run
            .states
            .iter()
            .map(|r| {
                r.iter()
                    .enumerate()
                    .filter(|(c, s)| *c != OBSTACLE_CELL && occ(s))
                    .count()
            })
            .sum::<usize>() as f64
            / n,
        frame_change,
        final_m_occ: run.occupied.last().map_or(0.0, |v| v[OBSTACLE_CELL]),
    }
}

fn settled_text(s: Option<usize>) -> String {
    s.map_or("never".to_string(), |k| k.to_string())
}

/// The two models of one σ.
fn models(config: &PipelineConfig, sigma: f64) -> (Vlp16Model, FaultTolerant) {
    (
        Vlp16Model {
            params: config.sensor_model,
        },
        FaultTolerant {
            model: config.sensor_model,
            params: FaultTolerantParams {
                sigma,
                heading_sigma_deg: 0.0,
                radius_sigmas: config.fault_tolerant.radius_sigmas,
            },
        },
    )
}

/// Runs both models at every σ and writes heat maps (σ = 0.5 m), the sweep figure, CSVs
/// and the claims.
pub fn run(
    config: &PipelineConfig,
    frames: usize,
    out: &OutDir,
) -> Result<ExperimentReport, EvalError> {
    let (summaries, figure_runs) = sweep(config, frames);
    write_maps(out, &figure_runs, frames)?;
    write_summary(out, &summaries)?;
    write_sweep(out, &summaries, frames)?;
    out.write("config.ron", &config.to_ron())?;
    Ok(report(out, config, &summaries))
}

/// The two models.
const NAMES: [&str; 2] = ["plain", "fault_tolerant"];

/// Both models at every σ of [`SIGMAS`]: the summaries, and the runs at [`SIGMA`] (the
/// figure's).
fn sweep(config: &PipelineConfig, frames: usize) -> (Vec<(f64, [Summary; 2])>, Vec<Run>) {
    let beta = config.decay.beta;
    let mut summaries = Vec::new();
    let mut figure_runs = Vec::new();
    for sigma in SIGMAS {
        let (plain, ft) = models(config, sigma);
        let runs = [
            simulate(&plain, beta, frames, sigma, SEED),
            simulate(&ft, beta, frames, sigma, SEED),
        ];
        summaries.push((sigma, [summarize(&runs[0]), summarize(&runs[1])]));
        if sigma == SIGMA {
            figure_runs = runs.into_iter().collect();
        }
    }
    (summaries, figure_runs)
}

/// Per model at σ = [`SIGMA`]: m(O) over (frame, x) as CSV, and the figure of it and of the
/// OCC cells.
fn write_maps(out: &OutDir, figure_runs: &[Run], frames: usize) -> Result<(), EvalError> {
    let names = NAMES;
    let mut maps = Vec::new();
    for (run, name) in figure_runs.iter().zip(names) {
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
            .chain((0..CELLS).map(|c| format!("m_occ_x{:.2}_m", 0.05 + 0.1 * c as f64)))
            .collect();
        out.csv(
            &format!("m_occupied_{name}.csv"),
            &header.iter().map(String::as_str).collect::<Vec<_>>(),
            &rows,
        )?;
        let transpose = |v: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            (0..CELLS)
                .map(|c| v.iter().map(|r| r[c]).collect())
                .collect()
        };
        maps.push(HeatMap {
            title: format!("m(O), {name}, σ = {SIGMA} m"),
            x_label: "frame".into(),
            y_label: "x (m)".into(),
            x_range: (0.0, frames as f64),
            y_range: (0.0, 5.0),
            values: transpose(&run.occupied),
            value_range: (0.0, 1.0),
            value_label: "m(O)".into(),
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
            value_label: "1: OCC, 0: not".into(),
        });
    }
    write_panels(&out.stem("fault_tolerant"), &maps, 2, (560, 420))
}

/// `summary.csv`: per σ and model.
fn write_summary(out: &OutDir, summaries: &[(f64, [Summary; 2])]) -> Result<(), EvalError> {
    let names = NAMES;
    let mut rows = Vec::new();
    for (sigma, s) in summaries {
        for (m, name) in s.iter().zip(names) {
            rows.push(vec![
                f(*sigma, 2),
                name.to_string(),
                settled_text(m.settled),
                f(m.occ_width_m, 3),
                f(m.false_cells, 3),
                f(m.frame_change, 4),
                f(m.final_m_occ, 4),
            ]);
        }
    }
    out.csv(
        "summary.csv",
        &[
            "sigma_m",
            "model",
            "settled_frame",
            "mean_occ_width_m",
            "mean_false_obstacle_cells",
            "mean_frame_change_m_occ",
            "final_m_occ_true_cell",
        ],
        &rows,
    )
}

/// The sweep figure: settled frame, OCC width, false cells and frame-to-frame change against
/// σ, as markers; a model that never settles is a labelled triangle at the top edge.
fn write_sweep(
    out: &OutDir,
    summaries: &[(f64, [Summary; 2])],
    frames: usize,
) -> Result<(), EvalError> {
    let names = NAMES;
    // A measure that is None (never settled) has no point: it is drawn off scale.
    let series = |q: &dyn Fn(&Summary) -> Option<f64>| -> Vec<Series> {
        names
            .iter()
            .enumerate()
            .map(|(m, name)| Series {
                label: (*name).into(),
                points: summaries
                    .iter()
                    .filter_map(|(s, v)| q(&v[m]).map(|y| (*s, y)))
                    .collect(),
                color: PALETTE[m],
                dashed: false,
            })
            .collect()
    };
    let never: Vec<OffScale> = summaries
        .iter()
        .flat_map(|(s, v)| {
            names
                .iter()
                .enumerate()
                .filter(move |(m, _)| v[*m].settled.is_none())
                .map(move |(m, name)| OffScale {
                    x: *s,
                    label: format!("{name}, σ = {s} m: never settles in {frames} frames"),
                    color: PALETTE[m],
                })
        })
        .collect();
    let charts = [
        LineChart {
            title: "frame from which 2.5 m stays OCC".into(),
            x_label: "σ (m)".into(),
            y_label: "frame".into(),
            series: series(&|s| s.settled.map(|k| k as f64)),
            markers: true,
            off_scale: never,
            ..Default::default()
        },
        LineChart {
            title: "OCC width around 2.5 m".into(),
            x_label: "σ (m)".into(),
            y_label: "m".into(),
            series: series(&|s| Some(s.occ_width_m)),
            markers: true,
            ..Default::default()
        },
        LineChart {
            title: "false obstacle cells per frame".into(),
            x_label: "σ (m)".into(),
            y_label: "cells".into(),
            series: series(&|s| Some(s.false_cells)),
            markers: true,
            ..Default::default()
        },
        LineChart {
            title: "frame-to-frame change of m(O)".into(),
            x_label: "σ (m)".into(),
            y_label: "Σ|Δm(O)|".into(),
            series: series(&|s| Some(s.frame_change)),
            markers: true,
            ..Default::default()
        },
    ];
    write_panels(&out.stem("sigma_sweep"), &charts, 2, (560, 380))
}

/// The report entry: captions, headline numbers, the claims.
fn report(
    out: &OutDir,
    config: &PipelineConfig,
    summaries: &[(f64, [Summary; 2])],
) -> ExperimentReport {
    let names = NAMES;
    let thesis = summaries
        .iter()
        .find(|(s, _)| *s == SIGMA)
        .map(|(_, v)| *v)
        .expect("SIGMAS holds SIGMA");
    let [plain, ft] = thesis;
    let caption = format!(
        "m(O) over (frame, x) and the OCC cells at σ = {SIGMA} m, without (top) and with (bottom) the kernel. Without it the true cell at 2.5 m settles OCC at frame {}, the OCC run around it is {:.2} m wide on average and {:.1} other cells are OCC per frame; with it it settles at frame {}, {:.2} m wide, {:.1} false cells; the m(O) profile changes by {:.3} vs {:.3} per frame.",
        settled_text(plain.settled),
        plain.occ_width_m,
        plain.false_cells,
        settled_text(ft.settled),
        ft.occ_width_m,
        ft.false_cells,
        plain.frame_change,
        ft.frame_change
    );
    let sweep = summaries
        .iter()
        .map(|(s, v)| {
            format!(
                "σ = {s} m: settles at {} / {}, {:.1} / {:.1} false cells",
                settled_text(v[0].settled),
                settled_text(v[1].settled),
                v[0].false_cells,
                v[1].false_cells
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let mut headline = Vec::new();
    for (sigma, v) in summaries {
        for (m, name) in v.iter().zip(names) {
            headline.push((
                format!("σ = {sigma} m, {name}: frame from which 2.5 m stays OCC"),
                settled_text(m.settled),
            ));
            headline.push((
                format!("σ = {sigma} m, {name}: mean OCC width around 2.5 m, m"),
                f(m.occ_width_m, 2),
            ));
            headline.push((
                format!("σ = {sigma} m, {name}: mean false obstacle cells"),
                f(m.false_cells, 2),
            ));
        }
    }
    ExperimentReport {
        id: out.id.clone(),
        title: "Fault-tolerant sensor model (1-D)".into(),
        figures: vec![
            out.figure("fault_tolerant", "Fig. 2.3, 2.4", &caption),
            out.figure(
                "sigma_sweep",
                "—",
                &format!("The same experiment at each pose error σ, the kernel's σ equal to it, plain vs fault-tolerant: {sweep}."),
            ),
        ],
        headline,
        notes: vec![format!(
            "The fault-tolerant measurement is the Dempster combination of a cell's fractional obstacle and ground support (METHOD.md §3.3); the kernel radius is {} σ.",
            config.fault_tolerant.radius_sigmas
        )],
        claims: claims(summaries),
        skipped: None,
    }
}

/// The thesis's "~20 frames", read as 20 ± 5: the true cell settles OCC within 15–25
/// frames.
pub const THESIS_DELAY: (usize, usize) = (15, 25);

/// The share by which the fault-tolerant model must lower the frame-to-frame change of the
/// m(O) profile, and the false OCC cells, for "more uniform" (10 %).
pub const UNIFORM_MARGIN: f64 = 0.1;

/// The thesis's two readings of Fig. 2.3/2.4, checked at σ = 0.5 m; the σ dependence of
/// the delay stated from the sweep.
pub fn claims(summaries: &[(f64, [Summary; 2])]) -> Vec<Claim> {
    let Some((_, [plain, ft])) = summaries.iter().find(|(s, _)| *s == SIGMA) else {
        return Vec::new();
    };
    let delayed = ft
        .settled
        .is_some_and(|k| (THESIS_DELAY.0..=THESIS_DELAY.1).contains(&k));
    let later = matches!((plain.settled, ft.settled), (Some(p), Some(q)) if q > p);
    // Partly: delayed against the plain model, but not by about 20 frames.
    let delay_verdict = if delayed {
        Verdict::Holds
    } else if later {
        Verdict::Partly
    } else {
        Verdict::DoesNotHold
    };
    let steadier = Effect::lower(ft.frame_change, plain.frame_change, UNIFORM_MARGIN);
    let fewer_false = Effect::lower(ft.false_cells, plain.false_cells, UNIFORM_MARGIN);
    let uniform_verdict = Verdict::all(&[steadier.verdict(), fewer_false.verdict()]);
    let by_sigma = summaries
        .iter()
        .map(|(s, v)| format!("{} at σ = {s} m", settled_text(v[1].settled)))
        .collect::<Vec<_>>()
        .join(", ");
    vec![
        Claim {
            claim: "with the fault-tolerant model the obstacle appears after ~20 frames".into(),
            figure: "Fig. 2.4".into(),
            measured: format!(
                "at σ = {SIGMA} m the cell at 2.5 m settles OCC at frame {} (plain: {}; ~20 read as {}–{}); by σ: {by_sigma}",
                settled_text(ft.settled),
                settled_text(plain.settled),
                THESIS_DELAY.0,
                THESIS_DELAY.1
            ),
            verdict: delay_verdict, effects: Vec::new(), },
        Claim {
            claim: "the fault-tolerant model gives a more uniform distribution".into(),
            figure: "Fig. 2.3".into(),
            measured: format!(
                "m(O) profile changes by {:.3} per frame (plain {:.3}: {}); {:.1} false OCC cells per frame (plain {:.1}: {}); OCC run {:.2} m wide (plain {:.2} m)",
                ft.frame_change,
                plain.frame_change,
                steadier.describe_share(),
                ft.false_cells,
                plain.false_cells,
                fewer_false.describe_share(),
                ft.occ_width_m,
                plain.occ_width_m
            ),
            verdict: uniform_verdict, effects: Vec::new(), },
    ]
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "fault_tolerant",
        title: "The fault-tolerant model in 1-D",
        thesis: "Fig. 2.3, 2.4",
        runs: "the 1-D grid of METHOD.md §3.3 at three pose errors (60 frames when quick)",
        order: 30,
        run: |ctx: &crate::experiments::Context<'_>| {
            run(&ctx.config, if ctx.quick { 60 } else { FRAMES }, &ctx.out)
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(settled: Option<usize>, frame_change: f64, false_cells: f64) -> Summary {
        Summary {
            settled,
            occ_width_m: 1.0,
            false_cells,
            frame_change,
            final_m_occ: 0.9,
        }
    }

    fn verdicts(plain: Summary, ft: Summary) -> (Verdict, Verdict) {
        let c = claims(&[(SIGMA, [plain, ft])]);
        (c[0].verdict, c[1].verdict)
    }

    #[test]
    fn the_delay_and_uniformity_rules_fail_where_they_must() {
        let plain = summary(Some(5), 1.0, 20.0);
        // Settles at 20 (in 15–25), steadier and fewer false cells by more than 10 %.
        assert_eq!(
            verdicts(plain, summary(Some(20), 0.8, 15.0)),
            (Verdict::Holds, Verdict::Holds)
        );
        // Settles at 40: later than plain but not ~20; 5 % steadier (within the margin: no
        // different) and 50 % more false cells: more uniform nowhere, so it does not hold.
        assert_eq!(
            verdicts(plain, summary(Some(40), 0.95, 30.0)),
            (Verdict::Partly, Verdict::DoesNotHold)
        );
        // Steadier by a fifth, as many false cells: partly.
        assert_eq!(
            verdicts(plain, summary(Some(20), 0.8, 20.0)).1,
            Verdict::Partly
        );
        // Never settles; less steady and more false cells beyond the margin.
        assert_eq!(
            verdicts(plain, summary(None, 1.2, 30.0)),
            (Verdict::DoesNotHold, Verdict::DoesNotHold)
        );
        // No σ = SIGMA in the sweep: no claim either way.
        assert!(claims(&[(0.1, [plain, plain])]).is_empty());
    }
}
