//! A sensor's mount height, roll and pitch estimated from its own ground (`height: Auto`).
//!
//! A real sensor's height and attitude on its mount are rarely known to the degree; a map
//! fused with a wrong tilt turns the ground into obstacles on one side and leaves it unseen
//! on the other. The ground is the dominant near-horizontal plane among the sensor's lowest
//! returns: a seeded RANSAC fit ([`dsgrid_fusion::ground::RansacPlane`], so the estimate is
//! the same on every run) in the sensor frame over the first [`REVOLUTIONS`] revolutions,
//! of the returns farther than [`MIN_RANGE_M`] (the vehicle's own body is nearer) and
//! within [`BAND_M`] of the lowest 2 % of them: the ground is the *lowest* extended plane
//! (indoors, desks and shelves hold more returns than the floor). Walls are never taken
//! (tilt ≤ 20°); the plane must lie [`MIN_HEIGHT_M`] or more below the sensor. With the plane n·x = −h (n up, unit), the
//! sensor stands h above it, and n in the sensor frame is Rᵀ·ẑ for the mount rotation
//! R = R_z(yaw)·R_y(pitch)·R_x(roll): n = (−sin pitch, sin roll · cos pitch,
//! cos roll · cos pitch), so pitch = −asin nₓ and roll = atan2(n_y, n_z).

use dsgrid_formats::ros2::VelodynePoint;
use dsgrid_fusion::ground::{Band, RansacParams, RansacPlane};
use nalgebra::Point3;

/// Revolutions whose returns take part.
pub const REVOLUTIONS: usize = 10;
/// Returns nearer than this (horizontally) are left out, metres.
pub const MIN_RANGE_M: f32 = 1.0;
/// The fit's candidates: returns up to this far above the lowest 2 %, metres.
pub const BAND_M: f32 = 0.5;
/// Fewest inliers of an accepted plane.
pub const MIN_INLIERS: usize = 200;
/// Least height of an accepted plane below the sensor, metres: a nearer one is a table or
/// the vehicle, not the ground the mount stands on.
pub const MIN_HEIGHT_M: f32 = 0.3;

/// The mount the ground gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundMount {
    /// Height of the sensor's origin above the plane, metres.
    pub height: f32,
    /// Roll, degrees.
    pub roll_deg: f32,
    /// Pitch, degrees (positive: tilted forward-down).
    pub pitch_deg: f32,
    /// Returns within the inlier distance of the plane.
    pub inliers: usize,
    /// RMS distance of the inliers from the plane, metres.
    pub rms: f32,
    /// Returns farther than [`MIN_RANGE_M`] and [`MIN_HEIGHT_M`] or more below the sensor.
    pub candidates: usize,
}

/// Estimates the mount from revolutions of returns in the sensor frame; `None` where no
/// near-horizontal plane at least [`MIN_HEIGHT_M`] below the sensor holds [`MIN_INLIERS`]
/// of the candidates (say, indoors where the lowest laser meets the walls before the floor).
pub fn estimate<'a>(scans: impl IntoIterator<Item = &'a [VelodynePoint]>) -> Option<GroundMount> {
    let points: Vec<Point3<f32>> = scans
        .into_iter()
        .take(REVOLUTIONS)
        .flatten()
        .map(|p| Point3::from(p.xyz))
        .filter(|p| p.coords.iter().all(|v| v.is_finite()) && p.xy().coords.norm() > MIN_RANGE_M)
        .collect();
    if points.len() < MIN_INLIERS {
        return None;
    }
    let mut z: Vec<f32> = points.iter().map(|p| p.z).collect();
    let k = z.len() / 50;
    let (_, lowest, _) = z.select_nth_unstable_by(k, f32::total_cmp);
    let params = RansacParams {
        iterations: 200,
        inlier_distance: 0.05,
        sample_size: 4000,
        max_tilt_deg: 20.0,
        fit_max_height: BAND_M,
        seed: 0,
    };
    // The fit takes the points up to ground_z + fit_max_height.
    let fit = RansacPlane {
        params,
        band: Band {
            ground_z: *lowest,
            ..Band::default()
        },
    };
    let plane = fit.fit(&points)?;
    // Inliers counted over every return below the sensor (a tilted ground leaves the band).
    let low = |p: &&Point3<f32>| p.z <= -MIN_HEIGHT_M;
    let candidates = points.iter().filter(low).count();
    let d: Vec<f32> = points
        .iter()
        .filter(low)
        .map(|p| plane.height(p))
        .filter(|h| h.abs() <= params.inlier_distance)
        .collect();
    if d.len() < MIN_INLIERS || -plane.offset < MIN_HEIGHT_M {
        return None;
    }
    let n = plane.normal;
    Some(GroundMount {
        height: -plane.offset,
        roll_deg: n.y.atan2(n.z).to_degrees(),
        pitch_deg: -n.x.clamp(-1.0, 1.0).asin().to_degrees(),
        inliers: d.len(),
        rms: (d.iter().map(|h| h * h).sum::<f32>() / d.len() as f32).sqrt(),
        candidates,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    /// A ring of ground returns seen by a sensor `h` above flat ground with a mount
    /// roll and pitch, plus a wall (which must not be taken for the ground).
    fn seen(h: f32, roll: f32, pitch: f32) -> Vec<VelodynePoint> {
        let mount = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, h),
            UnitQuaternion::from_euler_angles(roll.to_radians(), pitch.to_radians(), 0.3),
        );
        let to_sensor = mount.inverse();
        let mut out = Vec::new();
        for i in 0..3000 {
            let a = i as f32 * 0.013;
            let r = 2.0 + (i % 97) as f32 * 0.2;
            let ground = Point3::new(r * a.cos(), r * a.sin(), 0.0);
            out.push(to_sensor * ground);
            let wall = Point3::new(6.0, (i % 60) as f32 * 0.1 - 3.0, (i % 23) as f32 * 0.1);
            out.push(to_sensor * wall);
        }
        out.iter()
            .map(|p| VelodynePoint {
                xyz: [p.x, p.y, p.z],
                intensity: 0.0,
                ring: 0,
                time: 0.0,
            })
            .collect()
    }

    #[test]
    fn the_mount_comes_back_from_the_ground_it_sees() {
        for (h, roll, pitch) in [(1.4, 0.0, 0.0), (1.9, 1.5, -3.0), (0.9, -4.0, 6.0)] {
            let scan = seen(h, roll, pitch);
            let m = estimate([scan.as_slice()]).unwrap();
            assert!((m.height - h).abs() < 1e-3, "{m:?}");
            assert!((m.roll_deg - roll).abs() < 0.05, "{m:?}");
            assert!((m.pitch_deg - pitch).abs() < 0.05, "{m:?}");
            assert!(m.inliers >= 2000 && m.rms < 1e-3, "{m:?}");
        }
    }

    #[test]
    fn no_ground_no_estimate() {
        // Only a wall and a few points: nothing near-horizontal with enough returns.
        let wall: Vec<VelodynePoint> = (0..1000)
            .map(|i| VelodynePoint {
                xyz: [5.0, (i % 50) as f32 * 0.1, (i / 50) as f32 * 0.1 - 1.0],
                intensity: 0.0,
                ring: 0,
                time: 0.0,
            })
            .collect();
        assert_eq!(estimate([wall.as_slice()]), None);
        assert_eq!(estimate(std::iter::empty()), None);
    }
}
