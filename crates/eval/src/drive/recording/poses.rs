//! The poses of a recording's `base_link` in the map — read from TUM, KITTI or a bag's
//! transforms — and their interpolation in time.

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::scans::{RecordingScans, SensorScan};
use super::schema::{bad, mount, Recording};
use crate::EvalError;
use dsgrid_fusion::rules::MAX_COORDINATE_M;

/// Why a pose's translation is out of reach, if it is: a coordinate beyond
/// ±[`MAX_COORDINATE_M`] (a map's; a georeferenced trajectory is given from a local origin).
fn out_of_reach(t: [f64; 3]) -> Option<String> {
    let (axis, v) = ["x", "y", "z"]
        .into_iter()
        .zip(t)
        .find(|(_, v)| v.abs() > MAX_COORDINATE_M)?;
    Some(format!(
        "{axis} = {} m, expected within ±{} m of the map's origin (give a georeferenced trajectory from a local origin)",
        dsgrid_io::num::readable(v),
        dsgrid_io::num::readable(MAX_COORDINATE_M)
    ))
}

/// A first revolution shorter than this share of the period is partial (the capture
/// started mid-turn); revolutions end where the azimuth wraps, so a whole one lasts a period.
pub const PARTIAL_REVOLUTION: f64 = 0.9;

