//! Deskewing a sweep: a spinning LiDAR measures a revolution over its whole period (0.1 s at
//! 10 Hz), and a vehicle at 10 m/s moves a metre meanwhile. Placed with one pose — the
//! sensor's at the revolution's start — the last returns of a revolution land up to that
//! metre from where they were measured, and the offset turns with the azimuth: a wall beside
//! the road is drawn as a sheared band, and a parked car ahead seems to move as the vehicle
//! passes it. Each return is instead placed with the sensor's pose at its own firing time.
//!
//! A [`Sweep`] holds the sensor's world pose at [`KNOTS`]` + 1` even times over the returns'
//! time span; a return is placed by the two knots around its time, each applied to the
//! point and the results interpolated linearly. Between knots 3 ms apart (a 0.1 s sweep)
//! the vehicle's path is a straight line to within millimetres — an arc of radius `R` over a
//! chord `c` departs from it by `c²/(8R)`, 4 µm at 10 m/s on a 10 m radius — so the knots
//! add no error a grid could see, and cost two rigid transforms per return instead of an
//! interpolated rotation each.
//!
//! Where the poses come from is the caller's: the motion over the revolution (odometry, an
//! IMU, a simulator's truth) interpolated from the start pose ([`Sweep::moving`]), or a
//! trajectory sampled at any time ([`Sweep::sampled`], a recording's interpolated poses).
//! A sweep whose returns all share one time, or a pose without motion ([`Sweep::rigid`]),
//! places every return exactly as the start pose does.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

/// Segments between the knots of a moving sweep.
pub const KNOTS: usize = 32;

/// The sensor's world pose over one sweep, to place each return at its firing time.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Time of the first knot, s (the returns' clock).
    start: f32,
    /// Time between knots, s (0 for one knot).
    step: f32,
    /// World-from-sensor poses at `start + k · step`.
    knots: Vec<Isometry3<f32>>,
}

impl Sweep {
    /// Every return placed with `pose`, whatever its time.
    pub fn rigid(pose: Isometry3<f32>) -> Sweep {
        Sweep {
            start: 0.0,
            step: 0.0,
            knots: vec![pose],
        }
    }

    /// The sensor at `pose` at time 0 and at `pose · motion` at time `duration`, moving at a
    /// constant rate between (its translation and rotation interpolated linearly, the
    /// rotation about one axis). On a curve the straight line departs from the arc by the
    /// chord's `c²/(8R)`: 1.25 cm for a 1 m sweep on a 10 m radius, 1 mm at 125 m. Rigid where
    /// `duration` is not positive or the motion is the identity.
    pub fn moving(pose: Isometry3<f32>, motion: &Isometry3<f32>, duration: f32) -> Sweep {
        if !(duration > 0.0 && duration.is_finite()) || *motion == Isometry3::identity() {
            return Sweep::rigid(pose);
        }
        let identity = UnitQuaternion::identity();
        Sweep::sampled(0.0, duration, |t| {
            let f = t / duration;
            let rotation = identity
                .try_slerp(&motion.rotation, f, 1e-9)
                .unwrap_or(identity);
            let step = Isometry3::from_parts(
                (motion.translation.vector * f).into(),
                if f >= 1.0 { motion.rotation } else { rotation },
            );
            pose * step
        })
    }

    /// The sensor's pose sampled by `pose_at` at [`KNOTS`]` + 1` even times from `start` to
    /// `end` (the first return's time and the last's). Rigid at `pose_at(start)` where the
    /// span is empty or not finite.
    pub fn sampled(start: f32, end: f32, mut pose_at: impl FnMut(f32) -> Isometry3<f32>) -> Sweep {
        let span = end - start;
        if !(span > 0.0 && span.is_finite() && start.is_finite()) {
            return Sweep::rigid(pose_at(start));
        }
        let step = span / KNOTS as f32;
        let knots = (0..=KNOTS)
            .map(|k| {
                pose_at(if k == KNOTS {
                    end
                } else {
                    start + k as f32 * step
                })
            })
            .collect();
        Sweep { start, step, knots }
    }

    /// The sensor's poses at `knots.len()` even times from `start` to `end` (a path an IMU
    /// sampled, say). Rigid at the first where there is one, or the span is empty or not
    /// finite; the identity where there is none.
    pub fn from_knots(start: f32, end: f32, knots: Vec<Isometry3<f32>>) -> Sweep {
        let span = end - start;
        let n = knots.len();
        if n < 2 || !(span > 0.0 && span.is_finite() && start.is_finite()) {
            return Sweep::rigid(knots.first().copied().unwrap_or_else(Isometry3::identity));
        }
        Sweep {
            start,
            step: span / (n - 1) as f32,
            knots,
        }
    }

