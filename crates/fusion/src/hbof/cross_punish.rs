//! Cross-punishment (thesis §3.4, Eq. 3.16): particles that would collide are unlikely to be
//! right. Two particles *collide* if, moving with their velocities, they come within one cell
//! width of each other at a time t ∈ [−T_max, T_max] although they are apart now; each such
//! particle's weight is multiplied by γ = 1 − (1 − γ_max)(T_max − |t|)/T_max — the earlier the
//! collision, the stronger the punishment. Particles of one rigid object move in parallel
//! and never collide.
//!
//! Candidates come from a space-time hash: at each of 2K sample times τ = ±T_max·k/K
//! (k = 1..K) every particle is put in the bucket (two cells wide) of its position
//! x + v·τ, and compared with its `punish_candidates` neighbours before and after it in
//! that bucket (particles in bucket order by index). Two particles that meet within T_max
//! are close at the nearest sample time, so they share a bucket there; the exact test
//! ([`collision_time`]) then decides. The cost is O(N · K · candidates), never O(N²), and
//! no random draw is involved: the pairing is symmetric (if i finds j, j finds i) and
//! independent of the thread count. A particle colliding with several others takes the
//! strongest (smallest) γ. Positions that leave the grid at time τ are not hashed there.

use rayon::prelude::*;

use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

use super::predict::{sort_indices, ParticleCells};
use super::{HbofParams, Particles};
use crate::grid::GridGeometry;

/// Sample times per sign (K).
const SAMPLES: usize = 4;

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
    // Closest approach at t = −(dp·dv)/|dv|², clamped to [−T_max, T_max]. With
    // t = s/|dv|², |dp + dv·t|² < cell² ⇔ |dp|²|dv|² + 2s(dp·dv) + s² < cell²|dv|²: no
    // division unless they do collide (most candidate pairs do not).
    let dot = dp[0] * dv[0] + dp[1] * dv[1];
    let lim = t_max * dv2;
    let s = (-dot).clamp(-lim, lim);
    (dist2 * dv2 + 2.0 * s * dot + s * s < cell * cell * dv2).then(|| s / dv2)
}

