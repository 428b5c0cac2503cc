//! A grid window that follows the vehicle without copying the grid.
//!
//! **The concept.** A vehicle-centred grid is a fixed-size window onto an infinite lattice
//! of cells that is fixed in the world: lattice cell (i, j) covers
//! `[x₀ + i·res, x₀ + (i+1)·res) × [y₀ + j·res, …)` forever. Moving the window means
//! choosing which W × H lattice cells it shows; the window stays axis-aligned in the world
//! whatever the vehicle's heading (a grid turning with the vehicle would resample its cells
//! every step and smear them: the aliasing the thesis names), and because it only ever
//! moves by whole lattice cells the map cannot drift against the measurements: the
//! vehicle's sub-cell offset from the window's centre is kept, not rounded away.
//!
//! The cells live in a ring buffer: lattice cell (i, j) is stored in slot
//! `(j mod H)·W + (i mod W)`, whichever window shows it. A shift therefore moves no cell;
//! the slots of the cells that leave are those of the cells that enter, and only they are
//! cleared (to vacuous). Code outside a tracker sees the window as an ordinary
//! [`GridGeometry`] (cell 0 at its lower-left corner, row-major); [`Window::slot`] and
//! [`Window::local`] convert between its indices and the slots.

use crate::cell_mass::CellMass;
use crate::grid::GridGeometry;

/// A window of a fixed world lattice, with its ring-buffer slots (module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// World x of the corner of lattice cell (0, 0), metres.
    lattice_x: f64,
    /// World y of the corner of lattice cell (0, 0), metres.
    lattice_y: f64,
    resolution: f64,
    width: usize,
    height: usize,
    /// Lattice cell of the window's lower-left cell.
    first: (i64, i64),
}

/// The cells a shift brought into the window, as local column and row ranges: every cell
/// of the columns `columns` and of the rows `rows` is new (both may be empty; all of them
/// when the shift is as large as the window).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entered {
    /// Local columns that entered.
    pub columns: std::ops::Range<usize>,
    /// Local rows that entered.
    pub rows: std::ops::Range<usize>,
    /// The shift in whole cells (x, y).
    pub shift: (i64, i64),
}

impl Window {
    /// The window `geometry` shows now; its lattice is the one through its origin.
    pub fn new(geometry: GridGeometry) -> Window {
        Window {
            lattice_x: geometry.origin_x,
            lattice_y: geometry.origin_y,
            resolution: geometry.resolution,
            width: geometry.width,
            height: geometry.height,
            first: (0, 0),
        }
    }

    /// The window as a grid: its lower-left corner on the lattice.
    pub fn geometry(&self) -> GridGeometry {
        GridGeometry {
            origin_x: self.lattice_x + self.first.0 as f64 * self.resolution,
            origin_y: self.lattice_y + self.first.1 as f64 * self.resolution,
            resolution: self.resolution,
            width: self.width,
            height: self.height,
        }
    }

    /// The lattice cell (column, row) of the window's lower-left cell; (0, 0) before the
    /// first shift.
    pub fn first_cell(&self) -> (i64, i64) {
        self.first
    }

    /// The ring offsets (first lattice column mod W, first lattice row mod H): local column
    /// `ix` is stored in slot column `(ix + ox) mod W`.
    pub fn offsets(&self) -> (usize, usize) {
        (
            self.first.0.rem_euclid(self.width as i64) as usize,
            self.first.1.rem_euclid(self.height as i64) as usize,
        )
    }

    /// The slot of local cell `index` (row-major in [`Window::geometry`]).
    pub fn slot(&self, index: usize) -> usize {
        let (ox, oy) = self.offsets();
        let (w, h) = (self.width, self.height);
        let (ix, iy) = (index % w, index / w);
        let sx = if ix + ox >= w { ix + ox - w } else { ix + ox };
        let sy = if iy + oy >= h { iy + oy - h } else { iy + oy };
        sy * w + sx
    }

    /// The local cell index of `slot`.
    pub fn local(&self, slot: usize) -> usize {
        let (ox, oy) = self.offsets();
        let (w, h) = (self.width, self.height);
        let (sx, sy) = (slot % w, slot / w);
        let ix = if sx >= ox { sx - ox } else { sx + w - ox };
        let iy = if sy >= oy { sy - oy } else { sy + h - oy };
        iy * w + ix
    }

