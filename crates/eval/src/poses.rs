//! Where a run's vehicle poses come from: the [`PoseSource`] interface and its three
//! implementations — the scenario's true poses, its estimated ones (the truth with the
//! scenario's `pose_error`, the default and what every experiment maps with), and LiDAR
//! odometry on the frame's own scans ([`dsgrid_align::odometry`], both sensors through their
//! mounts, starting at the true first pose). `dsgrid run --poses truth|estimate|odometry`
//! picks one.

use dsgrid_align::odometry::{Odometry, OdometryParams};
use dsgrid_sim::Frame;
use nalgebra::{Isometry3, Point3};

use crate::bridge::WorldScan;

/// A source of `base_link` poses in the map, one per frame in order.
pub trait PoseSource {
    /// The pose of `frame`'s vehicle at its frame time.
    fn pose(&mut self, frame: &Frame) -> Isometry3<f32>;
}

/// The scenario's true poses.
#[derive(Debug, Clone, Copy, Default)]
pub struct TruePoses;

impl PoseSource for TruePoses {
    fn pose(&mut self, frame: &Frame) -> Isometry3<f32> {
        frame.ego_true
    }
}

/// The scenario's estimated poses (its `pose_error`).
#[derive(Debug, Clone, Copy, Default)]
pub struct EstimatedPoses;

impl PoseSource for EstimatedPoses {
    fn pose(&mut self, frame: &Frame) -> Isometry3<f32> {
        frame.ego_estimated
    }
}

/// LiDAR odometry on the frames' scans, anchored at the first frame's true pose.
pub struct OdometryPoses {
    odometry: Odometry,
    anchor: Option<Isometry3<f64>>,
}

/// Height above base_link's ground plane below which the odometry leaves points out,
/// metres: on dsgrid's streets the ground's ring pattern locks a point-to-point registration
/// (measured in `cargo test -p dsgrid-eval --test odometry`).
pub const ODOMETRY_MIN_HEIGHT_M: f64 = 0.3;

impl Default for OdometryPoses {
    fn default() -> Self {
        OdometryPoses::new()
    }
}

impl OdometryPoses {
    /// Odometry on the frames at their own times.
    pub fn new() -> OdometryPoses {
        OdometryPoses {
            odometry: Odometry::new(OdometryParams {
                min_height: Some(ODOMETRY_MIN_HEIGHT_M),
                ..OdometryParams::default()
            }),
            anchor: None,
        }
    }
}

/// A scan's mount: where its sensor sits on base_link.
fn mount_of(frame: &Frame, k: usize) -> Isometry3<f32> {
    frame.ego_true.inverse() * frame.scans[k].world_from_sensor
}

/// The frame's points in base_link through their sensors' mounts, with each point's time
/// after the frame time — the odometry's input; `only` keeps one sensor's.
pub fn base_link_cloud(frame: &Frame, only: Option<usize>) -> (Vec<Point3<f64>>, Vec<f64>) {
    let (mut points, mut times) = (Vec::new(), Vec::new());
    for (k, scan) in frame.scans.iter().enumerate() {
        if only.is_some_and(|s| s != k) {
            continue;
        }
        let mount = mount_of(frame, k).cast::<f64>();
        for (p, &t) in scan.points_in_sensor.iter().zip(&scan.time_offset) {
            points.push(mount * p.cast::<f64>());
            times.push(f64::from(t));
        }
    }
    (points, times)
}

impl PoseSource for OdometryPoses {
    fn pose(&mut self, frame: &Frame) -> Isometry3<f32> {
        let (points, times) = base_link_cloud(frame, None);
        let relative = self.odometry.register(&points, &times, frame.time);
        let anchor = *self.anchor.get_or_insert(frame.ego_true.cast::<f64>());
        (anchor * relative).cast::<f32>()
    }
}

/// Which pose source a run maps with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PoseChoice {
    /// [`TruePoses`].
    Truth,
    /// [`EstimatedPoses`] (default).
    #[default]
    Estimate,
    /// [`OdometryPoses`].
    Odometry,
}

impl PoseChoice {
    /// Parses `truth`, `estimate` or `odometry`.
    pub fn parse(s: &str) -> Result<PoseChoice, String> {
        match s {
            "truth" => Ok(PoseChoice::Truth),
            "estimate" => Ok(PoseChoice::Estimate),
            "odometry" => Ok(PoseChoice::Odometry),
            other => Err(format!(
                "expected truth, estimate or odometry, found {other:?}"
            )),
        }
    }

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PoseChoice::Truth => "truth",
            PoseChoice::Estimate => "estimate",
            PoseChoice::Odometry => "odometry",
        }
    }

    /// The source.
    pub fn source(self) -> Box<dyn PoseSource> {
        match self {
            PoseChoice::Truth => Box::new(TruePoses),
            PoseChoice::Estimate => Box::new(EstimatedPoses),
            PoseChoice::Odometry => Box::new(OdometryPoses::new()),
        }
    }
}

/// The frame's scans placed with `pose` for base_link at the frame time (each sensor through
/// its mount), each return at its firing time by the sensor's motion over the revolution.
pub fn scans_with_pose(frame: &Frame, pose: &Isometry3<f32>) -> Vec<WorldScan> {
    (0..frame.scans.len())
        .map(|k| crate::bridge::placed(&frame.scans[k], pose * mount_of(frame, k)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimated_pose_places_scans_as_the_bridge_does() {
        let mut s = crate::scenarios::bundled("urban_static").unwrap().unwrap();
        s.duration = 0.3;
        let sim = dsgrid_sim::Simulator::new(&s);
        let frame = sim.frame(2);
        let mut source = PoseChoice::Estimate.source();
        let mine = scans_with_pose(&frame, &source.pose(&frame));
        let bridge = crate::bridge::estimated_scans(&frame);
        for ((a, oa), (b, ob)) in mine.iter().zip(&bridge) {
            assert!((oa[0] - ob[0]).norm() < 1e-4);
            let worst = a
                .iter()
                .zip(b)
                .map(|(p, q)| (p - q).norm())
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-3, "{worst}");
        }
        assert_eq!(PoseChoice::parse("odometry"), Ok(PoseChoice::Odometry));
        assert!(PoseChoice::parse("gps")
            .unwrap_err()
            .contains("truth, estimate or odometry"));
    }
}
