//! Two-LiDAR extrinsic calibration from a ground plane and a wall (thesis App. B).
//!
//! Per sensor, RANSAC fits the ground among the points below the sensor (z < 0 in its
//! frame, the thesis's filter) and then a second plane among the rest; both normals are
//! turned towards the sensor, so each plane's distance from the sensor is positive.
//!
//! 1. **Roll, pitch, height** (Eq. B.1–B.6): Rodrigues' formula turns the ground normal
//!    p₁ into z: v = p₁ × z, s = |v|, c = p₁·z, R = I + V + V² (1 − c)/s² with V the
//!    cross-product matrix of v (the thesis writes v = z × p₁ for the rotation's inverse,
//!    its frame names read the other way). This
//!    takes sensor *i*'s frame to a temporary frame TMP′ᵢ whose origin lies on the ground
//!    below the sensor, which sits at (0, 0, dᵢ), dᵢ its ground distance.
//! 2. **Relative yaw** (Eq. B.7–B.9): the wall normal p₂ in TMP′₁ and TMP′₂, projected on
//!    the ground, differ by the yaw of sensor 2 relative to sensor 1; R_z of that angle
//!    after TMP′₂'s rotation takes sensor 2 into TMP = TMP′₁.
//! 3. **Translation** (Eq. B.10–B.13): sensor 2's distance to the wall fixes its offset
//!    along the wall normal; the measured distance `baseline` between the sensors fixes
//!    the rest up to a mirror image, which `side` (sensor 2 to the right or left of
//!    sensor 1) resolves. (This is the thesis's trigonometry written with the wall's full
//!    normal, so a wall that leans is handled too.)
//! 4. **Vehicle frame** (Eq. B.14–B.15): `base_link` on the ground halfway between the
//!    sensors, its x axis halfway between theirs; the mounts are the sensors in it.
//!
//! A scene the method cannot use is an error naming what is missing: too few points, no
//! ground or no second plane with enough inliers, a second plane (nearly) parallel to the
//! ground, or a baseline shorter than the sensors' difference in wall distance.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::plane::{fit, PlaneFit, RansacParams};

/// Which side of sensor 1 (looking along its x axis) sensor 2 is mounted on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// To the right (negative y), as `front_right` of `front_left`.
    Right,
    /// To the left.
    Left,
}

/// Settings of a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationParams {
    /// RANSAC settings of both planes.
    pub ransac: RansacParams,
    /// Fewest inliers of a plane.
    pub min_inliers: usize,
    /// Smallest angle between the ground and the second plane, degrees.
    pub min_plane_angle_deg: f64,
    /// Seed of RANSAC's draws.
    pub seed: u64,
}

impl Default for CalibrationParams {
    fn default() -> Self {
        CalibrationParams {
            ransac: RansacParams::default(),
            min_inliers: 200,
            min_plane_angle_deg: 30.0,
            seed: 1,
        }
    }
}

/// Why a scene cannot be calibrated.
#[derive(Debug, Clone, PartialEq)]
pub enum CalibrationError {
    /// A cloud with too few points.
    TooFewPoints {
        /// Sensor index (0 or 1).
        sensor: usize,
        /// Points in its cloud.
        found: usize,
        /// Points needed.
        needed: usize,
    },
    /// No ground plane with enough inliers below the sensor.
    NoGround {
        /// Sensor index.
        sensor: usize,
        /// Inliers of the best plane (0 if none).
        inliers: usize,
        /// Inliers needed.
        needed: usize,
    },
    /// No second plane with enough inliers.
    NoSecondPlane {
        /// Sensor index.
        sensor: usize,
        /// Inliers of the best plane off the ground (0 if none).
        inliers: usize,
        /// Inliers needed.
        needed: usize,
    },
    /// The second plane is (nearly) parallel to the ground.
    Parallel {
        /// Sensor index.
        sensor: usize,
        /// The angle between them, degrees.
        angle_deg: f64,
        /// The smallest angle accepted, degrees.
        needed_deg: f64,
    },
    /// The baseline is shorter than the sensors' offset along the wall normal.
    Baseline {
        /// The baseline given, metres.
        baseline: f64,
        /// The offset along the wall normal and height the planes give, metres.
        offset: f64,
    },
}

