//! Prediction: the motion model (Eq. 3.8) and the reallocation of particles to cells.

use rand::rngs::SmallRng;
use rand::SeedableRng;
use rayon::prelude::*;

use super::{HbofParams, Particles};
use crate::grid::GridGeometry;
use crate::rng::{stream, Ziggurat};

/// Particles per random stream of the motion model.
const BLOCK: usize = 4096;
const STREAM_MOTION: u64 = 0x4D4F_5449;

/// Buffers reused from cycle to cycle (fresh multi-megabyte allocations cost more in page
/// faults than the work done in them).
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// The other half of the particle double buffer.
    pub spare: Particles,
    /// Cell of every particle.
    pub cells: Vec<u32>,
    /// Sort permutation.
    pub order: Vec<u32>,
    /// Next free slot per cell.
    pub next: Vec<u32>,
    /// Particle weights in sorted order during a cycle.
    pub sorted_w: Vec<f32>,
}

/// Cell index of (x, y), `u32::MAX` outside the grid (no libm call: truncation after the
/// sign test is the floor).
#[inline]
fn cell_index(g: &GridGeometry, inv_res: f64, x: f32, y: f32) -> u32 {
    let fx = (f64::from(x) - g.origin_x) * inv_res;
    let fy = (f64::from(y) - g.origin_y) * inv_res;
    if fx >= 0.0 && fy >= 0.0 && fx < g.width as f64 && fy < g.height as f64 {
        (fy as usize * g.width + fx as usize) as u32
    } else {
        u32::MAX
    }
}

/// v ← v + a·dt with a ~ N(0, σ_a²) per axis, then x ← x + v·dt (Eq. 3.8); writes each
/// particle's new cell (`u32::MAX` outside the grid) into `cells`.
pub fn apply_motion_model(
    p: &mut Particles,
    dt: f64,
    params: &HbofParams,
    cycle: u64,
    g: &GridGeometry,
    cells: &mut Vec<u32>,
) {
    let sigma = (params.accel_std * dt) as f32;
    let seed = params.seed;
    if sigma > 0.0 {
        let normal = Ziggurat::get();
        p.vx.par_chunks_mut(BLOCK)
            .zip(p.vy.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, (vx, vy))| {
                let mut rng =
                    SmallRng::seed_from_u64(stream(seed, &[STREAM_MOTION, cycle, b as u64]));
                for (u, v) in vx.iter_mut().zip(vy.iter_mut()) {
                    *u += sigma * normal.sample(&mut rng);
                    *v += sigma * normal.sample(&mut rng);
                }
            });
    }
    let dt = dt as f32;
    let step = |x: &mut [f32], v: &[f32]| {
        x.par_chunks_mut(BLOCK)
            .zip(v.par_chunks(BLOCK))
            .for_each(|(x, v)| x.iter_mut().zip(v).for_each(|(x, v)| *x += v * dt));
    };
    step(&mut p.x, &p.vx);
    step(&mut p.y, &p.vy);
    cell_indices(p, g, cells);
}

/// Cell index of every particle (`u32::MAX` outside the grid) into `cells`.
pub fn cell_indices(p: &Particles, g: &GridGeometry, cells: &mut Vec<u32>) {
    let inv_res = 1.0 / g.resolution;
    cells.clear();
    p.x.par_iter()
        .zip(p.y.par_iter())
        .map(|(&x, &y)| cell_index(g, inv_res, x, y))
        .collect_into_vec(cells);
}

/// Resizes every vector of `p` to `n` (contents unspecified), keeping capacity.
pub fn resize(p: &mut Particles, n: usize) {
    for v in [&mut p.x, &mut p.y, &mut p.vx, &mut p.vy, &mut p.w] {
        v.resize(n, 0.0);
        v.truncate(n);
    }
    p.unknown.resize(n, 0);
    p.unknown.truncate(n);
}

