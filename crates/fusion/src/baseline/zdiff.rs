//! The thesis's Algorithm 2 as a memoryless obstacle detector (METHOD.md §3.6).

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::error::FusionError;
use crate::grid::GridGeometry;
use crate::ground::{cell_height_ranges, Band};
use crate::rules::{Rules, Validate, MAX_STEP_M};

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

impl Validate for ZDiffDetectorParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        r.height_up_to(self.lambda, MAX_STEP_M, &format!("{field}.lambda"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
