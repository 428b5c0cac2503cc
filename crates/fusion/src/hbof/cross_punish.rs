//! Cross-punishment (thesis §3.4, Eq. 3.16): particles that would collide are unlikely to be
//! right. Two particles *collide* if, moving with their velocities, they come within one cell
//! width of each other at a time t ∈ [−T_max, T_max] although they are apart now; each such
//! particle's weight is multiplied by γ = 1 − (1 − γ_max)(T_max − |t|)/T_max — the earlier the
//! collision, the stronger the punishment. Particles of one rigid object move in parallel
//! and never collide.
//!
//! Candidates come from a spatial hash with buckets of 2·v_max·T_max, the farthest two
//! particles can be and still meet within T_max; each particle is compared with a fixed
//! number of particles drawn from its bucket and the eight around it, so the cost is
//! O(N · candidates), never O(N²). A particle colliding with several candidates takes the
//! strongest (smallest) γ.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::{HbofParams, Particles};
use crate::grid::GridGeometry;
use crate::rng::stream;

const STREAM_PUNISH: u64 = 0x5055_4E49;
const BLOCK: usize = 4096;

/// γ of a collision at time `t` (|t| ≤ T_max).
pub fn gamma(t: f64, gamma_max: f64, t_max: f64) -> f64 {
    1.0 - (1.0 - gamma_max) * (t_max - t.abs()) / t_max
}

/// Time of the collision of particles (p, v) and (q, u), if they collide.
pub fn collision_time(
    p: [f64; 2],
    v: [f64; 2],
    q: [f64; 2],
    u: [f64; 2],
    cell: f64,
    t_max: f64,
) -> Option<f64> {
    let dp = [q[0] - p[0], q[1] - p[1]];
    let dv = [u[0] - v[0], u[1] - v[1]];
    let dist2 = dp[0] * dp[0] + dp[1] * dp[1];
    let dv2 = dv[0] * dv[0] + dv[1] * dv[1];
    if dist2 <= cell * cell || dv2 < 1e-12 {
        return None;
    }
    let t = (-(dp[0] * dv[0] + dp[1] * dv[1]) / dv2).clamp(-t_max, t_max);
    let (cx, cy) = (dp[0] + dv[0] * t, dp[1] + dv[1] * t);
    (cx * cx + cy * cy < cell * cell).then_some(t)
}

