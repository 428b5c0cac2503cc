//! Drawing the next particle set (thesis §3.3.1–3.3.3) and weight normalisation (Eq. 3.12).

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::state::Hbof;
use super::update::DynamicCell;
use crate::grid::GridGeometry;
use crate::particles::storage::Slots;
use crate::particles::Particles;
use crate::rng::stream;

const STREAM_DRAW: u64 = 0x4452_4157;

/// A cell to draw from: its masses after the update, and what the draw decides.
#[derive(Clone, Copy)]
struct CellDraw {
    d: DynamicCell,
    /// Particles to draw.
    count: usize,
    /// Weight of each new particle.
    weight: f32,
}

/// Draws N particles from the update's `dynamic` cells: cells by dynamic mass, particles
/// within a cell by weight (both systematic resampling: one uniform offset per cycle and
/// per cell, low variance); newborn mass becomes particles with velocities uniform in
/// ±v_max. New weights of a cell sum to its dynamic mass (Eq. 3.12). A cell that receives
/// no particle returns its dynamic mass to P(occupied, v = 0), so every cell keeps
/// p_occ0 + p_emp0 + Σw = 1. Returns the total dynamic mass.
pub fn draw_particles(h: &mut Hbof, dynamic: &[DynamicCell]) -> f64 {
    let start = &h.cell_start;
    let mut cells: Vec<CellDraw> = dynamic
        .iter()
        .map(|&d| CellDraw {
            d,
            count: 0,
            weight: 0.0,
        })
        .collect();
    let total: f64 = cells.iter().map(|c| c.d.mass()).sum();
    let budget = h.params.particles;
    if total > 0.0 && budget > 0 {
        let mut rng = ChaCha8Rng::seed_from_u64(stream(h.params.seed, &[STREAM_DRAW, h.cycle]));
        let u0: f64 = rng.random();
        let mut cum = 0.0;
        let mut prev = 0usize;
        let scale = budget as f64 / total;
        for c in &mut cells {
            cum += c.d.mass();
            // The argument is ≥ 0, so truncation is the floor.
            let upto = ((cum * scale + u0) as usize).min(budget);
            c.count = upto - prev;
            prev = upto;
        }
    }
    let scaling = h.params.thesis_weight_scaling;
    for c in &mut cells {
        let mass = c.d.mass();
        if c.count == 0 {
            let i = c.d.cell as usize;
            h.p_occ0[i] = (f64::from(h.p_occ0[i]) + mass).min(1.0) as f32;
        } else if scaling {
            // Raw weights 1/N · N/3 each, then the cell normalised with its static part.
            let i = c.d.cell as usize;
            let raw = c.count as f64 / 3.0;
            let total = f64::from(h.p_occ0[i]) + f64::from(h.p_emp0[i]) + raw;
            h.p_occ0[i] = (f64::from(h.p_occ0[i]) / total) as f32;
            h.p_emp0[i] = (f64::from(h.p_emp0[i]) / total) as f32;
            c.weight = (1.0 / 3.0 / total) as f32;
        } else {
            c.weight = (mass / c.count as f64) as f32;
        }
    }
    let drawn: Vec<&CellDraw> = cells.iter().filter(|c| c.count > 0).collect();
    let firsts = crate::particles::storage::first_slots(drawn.iter().map(|c| c.count));
    let total_new: usize = drawn.iter().map(|c| c.count).sum();
    let mut next = std::mem::take(&mut h.scratch.spare);
    crate::particles::storage::resize(&mut next, total_new);
    let (cuts, slot_cuts) = crate::particles::storage::work_items(&firsts, total_new);
    let pieces = Slots::split(&mut next, &slot_cuts);
    // The old particles, grouped by cell.
    let old = &h.particles;
    let (g, window) = (h.geometry, h.window);
    let (seed, cycle, v_max) = (h.params.seed, h.cycle, h.params.v_max_mps);
    pieces
        .into_par_iter()
        .zip(cuts.par_windows(2))
        .for_each(|(mut slots, range)| {
            for c in &drawn[range[0]..range[1]] {
                let cell = c.d.cell as usize;
                let (a, b) = (start[cell] as usize, start[cell + 1] as usize);
                let out = slots.take(c.count);
                let mut rng =
                    SmallRng::seed_from_u64(stream(seed, &[STREAM_DRAW, cycle, c.d.cell.into()]));
                let (x0, y0) = cell_corner(&g, window.local(cell));
                let square = (x0, y0, g.resolution);
                draw_cell(c, old, a..b, square, v_max, &mut rng, out);
            }
        });
    // The new particles are written in cell order: rebuild the cell ranges.
    crate::particles::storage::rebuild_cell_start(&mut h.cell_start, &firsts, total_new, |k| {
        drawn[k].d.cell as usize
    });
    h.scratch.spare = std::mem::replace(&mut h.particles, next);
    total
}

