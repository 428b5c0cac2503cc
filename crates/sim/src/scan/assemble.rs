//! A scan assembled from its buffers: the indices of the rays that returned, then every
//! field by an indexed parallel map (exact sizes, no per-point capacity checks), each
//! point placed at its reported azimuth.

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use super::job::{to_f32, ScanJob};
use crate::frame::Scan;

/// What the casting filled: per ray its range (NaN: no return) and reading, per column
/// its pose (with skew).
pub(super) struct Buffers {
    pub ranges: Vec<f32>,
    pub intensity: Vec<f32>,
    pub poses: Vec<Isometry3<f32>>,
}

impl ScanJob<'_> {
    /// The scan of the cast buffers; `ego_est` the estimated ego pose, `sensor_path` the
    /// sensor's path over the sweep (with skew), `sweep_s` the sweep's duration.
    pub fn assemble(
        self,
        b: Buffers,
        ego_est: &Isometry3<f64>,
        sensor_path: Vec<Isometry3<f32>>,
        sweep_s: f64,
    ) -> Scan {
        let (p, lasers, rays) = (self.rig.params, self.lasers, self.rays);
        let (ranges, intensity, poses) = (&b.ranges, &b.intensity, &b.poses);
        let rings: Vec<u8> = (0..lasers).map(|l| self.rig.firing.ring(l)).collect();
        let hits: Vec<u32> = (0..ranges.len() as u32)
            .filter(|&i| !ranges[i as usize].is_nan())
            .collect();
        let pose_of = |i: usize| {
            if p.skew {
                &poses[i / lasers]
            } else {
                &self.world_from_sensor
            }
        };
        // Placed at the reported azimuth: the ray's direction turned about the axis (the
        // turn's sine and cosine once per column).
        let turns: Vec<(f32, f32)> = (0..self.steps).map(|c| self.turn_of(c).sin_cos()).collect();
        let in_sensor = |i: usize| {
            let d = self.direction(i);
            let (s, c) = turns[i / lasers];
            let d = Vector3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z);
            Point3::from(d * ranges[i] + self.lift[i % lasers])
        };
        let points_in_sensor: Vec<Point3<f32>> =
            hits.par_iter().map(|&i| in_sensor(i as usize)).collect();
        let field = |f: &(dyn Fn(usize) -> f32 + Sync)| -> Vec<f32> {
            hits.par_iter().map(|&i| f(i as usize)).collect()
        };
        Scan {
            sensor: self.sensor_index,
            sensor_name: p.name.clone(),
            world_from_sensor: self.world_from_sensor,
            world_from_sensor_estimated: to_f32(&(ego_est * self.rig.mount)),
            sensor_path,
            sweep_s: sweep_s as f32,
            points_in_world: hits
                .par_iter()
                .zip(&points_in_sensor)
                .map(|(&i, p)| pose_of(i as usize) * p)
                .collect(),
            points_in_sensor,
            origins_in_world: hits
                .par_iter()
                .map(|&i| {
                    let (i, pose) = (i as usize, pose_of(i as usize));
                    Point3::from(pose.translation.vector + pose.rotation * self.lift[i % lasers])
                })
                .collect(),
            ring: hits.iter().map(|&i| rings[i as usize % lasers]).collect(),
            laser: hits.iter().map(|&i| (i as usize % lasers) as u8).collect(),
            azimuth: field(&|i| {
                (rays.azimuth(i / lasers, i % lasers) as f32 + self.turn_of(i / lasers))
                    .rem_euclid(std::f32::consts::TAU)
            }),
            // Without skew every ray is cast at the frame time, and its time says so.
            time_offset: if p.skew {
                field(&|i| rays.time_offset(i / lasers, i % lasers) as f32)
            } else {
                vec![0.0; hits.len()]
            },
            range: field(&|i| ranges[i]),
            intensity: field(&|i| intensity[i]),
            column: hits.iter().map(|&i| (i as usize / lasers) as u16).collect(),
            first_cycle: rays.cycles.start,
            azimuth_error: self.turned,
        }
    }
}
