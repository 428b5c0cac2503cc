//! One item of a sweep: its resolved inputs run, and the metrics the sweep asks for
//! measured.
//!
//! The metrics are the quantities the experiments compute, each named with its unit, and
//! fall into three runs that an item makes only when a metric asks for them:
//! - **mapping**: the DS grid of the item's pipeline config over the scene (or over the
//!   window that follows the vehicle, with `grid.follow_vehicle`), fed the estimated scans,
//!   scored every frame against the analytic truth (the thesis's Fig. 4.3 panels);
//! - **tracking**: the item's tracker config on its grid (`dsgrid run --tracker`), every
//!   mover's velocity estimate against the truth;
//! - **calibration**: the thesis's two-LiDAR calibration (`dsgrid calibrate`) of the first
//!   two sensors from [`CALIBRATION_FRAMES`] frames, against their true relative mount.
//!
//! Timing metrics (`cycle_ms`, and every item's `item_s`) depend on the machine; all
//! others depend only on the inputs and seeds, bit for bit, whatever the thread count.

use dsgrid_fusion::{Pipeline, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

use crate::bridge;
use crate::drive::mapping;
use crate::drive::tracking::metrics::{rmse_of, step_convergence};
use crate::drive::tracking::track::{track_on, Sample};
use crate::drive::tracking::TrackingConfig;
use crate::metrics::{ds_states, Confusion};
use crate::truth::{analytic, analytic_static};
use dsgrid_fusion::CellState;

/// Which run a metric needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Run {
    /// The DS map scored against the analytic truth.
    Mapping,
    /// The tracker scored against the movers' truth.
    Tracking,
    /// The thesis's two-LiDAR calibration (App. B, `dsgrid calibrate`) of the item's first
    /// two sensors from the standing vehicle's ground and a wall, against their mounts.
    Calibration,
}

/// Frames a calibration item accumulates.
pub const CALIBRATION_FRAMES: usize = 5;

/// A metric a sweep can collect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Metric {
    /// Its name, which is its CSV column (with the unit).
    pub name: &'static str,
    /// The run it needs.
    pub run: Run,
    /// Whether it measures time (machine-dependent; left out of bit-for-bit comparisons).
    pub timing: bool,
    /// What it is.
    pub doc: &'static str,
}

const fn metric(name: &'static str, run: Run, timing: bool, doc: &'static str) -> Metric {
    Metric {
        name,
        run,
        timing,
        doc,
    }
}

/// Every metric, in column order.
pub const METRICS: &[Metric] = &[
    metric(
        "occ_occ_cells",
        Run::Mapping,
        false,
        "cells the analytic truth has OCC that the DS map reads OCC, mean over frames",
    ),
    metric(
        "emp_emp_cells",
        Run::Mapping,
        false,
        "cells truth EMP read EMP, mean over frames",
    ),
    metric(
        "occ_emp_cells",
        Run::Mapping,
        false,
        "cells truth OCC read EMP (the dangerous error), mean over frames",
    ),
    metric(
        "emp_occ_cells",
        Run::Mapping,
        false,
        "cells truth EMP read OCC, mean over frames",
    ),
    metric(
        "known_free_m2",
        Run::Mapping,
        false,
        "area the DS map reads EMP, mean over frames",
    ),
    metric(
        "occ_precision",
        Run::Mapping,
        false,
        "share of the cells read OCC that are OCC in the truth, at the last frame",
    ),
    metric(
        "occ_recall",
        Run::Mapping,
        false,
        "share of the truth's OCC cells read OCC, at the last frame",
    ),
    metric(
        "velocity_rmse_mps",
        Run::Tracking,
        false,
        "RMS velocity error over every mover's frames after its first second",
    ),
    metric(
        "convergence_s",
        Run::Tracking,
        false,
        "time after its last velocity step (a change of the true velocity by more than 0.5 m/s between frames; else its first frame) from which a mover's velocity error stays below 0.5 m/s to the end, the slowest mover's (NaN: never)",
    ),
    metric("cycle_ms", Run::Tracking, true, "mean tracker cycle"),
    metric(
        "punished_particles",
        Run::Tracking,
        false,
        "particles cross-punishment punished, mean per cycle (0 with it off; NaN: a tracker without it)",
    ),
    metric(
        "punished_cells",
        Run::Tracking,
        false,
        "cells whose particles it punished, mean per cycle",
    ),
    metric(
        "punished_weight_share",
        Run::Tracking,
        false,
        "share of the particle weight it moved within the cells (Reshape) or removed (Lose), mean per cycle",
    ),
    metric(
        "calib_rotation_deg",
        Run::Calibration,
        false,
        "rotation error of sensor 2's mount in sensor 1's frame by the plane method (NaN: the calibration failed)",
    ),
    metric(
        "calib_translation_cm",
        Run::Calibration,
        false,
        "its translation error",
    ),
    metric(
        "calib_refined_rotation_deg",
        Run::Calibration,
        false,
        "rotation error after the ICP refinement of the overlapping clouds",
    ),
    metric(
        "calib_refined_translation_cm",
        Run::Calibration,
        false,
        "its translation error",
    ),
];