    /// Whether every return is placed with one pose.
    pub fn is_rigid(&self) -> bool {
        self.knots.len() == 1
    }

    /// The pose at the sweep's first knot.
    pub fn start_pose(&self) -> &Isometry3<f32> {
        &self.knots[0]
    }

    /// Where the knots around time `t` are and how far between: (first knot, fraction in
    /// [0, 1]). Times before the first knot, and a time that is not a number, take the
    /// first; times after the last take the last.
    fn locate(&self, t: f32) -> (usize, f32) {
        let last = self.knots.len() - 1;
        if last == 0 {
            return (0, 0.0);
        }
        let u = (t - self.start) / self.step;
        let u = if u > 0.0 { u.min(last as f32) } else { 0.0 };
        let k = (u as usize).min(last - 1);
        (k, u - k as f32)
    }

    /// A return measured at `p` in the sensor frame at time `t`, in the world.
    pub fn place(&self, p: &Point3<f32>, t: f32) -> Point3<f32> {
        let (k, f) = self.locate(t);
        let a = self.knots[k] * p;
        if f == 0.0 {
            return a;
        }
        let b = self.knots[k + 1] * p;
        a + (b - a) * f
    }

    /// The sensor's origin in the world at time `t`.
    pub fn origin(&self, t: f32) -> Point3<f32> {
        self.place(&Point3::origin(), t)
    }

    /// Every return placed at its time (`times` one per point), and the laser origins: one
    /// for all where the sweep is rigid, else one per return at its time.
    pub fn place_all(
        &self,
        points: &[Point3<f32>],
        times: &[f32],
    ) -> (Vec<Point3<f32>>, Vec<Point3<f32>>) {
        if self.is_rigid() || times.len() != points.len() {
            let pose = self.start_pose();
            return (
                points.iter().map(|p| pose * p).collect(),
                vec![pose.translation.vector.into()],
            );
        }
        let placed = points
            .iter()
            .zip(times)
            .map(|(p, &t)| self.place(p, t))
            .collect();
        (placed, times.iter().map(|&t| self.origin(t)).collect())
    }

