//! Particle storage helpers: resizing the struct-of-arrays and splitting it into disjoint
//! destination slots for parallel writers.

use super::Particles;

/// Resizes every vector of `p` to `n` (contents unspecified), keeping capacity.
pub fn resize(p: &mut Particles, n: usize) {
    for v in [&mut p.x, &mut p.y, &mut p.vx, &mut p.vy, &mut p.w] {
        v.resize(n, 0.0);
        v.truncate(n);
    }
    p.unknown.resize(n, 0);
    p.unknown.truncate(n);
}

/// One part's destination slots in the six particle arrays.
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
