//! Semantic rules of a scenario, checked once when it is loaded.
//!
//! Every violation is reported with its field path (`sensors[1].rotation_hz`) and the rule;
//! all violations are collected, not just the first. Numbers must be finite and inside
//! physically sensible bounds, so nothing downstream can overflow into infinities or NaN.

mod checker;
mod ego;
mod geometry;
mod scene;
mod sensors;

pub use checker::{MAX_COORDINATE_M, MAX_DURATION_S, MAX_SIZE_M, MAX_SPEED_MPS};
pub use geometry::GEOMETRY_SAMPLES;

use crate::error::FieldError;
use crate::scenario::Scenario;
use checker::Checker;

/// All rule violations of a parsed scenario (empty when it is valid), in the order of its
/// sections: the scenario and its world, the movers, the ego's motion, the sensors, the
/// names, the ego vehicle, then where things are.
pub fn validate(s: &Scenario) -> Vec<FieldError> {
    let mut c = Checker { errors: Vec::new() };
    let objects_ok = scene::world(&mut c, s);
    let movers_ok = scene::movers(&mut c, s);
    let ego_ok = ego::motion(&mut c, s);
    let sensors_ok = sensors::sensors(&mut c, s);
    scene::unique_names(&mut c, s);
    if c.errors.is_empty() && s.frame_count() == 0 {
        c.fail(
            "duration",
            format!(
                "expected at least one revolution ({} s), found {} s",
                1.0 / s.rotation_hz(),
                s.duration
            ),
        );
    }
    ego::vehicle(&mut c, s);
    // Geometric rules need every number to be sane first: a field that failed its own
    // rule is not used by a later one.
    if c.errors.is_empty() && objects_ok {
        geometry::geometry(&mut c, s, &movers_ok, ego_ok && sensors_ok);
    }
    c.errors
}
