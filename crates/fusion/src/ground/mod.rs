//! Ground separation (METHOD.md §2): split a point cloud into ground and obstacle points.
//!
//! Three interchangeable methods behind one trait, [`GroundSeparator`]:
//! - [`CubicFilter`] — static height thresholds in the world frame (thesis default);
//! - [`ZDifference`] — per-cell height spread (thesis Algorithm 2);
//! - [`RansacPlane`] — fit the ground plane and measure heights along its normal, which
//!   compensates a vehicle roll or pitch the pose estimate does not contain (Fig. 4.6).
//!
//! All of them drop points above the obstacle band (default 2 m, the vehicle's height
//! [1.1.3]): overhanging canopies and tree crowns are not obstacles for the vehicle.

mod cubic;
mod ransac;
mod zdiff;

pub use cubic::CubicFilter;
pub use ransac::{Plane, RansacParams, RansacPlane};
pub use zdiff::{cell_height_ranges, CellHeights, ZDiffParams, ZDifference};

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

/// What a ground separator made of one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Label {
    /// Drivable ground.
    Ground,
    /// An obstacle inside the obstacle band.
    Obstacle,
    /// Not used (above the band, or summarised away).
    Dropped,
}

/// A method that labels every point of a cloud (points in the world frame).
pub trait GroundSeparator: Send + Sync {
    /// Short name for tables and plots.
    fn name(&self) -> &'static str;

    /// Writes one label per point into `labels` (cleared first).
    fn separate(&self, points: &[Point3<f32>], labels: &mut Vec<Label>);
}

/// Which separator a pipeline uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum GroundMethod {
    /// [`CubicFilter`].
    #[default]
    Cubic,
    /// [`ZDifference`].
    ZDifference,
    /// [`RansacPlane`].
    Ransac,
}

/// Heights shared by all separators: the obstacle band above the ground.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Band {
    /// World z of the ground level in metres (default 0).
    pub ground_z: f32,
    /// Points lower than this above the ground are ground, metres (default 0.15 [1.1.3]).
    pub ground_max: f32,
    /// Points higher than this above the ground are dropped, metres (default 2.0 [1.1.3]).
    pub obstacle_max: f32,
}

impl Default for Band {
    fn default() -> Self {
        Band {
            ground_z: 0.0,
            ground_max: 0.15,
            obstacle_max: 2.0,
        }
    }
}

impl Band {
    /// Label of a point at height `h` above the ground.
    #[inline]
    pub fn label(&self, h: f32) -> Label {
        if h < self.ground_max {
            Label::Ground
        } else if h <= self.obstacle_max {
            Label::Obstacle
        } else {
            Label::Dropped
        }
    }
}
