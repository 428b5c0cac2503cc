//! The scenarios bundled with dsgrid (every file of `scenarios/`, found by the build:
//! [`crate::bundled`]), parsed by name.

use dsgrid_sim::{Scenario, ScenarioError};

/// (name, RON text) of every bundled scenario ([`crate::bundled::SCENARIOS`]).
pub const BUNDLED: &[(&str, &str)] = crate::bundled::SCENARIOS;

/// Parses a bundled scenario by name.
pub fn bundled(name: &str) -> Option<Result<Scenario, ScenarioError>> {
    crate::bundled::find(BUNDLED, name)
        .map(|text| Scenario::from_bytes(text.as_bytes(), &format!("scenarios/{name}.ron")))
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
