//! Refinement of a calibration by point-to-plane ICP of the two sensors' overlapping clouds
//! (what the thesis leaves open after App. B), seeded by the plane solution.
//!
//! Sensor 1's cloud, downsampled to one point per [`TARGET_VOXEL_M`], gets a normal per
//! point from the points around it (the smallest eigenvector of their covariance, within
//! [`NORMAL_RADIUS_M`]); sensor 2's, downsampled to one per [`SOURCE_VOXEL_M`], is placed in
//! sensor 1's frame by the current relative transform, and each of its points is paired
//! with the nearest target point within [`MAX_DISTANCE_M`]. Gauss–Newton steps minimise the
//! sum of the pairs' squared distances along the target normals under a Geman–McClure
//! kernel of scale [`KERNEL_M`]. The normal equations are damped by a small multiple of
//! their trace (Levenberg): a scene of a ground and one wall leaves the translation along
//! their intersection unobserved, and the damping keeps the plane solution there instead of
//! letting noise move it.

use std::collections::HashMap;

use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, SymmetricEigen, Translation3, UnitQuaternion, Vector3,
    Vector6,
};

use crate::calibration::Calibration;
use crate::voxel::downsample;

/// Target downsampling, metres.
pub const TARGET_VOXEL_M: f64 = 0.1;
/// Source downsampling, metres.
pub const SOURCE_VOXEL_M: f64 = 0.2;
/// Radius of the neighbourhood a normal is fitted to, metres.
pub const NORMAL_RADIUS_M: f64 = 0.3;
/// Largest pair distance, metres.
pub const MAX_DISTANCE_M: f64 = 0.3;
/// Robust kernel scale, metres.
pub const KERNEL_M: f64 = 0.05;
/// Gauss–Newton iterations at most.
pub const ITERATIONS: usize = 30;
/// Damping as a share of the normal equations' trace.
pub const DAMPING: f64 = 1e-2;

type Key = (i32, i32, i32);

/// Points with their normals, per voxel.
type Voxels = HashMap<Key, Vec<(Point3<f64>, Vector3<f64>)>>;

fn key(p: &Point3<f64>, size: f64) -> Key {
    (
        (p.x / size).floor() as i32,
        (p.y / size).floor() as i32,
        (p.z / size).floor() as i32,
    )
}

/// Target points with normals in a voxel hash of side [`NORMAL_RADIUS_M`].
struct Target {
    voxels: Voxels,
}

impl Target {
    fn new(points: &[Point3<f64>]) -> Target {
        let mut grid: HashMap<Key, Vec<Point3<f64>>> = HashMap::new();
        for p in points {
            grid.entry(key(p, NORMAL_RADIUS_M)).or_default().push(*p);
        }
        let mut voxels: Voxels = HashMap::new();
        for p in points {
            let (kx, ky, kz) = key(p, NORMAL_RADIUS_M);
            let mut near: Vec<Point3<f64>> = Vec::new();
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(v) = grid.get(&(kx + dx, ky + dy, kz + dz)) {
                            near.extend(
                                v.iter()
                                    .copied()
                                    .filter(|q| (q - p).norm() <= NORMAL_RADIUS_M),
                            );
                        }
                    }
                }
            }
            if near.len() < 5 {
                continue;
            }
            let c = near.iter().map(|q| q.coords).sum::<Vector3<f64>>() / near.len() as f64;
            let mut cov = Matrix3::zeros();
            for q in &near {
                let d = q.coords - c;
                cov += d * d.transpose();
            }
            let eig = SymmetricEigen::new(cov);
            let n = eig.eigenvectors.column(eig.eigenvalues.imin()).normalize();
            voxels
                .entry(key(p, NORMAL_RADIUS_M))
                .or_default()
                .push((*p, n));
        }
        Target { voxels }
    }

    fn nearest(&self, q: &Point3<f64>) -> Option<(Point3<f64>, Vector3<f64>, f64)> {
        let (kx, ky, kz) = key(q, NORMAL_RADIUS_M);
        let mut best: Option<(Point3<f64>, Vector3<f64>, f64)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for (p, n) in self
                        .voxels
                        .get(&(kx + dx, ky + dy, kz + dz))
                        .into_iter()
                        .flatten()
                    {
                        let d = (p - q).norm_squared();
                        if best.is_none_or(|b| d < b.2) {
                            best = Some((*p, *n, d));
                        }
                    }
                }
            }
        }
        best
    }
}

/// Sensor 2 in sensor 1's frame refined from `initial` by point-to-plane ICP of `clouds`
/// (each in its sensor's frame).
pub fn refine_relative(clouds: [&[Point3<f64>]; 2], initial: &Isometry3<f64>) -> Isometry3<f64> {
    let target = Target::new(&downsample(clouds[0], TARGET_VOXEL_M));
    let source = downsample(clouds[1], SOURCE_VOXEL_M);
    let mut t = *initial;
    for _ in 0..ITERATIONS {
        let (mut jtj, mut jtr) = (Matrix6::zeros(), Vector6::zeros());
        for s in &source {
            let q = t * s;
            let Some((p, n, d2)) = target.nearest(&q) else {
                continue;
            };
            if d2 > MAX_DISTANCE_M * MAX_DISTANCE_M {
                continue;
            }
            let r = n.dot(&(q - p));
            let c = q.coords.cross(&n);
            let j = Vector6::new(n.x, n.y, n.z, c.x, c.y, c.z);
            let w = KERNEL_M * KERNEL_M / (KERNEL_M + r * r).powi(2);
            jtj += j * j.transpose() * w;
            jtr += j * (r * w);
        }
        let damping = DAMPING * jtj.trace().max(f64::MIN_POSITIVE);
        let Some(dx) = (jtj + Matrix6::identity() * damping)
            .cholesky()
            .map(|c| c.solve(&(-jtr)))
        else {
            break;
        };
        if !dx.iter().all(|v| v.is_finite()) {
            break;
        }
        let step = Isometry3::from_parts(
            Translation3::new(dx[0], dx[1], dx[2]),
            UnitQuaternion::from_scaled_axis(Vector3::new(dx[3], dx[4], dx[5])),
        );
        t = step * t;
        if dx.norm() < 1e-7 {
            break;
        }
    }
    t
}

/// The calibration with sensor 2's mount refined: sensor 1 stays, sensor 2 moves to the
/// refined relative transform, and the vehicle frame is drawn again between them.
pub fn refine(calibration: &Calibration, clouds: [&[Point3<f64>]; 2]) -> Calibration {
    let relative = refine_relative(clouds, &calibration.relative());
    let s1 = calibration.mounts[0];
    let s2 = s1 * relative;
    let base = crate::calibration::vehicle_frame(&[s1, s2]);
    let inverse = base.inverse();
    Calibration {
        mounts: [inverse * s1, inverse * s2],
        planes: calibration.planes.clone(),
    }
}
