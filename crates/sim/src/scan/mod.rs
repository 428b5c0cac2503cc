//! One sensor's scan of one frame, as a few named steps: the job prepared ([`job`]: the
//! sensor, its lasers' fans, the movers at the frame time, each column's azimuth error),
//! the rays cast column by column in parallel chunks ([`cast`]), the footprints split at
//! depth edges ([`footprint`]), the unit's errors applied to each return ([`errors`]), and
//! the scan assembled from the buffers ([`assemble`]). Every random draw comes from a
//! stream named by (seed, frame, sensor, column or block), so the scan is the same for any
//! number of threads.

mod assemble;
mod cast;
mod errors;
mod footprint;
mod job;

pub use errors::{reflectivity_reading, CALIBRATED_RANGE_M};
pub use job::EDGE_M;
pub(crate) use job::{to_f32, Rig, World};

use nalgebra::Isometry3;
use rayon::prelude::*;

use crate::frame::Scan;
use crate::lidar::FrameRays;
use assemble::Buffers;
use job::{ScanJob, CHUNK_COLUMNS};

/// Poses of [`Scan::sensor_path`] over a revolution: 3.1 ms apart at 10 Hz, an IMU's rate.
pub const PATH_SAMPLES: usize = 33;

/// The scan of `rig` (sensor `sensor_index`) in frame `frame` starting at `time`: the ego
/// at its true and estimated poses, the frame's rays, the ego's pose at each column's first
/// firing (with skew).
#[allow(clippy::too_many_arguments)]
pub(crate) fn scan(
    world: &World<'_>,
    rig: &Rig<'_>,
    frame: usize,
    time: f64,
    sensor_index: usize,
    (ego, ego_est): (&Isometry3<f64>, &Isometry3<f64>),
    rays: &FrameRays,
    column_ego: &[Isometry3<f64>],
) -> Scan {
    let p = rig.params;
    let sweep_s = rig.firing.revolution_s();
    let sensor_path = if p.skew {
        let start = (ego * rig.mount).inverse();
        let dt = sweep_s / (PATH_SAMPLES - 1) as f64;
        (0..PATH_SAMPLES)
            .map(|k| match k {
                0 => Isometry3::identity(),
                _ => to_f32(&(start * (world.ego_pose)(time + k as f64 * dt) * rig.mount)),
            })
            .collect()
    } else {
        Vec::new()
    };
    let job = ScanJob::new(world, rig, frame, time, sensor_index, ego, rays, column_ego);
    let (steps, lasers) = (job.steps, job.lasers);
    let mut ranges = vec![f32::NAN; steps * lasers];
    let mut intensity = vec![0.0f32; steps * lasers];
    let mut poses = vec![job.world_from_sensor; if p.skew { steps } else { 0 }];
    let chunk_rays = CHUNK_COLUMNS * lasers;
    if p.skew {
        ranges
            .par_chunks_mut(chunk_rays)
            .zip(intensity.par_chunks_mut(chunk_rays))
            .zip(poses.par_chunks_mut(CHUNK_COLUMNS))
            .enumerate()
            .for_each(|(k, ((r, i), q))| job.cast_chunk(k, r, i, q));
    } else {
        ranges
            .par_chunks_mut(chunk_rays)
            .zip(intensity.par_chunks_mut(chunk_rays))
            .enumerate()
            .for_each(|(k, (r, i))| job.cast_chunk(k, r, i, &mut []));
    }
    let buffers = Buffers {
        ranges,
        intensity,
        poses,
    };
    job.assemble(buffers, ego_est, sensor_path, sweep_s)
}