/// Timed poses, interpolated.
#[derive(Debug, Clone, Default)]
pub struct Poses {
    times: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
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
            if let Some(why) = out_of_reach([v[1], v[2], v[3]]) {
                return Err(bad(file, format!("line {}: {why}", k + 1)));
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
            if let Some(why) = out_of_reach([m[3], m[7], m[11]]) {
                return Err(bad(poses_file, format!("line {}: {why}", kp + 1)));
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
            if let Some(why) = out_of_reach(p.translation) {
                return Err(bad(
                    file,
                    format!("pose {k} ({} → {}): {why}", p.parent, p.child),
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

    /// Poses from LiDAR odometry on the recording's scans: a frame per revolution of the
    /// first sensor, holding every sensor's scans that start within one revolution period
    /// after it, each point's time counted from the frame's start (so the deskewing places
    /// the other sensors' scans too); above the ground as `dsgrid run --poses odometry`.
    pub fn odometry(recording: &Recording, dir: &Path, file: &Path) -> Result<Poses, EvalError> {
        let mut scans = RecordingScans::open(recording, dir)?;
        let period = scans.frame_period()?;
        let mounts: Vec<Isometry3<f64>> = recording.sensors.iter().map(mount).collect();
        let mut odometry =
            dsgrid_align::odometry::Odometry::new(dsgrid_align::odometry::OdometryParams {
                min_height: Some(crate::poses::ODOMETRY_MIN_HEIGHT_M),
                ..Default::default()
            });
        let (mut times, mut poses) = (Vec::new(), Vec::new());
        // The start of a partial first revolution, left out of the registration.
        let mut partial: Option<f64> = None;
        // The scans read and not yet behind every frame to come, in time order; the next
        // frame's revolution of the first sensor is at or after `from`.
        let mut window: std::collections::VecDeque<SensorScan> = Default::default();
        let (mut from, mut done) = (0, false);
        loop {
            while !done && !window.iter().skip(from).any(|s| s.1 == 0) {
                match scans.next_scan()? {
                    Some(s) => window.push_back(s),
                    None => done = true,
                }
            }
            let Some(mut at) = window.iter().skip(from).position(|s| s.1 == 0) else {
                break;
            };
            at += from;
            let t0 = window[at].0;
            // The frame ends where the first sensor's next revolution starts (a period
            // later at the capture's end): bounded by the next revolution itself, not by
            // t0 plus the median period, which a revolution a microsecond early would
            // fall inside, fused twice.
            while !done && !window.iter().skip(at + 1).any(|s| s.1 == 0) {
                match scans.next_scan()? {
                    Some(s) => window.push_back(s),
                    None => done = true,
                }
            }
            let end = window
                .iter()
                .skip(at + 1)
                .find(|s| s.1 == 0)
                .map_or(t0 + period, |s| s.0);
            while window.front().is_some_and(|s| s.0 < t0) {
                window.pop_front();
                at -= 1;
            }
            let (mut points, mut stamps) = (Vec::new(), Vec::new());
            let frame = window
                .iter()
                .enumerate()
                .filter(|(i, s)| *i == at || (s.1 != 0 && s.0 >= t0 && s.0 < end));
            for (_, (t, k, scan)) in frame {
                for p in scan {
                    points.push(mounts[*k] * nalgebra::Point3::from(p.xyz).cast::<f64>());
                    stamps.push(t - t0 + f64::from(p.time));
                }
            }
            // A capture that starts mid-turn: its first revolution, partial, is a map of
            // one sector that the next revolution's other sectors match wrongly (a static
            // VLP-16 indoors moved 0.19 m and turned 3° on it). Its pose is extrapolated
            // back from the first full revolutions instead.
            if times.is_empty() && partial.is_none() && end - t0 < PARTIAL_REVOLUTION * period {
                partial = Some(t0);
                from = at + 1;
                continue;
            }
            times.push(t0);
            poses.push(odometry.register(&points, &stamps, t0));
            from = at + 1;
        }
        if let Some(t) = partial {
            if times.is_empty() {
                // Only the partial revolution: it stands at the origin.
                times.push(t);
                poses.push(Isometry3::identity());
            } else {
                // Back at the first pair's velocity (none with one revolution), and the map
                // frame moved there, so that the first pose is the origin.
                let back = match (poses.first(), poses.get(1)) {
                    (Some(a), Some(b)) => {
                        let share = (t - times[0]) / (times[1] - times[0]);
                        a * dsgrid_align::odometry::fraction(&(a.inverse() * b), share)
                    }
                    _ => Isometry3::identity(),
                };
                let origin = back.inverse();
                for p in &mut poses {
                    *p = origin * *p;
                }
                times.insert(0, t);
                poses.insert(0, Isometry3::identity());
            }
        }
        if times.is_empty() {
            return Err(bad(
                file,
                "poses: Odometry: the first sensor has no scan".into(),
            ));
        }
        Ok(Poses { times, poses })
    }

    /// The poses of a sensor turned into those of `base_link`: `pose · mount⁻¹`.
    pub(super) fn through_mount(mut self, mount: &Isometry3<f64>) -> Poses {
        let inverse = mount.inverse();
        for p in &mut self.poses {
            *p *= inverse;
        }
        self
    }

    /// The times of the poses, s after the epoch.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The poses, one per time.
    pub fn poses(&self) -> &[Isometry3<f64>] {
        &self.poses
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A pose beyond ±10⁶ m is refused naming the file, line, axis and bound (it used to
    /// make a map whose origin was 10³⁰ m away and that held no cell).
    #[test]
    fn a_pose_out_of_the_maps_reach_is_refused() {
        let f = Path::new("p.tum");
        let ok = "0 1 2 3 0 0 0 1\n1 1e6 2 3 0 0 0 1\n";
        assert_eq!(Poses::tum(ok, f).unwrap().times().len(), 2);
        let e = Poses::tum("0 1 2 3 0 0 0 1\n1 1e30 2 3 0 0 0 1\n", f)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("p.tum") && e.contains("line 2: x = 1e30 m, expected within ±1000000 m"),
            "{e}"
        );
        let e = Poses::tum("0 1 2 -2e6 0 0 0 1\n", f)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1: z = -2000000 m"), "{e}");
        let (pf, tf) = (Path::new("poses.txt"), Path::new("times.txt"));
        let kitti = |y: &str| {
            Poses::kitti(
                (&format!("1 0 0 0 0 1 0 {y} 0 0 1 0\n"), pf),
                ("0.0\n", tf),
                0.0,
            )
        };
        assert!(kitti("5").is_ok());
        let e = kitti("1e7").unwrap_err().to_string();
        assert!(
            e.contains("poses.txt") && e.contains("line 1: y = 1e7 m"),
            "{e}"
        );
    }
}
