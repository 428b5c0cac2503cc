//! Recorded data through the same fusion: a recording file names, per sensor, its data — a
//! Velodyne capture (pcap or pcapng), or a topic of a ROS 2 bag (MCAP) carrying
//! `sensor_msgs/PointCloud2` clouds or the raw packets of `velodyne_msgs/VelodyneScan` —
//! and the sensor's mount, and where the poses of `base_link` in the map come from:
//!
//! - `Tum("poses.tum")`: a TUM trajectory, `t x y z qx qy qz qw` per line, `t` in seconds
//!   after the Unix epoch;
//! - `Kitti(poses: "poses.txt", times: "times.txt", start_time: T)`: KITTI odometry poses
//!   (3 × 4 row-major per line) with their times in seconds after `start_time` (Unix
//!   seconds, default 0); with `sensor: "front_left"` the poses are that sensor's, relative
//!   to its first (what KISS-ICP writes for a KITTI folder), and `base_link` follows through
//!   the mount;
//! - `Bag(file: "drive.mcap", topic: "/tf")`: the transforms `map → base_link` (frames named
//!   by `parent` and `child`) of a `tf2_msgs/TFMessage` topic, or every pose of a
//!   `nav_msgs/Odometry` topic;
//! - `Odometry`: LiDAR odometry on the recording's own scans (the map is then the first
//!   frame's `base_link`).
//!
//! Each return of a revolution (pcap) or cloud (bag) is placed with the pose at its firing
//! time — the first firing or the stamp plus the point's `time` — interpolated (linear in
//! position, spherical in rotation, between the two nearest poses), so the sweep is
//! deskewed (`dsgrid_fusion::deskew`), and fused by the DS pipeline of the config — the
//! simulator is not involved.
//!
//! ```ron
//! Recording(
//!     name: "drive",
//!     sensors: [
//!         (name: "front_left", pcap: "pcap/front_left.pcap", position: (1.2, 0.7, 1.9), pitch: 4, yaw: 20),
//!         (name: "front_right", bag: (file: "drive.mcap", topic: "/front_right/points"),
//!          position: (1.2, -0.7, 1.9), pitch: 4, yaw: -20),
//!     ],
//!     poses: Tum("poses.tum"),   // paths relative to the recording file
//! )
//! ```

mod bag_file;
pub mod ground_mount;
mod map;
mod poses;
mod scans;
mod write;

pub use map::{geometry, map, MapOptions, Mapped, Revolution};
pub use poses::Poses;
pub use scans::{CaptureInfo, RecordingScans, SensorScan, TimedScan, PERIOD_REVOLUTIONS};
pub use write::write;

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
    /// ground plane ([`ground_mount`]), the report saying what was found (default `Given`:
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

fn map_frame() -> String {
    "map".into()
}

fn base_frame() -> String {
    "base_link".into()
}

fn bad(file: &Path, message: String) -> EvalError {
    EvalError::Recording {
        file: file.display().to_string(),
        message,
    }
}

/// A loaded recording: the file, its folder, the poses.
pub struct Loaded {
    /// The recording file.
    pub path: PathBuf,
    /// The recording.
    pub recording: Recording,
    /// The folder its paths are relative to.
    pub dir: PathBuf,
    /// The poses.
    pub poses: Poses,
    /// Per sensor, the mount its ground gave (`height: Auto`), already in its position,
    /// roll and pitch.
    pub mounts: Vec<Option<ground_mount::GroundMount>>,
}

