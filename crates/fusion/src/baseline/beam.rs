//! The cells a beam crosses on the grid: a 2-D voxel traversal (Amanatides & Woo 1987, the
//! walk OctoMap's `computeRayKeys` makes in 3-D) from the sensor's cell up to, and not
//! including, the cell of the return.

use crate::grid::GridGeometry;

/// Calls `visit` with the row-major index of every cell the segment `from` → `to` (world
/// x, y) passes through, in order from `from`, stopping before the cell that holds `to`.
/// The segment is clipped to the grid first, so a beam from or to outside the grid visits
/// the cells it crosses inside it, and a walk never takes more than width + height steps.
/// Non-finite coordinates visit nothing. Where the segment passes exactly through a cell
/// corner it steps in x first (as OctoMap does).
pub fn cells_before(
    g: &GridGeometry,
    from: (f64, f64),
    to: (f64, f64),
    mut visit: impl FnMut(usize),
) {
    let (w, h) = (g.width as f64, g.height as f64);
    let u0 = (from.0 - g.origin_x) / g.resolution;
    let v0 = (from.1 - g.origin_y) / g.resolution;
    let u1 = (to.0 - g.origin_x) / g.resolution;
    let v1 = (to.1 - g.origin_y) / g.resolution;
    if !(u0.is_finite() && v0.is_finite() && u1.is_finite() && v1.is_finite()) {
        return;
    }
    let (du, dv) = (u1 - u0, v1 - v0);
    let Some((t0, t1)) = clip([u0, v0], [du, dv], [w, h]) else {
        return;
    };
    let cell = |u: f64, n: usize| (u.floor() as i64).clamp(0, n as i64 - 1);
    let (mut ix, mut iy) = (cell(u0 + t0 * du, g.width), cell(v0 + t0 * dv, g.height));
    let end = (u1.floor(), v1.floor());
    let (sx, mut tx, dtx) = axis(du, ix, u0);
    let (sy, mut ty, dty) = axis(dv, iy, v0);
    for _ in 0..=(g.width + g.height) {
        if (ix as f64, iy as f64) == end {
            return;
        }
        visit(iy as usize * g.width + ix as usize);
        if tx < ty || (tx == ty && sx != 0) {
            if tx > t1 {
                return;
            }
            ix += sx;
            tx += dtx;
        } else {
            if ty > t1 {
                return;
            }
            iy += sy;
            ty += dty;
        }
        if ix < 0 || iy < 0 || ix >= g.width as i64 || iy >= g.height as i64 {
            return;
        }
    }
}

/// Liang–Barsky: the part t ∈ [t0, t1] ⊂ [0, 1] of the segment `a + t·d` inside the box
/// [0, size) on every axis (grid units), or None when it misses the box.
pub(crate) fn clip<const N: usize>(a: [f64; N], d: [f64; N], size: [f64; N]) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for i in 0..N {
        for (p, q) in [(-d[i], a[i]), (d[i], size[i] - a[i])] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// One axis of the Amanatides–Woo walk from `start` (grid units) in cell `cell` along `d`
/// per unit t: (step, t of the first border crossing, t between crossings).
pub(crate) fn axis(d: f64, cell: i64, start: f64) -> (i64, f64, f64) {
    if d > 0.0 {
        (1, (cell as f64 + 1.0 - start) / d, 1.0 / d)
    } else if d < 0.0 {
        (-1, (cell as f64 - start) / d, -1.0 / d)
    } else {
        (0, f64::INFINITY, f64::INFINITY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> GridGeometry {
        GridGeometry {
            origin_x: -2.0,
            origin_y: -1.0,
            resolution: 0.5,
            width: 10,
            height: 6,
        }
    }

    fn walk(from: (f64, f64), to: (f64, f64)) -> Vec<(usize, usize)> {
        let g = grid();
        let mut out = Vec::new();
        cells_before(&g, from, to, |i| out.push(g.cell_of_index(i)));
        out
    }

    /// Every cell the segment passes through, by fine sampling (the reference).
    fn sampled(from: (f64, f64), to: (f64, f64)) -> Vec<(usize, usize)> {
        let g = grid();
        let end = g.cell_of(to.0, to.1);
        let mut out: Vec<(usize, usize)> = Vec::new();
        for k in 0..=100_000 {
            let t = k as f64 / 100_000.0;
            let p = (from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1));
            if let Some(c) = g.cell_of(p.0, p.1) {
                if Some(c) == end {
                    break;
                }
                if out.last() != Some(&c) {
                    out.push(c);
                }
            }
        }
        out
    }

    #[test]
    fn straight_and_diagonal_walks() {
        // Along a row: the origin's cell, not the endpoint's.
        assert_eq!(walk((-1.9, 0.1), (-0.1, 0.1)), [(0, 2), (1, 2), (2, 2)]);
        // Backwards along a column.
        assert_eq!(
            walk((0.1, 1.9), (0.1, -0.6)),
            [(4, 5), (4, 4), (4, 3), (4, 2), (4, 1)]
        );
        // The same cell: nothing.
        assert!(walk((0.1, 0.1), (0.2, 0.3)).is_empty());
        // Through a corner exactly: x first.
        assert_eq!(
            walk((-0.25, -0.25), (0.75, 0.75)),
            [(3, 1), (4, 1), (4, 2), (5, 2)]
        );
    }

    #[test]
    fn walks_agree_with_fine_sampling() {
        let cases = [
            ((-1.93, -0.87), (2.91, 1.77)),
            ((2.7, 1.6), (-1.7, -0.4)),
            ((0.13, 0.37), (0.41, -0.95)),
            ((-1.2, 1.3), (2.4, 1.1)),
            ((1.01, -0.99), (-1.99, 1.99)),
        ];
        for (a, b) in cases {
            assert_eq!(walk(a, b), sampled(a, b), "{a:?} → {b:?}");
        }
    }

    #[test]
    fn clipped_to_the_grid() {
        // From outside on the left to inside: starts at the entry cell.
        assert_eq!(walk((-10.0, 0.1), (-0.6, 0.1)), [(0, 2), (1, 2)]);
        // From inside to far outside: stops at the border.
        let out = walk((2.6, 0.1), (100.0, 0.1));
        assert_eq!(out, [(9, 2)]);
        // Entirely outside, and parallel outside an edge: nothing.
        assert!(walk((-10.0, -10.0), (-5.0, 10.0)).is_empty());
        assert!(walk((-10.0, -3.0), (10.0, -3.0)).is_empty());
        // Crossing the whole grid from outside to outside: every column once.
        assert_eq!(walk((-50.0, 0.2), (50.0, 0.2)).len(), 10);
        // Non-finite coordinates: nothing.
        assert!(walk((f64::NAN, 0.0), (1.0, 1.0)).is_empty());
        assert!(walk((0.0, 0.0), (f64::INFINITY, 1.0)).is_empty());
    }
}
