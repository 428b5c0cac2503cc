//! Recorded data through the same fusion: a recording file names, per sensor, its data — a
//! VLP-16 capture (pcap) or a `sensor_msgs/PointCloud2` topic of a ROS 2 bag (MCAP) — and
//! the sensor's mount, and where the poses of `base_link` in the map come from:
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
//!   `nav_msgs/Odometry` topic.
//!
//! Each revolution (pcap) or cloud (bag) is placed with the pose at its first firing or its
//! stamp (linear in position, spherical in rotation, between the two nearest poses; no
//! deskew) and fused by the DS pipeline of the config — the simulator is not involved.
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

use std::path::{Path, PathBuf};

use dsgrid_formats::ros2::VelodynePoint;
use dsgrid_fusion::{EvidentialGrid, GridGeometry, Pipeline, PipelineConfig};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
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
    /// Its VLP-16 capture (pcap), relative to the recording file.
    #[serde(default)]
    pub pcap: Option<PathBuf>,
    /// Only the packets from this IPv4 source (default: all data packets in the file).
    #[serde(default)]
    pub source: Option<[u8; 4]>,
    /// Of a dual-return capture, which returns to map (default `Strongest`; a single-return
    /// capture has one).
    #[serde(default)]
    pub returns: Returns,
    /// Its clouds on a topic of a ROS 2 bag, the points in the sensor's frame.
    #[serde(default)]
    pub bag: Option<BagTopic>,
    /// Mount position in `base_link`, metres.
    pub position: [f32; 3],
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

impl From<Returns> for dsgrid_formats::vlp16::ReturnChoice {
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

/// Timed poses, interpolated.
#[derive(Debug, Clone)]
pub struct Poses {
    times: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
}

fn bad(file: &Path, message: String) -> EvalError {
    EvalError::Recording {
        file: file.display().to_string(),
        message,
    }
}

impl Poses {
    /// Parses a TUM file: one pose per line, `#` comments, times increasing.
    pub fn tum(text: &str, file: &Path) -> Result<Poses, EvalError> {
        let (mut times, mut poses) = (Vec::new(), Vec::<Isometry3<f64>>::new());
        for (k, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let v: Vec<f64> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|_| bad(file, format!("line {}: expected 8 numbers", k + 1)))?;
            if v.len() != 8 || v.iter().any(|x| !x.is_finite()) {
                return Err(bad(
                    file,
                    format!(
                        "line {}: expected 8 finite numbers (t x y z qx qy qz qw)",
                        k + 1
                    ),
                ));
            }
            if times.last().is_some_and(|&t| v[0] <= t) {
                return Err(bad(file, format!("line {}: times must increase", k + 1)));
            }
            let q = Quaternion::new(v[7], v[4], v[5], v[6]);
            if (q.norm() - 1.0).abs() > 1e-3 {
                return Err(bad(
                    file,
                    format!("line {}: the quaternion is not a unit one", k + 1),
                ));
            }
            times.push(v[0]);
            poses.push(Isometry3::from_parts(
                Translation3::new(v[1], v[2], v[3]),
                UnitQuaternion::from_quaternion(q),
            ));
        }
        if times.is_empty() {
            return Err(bad(file, "no pose".into()));
        }
        Ok(Poses { times, poses })
    }

