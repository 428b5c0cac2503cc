//! `dsgrid run`: one user scenario end to end — simulate, fuse with every algorithm, score,
//! draw; a scenario with movers is tracked too. Planned first ([`UserRun::plan`]: grids sized
//! and budgeted before anything is allocated or written), then run.

use std::path::Path;

use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::{Scenario, Simulator};

use dsgrid_eval::cost::Meter;
use dsgrid_eval::drive::mapping::{self, MappingSetup};
use dsgrid_eval::drive::tracking::{self, TrackingConfig, TrackingGrid};
use dsgrid_eval::output::{ExperimentReport, OutDir, Progress};
use dsgrid_eval::{report, EvalError};

/// A planned `dsgrid run`: its mapping setup and, for scenarios with movers, the tracker's
/// settings and grid.
pub struct UserRun {
    setup: MappingSetup,
    tracking: Option<(TrackingConfig, TrackingGrid)>,
}

impl UserRun {
    /// Sizes the grids (the scene's extent at `config.grid.resolution`, or with
    /// `grid.follow_vehicle` the config's window, `size_x` × `size_y`, following the
    /// vehicle; the tracker config's own extent for the tracker) and checks them against
    /// the memory budget; the maps are made
    /// with `poses` (the tracker keeps the estimated poses).
    pub fn plan(
        scenario: Scenario,
        config: PipelineConfig,
        tracker: Option<TrackingConfig>,
        poses: dsgrid_eval::poses::PoseChoice,
    ) -> Result<UserRun, EvalError> {
        let sim = Simulator::new(&scenario);
        let geometry = if config.grid.follow_vehicle {
            mapping::window_geometry(&config.grid)
        } else {
            mapping::scene_geometry(&sim, config.grid.resolution, mapping::margin::USER_RUN)
        };
        mapping::check_budget(&geometry, Some(&config.ground.band))?;
        let n = sim.frame_count();
        let tracking = if scenario.movers.is_empty() {
            None
        } else {
            let (tc, grid) = match tracker {
                Some(tc) => {
                    let g = tc.tracking_grid();
                    (tc, g)
                }
                None => (TrackingConfig::default(), geometry.into()),
            };
            dsgrid_eval::dynamic::check_budget(
                &grid.geometry,
                tc.spec().particles(),
                "the tracker's grid and particles",
            )?;
            Some((tc, grid))
        };
        Ok(UserRun {
            setup: MappingSetup {
                scenario,
                config,
                geometry,
                frames: None,
                render_frames: vec![n / 2, n.saturating_sub(1)],
                gif_every: (n / 100).max(1),
                poses,
                export_maps: true,
                ablation: false,
            },
            tracking,
        })
    }

    /// Runs it into `out` (`<name>/` for the maps, `<name>_tracking/` for the tracker, the
    /// report at the top); `source` names the scenario in the report. With `bag`, the run's
    /// ROS 2 bag goes to `bag/run.mcap` ([`dsgrid_eval::bag_sink`]).
    pub fn run(
        &self,
        out: &Path,
        source: &str,
        progress: Progress<'_>,
        bag: bool,
    ) -> Result<Vec<ExperimentReport>, EvalError> {
        let scenario = &self.setup.scenario;
        let dir = OutDir::new(out, &scenario.name)?;
        let mut bag = if bag {
            let folder = out.join("bag");
            std::fs::create_dir_all(&folder).map_err(|cause| {
                EvalError::Output(dsgrid_sim::OutputError::Io {
                    path: folder.display().to_string(),
                    cause,
                })
            })?;
            let sim = dsgrid_sim::Simulator::new(scenario);
            Some(dsgrid_eval::bag_sink::RunBag::create(
                &folder.join("run.mcap"),
                &sim,
            )?)
        } else {
            None
        };
        let meter = Meter::start();
        let (report, _) = mapping::run(&self.setup, &dir, progress, bag.as_mut(), &meter)?;
        let mut costs = vec![meter.finish(&scenario.name)];
        let mut reports = vec![report];
        if let Some((tc, grid)) = &self.tracking {
            let id = format!("{}_tracking", scenario.name);
            let dir = OutDir::new(out, &id)?;
            let meter = Meter::start();
            reports.push(tracking::movers(
                scenario,
                &self.setup.config,
                tc,
                *grid,
                &dir,
                progress,
                bag.as_mut(),
            )?);
            costs.push(meter.finish(&id));
        }
        if let Some(bag) = bag {
            bag.finish()?;
        }
        report::write(
            out,
            &format!("dsgrid run {}", scenario.name),
            &format!("Scenario {source}"),
            &reports,
            &costs,
        )?;
        Ok(reports)
    }
}
