//! Footprint mixing at depth edges: neighbouring beams of one laser across an edge each
//! reach past it with part of their footprint onto what the other beam hit. No cast: the
//! neighbours already tell what lies beyond.

use super::job::{is_edge, ScanJob, Shot};
use crate::lidar::MAX_LASERS;
use crate::sensor_errors::{Part, SensorErrors};
use crate::streams::STREAM_EDGE;

impl ScanJob<'_> {
    /// Neighbouring beams `a` and `b` of one laser across a depth edge: the edge lies
    /// somewhere between them (at a seeded uniform share `u` of the angle between them —
    /// the firing azimuths drift against the scene from one revolution to the next), and
    /// each beam's footprint reaching past it falls on what the other beam hit.
    #[inline]
    pub fn split(&self, e: &SensorErrors, a: &Shot, b: &Shot, u: f32) -> (Part, Part) {
        let step = a.dir.angle(&b.dir);
        let edge = u * step;
        let width = |s: &Shot, other: &Shot| {
            e.footprint_rad(
                s.hit
                    .or(other.hit)
                    .map_or(self.rig.params.max_range, |h| h.range),
            )
        };
        let (wa, wb) = (width(a, b), width(b, a));
        let fa = ((0.5 * wa - edge) / wa).clamp(0.0, 0.5);
        let fb = ((0.5 * wb - (step - edge)) / wb).clamp(0.0, 0.5);
        let echo = |s: &Shot| s.hit.map(|h| self.echo_of(&h));
        (
            Part {
                fraction: fa,
                echo: echo(b),
            },
            Part {
                fraction: fb,
                echo: echo(a),
            },
        )
    }

    /// The shares of the footprints of column `step`'s shots and the column before's that
    /// reach past a depth edge between them, per laser.
    pub fn split_edges(
        &self,
        e: &SensorErrors,
        step: usize,
        before: &[Shot; MAX_LASERS],
        before_parts: &mut [[Part; 2]; MAX_LASERS],
        shots: &[Shot; MAX_LASERS],
        parts: &mut [[Part; 2]; MAX_LASERS],
    ) {
        for l in 0..self.lasers {
            let (a, b) = (&before[l], &shots[l]);
            if is_edge(a, b) {
                let tag = [
                    STREAM_EDGE,
                    self.frame as u64,
                    self.sensor_index as u64,
                    step as u64,
                    l as u64,
                ];
                let h = dsgrid_io::seed::stream(self.world.seed, &tag);
                let u = ((h >> 40) as f32 + 0.5) / (1u64 << 24) as f32;
                (before_parts[l][1], parts[l][0]) = self.split(e, a, b, u);
            }
        }
    }
}