    /// Parses a KITTI poses file (12 numbers per line: the 3 × 4 matrix row by row) and its
    /// times file (one time per line, seconds after `start_time`).
    pub fn kitti(
        (poses_text, poses_file): (&str, &Path),
        (times_text, times_file): (&str, &Path),
        start_time: f64,
    ) -> Result<Poses, EvalError> {
        let numbers = |line: &str, k: usize, file: &Path, n: usize| {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|_| bad(file, format!("line {}: expected {n} numbers", k + 1)))?;
            if v.len() != n || v.iter().any(|x| !x.is_finite()) {
                return Err(bad(
                    file,
                    format!("line {}: expected {n} finite numbers", k + 1),
                ));
            }
            Ok(v)
        };
        let lines = |text: &'_ str| -> Vec<(usize, String)> {
            text.lines()
                .enumerate()
                .map(|(k, l)| (k, l.trim().to_string()))
                .filter(|(_, l)| !l.is_empty())
                .collect()
        };
        let (pose_lines, time_lines) = (lines(poses_text), lines(times_text));
        if pose_lines.len() != time_lines.len() {
            return Err(bad(
                times_file,
                format!(
                    "{} times for the {} poses of {}",
                    time_lines.len(),
                    pose_lines.len(),
                    poses_file.display()
                ),
            ));
        }
        let (mut times, mut poses) = (Vec::new(), Vec::new());
        for ((kp, lp), (kt, lt)) in pose_lines.iter().zip(&time_lines) {
            let m = numbers(lp, *kp, poses_file, 12)?;
            let t = start_time + numbers(lt, *kt, times_file, 1)?[0];
            if times.last().is_some_and(|&s| t <= s) {
                return Err(bad(
                    times_file,
                    format!("line {}: times must increase", kt + 1),
                ));
            }
            let r = nalgebra::Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
            if (r.transpose() * r - nalgebra::Matrix3::identity()).norm() > 1e-3
                || r.determinant() < 0.0
            {
                return Err(bad(
                    poses_file,
                    format!("line {}: the 3 × 3 part is not a rotation", kp + 1),
                ));
            }
            let rotation = nalgebra::Rotation3::from_matrix_unchecked(r);
            times.push(t);
            poses.push(Isometry3::from_parts(
                Translation3::new(m[3], m[7], m[11]),
                UnitQuaternion::from_rotation_matrix(&rotation),
            ));
        }
        if times.is_empty() {
            return Err(bad(poses_file, "no pose".into()));
        }
        Ok(Poses { times, poses })
    }

    /// Poses read from a bag topic.
    pub fn stamped(
        list: &[dsgrid_formats::ros2_read::StampedPose],
        file: &Path,
    ) -> Result<Poses, EvalError> {
        let (mut times, mut poses) = (Vec::new(), Vec::<Isometry3<f64>>::new());
        for (k, p) in list.iter().enumerate() {
            let t = p.stamp_ns as f64 * 1e-9;
            let [x, y, z, w] = p.rotation;
            let q = Quaternion::new(w, x, y, z);
            let finite = p
                .translation
                .iter()
                .chain(&p.rotation)
                .all(|v| v.is_finite());
            if !finite || (q.norm() - 1.0).abs() > 1e-3 {
                return Err(bad(
                    file,
                    format!(
                        "pose {k} ({} → {}): expected a finite translation and a unit quaternion",
                        p.parent, p.child
                    ),
                ));
            }
            // Repeated stamps (a transform published twice) keep the first.
            if times.last().is_some_and(|&s| t <= s) {
                continue;
            }
            times.push(t);
            poses.push(Isometry3::from_parts(
                Translation3::new(p.translation[0], p.translation[1], p.translation[2]),
                UnitQuaternion::from_quaternion(q),
            ));
        }
        Ok(Poses { times, poses })
    }

    /// The poses of a sensor turned into those of `base_link`: `pose · mount⁻¹`.
    fn through_mount(mut self, mount: &Isometry3<f64>) -> Poses {
        let inverse = mount.inverse();
        for p in &mut self.poses {
            *p *= inverse;
        }
        self
    }

    /// The pose at `t` (s after the epoch), or `None` outside the file's span.
    pub fn at(&self, t: f64) -> Option<Isometry3<f64>> {
        let k = self.times.partition_point(|&s| s <= t);
        if k == 0 || (k == self.times.len() && t > self.times[k - 1]) {
            return (self.times.first() == Some(&t)).then(|| self.poses[0]);
        }
        if k == self.times.len() {
            return Some(self.poses[k - 1]);
        }
        let (t0, t1) = (self.times[k - 1], self.times[k]);
        let f = (t - t0) / (t1 - t0);
        let (a, b) = (&self.poses[k - 1], &self.poses[k]);
        let p = a.translation.vector.lerp(&b.translation.vector, f);
        let r = a.rotation.slerp(&b.rotation, f);
        Some(Isometry3::from_parts(p.into(), r))
    }

    /// The (x, y) extent of the poses: (min x, min y, max x, max y).
    pub fn extent(&self) -> (f64, f64, f64, f64) {
        self.poses.iter().fold(
            (f64::MAX, f64::MAX, f64::MIN, f64::MIN),
            |(a, b, c, d), p| {
                let v = p.translation.vector;
                (a.min(v.x), b.min(v.y), c.max(v.x), d.max(v.y))
            },
        )
    }
}

