//! Grid geometry: a rectangle of square cells fixed in the world ("map") frame.
//!
//! Cell (ix, iy) covers `[origin.x + ix·res, origin.x + (ix+1)·res) × [origin.y + iy·res, …)`.
//! Cells are numbered row-major from the origin cell: `index = iy · width + ix`, the
//! convention of nav_msgs/OccupancyGrid.

use std::ops::RangeInclusive;

use serde::{Deserialize, Serialize};

/// Position and size of a grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridGeometry {
    /// World x of the corner of cell (0, 0), metres.
    pub origin_x: f64,
    /// World y of the corner of cell (0, 0), metres.
    pub origin_y: f64,
    /// Cell edge length in metres (thesis: 0.1).
    pub resolution: f64,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
}

impl GridGeometry {
    /// The inclusive column and row ranges of the cells that the box [x0, x1] × [y0, y1]
    /// (world metres) overlaps, clamped to the grid; `None` when it lies entirely outside
    /// (or the grid is empty).
    pub fn cell_span(
        &self,
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
    ) -> Option<(RangeInclusive<usize>, RangeInclusive<usize>)> {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 {
            return None;
        }
        let col = |x: f64| ((x - self.origin_x) / self.resolution).floor();
        let row = |y: f64| ((y - self.origin_y) / self.resolution).floor();
        let (c0, c1, r0, r1) = (col(x0), col(x1), row(y0), row(y1));
        let (wl, hl) = ((w - 1) as f64, (h - 1) as f64);
        if !(c1 >= 0.0 && r1 >= 0.0 && c0 <= wl && r0 <= hl) {
            return None;
        }
        let c = |v: f64, hi: f64| v.clamp(0.0, hi) as usize;
        Some((c(c0, wl)..=c(c1, wl), c(r0, hl)..=c(r1, hl)))
    }

    /// The grid in words for messages: `W × H cells (X m × Y m at R m)`.
    pub fn describe(&self) -> String {
        format!(
            "{} × {} cells ({:.0} m × {:.0} m at {} m)",
            self.width,
            self.height,
            self.width as f64 * self.resolution,
            self.height as f64 * self.resolution,
            dsgrid_io::num::readable(self.resolution)
        )
    }

    /// A grid of `size_x × size_y` metres centred on (`center_x`, `center_y`).
    pub fn centered(
        center_x: f64,
        center_y: f64,
        size_x: f64,
        size_y: f64,
        resolution: f64,
    ) -> GridGeometry {
        let width = (size_x / resolution).round().max(1.0) as usize;
        let height = (size_y / resolution).round().max(1.0) as usize;
        GridGeometry {
            origin_x: center_x - width as f64 * resolution / 2.0,
            origin_y: center_y - height as f64 * resolution / 2.0,
            resolution,
            width,
            height,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// Whether the grid has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Area of one cell in m².
    pub fn cell_area(&self) -> f64 {
        self.resolution * self.resolution
    }

    /// Whether a world point lies inside the grid.
    pub fn is_in_grid(&self, x: f64, y: f64) -> bool {
        self.cell_of(x, y).is_some()
    }

    /// Cell coordinates of a world point, if inside.
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fx = ((x - self.origin_x) / self.resolution).floor();
        let fy = ((y - self.origin_y) / self.resolution).floor();
        // NaN fails both comparisons.
        if fx >= 0.0 && fy >= 0.0 && fx < self.width as f64 && fy < self.height as f64 {
            Some((fx as usize, fy as usize))
        } else {
            None
        }
    }

    /// Row-major index of a world point, if inside.
    #[inline]
    pub fn index_of(&self, x: f64, y: f64) -> Option<usize> {
        self.cell_of(x, y).map(|(ix, iy)| iy * self.width + ix)
    }

    /// Cell coordinates of an index.
    pub fn cell_of_index(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }

    /// World coordinates of a cell's centre.
    pub fn center_of(&self, ix: usize, iy: usize) -> (f64, f64) {
        (
            self.origin_x + (ix as f64 + 0.5) * self.resolution,
            self.origin_y + (iy as f64 + 0.5) * self.resolution,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_cell_round_trip() {
        let g = GridGeometry::centered(0.0, 0.0, 60.0, 60.0, 0.1);
        assert_eq!((g.width, g.height), (600, 600));
        assert_eq!(g.cell_of(-30.0, -30.0), Some((0, 0)));
        assert_eq!(g.cell_of(29.99, 29.99), Some((599, 599)));
        assert_eq!(g.cell_of(30.0, 0.0), None);
        assert_eq!(g.cell_of(f64::NAN, 0.0), None);
        let (x, y) = g.center_of(123, 456);
        assert_eq!(g.index_of(x, y), Some(456 * 600 + 123));
        assert_eq!(g.cell_of_index(456 * 600 + 123), (123, 456));
        assert!(g.is_in_grid(0.0, 0.0) && !g.is_in_grid(0.0, -30.01));
    }

    #[test]
    fn cell_span_clamps_to_the_grid_and_skips_boxes_outside() {
        let g = GridGeometry {
            origin_x: -1.0,
            origin_y: 2.0,
            resolution: 0.5,
            width: 4,
            height: 3,
        };
        // Inside: [−0.9, 0.2] → columns 0..=2; [2.6, 3.0] → rows 1..=2.
        assert_eq!(g.cell_span(-0.9, 2.6, 0.2, 3.0), Some((0..=2, 1..=2)));
        // Overhanging every edge: clamped.
        assert_eq!(g.cell_span(-10.0, -10.0, 10.0, 10.0), Some((0..=3, 0..=2)));
        // Exactly on a cell edge: the cell that begins there.
        assert_eq!(g.cell_span(0.0, 2.0, 0.0, 2.0), Some((2..=2, 0..=0)));
        // Entirely outside on each side, and an empty grid.
        assert_eq!(g.cell_span(-3.0, 2.0, -1.1, 3.0), None);
        assert_eq!(g.cell_span(1.01, 2.0, 5.0, 3.0), None);
        assert_eq!(g.cell_span(0.0, 0.0, 0.5, 1.9), None);
        assert_eq!(g.cell_span(0.0, 3.6, 0.5, 9.0), None);
        let empty = GridGeometry { width: 0, ..g };
        assert_eq!(empty.cell_span(0.0, 2.0, 0.5, 3.0), None);
    }
}
