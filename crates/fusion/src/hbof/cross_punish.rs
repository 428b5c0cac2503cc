//! Cross-punishment (thesis §3.4, Eq. 3.16): particles that would collide are unlikely to be
//! right. Two particles *collide* if, moving with their velocities, they come within one cell
//! width of each other at a time t ∈ [−T_max, T_max] although they are apart now; each such
//! particle's weight is multiplied by γ = 1 − (1 − γ_max)(T_max − |t|)/T_max — the earlier the
//! collision, the stronger the punishment. Particles of one rigid object move in parallel
//! and never collide.
//!
//! Candidates come from a space-time hash: at each of 2K sample times τ = ±T_max·k/K
//! (k = 1..K, K = `punish_samples`) every particle is put in the bucket (two cells wide) of its position
//! x + v·τ, and compared with its `punish_candidates` neighbours before and after it in
//! that bucket (particles in bucket order by index); the exact test ([`collision_time`])
//! then decides. The cost is O(N · K · candidates), never O(N²), and no random draw is
//! involved: the pairing is symmetric (each pair is tested once and punishes both), and it
//! is independent of the thread count. A particle colliding with several others
//! takes the strongest (smallest) γ. Positions that leave the grid at time τ are not hashed
//! there.
//!
//! **The search is a sample, not exact.** Two particles that meet within T_max can be up to
//! |Δv|·T_max/(2K) apart at the nearest sample time (1.25 m at 10 m/s) or straddle a bucket
//! edge, and a bucket holding more than `punish_candidates + 1` particles is not searched
//! pair by pair. Against [`exhaustive_gammas`] it finds 27–68 % of the colliding particles in
//! the `cross_punishment` experiment (`hash_recall.csv`); the tests check that it never
//! punishes a particle that does not collide, nor more strongly than the exhaustive γ.

use rayon::prelude::*;

use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

use super::params::{HbofParams, PunishMode};
use crate::grid::GridGeometry;
use crate::particles::sort::{sort_indices, ParticleCells};
use crate::particles::Particles;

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
    if dist2 <= cell * cell {
        return None;
    }
    // Closest approach at t = −(dp·dv)/|dv|², clamped to [−T_max, T_max]. With
    // t = s/|dv|², |dp + dv·t|² < cell² ⇔ |dp|²|dv|² + 2s(dp·dv) + s² < cell²|dv|²: no
    // division unless they do collide (most candidate pairs do not). Parallel motion
    // (|dv|² = 0) gives 0 < 0: no collision, and no division.
    let dot = dp[0] * dv[0] + dp[1] * dv[1];
    let lim = t_max * dv2;
    let s = (-dot).clamp(-lim, lim);
    (dist2 * dv2 + 2.0 * s * dot + s * s < cell * cell * dv2).then(|| s / dv2)
}

/// What one cross-punishment pass did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PunishStats {
    /// Particles whose weight was multiplied by a γ < 1.
    pub punished: usize,
    /// Cells holding at least one punished particle (0 without `cell_start`).
    pub cells: usize,
    /// Σ w·(1 − γ) over the punished particles: the weight the factors took away, before
    /// any per-cell rescaling.
    pub weight_moved: f64,
    /// Σ w over all particles before the pass.
    pub weight_total: f64,
}