/// A loaded recording: the file, its folder, the poses.
pub struct Loaded {
    /// The recording.
    pub recording: Recording,
    /// The folder its paths are relative to.
    pub dir: PathBuf,
    /// The poses.
    pub poses: Poses,
}

/// Reads and checks a recording file and its poses.
pub fn load(path: &Path) -> Result<Loaded, EvalError> {
    let text = dsgrid_fusion::io::read_text(path)?;
    let recording: Recording =
        dsgrid_fusion::config::parse_ron(&text, &path.display().to_string())?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    if recording.sensors.is_empty() {
        return Err(bad(path, "sensors: expected at least one".into()));
    }
    for (i, s) in recording.sensors.iter().enumerate() {
        let finite = s
            .position
            .iter()
            .chain([&s.roll, &s.pitch, &s.yaw])
            .all(|v| v.is_finite());
        if !finite {
            return Err(bad(path, format!("sensors[{i}]: expected a finite mount")));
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
    }
    let poses = match &recording.poses {
        PoseSource::Tum(file) => {
            let file = dir.join(file);
            Poses::tum(&dsgrid_fusion::io::read_text(&file)?, &file)?
        }
        PoseSource::Kitti {
            poses,
            times,
            start_time,
            sensor,
        } => {
            let (pf, tf) = (dir.join(poses), dir.join(times));
            if !start_time.is_finite() {
                return Err(bad(path, "poses.start_time: expected a finite time".into()));
            }
            let p = Poses::kitti(
                (&dsgrid_fusion::io::read_text(&pf)?, &pf),
                (&dsgrid_fusion::io::read_text(&tf)?, &tf),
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
            let bytes =
                dsgrid_io::read::input_bytes(&file).map_err(dsgrid_fusion::FusionError::Read)?;
            let list = dsgrid_formats::bag::read_poses(&bytes, topic, parent, child)
                .map_err(|e| bad(&file, e.to_string()))?;
            Poses::stamped(&list, &file)?
        }
    };
    Ok(Loaded {
        recording,
        dir,
        poses,
    })
}

/// A scan's start time (s after the epoch) and its points in the sensor frame (intensity,
/// ring and the time after the scan's start where the source has them, else 0).
type TimedScan = (f64, Vec<VelodynePoint>);

/// The scans of a recorded sensor: per revolution of a capture or per cloud of a bag topic.
fn sensor_scans(s: &RecordedSensor, dir: &Path) -> Result<Vec<TimedScan>, EvalError> {
    let read = |file: &Path| {
        dsgrid_io::read::input_bytes(file)
            .map_err(|e| EvalError::from(dsgrid_fusion::FusionError::Read(e)))
    };
    if let Some(pcap) = &s.pcap {
        let file = dir.join(pcap);
        let capture =
            dsgrid_formats::recording::read_vlp16(&read(&file)?, s.source, s.returns.into())
                .map_err(|e| bad(&file, e.to_string()))?;
        return Ok(capture
            .scans
            .into_iter()
            .zip(capture.scan_start_us)
            .map(|(scan, t)| {
                let first = scan.first().map_or(0.0, |r| r.time_us);
                let points = scan
                    .iter()
                    .map(|r| VelodynePoint {
                        xyz: r.point,
                        intensity: f32::from(r.reflectivity),
                        ring: u16::from(dsgrid_sim::lidar::RINGS[usize::from(r.laser)]),
                        time: ((r.time_us - first) * 1e-6) as f32,
                    })
                    .collect();
                (t * 1e-6, points)
            })
            .collect());
    }
    let bag = s.bag.as_ref().expect("validated: pcap or bag");
    let file = dir.join(&bag.file);
    let clouds = dsgrid_formats::bag::read_clouds(&read(&file)?, &bag.topic)
        .map_err(|e| bad(&file, e.to_string()))?;
    Ok(clouds
        .into_iter()
        .map(|c| {
            let points = c
                .points
                .iter()
                .map(|p| VelodynePoint {
                    xyz: p.xyz,
                    intensity: p.intensity,
                    ring: 0,
                    time: p.time,
                })
                .collect();
            (c.stamp_ns as f64 * 1e-9, points)
        })
        .collect())
}

/// The mount of a recorded sensor.
fn mount(s: &RecordedSensor) -> Isometry3<f64> {
    let r = |d: f32| f64::from(d).to_radians();
    Isometry3::from_parts(
        Translation3::new(
            f64::from(s.position[0]),
            f64::from(s.position[1]),
            f64::from(s.position[2]),
        ),
        UnitQuaternion::from_euler_angles(r(s.roll), r(s.pitch), r(s.yaw)),
    )
}

/// What [`map`] made.
pub struct Mapped {
    /// The DS grid after every revolution.
    pub grid: EvidentialGrid,
    /// Revolutions fused, per sensor.
    pub scans: Vec<usize>,
    /// Revolutions left out, per sensor: outside the poses' time span.
    pub unposed: Vec<usize>,
    /// Returns fused.
    pub points: usize,
    /// Frames: revolutions of the first sensor, with the other sensors' scans since.
    pub frames: usize,
    /// With a tracker: per frame its clusters of dynamic cells, `(frame, time, cluster)`.
    pub clusters: Option<Vec<(usize, f64, dsgrid_fusion::cluster::Cluster)>>,
}

/// How a recording is mapped: the DS pipeline, how far past the poses the map reaches, and
/// optionally a tracker (its settings with their own grid) and a bag to write.
pub struct MapOptions<'a> {
    /// The DS pipeline.
    pub config: &'a PipelineConfig,
    /// Margin around the poses' extent, metres.
    pub margin: f64,
    /// Tracker settings: the HBOF runs on their grid, frame by frame.
    pub tracker: Option<&'a crate::experiments::tracking::TrackingConfig>,
    /// Where to write the run's bag (its folder must exist): clouds, poses, the map and
    /// cells once a second, tracker markers ([`crate::run_bag`]).
    pub bag: Option<&'a Path>,
}

/// The grid of a recording: the poses' extent plus `margin` metres.
pub fn geometry(loaded: &Loaded, config: &PipelineConfig, margin: f64) -> GridGeometry {
    let (x0, y0, x1, y1) = loaded.poses.extent();
    GridGeometry::centered(
        (x0 + x1) / 2.0,
        (y0 + y1) / 2.0,
        x1 - x0 + 2.0 * margin,
        y1 - y0 + 2.0 * margin,
        config.grid.resolution,
    )
}

/// Every revolution of every sensor, in time order: (time, sensor, scan).
pub fn scans(loaded: &Loaded) -> Result<Vec<(f64, usize, Vec<VelodynePoint>)>, EvalError> {
    let mut scans = Vec::new();
    for (k, s) in loaded.recording.sensors.iter().enumerate() {
        for (t, points) in sensor_scans(s, &loaded.dir)? {
            scans.push((t, k, points));
        }
    }
    scans.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    Ok(scans)
}

/// The median time between revolutions of the first sensor (0.1 s with fewer than two).
fn frame_period(scans: &[(f64, usize, Vec<VelodynePoint>)]) -> f64 {
    let times: Vec<f64> = scans.iter().filter(|s| s.1 == 0).map(|s| s.0).collect();
    let mut steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    steps
        .get(steps.len() / 2)
        .copied()
        .filter(|d| *d > 0.0)
        .unwrap_or(0.1)
}

/// Fuses every revolution of every capture, in time order, into a DS grid over the poses'
/// extent plus the margin; one cycle (decay step) per revolution of the first sensor. With
/// a tracker, each such frame — the first sensor's revolution with the other sensors' scans
/// since the last — also steps the HBOF on the tracker's grid.
pub fn map(loaded: &Loaded, options: MapOptions<'_>) -> Result<Mapped, EvalError> {
    let MapOptions {
        config,
        margin,
        tracker,
        bag,
    } = options;
    let geometry = geometry(loaded, config, margin);
    crate::experiments::mapping::check_budget(&geometry)?;
    let scans = scans(loaded)?;
    let dt = frame_period(&scans);
    let mut bag = match bag {
        Some(path) => {
            let sensors: Vec<(String, nalgebra::Isometry3<f32>)> = loaded
                .recording
                .sensors
                .iter()
                .map(|s| (s.name.clone(), mount(s).cast::<f32>()))
                .collect();
            let start = scans.first().map_or(0.0, |s| s.0);
            Some(crate::run_bag::RunBag::for_sensors(
                path, &sensors, start, dt,
            )?)
        }
        None => None,
    };
    let mut mapper = match tracker {
        Some(tc) => {
            let g = tc.geometry(config.grid.resolution);
            crate::dynamic::check_budget(
                &g,
                tc.hbof.particles,
                "the tracker's grid_size, grid_center and hbof.particles",
            )?;
            let pipeline = tc.pipeline(config);
            pipeline.validate("the pipeline config with the tracker's free_space")?;
            Some(crate::dynamic::DynamicMapper::new(
                &pipeline, tc.hbof, g, dt,
            ))
        }
        None => None,
    };
    let n = loaded.recording.sensors.len();
    let (mut fused, mut unposed, mut points) = (vec![0; n], vec![0; n], 0);
    let mut pipeline = Pipeline::new(config, geometry);
    let mounts: Vec<Isometry3<f64>> = loaded.recording.sensors.iter().map(mount).collect();
    let frames_total = scans
        .iter()
        .filter(|s| s.1 == 0 && loaded.poses.at(s.0).is_some())
        .count();
    let mut frame = 0;
    let mut pending: Vec<crate::bridge::WorldScan> = Vec::new();
    let mut clusters = tracker.map(|_| Vec::new());
    for (t, k, scan) in &scans {
        let Some(pose) = loaded.poses.at(*t) else {
            unposed[*k] += 1;
            continue;
        };
        let sensor = (pose * mounts[*k]).cast::<f32>();
        let world: Vec<Point3<f32>> = scan.iter().map(|p| sensor * Point3::from(p.xyz)).collect();
        let origin = [Point3::from(sensor.translation.vector)];
        pipeline.add_scan(&world, &origin);
        fused[*k] += 1;
        points += world.len();
        if let Some(bag) = bag.as_mut() {
            if *k == 0 {
                bag.pose(*t, &pose.cast::<f32>())?;
            }
            bag.cloud(*k, *t, &loaded.recording.sensors[*k].name, scan)?;
        }
        if mapper.is_some() {
            pending.push((world, origin));
        }
        if *k != 0 {
            continue;
        }
        // The end of a frame: the first sensor's revolution.
        pipeline.end_cycle();
        if let Some(m) = mapper.as_mut() {
            m.add_frame(&pending);
            pending.clear();
            let cells = dsgrid_fusion::hbof::Tracker::cell_velocities(&m.tracker);
            let tg = *m.grid().geometry();
            let found = dsgrid_fusion::cluster::cluster_velocities(&cells, &tg);
            if let Some(bag) = bag.as_mut() {
                let layers = bag.map_due(frame, frames_total);
                bag.tracking(*t, m.grid(), &cells, &found, layers)?;
            }
            if let Some(c) = clusters.as_mut() {
                c.extend(found.into_iter().map(|cl| (frame, *t, cl)));
            }
        }
        if let Some(bag) = bag.as_mut() {
            if bag.map_due(frame, frames_total) {
                bag.map("ds", *t, &geometry, &pipeline.grid().to_occupancy_grid())?;
                bag.cells(*t, pipeline.grid())?;
            }
        }
        frame += 1;
    }
    if let Some(bag) = bag {
        bag.finish()?;
    }
    Ok(Mapped {
        grid: pipeline.into_grid(),
        scans: fused,
        unposed,
        points,
        frames: frame,
        clusters,
    })
}

/// Whether `text` is a recording file (its first item is `Recording(`), not a scenario.
pub fn is_recording(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with("//"))
        .is_some_and(|l| l.trim_start_matches('\u{feff}').starts_with("Recording"))
}