/// The calibration metrics, in the order of the run's values.
const CALIBRATION_METRICS: [&str; 4] = [
    "calib_rotation_deg",
    "calib_translation_cm",
    "calib_refined_rotation_deg",
    "calib_refined_translation_cm",
];

/// The column every item adds: its wall time (items run together share their run's).
pub const ITEM_SECONDS: &str = "item_s";

/// The metric named `name`.
pub fn find(name: &str) -> Option<&'static Metric> {
    METRICS.iter().find(|m| m.name == name)
}

/// Whether two items differ only in their tracker (kind and its section), so that
/// [`run_group`] can run them on one simulation and one grid.
pub fn same_but_tracker(a: &TrackingConfig, b: &TrackingConfig) -> bool {
    let bare = |t: &TrackingConfig| TrackingConfig {
        tracker: Default::default(),
        hbof: Default::default(),
        dogm: Default::default(),
        ..t.clone()
    };
    bare(a) == bare(b)
}

/// What one item of a group gives: the metrics' values in their order, then its share of
/// the group's wall time; and, when asked for, its tracker's samples (`samples[mover][frame]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The metrics' values, then `item_s`.
    pub values: Vec<f64>,
    /// The tracker's samples of every mover, frame by frame (with `series`).
    pub samples: Option<Vec<Vec<Sample>>>,
}

/// Runs the items of one scenario and pipeline config whose tracker configs differ only
/// in their tracker ([`same_but_tracker`]): the map and the calibration once, every tracker
/// on one simulation and one grid, each stepped and timed alone
/// ([`crate::drive::tracking::track::track_on`], bit for bit what each gives alone). With
/// `series`, each item also keeps its tracker's samples (the tracking run is made even
/// when no metric needs it). With `meter`, the tracking run's stages are its tasks.
pub fn run_group(
    scenario: &Scenario,
    config: &PipelineConfig,
    trackers: &[TrackingConfig],
    metrics: &[&Metric],
    series: bool,
    meter: Option<&crate::cost::Meter>,
) -> Vec<Outcome> {
    let started = std::time::Instant::now();
    debug_assert!(trackers.windows(2).all(|w| same_but_tracker(&w[0], &w[1])));
    let needs = |r: Run| metrics.iter().any(|m| m.run == r);
    let map = needs(Run::Mapping).then(|| map_scores(scenario, config));
    let tracked: Option<Vec<(TrackScores, Vec<Vec<Sample>>)>> = (series || needs(Run::Tracking))
        .then(|| trackers.first())
        .flatten()
        .map(|first| {
            let specs: Vec<_> = trackers.iter().map(TrackingConfig::spec).collect();
            let sim = Simulator::new(scenario);
            let pipeline = first.pipeline(config);
            let mut punished = vec![Punished::default(); specs.len()];
            let runs = track_on(
                &sim,
                &pipeline,
                &specs,
                first.tracking_grid(),
                None,
                &mut |_, _, _, mapper| {
                    for (p, tracker) in punished.iter_mut().zip(&mapper.trackers) {
                        p.add(tracker.as_ref());
                    }
                },
                meter,
            );
            runs.into_iter()
                .zip(&punished)
                .map(|(run, p)| (TrackScores::of(&run.samples, &run.cycle_ms, p), run.samples))
                .collect()
        });
    let calibrated = needs(Run::Calibration).then(|| {
        crate::drive::calibrate::from_scenario(
            scenario,
            &scenario.name,
            CALIBRATION_FRAMES,
            None,
            None,
        )
        .ok()
        .map(|r| {
            let ((rot, tr), (rrot, rtr)) = (r.relative_error(), r.refined_error());
            [rot, 100.0 * tr, rrot, 100.0 * rtr]
        })
    });
    let share = started.elapsed().as_secs_f64() / trackers.len().max(1) as f64;
    let mut tracked = tracked.map(Vec::into_iter);
    (0..trackers.len())
        .map(|_| {
            let track = tracked.as_mut().and_then(Iterator::next);
            let mut values: Vec<f64> = metrics
                .iter()
                .map(|m| match m.run {
                    Run::Mapping => map.as_ref().map_or(f64::NAN, |s| s.get(m.name)),
                    Run::Tracking => track.as_ref().map_or(f64::NAN, |t| t.0.get(m.name)),
                    Run::Calibration => {
                        let c = CALIBRATION_METRICS.iter().position(|n| *n == m.name);
                        match (calibrated.flatten(), c) {
                            (Some(v), Some(c)) => v[c],
                            _ => f64::NAN,
                        }
                    }
                })
                .collect();
            values.push(share);
            Outcome {
                values,
                samples: if series { track.map(|t| t.1) } else { None },
            }
        })
        .collect()
}

