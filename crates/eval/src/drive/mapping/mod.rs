//! Static mapping comparison (thesis §4.1, Fig. 4.3): one drive, five algorithms fed from
//! the same cubic-filtered points — DS with α_MD `mean`, DS with α_MD `per_point`, the
//! Z-difference detector, the Bayesian log-odds grid and the same grid clearing every
//! beam's path as OctoMap does — scored per frame against the thesis-style truth
//! (noise-free ideal fusion) and the analytic truth (scene geometry).

mod export;
mod maps;
mod setup;
mod tables;

pub use export::export_maps;
pub use maps::occupancy_values;
pub use setup::{
    check_budget, margin, scene_geometry, window_geometry, MappingResult, MappingSetup, ALGORITHMS,
    ALGORITHM_COUNT, BYTES_PER_CELL, OCTOMAP_STAGE, TRUTHS,
};
pub use tables::{claims, MAPPING_MARGIN};

use dsgrid_fusion::{CellState, PipelineConfig};
use dsgrid_sim::Simulator;

use crate::cost::Meter;
use crate::metrics::Confusion;
use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::render;
use crate::truth::{analytic, analytic_static, IdealFusion};
use crate::{bridge, EvalError};

use export::{export_frame, render_frame};
#[cfg(test)]
use maps::log_odds_value;
use maps::Maps;
use tables::{figures, write_tables};

/// Runs the comparison and writes its folder: `confusion.csv`, `summary.csv`, the four
/// panels of Fig. 4.3 per truth, map renderings, `config.ron`, `scenario.ron`.
/// With `bag`, every frame and, once per [`crate::bag_sink::MAP_PERIOD_S`], every
/// algorithm's map and the DS grid's cells go into it too.
pub fn run(
    setup: &MappingSetup,
    out: &OutDir,
    progress: Progress<'_>,
    mut bag: Option<&mut crate::bag_sink::RunBag>,
    meter: &Meter,
) -> Result<(ExperimentReport, MappingResult), EvalError> {
    check_budget(&setup.geometry, Some(&setup.config.ground.band))?;
    let follow = setup.config.grid.follow();
    if follow.is_some() && setup.ablation {
        return Err(EvalError::Fusion(dsgrid_fusion::FusionError::Config {
            file: "the pipeline config".into(),
            field: "grid.follow_vehicle".into(),
            message: "the DS-against-Bayes ablation runs on a fixed grid: set it to false".into(),
        }));
    }
    let sim = Simulator::new(&setup.scenario);
    let mut g = setup.geometry;
    let n = setup
        .frames
        .map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let mut config = setup.config;
    config.ground.method = dsgrid_fusion::ground::GroundMethod::Cubic;
    let mut maps = Maps::new(&config, g);
    let band = config.ground.band;
    let mut ideal = IdealFusion::new(&setup.scenario, &config, g);
    let mut static_truth = analytic_static(&sim, &band, &g);
    let mut result = MappingResult {
        times: Vec::new(),
        confusion: Vec::new(),
        cell_area: g.cell_area(),
    };
    let mut gif = Vec::new();
    let mut ablation = setup
        .ablation
        .then(|| crate::drive::ablation::Ablation::new(&config, g));
    let mut source = setup.poses.source();
    let mut pose_sse = 0.0;
    for k in 0..n {
        let (frame, clouds, pose) = meter.phase("simulate", || {
            let frame = sim.frame(k);
            let pose = source.pose(&frame);
            // The estimate keeps the simulator's own placement (each scan's estimated
            // sensor pose, bit for bit what every experiment's CSVs were made with);
            // another source places the scans through the mounts.
            let placed = match setup.poses {
                crate::poses::PoseChoice::Estimate => bridge::estimated_scans(&frame),
                _ => crate::poses::scans_with_pose(&frame, &pose),
            };
            let clouds = bridge::self_filtered(placed, &config.self_filter);
            (frame, clouds, pose)
        });
        pose_sse +=
            f64::from((pose.translation.vector - frame.ego_true.translation.vector).norm_squared());
        if let Some([dx, dy]) = follow {
            // Every map and both truths on the window centred at the mapping pose.
            meter.phase("truth", || {
                let at = pose.transform_point(&nalgebra::Point3::new(dx as f32, dy as f32, 0.0));
                let (x, y) = (f64::from(at.x), f64::from(at.y));
                maps.follow(x, y);
                ideal.follow(x, y);
                if maps.g != g {
                    g = maps.g;
                    static_truth = analytic_static(&sim, &band, &g);
                }
            });
        }
        let states = meter.phase("fuse", || maps.add_frame(&clouds, ablation.as_mut(), meter));
        let truths = meter.phase("truth", || {
            [
                ideal.step(k),
                analytic(&sim, &static_truth, &band, &g, frame.time),
            ]
        });
        meter.phase("score", || {
            result.times.push(frame.time);
            result.confusion.push(confusion(&truths, &states));
            if let Some(a) = ablation.as_mut() {
                let shared = crate::drive::ablation::Shared {
                    ds: maps.ds_mean.grid(),
                    ds_states: &states[0],
                    log_odds: &states[3],
                    octomap: &states[4],
                };
                a.score(&shared, &truths[1], frame.time);
            }
        });
        meter.phase("write", || {
            export_frame(
                setup,
                out,
                &maps,
                &states,
                bag.as_deref_mut(),
                &frame,
                (k, n),
            )
        })?;
        meter.phase("draw", || {
            render_frame(setup, out, &maps, &clouds, &frame, k, &mut gif)
        })?;
        progress(&setup.scenario.name, k as u64 + 1, n as u64);
    }
    let pose_rms = (pose_sse / n.max(1) as f64).sqrt();
    let report = finish(
        setup,
        out,
        meter,
        (&config, &result),
        &gif,
        ablation.as_ref(),
        pose_rms,
    )?;
    Ok((report, result))
}

