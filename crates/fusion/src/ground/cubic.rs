//! The cubic filter: ground below 0.15 m, obstacles from 0.15 m to 2 m, world heights.

use nalgebra::Point3;

use super::band::Band;
use super::separator::{GroundSeparator, Label};

/// Static height thresholds in the world frame (METHOD.md §2). Fast, and wrong whenever the
/// pose used to transform the points lacks the vehicle's roll or pitch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CubicFilter {
    /// The obstacle band (`ground.band`), in world heights.
    pub band: Band,
}

impl GroundSeparator for CubicFilter {
    fn name(&self) -> &'static str {
        "cubic"
    }

    fn separate(&self, points: &[Point3<f32>], labels: &mut Vec<Label>) {
        let band = self.band;
        labels.clear();
        labels.extend(points.iter().map(|p| band.label(p.z - band.ground_z)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_made_cloud() {
        let pts = [
            Point3::new(1.0, 0.0, -0.05),
            Point3::new(1.0, 0.0, 0.149),
            Point3::new(1.0, 0.0, 0.15),
            Point3::new(1.0, 0.0, 2.0),
            Point3::new(1.0, 0.0, 2.01),
        ];
        let mut labels = Vec::new();
        CubicFilter::default().separate(&pts, &mut labels);
        use Label::*;
        assert_eq!(labels, vec![Ground, Ground, Obstacle, Obstacle, Dropped]);
    }
}