/// The lower corner of local cell `index`, world metres.
fn cell_corner(g: &GridGeometry, index: usize) -> (f64, f64) {
    let (ix, iy) = g.cell_of_index(index);
    (
        g.origin_x + ix as f64 * g.resolution,
        g.origin_y + iy as f64 * g.resolution,
    )
}

/// Draws cell `c`'s new particles into `out` from its old particles `old[range]`; new
/// particles are placed uniformly in the cell `(x0, y0, edge)`: its lower corner and its
/// edge length.
///
/// Systematic resampling within the cell: the k-th draw sits at (k + u0)/count of the
/// cell's mass — the newborn mass first (unknown velocity, §3.3.3: anywhere in the cell, v
/// uniform in ±v_max), then the particles' cumulative weights, walked once.
fn draw_cell(
    c: &CellDraw,
    old: &Particles,
    range: std::ops::Range<usize>,
    (x0, y0, resolution): (f64, f64, f64),
    v_max: f64,
    rng: &mut SmallRng,
    out: Slots<'_>,
) {
    let (a, b) = (range.start, range.end);
    let u0: f64 = rng.random();
    let spacing = c.d.mass() / c.count as f64;
    let all_new = c.d.existing <= 0.0 || b == a;
    // Stored weights → updated weights (existing > 0 where used, so the factor is too).
    let inv_factor = 1.0 / c.d.factor;
    let (mut j, mut below) = (a, 0.0f64);
    let Slots {
        x,
        y,
        vx,
        vy,
        w,
        unknown,
    } = out;
    for (k, ((((x, y), vx), vy), unknown)) in x
        .iter_mut()
        .zip(y.iter_mut())
        .zip(vx.iter_mut())
        .zip(vy.iter_mut())
        .zip(unknown.iter_mut())
        .enumerate()
    {
        let u = (k as f64 + u0) * spacing;
        if all_new || u < c.d.newborn {
            *x = (x0 + rng.random::<f64>() * resolution) as f32;
            *y = (y0 + rng.random::<f64>() * resolution) as f32;
            *vx = rng.random_range(-v_max..=v_max) as f32;
            *vy = rng.random_range(-v_max..=v_max) as f32;
            *unknown = 1;
        } else {
            // In units of the stored weights.
            let target = (u - c.d.newborn) * inv_factor;
            while j + 1 < b && below + f64::from(old.w[j]) <= target {
                below += f64::from(old.w[j]);
                j += 1;
            }
            *x = old.x[j];
            *y = old.y[j];
            *vx = old.vx[j];
            *vy = old.vy[j];
            *unknown = 0;
        }
    }
    w.fill(c.weight);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hbof::HbofParams;

    /// The draw against its description: the budget N split over the cells within one of
    /// N·m/Σm, all of it drawn; each drawn cell's new weights summing to its dynamic mass;
    /// a cell drawing nothing returning its mass to P(occupied, v = 0); within a cell the
    /// newborn share and each old particle's copies within one of their share of the
    /// cell's draws; newborn particles in their cell with velocities in ±v_max.
    #[test]
    fn draw_follows_its_description() {
        let g = GridGeometry {
            origin_x: -1.0,
            origin_y: 2.0,
            resolution: 0.5,
            width: 8,
            height: 4,
        };
        let params = HbofParams {
            particles: 1000,
            thesis_weight_scaling: false,
            v_max_mps: 4.0,
            ..HbofParams::default()
        };
        let mut h = Hbof::new(g, params);
        let centre = |cell: usize| g.center_of(cell % 8, cell / 8);
        let mut p = Particles::default();
        // Cell 3: four particles, stored weights 0.1–0.4 (Σ 1), told apart by vx.
        let (x3, y3) = centre(3);
        for (k, w) in [0.1f32, 0.2, 0.3, 0.4].into_iter().enumerate() {
            p.push(x3 as f32, y3 as f32, 10.0 + k as f32, 0.0, w);
        }
        // Cell 10: two particles, Σ 0.2.
        let (x10, y10) = centre(10);
        p.push(x10 as f32, y10 as f32, 20.0, 0.0, 0.05);
        p.push(x10 as f32, y10 as f32, 21.0, 0.0, 0.15);
        h.set_particles(p);
        let dynamic = [
            DynamicCell {
                cell: 3,
                existing: 0.5,
                factor: 0.5,
                newborn: 0.1,
            },
            DynamicCell {
                cell: 10,
                existing: 0.2,
                factor: 1.0,
                newborn: 0.0,
            },
            DynamicCell {
                cell: 20,
                existing: 0.0,
                factor: 1.0,
                newborn: 0.3,
            },
            DynamicCell {
                cell: 25,
                existing: 0.0,
                factor: 1.0,
                newborn: 1e-5,
            },
        ];
        let sum: f64 = dynamic.iter().map(DynamicCell::mass).sum();
        let total = draw_particles(&mut h, &dynamic);
        assert!((total - sum).abs() < 1e-12);
        let q = &h.particles;
        assert_eq!(q.len(), 1000);
        assert_eq!(h.cell_start[g.len()] as usize, 1000);
        for d in &dynamic {
            let c = d.cell as usize;
            let (a, b) = (h.cell_start[c] as usize, h.cell_start[c + 1] as usize);
            let count = b - a;
            let expected = 1000.0 * d.mass() / sum;
            assert!(
                (count as f64 - expected).abs() <= 1.0,
                "cell {c}: {count} vs {expected}"
            );
            if count == 0 {
                assert!(
                    (f64::from(h.p_occ0[c]) - (0.5 + d.mass())).abs() < 1e-6,
                    "cell {c}"
                );
                continue;
            }
            let w: f64 = q.w[a..b].iter().map(|&v| f64::from(v)).sum();
            assert!(
                (w - d.mass()).abs() < 1e-5,
                "cell {c}: Σw {w} vs {}",
                d.mass()
            );
            let newborn = (a..b).filter(|&i| q.unknown[i] == 1).count();
            let share = count as f64 * d.newborn / d.mass();
            assert!(
                (newborn as f64 - share).abs() <= 1.0,
                "cell {c}: {newborn} newborn vs {share}"
            );
            let (cx, cy) = centre(c);
            for i in (a..b).filter(|&i| q.unknown[i] == 1) {
                assert!(
                    (f64::from(q.x[i]) - cx).abs() <= 0.25
                        && (f64::from(q.y[i]) - cy).abs() <= 0.25
                );
                assert!(q.vx[i].abs() <= 4.0 && q.vy[i].abs() <= 4.0);
            }
        }
        // Copies of each old particle: its updated weight's share of the cell's draws.
        for (c, vxs, ws, factor, newborn) in [
            (
                3usize,
                vec![10.0f32, 11.0, 12.0, 13.0],
                vec![0.1, 0.2, 0.3, 0.4],
                0.5,
                0.1,
            ),
            (10, vec![20.0, 21.0], vec![0.05, 0.15], 1.0, 0.0),
        ] {
            let (a, b) = (h.cell_start[c] as usize, h.cell_start[c + 1] as usize);
            let mass: f64 = ws.iter().sum::<f64>() * factor + newborn;
            for (vx, w) in vxs.iter().zip(&ws) {
                let copies = (a..b)
                    .filter(|&i| q.unknown[i] == 0 && q.vx[i] == *vx)
                    .count();
                let share = (b - a) as f64 * w * factor / mass;
                assert!(
                    (copies as f64 - share).abs() <= 1.0,
                    "cell {c} vx {vx}: {copies} vs {share}"
                );
            }
        }
        // Cells not drawn are empty, and the ranges are in cell order.
        for c in 0..g.len() {
            assert!(h.cell_start[c] <= h.cell_start[c + 1]);
            if !dynamic.iter().any(|d| d.cell as usize == c) {
                assert_eq!(h.cell_start[c], h.cell_start[c + 1], "cell {c}");
            }
        }
    }

    /// On a grid of more cells than one range-rebuild chunk (65,536): the cell ranges of
    /// drawn cells in both chunks; newborn particles spread over their whole cell and over
    /// ±v_max in both axes, not only inside the bounds; a cell whose update claims
    /// existing mass but holds no particle draws newborn particles only.
    #[test]
    fn draw_on_a_large_grid_spreads_newborn_particles() {
        let g = GridGeometry {
            origin_x: 3.0,
            origin_y: -7.0,
            resolution: 0.25,
            width: 300,
            height: 250,
        };
        let v_max = 5.0;
        let params = HbofParams {
            particles: 4000,
            thesis_weight_scaling: false,
            v_max_mps: v_max,
            ..HbofParams::default()
        };
        let mut h = Hbof::new(g, params);
        let newborn = |cell: u32, m: f64| DynamicCell {
            cell,
            existing: 0.0,
            factor: 1.0,
            newborn: m,
        };
        let dynamic = [
            newborn(100, 0.2),
            DynamicCell {
                cell: 500,
                existing: 0.2,
                factor: 1.0,
                newborn: 0.0,
            },
            newborn(70_000, 0.5),
            newborn(74_999, 0.1),
        ];
        draw_particles(&mut h, &dynamic);
        let q = &h.particles;
        assert_eq!(q.len(), 4000);
        // Each cell's expected start: the expected counts of the drawn cells before it.
        let mut at = 0;
        let expected_start: Vec<u32> = (0..=g.len())
            .map(|c| {
                let start = at;
                if let Some(d) = dynamic.iter().find(|d| d.cell as usize == c) {
                    at += (4000.0 * d.mass()).round() as u32;
                }
                start
            })
            .collect();
        for (c, (&start, &expected)) in h.cell_start.iter().zip(&expected_start).enumerate() {
            assert!(
                start.abs_diff(expected) <= 1,
                "cell {c}: start {start} vs {expected}"
            );
        }
        let range = |c: usize| h.cell_start[c] as usize..h.cell_start[c + 1] as usize;
        assert!(range(500).all(|i| q.unknown[i] == 1));
        let cell = 70_000;
        let r = range(cell);
        assert!(r.len() >= 1999);
        let (ix, iy) = g.cell_of_index(cell);
        let (x0, y0) = (3.0 + ix as f64 * 0.25, -7.0 + iy as f64 * 0.25);
        let spread = |v: &[f32], lo: f64, hi: f64| {
            let v: Vec<f64> = v[r.clone()].iter().map(|&a| f64::from(a)).collect();
            let min = v.iter().copied().fold(f64::INFINITY, f64::min);
            let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let span = hi - lo;
            assert!(
                min >= lo - 1e-5 && max <= hi + 1e-5,
                "[{min}, {max}] in [{lo}, {hi}]"
            );
            assert!(
                min < lo + 0.05 * span && max > hi - 0.05 * span,
                "[{min}, {max}]"
            );
            assert!((mean - (lo + hi) / 2.0).abs() < 0.05 * span, "mean {mean}");
        };
        spread(&q.x, x0, x0 + 0.25);
        spread(&q.y, y0, y0 + 0.25);
        spread(&q.vx, -v_max, v_max);
        spread(&q.vy, -v_max, v_max);
    }

    /// The walk over a cell's old particles stops at its last particle even when a
    /// target lies past their stored weights (rounding can put the last targets there):
    /// here the update says the cell holds mass 1 while its particles' stored weights sum
    /// to 0.5, so half the targets lie past them. Every copy is of the cell's own particles
    /// (old[1..3]), the later half of the last one — never of old[3], the next cell's.
    fn cell_corner_and_edge(g: &GridGeometry, index: usize) -> (f64, f64, f64) {
        let (x0, y0) = cell_corner(g, index);
        (x0, y0, g.resolution)
    }

    #[test]
    fn the_walk_stays_within_the_cell_past_its_stored_weights() {
        let old = Particles {
            x: vec![9.0, 1.0, 2.0, 7.0],
            y: vec![9.0, 1.0, 2.0, 7.0],
            vx: vec![0.0; 4],
            vy: vec![0.0; 4],
            w: vec![0.1, 0.25, 0.25, 0.3],
            unknown: vec![0; 4],
        };
        let c = CellDraw {
            d: DynamicCell {
                cell: 0,
                existing: 1.0,
                factor: 1.0,
                newborn: 0.0,
            },
            count: 8,
            weight: 0.125,
        };
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 1.0,
            width: 4,
            height: 4,
        };
        let mut next = Particles::default();
        crate::particles::storage::resize(&mut next, 8);
        let mut pieces = Slots::split(&mut next, &[0, 8]);
        let out = pieces.pop().unwrap();
        draw_cell(
            &c,
            &old,
            1..3,
            cell_corner_and_edge(&g, 0),
            1.0,
            &mut SmallRng::seed_from_u64(3),
            out,
        );
        assert_eq!(next.x[..2], [1.0, 1.0], "{:?}", next.x);
        assert!(next.x[2..].iter().all(|&x| x == 2.0), "{:?}", next.x);
        assert!(next.unknown.iter().all(|&u| u == 0));
    }
}
