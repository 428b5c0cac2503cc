//! Particle storage helpers: resizing the struct-of-arrays and splitting it into disjoint
//! destination slots for parallel writers.

use super::store::Particles;

/// Resizes every vector of `p` to `n` (contents unspecified), keeping capacity.
pub fn resize(p: &mut Particles, n: usize) {
    resize_motion(p, n);
    p.w.resize(n, 0.0);
    p.w.truncate(n);
    p.unknown.resize(n, 0);
    p.unknown.truncate(n);
}

/// Resizes the positions and velocities of `p` to `n` (contents unspecified) and empties
/// the weights and marks: a set whose particles share one weight, held by its owner (the
/// DS-DOGM's after each resampling), keeps only their motion.
pub fn resize_motion(p: &mut Particles, n: usize) {
    for v in [&mut p.x, &mut p.y, &mut p.vx, &mut p.vy] {
        v.resize(n, 0.0);
        v.truncate(n);
    }
    p.w.clear();
    p.unknown.clear();
}

/// Whether `p` holds only motion ([`resize_motion`]): it has particles but no weights.
pub fn motion_only(p: &Particles) -> bool {
    p.w.is_empty() && !p.x.is_empty()
}

/// One part's destination slots in the six particle arrays (the weights and marks empty in
/// a set that keeps only motion).
pub(crate) struct Slots<'a> {
    pub x: &'a mut [f32],
    pub y: &'a mut [f32],
    pub vx: &'a mut [f32],
    pub vy: &'a mut [f32],
    pub w: &'a mut [f32],
    pub unknown: &'a mut [u8],
}

impl<'a> Slots<'a> {
    /// `p`'s slots split at consecutive `bounds` (`bounds.len() - 1` pieces).
    pub fn split(p: &'a mut Particles, bounds: &[usize]) -> Vec<Slots<'a>> {
        let mut x = split_at_all(&mut p.x[..], bounds, 0).into_iter();
        let mut y = split_at_all(&mut p.y[..], bounds, 0).into_iter();
        let mut vx = split_at_all(&mut p.vx[..], bounds, 0).into_iter();
        let mut vy = split_at_all(&mut p.vy[..], bounds, 0).into_iter();
        let mut w = split_at_all(&mut p.w[..], bounds, 0).into_iter();
        let mut u = split_at_all(&mut p.unknown[..], bounds, 0).into_iter();
        (1..bounds.len())
            .map(|_| Slots {
                x: x.next().unwrap_or_default(),
                y: y.next().unwrap_or_default(),
                vx: vx.next().unwrap_or_default(),
                vy: vy.next().unwrap_or_default(),
                w: w.next().unwrap_or_default(),
                unknown: u.next().unwrap_or_default(),
            })
            .collect()
    }

    /// The first `n` slots, leaving the rest in `self`.
    pub fn take(&mut self, n: usize) -> Slots<'a> {
        fn cut<'b, T>(s: &mut &'b mut [T], n: usize) -> &'b mut [T] {
            let n = n.min(s.len());
            let (head, tail) = std::mem::take(s).split_at_mut(n);
            *s = tail;
            head
        }
        Slots {
            x: cut(&mut self.x, n),
            y: cut(&mut self.y, n),
            vx: cut(&mut self.vx, n),
            vy: cut(&mut self.vy, n),
            w: cut(&mut self.w, n),
            unknown: cut(&mut self.unknown, n),
        }
    }
}

/// Splits `s` into the pieces `[b_k + shift, b_{k+1} + shift)` for consecutive bounds
/// `b` (each bound clamped to the slice's length).
pub(crate) fn split_at_all<'a, T>(
    s: &'a mut [T],
    bounds: &[usize],
    shift: usize,
) -> Vec<&'a mut [T]> {
    let len = s.len();
    let clamp = |b: usize| (b + shift).min(len);
    let mut rest = &mut s[clamp(bounds[0])..];
    let mut at = clamp(bounds[0]);
    let mut out = Vec::with_capacity(bounds.len());
    for &b in &bounds[1..] {
        let end = clamp(b).max(at);
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(end - at);
        out.push(head);
        rest = tail;
        at = end;
    }
    out
}

/// The first slot of each drawn cell, from the cells' particle counts in cell order.
pub(crate) fn first_slots(counts: impl Iterator<Item = usize>) -> Vec<u32> {
    counts
        .scan(0u32, |at, n| {
            let first = *at;
            *at += n as u32;
            Some(first)
        })
        .collect()
}

/// Work items of a draw into `total` slots: runs of consecutive drawn cells with about equal
/// numbers of new particles — (the cuts into the drawn cells, the first slot at each cut).
/// Each cell draws from its own random stream, so the cut never changes the result.
pub(crate) fn work_items(firsts: &[u32], total: usize) -> (Vec<usize>, Vec<usize>) {
    const ITEMS: usize = 64;
    let cuts: Vec<usize> = (0..=ITEMS)
        .map(|k| firsts.partition_point(|&f| (f as usize) < total * k / ITEMS))
        .collect();
    let slots = cuts
        .iter()
        .map(|&i| firsts.get(i).map_or(total, |&f| f as usize))
        .collect();
    (cuts, slots)
}

/// Rebuilds `cell_start` (one more entry than cells) after a draw written in cell order:
/// drawn cell k, in cell `cell_of(k)` (ascending), starts at slot `firsts[k]`; `total`
/// slots in all. In parallel over ranges of cells.
pub(crate) fn rebuild_cell_start(
    cell_start: &mut [u32],
    firsts: &[u32],
    total: usize,
    cell_of: impl Fn(usize) -> usize + Sync,
) {
    use rayon::prelude::*;
    const RANGES: usize = 65_536;
    let n = cell_start.len() - 1;
    let drawn = firsts.len();
    cell_start[..n]
        .par_chunks_mut(RANGES)
        .enumerate()
        .for_each(|(r, starts)| {
            let c0 = r * RANGES;
            // The first drawn cell at or after c0 (binary search over k).
            let (mut k, mut hi) = (0, drawn);
            while k < hi {
                let mid = (k + hi) / 2;
                if cell_of(mid) < c0 {
                    k = mid + 1;
                } else {
                    hi = mid;
                }
            }
            for (c, start) in (c0..).zip(starts.iter_mut()) {
                // The first slot of the first drawn cell at or after c.
                while k < drawn && cell_of(k) < c {
                    k += 1;
                }
                *start = firsts.get(k).copied().unwrap_or(total as u32);
            }
        });
    cell_start[n] = total as u32;
}
