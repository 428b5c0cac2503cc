//! Baselines the evidential grid is compared with (SPEC §3.6), fed from the same
//! ground-separated points.
//!
//! - [`ZDiffDetector`] — thesis Algorithm 2 as an obstacle detector: per frame, a cell whose
//!   points span more than λ in height is OCC, every other cell UNKNOWN; no memory. A path
//!   planner reads its UNKNOWN as empty (thesis 4.1.2), so the evaluation counts it as EMP.
//! - [`LogOddsGrid`] — the Bayesian occupancy grid the thesis recommends for the two-state
//!   static case (ch. 5) but never measured: per scan, each cell with an obstacle point gets
//!   logit(p_hit), each cell with only ground points logit(p_miss), and the log-odds are
//!   clamped. Defaults are OctoMap's (Hornung et al. 2013): p_hit = 0.7, p_miss = 0.4,
//!   clamping to [0.12, 0.97].

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::grid::GridGeometry;
use crate::ground::{cell_height_ranges, Band, Label};
use crate::mass::CellState;

/// Parameters of the [`ZDiffDetector`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZDiffDetectorParams {
    /// Height-spread threshold λ in metres (default 0.15; the thesis gives no value).
    pub lambda: f32,
}

impl Default for ZDiffDetectorParams {
    fn default() -> Self {
        ZDiffDetectorParams { lambda: 0.15 }
    }
}

/// Algorithm 2 as a memoryless obstacle detector.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ZDiffDetector {
    /// Parameters.
    pub params: ZDiffDetectorParams,
    /// The obstacle band (`ground.band`): points above it are ignored.
    pub band: Band,
}

