//! A simulated sensor's scans as a KITTI odometry sequence (`dsgrid simulate --format
//! kitti`), the folder layout that KISS-ICP and the KITTI tools read: per sensor
//! `velodyne/NNNNNN.bin` (float32 x y z reflectance per point, little-endian, the sensor
//! frame, reflectance = intensity / 255), `poses.txt` (per scan the sensor's true pose
//! relative to its first scan, a 3 × 4 row-major matrix) and `times.txt` (scan times in
//! seconds from the first).

use std::fmt::Write as _;

use nalgebra::Isometry3;

use crate::Scan;

/// The `.bin` bytes of a scan.
pub fn encode_bin(scan: &Scan) -> Vec<u8> {
    let mut out = Vec::with_capacity(16 * scan.len());
    for (p, i) in scan.points_in_sensor.iter().zip(&scan.intensity) {
        for v in [p.x, p.y, p.z, i / 255.0] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Appends the `poses.txt` line of a pose relative to the first scan's.
pub fn pose_line(out: &mut String, first: &Isometry3<f32>, pose: &Isometry3<f32>) {
    let m = (first.inverse() * pose).to_homogeneous();
    let values: Vec<String> = (0..3)
        .flat_map(|r| (0..4).map(move |c| (r, c)))
        .map(|(r, c)| format!("{:e}", f64::from(m[(r, c)])))
        .collect();
    let _ = writeln!(out, "{}", values.join(" "));
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Translation3, UnitQuaternion};

    #[test]
    fn bin_layout_and_relative_poses() {
        let scan = Scan {
            points_in_sensor: vec![Point3::new(1.0, -2.0, 0.5)],
            intensity: vec![51.0],
            range: vec![2.3],
            ..Default::default()
        };
        let b = encode_bin(&scan);
        assert_eq!(b.len(), 16);
        let f = |k: usize| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
        assert_eq!((f(0), f(1), f(2), f(3)), (1.0, -2.0, 0.5, 0.2));
        let first = Isometry3::from_parts(
            Translation3::new(5.0, 1.0, 2.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5),
        );
        let mut s = String::new();
        pose_line(&mut s, &first, &first);
        let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 12);
        for (k, want) in [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]
            .iter()
            .enumerate()
        {
            assert!((v[k] - want).abs() < 1e-6, "{s}");
        }
        // Moved 3 m along the first pose's heading: (3, 0, 0) in its frame.
        let moved = first * Isometry3::translation(3.0, 0.0, 0.0);
        let mut s = String::new();
        pose_line(&mut s, &first, &moved);
        let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
        assert!(
            (v[3] - 3.0).abs() < 1e-5 && v[7].abs() < 1e-5 && v[11].abs() < 1e-5,
            "{s}"
        );
    }
}
