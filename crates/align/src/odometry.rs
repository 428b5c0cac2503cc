//! LiDAR odometry in the manner of KISS-ICP (Vizzo et al., RA-L 2023): each scan is
//! registered against a local map of the scans before it.
//!
//! Per scan, with its points in the vehicle frame and each point's time after the scan's
//! reference time (the pose being estimated):
//!
//! 1. **Prediction**: the constant-velocity model — the last pose times the last motion,
//!    scaled to the time between the scans' mean firing times (the scans' own times, not a
//!    nominal period: a partial revolution or a late one is predicted at its time).
//! 2. **Deskewing** (optional): a point fired τ seconds after the reference time is moved
//!    by the fraction (τ − τ̄)/Δt of the last motion, τ̄ the scan's mean firing time and Δt
//!    the time the last motion took — into the frame of the vehicle at τ̄, as KISS-ICP
//!    deskews to the middle of the sweep. (To the reference time instead, a motion
//!    estimated too long pushes the next scan back by half its error, and the poses
//!    oscillate: measured on urban_static, worst error 27 % of the path against 2 % without
//!    deskewing.) The pose registered is the vehicle's at τ̄; [`Odometry::poses`] gives it
//!    at the reference time, moved back by the last velocity.
//!
//!    **Bootstrap**: the second scan, the first with a motion to learn from, is registered
//!    again up to [`BOOTSTRAP_ROUNDS`] times with both scans deskewed by the velocity the
//!    last round gave (the map made anew from the first). Without it the first velocity
//!    comes from two smeared scans and is wrong at speed: on the HDL-32E drive of the real
//!    captures (GPRMC 14.9 m/s) the first pairs read 21 and 20 m/s, with it 15.2 and 15.2.
//! 3. **Downsampling**: points within `[min_range, max_range]`, one per voxel of half the
//!    map's voxel size (what the map gets), and of those one per 1.5 voxel sizes (what is
//!    registered).
//! 4. **Registration**: point-to-point ICP against the map's nearest neighbours
//!    ([`crate::voxel::VoxelMap`]), correspondences up to 3σ, a Geman–McClure kernel of
//!    scale σ/3, Gauss–Newton steps on SE(3) until the step is below `convergence`.
//! 5. **Adaptive threshold**: σ is the RMS of the deviations between prediction and result
//!    over the scans that moved more than `min_motion` (a deviation counts a rotation θ as
//!    the 2·max_range·sin(θ/2) it moves a point at the range limit), `initial_threshold`
//!    until one did.
//! 6. **Map update**: the downsampled points at the new pose; voxels beyond `max_range` of
//!    it are dropped.
//!
//! A registration that fails — fewer than [`MIN_CORRESPONDENCES`] correspondences, a
//! Gauss–Newton step beyond the correspondence distance, a pose that is not finite or that
//! deviates from the prediction by more than `max_range` — is
//! counted in [`Odometry::rejected`] and the prediction stands (without this guard one
//! ill-conditioned scan of urban_static sent the poses to infinity).
//!
//! Measured on urban_static (both sensors through their mounts, `cargo test -p dsgrid-eval
//! --test odometry`): above the ground (`min_height: Some(0.3)`) the 138 m drive ends within
//! 0.1 % of its length, worst error 1.2 % of it, ~11 ms of registration per frame; with
//! every point, as KISS-ICP, the ground's rings pull towards standing still (end ratio 0.74
//! over the first 6 s, as KISS-ICP itself shows on these scans).
//!
//! Correspondences are searched in parallel and their sums accumulated in point order, so
//! the poses are bit-identical for any thread count.

use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6,
};
use rayon::prelude::*;

use crate::voxel::{downsample, VoxelMap};

/// Settings of the odometry (KISS-ICP's defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryParams {
    /// Points farther than this are left out, metres; also the map's radius.
    pub max_range: f64,
    /// Points nearer than this are left out (the vehicle itself), metres.
    pub min_range: f64,
    /// The map's voxel size, metres (KISS-ICP: max_range / 100).
    pub voxel_size: f64,
    /// Points per map voxel.
    pub max_points_per_voxel: usize,
    /// σ before any scan moved, metres.
    pub initial_threshold: f64,
    /// Deviations of scans that moved less than this are not counted, metres.
    pub min_motion: f64,
    /// Most Gauss–Newton iterations per scan.
    pub max_iterations: usize,
    /// A step smaller than this ends the registration.
    pub convergence: f64,
    /// Deskew the scans with the constant-velocity model.
    pub deskew: bool,
    /// Leave out points lower than this over the vehicle frame's ground plane (z = 0),
    /// metres (default `None`: every point, as KISS-ICP). On dsgrid's simulated streets the
    /// ground's ring pattern pulls a point-to-point registration towards standing still.
    pub min_height: Option<f64>,
}

