//! The experiments of METHOD.md §5, each a function from scenario + config to a result that
//! writes its own folder (resolved config, CSVs with units in the column names, PNG and SVG
//! figures) and returns what the report shows.

pub mod ablation;
pub mod calibration;
pub mod cross_punishment;
pub mod curves;
pub mod fault_tolerant;
pub mod mapping;
pub mod odometry;
pub mod pose_error;
pub mod roll_turn;
pub mod timing;
pub mod tracking;

use std::path::Path;

use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Simulator;
use rayon::prelude::*;

use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::{scenarios, simulation, EvalError};

/// Experiment ids in report order.
pub const IDS: [&str; 15] = [
    "simulation",
    "urban_static",
    "roll_turn",
    "fault_tolerant",
    "pose_error",
    "calibration",
    "odometry",
    "alpha_md",
    "beam_spacing",
    "moving_box",
    "pedestrians",
    "step_response",
    "cross_punishment",
    "particle_sweep",
    "timing",
];

/// Experiments that measure wall time: run alone, after the others.
const TIMED: [&str; 2] = ["particle_sweep", "timing"];

/// Options shared by all experiments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Shorten every run to a smoke test.
    pub quick: bool,
    /// Pipeline parameters.
    pub config: PipelineConfig,
}

fn bundled(name: &str) -> Result<dsgrid_sim::Scenario, EvalError> {
    match scenarios::bundled(name) {
        Some(s) => Ok(s?),
        None => Err(EvalError::UnknownExperiment(name.to_string())),
    }
}

/// Runs one experiment by id into `root/<id>`.
pub fn run_one(
    id: &str,
    root: &Path,
    opts: &Options,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    if !IDS.contains(&id) {
        return Err(EvalError::UnknownExperiment(id.to_string()));
    }
    let out = OutDir::new(root, id)?;
    let frames = |quick: usize| opts.quick.then_some(quick);
    // Quick runs track with at most 20,000 particles.
    let tracker = |id: &str| -> Result<tracking::TrackingConfig, EvalError> {
        let mut tc = tracking::TrackingConfig::bundled(id)?;
        if opts.quick {
            tc.hbof.particles = tc.hbof.particles.min(20_000);
        }
        Ok(tc)
    };
    match id {
        "simulation" => simulation_experiment(&out, opts.quick, progress),
        "urban_static" => {
            let scenario = bundled("urban_static")?;
            let sim = Simulator::new(&scenario);
            let geometry = mapping::scene_geometry(
                &sim,
                opts.config.grid.resolution,
                mapping::margin::URBAN_STATIC,
            );
            let n = if opts.quick { 30 } else { sim.frame_count() };
            let setup = mapping::MappingSetup {
                scenario,
                config: opts.config,
                geometry,
                frames: Some(n),
                render_frames: vec![n / 4, n / 2, 3 * n / 4, n - 1],
                gif_every: if opts.quick { 3 } else { 5 },
                poses: Default::default(),
                export_maps: false,
                ablation: true,
            };
            Ok(mapping::run(&setup, &out, progress, None)?.0)
        }
        "roll_turn" => roll_turn::run(
            &bundled("roll_turn")?,
            &opts.config,
            frames(40),
            &out,
            progress,
        ),
        "fault_tolerant" => fault_tolerant::run(
            &opts.config,
            if opts.quick {
                60
            } else {
                fault_tolerant::FRAMES
            },
            &out,
        ),
        "pose_error" => pose_error::run(
            &bundled("pose_error")?,
            &opts.config,
            frames(20),
            &out,
            progress,
        ),
        "calibration" => calibration::run(
            &bundled("calibration")?,
            &bundled("urban_static")?,
            &opts.config,
            if opts.quick {
                (10, 2.0)
            } else {
                (calibration::RUNS, calibration::MAP_SECONDS)
            },
            &out,
            progress,
        ),
        "odometry" => odometry::run(
            &[bundled("urban_static")?, bundled("roll_turn")?],
            &opts.config,
            frames(30),
            &out,
            progress,
        ),
        "alpha_md" => curves::alpha_md_experiment(&opts.config, &out),
        "beam_spacing" => curves::beam_spacing_experiment(&out),
        "timing" => timing::run(
            &bundled("urban_static")?,
            &opts.config,
            frames(20),
            &out,
            progress,
        ),
        "moving_box" => tracking::moving_box(
            &bundled("moving_box")?,
            &opts.config,
            &tracker("moving_box")?,
            frames(40),
            &out,
            progress,
        ),
        "pedestrians" => tracking::pedestrians(
            &bundled("pedestrians")?,
            &opts.config,
            &tracker("pedestrians")?,
            frames(30),
            &out,
            progress,
        ),
        "step_response" => {
            let tc = tracker("step_response")?;
            let runs = if opts.quick { 4 } else { tc.runs };
            tracking::step_response(
                &bundled("step_response")?,
                &opts.config,
                &tc,
                runs,
                &out,
                progress,
            )
        }
        "cross_punishment" => {
            let tc = tracker("step_response")?;
            let (runs, cap) = if opts.quick {
                (2, 10_000)
            } else {
                (tc.runs, usize::MAX)
            };
            cross_punishment::run(
                &bundled("crossing")?,
                &opts.config,
                &tc,
                (runs, cap),
                &out,
                progress,
            )
        }
        "particle_sweep" => {
            let tc = tracker("pedestrians")?;
            let counts = if opts.quick {
                vec![2_000, 10_000]
            } else {
                tc.particle_sweep.clone()
            };
            tracking::particle_sweep(
                &bundled("pedestrians")?,
                &opts.config,
                &tc,
                &counts,
                frames(20),
                &out,
                progress,
            )
        }
        other => Err(EvalError::UnknownExperiment(other.to_string())),
    }
}

