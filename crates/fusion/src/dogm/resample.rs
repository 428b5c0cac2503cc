//! Births and resampling: the ν_B birth particles spread over the cells by new-born mass,
//! then the joint set of persistent and new-born particles resampled to ν equally weighted
//! particles — cells by mass, particles within a cell by weight, both systematically (one
//! uniform offset per cycle, and one per cell).

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::predict::corner;
use super::state::{Dogm, DogmStats, OccupiedCell};
use crate::particles::storage::{
    first_slots, rebuild_cell_start, resize, resize_motion, work_items, Slots,
};
use crate::particles::Particles;
use crate::rng::{stream, Ziggurat};

const STREAM_RESAMPLE: u64 = 0x444F_5253;

/// Systematic allocation of `budget` slots over `masses` (total `total` > 0) with offset
/// `u0` ∈ [0, 1): item i gets ⌊(S_i·budget/total) + u0⌋ − ⌊(S_{i−1}·budget/total) + u0⌋
/// (S the cumulative sums), so the counts add up to `budget` and each is within one of its
/// share.
pub(super) fn systematic_counts(
    masses: impl Iterator<Item = f64>,
    total: f64,
    budget: usize,
    u0: f64,
) -> Vec<usize> {
    let scale = budget as f64 / total;
    let (mut cum, mut prev) = (0.0f64, 0usize);
    masses
        .map(|m| {
            cum += m;
            // The argument is ≥ 0, so truncation is the floor.
            let upto = ((cum * scale + u0) as usize).min(budget);
            let count = upto.saturating_sub(prev);
            prev = prev.max(upto);
            count
        })
        .collect()
}

/// A cell to resample: its update, its birth particles and its share of the ν slots.
struct Draw<'a> {
    cell: &'a OccupiedCell,
    births: usize,
    /// The mass resampled: ρ_p, plus ρ_b where births were placed.
    mass: f64,
    count: usize,
}

/// Births and resampling (module documentation); the new particles replace the old, in
/// cell order, all of weight W/ν (W the joint set's weight: the tracker's shared particle
/// weight), and `cell_start` is rebuilt.
pub(super) fn resample(d: &mut Dogm) -> DogmStats {
    let (seed, cycle) = (d.params.seed, d.cycle);
    let mut rng = ChaCha8Rng::seed_from_u64(stream(seed, &[STREAM_RESAMPLE, cycle]));
    let (u_birth, u_draw): (f64, f64) = (rng.random(), rng.random());
    let cells = &d.cells;
    let newborn: f64 = cells.iter().map(|c| c.newborn).sum();
    let births = if newborn > 0.0 && d.params.newborn_particles > 0 {
        systematic_counts(
            cells.iter().map(|c| c.newborn),
            newborn,
            d.params.newborn_particles,
            u_birth,
        )
    } else {
        vec![0; cells.len()]
    };
    let mut draws: Vec<Draw<'_>> = cells
        .iter()
        .zip(&births)
        .map(|(cell, &b)| Draw {
            cell,
            births: b,
            mass: if cell.has_velocity {
                cell.persistent
            } else {
                0.0
            } + if b > 0 { cell.newborn } else { 0.0 },
            count: 0,
        })
        .collect();
    let lost: f64 = draws
        .iter()
        .filter(|d| d.births == 0)
        .map(|d| d.cell.newborn)
        .sum();
    let total: f64 = draws.iter().map(|d| d.mass).sum();
    let budget = d.params.particles;
    if total > 0.0 {
        let counts = systematic_counts(draws.iter().map(|d| d.mass), total, budget, u_draw);
        for (d, c) in draws.iter_mut().zip(counts) {
            d.count = c;
        }
    }
    draws.retain(|d| d.count > 0);
    let placed: usize = draws.iter().map(|d| d.count).sum();
    let weight = if placed > 0 {
        (total / placed as f64) as f32
    } else {
        0.0
    };
    let firsts = first_slots(draws.iter().map(|d| d.count));
    let mut next = std::mem::take(&mut d.scratch.spare);
    resize_motion(&mut next, placed);
    let (cuts, slot_cuts) = work_items(&firsts, placed);
    let pieces = Slots::split(&mut next, &slot_cuts);
    let old = &d.particles;
    let start = &d.cell_start;
    let (g, window, params) = (d.geometry, d.window, d.params);
    let normal = Ziggurat::get();
    pieces
        .into_par_iter()
        .zip(cuts.par_windows(2))
        .for_each(|(mut slots, range)| {
            let mut born = Particles::default();
            for dr in &draws[range[0]..range[1]] {
                let c = dr.cell.index as usize;
                let mut rng =
                    SmallRng::seed_from_u64(stream(seed, &[STREAM_RESAMPLE, cycle, c as u64]));
                // The cell's birth particles, each of weight ρ_b / ν_b(c).
                born_in(
                    &mut born,
                    dr,
                    (&g, &window),
                    params.newborn_velocity_std_mps,
                    normal,
                    &mut rng,
                );
                let persistent = if dr.cell.has_velocity {
                    start[c] as usize..start[c + 1] as usize
                } else {
                    0..0
                };
                let out = slots.take(dr.count);
                draw_cell(dr, old, persistent, &born, &mut rng, out);
            }
        });
    // The new particles are in cell order: rebuild the cell ranges.
    rebuild_cell_start(&mut d.cell_start, &firsts, placed, |k| {
        draws[k].cell.index as usize
    });
    d.scratch.spare = std::mem::replace(&mut d.particles, next);
    d.weight = weight;
    DogmStats {
        newborn_mass_lost: lost,
        resampled_mass: total,
        ..DogmStats::default()
    }
}