impl Default for OdometryParams {
    fn default() -> Self {
        OdometryParams {
            max_range: 100.0,
            min_range: 1.0,
            voxel_size: 1.0,
            max_points_per_voxel: 20,
            initial_threshold: 2.0,
            min_motion: 0.1,
            max_iterations: 500,
            convergence: 1e-4,
            deskew: true,
            min_height: None,
        }
    }
}

/// The odometry's state.
#[derive(Debug, Clone)]
pub struct Odometry {
    params: OdometryParams,
    map: VoxelMap,
    /// Poses at each scan's mean firing time (registered, and the motion model's).
    mean_poses: Vec<Isometry3<f64>>,
    /// Each scan's mean firing time, seconds (the clock of `start`).
    mean_times: Vec<f64>,
    /// Each scan's reference time (`start`), seconds.
    starts: Vec<f64>,
    /// Poses at each scan's reference time.
    poses: Vec<Isometry3<f64>>,
    /// The inverse of the first scan's pose at its reference time, in the frame of its
    /// mean firing time: what makes the first reference pose the identity.
    first: Isometry3<f64>,
    /// The first scan's usable points, kept until the second is registered: both are
    /// deskewed again with the velocity the pair gives ([`BOOTSTRAP_ROUNDS`]).
    first_scan: Option<Scan>,
    model_sse: f64,
    model_samples: usize,
    /// Gauss–Newton iterations of the last registration.
    pub last_iterations: usize,
    /// Registrations rejected so far (the prediction used instead).
    pub rejected: usize,
}

/// Fewest correspondences of a trusted registration (six unknowns, and margin).
pub const MIN_CORRESPONDENCES: usize = 30;

/// Most registrations of the second scan, each with both scans deskewed by the velocity
/// the last one gave. Without them the first velocity is the one of two scans that are not
/// deskewed: of a car at 15 m/s, a partial first revolution matched where the second
/// revolution fired 77 ms later, not the 60 ms between their mean times (the first pair
/// 29 % fast, measured on the HDL-32E drive of `../shared/real`).
pub const BOOTSTRAP_ROUNDS: usize = 5;

/// A bootstrap round that moves the second pose less than this ends the rounds, metres.
const BOOTSTRAP_CONVERGED_M: f64 = 1e-3;

/// A scan's usable points with their firing times after its mean firing time.
#[derive(Debug, Clone)]
struct Scan {
    points: Vec<Point3<f64>>,
    /// Seconds after the mean firing time (all 0 for a scan without times).
    offsets: Vec<f64>,
    /// Whether the scan had a time per point.
    timed: bool,
}

impl Scan {
    /// The points `deskew`ed by `motion` taken over `took` seconds, each to the frame of
    /// the vehicle at the mean firing time (or as they are, without times).
    fn deskewed(&self, motion: &Isometry3<f64>, took: f64) -> Vec<Point3<f64>> {
        if !self.timed {
            return self.points.clone();
        }
        self.points
            .iter()
            .zip(&self.offsets)
            .map(|(q, &dt)| fraction(motion, dt / took) * q)
            .collect()
    }
}

/// Shortest time between two scans' mean firing times that a velocity is taken over,
/// seconds (two scans with one time would otherwise divide by zero).
const MIN_STEP_S: f64 = 1e-4;

/// The rotation of an axis-angle vector and the translation, as an isometry.
fn exp(dx: &Vector6<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(dx[0], dx[1], dx[2]),
        UnitQuaternion::from_scaled_axis(Vector3::new(dx[3], dx[4], dx[5])),
    )
}