/// The stable sort permutation of the particles by cell (`scratch.cells`) into
/// `scratch.order` (sorted slot → particle index), particles outside the grid left out;
/// `cell_start` (length cells + 1) receives each cell's first slot. The counting passes
/// are serial: particles arrive grouped by their previous cell and move a few cells at
/// most, so the counters they touch stay in cache (a two-level parallel variant measured
/// slower on 2 cores).
pub fn sort_order(cell_start: &mut [u32], scratch: &mut Scratch) {
    let cells = &scratch.cells;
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
    scratch.next.clear();
    scratch
        .next
        .extend_from_slice(&cell_start[..cell_start.len() - 1]);
    scratch.order.resize(total, 0);
    scratch.order.truncate(total);
    for (i, &c) in cells.iter().enumerate() {
        if c != u32::MAX {
            let slot = &mut scratch.next[c as usize];
            scratch.order[*slot as usize] = i as u32;
            *slot += 1;
        }
    }
}

/// The particle weights in sorted order (`scratch.order`) into `scratch.sorted_w`. The
/// tracker's cycle reads everything else through the permutation, which saves moving
/// the other five arrays.
pub fn gather_weights(p: &Particles, scratch: &mut Scratch) {
    let order = &scratch.order;
    scratch.sorted_w.resize(order.len(), 0.0);
    scratch.sorted_w.truncate(order.len());
    scratch
        .sorted_w
        .par_iter_mut()
        .zip(order.par_iter())
        .for_each(|(d, &i)| *d = p.w[i as usize]);
}

/// After a full [`counting_sort`]: the identity permutation and the weights as they are.
pub fn identity_order(p: &Particles, scratch: &mut Scratch) {
    scratch.order.clear();
    scratch.order.extend(0..p.len() as u32);
    scratch.sorted_w.clear();
    scratch.sorted_w.extend_from_slice(&p.w);
}

/// Stable counting sort of the particles by cell (`scratch.cells`), moving every array;
/// particles outside the grid are dropped. `cell_start` (length cells + 1) receives each
/// cell's start offset.
pub fn counting_sort(p: &mut Particles, cell_start: &mut [u32], scratch: &mut Scratch) {
    sort_order(cell_start, scratch);
    let order = &scratch.order;
    let total = order.len();
    let spare = &mut scratch.spare;
    resize(spare, total);
    let gather = |dst: &mut Vec<f32>, src: &Vec<f32>| {
        dst.par_iter_mut()
            .zip(order.par_iter())
            .for_each(|(d, &i)| *d = src[i as usize]);
    };
    gather(&mut spare.x, &p.x);
    gather(&mut spare.y, &p.y);
    gather(&mut spare.vx, &p.vx);
    gather(&mut spare.vy, &p.vy);
    gather(&mut spare.w, &p.w);
    spare
        .unknown
        .par_iter_mut()
        .zip(order.par_iter())
        .for_each(|(d, &i)| *d = p.unknown[i as usize]);
    std::mem::swap(p, spare);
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
        let mut scratch = Scratch::default();
        apply_motion_model(&mut p, 1.0, &params, 1, &g, &mut scratch.cells);
        assert_eq!((p.x[0], p.y[0]), (1.5, 0.5));
        assert_eq!((p.x[2], p.y[2]), (1.5, 1.5));
        assert_eq!(scratch.cells, vec![1, u32::MAX, 5, 1]);
        let mut again = Vec::new();
        cell_indices(&p, &g, &mut again);
        assert_eq!(again, scratch.cells);
        let mut start = vec![0u32; g.len() + 1];
        counting_sort(&mut p, &mut start, &mut scratch);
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
        let g = GridGeometry {
            origin_x: -1.0,
            origin_y: -1.0,
            resolution: 1.0,
            width: 2,
            height: 2,
        };
        apply_motion_model(&mut p, 0.1, &params, 3, &g, &mut Vec::new());
        let var = p.vx.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / p.len() as f64;
        assert!((var.sqrt() - 0.2).abs() < 0.005, "{}", var.sqrt());
    }
}