/// A tracker's cross-punishment over a run: summed per cycle, and the cycles counted.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Punished {
    particles: f64,
    cells: f64,
    weight_share: f64,
    cycles: usize,
    /// Whether the tracker has cross-punishment statistics (the HBOF).
    has: bool,
}

impl Punished {
    /// Adds `tracker`'s last cycle.
    fn add(&mut self, tracker: &dyn dsgrid_fusion::tracker::Tracker) {
        let Some(hbof) = tracker.as_any().downcast_ref::<dsgrid_fusion::hbof::Hbof>() else {
            return;
        };
        let st = hbof.stats();
        self.has = true;
        self.particles += st.punished as f64;
        self.cells += st.punished_cells as f64;
        self.weight_share += if st.particle_weight > 0.0 {
            st.punished_weight / st.particle_weight
        } else {
            0.0
        };
        self.cycles += 1;
    }

    /// The means per cycle (NaN for a tracker without cross-punishment).
    fn means(&self) -> [f64; 3] {
        if !self.has {
            return [f64::NAN; 3];
        }
        let n = self.cycles.max(1) as f64;
        [self.particles / n, self.cells / n, self.weight_share / n]
    }
}

/// The mapping run's scores.
struct MapScores {
    /// Per frame.
    frames: Vec<Confusion>,
    cell_area: f64,
}

impl MapScores {
    fn get(&self, name: &str) -> f64 {
        use CellState::{Empty, Occupied};
        let n = self.frames.len().max(1) as f64;
        let mean = |f: &dyn Fn(&Confusion) -> f64| self.frames.iter().map(f).sum::<f64>() / n;
        let last = self.frames.last().copied().unwrap_or_default();
        match name {
            "occ_occ_cells" => mean(&|c| c.get(Occupied, Occupied) as f64),
            "emp_emp_cells" => mean(&|c| c.get(Empty, Empty) as f64),
            "occ_emp_cells" => mean(&|c| c.get(Occupied, Empty) as f64),
            "emp_occ_cells" => mean(&|c| c.get(Empty, Occupied) as f64),
            "known_free_m2" => mean(&|c| c.known_free_m2(self.cell_area)),
            "occ_precision" => last.occ_precision(),
            "occ_recall" => last.occ_recall(),
            _ => f64::NAN,
        }
    }
}

