//! Loading a scenario: read (through the capped input reader), parse, validate. Kept apart
//! from the schema (`scenario.rs`) so the schema depends on nothing and validation, which
//! compiles a `Simulator` to check geometry over the run, sits above both.

use std::path::Path;

use crate::error::ScenarioError;
use crate::scenario::Scenario;
use crate::validate;

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let bytes = dsgrid_io::read::input_bytes(path).map_err(ScenarioError::Read)?;
        Scenario::from_bytes(&bytes, &path.display().to_string())
    }

    /// Parses and validates scenario text; `file` names the source in error messages.
    pub fn from_bytes(bytes: &[u8], file: &str) -> Result<Scenario, ScenarioError> {
        let text = std::str::from_utf8(bytes).map_err(|e| ScenarioError::NotText {
            file: file.to_string(),
            byte: e.valid_up_to(),
        })?;
        let text = dsgrid_io::read::without_bom(text);
        if text.trim().is_empty() {
            return Err(ScenarioError::Empty {
                file: file.to_string(),
            });
        }
        let scenario: Scenario = dsgrid_io::syntax::parse_ron(text, file)?;
        let errors = validate::validate(&scenario);
        if errors.is_empty() {
            Ok(scenario)
        } else {
            Err(ScenarioError::Invalid {
                file: file.to_string(),
                errors,
            })
        }
    }
}
