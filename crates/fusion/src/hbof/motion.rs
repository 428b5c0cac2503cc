//! Prediction, part one: the motion model (Eq. 3.8) — Gaussian acceleration noise, then
//! constant-velocity motion — and each particle's new cell.

use rand::rngs::SmallRng;
use rand::SeedableRng;
use rayon::prelude::*;

use super::params::HbofParams;
use crate::particles::sort::{span_of, ParticleCells, BLOCK};
use crate::particles::Particles;
use crate::rng::{stream, Ziggurat, FILL_RUN};
use crate::window::Window;

pub(super) const STREAM_MOTION: u64 = 0x4D4F_5449;

/// v ← v + a·dt with a ~ N(0, σ_a²) per axis, then x ← x + v·dt (Eq. 3.8); writes each
/// particle's new slot in `window` (`u32::MAX` outside the grid) into `cells`.
pub fn apply_motion_model(
    p: &mut Particles,
    dt: f64,
    params: &HbofParams,
    cycle: u64,
    window: &Window,
    cells: &mut ParticleCells,
) {
    let sigma = (params.accel_std_mps2 * dt) as f32;
    let seed = params.seed;
    let normal = Ziggurat::get();
    let dt = dt as f32;
    cells.resize(p.len());
    // One pass per block of particles (noise, move, index), so each block's arrays are
    // read from memory once; one random stream per block.
    cells
        .cells
        .par_chunks_mut(BLOCK)
        .zip(cells.spans.par_iter_mut())
        .zip(p.x.par_chunks_mut(BLOCK))
        .zip(p.y.par_chunks_mut(BLOCK))
        .zip(p.vx.par_chunks_mut(BLOCK).zip(p.vy.par_chunks_mut(BLOCK)))
        .enumerate()
        .for_each(|(b, ((((out, span), x), y), (vx, vy)))| {
            if sigma > 0.0 {
                let mut rng =
                    SmallRng::seed_from_u64(stream(seed, &[STREAM_MOTION, cycle, b as u64]));
                let mut noise = [0f32; FILL_RUN];
                for (vx, vy) in vx.chunks_mut(FILL_RUN / 2).zip(vy.chunks_mut(FILL_RUN / 2)) {
                    let noise = &mut noise[..2 * vx.len()];
                    normal.fill(&mut rng, noise);
                    for ((u, v), n) in vx.iter_mut().zip(vy.iter_mut()).zip(noise.chunks_exact(2)) {
                        *u += sigma * n[0];
                        *v += sigma * n[1];
                    }
                }
            }
            x.iter_mut().zip(vx.iter()).for_each(|(x, v)| *x += v * dt);
            y.iter_mut().zip(vy.iter()).for_each(|(y, v)| *y += v * dt);
            window.slots_of(x, y, out);
            *span = span_of(out);
        });
}

/// Slot of every particle in `window` (`u32::MAX` outside the grid) into `cells`.
pub fn cell_indices(p: &Particles, window: &Window, cells: &mut ParticleCells) {
    cells.fill(p.len(), |i0, out| {
        let r = i0..i0 + out.len();
        window.slots_of(&p.x[r.clone()], &p.y[r], out);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridGeometry;
    use crate::particles::sort::{counting_sort, Scratch};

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
            accel_std_mps2: 0.0,
            ..Default::default()
        };
        let mut scratch = Scratch::default();
        apply_motion_model(&mut p, 1.0, &params, 1, &Window::new(g), &mut scratch.cells);
        assert_eq!((p.x[0], p.y[0]), (1.5, 0.5));
        assert_eq!((p.x[2], p.y[2]), (1.5, 1.5));
        assert_eq!(scratch.cells.cells, vec![1, u32::MAX, 5, 1]);
        let mut again = ParticleCells::default();
        cell_indices(&p, &Window::new(g), &mut again);
        assert_eq!(again.cells, scratch.cells.cells);
        assert_eq!(again.spans, vec![(1, 6)]);
        let mut start = vec![0u32; g.len() + 1];
        counting_sort(&mut p, &mut start, &mut scratch);
        assert_eq!(p.len(), 3);
        assert_eq!(start, vec![0, 0, 2, 2, 2, 2, 3, 3, 3]);
        // Stable: cell 1 keeps the order of arrival.
        assert_eq!(p.w, vec![0.1, 0.4, 0.3]);
    }

    /// Each axis takes its own N(0, (σ_a·dt)²) velocity noise, the two uncorrelated, and
    /// the position moves by the new velocity times dt.
    #[test]
    fn acceleration_noise_has_the_configured_spread() {
        let mut p = Particles::default();
        let n = 200_000;
        for _ in 0..n {
            p.push(0.0, 0.0, 2.0, -1.0, 1.0);
        }
        let params = HbofParams {
            accel_std_mps2: 2.0,
            ..Default::default()
        };
        let g = GridGeometry {
            origin_x: -1.0,
            origin_y: -1.0,
            resolution: 1.0,
            width: 2,
            height: 2,
        };
        apply_motion_model(
            &mut p,
            0.1,
            &params,
            3,
            &Window::new(g),
            &mut ParticleCells::default(),
        );
        let nf = n as f64;
        let mut centred = Vec::new();
        for (v, mean) in [(&p.vx, 2.0), (&p.vy, -1.0)] {
            let m = v.iter().map(|&v| f64::from(v)).sum::<f64>() / nf;
            let var = v.iter().map(|&v| (f64::from(v) - m).powi(2)).sum::<f64>() / nf;
            assert!(
                (m - mean).abs() < 5.0 * 0.2 / nf.sqrt(),
                "mean {m} vs {mean}"
            );
            assert!((var.sqrt() - 0.2).abs() < 0.002, "{}", var.sqrt());
            centred.push(v.iter().map(move |&v| f64::from(v) - m).collect::<Vec<_>>());
        }
        let r = centred[0]
            .iter()
            .zip(&centred[1])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / nf
            / 0.04;
        assert!(r.abs() < 5.0 / nf.sqrt(), "correlation {r}");
        for i in 0..n {
            assert_eq!((p.x[i], p.y[i]), (p.vx[i] * 0.1, p.vy[i] * 0.1));
        }
    }
}