/// The DS map of `config` over the scene (or the window following the vehicle), scored
/// every frame against the analytic truth.
fn map_scores(scenario: &Scenario, config: &PipelineConfig) -> MapScores {
    let sim = Simulator::new(scenario);
    let follow = config.grid.follow();
    let mut g = match follow {
        Some(_) => mapping::window_geometry(&config.grid),
        None => mapping::scene_geometry(&sim, config.grid.resolution, mapping::margin::USER_RUN),
    };
    let band = config.ground.band;
    let mut pipeline = Pipeline::new(config, g);
    let mut static_truth = analytic_static(&sim, &band, &g);
    let mut frames = Vec::with_capacity(sim.frame_count());
    for k in 0..sim.frame_count() {
        let frame = sim.frame(k);
        if let Some([dx, dy]) = follow {
            let at = frame
                .ego_estimated
                .transform_point(&nalgebra::Point3::new(dx as f32, dy as f32, 0.0));
            pipeline.follow(f64::from(at.x), f64::from(at.y));
            if *pipeline.grid().geometry() != g {
                g = *pipeline.grid().geometry();
                static_truth = analytic_static(&sim, &band, &g);
            }
        }
        let clouds = bridge::self_filtered(bridge::estimated_scans(&frame), &config.self_filter);
        for (points, origin) in &clouds {
            pipeline.add_scan(points, origin);
        }
        pipeline.end_cycle();
        let truth = analytic(&sim, &static_truth, &band, &g, frame.time);
        frames.push(Confusion::of(&truth, &ds_states(pipeline.grid())));
    }
    MapScores {
        frames,
        cell_area: g.cell_area(),
    }
}

/// The tracking run's scores.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TrackScores {
    rmse: f64,
    convergence: f64,
    cycle_ms: f64,
    /// Punished particles, cells, weight share per cycle.
    punished: [f64; 3],
}

impl TrackScores {
    /// From every mover's samples, the cycle times and the cross-punishment.
    fn of(samples: &[Vec<Sample>], cycle_ms: &[f64], punished: &Punished) -> TrackScores {
        TrackScores {
            rmse: rmse_of(samples),
            convergence: step_convergence(samples),
            cycle_ms: cycle_ms.iter().sum::<f64>() / cycle_ms.len().max(1) as f64,
            punished: punished.means(),
        }
    }