/// Reads and checks a recording file and its poses.
pub fn load(path: &Path) -> Result<Loaded, EvalError> {
    let text = dsgrid_io::read::input_text(path).map_err(dsgrid_fusion::FusionError::from)?;
    let mut recording: Recording =
        dsgrid_fusion::rules::parse_ron(&text, &path.display().to_string())?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    if recording.sensors.is_empty() {
        return Err(bad(path, "sensors: expected at least one".into()));
    }
    for (i, s) in recording.sensors.iter().enumerate() {
        let fields = [
            ("position[0]", s.position[0], 1.0e3, "m"),
            ("position[1]", s.position[1], 1.0e3, "m"),
            ("position[2]", s.position[2], 1.0e3, "m"),
            ("roll", s.roll, 360.0, "°"),
            ("pitch", s.pitch, 360.0, "°"),
            ("yaw", s.yaw, 360.0, "°"),
        ];
        for (field, v, limit, unit) in fields {
            if !(v.is_finite() && v.abs() <= limit) {
                return Err(bad(
                    path,
                    format!(
                        "sensors[{i}].{field}: expected a finite value within ±{limit} {unit}, found {}",
                        dsgrid_io::num::found32(v)
                    ),
                ));
            }
        }
        if s.pcap.is_some() == s.bag.is_some() {
            return Err(bad(
                path,
                format!(
                    "sensors[{i}] ({}): expected exactly one of pcap and bag",
                    s.name
                ),
            ));
        }
        if let Some(m) = s.model.as_ref().map(DeclaredModel::name) {
            if dsgrid_formats::velodyne::Model::parse(m).is_none() {
                return Err(bad(
                    path,
                    format!(
                        "sensors[{i}].model: {m:?}, expected \"VLP-16\", \"HDL-32E\" or \"VLP-32C\""
                    ),
                ));
            }
        }
    }
    let mut mounts = Vec::new();
    for (i, s) in recording.sensors.iter_mut().enumerate() {
        if s.height != Height::Auto {
            mounts.push(None);
            continue;
        }
        let mut source = scans::SensorScans::open(s, &dir)?;
        let mut scans = Vec::new();
        while scans.len() < ground_mount::REVOLUTIONS {
            let Some((_, points)) = source.next_scan()? else {
                break;
            };
            scans.push(points);
        }
        let Some(m) = ground_mount::estimate(scans.iter().map(Vec::as_slice)) else {
            return Err(bad(
                path,
                format!(
                    "sensors[{i}].height: Auto: no ground plane (near-horizontal, {}–{} m \
                     below the sensor, {} returns within 5 cm) among the {} returns of the \
                     first {} revolutions; give position's z, roll and pitch",
                    ground_mount::MIN_HEIGHT_M,
                    ground_mount::MAX_HEIGHT_M,
                    ground_mount::MIN_INLIERS,
                    scans.iter().map(Vec::len).sum::<usize>(),
                    ground_mount::REVOLUTIONS
                ),
            ));
        };
        s.position[2] = m.height;
        s.roll = m.roll_deg;
        s.pitch = m.pitch_deg;
        mounts.push(Some(m));
    }
    let poses = match &recording.poses {
        PoseSource::Tum(file) => {
            let file = dir.join(file);
            Poses::tum(
                &dsgrid_io::read::input_text(&file).map_err(dsgrid_fusion::FusionError::from)?,
                &file,
            )?
        }
        PoseSource::Kitti {
            poses,
            times,
            start_time,
            sensor,
        } => {
            let (pf, tf) = (dir.join(poses), dir.join(times));
            if !start_time.is_finite() {
                return Err(bad(
                    path,
                    format!(
                        "poses.start_time: expected a finite Unix time in seconds, found {}",
                        dsgrid_io::num::readable(*start_time)
                    ),
                ));
            }
            let p = Poses::kitti(
                (
                    &dsgrid_io::read::input_text(&pf).map_err(dsgrid_fusion::FusionError::from)?,
                    &pf,
                ),
                (
                    &dsgrid_io::read::input_text(&tf).map_err(dsgrid_fusion::FusionError::from)?,
                    &tf,
                ),
                *start_time,
            )?;
            match sensor {
                None => p,
                Some(name) => {
                    let s = recording
                        .sensors
                        .iter()
                        .find(|s| s.name == *name)
                        .ok_or_else(|| {
                            bad(
                                path,
                                format!("poses.sensor: no sensor named {name:?} in sensors"),
                            )
                        })?;
                    p.through_mount(&mount(s))
                }
            }
        }
        PoseSource::Bag {
            file,
            topic,
            parent,
            child,
        } => {
            let file = dir.join(file);
            let bytes = bag_file::read(&file)?;
            let list = dsgrid_formats::bag::read_poses(&bytes, topic, parent, child)
                .map_err(|e| bad(&file, e.to_string()))?;
            Poses::stamped(&list, &file)?
        }
        PoseSource::Odometry => {
            let mut loaded = Loaded {
                path: path.to_path_buf(),
                recording,
                dir,
                poses: Poses::default(),
                mounts,
            };
            loaded.poses = Poses::odometry(&loaded, path)?;
            return Ok(loaded);
        }
    };
    Ok(Loaded {
        path: path.to_path_buf(),
        recording,
        dir,
        poses,
        mounts,
    })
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
