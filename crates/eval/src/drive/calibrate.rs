//! `dsgrid calibrate`: the two-LiDAR calibration of thesis App. B ([`dsgrid_align`]) on a
//! scenario's first frames or a recording's first revolutions, each sensor's clouds
//! accumulated in its own frame, scored against the mounts the input states.

use std::path::Path;

use dsgrid_align::calibration::{calibrate, Calibration, CalibrationParams, Side};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::EvalError;

/// A calibration and what it is compared with.
pub struct CalibrationRun {
    /// The sensors' names.
    pub names: [String; 2],
    /// The mounts the input states (the scenario's true ones, or a recording's).
    pub stated: [Isometry3<f64>; 2],
    /// The baseline used, metres.
    pub baseline: f64,
    /// Points per sensor.
    pub points: [usize; 2],
    /// The plane method's result (thesis App. B).
    pub calibration: Calibration,
    /// The plane result refined by point-to-plane ICP of the clouds
    /// ([`dsgrid_align::refine`]), for comparison: on the simulated ground-and-wall scene it
    /// does not improve on the planes, so the plane mounts are the ones written.
    pub refined: Calibration,
}

fn bad(input: &str, message: String) -> EvalError {
    EvalError::Recording {
        file: input.to_string(),
        message,
    }
}

/// Calibrates from two sensors' clouds (sensor frames) and their stated mounts; `baseline`
/// defaults to the stated mounts' distance (what a tape measure gives).
pub fn run(
    input: &str,
    names: [String; 2],
    clouds: [Vec<Point3<f64>>; 2],
    stated: [Isometry3<f64>; 2],
    baseline: Option<f64>,
    side: Option<Side>,
) -> Result<CalibrationRun, EvalError> {
    let measured = (stated[0].translation.vector - stated[1].translation.vector).norm();
    let baseline = baseline.unwrap_or(measured);
    if !(baseline.is_finite() && baseline > 0.0) {
        return Err(bad(
            input,
            format!("--baseline: expected a positive distance in metres, found {baseline}"),
        ));
    }
    // Sensor 2's side from the stated mounts unless given.
    let side = side.unwrap_or_else(|| {
        let rel = stated[0].inverse() * stated[1];
        if rel.translation.y < 0.0 {
            Side::Right
        } else {
            Side::Left
        }
    });
    let calibration = calibrate(
        [&clouds[0], &clouds[1]],
        baseline,
        side,
        &CalibrationParams::default(),
    )
    .map_err(|e| bad(input, e.describe([&names[0], &names[1]])))?;
    let refined = dsgrid_align::refine::refine(&calibration, [&clouds[0], &clouds[1]]);
    Ok(CalibrationRun {
        names,
        stated,
        baseline,
        points: [clouds[0].len(), clouds[1].len()],
        calibration,
        refined,
    })
}

/// The first `frames` frames of a two-sensor scenario, simulated and calibrated.
pub fn from_scenario(
    scenario: &dsgrid_sim::Scenario,
    input: &str,
    frames: usize,
    baseline: Option<f64>,
    side: Option<Side>,
) -> Result<CalibrationRun, EvalError> {
    if scenario.sensors.len() != 2 {
        return Err(bad(
            input,
            format!(
                "sensors: calibration needs two, found {}",
                scenario.sensors.len()
            ),
        ));
    }
    let sim = dsgrid_sim::Simulator::new(scenario);
    let mut clouds = [Vec::new(), Vec::new()];
    for k in 0..frames.min(sim.frame_count()) {
        for (c, scan) in clouds.iter_mut().zip(&sim.frame(k).scans) {
            c.extend(scan.points_in_sensor.iter().map(|p| p.cast::<f64>()));
        }
    }
    let mount = |i: usize| dsgrid_sim::simulator::mount_of(&scenario.sensors[i]).cast::<f64>();
    run(
        input,
        [
            scenario.sensors[0].name.clone(),
            scenario.sensors[1].name.clone(),
        ],
        clouds,
        [mount(0), mount(1)],
        baseline,
        side,
    )
}

/// The first `frames` revolutions (or clouds) of each sensor of a two-sensor recording.
pub fn from_recording(
    loaded: &crate::drive::recording::Loaded,
    input: &str,
    frames: usize,
    baseline: Option<f64>,
    side: Option<Side>,
) -> Result<CalibrationRun, EvalError> {
    let sensors = &loaded.recording.sensors;
    if sensors.len() != 2 {
        return Err(bad(
            input,
            format!("sensors: calibration needs two, found {}", sensors.len()),
        ));
    }
    let mut clouds = [Vec::new(), Vec::new()];
    let mut taken = [0usize; 2];
    let mut scans = crate::drive::recording::RecordingScans::open(&loaded.recording, &loaded.dir)?;
    while taken.iter().any(|&n| n < frames) {
        let Some((_, k, scan)) = scans.next_scan()? else {
            break;
        };
        if taken[k] < frames {
            taken[k] += 1;
            clouds[k].extend(scan.iter().map(|p| Point3::from(p.xyz).cast::<f64>()));
        }
    }
    run(
        input,
        [sensors[0].name.clone(), sensors[1].name.clone()],
        clouds,
        [
            crate::drive::recording::mount(&sensors[0]),
            crate::drive::recording::mount(&sensors[1]),
        ],
        baseline,
        side,
    )
}