/// The fraction `s` of a motion: translation scaled, rotation by the same share of its
/// angle (`s` outside [0, 1] extrapolates at the same constant velocity).
pub fn fraction(motion: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(motion.translation.vector * s),
        UnitQuaternion::from_scaled_axis(motion.rotation.scaled_axis() * s),
    )
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl Odometry {
    /// An odometry that has seen nothing.
    pub fn new(params: OdometryParams) -> Odometry {
        Odometry {
            params,
            map: VoxelMap::new(params.voxel_size, params.max_points_per_voxel),
            mean_poses: Vec::new(),
            mean_times: Vec::new(),
            starts: Vec::new(),
            poses: Vec::new(),
            first: Isometry3::identity(),
            first_scan: None,
            model_sse: 0.0,
            model_samples: 0,
            last_iterations: 0,
            rejected: 0,
        }
    }

    /// The poses so far at each scan's reference time, the first scan's the identity.
    pub fn poses(&self) -> &[Isometry3<f64>] {
        &self.poses
    }

    /// The current σ of the adaptive threshold, metres.
    pub fn sigma(&self) -> f64 {
        if self.model_samples == 0 {
            self.params.initial_threshold
        } else {
            (self.model_sse / self.model_samples as f64).sqrt()
        }
    }

    /// The last motion (pose before last to last) and the seconds it took; the identity
    /// over one second before two scans.
    fn last_motion(&self) -> (Isometry3<f64>, f64) {
        match self.mean_poses.len() {
            0 | 1 => (Isometry3::identity(), 1.0),
            n => (
                self.mean_poses[n - 2].inverse() * self.mean_poses[n - 1],
                (self.mean_times[n - 1] - self.mean_times[n - 2]).max(MIN_STEP_S),
            ),
        }
    }

    /// The motion over `dt` seconds at the last motion's constant velocity.
    fn motion_over(&self, dt: f64) -> Isometry3<f64> {
        let (motion, took) = self.last_motion();
        fraction(&motion, dt / took)
    }

    /// The scan's usable points (within range, above `min_height`), each with its firing
    /// time less the scan's mean, and that mean firing time (`start` plus the mean offset).
    fn usable_scan(&self, points: &[Point3<f64>], times: &[f64], start: f64) -> (Scan, f64) {
        let p = self.params;
        let usable = |q: &Point3<f64>| {
            let r = q.coords.norm();
            r >= p.min_range
                && r <= p.max_range
                && r.is_finite()
                && p.min_height.is_none_or(|h| q.z >= h)
        };
        let timed = times.len() == points.len()
            && !points.is_empty()
            && times.iter().all(|t| t.is_finite());
        let mean_offset = if timed {
            times.iter().sum::<f64>() / times.len() as f64
        } else {
            0.0
        };
        let mean_time = start + mean_offset;
        let (mut kept_points, mut offsets) = (Vec::new(), Vec::new());
        for (i, q) in points.iter().enumerate() {
            if usable(q) {
                kept_points.push(*q);
                offsets.push(if timed { times[i] - mean_offset } else { 0.0 });
            }
        }
        let scan = Scan {
            points: kept_points,
            offsets,
            timed,
        };
        (scan, mean_time)
    }

    /// Registers a scan: `points` in the vehicle frame, `times[i]` the seconds point i was
    /// fired after `start`, the scan's reference time (empty: all at it), seconds on any
    /// clock that increases from scan to scan. Returns the scan's pose at `start`.
    ///
    /// The motion model runs on these times, not on a nominal period: a partial first or
    /// last revolution (a capture that starts or ends mid-turn) or a late one is predicted,
    /// deskewed and placed at its own times.
    pub fn register(
        &mut self,
        points: &[Point3<f64>],
        times: &[f64],
        start: f64,
    ) -> Isometry3<f64> {
        let p = self.params;
        let (scan, mean_time) = self.usable_scan(points, times, start);
        // The motion from the last scan's mean firing time to this one's.
        let since = self.mean_times.last().map_or(0.0, |&last| mean_time - last);
        let motion = self.motion_over(since);
        // The usable points, each deskewed by the motion between its firing time and the
        // scan's mean one, at the last velocity.
        let (last_motion, took) = self.last_motion();
        let deskewed;
        let frame: &[Point3<f64>] = if p.deskew && self.mean_poses.len() >= 2 {
            deskewed = scan.deskewed(&last_motion, took);
            &deskewed
        } else {
            &scan.points
        };
        let kept = downsample(frame, 0.5 * p.voxel_size);
        let source = downsample(&kept, 1.5 * p.voxel_size);
        let mut prediction = self
            .mean_poses
            .last()
            .map_or(Isometry3::identity(), |last| last * motion);
        // Products of rotations drift off the unit sphere; kept on it, a long run of
        // predictions cannot grow without bound.
        prediction.rotation.renormalize();
        let sigma = self.sigma();
        let registered = if self.map.is_empty() {
            None
        } else {
            self.align(&source, prediction, 3.0 * sigma, sigma / 3.0)
        };
        // A registration that fails (too few correspondences, a step beyond the
        // correspondence distance, a pose not finite) is not trusted: the prediction
        // stands, and its deviation is not counted.
        let model_error = |pose: &Isometry3<f64>| {
            let deviation = prediction.inverse() * pose;
            deviation.translation.vector.norm()
                + 2.0 * p.max_range * (deviation.rotation.angle() / 2.0).sin()
        };
        // A result that moves farther from the prediction than the map reaches is no
        // registration either (a scene without structure: open ground under a rolling body).
        let registered = registered.filter(|pose| model_error(pose) <= p.max_range);
        self.rejected += usize::from(!self.map.is_empty() && registered.is_none());
        let pose = registered.unwrap_or(prediction);
        let error = if registered.is_some() {
            model_error(&pose)
        } else {
            0.0
        };
        if error > p.min_motion {
            self.model_sse += error * error;
            self.model_samples += 1;
        }
        // The second scan: both deskewed again by the velocity the pair gives, until the
        // pose settles.
        let (pose, kept) = match (self.first_scan.take(), registered) {
            (Some(first), Some(pose)) if p.deskew && first.timed && scan.timed => self
                .bootstrap(&first, &scan, pose, mean_time, sigma)
                .unwrap_or((pose, kept)),
            _ => (pose, kept),
        };
        if self.mean_poses.is_empty() {
            self.first_scan = Some(scan);
        }
        self.map.add(&kept, &pose);
        self.map
            .keep_within(&Point3::from(pose.translation.vector), p.max_range);
        self.mean_poses.push(pose);
        self.mean_times.push(mean_time);
        self.starts.push(start);
        // Back from the mean firing time to the reference time by the velocity now known;
        // the first scan's reference frame is the odometry's origin, placed once a velocity
        // is known (the second scan): until then the first pose stands for it.
        let back = |odo: &Odometry, k: usize| {
            odo.mean_poses[k] * odo.motion_over(odo.starts[k] - odo.mean_times[k])
        };
        if self.poses.len() < 2 {
            self.first = back(self, 0).inverse();
            self.poses.clear();
            for k in 0..self.mean_poses.len() {
                let at = self.first * back(self, k);
                self.poses.push(at);
            }
        } else {
            let at = self.first * back(self, self.mean_poses.len() - 1);
            self.poses.push(at);
        }
        *self.poses.last().expect("a pose was just added")
    }

    /// The second scan registered again, both it and the first (whose points make the map
    /// anew) deskewed by the velocity of the last registration, up to [`BOOTSTRAP_ROUNDS`]
    /// times: the pose and the map points of the second scan, or `None` (the map as it
    /// was) where a round fails to register.
    fn bootstrap(
        &mut self,
        first: &Scan,
        second: &Scan,
        mut pose: Isometry3<f64>,
        mean_time: f64,
        sigma: f64,
    ) -> Option<(Isometry3<f64>, Vec<Point3<f64>>)> {
        let p = self.params;
        let (origin, t0) = (self.mean_poses[0], self.mean_times[0]);
        let took = (mean_time - t0).max(MIN_STEP_S);
        let before = self.map.clone();
        let mut kept = Vec::new();
        for _ in 0..BOOTSTRAP_ROUNDS {
            let motion = origin.inverse() * pose;
            let mut map = VoxelMap::new(p.voxel_size, p.max_points_per_voxel);
            map.add(
                &downsample(&first.deskewed(&motion, took), 0.5 * p.voxel_size),
                &origin,
            );
            self.map = map;
            kept = downsample(&second.deskewed(&motion, took), 0.5 * p.voxel_size);
            let source = downsample(&kept, 1.5 * p.voxel_size);
            let Some(next) = self.align(&source, pose, 3.0 * sigma, sigma / 3.0) else {
                self.map = before;
                return None;
            };
            let moved = (pose.inverse() * next).translation.vector.norm();
            pose = next;
            if moved < BOOTSTRAP_CONVERGED_M {
                break;
            }
        }
        Some((pose, kept))
    }

    /// Point-to-point ICP of `source` (vehicle frame) against the map from `initial`; `None`
    /// when fewer than [`MIN_CORRESPONDENCES`] points found a neighbour.
    fn align(
        &mut self,
        source: &[Point3<f64>],
        initial: Isometry3<f64>,
        max_distance: f64,
        kernel: f64,
    ) -> Option<Isometry3<f64>> {
        let mut pose = initial;
        let max2 = max_distance * max_distance;
        self.last_iterations = 0;
        for _ in 0..self.params.max_iterations {
            self.last_iterations += 1;
            // Per point its weighted normal-equation terms (in point order, summed below).
            let terms: Vec<Option<(Matrix6<f64>, Vector6<f64>)>> = source
                .par_iter()
                .map(|s| {
                    let q = pose * s;
                    let (m, d2) = self.map.nearest(&q)?;
                    if d2 > max2 {
                        return None;
                    }
                    let r = q - m;
                    let mut j = nalgebra::Matrix3x6::zeros();
                    j.fixed_view_mut::<3, 3>(0, 0)
                        .copy_from(&Matrix3::identity());
                    j.fixed_view_mut::<3, 3>(0, 3)
                        .copy_from(&(-skew(&q.coords)));
                    let w = (kernel * kernel) / (kernel + r.norm_squared()).powi(2);
                    Some((j.transpose() * j * w, j.transpose() * r * w))
                })
                .collect();
            let (mut jtj, mut jtr) = (Matrix6::zeros(), Vector6::zeros());
            let mut found = 0;
            for (a, b) in terms.into_iter().flatten() {
                jtj += a;
                jtr += b;
                found += 1;
            }
            if found < MIN_CORRESPONDENCES {
                return None;
            }
            let Some(dx) = jtj.cholesky().map(|c| c.solve(&(-jtr))) else {
                break;
            };
            // A step beyond the correspondence distance (an ill-conditioned system) is not
            // a linearisation any more.
            if !dx.iter().all(|v| v.is_finite()) || dx.norm() > max_distance {
                return None;
            }
            pose = exp(&dx) * pose;
            pose.rotation.renormalize();
            if dx.norm() < self.params.convergence {
                break;
            }
        }
        pose.translation
            .vector
            .iter()
            .all(|v| v.is_finite())
            .then_some(pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box-shaped room (walls 20 m apart, floor and ceiling) with a few pillars, sampled
    /// on a grid, seen from the vehicle at `pose`.
    fn room(pose: &Isometry3<f64>) -> Vec<Point3<f64>> {
        let mut world = Vec::new();
        let mut k = 0usize;
        for i in -100..=100 {
            for j in 0..=30 {
                let (a, h) = (i as f64 * 0.1, j as f64 * 0.1);
                world.push(Point3::new(10.0, a, h));
                world.push(Point3::new(-10.0, a, h));
                world.push(Point3::new(a, 10.0, h));
                world.push(Point3::new(a, -10.0 + 0.02 * (k % 7) as f64, h));
                k += 1;
            }
        }
        for (cx, cy) in [(3.0, 4.0), (-5.0, 2.0), (4.0, -6.0)] {
            for j in 0..30 {
                for a in 0..36 {
                    let t = a as f64 * 10f64.to_radians();
                    world.push(Point3::new(
                        cx + 0.3 * t.cos(),
                        cy + 0.3 * t.sin(),
                        j as f64 * 0.1,
                    ));
                }
            }
        }
        let inv = pose.inverse();
        world.iter().map(|p| inv * p).collect()
    }

    #[test]
    fn a_drive_through_a_room_is_tracked() {
        let params = OdometryParams {
            max_range: 30.0,
            voxel_size: 0.3,
            ..OdometryParams::default()
        };
        let mut odo = Odometry::new(params);
        let truth = |k: usize| {
            let t = k as f64 * 0.1;
            Isometry3::from_parts(
                Translation3::new(1.5 * t, 0.3 * t * t, 0.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2 * t),
            )
        };
        for k in 0..20 {
            odo.register(&room(&truth(k)), &[], k as f64 * 0.1);
        }
        let first = truth(0).inverse();
        for (k, pose) in odo.poses().iter().enumerate() {
            let want = first * truth(k);
            let d = (pose.translation.vector - want.translation.vector).norm();
            let a = pose.rotation.angle_to(&want.rotation);
            assert!(d < 0.02 && a < 2e-3, "scan {k}: {d} m, {a} rad");
        }
        // The threshold adapted from its initial 2 m (the second scan, predicted standing
        // still, deviates by its whole motion: 0.75 m counting the turn at 30 m).
        assert!(odo.sigma() < 1.0, "{}", odo.sigma());
    }

    /// A scan of the room by a sensor turning once in `period` seconds from `start` while
    /// the vehicle drives along `truth` (a function of time): each point seen from where the
    /// vehicle was when the beam crossed its azimuth, with that firing time.
    fn swept(
        truth: &dyn Fn(f64) -> Isometry3<f64>,
        start: f64,
        period: f64,
    ) -> (Vec<Point3<f64>>, Vec<f64>) {
        let world = room(&Isometry3::identity());
        let centre = truth(start + period / 2.0);
        let (mut points, mut times) = (Vec::new(), Vec::new());
        for w in &world {
            let local = centre.inverse() * w;
            let turn = (local.y.atan2(local.x) / std::f64::consts::TAU).rem_euclid(1.0);
            let t = turn * period;
            points.push(truth(start + t).inverse() * w);
            times.push(t);
        }
        (points, times)
    }

    /// At 5 m/s, the scans smeared by the motion (each point seen from where the vehicle
    /// was at its firing time): the speed is within 5 % from the first pair on (measured:
    /// −4.2, −1.1, +0.7, −0.3 %; the first pair of this room's point-to-point registration
    /// is a little short whatever the bootstrap does — its gain is measured on the real
    /// HDL-32E drive, `dsgrid-eval`'s `odometry_on_real` test).
    #[test]
    fn a_drive_with_smeared_scans_is_right_from_the_first_pair() {
        let params = OdometryParams {
            max_range: 30.0,
            voxel_size: 0.3,
            ..OdometryParams::default()
        };
        let mut odo = Odometry::new(params);
        let speed = 5.0;
        let truth = |t: f64| Isometry3::translation(speed * t - 1.0, 0.3 * t, 0.0);
        let period = 0.1;
        for k in 0..5 {
            let start = k as f64 * period;
            let (points, times) = swept(&truth, start, period);
            odo.register(&points, &times, start);
        }
        let p = odo.poses();
        let true_speed = (speed * speed + 0.09f64).sqrt();
        let v: Vec<f64> = (1..p.len())
            .map(|k| (p[k].translation.vector - p[k - 1].translation.vector).norm() / period)
            .collect();
        for (k, v) in v.iter().enumerate() {
            assert!((v / true_speed - 1.0).abs() < 0.05, "pair {k}: {v:.3} m/s");
        }
    }

    /// Turning at 1 rad/s (a wall 10 m off smeared by a metre in a revolution): with the
    /// deskewing the drive ends nearer where it went than without.
    #[test]
    fn deskewing_matters_where_the_vehicle_turns() {
        let params = OdometryParams {
            max_range: 30.0,
            voxel_size: 0.3,
            ..OdometryParams::default()
        };
        let truth = |t: f64| {
            Isometry3::from_parts(
                Translation3::new(2.0 * t - 1.0, 0.5 * t, 0.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0 * t),
            )
        };
        let period = 0.1;
        let end = |deskew: bool| {
            let mut odo = Odometry::new(OdometryParams { deskew, ..params });
            for k in 0..6 {
                let start = k as f64 * period;
                let (points, times) = swept(&truth, start, period);
                odo.register(&points, &times, start);
            }
            let want = truth(0.0).inverse() * truth(5.0 * period);
            let got = odo.poses()[5];
            (got.translation.vector - want.translation.vector).norm()
                + 10.0 * got.rotation.angle_to(&want.rotation)
        };
        // Measured: 0.058 against 0.111 (position error plus 10 m times the heading error).
        let (with, without) = (end(true), end(false));
        assert!(with < 0.7 * without, "with {with:.4}, without {without:.4}");
    }

    #[test]
    fn the_same_poses_for_any_thread_count() {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let mut odo = Odometry::new(OdometryParams {
                        max_range: 30.0,
                        voxel_size: 0.3,
                        ..OdometryParams::default()
                    });
                    for k in 0..5 {
                        let pose = Isometry3::translation(0.2 * k as f64, 0.05 * k as f64, 0.0);
                        odo.register(&room(&pose), &[], k as f64 * 0.1);
                    }
                    odo.poses().to_vec()
                })
        };
        assert_eq!(run(1), run(3));
    }
}
