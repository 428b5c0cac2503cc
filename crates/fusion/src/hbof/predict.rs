//! Prediction: the motion model (Eq. 3.8) and the reallocation of particles to cells.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use super::{HbofParams, Particles};
use crate::grid::GridGeometry;
use crate::rng::stream;

/// Particles per random stream of the motion model.
const BLOCK: usize = 4096;
const STREAM_MOTION: u64 = 0x4D4F_5449;

/// v ← v + a·dt with a ~ N(0, σ_a²) per axis, then x ← x + v·dt (Eq. 3.8).
pub fn apply_motion_model(p: &mut Particles, dt: f64, params: &HbofParams, cycle: u64) {
    let sigma = (params.accel_std * dt) as f32;
    let dt = dt as f32;
    let seed = params.seed;
    p.x.par_chunks_mut(BLOCK)
        .zip(p.y.par_chunks_mut(BLOCK))
        .zip(p.vx.par_chunks_mut(BLOCK))
        .zip(p.vy.par_chunks_mut(BLOCK))
        .enumerate()
        .for_each(|(b, (((x, y), vx), vy))| {
            let mut rng =
                ChaCha8Rng::seed_from_u64(stream(seed, &[STREAM_MOTION, cycle, b as u64]));
            for i in 0..x.len() {
                if sigma > 0.0 {
                    vx[i] += sigma * rng.sample::<f32, _>(StandardNormal);
                    vy[i] += sigma * rng.sample::<f32, _>(StandardNormal);
                }
                x[i] += vx[i] * dt;
                y[i] += vy[i] * dt;
            }
        });
}

/// Cell index of every particle (`u32::MAX` outside the grid).
pub fn cell_indices(p: &Particles, g: &GridGeometry) -> Vec<u32> {
    p.x.par_iter()
        .zip(p.y.par_iter())
        .map(|(&x, &y)| {
            g.index_of(f64::from(x), f64::from(y))
                .map_or(u32::MAX, |i| i as u32)
        })
        .collect()
}

/// Stable counting sort of the particles by cell; particles outside the grid are dropped.
/// `cell_start` (length cells + 1) receives each cell's start offset.
pub fn counting_sort(p: &mut Particles, cells: &[u32], cell_start: &mut [u32]) {
    cell_start.iter_mut().for_each(|c| *c = 0);
    for &c in cells {
        if c != u32::MAX {
            cell_start[c as usize + 1] += 1;
        }
    }
    for k in 1..cell_start.len() {
        cell_start[k] += cell_start[k - 1];
    }
    let total = *cell_start.last().unwrap_or(&0) as usize;
    let mut next: Vec<u32> = cell_start[..cell_start.len() - 1].to_vec();
    let mut order = vec![0u32; total];
    for (i, &c) in cells.iter().enumerate() {
        if c != u32::MAX {
            let slot = &mut next[c as usize];
            order[*slot as usize] = i as u32;
            *slot += 1;
        }
    }
    let gather = |v: &Vec<f32>| -> Vec<f32> { order.par_iter().map(|&i| v[i as usize]).collect() };
    let sorted = Particles {
        x: gather(&p.x),
        y: gather(&p.y),
        vx: gather(&p.vx),
        vy: gather(&p.vy),
        w: gather(&p.w),
    };
    *p = sorted;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_and_reallocation_of_hand_placed_particles() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 1.0,
            width: 4,
            height: 2,
        };
        let mut p = Particles::default();
        p.push(0.5, 0.5, 1.0, 0.0, 0.1); // → (1.5, 0.5): cell 1
        p.push(3.5, 1.5, 2.0, 0.0, 0.2); // → (5.5, 1.5): leaves the grid
        p.push(2.5, 0.5, -1.0, 1.0, 0.3); // → (1.5, 1.5): cell 5
        p.push(1.2, 0.2, 0.0, 0.0, 0.4); // stays in cell 1
        let params = HbofParams {
            accel_std: 0.0,
            ..Default::default()
        };
        apply_motion_model(&mut p, 1.0, &params, 1);
        assert_eq!((p.x[0], p.y[0]), (1.5, 0.5));
        assert_eq!((p.x[2], p.y[2]), (1.5, 1.5));
        let cells = cell_indices(&p, &g);
        assert_eq!(cells, vec![1, u32::MAX, 5, 1]);
        let mut start = vec![0u32; g.len() + 1];
        counting_sort(&mut p, &cells, &mut start);
        assert_eq!(p.len(), 3);
        assert_eq!(start, vec![0, 0, 2, 2, 2, 2, 3, 3, 3]);
        // Stable: cell 1 keeps the order of arrival.
        assert_eq!(p.w, vec![0.1, 0.4, 0.3]);
    }

    #[test]
    fn acceleration_noise_has_the_configured_spread() {
        let mut p = Particles::default();
        for _ in 0..20_000 {
            p.push(0.0, 0.0, 0.0, 0.0, 1.0);
        }
        let params = HbofParams {
            accel_std: 2.0,
            ..Default::default()
        };
        apply_motion_model(&mut p, 0.1, &params, 3);
        let var = p.vx.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / p.len() as f64;
        assert!((var.sqrt() - 0.2).abs() < 0.005, "{}", var.sqrt());
    }
}
