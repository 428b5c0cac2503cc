//! The obstacle band every separator shares, and its range rules.

use serde::{Deserialize, Serialize};

use super::separator::Label;
use crate::error::FusionError;
use crate::rules::{Rules, Validate, MAX_BAND_M, MAX_COORDINATE_M};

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

impl Validate for Band {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let b = self;
        r.check(
            b.ground_z.is_finite() && f64::from(b.ground_z.abs()) <= MAX_COORDINATE_M,
            &format!("{field}.ground_z"),
            "a finite coordinate within ±10⁶ m",
            b.ground_z,
        )?;
        r.check(
            (0.0..MAX_BAND_M).contains(&b.ground_max),
            &format!("{field}.ground_max"),
            &format!("a height in [0, {MAX_BAND_M}) m above the ground"),
            b.ground_max,
        )?;
        r.check(
            b.obstacle_max > b.ground_max && b.obstacle_max <= MAX_BAND_M,
            &format!("{field}.obstacle_max"),
            &format!(
                "a height above ground_max = {} and at most {MAX_BAND_M} m",
                dsgrid_io::num::readable32(b.ground_max)
            ),
            b.obstacle_max,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The band's obstacle limit must lie above its ground limit: equal is refused.
    #[test]
    fn the_obstacle_limit_lies_above_the_ground_limit() {
        let r = Rules { file: "b.ron" };
        let band = |ground_max: f32, obstacle_max: f32| Band {
            ground_z: 0.0,
            ground_max,
            obstacle_max,
        };
        assert!(r.component(&band(0.15, 2.0), "band").is_ok());
        assert!(r.component(&band(0.15, MAX_BAND_M), "band").is_ok());
        for (g, o) in [(0.5, 0.5), (0.5, 0.4), (0.15, MAX_BAND_M + 1.0)] {
            let e = r.component(&band(g, o), "band").unwrap_err().to_string();
            assert!(e.contains("band.obstacle_max"), "{e}");
        }
        assert_eq!(band(0.15, 2.0).label(0.1), Label::Ground);
        assert_eq!(band(0.15, 2.0).label(1.0), Label::Obstacle);
        assert_eq!(band(0.15, 2.0).label(2.5), Label::Dropped);
    }
}
