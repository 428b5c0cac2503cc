//! Cross-punishment against a brute-force reference that shares no code with it: every
//! pair's closest approach on [−T_max, T_max] searched numerically. Random particle sets
//! (50–500 particles, 2-D velocities, a grid with a non-zero origin, T_max ≠ 1, particles
//! near the border and many in one bucket) check the exact pair test and γ
//! ([`exhaustive_gammas`]), the hashed search against it (a subset, never a stronger γ,
//! punished particles in pairs), and the per-cell reshaping of [`punish`].

use dsgrid_fusion::hbof::{
    exhaustive_gammas, hashed_gammas, punish, HbofParams, Particles, PunishMode,
};
use dsgrid_fusion::GridGeometry;
use proptest::prelude::*;

/// Golden-section steps per pair of the reference (the bracket shrinks 0.618× per step).
const GOLDEN_STEPS: usize = 60;

/// The reference γ of every particle and whether it is decided (no pair lies within 1e-6 m
/// of the one-cell boundary): per pair the closest approach on [−T, T] found by a
/// golden-section search of the distance (no closed form).
fn reference(p: &Particles, cell: f64, t_max: f64, gamma_max: f64) -> (Vec<f64>, Vec<bool>) {
    let n = p.len();
    let mut gammas = vec![1.0f64; n];
    let mut decided = vec![true; n];
    let at = |i: usize, t: f64| {
        (
            f64::from(p.x[i]) + f64::from(p.vx[i]) * t,
            f64::from(p.y[i]) + f64::from(p.vy[i]) * t,
        )
    };
    for i in 0..n {
        for j in i + 1..n {
            let d = |t: f64| {
                let (a, b) = (at(i, t), at(j, t));
                ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
            };
            // d² is convex in t: golden-section search for its minimum on [−T, T].
            let (mut lo, mut hi) = (-t_max, t_max);
            let r = (5f64.sqrt() - 1.0) / 2.0;
            for _ in 0..GOLDEN_STEPS {
                let (a, b) = (hi - r * (hi - lo), lo + r * (hi - lo));
                if d(a) < d(b) {
                    hi = b;
                } else {
                    lo = a;
                }
            }
            let best_t = (lo + hi) / 2.0;
            let best_d = d(best_t);
            let dv = (f64::from(p.vx[i] - p.vx[j]).powi(2) + f64::from(p.vy[i] - p.vy[j]).powi(2))
                .sqrt();
            let tol = 1e-6;
            let now = d(0.0);
            let ambiguous = (now - cell).abs() < 1e-6 || (best_d - cell).abs() < tol;
            if ambiguous {
                decided[i] = false;
                decided[j] = false;
                continue;
            }
            if now > cell && best_d < cell && dv > 1e-6 {
                let g = 1.0 - (1.0 - gamma_max) * (t_max - best_t.abs()) / t_max;
                gammas[i] = gammas[i].min(g);
                gammas[j] = gammas[j].min(g);
            }
        }
    }
    (gammas, decided)
}

/// A grid with a non-zero origin, and a particle set: a cluster in a few buckets, a band
/// along the grid's left border, and scattered particles.
fn scene() -> impl Strategy<Value = (GridGeometry, Particles, f64, f64)> {
    (
        50usize..500,
        -50.0f64..50.0,
        -50.0f64..50.0,
        0.4f64..2.5,
        0.1f64..0.9,
        any::<u64>(),
    )
        .prop_map(|(n, ox, oy, t_max, gamma_max, seed)| {
            use rand::{Rng, SeedableRng};
            let g = GridGeometry {
                origin_x: ox,
                origin_y: oy,
                resolution: 0.1,
                width: 120,
                height: 90,
            };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut p = Particles::default();
            for k in 0..n {
                let (x, y) = match k % 3 {
                    // Many in one bucket (0.2 m) or a few next to each other.
                    0 => (
                        ox + 6.0 + rng.random_range(0.0..0.5),
                        oy + 4.5 + rng.random_range(0.0..0.5),
                    ),
                    // Near the left and bottom borders.
                    1 => (
                        ox + rng.random_range(0.0..0.4),
                        oy + rng.random_range(0.0..9.0),
                    ),
                    _ => (
                        ox + rng.random_range(0.0..12.0),
                        oy + rng.random_range(0.0..9.0),
                    ),
                };
                p.push(
                    x as f32,
                    y as f32,
                    rng.random_range(-6.0..6.0),
                    rng.random_range(-6.0..6.0),
                    rng.random_range(0.05..1.0),
                );
            }
            (g, p, t_max, gamma_max)
        })
}

