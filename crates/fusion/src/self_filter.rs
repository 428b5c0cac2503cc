//! The self-filter: a LiDAR on a vehicle sees parts of that vehicle — its roof, bonnet,
//! mirrors. Those returns are not the world, and left in they are obstacles that drive
//! along. The filter drops every return closer to its laser origin than `min_range`, the
//! way drivers and recording tools mask a vehicle (a minimum range around the sensor), before
//! ground separation, so every algorithm sees the same points.

use crate::error::FusionError;
use crate::rules::{Rules, Validate};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};

/// Returns closer to their origin than `min_range` are dropped (default 0: none).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SelfFilter {
    /// Smallest range kept, metres (0–50; default 0: the filter is off).
    #[serde(alias = "min_range")]
    pub min_range_m: f64,
}

impl SelfFilter {
    /// Whether the filter drops nothing.
    pub fn is_off(&self) -> bool {
        self.min_range_m <= 0.0
    }

    /// The points of a scan (and their origins: one per point, or one for all) that are at
    /// least `min_range` from their origin, into `points_out` and `origins_out` (cleared
    /// first; one origin for all stays one).
    pub fn apply(
        &self,
        points: &[Point3<f32>],
        origins: &[Point3<f32>],
        points_out: &mut Vec<Point3<f32>>,
        origins_out: &mut Vec<Point3<f32>>,
    ) {
        points_out.clear();
        origins_out.clear();
        let per_point = origins.len() == points.len() && points.len() != 1;
        let min2 = (self.min_range_m * self.min_range_m) as f32;
        for (i, p) in points.iter().enumerate() {
            let o = if per_point { &origins[i] } else { &origins[0] };
            if (p - o).norm_squared() >= min2 {
                points_out.push(*p);
                if per_point {
                    origins_out.push(*o);
                }
            }
        }
        if !per_point {
            origins_out.extend(origins.first());
        }
    }
}

impl Validate for SelfFilter {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        r.check(
            (0.0..=50.0).contains(&self.min_range_m),
            &format!("{field}.min_range_m"),
            "a range in [0, 50] m",
            self.min_range_m,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_the_returns_within_range_of_their_origin() {
        let f = SelfFilter { min_range_m: 2.0 };
        let points = [
            Point3::new(1.0f32, 0.5, 1.5),
            Point3::new(2.5, 0.0, 1.9),
            Point3::new(0.0, 1.99, 1.9),
            Point3::new(0.0, 2.0, 1.9),
        ];
        let one = [Point3::new(0.0f32, 0.0, 1.9)];
        let (mut p, mut o) = (Vec::new(), Vec::new());
        f.apply(&points, &one, &mut p, &mut o);
        assert_eq!(p, vec![points[1], points[3]]);
        assert_eq!(o, one.to_vec());
        // Per-point origins travel with their points.
        let origins = [one[0], one[0], Point3::new(0.0, 5.0, 1.9), one[0]];
        f.apply(&points, &origins, &mut p, &mut o);
        assert_eq!(p, vec![points[1], points[2], points[3]]);
        assert_eq!(o, vec![origins[1], origins[2], origins[3]]);
        // Off: everything stays.
        let off = SelfFilter::default();
        assert!(off.is_off() && !f.is_off());
        off.apply(&points, &one, &mut p, &mut o);
        assert_eq!(p, points.to_vec());
    }
}
