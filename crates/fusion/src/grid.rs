//! Grid geometry: a rectangle of square cells fixed in the world ("map") frame.
//!
//! Cell (ix, iy) covers `[origin.x + ix·res, origin.x + (ix+1)·res) × [origin.y + iy·res, …)`.
//! Cells are numbered row-major from the origin cell: `index = iy · width + ix`, the
//! convention of nav_msgs/OccupancyGrid.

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
}