impl CalibrationError {
    /// The message with the sensors called by `names` (index 0 and 1) — what
    /// [`Display`](std::fmt::Display) writes with the names "0" and "1".
    pub fn describe(&self, names: [&str; 2]) -> String {
        let name = |sensor: &usize| names.get(*sensor).copied().unwrap_or("?");
        match self {
            CalibrationError::TooFewPoints { sensor, found, needed } => format!(
                "sensor {}: {found} points, expected at least {needed} (accumulate more frames)",
                name(sensor)
            ),
            CalibrationError::NoGround { sensor, inliers, needed } => format!(
                "sensor {}: no ground plane below the sensor ({inliers} inliers, expected at least {needed}); the vehicle must stand on flat ground",
                name(sensor)
            ),
            CalibrationError::NoSecondPlane { sensor, inliers, needed } => format!(
                "sensor {}: no second plane besides the ground ({inliers} inliers, expected at least {needed}); a wall must be in view of both sensors",
                name(sensor)
            ),
            CalibrationError::Parallel { sensor, angle_deg, needed_deg } => format!(
                "sensor {}: the second plane is {angle_deg:.1}° from the ground, expected at least {needed_deg}° (a wall, not a second ground)",
                name(sensor)
            ),
            CalibrationError::Baseline { baseline, offset } => format!(
                "the baseline {baseline:.3} m is shorter than the sensors' offset {offset:.3} m that the planes give; measure the distance between the sensor centres"
            ),
        }
    }
}

impl std::fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe(["0", "1"]))
    }
}

impl std::error::Error for CalibrationError {}

/// The planes found in one sensor's cloud, normals towards the sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorPlanes {
    /// The ground.
    pub ground: PlaneFit,
    /// The second plane (the wall).
    pub wall: PlaneFit,
}

/// A calibration's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Each sensor's mount in the vehicle frame (`base_link` on the ground halfway between
    /// the sensors, x halfway between their x axes).
    pub mounts: [Isometry3<f64>; 2],
    /// The planes of each sensor.
    pub planes: [SensorPlanes; 2],
}

impl Calibration {
    /// Sensor 2 in sensor 1's frame: the transform the method determines (the vehicle
    /// frame is a convention on top of it).
    pub fn relative(&self) -> Isometry3<f64> {
        self.mounts[0].inverse() * self.mounts[1]
    }
}

/// Rodrigues' rotation taking the unit vector `from` onto the unit vector `to`
/// (Eq. B.1–B.5).
pub fn rodrigues(from: &Vector3<f64>, to: &Vector3<f64>) -> Rotation3<f64> {
    let v = from.cross(to);
    let s = v.norm();
    let c = from.dot(to);
    if s < 1e-12 {
        if c > 0.0 {
            return Rotation3::identity();
        }
        // Opposite: half a turn about any axis normal to `from`.
        let axis = if from.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        return Rotation3::new(from.cross(&axis).normalize() * std::f64::consts::PI);
    }
    let k = Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0);
    Rotation3::from_matrix_unchecked(Matrix3::identity() + k + k * k * ((1.0 - c) / (s * s)))
}

/// The planes of one sensor's cloud.
fn planes(
    sensor: usize,
    points: &[Point3<f64>],
    params: &CalibrationParams,
) -> Result<SensorPlanes, CalibrationError> {
    let needed = params.min_inliers;
    if points.len() < 2 * needed {
        return Err(CalibrationError::TooFewPoints {
            sensor,
            found: points.len(),
            needed: 2 * needed,
        });
    }
    let origin = Point3::origin();
    let seed = dsgrid_io::seed::stream(params.seed, &[sensor as u64]);
    let below: Vec<usize> = (0..points.len()).filter(|&i| points[i].z < 0.0).collect();
    let ground = fit(points, &below, &params.ransac, seed)
        .filter(|g| g.inliers.len() >= needed)
        .ok_or_else(|| CalibrationError::NoGround {
            sensor,
            inliers: fit(points, &below, &params.ransac, seed).map_or(0, |g| g.inliers.len()),
            needed,
        })?;
    let ground = PlaneFit {
        plane: ground.plane.facing(&origin),
        ..ground
    };
    // The rest: off the ground by more than twice the inlier distance.
    let rest: Vec<usize> = (0..points.len())
        .filter(|&i| ground.plane.distance(&points[i]) > 2.0 * params.ransac.threshold)
        .collect();
    let wall = fit(points, &rest, &params.ransac, seed ^ 1);
    let wall = match wall {
        Some(w) if w.inliers.len() >= needed => w,
        w => {
            return Err(CalibrationError::NoSecondPlane {
                sensor,
                inliers: w.map_or(0, |w| w.inliers.len()),
                needed,
            })
        }
    };
    let angle = ground
        .plane
        .normal
        .dot(&wall.plane.normal)
        .abs()
        .min(1.0)
        .acos()
        .to_degrees();
    if angle < params.min_plane_angle_deg {
        return Err(CalibrationError::Parallel {
            sensor,
            angle_deg: angle,
            needed_deg: params.min_plane_angle_deg,
        });
    }
    let wall = PlaneFit {
        plane: wall.plane.facing(&origin),
        ..wall
    };
    Ok(SensorPlanes { ground, wall })
}