    /// Moves the window by whole lattice cells so that its centre is the lattice point
    /// nearest to (`x`, `y`) (world metres; a window of odd width centres on a cell's
    /// middle, of even width on a cell corner — within half a cell of the point either way).
    /// Returns the cells that entered. A non-finite point leaves the window where it is.
    pub fn center_on(&mut self, x: f64, y: f64) -> Entered {
        let half = |n: usize| n as f64 * self.resolution / 2.0;
        let target = |p: f64, lattice: f64, n: usize, now: i64| -> i64 {
            let f = ((p - half(n) - lattice) / self.resolution).round();
            // Far beyond any drive (±2⁵³ cells): stay.
            if f.is_finite() && f.abs() < 9.0e15 {
                f as i64
            } else {
                now
            }
        };
        let next = (
            target(x, self.lattice_x, self.width, self.first.0),
            target(y, self.lattice_y, self.height, self.first.1),
        );
        let shift = (next.0 - self.first.0, next.1 - self.first.1);
        self.first = next;
        let entering = |s: i64, n: usize| -> std::ops::Range<usize> {
            let k = s.unsigned_abs().min(n as u64) as usize;
            if s > 0 {
                n - k..n
            } else {
                0..k
            }
        };
        Entered {
            columns: entering(shift.0, self.width),
            rows: entering(shift.1, self.height),
            shift,
        }
    }

    /// Every slot of the cells that `entered`, each once (a cell in an entering column and
    /// an entering row is listed once).
    pub fn entered_slots(&self, entered: &Entered) -> Vec<usize> {
        let (w, h) = (self.width, self.height);
        let mut out = Vec::with_capacity(entered.columns.len() * h + entered.rows.len() * w);
        for iy in 0..h {
            if entered.rows.contains(&iy) {
                out.extend((0..w).map(|ix| self.slot(iy * w + ix)));
            } else {
                out.extend(entered.columns.clone().map(|ix| self.slot(iy * w + ix)));
            }
        }
        out
    }

    /// The cells of `measurement` (sorted by local index, each once) in slot order, as
    /// (slot, position in `measurement`) pairs: the window's rows and columns are rotations of the
    /// slots', so each row is cut in two at the ring offset and the rows are taken from the
    /// offset on. None before the window first moves (or when it is back at offset zero):
    /// slot order is then the local order, and every slot its local index.
    pub fn slot_order(&self, measurement: &[CellMass]) -> Option<Vec<(u32, u32)>> {
        let (ox, oy) = self.offsets();
        if (ox, oy) == (0, 0) {
            return None;
        }
        let (w, h) = (self.width, self.height);
        let below = |c: usize| measurement.partition_point(|m| (m.index as usize) < c);
        let mut out = Vec::with_capacity(measurement.len());
        for sy in 0..h {
            // Slot row sy shows local row iy; slot columns 0..ox show local columns w − ox..w.
            let iy = if sy >= oy { sy - oy } else { sy + h - oy };
            let (lo, hi) = (below(iy * w), below((iy + 1) * w));
            let cut = lo
                + measurement[lo..hi].partition_point(|m| (m.index as usize) < iy * w + (w - ox));
            for k in (cut..hi).chain(lo..cut) {
                out.push((self.slot(measurement[k].index as usize) as u32, k as u32));
            }
        }
        Some(out)
    }

    /// The slot of every position (`u32::MAX` outside the window), branch-free so it
    /// vectorises: the local cell from the window's origin, then the ring offsets.
    pub fn slots_of(&self, x: &[f32], y: &[f32], out: &mut [u32]) {
        let g = self.geometry();
        let inv_res = 1.0 / g.resolution;
        let (w, h) = (g.width as f64, g.height as f64);
        let (ox, oy) = self.offsets();
        let (wu, hu) = (g.width as u32, g.height as u32);
        let (ox, oy) = (ox as u32, oy as u32);
        for ((o, &x), &y) in out.iter_mut().zip(x).zip(y) {
            let fx = (f64::from(x) - g.origin_x) * inv_res;
            let fy = (f64::from(y) - g.origin_y) * inv_res;
            let inside = (fx >= 0.0) & (fy >= 0.0) & (fx < w) & (fy < h);
            let sx = (fx as i32 as u32).wrapping_add(ox);
            let sy = (fy as i32 as u32).wrapping_add(oy);
            let sx = if sx >= wu { sx.wrapping_sub(wu) } else { sx };
            let sy = if sy >= hu { sy.wrapping_sub(hu) } else { sy };
            let slot = sy.wrapping_mul(wu).wrapping_add(sx);
            *o = if inside { slot } else { u32::MAX };
        }
    }
}

