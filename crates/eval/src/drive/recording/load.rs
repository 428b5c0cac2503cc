//! A recording file read and checked, with its poses and the mounts its ground gave.

use std::path::{Path, PathBuf};

use super::bag_file;
use super::ground_mount;
use super::poses::Poses;
use super::schema::*;
use crate::EvalError;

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
    check_sensors(path, &recording)?;
    let mounts = ground_mounts(path, &mut recording, &dir)?;
    let poses = read_poses(path, &recording, &dir)?;
    Ok(Loaded {
        path: path.to_path_buf(),
        recording,
        dir,
        poses,
        mounts,
    })
}

/// Each sensor's mount within bounds, one source of data, a known model.
fn check_sensors(path: &Path, recording: &Recording) -> Result<(), EvalError> {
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
    Ok(())
}

/// Per sensor with `height: Auto`, the mount its own ground gives, written into its
/// position's z, roll and pitch.
fn ground_mounts(
    path: &Path,
    recording: &mut Recording,
    dir: &Path,
) -> Result<Vec<Option<ground_mount::GroundMount>>, EvalError> {
    let mut mounts = Vec::new();
    for (i, s) in recording.sensors.iter_mut().enumerate() {
        if s.height != Height::Auto {
            mounts.push(None);
            continue;
        }
        let mut source = super::scans::SensorScans::open(s, dir)?;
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
    Ok(mounts)
}

/// The poses of `base_link` from the recording's source.
fn read_poses(path: &Path, recording: &Recording, dir: &Path) -> Result<Poses, EvalError> {
    Ok(match &recording.poses {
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
        PoseSource::Odometry => Poses::odometry(recording, dir, path)?,
    })
}