/// Heading (radians) of a vector projected on the ground.
fn heading(v: &Vector3<f64>) -> f64 {
    v.y.atan2(v.x)
}

/// The vehicle frame of two sensor poses given in a frame whose z = 0 is the ground: on the
/// ground halfway between the sensors, its x axis halfway between theirs (Eq. B.14–B.15).
pub fn vehicle_frame(sensors: &[Isometry3<f64>; 2]) -> Isometry3<f64> {
    let (h1, h2) = (
        heading(&(sensors[0].rotation * Vector3::x())),
        heading(&(sensors[1].rotation * Vector3::x())),
    );
    let dh =
        (h2 - h1 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    let mid = (sensors[0].translation.vector + sensors[1].translation.vector) / 2.0;
    Isometry3::from_parts(
        Translation3::new(mid.x, mid.y, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), h1 + dh / 2.0),
    )
}

/// Calibrates two sensors from their clouds (each in its own frame, e.g. a few frames of a
/// standing vehicle accumulated), the measured distance between their centres `baseline`
/// (metres) and the side sensor 2 is on.
pub fn calibrate(
    clouds: [&[Point3<f64>]; 2],
    baseline: f64,
    side: Side,
    params: &CalibrationParams,
) -> Result<Calibration, CalibrationError> {
    let p = [planes(0, clouds[0], params)?, planes(1, clouds[1], params)?];
    let z = Vector3::z();
    // 1. Each sensor into its TMP′: ground normal onto z, the sensor at its height.
    let r = [
        rodrigues(&p[0].ground.plane.normal, &z),
        rodrigues(&p[1].ground.plane.normal, &z),
    ];
    let h = [p[0].ground.plane.offset, p[1].ground.plane.offset];
    // 2. The wall normals in TMP′ᵢ; the yaw that turns sensor 2's onto sensor 1's.
    let w = [r[0] * p[0].wall.plane.normal, r[1] * p[1].wall.plane.normal];
    let yaw = heading(&w[0]) - heading(&w[1]);
    let r2 = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw) * r[1];
    // 3. Sensor 2's position in TMP (= TMP′₁, sensor 1 at (0, 0, h₁)). Its wall distance
    // e₂ = w·t₂ + c with c from sensor 1: e₁ = w·t₁ + c.
    let wn = w[0];
    let e = [p[0].wall.plane.offset, p[1].wall.plane.offset];
    let c = e[0] - wn.z * h[0];
    let a = wn.xy().norm();
    let u = wn.xy() / a;
    let q = (e[1] - c - wn.z * h[1]) / a;
    let horizontal2 = baseline * baseline - (h[1] - h[0]).powi(2);
    // (NaN from a degenerate plane fails too.)
    if horizontal2.partial_cmp(&(q * q)).is_none_or(|o| o.is_lt()) {
        return Err(CalibrationError::Baseline {
            baseline,
            offset: (q * q + (h[1] - h[0]).powi(2)).sqrt(),
        });
    }
    let along = (horizontal2 - q * q).sqrt();
    let left = nalgebra::Vector2::new(-u.y, u.x);
    let candidates = [q * u + along * left, q * u - along * left];
    let xy = match side {
        Side::Right => candidates.iter().min_by(|m, n| m.y.total_cmp(&n.y)),
        Side::Left => candidates.iter().max_by(|m, n| m.y.total_cmp(&n.y)),
    }
    .copied()
    .expect("two candidates");
    let t = [Vector3::new(0.0, 0.0, h[0]), Vector3::new(xy.x, xy.y, h[1])];
    let sensors = [
        Isometry3::from_parts(
            Translation3::from(t[0]),
            UnitQuaternion::from_rotation_matrix(&r[0]),
        ),
        Isometry3::from_parts(
            Translation3::from(t[1]),
            UnitQuaternion::from_rotation_matrix(&r2),
        ),
    ];
    // 4. The vehicle frame: halfway between the sensors on the ground, x halfway between
    // their x axes.
    let inverse = vehicle_frame(&sensors).inverse();
    Ok(Calibration {
        mounts: [inverse * sensors[0], inverse * sensors[1]],
        planes: p,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn rodrigues_turns_a_normal_onto_z() {
        for n in [
            Vector3::new(0.1, -0.05, 1.0),
            Vector3::new(-0.3, 0.2, 0.9),
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(1.0, 0.0, 0.0),
        ] {
            let n = n.normalize();
            let r = rodrigues(&n, &Vector3::z());
            assert!((r * n - Vector3::z()).norm() < 1e-12, "{n:?}");
            assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
            assert!((r.matrix().transpose() * r.matrix() - Matrix3::identity()).norm() < 1e-12);
        }
        // The minimal rotation: the axis is normal to both.
        let n = Vector3::new(0.2, 0.0, 1.0).normalize();
        let r = rodrigues(&n, &Vector3::z());
        let axis = r.axis().unwrap();
        assert!(axis.dot(&n).abs() < 1e-12 && axis.z.abs() < 1e-12);
    }

    /// Points of the planes z = 0 (ground, x 1–14 m, |y| < 8) and a wall through (7, 0) at
    /// yaw 15°, 3 m high, seen from a sensor at `mount` (in the world frame), with
    /// centimetre noise; and a few points elsewhere.
    fn scan(mount: &Isometry3<f64>, seed: u64) -> Vec<Point3<f64>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut world = Vec::new();
        for _ in 0..4000 {
            world.push(Point3::new(
                rng.random_range(1.0..14.0),
                rng.random_range(-8.0..8.0),
                rng.random_range(-0.01..0.01),
            ));
        }
        let (c, s) = (15f64.to_radians().cos(), 15f64.to_radians().sin());
        for _ in 0..3000 {
            let along = rng.random_range(-6.0..6.0);
            world.push(Point3::new(
                7.0 - s * along + rng.random_range(-0.01..0.01),
                c * along,
                rng.random_range(0.1..3.0),
            ));
        }
        for _ in 0..300 {
            world.push(Point3::new(
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(0.5..4.0),
            ));
        }
        let inv = mount.inverse();
        world.iter().map(|p| inv * p).collect()
    }

    fn mount(x: f64, y: f64, z: f64, roll: f64, pitch: f64, yaw: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(
                roll.to_radians(),
                pitch.to_radians(),
                yaw.to_radians(),
            ),
        )
    }

    #[test]
    fn the_planes_give_the_mounts() {
        let truth = [
            mount(1.2, 0.7, 1.9, 1.0, 4.0, 20.0),
            mount(1.25, -0.68, 1.85, -2.0, 3.0, -25.0),
        ];
        let clouds = [scan(&truth[0], 1), scan(&truth[1], 2)];
        let baseline = (truth[0].translation.vector - truth[1].translation.vector).norm();
        let cal = calibrate(
            [&clouds[0], &clouds[1]],
            baseline,
            Side::Right,
            &CalibrationParams::default(),
        )
        .unwrap();
        let want = truth[0].inverse() * truth[1];
        let got = cal.relative();
        let rotation = got.rotation.angle_to(&want.rotation).to_degrees();
        let translation = (got.translation.vector - want.translation.vector).norm();
        assert!(rotation < 0.3, "{rotation}°");
        assert!(translation < 0.02, "{translation} m");
        // Roll, pitch and height of each sensor over the ground, in the vehicle frame.
        for (m, t) in cal.mounts.iter().zip(&truth) {
            assert!((m.translation.z - t.translation.z).abs() < 0.01);
            let up = |i: &Isometry3<f64>| i.rotation.inverse() * Vector3::z();
            assert!(up(m).angle(&up(t)).to_degrees() < 0.3);
        }
        // The vehicle frame: on the ground halfway between the sensors, x between theirs.
        let mid = (cal.mounts[0].translation.vector + cal.mounts[1].translation.vector) / 2.0;
        assert!(mid.x.abs() < 1e-9 && mid.y.abs() < 1e-9 && mid.z > 1.8);
        let yaw = |i: &Isometry3<f64>| {
            (i.rotation * Vector3::x())
                .y
                .atan2((i.rotation * Vector3::x()).x)
        };
        assert!((yaw(&cal.mounts[0]) + yaw(&cal.mounts[1])).abs() < 1e-9);
        // Refinement by ICP of the overlapping clouds keeps an exact solution where it is.
        let refined = crate::refine::refine(&cal, [&clouds[0], &clouds[1]]);
        let r = refined.relative();
        assert!(r.rotation.angle_to(&want.rotation).to_degrees() < 0.3);
        assert!((r.translation.vector - want.translation.vector).norm() < 0.02);
        // From a start 1° and 5 cm off it comes back: rotation and the offsets the ground
        // and the wall observe.
        let off = Isometry3::from_parts(
            Translation3::new(0.03, 0.0, 0.04),
            UnitQuaternion::from_euler_angles(
                0.6f64.to_radians(),
                -0.5f64.to_radians(),
                0.6f64.to_radians(),
            ),
        );
        let start = want * off;
        let before = start.rotation.angle_to(&want.rotation).to_degrees();
        let back = crate::refine::refine_relative([&clouds[0], &clouds[1]], &start);
        let after = back.rotation.angle_to(&want.rotation).to_degrees();
        assert!(before > 0.9 && after < 0.1, "{before}° → {after}°");
        assert!((back.translation.vector.z - want.translation.vector.z).abs() < 0.01);
        // The mirror image on the other side.
        let left = calibrate(
            [&clouds[0], &clouds[1]],
            baseline,
            Side::Left,
            &CalibrationParams::default(),
        )
        .unwrap();
        assert!((left.relative().translation.vector - want.translation.vector).norm() > 0.5);
    }

    #[test]
    fn degenerate_scenes_name_what_is_missing() {
        let truth = mount(1.2, 0.7, 1.9, 0.0, 4.0, 20.0);
        let full = scan(&truth, 3);
        let p = CalibrationParams::default();
        // No wall: only the ground (the first 4000 points) and the scattered few.
        let ground: Vec<Point3<f64>> = full[..4000].iter().chain(&full[7000..]).copied().collect();
        let e = calibrate([&ground, &full], 1.4, Side::Right, &p).unwrap_err();
        assert!(
            matches!(e, CalibrationError::NoSecondPlane { sensor: 0, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("a wall must be in view"));
        // Too few points.
        let e = calibrate([&full, &full[..100]], 1.4, Side::Right, &p).unwrap_err();
        assert!(
            matches!(
                e,
                CalibrationError::TooFewPoints {
                    sensor: 1,
                    found: 100,
                    ..
                }
            ),
            "{e}"
        );
        // No ground below the sensor: only the wall.
        let wall: Vec<Point3<f64>> = full[4000..7000]
            .iter()
            .copied()
            .filter(|q| q.z >= 0.0)
            .collect();
        let e = calibrate([&wall, &full], 1.4, Side::Right, &p).unwrap_err();
        assert!(
            matches!(
                e,
                CalibrationError::NoGround { sensor: 0, .. }
                    | CalibrationError::TooFewPoints { .. }
            ),
            "{e}"
        );
        // A second plane parallel to the ground: a platform 1 m up instead of the wall.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let inv = truth.inverse();
        let mut flat = full[..4000].to_vec();
        for _ in 0..3000 {
            flat.push(
                inv * Point3::new(rng.random_range(3.0..9.0), rng.random_range(-3.0..3.0), 1.0),
            );
        }
        let e = calibrate([&flat, &full], 1.4, Side::Right, &p).unwrap_err();
        assert!(
            matches!(e, CalibrationError::Parallel { sensor: 0, .. }),
            "{e}"
        );
        // A baseline too short for the wall distances.
        let other = scan(&mount(0.0, -3.0, 1.9, 0.0, 4.0, -20.0), 4);
        let e = calibrate([&full, &other], 0.5, Side::Right, &p).unwrap_err();
        assert!(matches!(e, CalibrationError::Baseline { .. }), "{e}");
    }
}
