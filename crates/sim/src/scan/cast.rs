//! Casting a scan's rays: each column's shots (their random draws made in laser order, then
//! one BVH traversal per fan of lasers), and a chunk of columns cast, their footprints
//! split at depth edges and their returns resolved, in column order.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::query::Ray;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::job::{to_f32, ScanJob, Shot, CHUNK_COLUMNS, NO_PART};
use crate::lidar::MAX_LASERS;
use crate::sensor_errors::Part;
use crate::streams::STREAM_RAYS;
use crate::world::Placed;

impl ScanJob<'_> {
    /// One column's shots: its rays cast and their draws made; the pose it fired from.
    pub fn column(
        &self,
        step: usize,
        movers_now: &mut Vec<Placed>,
        candidates: &mut Vec<u32>,
    ) -> ([Shot; MAX_LASERS], Isometry3<f32>) {
        let (p, rays, lasers) = (self.rig.params, self.rays, self.lasers);
        let tag = [
            STREAM_RAYS,
            self.frame as u64,
            self.sensor_index as u64,
            step as u64,
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(dsgrid_io::seed::stream(self.world.seed, &tag));
        let pose = if p.skew {
            let t = self.time + rays.time_offset(step, 0);
            let ego_t = self.column_ego[step];
            (self.world.place_movers)(t, movers_now);
            let ego_t32 = to_f32(&ego_t);
            movers_now.extend(self.world.ego_body.iter().map(|b| b.moved(&ego_t32)));
            to_f32(&(ego_t * self.rig.mount))
        } else {
            self.world_from_sensor
        };
        let movers = if p.skew {
            movers_now.as_slice()
        } else {
            self.frozen_movers.as_slice()
        };
        let origin: Point3<f32> = pose.translation.vector.into();
        let mut shots = [Shot::default(); MAX_LASERS];
        // The draws in laser order, whatever the fans.
        for (laser, shot) in shots[..lasers].iter_mut().enumerate() {
            shot.dir = pose.rotation * rays.direction(step, laser).cast::<f32>();
            shot.origin = origin + pose.rotation * self.lift[laser];
            shot.lost = p.dropout > 0.0 && rng.random::<f32>() < p.dropout;
            if self.model.is_some() {
                shot.noise = rng.sample(StandardNormal);
                shot.detect = rng.sample(StandardNormal);
                shot.glow = rng.sample(StandardNormal);
            } else if p.range_noise_std > 0.0 {
                shot.noise = p.range_noise_std * rng.sample::<f32, _>(StandardNormal);
            }
        }
        let scene = self.world.scene;
        let mut fan_dirs = [Vector3::zeros(); MAX_LASERS];
        for (_, members) in &self.fans {
            for (d, &l) in fan_dirs.iter_mut().zip(members) {
                *d = shots[l].dir;
            }
            scene.fan_candidates(
                &origin,
                &fan_dirs[..members.len()],
                p.max_range,
                self.spread,
                candidates,
            );
            for &laser in members {
                let shot = &mut shots[laser];
                if shot.lost {
                    continue;
                }
                let ray = Ray::new(shot.origin, shot.dir);
                shot.hit =
                    scene.cast_among(&ray, p.max_range, candidates, movers, self.want_normal);
            }
        }
        (shots, pose)
    }

    /// Casts chunk `chunk` of the columns into its share of the buffers (`poses` empty
    /// without skew).
    pub fn cast_chunk(
        &self,
        chunk: usize,
        ranges: &mut [f32],
        intensity: &mut [f32],
        poses: &mut [Isometry3<f32>],
    ) {
        let lasers = self.lasers;
        let mut movers_now = Vec::new();
        let mut candidates = Vec::new();
        let first = chunk * CHUNK_COLUMNS;
        let inner = first..first + ranges.len() / lasers;
        // With a footprint, the columns either side of the chunk are cast too: their
        // edges with the chunk's first and last columns.
        let cast = if self.footprint.is_some() {
            inner.start.saturating_sub(1)..(inner.end + 1).min(self.steps)
        } else {
            inner.clone()
        };
        let mut prev: Option<(usize, [Shot; MAX_LASERS], [[Part; 2]; MAX_LASERS])> = None;
        for step in cast {
            let (shots, pose) = self.column(step, &mut movers_now, &mut candidates);
            if self.rig.params.skew && inner.contains(&step) {
                poses[step - first] = pose;
            }
            let mut parts = [[NO_PART; 2]; MAX_LASERS];
            if let (Some(e), Some((_, before, before_parts))) = (self.footprint, prev.as_mut()) {
                self.split_edges(e, step, before, before_parts, &shots, &mut parts);
            }
            if let Some((s, before, before_parts)) = prev.take() {
                if inner.contains(&s) {
                    self.resolve(s - first, s, &before, &before_parts, ranges, intensity);
                }
            }
            prev = Some((step, shots, parts));
        }
        if let Some((s, last, last_parts)) = prev {
            if inner.contains(&s) {
                self.resolve(s - first, s, &last, &last_parts, ranges, intensity);
            }
        }
    }
}