    /// How far the sensor moves over the sweep, metres (first knot to last).
    pub fn travel(&self) -> f32 {
        let a: Vector3<f32> = self.knots[0].translation.vector;
        let b: Vector3<f32> = self.knots[self.knots.len() - 1].translation.vector;
        (b - a).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    fn pose(x: f32, y: f32, yaw: f32) -> Isometry3<f32> {
        Isometry3::from_parts(
            Translation3::new(x, y, 1.9),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        )
    }

    #[test]
    fn a_straight_drive_places_each_return_where_the_sensor_was_then() {
        // 10 m/s along x over 0.1 s: a return at 0.07 s is placed from x = 0.7.
        let start = pose(100.0, 50.0, 0.0);
        let motion = Isometry3::translation(1.0, 0.0, 0.0);
        let s = Sweep::moving(start, &motion, 0.1);
        assert!(!s.is_rigid());
        assert!((s.travel() - 1.0).abs() < 1e-5);
        let p = Point3::new(5.0, -3.0, 0.2);
        for (t, x) in [
            (0.0, 105.0),
            (0.07, 105.7),
            (0.1, 106.0),
            (0.2, 106.0),
            (-1.0, 105.0),
        ] {
            let w = s.place(&p, t);
            assert!(
                (w - Point3::new(x, 47.0, 2.1)).norm() < 1e-4,
                "t = {t}: {w}"
            );
        }
        assert!((s.origin(0.05) - Point3::new(100.5, 50.0, 1.9)).norm() < 1e-4);
        // A time that is not a number takes the start pose, never a NaN.
        assert_eq!(s.place(&p, f32::NAN), start * p);
    }

    #[test]
    fn a_turn_is_followed_between_the_knots_to_the_true_arc() {
        // 10 m/s on a 10 m radius (1 rad/s) for 0.1 s: the exact pose at every time, and a
        // return 30 m out placed within a millimetre of where the exact pose puts it; by the
        // constant-rate motion, within the chord's 1.25 cm departure from the arc.
        let exact = |t: f32| {
            let yaw = t;
            pose(10.0 * yaw.sin(), 10.0 * (1.0 - yaw.cos()), yaw)
        };
        let s = Sweep::sampled(0.0, 0.1, exact);
        let end = exact(0.0).inverse() * exact(0.1);
        let moving = Sweep::moving(exact(0.0), &end, 0.1);
        let p = Point3::new(30.0, 4.0, -1.0);
        let mut worst = (0.0f32, 0.0f32);
        for k in 0..=1000 {
            let t = k as f32 * 1e-4;
            let truth = exact(t) * p;
            worst.0 = worst.0.max((s.place(&p, t) - truth).norm());
            worst.1 = worst.1.max((moving.place(&p, t) - truth).norm());
        }
        // The single pose at the start is off by the drive itself.
        let rigid = (exact(0.0) * p - exact(0.1) * p).norm();
        assert!(rigid > 1.0, "{rigid}");
        assert!(worst.0 < 1e-3 && worst.1 < 1.3e-2, "{worst:?}");
    }

    #[test]
    fn knots_given_are_interpolated_at_their_own_spacing() {
        // Five poses 0.025 s apart along y: a return at 0.0375 s sits halfway between the
        // second and third; a path of one pose, or none, is rigid.
        let knots: Vec<_> = (0..5).map(|k| pose(0.0, k as f32, 0.0)).collect();
        let s = Sweep::from_knots(0.0, 0.1, knots.clone());
        let p = Point3::new(1.0, 0.0, 0.0);
        assert!((s.place(&p, 0.0375) - Point3::new(1.0, 1.5, 1.9)).norm() < 1e-5);
        assert!((s.place(&p, 0.1) - Point3::new(1.0, 4.0, 1.9)).norm() < 1e-5);
        assert!((s.travel() - 4.0).abs() < 1e-5);
        assert!(Sweep::from_knots(0.0, 0.1, knots[..1].to_vec()).is_rigid());
        // Two knots are a sweep: the start and the end.
        let two = Sweep::from_knots(0.0, 0.1, vec![knots[0], knots[4]]);
        assert!(!two.is_rigid());
        assert!((two.place(&p, 0.025) - Point3::new(1.0, 1.0, 1.9)).norm() < 1e-5);
        // A clock that does not start at 0 (a recording's, 0.5 s into a revolution):
        // times are taken from the first knot's.
        let late = Sweep::from_knots(0.5, 0.6, knots.clone());
        assert!((late.place(&p, 0.5375) - Point3::new(1.0, 1.5, 1.9)).norm() < 1e-5);
        assert!((late.place(&p, 0.4) - Point3::new(1.0, 0.0, 1.9)).norm() < 1e-5);
        let sampled = Sweep::sampled(0.5, 0.6, |t| pose(0.0, 40.0 * (t - 0.5), 0.0));
        assert!((sampled.place(&p, 0.5375) - Point3::new(1.0, 1.5, 1.9)).norm() < 1e-4);
        assert!(Sweep::from_knots(0.1, 0.1, knots.clone()).is_rigid());
        assert_eq!(
            Sweep::from_knots(0.0, 0.1, Vec::new()).start_pose(),
            &Isometry3::identity()
        );
    }

    #[test]
    fn one_time_or_no_motion_places_exactly_as_the_start_pose() {
        let start = pose(3.0, -2.0, 0.4);
        let points = [Point3::new(1.0, 2.0, 3.0), Point3::new(-4.0, 0.5, 0.0)];
        let plain: Vec<Point3<f32>> = points.iter().map(|p| start * p).collect();
        let moving = Sweep::moving(start, &Isometry3::translation(1.0, 0.0, 0.0), 0.1);
        let (placed, origins) = moving.place_all(&points, &[0.0, 0.0]);
        assert_eq!(placed, plain);
        assert_eq!(origins.len(), 2);
        for s in [
            Sweep::rigid(start),
            Sweep::moving(start, &Isometry3::identity(), 0.1),
            Sweep::moving(start, &Isometry3::translation(1.0, 0.0, 0.0), 0.0),
            Sweep::sampled(0.5, 0.5, |_| start),
        ] {
            assert!(s.is_rigid());
            let (placed, origins) = s.place_all(&points, &[0.0, 0.09]);
            assert_eq!(placed, plain);
            assert_eq!(origins, vec![Point3::new(3.0, -2.0, 1.9)]);
        }
    }
}