/// The birth particles of one cell into `born`: uniform in the cell, velocity N(0, σ²)
/// per axis, each of weight ρ_b / ν_b.
fn born_in(
    born: &mut Particles,
    dr: &Draw<'_>,
    (g, window): (&crate::grid::GridGeometry, &crate::window::Window),
    sigma: f64,
    normal: &Ziggurat,
    rng: &mut SmallRng,
) {
    resize(born, 0);
    if dr.births == 0 {
        return;
    }
    let (x0, y0) = corner(g, window.local(dr.cell.index as usize));
    let w = (dr.cell.newborn / dr.births as f64) as f32;
    let sigma = sigma as f32;
    for _ in 0..dr.births {
        let x = x0 + rng.random::<f64>() * g.resolution;
        let y = y0 + rng.random::<f64>() * g.resolution;
        let (a, b) = normal.sample_pair(rng);
        born.push(x as f32, y as f32, sigma * a, sigma * b, w);
    }
}

/// Draws a cell's `count` new particles into `out` (positions and velocities) from the
/// joint list of its persistent particles `old[persistent]`, which share ρ_p equally,
/// followed by its births, all of one weight, systematically by weight: the k-th draw sits
/// at (k + u)/count of the cell's mass, and both parts are indexed directly.
fn draw_cell(
    dr: &Draw<'_>,
    old: &Particles,
    persistent: std::ops::Range<usize>,
    born: &Particles,
    rng: &mut SmallRng,
    out: Slots<'_>,
) {
    let u: f64 = rng.random();
    let spacing = dr.mass / dr.count as f64;
    let (a, b) = (persistent.start, persistent.end);
    let kept = if b > a { dr.cell.persistent } else { 0.0 };
    // Particles per unit of mass in each part, so a draw's index is one product (a
    // division per draw was a third of the resampling).
    let per_kept = (b - a) as f64 / kept;
    let per_born = born.w.first().map_or(0.0, |&w| 1.0 / f64::from(w));
    let Slots { x, y, vx, vy, .. } = out;
    for k in 0..x.len() {
        let target = (k as f64 + u) * spacing;
        // The arguments are ≥ 0, so truncation is the floor.
        let (src, i) = if b > a && (target < kept || born.is_empty()) {
            (old, a + ((target * per_kept) as usize).min(b - a - 1))
        } else {
            let i = ((target - kept).max(0.0) * per_born) as usize;
            (born, i.min(born.len() - 1))
        };
        x[k] = src.x[i];
        y[k] = src.y[i];
        vx[k] = src.vx[i];
        vy[k] = src.vy[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cell with two persistent particles sharing 0.4 and two births of 0.1 each (mass
    /// 0.6), drawn six times: every draw sits in its own tenth of the mass, so whatever the
    /// offset each persistent particle is drawn twice and each birth once, in that order.
    #[test]
    fn a_cell_is_drawn_by_weight_over_its_persistent_particles_then_its_births() {
        let mut old = Particles::default();
        old.push(9.0, 9.0, 9.0, 9.0, 0.5); // another cell's particle before this one's
        old.push(1.0, 0.0, 10.0, 0.0, 0.1);
        old.push(2.0, 0.0, 20.0, 0.0, 0.3);
        old.push(9.0, 9.0, 9.0, 9.0, 0.5); // and after
        let mut born = Particles::default();
        born.push(3.0, 0.0, 30.0, 0.0, 0.1);
        born.push(4.0, 0.0, 40.0, 0.0, 0.1);
        let cell = OccupiedCell {
            index: 0,
            predicted: 0.4,
            persistent: 0.4,
            newborn: 0.2,
            mean: [0.0; 2],
            covariance: [[0.0; 2]; 2],
            has_velocity: true,
        };
        for seed in 0..20 {
            let dr = Draw {
                cell: &cell,
                births: 2,
                mass: 0.6,
                count: 6,
            };
            let mut next = Particles::default();
            resize_motion(&mut next, 6);
            let out = Slots::split(&mut next, &[0, 6]).pop().unwrap();
            let mut rng = SmallRng::seed_from_u64(seed);
            draw_cell(&dr, &old, 1..3, &born, &mut rng, out);
            assert_eq!(next.vx, vec![10.0, 10.0, 20.0, 20.0, 30.0, 40.0], "{seed}");
            assert_eq!(next.x, vec![1.0, 1.0, 2.0, 2.0, 3.0, 4.0]);
            assert!(next.w.is_empty() && next.unknown.is_empty());
        }
        // Births only (no persistent particle): drawn by index, each once.
        let dr = Draw {
            cell: &cell,
            births: 2,
            mass: 0.2,
            count: 2,
        };
        let mut next = Particles::default();
        resize_motion(&mut next, 2);
        let out = Slots::split(&mut next, &[0, 2]).pop().unwrap();
        draw_cell(&dr, &old, 0..0, &born, &mut SmallRng::seed_from_u64(3), out);
        assert_eq!(next.vx, vec![30.0, 40.0]);
    }
}