impl ZDiffDetector {
    /// Row-major indices of the OCC cells of one frame (all clouds of the frame together),
    /// sorted and unique. Every other cell is UNKNOWN.
    pub fn detect(&self, clouds: &[&[Point3<f32>]], geometry: &GridGeometry) -> Vec<u32> {
        let points: Vec<Point3<f32>> = clouds.iter().flat_map(|c| c.iter().copied()).collect();
        let top = self.band.ground_z + self.band.obstacle_max;
        // Bin on the grid's own cells: shift to the grid origin so keys are cell indices.
        let shifted: Vec<Point3<f32>> = points
            .iter()
            .map(|p| {
                Point3::new(
                    (f64::from(p.x) - geometry.origin_x) as f32,
                    (f64::from(p.y) - geometry.origin_y) as f32,
                    p.z,
                )
            })
            .collect();
        let mut order = Vec::new();
        let cells = cell_height_ranges(
            &shifted,
            |i| shifted[i].z <= top,
            geometry.resolution,
            &mut order,
        );
        let mut out: Vec<u32> = cells
            .iter()
            .filter(|c| c.z_max - c.z_min > self.params.lambda)
            .filter_map(|c| {
                let p = &points[c.top];
                geometry
                    .index_of(f64::from(p.x), f64::from(p.y))
                    .map(|i| i as u32)
            })
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Parameters of the [`LogOddsGrid`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogOddsParams {
    /// P(occupied | obstacle point in the cell) (default 0.7, OctoMap).
    pub p_hit: f64,
    /// P(occupied | only ground points in the cell) (default 0.4, OctoMap).
    pub p_miss: f64,
    /// Lower clamping probability (default 0.12, OctoMap).
    pub p_min: f64,
    /// Upper clamping probability (default 0.97, OctoMap).
    pub p_max: f64,
}

impl Default for LogOddsParams {
    fn default() -> Self {
        LogOddsParams {
            p_hit: 0.7,
            p_miss: 0.4,
            p_min: 0.12,
            p_max: 0.97,
        }
    }
}

fn logit(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// A dense Bayesian log-odds occupancy grid (4 bytes per cell).
#[derive(Debug, Clone)]
pub struct LogOddsGrid {
    geometry: GridGeometry,
    log_odds: Vec<f32>,
    observed: Vec<bool>,
    hit: f32,
    miss: f32,
    min: f32,
    max: f32,
}

impl LogOddsGrid {
    /// An unobserved grid.
    pub fn new(geometry: GridGeometry, params: LogOddsParams) -> LogOddsGrid {
        LogOddsGrid {
            geometry,
            log_odds: vec![0.0; geometry.len()],
            observed: vec![false; geometry.len()],
            hit: logit(params.p_hit) as f32,
            miss: logit(params.p_miss) as f32,
            min: logit(params.p_min) as f32,
            max: logit(params.p_max) as f32,
        }
    }

    /// The geometry.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Integrates one labelled scan: every cell is updated once, hit before miss.
    pub fn update(&mut self, points: &[Point3<f32>], labels: &[Label]) {
        let mut cells: Vec<(u32, bool)> = points
            .iter()
            .zip(labels)
            .filter(|(_, l)| **l != Label::Dropped)
            .filter_map(|(p, l)| {
                self.geometry
                    .index_of(f64::from(p.x), f64::from(p.y))
                    .map(|i| (i as u32, *l == Label::Obstacle))
            })
            .collect();
        // Sort hits after misses within a cell, then keep the last entry per cell.
        cells.sort_unstable();
        for (k, &(cell, hit)) in cells.iter().enumerate() {
            if cells.get(k + 1).is_some_and(|n| n.0 == cell) {
                continue;
            }
            let c = cell as usize;
            let l = &mut self.log_odds[c];
            *l = (*l + if hit { self.hit } else { self.miss }).clamp(self.min, self.max);
            self.observed[c] = true;
        }
    }

    /// Occupancy probability of a cell (0.5 when never observed).
    pub fn probability(&self, index: usize) -> f64 {
        1.0 - 1.0 / (1.0 + f64::from(self.log_odds[index]).exp())
    }

    /// State: UNK if never observed, OCC if p > 0.5, EMP if p < 0.5, UNK at exactly 0.5.
    pub fn state(&self, index: usize) -> CellState {
        let l = self.log_odds[index];
        if !self.observed[index] || l == 0.0 {
            CellState::Unknown
        } else if l > 0.0 {
            CellState::Occupied
        } else {
            CellState::Empty
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_odds_clamps_at_the_configured_probabilities() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 1.0,
            width: 2,
            height: 1,
        };
        let mut grid = LogOddsGrid::new(g, LogOddsParams::default());
        let pts = [Point3::new(0.5f32, 0.5, 0.5), Point3::new(1.5, 0.5, 0.0)];
        let labels = [Label::Obstacle, Label::Ground];
        assert_eq!(grid.state(0), CellState::Unknown);
        grid.update(&pts, &labels);
        assert!((grid.probability(0) - 0.7).abs() < 1e-6);
        assert!((grid.probability(1) - 0.4).abs() < 1e-6);
        for _ in 0..50 {
            grid.update(&pts, &labels);
        }
        assert!((grid.probability(0) - 0.97).abs() < 1e-6);
        assert!((grid.probability(1) - 0.12).abs() < 1e-6);
        assert_eq!(
            (grid.state(0), grid.state(1)),
            (CellState::Occupied, CellState::Empty)
        );
        // Back from the upper clamp: one miss lowers by |logit(0.4)|.
        grid.update(&pts[..1], &[Label::Ground]);
        let expected = 1.0 - 1.0 / (1.0 + (logit(0.97) + logit(0.4)).exp());
        assert!((grid.probability(0) - expected).abs() < 1e-6);
        // A hit and a miss in one cell in one scan: the hit wins, applied once.
        let mut g2 = LogOddsGrid::new(g, LogOddsParams::default());
        g2.update(&[pts[0], pts[0]], &[Label::Ground, Label::Obstacle]);
        assert!((g2.probability(0) - 0.7).abs() < 1e-6);
    }

    #[test]
    fn zdiff_detector_marks_tall_cells_only() {
        let g = GridGeometry {
            origin_x: -1.0,
            origin_y: -1.0,
            resolution: 0.5,
            width: 4,
            height: 4,
        };
        let pole = [Point3::new(0.2f32, 0.2, 0.0), Point3::new(0.3, 0.1, 1.0)];
        let flat = [
            Point3::new(-0.8f32, -0.8, 0.0),
            Point3::new(-0.7, -0.9, 0.05),
        ];
        let occ = ZDiffDetector::default().detect(&[&pole, &flat], &g);
        assert_eq!(occ, vec![g.index_of(0.2, 0.2).unwrap() as u32]);
    }
}
