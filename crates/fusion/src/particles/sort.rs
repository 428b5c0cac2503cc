//! Prediction, part two: the reallocation of particles to cells — a stable, parallel
//! counting sort by cell that moves every particle array into cell order.

use rayon::prelude::*;

use super::storage::{resize, split_at_all, Slots};
use super::store::Particles;

/// Particles per random stream of the motion model.
pub(crate) const BLOCK: usize = 4096;
/// Buffers reused from cycle to cycle (fresh multi-megabyte allocations cost more in page
/// faults than the work done in them).
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// The other half of the particle double buffer.
    pub spare: Particles,
    /// Cell of every particle.
    pub cells: ParticleCells,
}

/// The cell of every particle (`u32::MAX` outside the grid) and, per block of `BLOCK` (4096)
/// particles, the range of cells they are in — particles arrive grouped by their previous
/// cell and move a few cells, so a block's range is narrow and the counting sort skips
/// the blocks that cannot hold a thread's cells.
#[derive(Debug, Clone, Default)]
pub struct ParticleCells {
    /// Cell per particle.
    pub cells: Vec<u32>,
    /// Per block: (smallest cell, largest cell + 1); (u32::MAX, 0) for a block entirely
    /// outside the grid.
    pub spans: Vec<(u32, u32)>,
}

impl ParticleCells {
    /// From given cells.
    #[cfg(test)]
    pub fn from_cells(cells: Vec<u32>) -> ParticleCells {
        let spans = cells.chunks(BLOCK).map(span_of).collect();
        ParticleCells { cells, spans }
    }

    /// Resizes to `n` particles and sets every block's keys with `f(first index, keys)`,
    /// in parallel, and its span.
    pub fn fill(&mut self, n: usize, f: impl Fn(usize, &mut [u32]) + Sync) {
        self.resize(n);
        self.cells
            .par_chunks_mut(BLOCK)
            .zip(self.spans.par_iter_mut())
            .enumerate()
            .for_each(|(b, (out, s))| {
                f(b * BLOCK, out);
                *s = span_of(out);
            });
    }

    pub(crate) fn resize(&mut self, n: usize) {
        self.cells.resize(n, 0);
        self.cells.truncate(n);
        self.spans.resize(n.div_ceil(BLOCK), (0, 0));
        self.spans.truncate(n.div_ceil(BLOCK));
    }
}

/// (smallest, largest + 1) of the cells in the grid; (u32::MAX, 0) without any.
pub(crate) fn span_of(cells: &[u32]) -> (u32, u32) {
    let lo = cells.iter().copied().min().unwrap_or(u32::MAX);
    // u32::MAX wraps to 0, so it never wins the maximum.
    let hi = cells.iter().map(|c| c.wrapping_add(1)).max().unwrap_or(0);
    (lo, hi)
}

/// Splits `0..cells` into `parts` consecutive cell ranges holding about equal numbers of
/// particles according to `hint` (a previous `cell_start`; equal ranges if it is empty).
fn balanced_splits(hint: &[u32], parts: usize) -> Vec<usize> {
    let n = hint.len() - 1;
    let total = u64::from(hint[n]);
    let mut splits: Vec<usize> = (0..=parts)
        .map(|k| {
            if total == 0 {
                n * k / parts
            } else {
                let goal = (total * k as u64 / parts as u64) as u32;
                hint[..n].partition_point(|&v| v < goal)
            }
        })
        .collect();
    splits[0] = 0;
    splits[parts] = n;
    splits
}

/// How a counting sort's placement is split: part k places the keys in
/// `splits[k]..splits[k + 1]` into the slots from `firsts[k]`; `total` keys are placed.
struct SortPlan {
    splits: Vec<usize>,
    firsts: Vec<usize>,
    total: usize,
}

impl ParticleCells {
    /// The blocks of particles that may hold keys in [lo, hi), with their first index.
    fn blocks(&self, lo: u32, hi: u32) -> impl Iterator<Item = (usize, &[u32])> + '_ {
        self.cells
            .chunks(BLOCK)
            .zip(&self.spans)
            .enumerate()
            .filter(move |(_, (_, &(a, b)))| a < hi && b > lo)
            .map(|(k, (c, _))| (k * BLOCK, c))
    }
}