/// Runs the experiments `ids` (report order kept): the independent ones in parallel, the
/// timed ones (timing, particle_sweep) alone afterwards so nothing disturbs their clocks.
pub fn run_all(
    ids: &[&str],
    root: &Path,
    opts: &Options,
    progress: Progress<'_>,
) -> Result<Vec<ExperimentReport>, EvalError> {
    let (timed, parallel): (Vec<&str>, Vec<&str>) = ids.iter().partition(|id| TIMED.contains(id));
    let mut reports: Vec<ExperimentReport> = parallel
        .par_iter()
        .map(|id| run_one(id, root, opts, progress))
        .collect::<Result<_, _>>()?;
    for id in timed {
        reports.push(run_one(id, root, opts, progress)?);
    }
    reports.sort_by_key(|r| IDS.iter().position(|i| *i == r.id).unwrap_or(usize::MAX));
    Ok(reports)
}

fn simulation_experiment(
    out: &OutDir,
    quick: bool,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let mut rows = Vec::new();
    for (name, _) in scenarios::BUNDLED {
        let s = bundled(name)?;
        let n = if quick {
            20usize.min(s.frame_count())
        } else {
            s.frame_count()
        };
        let done = std::sync::atomic::AtomicU64::new(0);
        rows.push(simulation::summarize(&s, Some(n), &|| {
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(&format!("simulate {name}"), k, n as u64);
        }));
    }
    simulation::write_summaries(&out.root.join(&out.id), &rows)?;
    let mut headline = Vec::new();
    for r in &rows {
        headline.push((
            format!("{}: ms per two-sensor frame (× real time)", r.scenario),
            format!(
                "{} ({})",
                f(r.mean_ms_per_frame, 2),
                f(r.real_time_factor, 1)
            ),
        ));
    }
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Simulation at full VLP-16 resolution".into(),
        figures: vec![],
        headline,
        notes: vec!["Frames, points per scan and simulation time per frame of every bundled scenario: simulation/summary.csv.".into()],
        claims: Vec::new(),
    })
}