/// Punishes colliding particles in place; returns how many were punished.
pub fn punish(
    p: &mut Particles,
    _cell_start: &[u32],
    g: &GridGeometry,
    params: &HbofParams,
    cycle: u64,
) -> usize {
    let n = p.len();
    if n < 2 || params.punish_candidates == 0 {
        return 0;
    }
    let size = (2.0 * params.v_max * params.t_max).max(g.resolution);
    let bw = ((g.width as f64 * g.resolution) / size).ceil().max(1.0) as usize;
    let bh = ((g.height as f64 * g.resolution) / size).ceil().max(1.0) as usize;
    let bucket_of = |i: usize| -> usize {
        let bx = ((f64::from(p.x[i]) - g.origin_x) / size)
            .floor()
            .clamp(0.0, bw as f64 - 1.0) as usize;
        let by = ((f64::from(p.y[i]) - g.origin_y) / size)
            .floor()
            .clamp(0.0, bh as f64 - 1.0) as usize;
        by * bw + bx
    };
    let buckets: Vec<usize> = (0..n).into_par_iter().map(bucket_of).collect();
    // Counting sort of particle indices by bucket.
    let mut start = vec![0usize; bw * bh + 1];
    for &b in &buckets {
        start[b + 1] += 1;
    }
    for k in 1..start.len() {
        start[k] += start[k - 1];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; n];
    for (i, &b) in buckets.iter().enumerate() {
        members[fill[b]] = i as u32;
        fill[b] += 1;
    }
    let gammas: Vec<f32> = (0..n)
        .into_par_iter()
        .chunks(BLOCK)
        .enumerate()
        .flat_map_iter(|(blk, idx)| {
            let mut rng =
                ChaCha8Rng::seed_from_u64(stream(params.seed, &[STREAM_PUNISH, cycle, blk as u64]));
            let mut out = Vec::with_capacity(idx.len());
            for i in idx {
                let b = buckets[i];
                let (bx, by) = (b % bw, b / bw);
                let neighbours: Vec<usize> = (by.saturating_sub(1)..=(by + 1).min(bh - 1))
                    .flat_map(|y| {
                        (bx.saturating_sub(1)..=(bx + 1).min(bw - 1)).map(move |x| y * bw + x)
                    })
                    .collect();
                let pool: usize = neighbours.iter().map(|&k| start[k + 1] - start[k]).sum();
                let mut best = 1.0f64;
                if pool > 1 {
                    for _ in 0..params.punish_candidates {
                        let mut r = rng.random_range(0..pool);
                        let mut j = i;
                        for &k in &neighbours {
                            let len = start[k + 1] - start[k];
                            if r < len {
                                j = members[start[k] + r] as usize;
                                break;
                            }
                            r -= len;
                        }
                        if j == i {
                            continue;
                        }
                        let pos = |k: usize| [f64::from(p.x[k]), f64::from(p.y[k])];
                        let vel = |k: usize| [f64::from(p.vx[k]), f64::from(p.vy[k])];
                        if let Some(t) = collision_time(
                            pos(i),
                            vel(i),
                            pos(j),
                            vel(j),
                            g.resolution,
                            params.t_max,
                        ) {
                            best = best.min(gamma(t, params.gamma_max, params.t_max));
                        }
                    }
                }
                out.push(best as f32);
            }
            out
        })
        .collect();
    let mut punished = 0;
    for (w, g) in p.w.iter_mut().zip(&gammas) {
        if *g < 1.0 {
            *w *= g;
            punished += 1;
        }
    }
    punished
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collision_course_is_punished_parallel_motion_is_not() {
        // Head-on at 2 m/s each, 2 m apart: they meet at t = 0.5 s.
        let t = collision_time([0.0, 0.0], [2.0, 0.0], [2.0, 0.0], [-2.0, 0.0], 0.1, 1.0).unwrap();
        assert!((t - 0.5).abs() < 1e-12);
        assert!((gamma(t, 0.5, 1.0) - 0.75).abs() < 1e-12);
        // One rigid object: same velocity, never collide.
        assert_eq!(
            collision_time([0.0, 0.0], [2.0, 1.0], [0.3, 0.2], [2.0, 1.0], 0.1, 1.0),
            None
        );
        // Close now (same cell): not a collision.
        assert_eq!(
            collision_time([0.0, 0.0], [2.0, 0.0], [0.05, 0.0], [-2.0, 0.0], 0.1, 1.0),
            None
        );
        // Would meet only after T_max.
        assert_eq!(
            collision_time([0.0, 0.0], [1.0, 0.0], [10.0, 0.0], [-1.0, 0.0], 0.1, 1.0),
            None
        );
        // γ is γ_max at t = 0 and 1 at |t| = T_max.
        assert!(
            (gamma(0.0, 0.5, 1.0) - 0.5).abs() < 1e-12
                && (gamma(-1.0, 0.5, 1.0) - 1.0).abs() < 1e-12
        );
    }

    #[test]
    fn punish_penalises_a_collision_pair_and_spares_parallel_movers() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.1,
            width: 200,
            height: 200,
        };
        let mut p = Particles::default();
        p.push(5.0, 5.0, 2.0, 0.0, 1.0);
        p.push(7.0, 5.0, -2.0, 0.0, 1.0);
        p.push(5.0, 12.0, 1.0, 0.0, 1.0);
        p.push(5.5, 12.0, 1.0, 0.0, 1.0);
        let params = HbofParams {
            punish_candidates: 64,
            cross_punishment: true,
            ..Default::default()
        };
        let punished = punish(&mut p, &[], &g, &params, 1);
        assert_eq!(punished, 2);
        assert!((p.w[0] - 0.75).abs() < 1e-6 && (p.w[1] - 0.75).abs() < 1e-6);
        assert_eq!((p.w[2], p.w[3]), (1.0, 1.0));
    }
}
