//! RANSAC ground plane (ref. 13): fit the dominant near-horizontal plane, then label points
//! by their signed height along its normal. Robust to a roll or pitch that the pose
//! estimate misses, at the cost of the fit.
//!
//! Deterministic: hypotheses are drawn from a ChaCha8 stream seeded by `seed`, so the same
//! cloud always gives the same plane.

use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::band::Band;
use super::separator::{GroundSeparator, Label};

/// Parameters of [`RansacPlane`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RansacParams {
    /// Hypotheses tried (default 100).
    pub iterations: usize,
    /// Inlier distance to the plane in metres (default 0.08).
    pub inlier_distance: f32,
    /// Points scored per hypothesis, drawn once per cloud (default 2000).
    pub sample_size: usize,
    /// Largest tilt of an accepted plane from horizontal in degrees (default 20): walls
    /// are never taken for the ground.
    pub max_tilt_deg: f32,
    /// Only points up to this height above the nominal ground take part in the fit,
    /// metres (default 1.0).
    pub fit_max_height: f32,
    /// Seed of the hypothesis stream (default 0).
    pub seed: u64,
}

impl Default for RansacParams {
    fn default() -> Self {
        RansacParams {
            iterations: 100,
            inlier_distance: 0.08,
            sample_size: 2000,
            max_tilt_deg: 20.0,
            fit_max_height: 1.0,
            seed: 0,
        }
    }
}

/// A plane n·x = d with unit normal n pointing up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal, z ≥ 0.
    pub normal: Vector3<f32>,
    /// Offset: n·x = d on the plane.
    pub offset: f32,
}

impl Plane {
    /// Signed distance of a point above the plane.
    #[inline]
    pub fn height(&self, p: &Point3<f32>) -> f32 {
        self.normal.dot(&p.coords) - self.offset
    }

    /// The total-least-squares plane through `points` (the eigenvector of the smallest
    /// eigenvalue of their covariance, turned up); `None` for fewer than three points or
    /// points on a line.
    pub fn least_squares(points: &[&Point3<f32>]) -> Option<Plane> {
        refine(points)
    }

    /// The horizontal plane z = `z`.
    pub fn horizontal(z: f32) -> Plane {
        Plane {
            normal: Vector3::z(),
            offset: z,
        }
    }

    fn through(a: &Point3<f32>, b: &Point3<f32>, c: &Point3<f32>) -> Option<Plane> {
        let n = (b - a).cross(&(c - a));
        let len = n.norm();
        if len.is_nan() || len <= 1e-6 {
            return None;
        }
        let n = if n.z < 0.0 { -n / len } else { n / len };
        Some(Plane {
            normal: n,
            offset: n.dot(&a.coords),
        })
    }
}

/// RANSAC plane-fit ground separation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RansacPlane {
    /// Parameters.
    pub params: RansacParams,
    /// The obstacle band (`ground.band`), measured from the fitted plane.
    pub band: Band,
}

impl RansacPlane {
    /// Fits the ground plane; `None` when no acceptable plane has three inliers.
    pub fn fit(&self, points: &[Point3<f32>]) -> Option<Plane> {
        let p = &self.params;
        let top = self.band.ground_z + p.fit_max_height;
        let candidates: Vec<&Point3<f32>> = points
            .iter()
            .filter(|q| q.z <= top && q.coords.iter().all(|v| v.is_finite()))
            .collect();
        if candidates.len() < 3 {
            return None;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
        let sample: Vec<&Point3<f32>> = (0..p.sample_size.min(candidates.len()).max(3))
            .map(|_| candidates[rng.random_range(0..candidates.len())])
            .collect();
        let min_nz = p.max_tilt_deg.to_radians().cos();
        let mut best: Option<(usize, Plane)> = None;
        for _ in 0..p.iterations {
            let pick = |rng: &mut ChaCha8Rng| sample[rng.random_range(0..sample.len())];
            let (a, b, c) = (pick(&mut rng), pick(&mut rng), pick(&mut rng));
            let Some(plane) = Plane::through(a, b, c) else {
                continue;
            };
            if plane.normal.z < min_nz {
                continue;
            }
            let inliers = sample
                .iter()
                .filter(|q| plane.height(q).abs() <= p.inlier_distance)
                .count();
            if best.is_none_or(|(n, _)| inliers > n) {
                best = Some((inliers, plane));
            }
        }
        let (_, plane) = best?;
        // Least-squares refinement on the inliers of the whole candidate set.
        let inliers: Vec<&Point3<f32>> = candidates
            .iter()
            .copied()
            .filter(|q| plane.height(q).abs() <= p.inlier_distance)
            .collect();
        Some(
            refine(&inliers)
                .filter(|r| r.normal.z >= min_nz)
                .unwrap_or(plane),
        )
    }
}

/// Total-least-squares plane through points: the eigenvector of the smallest eigenvalue of
/// their covariance.
fn refine(points: &[&Point3<f32>]) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(Vector3::<f64>::zeros(), |s, p| s + p.coords.cast::<f64>())
        / n;
    let mut cov = Matrix3::<f64>::zeros();
    for p in points {
        let d = p.coords.cast::<f64>() - mean;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / n);
    let (k, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let mut normal = eig.eigenvectors.column(k).into_owned();
    if normal.z < 0.0 {
        normal = -normal;
    }
    let normal = normal.cast::<f32>();
    Some(Plane {
        normal,
        offset: normal.dot(&mean.cast::<f32>()),
    })
}

impl GroundSeparator for RansacPlane {
    fn name(&self) -> &'static str {
        "ransac"
    }

    fn separate(&self, points: &[Point3<f32>], labels: &mut Vec<Label>) {
        let band = self.band;
        let plane = self.fit(points).unwrap_or(Plane::horizontal(band.ground_z));
        labels.clear();
        labels.extend(points.iter().map(|p| band.label(plane.height(p))));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_tilted_plane_with_30_percent_outliers() {
        // Ground tilted 4° about x and 2° about y, 0.3 m below the origin, 3 cm noise.
        let normal =
            Vector3::new(2f32.to_radians().sin(), -4f32.to_radians().sin(), 1.0).normalize();
        let offset = -0.3f32;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut pts = Vec::new();
        for i in 0..7000 {
            let (x, y) = (
                rng.random_range(-30.0f32..30.0),
                rng.random_range(-30.0f32..30.0),
            );
            // z so that n·p = offset, plus noise.
            let z =
                (offset - normal.x * x - normal.y * y) / normal.z + rng.random_range(-0.03..0.03);
            pts.push(Point3::new(x, y, z));
            if i % 7 < 3 {
                // Outliers: boxes and poles up to 0.9 m above the plane, inside the fit band.
                pts.push(Point3::new(x, y, z + rng.random_range(0.2f32..0.9)));
            }
        }
        let outliers = pts.len() - 7000;
        assert!((outliers as f64 / pts.len() as f64 - 0.3).abs() < 0.01);
        let r = RansacPlane::default();
        let plane = r.fit(&pts).unwrap();
        let angle = plane
            .normal
            .dot(&normal)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        assert!(angle < 0.1, "normal off by {angle}°");
        assert!(
            (plane.offset - offset).abs() < 0.01,
            "offset {}",
            plane.offset
        );
        // Deterministic for a seed.
        assert_eq!(r.fit(&pts), Some(plane));
        let mut labels = Vec::new();
        r.separate(&pts, &mut labels);
        let ground = labels.iter().filter(|&&l| l == Label::Ground).count();
        assert!(ground >= 6990 && ground <= 7000 + outliers / 10, "{ground}");
    }
}