    fn get(&self, name: &str) -> f64 {
        match name {
            "velocity_rmse_mps" => self.rmse,
            "convergence_s" => self.convergence,
            "cycle_ms" => self.cycle_ms,
            "punished_particles" => self.punished[0],
            "punished_cells" => self.punished[1],
            "punished_weight_share" => self.punished[2],
            _ => f64::NAN,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(time: f64, error: f64) -> Sample {
        Sample {
            time,
            truth: [1.0, 0.0],
            estimate: [1.0 + error, 0.0],
            detected: true,
            spread: 0.0,
            covariance: [[0.0; 2]; 2],
        }
    }

    /// RMSE over the frames after each mover's first second; convergence is the slowest
    /// mover's, from the frame after its last large error; a mover that ends large never
    /// converged.
    #[test]
    fn track_scores_pool_movers_and_take_the_slowest() {
        let a: Vec<Sample> = (0..30)
            .map(|k| sample(k as f64 * 0.1, if k < 12 { 2.0 } else { 0.1 }))
            .collect();
        let b: Vec<Sample> = (0..30)
            .map(|k| sample(k as f64 * 0.1, if k < 5 { 1.0 } else { 0.3 }))
            .collect();
        let s = TrackScores::of(&[a.clone(), b], &[2.0, 4.0], &Punished::default());
        // After 1 s: a has frames 10, 11 at 2.0 and 18 at 0.1; b 20 at 0.3.
        let want = ((2.0 * 4.0 + 18.0 * 0.01 + 20.0 * 0.09) / 40.0f64).sqrt();
        assert!((s.rmse - want).abs() < 1e-12, "{} vs {want}", s.rmse);
        assert!((s.convergence - 1.2).abs() < 1e-12, "{}", s.convergence);
        assert_eq!(s.cycle_ms, 3.0);
        // A mover whose truth steps at frame 8 counts from there: error large until frame
        // 14, so converged 0.6 s after the step.
        let stepped: Vec<Sample> = (0..30)
            .map(|k| {
                let mut s = sample(k as f64 * 0.1, if k < 14 { 1.0 } else { 0.2 });
                s.truth[0] = if k < 8 { 0.0 } else { 5.0 };
                s.estimate[0] += s.truth[0] - 1.0;
                s
            })
            .collect();
        let s = TrackScores::of(&[stepped], &[], &Punished::default());
        assert!((s.convergence - 0.6).abs() < 1e-12, "{}", s.convergence);
        let mut never = a;
        never.last_mut().unwrap().estimate[0] = 5.0;
        assert!(TrackScores::of(&[never.clone()], &[], &Punished::default())
            .convergence
            .is_nan());
        // A mover that never converges still leaves the others in the RMSE.
        let b: Vec<Sample> = (0..30).map(|k| sample(k as f64 * 0.1, 0.3)).collect();
        let both = TrackScores::of(&[never.clone(), b.clone()], &[], &Punished::default());
        assert!(both.convergence.is_nan());
        assert_eq!(both.rmse, rmse_of(&[never, b]));
        assert!(both.rmse < TrackScores::of(&[never_only()], &[], &Punished::default()).rmse);
    }

    /// The first mover of the test above, alone.
    fn never_only() -> Vec<Sample> {
        let mut a: Vec<Sample> = (0..30)
            .map(|k| sample(k as f64 * 0.1, if k < 12 { 2.0 } else { 0.1 }))
            .collect();
        a.last_mut().unwrap().estimate[0] = 5.0;
        a
    }

    /// The cross-punishment metrics: zero with it off, positive with it on (the step
    /// response's object is punished as it starts), NaN for the DS-DOGM, which has none; the
    /// grouped run gives each tracker its own.
    #[test]
    fn punishment_is_measured_per_tracker() {
        let mut scenario = crate::scenarios::bundled("step_response").unwrap().unwrap();
        scenario.duration = 2.0;
        let mut tc = TrackingConfig::bundled("step_response").unwrap();
        tc.hbof.particles = 5_000;
        tc.dogm.particles = 5_000;
        use dsgrid_fusion::trackers::TrackerKind;
        let variants: Vec<TrackingConfig> = [
            (false, TrackerKind::Hbof),
            (true, TrackerKind::Hbof),
            (false, TrackerKind::Dogm),
        ]
        .iter()
        .map(|&(cp, kind)| {
            let mut t = tc.clone();
            t.hbof.cross_punishment = cp;
            t.tracker = kind;
            t
        })
        .collect();
        let metrics: Vec<&Metric> = [
            "punished_particles",
            "punished_cells",
            "punished_weight_share",
        ]
        .iter()
        .map(|n| find(n).unwrap())
        .collect();
        let out = run_group(
            &scenario,
            &PipelineConfig::default(),
            &variants,
            &metrics,
            false,
            None,
        );
        let v: Vec<&[f64]> = out.iter().map(|o| &o.values[..3]).collect();
        assert_eq!(v[0], [0.0; 3]);
        assert!(v[1].iter().all(|&x| x > 0.0), "{:?}", v[1]);
        assert!(v[1][2] < 1.0 && v[1][1] <= v[1][0], "{:?}", v[1]);
        assert!(v[2].iter().all(|x| x.is_nan()), "{:?}", v[2]);
        assert!(out.iter().all(|o| o.samples.is_none()));
    }

    /// The README's table of sweep metrics lists every metric and no other.
    #[test]
    fn the_readme_lists_every_metric() {
        let readme = include_str!("../../../../README.md");
        let start = readme.find("| metric | what |").expect("the metrics table");
        let table: String = readme[start..]
            .lines()
            .take_while(|l| l.trim_start().starts_with('|'))
            .collect();
        let mut listed: Vec<&str> = table.split('`').skip(1).step_by(2).collect();
        listed.retain(|n| {
            n.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        });
        listed.retain(|n| n.contains('_') && *n != "occ_emp");
        let mut want: Vec<&str> = METRICS
            .iter()
            .map(|m| m.name)
            .chain([ITEM_SECONDS])
            .collect();
        listed.sort_unstable();
        want.sort_unstable();
        assert_eq!(listed, want);
    }

    /// Every metric has a unit in its name and a run; names are unique.
    #[test]
    fn the_catalogue_names_units_once() {
        for (k, m) in METRICS.iter().enumerate() {
            assert!(
                [
                    "_cells",
                    "_m2",
                    "_mps",
                    "_s",
                    "_ms",
                    "_precision",
                    "_recall",
                    "_deg",
                    "_cm",
                    "_particles",
                    "_share"
                ]
                .iter()
                .any(|u| m.name.ends_with(u)),
                "{}",
                m.name
            );
            assert!(METRICS[..k].iter().all(|o| o.name != m.name));
            assert_eq!(find(m.name), Some(m));
        }
    }
}