/// The counting and the prefix sum of the stable counting sorts below: afterwards
/// `start[c + 1]` is key c's first slot (see [`counting_sort`]).
fn count_keys(start: &mut [u32], keys: &ParticleCells) -> SortPlan {
    let n = start.len() - 1;
    let parts = rayon::current_num_threads().clamp(1, n.max(1));
    let splits = balanced_splits(start, parts);
    // Counting: part k owns start[s_k + 2 .. s_{k+1} + 2] (cut at the array's end).
    split_at_all(&mut start[..], &splits, 2)
        .into_par_iter()
        .enumerate()
        .for_each(|(k, counts)| {
            counts.iter_mut().for_each(|c| *c = 0);
            // The last key's count is not kept (only its start is needed).
            let (lo, hi) = (
                splits[k] as u32,
                splits[k + 1].min(n.saturating_sub(1)) as u32,
            );
            let off = splits[k] + 2;
            for (_, block) in keys.blocks(lo, hi) {
                for &c in block {
                    // One comparison: keys below lo wrap around to large values.
                    if c.wrapping_sub(lo) < hi.wrapping_sub(lo) {
                        counts[c as usize + 2 - off] += 1;
                    }
                }
            }
        });
    start[0] = 0;
    if n >= 1 {
        start[1] = 0;
    }
    // Prefix sum over start[2..], in parallel by part: local sums, then offsets.
    let totals: Vec<u32> = split_at_all(&mut start[..], &splits, 2)
        .into_par_iter()
        .map(|s| {
            let mut acc = 0u32;
            for v in s.iter_mut() {
                acc += *v;
                *v = acc;
            }
            acc
        })
        .collect();
    let bases: Vec<u32> = totals
        .iter()
        .scan(0u32, |b, &t| {
            let out = *b;
            *b += t;
            Some(out)
        })
        .collect();
    split_at_all(&mut start[..], &splits, 2)
        .into_par_iter()
        .zip(bases.par_iter())
        .for_each(|(s, &base)| s.iter_mut().for_each(|v| *v += base));
    // start[c + 1] is now key c's first slot; the last key's count was not kept.
    let total = keys.cells.par_iter().filter(|&&c| c != u32::MAX).count();
    let firsts = splits
        .iter()
        .map(|&s| if s == n { total } else { start[s + 1] as usize })
        .collect();
    SortPlan {
        splits,
        firsts,
        total,
    }
}

/// The stable order of `keys` (`u32::MAX` left out): `members[slot]` is the index placed
/// at `slot`, and `start` (length keys + 1) each key's first slot — the counting sort of
/// [`counting_sort`] on indices.
pub fn sort_indices(keys: &ParticleCells, start: &mut [u32], members: &mut Vec<u32>) {
    let SortPlan {
        splits,
        firsts,
        total,
    } = count_keys(start, keys);
    members.resize(total, 0);
    members.truncate(total);
    let slots = split_at_all(&mut members[..], &firsts, 0);
    split_at_all(&mut start[..], &splits, 1)
        .into_par_iter()
        .zip(slots)
        .enumerate()
        .for_each(|(k, (cursors, slots))| {
            let (lo, hi) = (splits[k] as u32, splits[k + 1] as u32);
            let (coff, soff) = (splits[k] + 1, firsts[k]);
            for (first, block) in keys.blocks(lo, hi) {
                for (i, &c) in (first..).zip(block) {
                    if c.wrapping_sub(lo) < hi.wrapping_sub(lo) {
                        let cur = &mut cursors[c as usize + 1 - coff];
                        slots[*cur as usize - soff] = i as u32;
                        *cur += 1;
                    }
                }
            }
        });
}

