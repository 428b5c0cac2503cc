//! Planes in point clouds: RANSAC (Fischler & Bolles 1981) with a least-squares refit.
//!
//! A plane is n·p + c = 0 with |n| = 1. RANSAC draws three points per trial from a seeded
//! generator, takes the plane through them, and keeps the trial with the most points within
//! `threshold`; the winner's inliers are refit by least squares (the plane through their
//! centroid whose normal is the covariance's smallest eigenvector), and the inliers of the
//! refit plane are refit once more.

use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A plane n·p + c = 0, |n| = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// Offset c: the signed distance of the origin is c.
    pub offset: f64,
}

impl Plane {
    /// Signed distance of `p` (positive on the side the normal points to).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) + self.offset
    }

    /// The same plane with its normal turned towards `p` (the origin's side when `p` is
    /// the sensor): the distance of `p` is then positive.
    pub fn facing(self, p: &Point3<f64>) -> Plane {
        if self.distance(p) < 0.0 {
            Plane {
                normal: -self.normal,
                offset: -self.offset,
            }
        } else {
            self
        }
    }
}

/// RANSAC settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RansacParams {
    /// Trials (three points each).
    pub iterations: usize,
    /// Inlier distance, metres.
    pub threshold: f64,
}

impl Default for RansacParams {
    /// 300 trials, 5 cm: twice the VLP-16's 3 cm accuracy, so the ground's centimetre
    /// relief and the range noise stay in.
    fn default() -> Self {
        RansacParams {
            iterations: 300,
            threshold: 0.05,
        }
    }
}

/// A fitted plane and its support.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFit {
    /// The least-squares plane of the inliers.
    pub plane: Plane,
    /// Indices (into the points) of the inliers, ascending.
    pub inliers: Vec<usize>,
    /// RMS distance of the inliers from the plane, metres.
    pub rms: f64,
}

/// The least-squares plane through `points[i]` for `i` in `idx` (at least three, not all on
/// a line), or `None`.
pub fn least_squares(points: &[Point3<f64>], idx: &[usize]) -> Option<Plane> {
    if idx.len() < 3 {
        return None;
    }
    let n = idx.len() as f64;
    let centroid = idx.iter().map(|&i| points[i].coords).sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    for &i in idx {
        let d = points[i].coords - centroid;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let k = eig.eigenvalues.imin();
    // A line (two vanishing eigenvalues) has no plane.
    let mut sorted = [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]];
    sorted.sort_by(f64::total_cmp);
    if sorted[1] <= 1e-12 * sorted[2].max(1e-300) {
        return None;
    }
    let normal = eig.eigenvectors.column(k).normalize();
    Some(Plane {
        normal,
        offset: -normal.dot(&centroid),
    })
}

/// Indices in `candidates` within `threshold` of `plane`.
fn inliers_of(
    points: &[Point3<f64>],
    candidates: &[usize],
    plane: &Plane,
    threshold: f64,
) -> Vec<usize> {
    candidates
        .iter()
        .copied()
        .filter(|&i| plane.distance(&points[i]).abs() <= threshold)
        .collect()
}

/// The plane with the most support among `points[i]`, `i` in `candidates`, by RANSAC
/// seeded with `seed`; `None` with fewer than three candidates or no plane found.
pub fn fit(
    points: &[Point3<f64>],
    candidates: &[usize],
    params: &RansacParams,
    seed: u64,
) -> Option<PlaneFit> {
    if candidates.len() < 3 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(usize, Plane)> = None;
    for _ in 0..params.iterations {
        let pick = |rng: &mut ChaCha8Rng| points[candidates[rng.random_range(0..candidates.len())]];
        let (a, b, c) = (pick(&mut rng), pick(&mut rng), pick(&mut rng));
        let normal = (b - a).cross(&(c - a));
        let norm = normal.norm();
        if norm < 1e-9 {
            continue;
        }
        let normal = normal / norm;
        let plane = Plane {
            normal,
            offset: -normal.dot(&a.coords),
        };
        let support = candidates
            .iter()
            .filter(|&&i| plane.distance(&points[i]).abs() <= params.threshold)
            .count();
        if best.is_none_or(|(s, _)| support > s) {
            best = Some((support, plane));
        }
    }
    let (_, mut plane) = best?;
    let mut inliers = inliers_of(points, candidates, &plane, params.threshold);
    for _ in 0..2 {
        plane = least_squares(points, &inliers)?;
        inliers = inliers_of(points, candidates, &plane, params.threshold);
    }
    if inliers.len() < 3 {
        return None;
    }
    let rms = (inliers
        .iter()
        .map(|&i| plane.distance(&points[i]).powi(2))
        .sum::<f64>()
        / inliers.len() as f64)
        .sqrt();
    Some(PlaneFit {
        plane,
        inliers,
        rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A noisy plane z = 0.1 x − 0.2 y + 1.5 with a third of outliers.
    fn cloud(seed: u64) -> (Vec<Point3<f64>>, Vector3<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut points = Vec::new();
        for i in 0..3000 {
            let (x, y) = (rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
            let z = if i % 3 == 0 {
                rng.random_range(-3.0..3.0)
            } else {
                0.1 * x - 0.2 * y + 1.5 + rng.random_range(-0.01..0.01)
            };
            points.push(Point3::new(x, y, z));
        }
        (points, Vector3::new(-0.1, 0.2, 1.0).normalize())
    }

    #[test]
    fn ransac_finds_the_plane_among_outliers() {
        let (points, normal) = cloud(1);
        let all: Vec<usize> = (0..points.len()).collect();
        let f = fit(&points, &all, &RansacParams::default(), 7).unwrap();
        let n = if f.plane.normal.z < 0.0 {
            -f.plane.normal
        } else {
            f.plane.normal
        };
        assert!(n.angle(&normal) < 2e-3, "{}", n.angle(&normal).to_degrees());
        // The two thirds on the plane, and the outliers that happen to lie within 5 cm.
        assert!(
            f.inliers.len() >= 2000 && f.inliers.len() < 2100,
            "{}",
            f.inliers.len()
        );
        assert!(f.rms < 0.01, "{}", f.rms);
        // The origin lies 1.5 / |n| below the plane, on the side away from its normal.
        let up = f.plane.facing(&Point3::new(0.0, 0.0, 10.0));
        assert!((up.distance(&Point3::origin()) + 1.5 * normal.z).abs() < 5e-3);
        // The same seed, the same fit; too few points, none.
        assert_eq!(fit(&points, &all, &RansacParams::default(), 7), Some(f));
        assert_eq!(fit(&points, &all[..2], &RansacParams::default(), 7), None);
    }

    #[test]
    fn a_line_has_no_least_squares_plane() {
        let points: Vec<Point3<f64>> = (0..10)
            .map(|i| Point3::new(i as f64, 2.0 * i as f64, 0.0))
            .collect();
        let idx: Vec<usize> = (0..10).collect();
        assert_eq!(least_squares(&points, &idx), None);
        assert_eq!(least_squares(&points, &idx[..2]), None);
    }
}
