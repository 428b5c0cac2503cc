//! What a ground separator is: a labelling of every point, and which one a pipeline uses.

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
    /// [`CubicFilter`](crate::ground::CubicFilter).
    #[default]
    Cubic,
    /// [`ZDifference`](crate::ground::ZDifference).
    ZDifference,
    /// [`RansacPlane`](crate::ground::RansacPlane).
    Ransac,
}
