//! LiDAR odometry in the manner of KISS-ICP (Vizzo et al., RA-L 2023): each scan is
//! registered against a local map of the scans before it.
//!
//! Per scan, with its points in the vehicle frame and each point's time after the scan's
//! reference time (the pose being estimated):
//!
//! 1. **Prediction**: the constant-velocity model — the last pose times the last motion.
//! 2. **Deskewing** (optional): a point fired τ seconds after the reference time is moved
//!    by the fraction (τ − τ̄)/Δt of the last motion, τ̄ the scan's mean firing time — into
//!    the frame of the vehicle at τ̄, as KISS-ICP deskews to the middle of the sweep. (To
//!    the reference time instead, a motion estimated too long pushes the next scan back by
//!    half its error, and the poses oscillate: measured on urban_static, worst error 27 %
//!    of the path against 2 % without deskewing.) The pose registered is the vehicle's at
//!    τ̄; [`Odometry::poses`] gives it at the reference time, τ̄ of the motion before.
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
    /// Poses at each scan's reference time.
    poses: Vec<Isometry3<f64>>,
    /// The first scan's pose at its mean firing time, in the reference-time frame.
    first: Isometry3<f64>,
    model_sse: f64,
    model_samples: usize,
    /// Gauss–Newton iterations of the last registration.
    pub last_iterations: usize,
    /// Registrations rejected so far (the prediction used instead).
    pub rejected: usize,
}

/// Fewest correspondences of a trusted registration (six unknowns, and margin).
pub const MIN_CORRESPONDENCES: usize = 30;

/// The rotation of an axis-angle vector and the translation, as an isometry.
fn exp(dx: &Vector6<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(dx[0], dx[1], dx[2]),
        UnitQuaternion::from_scaled_axis(Vector3::new(dx[3], dx[4], dx[5])),
    )
}

/// The fraction `s` of a motion: translation scaled, rotation by the same share of its
/// angle.
fn fraction(motion: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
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
            poses: Vec::new(),
            first: Isometry3::identity(),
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

    /// The last motion (pose before last to last), identity before two scans.
    fn last_motion(&self) -> Isometry3<f64> {
        match self.mean_poses.len() {
            0 | 1 => Isometry3::identity(),
            n => self.mean_poses[n - 2].inverse() * self.mean_poses[n - 1],
        }
    }

    /// Registers a scan: `points` in the vehicle frame, `times[i]` the seconds point i was
    /// fired after the scan's reference time (empty: all at it), `period` the seconds
    /// between scans. Returns the scan's pose.
    pub fn register(
        &mut self,
        points: &[Point3<f64>],
        times: &[f64],
        period: f64,
    ) -> Isometry3<f64> {
        let p = self.params;
        let motion = self.last_motion();
        let usable = |q: &Point3<f64>| {
            let r = q.coords.norm();
            r >= p.min_range
                && r <= p.max_range
                && r.is_finite()
                && p.min_height.is_none_or(|h| q.z >= h)
        };
        let timed = times.len() == points.len() && period > 0.0 && !points.is_empty();
        let mean_time = if timed {
            times.iter().sum::<f64>() / times.len() as f64
        } else {
            0.0
        };
        // One pass: the usable points, each deskewed by its share of the last motion.
        let deskew = p.deskew && timed;
        let frame: Vec<Point3<f64>> = points
            .iter()
            .enumerate()
            .filter(|(_, q)| usable(q))
            .map(|(i, q)| {
                if deskew {
                    fraction(&motion, (times[i] - mean_time) / period) * q
                } else {
                    *q
                }
            })
            .collect();
        let kept = downsample(&frame, 0.5 * p.voxel_size);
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
        self.map.add(&kept, &pose);
        self.map
            .keep_within(&Point3::from(pose.translation.vector), p.max_range);
        self.mean_poses.push(pose);
        // Back from the mean firing time to the reference time by the motion now known; the
        // first scan's reference frame is the odometry's origin.
        let step = if timed {
            fraction(&self.last_motion(), -mean_time / period)
        } else {
            Isometry3::identity()
        };
        if self.poses.is_empty() {
            self.first = step.inverse();
        }
        let at_reference = self.first * pose * step;
        self.poses.push(at_reference);
        at_reference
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
            odo.register(&room(&truth(k)), &[], 0.1);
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
                        odo.register(&room(&pose), &[], 0.1);
                    }
                    odo.poses().to_vec()
                })
        };
        assert_eq!(run(1), run(3));
    }
}