/// Moves a dense row-major `width` × `height` array with a window that shifted by
/// `shift` whole cells ([`Entered::shift`]): afterwards local cell (ix, iy) holds what local
/// cell (ix + sx, iy + sy) held, and the cells whose source lay outside the window take
/// `fill`. This copies the grid (rows with `copy_within`, in the order that reads each row
/// before it is overwritten); it is for the grids that keep a plain array per cell, where
/// the copy costs little against a cycle's update (the baselines of the mapping
/// comparison), where the trackers and the DS map use ring-buffer slots instead.
pub fn shift_dense<T: Copy>(
    data: &mut [T],
    width: usize,
    height: usize,
    shift: (i64, i64),
    fill: T,
) {
    assert_eq!(data.len(), width * height, "a width × height array");
    let (sx, sy) = shift;
    if sx.unsigned_abs() >= width as u64 || sy.unsigned_abs() >= height as u64 {
        data.fill(fill);
        return;
    }
    let (sx, sy) = (sx as isize, sy as isize);
    // The destination columns that have a source, and where that source starts.
    let (lo, hi) = (
        (-sx).max(0) as usize,
        (width as isize - sx).min(width as isize) as usize,
    );
    let mut row = |iy: usize| {
        let at = iy * width;
        let src = iy as isize + sy;
        if (0..height as isize).contains(&src) {
            let from = src as usize * width + (lo as isize + sx) as usize;
            data.copy_within(from..from + (hi - lo), at + lo);
            data[at..at + lo].fill(fill);
            data[at + hi..at + width].fill(fill);
        } else {
            data[at..at + width].fill(fill);
        }
    };
    if sy > 0 {
        (0..height).for_each(&mut row);
    } else {
        (0..height).rev().for_each(&mut row);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window() -> Window {
        Window::new(GridGeometry {
            origin_x: -2.0,
            origin_y: -1.0,
            resolution: 0.5,
            width: 8,
            height: 4,
        })
    }

    /// Before any shift slots are local indices; after one, slot and local index convert
    /// both ways, every slot used once.
    #[test]
    fn slots_and_local_indices_convert_both_ways() {
        let mut w = window();
        for i in 0..32 {
            assert_eq!((w.slot(i), w.local(i)), (i, i));
        }
        // Offsets on both axes that are not multiples of the size.
        w.center_on(1.3, -0.3);
        assert_eq!(w.offsets(), (3, 3));
        let mut seen = [false; 32];
        for i in 0..32 {
            assert_eq!(w.local(w.slot(i)), i);
            assert!(!std::mem::replace(&mut seen[w.slot(i)], true));
        }
    }

    /// A lattice cell keeps its slot whichever window shows it: the world point's slot is
    /// the same before and after a shift that keeps it in view.
    #[test]
    fn a_world_cell_keeps_its_slot_across_shifts() {
        let mut w = window();
        let (px, py) = (0.3f32, 0.2f32);
        let slot_of = |w: &Window| {
            let mut out = [0u32];
            w.slots_of(&[px], &[py], &mut out);
            out[0]
        };
        let before = slot_of(&w);
        let local = w.geometry().index_of(f64::from(px), f64::from(py)).unwrap();
        assert_eq!(w.slot(local), before as usize);
        for (x, y) in [(0.5, 0.0), (1.0, 0.4), (-0.6, -0.3), (0.1, 0.2)] {
            w.center_on(x, y);
            let g = w.geometry();
            let local = g.index_of(f64::from(px), f64::from(py)).unwrap();
            assert_eq!(w.slot(local), before as usize, "{g:?}");
            assert_eq!(slot_of(&w), before);
        }
        // Outside the window: no slot; the far edges are outside, the near ones inside.
        let mut out = [0u32];
        w.slots_of(&[100.0], &[0.0], &mut out);
        assert_eq!(out[0], u32::MAX);
        let fresh = window();
        let mut out = [0u32; 4];
        fresh.slots_of(&[2.0, -2.0, 0.0, 0.0], &[0.0, 0.0, 1.0, -1.0], &mut out);
        assert_eq!(out, [u32::MAX, 2 * 8, u32::MAX, 4]);
    }

    /// The window's origin is always on the lattice, and its centre within half a cell of
    /// the point it follows: creeping 3 cm a step, it shifts a whole cell now and then and
    /// never drifts.
    #[test]
    fn the_window_follows_by_whole_cells_without_drift() {
        let mut w = window();
        let mut shifts = 0;
        for k in 0..400 {
            let (x, y) = (0.03 * k as f64, -0.011 * k as f64);
            let e = w.center_on(x, y);
            shifts += e.shift.0.abs() + e.shift.1.abs();
            let g = w.geometry();
            let cx = g.origin_x + g.width as f64 * g.resolution / 2.0;
            let cy = g.origin_y + g.height as f64 * g.resolution / 2.0;
            assert!(
                (cx - x).abs() <= 0.25 + 1e-9 && (cy - y).abs() <= 0.25 + 1e-9,
                "{k}"
            );
            let on = |v: f64, l: f64| ((v - l) / 0.5 - ((v - l) / 0.5).round()).abs() < 1e-9;
            assert!(on(g.origin_x, -2.0) && on(g.origin_y, -1.0));
        }
        // Each cell once: the motion is monotonic, so the shifts add up to the distance
        // the origin moved (from (−2, −1): 12 m and 5.4 m in 0.5 m cells).
        let g = w.geometry();
        let moved = ((g.origin_x + 2.0) / 0.5).abs() + ((g.origin_y + 1.0) / 0.5).abs();
        assert_eq!(shifts as f64, moved.round());
        assert!((33..=36).contains(&shifts), "{shifts}");
    }

    /// The entering cells are the leading columns and rows, listed once each; a shift as
    /// large as the window renews every cell; a non-finite point stays.
    #[test]
    fn the_cells_that_enter_are_the_leading_edge() {
        let mut w = window();
        let e = w.center_on(1.0, -0.5); // 2 cells right, 1 down
        assert_eq!(e.shift, (2, -1));
        assert_eq!((e.columns.clone(), e.rows.clone()), (6..8, 0..1));
        let slots = w.entered_slots(&e);
        assert_eq!(slots.len(), 2 * 4 + 8 - 2);
        let mut sorted = slots.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), slots.len());
        for s in slots {
            let (ix, iy) = (w.local(s) % 8, w.local(s) / 8);
            assert!(ix >= 6 || iy == 0, "{ix} {iy}");
        }
        // Two rows up: the top two rows enter.
        let e = w.center_on(1.0, 0.5);
        assert_eq!(
            (e.shift, e.columns.clone(), e.rows.clone()),
            ((0, 2), 0..0, 2..4)
        );
        let mut rows: Vec<usize> = w
            .entered_slots(&e)
            .iter()
            .map(|&s| w.local(s) / 8)
            .collect();
        rows.sort_unstable();
        assert_eq!(rows, [[2usize; 8], [3; 8]].concat());
        let e = w.center_on(100.0, 0.0);
        assert_eq!(w.entered_slots(&e).len(), 32);
        // Beyond any drive (2⁵³ cells and more): the window stays.
        let before = w;
        assert_eq!(w.center_on(1e17, 0.0).shift, (0, 0));
        assert_eq!(w, before);
        let before = w;
        let e = w.center_on(f64::NAN, f64::INFINITY);
        assert_eq!((w, e.shift), (before, (0, 0)));
    }

    /// The dense shift equals reading every cell from its source, for shifts on both axes
    /// in both directions, past the edge and none.
    #[test]
    fn a_dense_shift_reads_every_cell_from_its_source() {
        let (w, h) = (7usize, 5usize);
        let original: Vec<i32> = (0..(w * h) as i32).collect();
        for sx in -8i64..=8 {
            for sy in -6i64..=6 {
                let mut data = original.clone();
                shift_dense(&mut data, w, h, (sx, sy), -1);
                for iy in 0..h {
                    for ix in 0..w {
                        let (fx, fy) = (ix as i64 + sx, iy as i64 + sy);
                        let want = if (0..w as i64).contains(&fx) && (0..h as i64).contains(&fy) {
                            original[fy as usize * w + fx as usize]
                        } else {
                            -1
                        };
                        assert_eq!(
                            data[iy * w + ix],
                            want,
                            "shift ({sx}, {sy}) cell ({ix}, {iy})"
                        );
                    }
                }
            }
        }
    }
}
