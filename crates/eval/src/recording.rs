//! Recorded data through the same fusion: a recording file names, per sensor, a VLP-16
//! capture and the sensor's mount, and a poses file of `base_link` in the map (TUM format:
//! `t x y z qx qy qz qw` per line, `t` in seconds after the Unix epoch). Each revolution of
//! each capture is placed with the pose at its first firing (linear in position, spherical
//! in rotation, between the two nearest poses; no deskew) and fused by the DS pipeline of
//! the config — the simulator is not involved.
//!
//! ```ron
//! Recording(
//!     name: "drive",
//!     sensors: [
//!         (name: "front_left", pcap: "pcap/front_left.pcap", position: (1.2, 0.7, 1.9), pitch: 4, yaw: 20),
//!     ],
//!     poses: Tum("poses.tum"),   // paths relative to the recording file
//! )
//! ```

use std::path::{Path, PathBuf};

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

/// One sensor of a recording.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedSensor {
    /// Name.
    pub name: String,
    /// Its VLP-16 capture (pcap), relative to the recording file.
    pub pcap: PathBuf,
    /// Only the packets from this IPv4 source (default: all data packets in the file).
    #[serde(default)]
    pub source: Option<[u8; 4]>,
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

/// The pose source of a recording.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum PoseSource {
    /// A TUM trajectory file of `base_link` in the map.
    Tum(PathBuf),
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
    }
    let poses = match &recording.poses {
        PoseSource::Tum(file) => {
            let file = dir.join(file);
            Poses::tum(&dsgrid_fusion::io::read_text(&file)?, &file)?
        }
    };
    Ok(Loaded {
        recording,
        dir,
        poses,
    })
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
}

/// Fuses every revolution of every capture, in time order, into a DS grid over the poses'
/// extent plus `margin` metres.
pub fn map(loaded: &Loaded, config: &PipelineConfig, margin: f64) -> Result<Mapped, EvalError> {
    let (x0, y0, x1, y1) = loaded.poses.extent();
    let geometry = GridGeometry::centered(
        (x0 + x1) / 2.0,
        (y0 + y1) / 2.0,
        x1 - x0 + 2.0 * margin,
        y1 - y0 + 2.0 * margin,
        config.grid.resolution,
    );
    crate::experiments::mapping::check_budget(&geometry)?;
    // Every revolution of every sensor: (time, sensor, scan).
    let mut scans = Vec::new();
    for (k, s) in loaded.recording.sensors.iter().enumerate() {
        let file = loaded.dir.join(&s.pcap);
        let bytes =
            dsgrid_io::read::input_bytes(&file).map_err(dsgrid_fusion::FusionError::Read)?;
        let capture = dsgrid_formats::recording::read_vlp16(&bytes, s.source)
            .map_err(|e| bad(&file, e.to_string()))?;
        for (scan, t) in capture.scans.into_iter().zip(capture.scan_start_us) {
            scans.push((t * 1e-6, k, scan));
        }
    }
    scans.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let n = loaded.recording.sensors.len();
    let (mut fused, mut unposed, mut points) = (vec![0; n], vec![0; n], 0);
    let mut pipeline = Pipeline::new(config, geometry);
    let mounts: Vec<Isometry3<f64>> = loaded.recording.sensors.iter().map(mount).collect();
    for (t, k, scan) in &scans {
        let Some(pose) = loaded.poses.at(*t) else {
            unposed[*k] += 1;
            continue;
        };
        let sensor = (pose * mounts[*k]).cast::<f32>();
        let world: Vec<Point3<f32>> = scan
            .iter()
            .map(|r| sensor * Point3::from(r.point))
            .collect();
        let origin = [Point3::from(sensor.translation.vector)];
        pipeline.add_scan(&world, &origin);
        // One cycle per revolution of the first sensor (its decay step).
        if *k == 0 {
            pipeline.end_cycle();
        }
        fused[*k] += 1;
        points += world.len();
    }
    Ok(Mapped {
        grid: pipeline.into_grid(),
        scans: fused,
        unposed,
        points,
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
    let headline = vec![
        (
            "revolutions fused".to_string(),
            mapped.scans.iter().sum::<usize>().to_string(),
        ),
        ("returns fused".to_string(), mapped.points.to_string()),
        ("occupied cells".to_string(), occupied.to_string()),
        ("empty cells".to_string(), free.to_string()),
    ];
    let mut report = format!(
        "# {} — map of a recording\n\n{} from {} sensors.\n\n| quantity | value |\n|---|---:|\n",
        loaded.recording.name,
        g.describe(),
        loaded.recording.sensors.len()
    );
    for (q, v) in &headline {
        report.push_str(&format!("| {q} | {v} |\n"));
    }
    report.push_str(
        "\nA recording has no ground truth: the metrics that need one (confusion against the \
         truth, tracking errors) are left out. Files: `map.pgm`/`map.yaml` (ROS map_server), \
         `map.png`, `summary.csv`.\n",
    );
    dsgrid_io::temp::write_atomic(&out.join("report.md"), report.as_bytes()).map_err(|cause| {
        EvalError::Output(dsgrid_sim::OutputError::Io {
            path: out.join("report.md").display().to_string(),
            cause,
        })
    })?;
    Ok(headline)
}