fn params(t_max: f64, gamma_max: f64) -> HbofParams {
    HbofParams {
        t_max_s: t_max,
        gamma_max,
        punish_candidates: 8,
        punish_samples: 6,
        ..HbofParams::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    /// The exact test: the same punished set and γ as the sampled reference.
    #[test]
    fn exhaustive_gammas_are_the_brute_force_reference((g, p, t_max, gamma_max) in scene()) {
        let exact = exhaustive_gammas(&p, &g, &params(t_max, gamma_max));
        let (reference, decided) = reference(&p, g.resolution, t_max, gamma_max);
        let step = 1e-5;
        let mut punished = 0;
        for i in 0..p.len() {
            if !decided[i] {
                continue;
            }
            prop_assert!(
                (f64::from(exact[i]) - reference[i]).abs() <= step,
                "particle {i}: exact γ {} vs reference {}", exact[i], reference[i]
            );
            punished += usize::from(reference[i] < 1.0);
        }
        // The scenes do collide: the cluster holds fast crossing particles.
        prop_assert!(punished > 0);
    }

    /// The hashed search: only colliding particles, never more strongly than their exact
    /// γ, and punished in pairs (no particle punished alone).
    #[test]
    fn hashed_gammas_are_a_subset_of_the_reference((g, p, t_max, gamma_max) in scene()) {
        let hp = params(t_max, gamma_max);
        let hashed = hashed_gammas(&p, &g, &hp);
        let exact = exhaustive_gammas(&p, &g, &hp);
        let mut count = 0;
        for i in 0..p.len() {
            prop_assert!(hashed[i] >= exact[i] - 1e-6, "particle {i}: {} < {}", hashed[i], exact[i]);
            if hashed[i] < 1.0 {
                prop_assert!(exact[i] < 1.0);
                count += 1;
            }
        }
        prop_assert!(count != 1);
        // Every punished particle's γ is that of a collision with another punished one.
        for i in (0..p.len()).filter(|&i| hashed[i] < 1.0) {
            let partner = (0..p.len()).any(|j| j != i && hashed[j] <= hashed[i] + 1e-6 && {
                let t = dsgrid_fusion::hbof::collision_time(
                    [f64::from(p.x[i]), f64::from(p.y[i])], [f64::from(p.vx[i]), f64::from(p.vy[i])],
                    [f64::from(p.x[j]), f64::from(p.y[j])], [f64::from(p.vx[j]), f64::from(p.vy[j])],
                    g.resolution, t_max);
                t.is_some_and(|t| (dsgrid_fusion::hbof::gamma(t, gamma_max, t_max) as f32 - hashed[i]).abs() < 1e-6)
            });
            prop_assert!(partner, "particle {i} punished with γ {} by no partner", hashed[i]);
        }
    }

    /// Reshaping per cell keeps each cell's weight and lowers the colliding particles
    /// against their cell-mates; losing takes exactly Σ w(1 − γ).
    #[test]
    fn reshaping_keeps_cell_totals((g, p, t_max, gamma_max) in scene()) {
        // Group into cells of 10 particles in index order.
        let starts: Vec<u32> = (0..=p.len().div_ceil(10)).map(|c| (10 * c).min(p.len()) as u32).collect();
        let hp = HbofParams { punish_mode: PunishMode::Reshape, ..params(t_max, gamma_max) };
        let gammas = hashed_gammas(&p, &g, &hp);
        let mut q = p.clone();
        let stats = punish(&mut q, Some(&starts), &g, &hp);
        prop_assert_eq!(stats.punished, gammas.iter().filter(|&&x| x < 1.0).count());
        for c in starts.windows(2) {
            let (a, b) = (c[0] as usize, c[1] as usize);
            let before: f64 = p.w[a..b].iter().map(|&v| f64::from(v)).sum();
            let after: f64 = q.w[a..b].iter().map(|&v| f64::from(v)).sum();
            prop_assert!((before - after).abs() <= 1e-5 * before.max(1.0), "cell {a}..{b}: {before} → {after}");
            for i in a..b {
                for j in a..b {
                    if gammas[i] < gammas[j] {
                        let (ri, rj) = (q.w[i] / p.w[i], q.w[j] / p.w[j]);
                        prop_assert!(ri < rj, "{i} (γ {}) kept {ri}, {j} (γ {}) kept {rj}", gammas[i], gammas[j]);
                    }
                }
            }
        }
        let lose = HbofParams { punish_mode: PunishMode::Lose, ..hp };
        let mut r = p.clone();
        let stats = punish(&mut r, Some(&starts), &g, &lose);
        let moved: f64 = (0..p.len()).map(|i| f64::from(p.w[i]) * (1.0 - f64::from(gammas[i]))).sum();
        prop_assert!((stats.weight_moved - moved).abs() < 1e-4, "{} vs {moved}", stats.weight_moved);
        let total_before: f64 = p.w.iter().map(|&v| f64::from(v)).sum();
        let total_after: f64 = r.w.iter().map(|&v| f64::from(v)).sum();
        prop_assert!((total_before - total_after - moved).abs() < 1e-3);
        prop_assert!((stats.weight_total - total_before).abs() < 1e-4);
    }
}

/// `collision_time` in 2-D, hand-computed: a diagonal approach, a near miss just over one
/// cell, a meeting just past T_max (and just inside it), a collision in the past, and
/// particles that are already within a cell.
#[test]
fn collision_time_cases() {
    use dsgrid_fusion::hbof::collision_time;
    let cell = 0.1;
    // Diagonal: p at (0, 0) moving (1, 1), q at (1, 1) still: they meet at t = 1.
    let t = collision_time([0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [0.0, 0.0], cell, 2.0).unwrap();
    assert!((t - 1.0).abs() < 1e-12, "{t}");
    // Head-on in y at 2 m/s closing speed 4, 2 m apart: t = 0.5.
    let t = collision_time([5.0, 0.0], [0.0, 2.0], [5.0, 2.0], [0.0, -2.0], cell, 1.0).unwrap();
    assert!((t - 0.5).abs() < 1e-12, "{t}");
    // A miss by 0.1001 m (closest approach just over one cell): no collision; by 0.0999: one.
    assert!(collision_time([0.0, 0.0], [1.0, 0.0], [1.0, 0.1001], [0.0, 0.0], cell, 2.0).is_none());
    let t = collision_time([0.0, 0.0], [1.0, 0.0], [1.0, 0.0999], [0.0, 0.0], cell, 2.0).unwrap();
    assert!((t - 1.0).abs() < 1e-12);
    // The closest approach at t = 1.01 with T_max = 1: clamped to t = 1, where they are
    // still 0.01 + apart in x and 0.05 in y — within a cell, so it counts at T_max.
    let t = collision_time([0.0, 0.0], [1.0, 0.0], [1.01, 0.05], [0.0, 0.0], cell, 1.0).unwrap();
    assert!((t - 1.0).abs() < 1e-12, "{t}");
    // Closest approach at 1.2 s, 0.2 m short at T_max = 1: no collision within the horizon.
    assert!(collision_time([0.0, 0.0], [1.0, 0.0], [1.2, 0.0], [0.0, 0.0], cell, 1.0).is_none());
    // In the past: they met 0.5 s ago.
    let t = collision_time([0.5, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0], cell, 1.0).unwrap();
    assert!((t + 0.5).abs() < 1e-12, "{t}");
    // Exactly one cell apart at the closest approach (binary fractions: exact) is not a
    // collision; a hair closer is. Exactly one cell apart now is "already within".
    let c = 0.125;
    assert!(collision_time([0.0, 0.0], [1.0, 0.0], [1.0, 0.125], [0.0, 0.0], c, 2.0).is_none());
    assert!(collision_time([0.0, 0.0], [1.0, 0.0], [1.0, 0.124], [0.0, 0.0], c, 2.0).is_some());
    assert!(collision_time([0.0, 0.0], [1.0, 0.0], [0.125, 0.0], [0.0, 0.0], c, 2.0).is_none());
    // Slow relative motion still counts when it closes the gap within T_max.
    let t = collision_time([0.0, 0.0], [0.0, 0.0], [0.2, 0.0], [-0.1, 0.0], c, 2.0).unwrap();
    assert!((t - 2.0).abs() < 1e-12, "{t}");
    // Already within a cell, or moving in parallel: never a collision.
    assert!(collision_time([0.0, 0.0], [1.0, 0.0], [0.05, 0.0], [0.0, 0.0], cell, 1.0).is_none());
    assert!(collision_time([0.0, 0.0], [1.0, 2.0], [3.0, 0.0], [1.0, 2.0], cell, 1.0).is_none());
}

/// Exactly two particles: a collision 0.4 s ahead with T_max = 2 punishes both with
/// γ = 1 − (1 − γ_max)(2 − 0.4)/2, found by the exact test and by the hash at the sample
/// time they meet; a meeting 0.4 s ago punishes as strongly.
#[test]
fn two_particles() {
    let g = GridGeometry {
        origin_x: -5.0,
        origin_y: 3.0,
        resolution: 0.1,
        width: 100,
        height: 60,
    };
    let mut p = Particles::default();
    p.push(-1.0, 6.0, 0.0, 2.5, 1.0);
    p.push(-1.0, 8.0, 0.0, -2.5, 1.0);
    let hp = HbofParams {
        t_max_s: 2.0,
        gamma_max: 0.3,
        punish_candidates: 1,
        // Sample times ±0.4·k: the hash sees the pair in one bucket at τ = 0.4.
        punish_samples: 5,
        ..HbofParams::default()
    };
    let expected = 1.0 - 0.7 * (2.0 - 0.4) / 2.0;
    let exact = exhaustive_gammas(&p, &g, &hp);
    let hashed = hashed_gammas(&p, &g, &hp);
    for v in [exact, hashed] {
        assert!(
            (f64::from(v[0]) - expected).abs() < 1e-6 && v[0] == v[1],
            "{v:?}"
        );
    }
    // Moving apart (the meeting 0.4 s ago) punishes just as strongly.
    p.vy = vec![-2.5, 2.5];
    p.y = vec![8.0, 6.0];
    let v = exhaustive_gammas(&p, &g, &hp);
    assert!((f64::from(v[0]) - expected).abs() < 1e-6, "{v:?}");
    // One particle: nothing to collide with.
    let mut one = Particles::default();
    one.push(0.0, 5.0, 1.0, 0.0, 1.0);
    assert_eq!(hashed_gammas(&one, &g, &hp), vec![1.0]);
}

/// Positions that leave the grid at a sample time are not hashed there: two particles that
/// meet just outside each edge of the grid at τ = 0.5 (a sample time) are not punished by
/// the hash although they collide (the exact test says so), while the same pair meeting
/// just inside is.
#[test]
fn meetings_outside_the_grid_are_not_hashed() {
    let g = GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.1,
        width: 100,
        height: 80,
    };
    let hp = HbofParams {
        t_max_s: 1.0,
        gamma_max: 0.5,
        punish_candidates: 2,
        punish_samples: 2,
        ..HbofParams::default()
    };
    // A pair meeting at `at` at t = 0.5, approaching along `dir` at 1.1 m/s each.
    let pair = |at: (f32, f32), dir: (f32, f32)| {
        let mut p = Particles::default();
        p.push(
            at.0 - 0.55 * dir.0,
            at.1 - 0.55 * dir.1,
            1.1 * dir.0,
            1.1 * dir.1,
            1.0,
        );
        p.push(
            at.0 + 0.55 * dir.0,
            at.1 + 0.55 * dir.1,
            -1.1 * dir.0,
            -1.1 * dir.1,
            1.0,
        );
        p
    };
    for (name, at, dir) in [
        ("right", (10.5f32, 4.0f32), (1.0f32, 0.0f32)),
        ("top", (5.0, 8.5), (0.0, 1.0)),
        ("left", (-0.5, 4.0), (1.0, 0.0)),
        ("bottom", (5.0, -0.5), (0.0, 1.0)),
    ] {
        let p = pair(at, dir);
        let exact = exhaustive_gammas(&p, &g, &hp);
        assert!(exact[0] < 1.0 && exact[1] < 1.0, "{name}: {exact:?}");
        assert_eq!(hashed_gammas(&p, &g, &hp), vec![1.0, 1.0], "{name}");
        // Moved inside by a metre: found.
        let inside = (
            at.0 - dir.1
                + if at.0 < 0.0 {
                    1.0
                } else if at.0 > 10.0 {
                    -1.0
                } else {
                    0.0
                },
            at.1 + if at.1 < 0.0 {
                1.0
            } else if at.1 > 8.0 {
                -1.0
            } else {
                0.0
            },
        );
        let q = pair(inside, dir);
        let hashed = hashed_gammas(&q, &g, &hp);
        assert!(
            hashed[0] < 1.0 && hashed[0] == hashed[1],
            "{name} inside {inside:?}: {hashed:?}"
        );
    }
}