/// Roll, pitch, yaw of a mount in degrees (the scenario's convention).
fn euler_deg(m: &Isometry3<f64>) -> (f64, f64, f64) {
    let (r, p, y) = m.rotation.euler_angles();
    (r.to_degrees(), p.to_degrees(), y.to_degrees())
}

impl CalibrationRun {
    /// The calibrated mounts (the plane method's) in the scenario's sensor syntax, paste-able.
    pub fn mounts_ron(&self) -> String {
        let mut s = String::from(
            "// dsgrid calibrate: the mounts in the calibrated vehicle frame (on the ground halfway\n// between the sensors, x halfway between their x axes; thesis Eq. B.14–B.15).\n",
        );
        for (name, m) in self.names.iter().zip(&self.calibration.mounts) {
            let t = m.translation.vector;
            let (r, p, y) = euler_deg(m);
            s.push_str(&format!(
                "(name: \"{name}\", position: ({:.4}, {:.4}, {:.4}), roll: {r:.3}, pitch: {p:.3}, yaw: {y:.3}),\n",
                t.x, t.y, t.z
            ));
        }
        s
    }

    /// Rotation (degrees) and translation (metres) error of sensor 2 in sensor 1's frame
    /// against the stated mounts: of the plane method.
    pub fn relative_error(&self) -> (f64, f64) {
        self.error_of(&self.calibration)
    }

    /// The same for the refined result.
    pub fn refined_error(&self) -> (f64, f64) {
        self.error_of(&self.refined)
    }

    fn error_of(&self, c: &Calibration) -> (f64, f64) {
        let want = self.stated[0].inverse() * self.stated[1];
        let got = c.relative();
        (
            got.rotation.angle_to(&want.rotation).to_degrees(),
            (got.translation.vector - want.translation.vector).norm(),
        )
    }

    /// Per sensor: the error of its up direction (degrees: roll and pitch over the ground)
    /// and of its height over the ground (metres).
    pub fn ground_errors(&self) -> [(f64, f64); 2] {
        let up = |m: &Isometry3<f64>| m.rotation.inverse() * Vector3::z();
        [0, 1].map(|i| {
            let (m, t) = (&self.calibration.mounts[i], &self.stated[i]);
            (
                up(m).angle(&up(t)).to_degrees(),
                m.translation.z - t.translation.z,
            )
        })
    }

    /// The fitted planes as CSV: sensor, plane, normal, distance from the sensor, inliers, RMS.
    pub fn planes_csv(&self) -> String {
        let mut s =
            String::from("sensor,plane,normal_x,normal_y,normal_z,distance_m,inliers,rms_m\n");
        for (name, p) in self.names.iter().zip(&self.calibration.planes) {
            for (what, f) in [("ground", &p.ground), ("wall", &p.wall)] {
                let n = f.plane.normal;
                s.push_str(&format!(
                    "{name},{what},{:.6},{:.6},{:.6},{:.4},{},{:.4}\n",
                    n.x,
                    n.y,
                    n.z,
                    f.plane.offset,
                    f.inliers.len(),
                    f.rms
                ));
            }
        }
        s
    }

    /// A readable summary.
    pub fn summary(&self) -> String {
        let (rot, tr) = self.relative_error();
        let g = self.ground_errors();
        let mut s = self.mounts_ron();
        s.push_str(&format!(
            "\nclouds: {} and {} points; baseline {:.3} m\n",
            self.points[0], self.points[1], self.baseline
        ));
        let (rrot, rtr) = self.refined_error();
        s.push_str(&format!(
            "{} relative to {} against the stated mounts: rotation error {rot:.3}°, translation error {:.1} cm (planes); refined by ICP {rrot:.3}°, {:.1} cm\n",
            self.names[1],
            self.names[0],
            tr * 100.0,
            rtr * 100.0
        ));
        for (name, (up, h)) in self.names.iter().zip(g) {
            s.push_str(&format!(
                "{name}: roll/pitch error {up:.3}°, height error {:.1} cm\n",
                h * 100.0
            ));
        }
        s
    }

    /// Writes `mounts.ron`, `planes.csv` and `summary.txt` into `out`.
    pub fn write(&self, out: &Path) -> Result<(), EvalError> {
        for (file, text) in [
            ("mounts.ron", self.mounts_ron()),
            ("planes.csv", self.planes_csv()),
            ("summary.txt", self.summary()),
        ] {
            let path = out.join(file);
            dsgrid_io::temp::write_atomic(&path, text.as_bytes())?;
        }
        Ok(())
    }
}