/// Stable counting sort of the particles by cell (`scratch.cells`), moving every array
/// (through `scratch.spare`); particles outside the grid are dropped. `cell_start`
/// (length cells + 1) receives each cell's first slot.
///
/// A counting sort, parallel by *target* range: the cells are split into one range per
/// thread (balanced by the previous cycle's particle counts, still in `cell_start`), and
/// each thread scans the cells of the particle blocks whose span meets its range but
/// counts and places only those of its own range, so no two threads touch the same counter or slot and no per-thread histograms
/// are merged. The counters double as placement cursors: counts are kept one position
/// ahead (`cell_start[c + 2]`), so after the prefix sum `cell_start[c + 1]` is the first
/// slot of cell c, and after placement it is the first slot of cell c + 1 — the final
/// array. Each particle is written once, to its slot, in all six arrays — the four of its
/// motion in a set that keeps only motion ([`super::storage::resize_motion`]) — (scattered
/// writes, sequential reads): the rest of the cycle then reads the particles in cell
/// order, sequentially. The order is the unique stable one, whatever the number of
/// threads.
pub fn counting_sort(p: &mut Particles, cell_start: &mut [u32], scratch: &mut Scratch) {
    let SortPlan {
        splits,
        firsts,
        total,
    } = count_keys(cell_start, &scratch.cells);
    let spare = &mut scratch.spare;
    let motion = super::storage::motion_only(p);
    if motion {
        super::storage::resize_motion(spare, total);
    } else {
        resize(spare, total);
    }
    // Placement: part k owns the cursors cell_start[s_k + 1 .. s_{k+1} + 1] and the slots
    // from cell s_k's first slot to cell s_{k+1}'s.
    let dest = Slots::split(spare, &firsts);
    let src = &*p;
    split_at_all(&mut cell_start[..], &splits, 1)
        .into_par_iter()
        .zip(dest)
        .enumerate()
        .for_each(|(k, (cursors, d))| {
            let (lo, hi) = (splits[k] as u32, splits[k + 1] as u32);
            let (coff, soff) = (splits[k] + 1, firsts[k]);
            // The slot of a particle in cell `c` if the cell is this part's (its cursor
            // moved on), else None.
            let mut slot = |c: u32| {
                (c.wrapping_sub(lo) < hi.wrapping_sub(lo)).then(|| {
                    let cur = &mut cursors[c as usize + 1 - coff];
                    *cur += 1;
                    *cur as usize - 1 - soff
                })
            };
            for (first, block) in scratch.cells.blocks(lo, hi) {
                let r = first..first + block.len();
                if motion {
                    let from = block
                        .iter()
                        .zip(&src.x[r.clone()])
                        .zip(&src.y[r.clone()])
                        .zip(&src.vx[r.clone()])
                        .zip(&src.vy[r]);
                    for ((((&c, &x), &y), &vx), &vy) in from {
                        if let Some(s) = slot(c) {
                            d.x[s] = x;
                            d.y[s] = y;
                            d.vx[s] = vx;
                            d.vy[s] = vy;
                        }
                    }
                    continue;
                }
                let from = block
                    .iter()
                    .zip(&src.x[r.clone()])
                    .zip(&src.y[r.clone()])
                    .zip(&src.vx[r.clone()])
                    .zip(&src.vy[r.clone()])
                    .zip(&src.w[r.clone()])
                    .zip(&src.unknown[r]);
                for ((((((&c, &x), &y), &vx), &vy), &w), &u) in from {
                    if let Some(s) = slot(c) {
                        d.x[s] = x;
                        d.y[s] = y;
                        d.vx[s] = vx;
                        d.vy[s] = vy;
                        d.w[s] = w;
                        d.unknown[s] = u;
                    }
                }
            }
        });
    std::mem::swap(p, spare);
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn the_parallel_counting_sort_is_the_stable_sort_for_any_thread_count() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::SmallRng::seed_from_u64(5);
        let n_cells = 1000;
        // Clustered cells as the tracker has them (many blocks of narrow spans), some
        // outside the grid, the last cell used.
        let cells: Vec<u32> = (0..50_000)
            .map(|i| match i % 50 {
                0 => u32::MAX,
                1 => n_cells as u32 - 1,
                _ => ((i / 60) as u32 + rng.random_range(0..4)).min(n_cells as u32 - 1),
            })
            .collect();
        let mut expected: Vec<u32> = (0..cells.len() as u32)
            .filter(|&i| cells[i as usize] != u32::MAX)
            .collect();
        expected.sort_by_key(|&i| cells[i as usize]);
        let mut expected_start = vec![0u32; n_cells + 1];
        for &i in &expected {
            expected_start[cells[i as usize] as usize + 1] += 1;
        }
        for c in 0..n_cells {
            expected_start[c + 1] += expected_start[c];
        }
        for threads in [1, 2, 3, 7] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            // A stale hint in cell_start (as left by the previous cycle) only moves the
            // split points.
            for hint in [
                vec![0u32; n_cells + 1],
                expected_start.iter().map(|v| v / 3).collect(),
            ] {
                let mut scratch = Scratch {
                    cells: ParticleCells::from_cells(cells.clone()),
                    ..Default::default()
                };
                // Each particle's weight is its index, to see where it went.
                let mut p = Particles::default();
                for i in 0..cells.len() {
                    p.push(i as f32, 0.0, 0.0, 0.0, i as f32);
                }
                let mut start = hint;
                pool.install(|| counting_sort(&mut p, &mut start, &mut scratch));
                let order: Vec<u32> = p.w.iter().map(|&w| w as u32).collect();
                assert_eq!(order, expected, "{threads} threads");
                assert_eq!(p.x, p.w);
                assert_eq!(start, expected_start, "{threads} threads");
                // The same order as indices.
                let keys = ParticleCells::from_cells(cells.clone());
                let (mut start, mut members) = (vec![0u32; n_cells + 1], Vec::new());
                pool.install(|| sort_indices(&keys, &mut start, &mut members));
                assert_eq!(members, expected, "{threads} threads");
                assert_eq!(start, expected_start, "{threads} threads");
            }
        }
    }
}
