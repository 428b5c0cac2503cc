//! The scenarios bundled with dsgrid, one per experiment of METHOD.md §5 (the files in
//! `scenarios/`, compiled into the program so `dsgrid reproduce` runs from anywhere).

use dsgrid_sim::{Scenario, ScenarioError};

/// (name, RON text) of every bundled scenario.
pub const BUNDLED: &[(&str, &str)] = &[
    (
        "urban_static",
        include_str!("../../../scenarios/urban_static.ron"),
    ),
    (
        "roll_turn",
        include_str!("../../../scenarios/roll_turn.ron"),
    ),
    (
        "moving_box",
        include_str!("../../../scenarios/moving_box.ron"),
    ),
    (
        "pedestrians",
        include_str!("../../../scenarios/pedestrians.ron"),
    ),
    (
        "step_response",
        include_str!("../../../scenarios/step_response.ron"),
    ),
    ("crossing", include_str!("../../../scenarios/crossing.ron")),
    ("traffic", include_str!("../../../scenarios/traffic.ron")),
    (
        "pose_error",
        include_str!("../../../scenarios/pose_error.ron"),
    ),
    (
        "calibration",
        include_str!("../../../scenarios/calibration.ron"),
    ),
    (
        "sim_to_real",
        include_str!("../../../scenarios/sim_to_real.ron"),
    ),
];

/// Parses a bundled scenario by name.
pub fn bundled(name: &str) -> Option<Result<Scenario, ScenarioError>> {
    BUNDLED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, text)| Scenario::from_bytes(text.as_bytes(), &format!("scenarios/{n}.ron")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bundled_scenario_is_valid() {
        for (name, _) in BUNDLED {
            let s = bundled(name).unwrap().unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(&s.name, name);
            assert!(s.frame_count() > 0);
        }
    }
}