/// γ per particle (1 where it collides with no candidate) from the space-time hash (module
/// documentation).
pub fn hashed_gammas(p: &Particles, g: &GridGeometry, params: &HbofParams) -> Vec<f32> {
    let n = p.len();
    if n < 2 || params.punish_candidates == 0 {
        return vec![1.0; n];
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
    let samples = params.punish_samples.max(1);
    for k in 1..=samples {
        for sign in [-1.0, 1.0] {
            let tau = sign * params.t_max_s * k as f64 / samples as f64;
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
            // Run r ends before the first bucket that reaches member hashed·r/RUNS; the
            // last run ends after the last bucket (else the last non-empty bucket, whose
            // end is `hashed`, would be left out).
            let mut runs: Vec<usize> = (0..=RUNS)
                .map(|r| start[1..].partition_point(|&v| (v as usize) < hashed * r / RUNS))
                .collect();
            runs[RUNS] = start.len() - 1;
            let (members, start, pp) = (&members, &start, p);
            runs.par_windows(2).for_each(|run| {
                for b in run[0]..run[1] {
                    let (lo, hi) = (start[b] as usize, start[b + 1] as usize);
                    if hi - lo < 2 {
                        continue;
                    }
                    let bucket = &members[lo..hi];
                    let len = bucket.len();
                    let c = params.punish_candidates.min(len - 1);
                    // Each pair once: a member is tested against the ⌈c/2⌉ members after
                    // it (cyclically; off ≤ c < len, so one conditional wrap replaces a
                    // modulo), and a collision punishes both — the same pairs as c
                    // neighbours alternating after and before (exactly so for even c),
                    // at half the tests. γ grows with |t|, so each particle keeps the γ of
                    // its earliest collision. Each particle is in one bucket per sample
                    // time, and a bucket is in one run: its entries have one writer.
                    let half = c.div_ceil(2);
                    let punish = |k: usize, gm: f32| {
                        let old = f32::from_bits(gammas[k].load(Relaxed));
                        gammas[k].store(old.min(gm).to_bits(), Relaxed);
                    };
                    for (pos_in, &i) in bucket.iter().enumerate() {
                        let i = i as usize;
                        let pos = [f64::from(pp.x[i]), f64::from(pp.y[i])];
                        let vel = [f64::from(pp.vx[i]), f64::from(pp.vy[i])];
                        for off in 1..=half {
                            let k = pos_in + off;
                            let j = bucket[if k >= len { k - len } else { k }] as usize;
                            let q = [f64::from(pp.x[j]), f64::from(pp.y[j])];
                            let u = [f64::from(pp.vx[j]), f64::from(pp.vy[j])];
                            if let Some(t) =
                                collision_time(pos, vel, q, u, g.resolution, params.t_max_s)
                            {
                                let gm = gamma(t.abs(), params.gamma_max, params.t_max_s) as f32;
                                punish(i, gm);
                                punish(j, gm);
                            }
                        }
                    }
                }
            });
        }
    }
    gammas
        .into_iter()
        .map(|g| f32::from_bits(g.into_inner()))
        .collect()
}

/// γ of particle `i` from every other particle (O(N)): the reference the hashed search is
/// measured and tested against. A particle colliding with several others takes the
/// smallest γ.
pub fn exhaustive_gamma(p: &Particles, i: usize, g: &GridGeometry, params: &HbofParams) -> f32 {
    let pos = |i: usize| [f64::from(p.x[i]), f64::from(p.y[i])];
    let vel = |i: usize| [f64::from(p.vx[i]), f64::from(p.vy[i])];
    let earliest = (0..p.len())
        .filter(|&j| j != i)
        .filter_map(|j| {
            collision_time(pos(i), vel(i), pos(j), vel(j), g.resolution, params.t_max_s)
        })
        .map(f64::abs)
        .fold(f64::INFINITY, f64::min);
    if earliest.is_finite() {
        gamma(earliest, params.gamma_max, params.t_max_s) as f32
    } else {
        1.0
    }
}

/// [`exhaustive_gamma`] of every particle (O(N²)).
pub fn exhaustive_gammas(p: &Particles, g: &GridGeometry, params: &HbofParams) -> Vec<f32> {
    (0..p.len())
        .into_par_iter()
        .map(|i| exhaustive_gamma(p, i, g, params))
        .collect()
}

/// Multiplies each particle's weight by its γ. With `cell_start` (particles grouped by
/// cell) the punished cells are counted, and with `rescale` each cell's weights are then
/// rescaled so its total dynamic mass is unchanged ([`PunishMode::Reshape`]); otherwise
/// the weight is lost ([`PunishMode::Lose`]).
pub fn apply_gammas(
    p: &mut Particles,
    gammas: &[f32],
    cell_start: Option<&[u32]>,
    rescale: bool,
) -> PunishStats {
    /// (weight before, weight after, particles punished, weight moved) of one range.
    fn apply(w: &mut [f32], gm: &[f32]) -> (f64, f64, usize, f64) {
        let (mut before, mut after, mut count, mut moved) = (0.0f64, 0.0f64, 0, 0.0f64);
        for (v, g) in w.iter_mut().zip(gm) {
            before += f64::from(*v);
            if *g < 1.0 {
                moved += f64::from(*v) * (1.0 - f64::from(*g));
                *v *= g;
                count += 1;
            }
            after += f64::from(*v);
        }
        (before, after, count, moved)
    }
    let mut stats = PunishStats {
        weight_total: p.w.iter().map(|&v| f64::from(v)).sum(),
        ..PunishStats::default()
    };
    match cell_start {
        Some(start) => {
            for c in 0..start.len() - 1 {
                let (a, b) = (start[c] as usize, start[c + 1] as usize);
                if b == a {
                    continue;
                }
                if b == a + 1 && rescale {
                    // A lone particle cannot be reshaped against others in its cell.
                    if gammas[a] < 1.0 {
                        stats.punished += 1;
                        stats.cells += 1;
                        stats.weight_moved += f64::from(p.w[a]) * (1.0 - f64::from(gammas[a]));
                    }
                    continue;
                }
                let (before, after, count, moved) = apply(&mut p.w[a..b], &gammas[a..b]);
                if count > 0 {
                    stats.punished += count;
                    stats.cells += 1;
                    stats.weight_moved += moved;
                    if rescale && after > 0.0 {
                        let k = (before / after) as f32;
                        p.w[a..b].iter_mut().for_each(|v| *v *= k);
                    }
                }
            }
        }
        None => {
            let (_, _, count, moved) = apply(&mut p.w, gammas);
            stats.punished = count;
            stats.weight_moved = moved;
        }
    }
    stats
}

/// Punishes colliding particles in place (hashed search, then [`apply_gammas`]).
///
/// With `cell_start` (particles grouped by cell) and [`PunishMode::Reshape`], each cell's
/// weights are rescaled afterwards so its total dynamic mass is unchanged: punishment
/// reshapes the cell's velocity distribution but does not take belief away from
/// "dynamic". With [`PunishMode::Lose`] (or ungrouped particles) the punished weight is
/// lost, as the thesis has it (Eq. 3.16 multiplies the weights; the cell's update then
/// renormalises it with its static part, Eq. 3.12) — the lost mass can come back as
/// appearing conflict K_App and be redrawn as unknown-velocity particles.
pub fn punish(
    p: &mut Particles,
    cell_start: Option<&[u32]>,
    g: &GridGeometry,
    params: &HbofParams,
) -> PunishStats {
    let gammas = hashed_gammas(p, g, params);
    let rescale = params.punish_mode == PunishMode::Reshape;
    apply_gammas(p, &gammas, cell_start, rescale)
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
        let stats = punish(&mut p, None, &g, &params);
        assert_eq!(stats.punished, 2);
        assert!((stats.weight_moved - 0.5).abs() < 1e-6 && stats.weight_total == 4.0);
        assert!((p.w[0] - 0.75).abs() < 1e-6 && (p.w[1] - 0.75).abs() < 1e-6);
        assert_eq!((p.w[2], p.w[3]), (1.0, 1.0));
    }

    /// Particles in a 4 m × 4 m patch, velocities in ±3 m/s, drawn from a seeded stream.
    fn patch(n: usize, seed: u64) -> Particles {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut p = Particles::default();
        for _ in 0..n {
            p.push(
                rng.random_range(8.0..12.0),
                rng.random_range(8.0..12.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(0.1..1.0),
            );
        }
        p
    }

    fn field() -> GridGeometry {
        GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.1,
            width: 200,
            height: 200,
        }
    }

    #[test]
    fn the_hash_finds_a_subset_of_the_exhaustive_collisions_with_their_exact_gamma() {
        let g = field();
        for (n, candidates) in [(60, 4), (400, 4), (400, 64)] {
            let p = patch(n, n as u64);
            let params = HbofParams {
                punish_candidates: candidates,
                cross_punishment: true,
                t_max_s: 0.7,
                ..Default::default()
            };
            let hashed = hashed_gammas(&p, &g, &params);
            let exact = exhaustive_gammas(&p, &g, &params);
            let mut found = 0;
            for (i, (h, e)) in hashed.iter().zip(&exact).enumerate() {
                // The hash tests fewer pairs: never a stronger punishment than the truth.
                assert!(*h >= *e - 1e-6, "particle {i}: hashed {h} < exact {e}");
                if *h < 1.0 {
                    assert!(*e < 1.0, "particle {i} punished without a collision");
                    found += 1;
                }
            }
            let colliding = exact.iter().filter(|&&e| e < 1.0).count();
            assert!(
                colliding > n / 10,
                "{colliding} of {n}: the patch must collide"
            );
            assert!(found > 0 && found <= colliding);
        }
    }

    #[test]
    fn exhaustive_gammas_of_hand_computed_pairs() {
        let g = field();
        let params = HbofParams {
            t_max_s: 1.0,
            gamma_max: 0.5,
            ..Default::default()
        };
        let mut p = Particles::default();
        // Head-on along y (motion in y), 2 m apart at 2 m/s each: meet at t = 0.5 s.
        p.push(5.0, 5.0, 0.0, 2.0, 1.0);
        p.push(5.0, 7.0, 0.0, -2.0, 1.0);
        // Met 0.25 s ago (a collision in the past), diagonal: 0.5 m/s each way.
        p.push(15.0, 15.0, 1.0, 1.0, 1.0);
        p.push(14.5, 14.5, -1.0, -1.0, 1.0);
        // A near miss just over one cell: closest approach 0.11 m.
        p.push(3.0, 15.0, 1.0, 0.0, 1.0);
        p.push(4.0, 15.11, -1.0, 0.0, 1.0);
        let e = exhaustive_gammas(&p, &g, &params);
        assert!(
            (e[0] - 0.75).abs() < 1e-6 && (e[1] - 0.75).abs() < 1e-6,
            "{e:?}"
        );
        // |t| = 0.25 s (they were together then): γ = 1 − 0.5 · 0.75.
        assert!(
            (e[2] - 0.625).abs() < 1e-6 && (e[3] - 0.625).abs() < 1e-6,
            "{e:?}"
        );
        assert_eq!((e[4], e[5]), (1.0, 1.0));
        // Exactly two particles: the hash finds the head-on pair in y too.
        let mut two = Particles::default();
        two.push(5.0, 5.0, 0.0, 2.0, 1.0);
        two.push(5.0, 7.0, 0.0, -2.0, 1.0);
        let h = hashed_gammas(&two, &g, &params);
        assert!(
            (h[0] - 0.75).abs() < 1e-6 && (h[1] - 0.75).abs() < 1e-6,
            "{h:?}"
        );
        // A pair that meets just after T_max is not punished; T_max ≠ 1 changes γ.
        assert_eq!(
            collision_time([0.0, 0.0], [1.0, 0.0], [2.2, 0.0], [-1.0, 0.0], 0.1, 1.0),
            None
        );
        let t = collision_time([0.0, 0.0], [1.0, 0.0], [2.2, 0.0], [-1.0, 0.0], 0.1, 2.0).unwrap();
        assert!((t - 1.1).abs() < 1e-9, "{t}");
        assert!((gamma(t, 0.5, 2.0) - 0.775).abs() < 1e-12);
        // Particles leaving the grid at a sample time are not hashed there, and nothing
        // outside collides.
        let mut out = Particles::default();
        out.push(0.05, 0.05, -30.0, 0.0, 1.0);
        out.push(0.05, 0.05, -30.0, 0.0, 1.0);
        assert_eq!(hashed_gammas(&out, &g, &params), vec![1.0, 1.0]);
    }

    #[test]
    fn apply_gammas_reshapes_per_cell_or_loses_the_weight() {
        // Grouped by cell: 0 — three particles, two punished; 1 — a lone punished one;
        // 2 — empty; 3 — two particles, none punished; 4 — two of zero weight, punished;
        // 5 — a lone particle, not punished.
        let mut p = Particles::default();
        for w in [0.2, 0.3, 0.5, 0.4, 0.1, 0.2, 0.0, 0.0, 0.7] {
            p.push(0.0, 0.0, 0.0, 0.0, w);
        }
        let start = [0u32, 3, 4, 4, 6, 8, 9];
        let gammas = [0.5f32, 1.0, 0.8, 0.6, 1.0, 1.0, 0.5, 0.5, 1.0];
        let mut reshaped = p.clone();
        let s = apply_gammas(&mut reshaped, &gammas, Some(&start), true);
        // Punished: 2 + 1 + 0 + 2 (zero weight) + 0; cells 0, 1 and 4.
        assert_eq!((s.punished, s.cells), (5, 3));
        let moved = 0.2 * 0.5 + 0.5 * 0.2 + 0.4 * 0.4;
        assert!((s.weight_moved - moved).abs() < 1e-6 && (s.weight_total - 2.4).abs() < 1e-6);
        // Cell 0 keeps its total 1.0, reshaped 0.1 : 0.3 : 0.4; the lone particle keeps its
        // weight exactly; unpunished cells are untouched; zero weights stay zero (no NaN).
        let cell0: f32 = reshaped.w[..3].iter().sum();
        assert!((cell0 - 1.0).abs() < 1e-6, "{cell0}");
        assert!((reshaped.w[0] / reshaped.w[1] - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(reshaped.w[3..], p.w[3..]);
        let mut lost = p.clone();
        let s = apply_gammas(&mut lost, &gammas, Some(&start), false);
        assert_eq!((s.punished, s.cells), (5, 3));
        let total: f32 = lost.w.iter().sum();
        assert!((f64::from(total) - (2.4 - moved)).abs() < 1e-6, "{total}");
        assert!((lost.w[3] - 0.24).abs() < 1e-7 && lost.w[4..] == p.w[4..]);
        let mut ungrouped = p;
        let s = apply_gammas(&mut ungrouped, &gammas, None, true);
        assert_eq!((s.punished, s.cells), (5, 0));
        assert_eq!(ungrouped.w, lost.w);
    }

    /// The hashed search written plainly: per sample time, buckets in index order, each
    /// member tested against `c` neighbours alternating after and before (the search as
    /// first written, before pairs were tested once).
    fn plain_hashed_gammas(p: &Particles, g: &GridGeometry, params: &HbofParams) -> Vec<f32> {
        let n = p.len();
        let mut out = vec![1.0f32; n];
        let size = 2.0 * g.resolution;
        let bw = ((g.width as f64 * g.resolution) / size).ceil().max(1.0) as usize;
        let bh = ((g.height as f64 * g.resolution) / size).ceil().max(1.0) as usize;
        let samples = params.punish_samples;
        for k in 1..=samples {
            for sign in [-1.0, 1.0] {
                let tau32 = (sign * params.t_max_s * k as f64 / samples as f64) as f32;
                let mut buckets = std::collections::BTreeMap::<usize, Vec<usize>>::new();
                for i in 0..n {
                    let x = (f64::from(p.x[i] + p.vx[i] * tau32) - g.origin_x) / size;
                    let y = (f64::from(p.y[i] + p.vy[i] * tau32) - g.origin_y) / size;
                    if x >= 0.0 && y >= 0.0 && x < bw as f64 && y < bh as f64 {
                        buckets
                            .entry(y as usize * bw + x as usize)
                            .or_default()
                            .push(i);
                    }
                }
                for members in buckets.values().filter(|m| m.len() >= 2) {
                    let len = members.len();
                    let c = params.punish_candidates.min(len - 1);
                    for (pos, &i) in members.iter().enumerate() {
                        for d in 0..c {
                            let off = d / 2 + 1;
                            let j = members[if d % 2 == 0 {
                                (pos + off) % len
                            } else {
                                (pos + len - off) % len
                            }];
                            let t = collision_time(
                                [f64::from(p.x[i]), f64::from(p.y[i])],
                                [f64::from(p.vx[i]), f64::from(p.vy[i])],
                                [f64::from(p.x[j]), f64::from(p.y[j])],
                                [f64::from(p.vx[j]), f64::from(p.vy[j])],
                                g.resolution,
                                params.t_max_s,
                            );
                            if let Some(t) = t {
                                let gm = gamma(t.abs(), params.gamma_max, params.t_max_s) as f32;
                                out[i] = out[i].min(gm);
                            }
                        }
                    }
                }
            }
        }
        out
    }

    #[test]
    fn the_hash_tests_exactly_the_pairs_of_its_plain_description() {
        // Crowded buckets (hundreds of particles in 4 m × 4 m), sparse ones, the grid's
        // edge (a patch that drifts out), a non-zero origin, T_max ≠ 1, candidate counts
        // from 2 to 8.
        let g = GridGeometry {
            origin_x: 5.0,
            origin_y: -3.0,
            resolution: 0.1,
            width: 120,
            height: 120,
        };
        for (n, seed, candidates, t_max, samples) in [
            (60, 1, 4, 0.7, 4),
            (400, 2, 4, 1.3, 4),
            (300, 3, 2, 1.0, 1),
            (300, 4, 8, 0.5, 3),
        ] {
            let mut p = patch(n, seed);
            for x in &mut p.x {
                *x += 3.0; // 11–15 m: the grid ends at 17 m, the fast ones leave it
            }
            for y in &mut p.y {
                *y -= 8.0;
            }
            let params = HbofParams {
                punish_candidates: candidates,
                punish_samples: samples,
                t_max_s: t_max,
                ..Default::default()
            };
            let hashed = hashed_gammas(&p, &g, &params);
            let plain = plain_hashed_gammas(&p, &g, &params);
            assert_eq!(hashed, plain, "n {n} candidates {candidates}");
            assert!(hashed.iter().filter(|&&v| v < 1.0).count() > n / 10);
        }
    }
}
