//! Placing the first particles and the prediction: constant velocity with additive
//! Gaussian noise on position and velocity, persistence weighting, and every particle's new
//! cell.

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use super::state::Dogm;
use crate::cell_mass::CellMass;
use crate::particles::sort::{span_of, BLOCK};
use crate::rng::{stream, Ziggurat};

const STREAM_INIT: u64 = 0x444F_494E;
const STREAM_MOTION: u64 = 0x444F_4D4F;
/// Particles whose noise is drawn in one [`Ziggurat::fill`].
const RUN: usize = crate::rng::FILL_RUN / 2;

/// Places the ν particles over the measured cells in proportion to their occupied mass:
/// with cumulative sums S_c, cell c gets the slots ⌊ν S_{c−1}/S⌋ .. ⌊ν S_c/S⌋, each
/// particle uniform in the cell with a velocity uniform in ±`initial_velocity_max` per
/// axis and weight 1/ν. Nothing is placed when the measurement has no occupied mass.
pub(super) fn initialise(d: &mut Dogm, measurement: &[CellMass]) {
    let total: f64 = measurement.iter().map(|m| m.mass.occupied).sum();
    let n = d.params.particles;
    if total <= 0.0 || n == 0 {
        return;
    }
    let g = d.geometry;
    let v0 = d.params.initial_velocity_max_mps;
    let w = (1.0 / n as f64) as f32;
    let p = &mut d.particles;
    let (mut cum, mut placed) = (0.0f64, 0usize);
    for m in measurement {
        cum += m.mass.occupied;
        let upto = ((n as f64 * cum / total) as usize).min(n);
        if upto == placed || m.index as usize >= g.len() {
            placed = placed.max(upto);
            continue;
        }
        let mut rng = SmallRng::seed_from_u64(stream(
            d.params.seed,
            &[STREAM_INIT, d.cycle, m.index.into()],
        ));
        let (x0, y0) = corner(&g, m.index as usize);
        for _ in placed..upto {
            let x = x0 + rng.random::<f64>() * g.resolution;
            let y = y0 + rng.random::<f64>() * g.resolution;
            let vx = rng.random_range(-v0..=v0);
            let vy = rng.random_range(-v0..=v0);
            p.push(x as f32, y as f32, vx as f32, vy as f32, w);
        }
        placed = upto;
    }
    // One weight for all: the set keeps only motion.
    d.weight = w;
    let n = p.len();
    crate::particles::storage::resize_motion(p, n);
}

/// The lower corner (x, y) of cell `index`, metres.
pub(super) fn corner(g: &crate::grid::GridGeometry, index: usize) -> (f64, f64) {
    let (ix, iy) = g.cell_of_index(index);
    (
        g.origin_x + ix as f64 * g.resolution,
        g.origin_y + iy as f64 * g.resolution,
    )
}

/// x ← x + v·dt + n_x, v ← v + n_v per axis (n ~ N(0, σ²), σ per cycle); each particle's
/// new slot (`u32::MAX` outside the grid) into the scratch keys. One random stream per
/// block of particles. The persistence w ← p_S·w is the same for every particle, so it is
/// applied to their shared weight in the update ([`super::update`]).
pub(super) fn predict(d: &mut Dogm, dt: f64) {
    let (sx, sv) = (
        d.params.position_noise_m as f32,
        d.params.velocity_noise_mps as f32,
    );
    let (seed, cycle, window) = (d.params.seed, d.cycle, d.window);
    let normal = Ziggurat::get();
    let dt = dt as f32;
    let p = &mut d.particles;
    let cells = &mut d.scratch.cells;
    cells.resize(p.len());
    cells
        .cells
        .par_chunks_mut(BLOCK)
        .zip(cells.spans.par_iter_mut())
        .zip(p.x.par_chunks_mut(BLOCK).zip(p.y.par_chunks_mut(BLOCK)))
        .zip(p.vx.par_chunks_mut(BLOCK).zip(p.vy.par_chunks_mut(BLOCK)))
        .enumerate()
        .for_each(|(b, (((out, span), (x, y)), (vx, vy)))| {
            let mut rng = SmallRng::seed_from_u64(stream(seed, &[STREAM_MOTION, cycle, b as u64]));
            let mut noise = [0f32; 4 * RUN];
            let runs = x.chunks_mut(RUN).zip(y.chunks_mut(RUN));
            for ((x, y), (vx, vy)) in runs.zip(vx.chunks_mut(RUN).zip(vy.chunks_mut(RUN))) {
                let noise = &mut noise[..4 * x.len()];
                normal.fill(&mut rng, noise);
                let particles = x.iter_mut().zip(y.iter_mut()).zip(vx.iter_mut().zip(vy));
                for (((x, y), (vx, vy)), n) in particles.zip(noise.chunks_exact(4)) {
                    *x += *vx * dt + sx * n[0];
                    *y += *vy * dt + sx * n[1];
                    *vx += sv * n[2];
                    *vy += sv * n[3];
                }
            }
            window.slots_of(x, y, out);
            *span = span_of(out);
        });
}
