//! Z-difference ground separation (thesis Algorithm 2, ref. 19): a cell whose points span
//! more than λ in height holds an obstacle.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::band::Band;
use super::separator::{GroundSeparator, Label};
use crate::grid::GridGeometry;

/// Parameters of [`ZDifference`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZDiffParams {
    /// Height-spread threshold λ in metres (default 0.15: the thesis gives no value; the
    /// lower edge of the obstacle band is used).
    pub lambda: f32,
    /// Keep one point per cell, as Algorithm 2 summarises the raw points (default true).
    pub summarize: bool,
}

impl Default for ZDiffParams {
    fn default() -> Self {
        ZDiffParams {
            lambda: 0.15,
            summarize: true,
        }
    }
}

/// Height range of the points of one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellHeights {
    /// Cell key (see [`cell_height_ranges`]).
    pub key: u64,
    /// Lowest z.
    pub z_min: f32,
    /// Highest z.
    pub z_max: f32,
    /// The point with the highest z (the cell's summary point).
    pub top: usize,
    /// Points in the cell.
    pub count: usize,
}

/// Bins the points with `keep[i]` into square cells of `cell_size` and returns the height
/// range of every non-empty cell, ordered by key. `order` is scratch space.
pub fn cell_height_ranges(
    points: &[Point3<f32>],
    keep: impl Fn(usize) -> bool,
    cell_size: f64,
    order: &mut Vec<(u64, u32)>,
) -> Vec<CellHeights> {
    let key = |p: &Point3<f32>| {
        let ix = (f64::from(p.x) / cell_size).floor() as i64;
        let iy = (f64::from(p.y) / cell_size).floor() as i64;
        ((iy as u64 & 0xFFFF_FFFF) << 32) | (ix as u64 & 0xFFFF_FFFF)
    };
    order.clear();
    order.extend(
        points
            .iter()
            .enumerate()
            .filter(|&(i, p)| keep(i) && p.x.is_finite() && p.y.is_finite())
            .map(|(i, p)| (key(p), i as u32)),
    );
    order.sort_unstable();
    let mut out: Vec<CellHeights> = Vec::new();
    for &(k, i) in order.iter() {
        let z = points[i as usize].z;
        match out.last_mut() {
            Some(c) if c.key == k => {
                c.z_min = c.z_min.min(z);
                if z > c.z_max {
                    c.z_max = z;
                    c.top = i as usize;
                }
                c.count += 1;
            }
            _ => out.push(CellHeights {
                key: k,
                z_min: z,
                z_max: z,
                top: i as usize,
                count: 1,
            }),
        }
    }
    out
}

/// Per-cell height-spread separation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZDifference {
    /// Parameters.
    pub params: ZDiffParams,
    /// The obstacle band (`ground.band`): points above it are dropped before binning.
    pub band: Band,
    /// Cell size of the height binning in metres: the grid's resolution.
    pub cell_size: f64,
}

impl Default for ZDifference {
    /// The default parameters and band, binning at the thesis's 0.1 m cells.
    fn default() -> Self {
        ZDifference {
            params: ZDiffParams::default(),
            band: Band::default(),
            cell_size: 0.1,
        }
    }
}

impl ZDifference {
    /// Separator binning at `geometry`'s resolution.
    pub fn for_grid(params: ZDiffParams, band: Band, geometry: &GridGeometry) -> ZDifference {
        ZDifference {
            params,
            band,
            cell_size: geometry.resolution,
        }
    }
}

impl GroundSeparator for ZDifference {
    fn name(&self) -> &'static str {
        "z-difference"
    }

    fn separate(&self, points: &[Point3<f32>], labels: &mut Vec<Label>) {
        let p = &self.params;
        let top = self.band.ground_z + self.band.obstacle_max;
        labels.clear();
        labels.resize(points.len(), Label::Dropped);
        let mut order = Vec::new();
        let cells = cell_height_ranges(points, |i| points[i].z <= top, self.cell_size, &mut order);
        let mut start = 0;
        for c in &cells {
            let label = if c.z_max - c.z_min > p.lambda {
                Label::Obstacle
            } else {
                Label::Ground
            };
            if p.summarize {
                labels[c.top] = label;
            } else {
                for &(_, i) in &order[start..start + c.count] {
                    labels[i as usize] = label;
                }
            }
            start += c.count;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_made_cloud() {
        // Cell A (0.05, 0.05): flat ground; cell B (1.05, 0.05): a pole from 0 to 1 m.
        let pts = vec![
            Point3::new(0.05, 0.05, 0.00),
            Point3::new(0.06, 0.04, 0.02),
            Point3::new(1.05, 0.05, 0.00),
            Point3::new(1.04, 0.05, 0.50),
            Point3::new(1.06, 0.05, 1.00),
            Point3::new(2.05, 0.05, 3.00), // above the band
        ];
        let mut labels = Vec::new();
        let mut all = ZDifference::default();
        all.params.summarize = false;
        all.separate(&pts, &mut labels);
        use Label::*;
        assert_eq!(
            labels,
            vec![Ground, Ground, Obstacle, Obstacle, Obstacle, Dropped]
        );
        ZDifference::default().separate(&pts, &mut labels);
        // One summary point (the highest) per cell.
        assert_eq!(
            labels,
            vec![Dropped, Ground, Dropped, Dropped, Obstacle, Dropped]
        );
    }
}
