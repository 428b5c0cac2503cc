//! The recording file: what it names per sensor (its data and mount) and where the poses
//! come from; the mount of a sensor; whether a file is a recording.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde::Deserialize;

use crate::EvalError;

/// A recording file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recording {
    /// Short identifier (a safe file name).
    pub name: String,
    /// The sensors and their captures.
    pub sensors: Vec<RecordedSensor>,
    /// Where the poses of `base_link` come from.
    pub poses: PoseSource,
}

/// One sensor of a recording: its data (exactly one of `pcap` and `bag`) and its mount.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedSensor {
    /// Name.
    pub name: String,
    /// Its Velodyne capture (pcap or pcapng), relative to the recording file.
    #[serde(default)]
    pub pcap: Option<PathBuf>,
    /// The capture's Velodyne model, `"VLP-16"`, `"HDL-32E"` or `"VLP-32C"` (default: from
    /// the packets' product id and timing; the run's report says which and why). Refused
    /// where both the product id and the timing name another model; `Force("HDL-32E")`
    /// obeys it all the same, with a warning.
    #[serde(default)]
    pub model: Option<DeclaredModel>,
    /// Refuse a capture with a corrupt or out-of-order packet, naming it (default: skip
    /// and count such packets, as VeloView does).
    #[serde(default)]
    pub strict: bool,
    /// Only the packets from this IPv4 source (default: all data packets in the file).
    #[serde(default)]
    pub source: Option<[u8; 4]>,
    /// Of a dual-return capture, which returns to map (default `Strongest`; a single-return
    /// capture has one).
    #[serde(default)]
    pub returns: Returns,
    /// Its topic of a ROS 2 bag: `sensor_msgs/msg/PointCloud2` clouds, the points in the
    /// sensor's frame, or the raw packets of `velodyne_msgs/msg/VelodyneScan` (what the ROS
    /// Velodyne drivers record), read as a capture is.
    #[serde(default)]
    pub bag: Option<BagTopic>,
    /// Mount position in `base_link`, metres.
    pub position: [f32; 3],
    /// `Auto`: the height (position's z), roll and pitch estimated from the sensor's own
    /// ground plane ([`ground_mount`](crate::drive::recording::ground_mount)), the report saying what was found (default `Given`:
    /// as written).
    #[serde(default)]
    pub height: Height,
    /// Mount roll, degrees (default 0).
    #[serde(default)]
    pub roll: f32,
    /// Mount pitch, degrees (default 0).
    #[serde(default)]
    pub pitch: f32,
    /// Mount yaw, degrees (default 0).
    #[serde(default)]
    pub yaw: f32,
}

/// A sensor's model as the recording file declares it: `"VLP-16"`, or `Force("VLP-16")`
/// to obey it where the packets say otherwise.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(
    untagged,
    expecting = "model: expected a model name (\"VLP-16\", \"HDL-32E\" or \"VLP-32C\") or Force(\"…\") of one"
)]
pub enum DeclaredModel {
    /// Declared: refused where both the product id and the timing contradict it.
    Name(String),
    /// Forced: obeyed whatever the packets say.
    Forced(ForcedModel),
}

/// The forced form of [`DeclaredModel`].
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub enum ForcedModel {
    /// `Force("VLP-16")`.
    Force(String),
}

impl DeclaredModel {
    /// The model's name as written.
    pub fn name(&self) -> &str {
        match self {
            DeclaredModel::Name(n) | DeclaredModel::Forced(ForcedModel::Force(n)) => n,
        }
    }

    /// Whether it is forced.
    pub fn forced(&self) -> bool {
        matches!(self, DeclaredModel::Forced(_))
    }
}

/// Where a recorded sensor's mount height, roll and pitch come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Height {
    /// As the recording gives them.
    #[default]
    Given,
    /// Estimated from the sensor's ground plane.
    Auto,
}

/// Which returns of a dual-return VLP-16 capture to map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Returns {
    /// The strongest.
    #[default]
    Strongest,
    /// The last.
    Last,
    /// Both (a return both blocks repeat, once).
    Both,
}

impl From<Returns> for dsgrid_formats::velodyne::ReturnChoice {
    fn from(r: Returns) -> Self {
        match r {
            Returns::Strongest => Self::Strongest,
            Returns::Last => Self::Last,
            Returns::Both => Self::Both,
        }
    }
}

/// A topic of a ROS 2 bag (MCAP).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BagTopic {
    /// The bag, relative to the recording file.
    pub file: PathBuf,
    /// The topic.
    pub topic: String,
}

/// The pose source of a recording (module documentation).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum PoseSource {
    /// A TUM trajectory file of `base_link` in the map.
    Tum(PathBuf),
    /// LiDAR odometry on the recording's own scans ([`dsgrid_align::odometry`]): every
    /// sensor's scans through their mounts, one frame per revolution of the first sensor;
    /// the map is the first frame's `base_link`.
    Odometry,
    /// KITTI odometry poses and their times.
    Kitti {
        /// The poses file (3 × 4 row-major per line).
        poses: PathBuf,
        /// The times file (seconds per line, one per pose).
        times: PathBuf,
        /// Unix time of time 0 of the times file, seconds.
        #[serde(default)]
        start_time: f64,
        /// The poses are this sensor's, relative to its first pose (default: `base_link`'s).
        #[serde(default)]
        sensor: Option<String>,
    },
    /// A `/tf` or odometry topic of a bag.
    Bag {
        /// The bag, relative to the recording file.
        file: PathBuf,
        /// The topic (`tf2_msgs/TFMessage` or `nav_msgs/Odometry`).
        topic: String,
        /// The map frame of the transforms (default `map`).
        #[serde(default = "map_frame")]
        parent: String,
        /// The vehicle frame of the transforms (default `base_link`).
        #[serde(default = "base_frame")]
        child: String,
    },
}

pub(super) fn map_frame() -> String {
    "map".into()
}

pub(super) fn base_frame() -> String {
    "base_link".into()
}

pub(super) fn bad(file: &Path, message: String) -> EvalError {
    EvalError::Recording {
        file: file.display().to_string(),
        message,
    }
}

/// The mount of a recorded sensor.
pub fn mount(s: &RecordedSensor) -> Isometry3<f64> {
    dsgrid_sim::simulator::mount_from(s.position, [s.roll, s.pitch, s.yaw])
}

/// Whether `text` is a recording file (its first item is `Recording(`), not a scenario.
pub fn is_recording(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with("//"))
        .is_some_and(|l| l.trim_start_matches('\u{feff}').starts_with("Recording"))
}
