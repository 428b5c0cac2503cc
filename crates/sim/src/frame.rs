//! What the simulator produces: per frame, every sensor's returns and the movers' truth.

use nalgebra::{Isometry3, Point2, Point3, Vector3};

/// The returns of one sensor in one frame, struct-of-arrays: index `i` of every vector
/// describes the same point. Points without a return (miss, dropout, out of range) are
/// absent, so the arrays are shorter than the number of rays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scan {
    /// Index of the sensor in the scenario.
    pub sensor: usize,
    /// Name of the sensor.
    pub sensor_name: String,
    /// True sensor pose at the frame time.
    pub world_from_sensor: Isometry3<f32>,
    /// Sensor pose the fusion would use: estimated ego pose × mount.
    pub world_from_sensor_estimated: Isometry3<f32>,
    /// The sensor's true motion over the revolution: its pose at [`PATH_SAMPLES`](crate::simulator::PATH_SAMPLES) even times
    /// from the frame time to [`Scan::sweep_s`] after it, each in the sensor's own frame at
    /// the frame time (the first is the identity) — what odometry with an IMU gives to place
    /// each return at its firing time (`dsgrid_fusion::deskew`). Empty where `skew` is off
    /// (the world frozen at the frame time).
    pub sensor_path: Vec<Isometry3<f32>>,
    /// The revolution's period, s: the time [`Scan::sensor_path`] spans (`time_offset` runs
    /// from 0 to under it).
    pub sweep_s: f32,
    /// Return positions in the world frame (true pose of the firing instant).
    pub points_in_world: Vec<Point3<f32>>,
    /// Return positions in the sensor frame.
    pub points_in_sensor: Vec<Point3<f32>>,
    /// Laser origin in the world frame at the firing instant.
    pub origins_in_world: Vec<Point3<f32>>,
    /// Ring: elevation order, 0 = −15°.
    pub ring: Vec<u8>,
    /// Laser id in firing order.
    pub laser: Vec<u8>,
    /// Azimuth in the sensor frame, radians in [0, 2π), counter-clockwise from +x.
    pub azimuth: Vec<f32>,
    /// Firing time in seconds after the frame time.
    pub time_offset: Vec<f32>,
    /// Measured range in metres (with noise).
    pub range: Vec<f32>,
    /// Intensity 0–255.
    pub intensity: Vec<f32>,
    /// Firing column (cycle) of the return within the frame, from 0.
    pub column: Vec<u16>,
    /// Global index of the frame's first firing cycle ([`crate::lidar::Firing::frame_cycles`]).
    pub first_cycle: u64,
    /// Per column, the azimuth the sensor reports less the rotation's, radians (counter-
    /// clockwise): the encoder's error and jitter ([`crate::sensor_errors`]); empty where the
    /// error model is off. A pcap export writes the reported azimuths.
    pub azimuth_error: Vec<f32>,
}

impl Scan {
    /// Number of returns.
    pub fn len(&self) -> usize {
        self.range.len()
    }

    /// Whether the scan holds no return.
    pub fn is_empty(&self) -> bool {
        self.range.is_empty()
    }
}

/// Ground truth of one mover at the frame time.
#[derive(Debug, Clone, PartialEq)]
pub struct MoverTruth {
    /// Index in the scenario's `movers`.
    pub id: usize,
    /// Name.
    pub name: String,
    /// Pose of the mover's frame (on the ground).
    pub pose: Isometry3<f32>,
    /// Velocity in m/s, world frame.
    pub velocity: Vector3<f32>,
    /// Heading rate in rad/s.
    pub yaw_rate: f32,
    /// Outline of the vertical projection in world x, y (counter-clockwise).
    pub footprint: Vec<Point2<f32>>,
}

/// Everything the simulator produces for one revolution.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame number from 0.
    pub index: usize,
    /// Scenario time of the frame start in seconds.
    pub time: f64,
    /// True pose of `base_link`.
    pub ego_true: Isometry3<f32>,
    /// Estimated pose of `base_link` (what a localisation would report).
    pub ego_estimated: Isometry3<f32>,
    /// One scan per sensor, in scenario order.
    pub scans: Vec<Scan>,
    /// Ground truth of every mover.
    pub movers: Vec<MoverTruth>,
}