/// After the last frame: the animation, the resolved config and scenario, the tables,
/// the figures and the ablation's, and the poses' error in the headline.
fn finish(
    setup: &MappingSetup,
    out: &OutDir,
    meter: &Meter,
    (config, result): (&PipelineConfig, &MappingResult),
    gif: &[render::Image],
    ablation: Option<&crate::drive::ablation::Ablation>,
    pose_rms: f64,
) -> Result<ExperimentReport, EvalError> {
    if !gif.is_empty() {
        meter.phase("draw", || {
            render::write_gif(&out.path("run.gif"), gif, 100 * setup.gif_every as u32)
        })?;
    }
    meter.phase("write", || -> Result<(), EvalError> {
        out.write("config.ron", &config.to_ron())?;
        out.write("scenario.ron", &setup.scenario.to_ron())?;
        write_tables(result, out)
    })?;
    let mut report = meter.phase("draw", || figures(setup, result, out))?;
    if let Some(a) = ablation {
        let extra = meter.phase("draw", || a.write(out))?;
        report.figures.extend(extra.figure);
        report.headline.extend(extra.headline);
        report.notes.extend(extra.notes);
        report.claims.extend(extra.claims);
    }
    report.headline.push((
        format!(
            "poses ({}): RMS position error against the truth, m",
            setup.poses.name()
        ),
        f(pose_rms, 3),
    ));
    Ok(report)
}

/// One frame's confusion counts: per truth and algorithm.
fn confusion(
    truths: &[Vec<CellState>; 2],
    states: &[Vec<CellState>; ALGORITHM_COUNT],
) -> [[Confusion; ALGORITHM_COUNT]; 2] {
    let mut row = [[Confusion::default(); ALGORITHM_COUNT]; 2];
    for (t, truth) in truths.iter().enumerate() {
        for (a, s) in states.iter().enumerate() {
            row[t][a] = Confusion::of(truth, s);
        }
    }
    row
}

#[cfg(test)]
mod follow_tests;

#[cfg(test)]
mod tests {
    use super::*;
    use dsgrid_fusion::map_server::state_of_value;

    /// A log-odds or OctoMap cell's value reads back as its state, at p just above and
    /// below 1/2 too.
    #[test]
    fn log_odds_values_read_back_as_their_states() {
        let cases = [
            (CellState::Occupied, 0.502, 51),
            (CellState::Occupied, 0.5, 51),
            (CellState::Occupied, 0.97, 97),
            (CellState::Empty, 0.497, 50),
            (CellState::Empty, 0.12, 12),
            (CellState::Unknown, 0.5, -1),
        ];
        for (state, p, value) in cases {
            assert_eq!(log_odds_value(state, p), value, "{state:?} {p}");
            assert_eq!(state_of_value(value), state);
        }
    }
}