/// Punishes colliding particles in place; returns how many were punished.
///
/// With `cell_start` (particles grouped by cell), each cell's weights are rescaled
/// afterwards so its total dynamic mass is unchanged: punishment reshapes the cell's
/// velocity distribution but does not take belief away from "dynamic". (Taken away, the
/// lost mass returns as appearing conflict K_App and is redrawn as unknown-velocity
/// particles — the opposite of what cross-punishment is for; measured on step_response.)
pub fn punish(
    p: &mut Particles,
    cell_start: Option<&[u32]>,
    g: &GridGeometry,
    params: &HbofParams,
) -> usize {
    let n = p.len();
    if n < 2 || params.punish_candidates == 0 {
        return 0;
    }
    let size = 2.0 * g.resolution;
    let bw = ((g.width as f64 * g.resolution) / size).ceil().max(1.0) as usize;
    let bh = ((g.height as f64 * g.resolution) / size).ceil().max(1.0) as usize;
    let buckets_total = bw * bh;
    // γ per particle as f32 bits (atomic only so that threads may write disjoint but
    // interleaved entries; the loads and stores are plain).
    let gammas: Vec<AtomicU32> = (0..n).map(|_| AtomicU32::new(1.0f32.to_bits())).collect();
    let mut start = vec![0u32; buckets_total + 1];
    let mut members = Vec::with_capacity(n);
    let mut keys = ParticleCells::default();
    let inv = 1.0 / size;
    for k in 1..=SAMPLES {
        for sign in [-1.0, 1.0] {
            let tau = sign * params.t_max * k as f64 / SAMPLES as f64;
            let tau32 = tau as f32;
            // Bucket of every particle's position at τ (u32::MAX outside the grid).
            keys.fill(n, |i0, out| {
                let r = i0..i0 + out.len();
                let xs = p.x[r.clone()].iter().zip(&p.vx[r.clone()]);
                let ys = p.y[r.clone()].iter().zip(&p.vy[r]);
                let xs = xs.map(|(&x, &v)| (f64::from(x + v * tau32) - g.origin_x) * inv);
                let ys = ys.map(|(&y, &v)| (f64::from(y + v * tau32) - g.origin_y) * inv);
                for ((o, x), y) in out.iter_mut().zip(xs).zip(ys) {
                    let inside = (x >= 0.0) & (y >= 0.0) & (x < bw as f64) & (y < bh as f64);
                    let b = (y as i32 as u32)
                        .wrapping_mul(bw as u32)
                        .wrapping_add(x as i32 as u32);
                    *o = if inside { b } else { u32::MAX };
                }
            });
            // Stable counting sort of particle indices by bucket.
            sort_indices(&keys, &mut start, &mut members);
            // Buckets in parallel, in runs of about equal member counts; within a bucket
            // each member is tested against its neighbours in bucket order.
            const RUNS: usize = 64;
            let hashed = members.len();
            let runs: Vec<usize> = (0..=RUNS)
                .map(|r| start[1..].partition_point(|&v| (v as usize) < hashed * r / RUNS))
                .collect();
            let (members, start, pp) = (&members, &start, &*p);
            runs.par_windows(2).for_each(|run| {
                for b in run[0]..run[1] {
                    let (lo, hi) = (start[b] as usize, start[b + 1] as usize);
                    if hi - lo < 2 {
                        continue;
                    }
                    let bucket = &members[lo..hi];
                    let len = bucket.len();
                    let c = params.punish_candidates.min(len - 1);
                    for (pos_in, &i) in bucket.iter().enumerate() {
                        let i = i as usize;
                        let pos = [f64::from(pp.x[i]), f64::from(pp.y[i])];
                        let vel = [f64::from(pp.vx[i]), f64::from(pp.vy[i])];
                        // The earliest collision (smallest |t|) punishes most: γ grows
                        // with |t|.
                        let mut earliest = f64::INFINITY;
                        // Neighbours after and before, cyclically within the bucket,
                        // alternating sides (c odd: one more after), so both directions
                        // are covered; off ≤ c < len, so one conditional wrap replaces a
                        // modulo.
                        for d in 0..c {
                            let off = d / 2 + 1;
                            let k = if d % 2 == 0 {
                                pos_in + off
                            } else {
                                pos_in + len - off
                            };
                            let j = bucket[if k >= len { k - len } else { k }] as usize;
                            let q = [f64::from(pp.x[j]), f64::from(pp.y[j])];
                            let u = [f64::from(pp.vx[j]), f64::from(pp.vy[j])];
                            if let Some(t) =
                                collision_time(pos, vel, q, u, g.resolution, params.t_max)
                            {
                                earliest = earliest.min(t.abs());
                            }
                        }
                        if earliest.is_finite() {
                            // Each particle is in one bucket per sample time: its entry
                            // has one writer at a time.
                            let punished = gamma(earliest, params.gamma_max, params.t_max);
                            let old = f32::from_bits(gammas[i].load(Relaxed));
                            gammas[i].store(old.min(punished as f32).to_bits(), Relaxed);
                        }
                    }
                }
            });
        }
    }
    let gammas: Vec<f32> = gammas
        .into_iter()
        .map(|g| f32::from_bits(g.into_inner()))
        .collect();
    let mut punished = 0;
    let apply = |w: &mut [f32], gm: &[f32]| {
        let before: f64 = w.iter().map(|&v| f64::from(v)).sum();
        let mut after = 0.0f64;
        let mut count = 0;
        for (v, g) in w.iter_mut().zip(gm) {
            if *g < 1.0 {
                *v *= g;
                count += 1;
            }
            after += f64::from(*v);
        }
        (before, after, count)
    };
    match cell_start {
        Some(start) => {
            for c in 0..start.len() - 1 {
                let (a, b) = (start[c] as usize, start[c + 1] as usize);
                if b - a < 2 {
                    // A lone particle cannot be reshaped against others in its cell.
                    punished += usize::from(b == a + 1 && gammas[a] < 1.0);
                    continue;
                }
                let (before, after, count) = apply(&mut p.w[a..b], &gammas[a..b]);
                punished += count;
                if count > 0 && after > 0.0 {
                    let k = (before / after) as f32;
                    p.w[a..b].iter_mut().for_each(|v| *v *= k);
                }
            }
        }
        None => punished = apply(&mut p.w, &gammas).2,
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
        let punished = punish(&mut p, None, &g, &params);
        assert_eq!(punished, 2);
        assert!((p.w[0] - 0.75).abs() < 1e-6 && (p.w[1] - 0.75).abs() < 1e-6);
        assert_eq!((p.w[2], p.w[3]), (1.0, 1.0));
    }
}
