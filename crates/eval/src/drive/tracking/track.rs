//! The tracking loop: simulate, map, track, and sample each mover's estimate per frame.

use dsgrid_fusion::tracker::Tracker;
use dsgrid_fusion::trackers::TrackerSpec;
use dsgrid_fusion::{GridGeometry, PipelineConfig};
use dsgrid_sim::{Frame, MoverTruth, Scenario, Simulator};

use crate::bridge;
use crate::cost::{task, Meter};
use crate::dynamic::{cells_in_polygon, DynamicMapper};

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
    /// Weighted covariance of the object's velocity hypotheses, (m/s)² (zero where not
    /// detected).
    pub covariance: [[f64; 2]; 2],
}

impl Sample {
    /// The tracker's estimate on a mover's ground-truth footprint at `time`.
    pub fn of(
        time: f64,
        truth: &MoverTruth,
        tracker: &dyn Tracker,
        geometry: &GridGeometry,
    ) -> Sample {
        let cells = cells_in_polygon(&truth.footprint, geometry);
        let est = tracker.velocity_distribution(&cells);
        let covariance = est.map_or([[0.0; 2]; 2], |e| e.1);
        Sample {
            time,
            truth: [f64::from(truth.velocity.x), f64::from(truth.velocity.y)],
            estimate: est.map_or([0.0, 0.0], |e| e.0),
            detected: est.is_some(),
            spread: (covariance[0][0] + covariance[1][1]).max(0.0).sqrt(),
            covariance,
        }
    }
}

/// Where a tracking run's grid is: fixed in the world, or following the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingGrid {
    /// The grid (where it starts, when it follows).
    pub geometry: GridGeometry,
    /// When the grid follows the vehicle: its centre in the vehicle's frame (x forward, y
    /// left, metres) at the vehicle's estimated pose; the grid itself stays axis-aligned
    /// in the world ([`DynamicMapper::follow`] before each frame).
    pub follow: Option<[f64; 2]>,
}

impl From<GridGeometry> for TrackingGrid {
    /// A grid fixed in the world.
    fn from(geometry: GridGeometry) -> TrackingGrid {
        TrackingGrid {
            geometry,
            follow: None,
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
    spec: TrackerSpec,
    grid: impl Into<TrackingGrid>,
    frames: Option<usize>,
    visit: &mut dyn FnMut(usize, usize, &Frame, &DynamicMapper),
) -> TrackRun {
    let sim = Simulator::new(scenario);
    let mut runs = track_on(&sim, pipeline, &[spec], grid, frames, visit, None);
    runs.swap_remove(0)
}

/// [`track`] with a tracker per entry of `specs` on one simulation (`sim`: a scenario's
/// [`Simulator::new`], or a Monte-Carlo loop's [`Simulator::reseeded`] one) and one grid
/// (the grid does not depend on the trackers): each run is bit for bit what [`track`] gives
/// for its tracker alone, at the cost of one simulation and one grid. With `meter`, the
/// run's stages are its tasks: simulate, grid, track, and score (the samples and `visit`).
/// A grid that follows the vehicle is moved before each frame; `visit` reads where it is
/// from the mapper ([`DynamicMapper::geometry`]).
pub fn track_on(
    sim: &Simulator,
    pipeline: &PipelineConfig,
    specs: &[TrackerSpec],
    grid: impl Into<TrackingGrid>,
    frames: Option<usize>,
    visit: &mut dyn FnMut(usize, usize, &Frame, &DynamicMapper),
    meter: Option<&Meter>,
) -> Vec<TrackRun> {
    let scenario = sim.scenario();
    let n = frames.map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let dt = scenario.frame_period();
    let grid: TrackingGrid = grid.into();
    let mut mapper = DynamicMapper::from_specs(pipeline, specs, grid.geometry, dt);
    let mut runs: Vec<TrackRun> = specs
        .iter()
        .map(|_| TrackRun {
            samples: vec![Vec::with_capacity(n); scenario.movers.len()],
            cycle_ms: Vec::with_capacity(n),
        })
        .collect();
    for k in 0..n {
        let (frame, scans) = task(meter, "simulate", || {
            let frame = sim.frame(k);
            let scans = bridge::estimated_scans(&frame);
            (frame, scans)
        });
        if let Some([dx, dy]) = grid.follow {
            let at = frame
                .ego_estimated
                .transform_point(&nalgebra::Point3::new(dx as f32, dy as f32, 0.0));
            task(meter, "grid", || {
                mapper.follow(f64::from(at.x), f64::from(at.y));
            });
        }
        mapper.add_frame_metered(&scans, meter);
        task(meter, "score", || {
            let geometry = mapper.geometry();
            for ((run, tracker), ms) in runs
                .iter_mut()
                .zip(&mapper.trackers)
                .zip(&mapper.last_step_ms)
            {
                run.cycle_ms.push(*ms);
                for (m, truth) in frame.movers.iter().enumerate() {
                    run.samples[m].push(Sample::of(frame.time, truth, tracker.as_ref(), &geometry));
                }
            }
            visit(k, n, &frame, &mapper);
        });
    }
    runs
}