/// Writes the map of a recording into `out`: `map.pgm`/`map.yaml` (ROS map_server), `map.png`,
/// `summary.csv` and `report.md`. Returns the headline numbers.
pub fn write(
    loaded: &Loaded,
    mapped: &Mapped,
    out: &Path,
) -> Result<Vec<(String, String)>, EvalError> {
    let grid = &mapped.grid;
    let g = *grid.geometry();
    grid.write_map_server(&out.join("map"))?;
    let (cx, cy) = g.center_of(g.width / 2, g.height / 2);
    let view = crate::render::View {
        center_x: cx,
        center_y: cy,
        size_m: (g.width.max(g.height) as f64) * g.resolution,
        scale: 1,
    };
    crate::render::write_png(
        &out.join("map.png"),
        &crate::render::render(grid, &[], &view),
    )?;
    let (mut occupied, mut free) = (0usize, 0usize);
    for i in 0..g.len() {
        match grid.state_at(i) {
            dsgrid_fusion::CellState::Occupied => occupied += 1,
            dsgrid_fusion::CellState::Empty => free += 1,
            _ => {}
        }
    }
    let mut csv = String::from("sensor,revolutions_fused,revolutions_without_pose\n");
    for (k, s) in loaded.recording.sensors.iter().enumerate() {
        csv.push_str(&format!(
            "{},{},{}\n",
            dsgrid_sim::export::csv_field(&s.name),
            mapped.scans[k],
            mapped.unposed[k]
        ));
    }
    dsgrid_io::temp::write_atomic(&out.join("summary.csv"), csv.as_bytes()).map_err(|cause| {
        EvalError::Output(dsgrid_sim::OutputError::Io {
            path: out.join("summary.csv").display().to_string(),
            cause,
        })
    })?;
    let mut files = String::from("`map.pgm`/`map.yaml` (ROS map_server), `map.png`, `summary.csv`");
    let mut tracked = None;
    if let Some(clusters) = &mapped.clusters {
        let mut csv =
            String::from("frame,time_s,cluster,x_m,y_m,vx_mps,vy_mps,cells,dynamic_mass\n");
        let mut k_in_frame = (usize::MAX, 0);
        for (frame, t, c) in clusters {
            if k_in_frame.0 != *frame {
                k_in_frame = (*frame, 0);
            }
            csv.push_str(&format!(
                "{frame},{t:.6},{},{:.3},{:.3},{:.3},{:.3},{},{:.4}\n",
                k_in_frame.1,
                c.centroid[0],
                c.centroid[1],
                c.velocity[0],
                c.velocity[1],
                c.cells.len(),
                c.mass
            ));
            k_in_frame.1 += 1;
        }
        let path = out.join("tracking.csv");
        dsgrid_io::temp::write_atomic(&path, csv.as_bytes()).map_err(|cause| {
            EvalError::Output(dsgrid_sim::OutputError::Io {
                path: path.display().to_string(),
                cause,
            })
        })?;
        files.push_str(", `tracking.csv` (per frame the clusters of dynamic cells the HBOF found: centroid, mean velocity, cells, dynamic mass)");
        tracked = Some(clusters.len() as f64 / mapped.frames.max(1) as f64);
    }
    let mut headline = vec![
        (
            "revolutions fused".to_string(),
            mapped.scans.iter().sum::<usize>().to_string(),
        ),
        ("returns fused".to_string(), mapped.points.to_string()),
        ("occupied cells".to_string(), occupied.to_string()),
        ("empty cells".to_string(), free.to_string()),
    ];
    if let Some(per_frame) = tracked {
        headline.push((
            "clusters of dynamic cells per frame (mean)".to_string(),
            format!("{per_frame:.2}"),
        ));
    }
    let mut report = format!(
        "# {} — map of a recording\n\n{} from {} sensors.\n\n| quantity | value |\n|---|---:|\n",
        loaded.recording.name,
        g.describe(),
        loaded.recording.sensors.len()
    );
    for (q, v) in &headline {
        report.push_str(&format!("| {q} | {v} |\n"));
    }
    report.push_str(&format!(
        "\nA recording has no ground truth: the metrics that need one (confusion against the \
         truth, tracking errors) are left out. Files: {files}.\n"
    ));
    dsgrid_io::temp::write_atomic(&out.join("report.md"), report.as_bytes()).map_err(|cause| {
        EvalError::Output(dsgrid_sim::OutputError::Io {
            path: out.join("report.md").display().to_string(),
            cause,
        })
    })?;
    Ok(headline)
}
