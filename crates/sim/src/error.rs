//! Errors of the simulator crate: scenario loading and output writing.

use std::fmt;

/// One violated rule of a scenario, located by its field path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    /// Path of the offending field, e.g. `sensors[1].rotation_hz`.
    pub path: String,
    /// The rule that is violated, phrased as what was expected.
    pub rule: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.rule)
    }
}

/// Why a scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read (missing, not a regular file, over the input cap).
    #[error("{0}")]
    Read(dsgrid_io::read::ReadError),
    /// The file is not UTF-8 text.
    #[error("{file}: not a text file (invalid UTF-8 at byte {byte}); expected a RON scenario")]
    NotText {
        /// File name.
        file: String,
        /// Offset of the first invalid byte.
        byte: usize,
    },
    /// The file is empty.
    #[error("{file}: empty file; expected a RON scenario `Scenario(name: ..., ...)`")]
    Empty {
        /// File name.
        file: String,
    },
    /// The RON text does not parse into the schema.
    #[error(transparent)]
    Syntax(#[from] dsgrid_io::syntax::SyntaxError),
    /// The scenario parses but breaks one or more rules.
    #[error("{file}: invalid scenario:\n{}", list(errors))]
    Invalid {
        /// File name.
        file: String,
        /// Every violated rule.
        errors: Vec<FieldError>,
    },
}

fn list(errors: &[FieldError]) -> String {
    errors
        .iter()
        .map(|e| format!("  - {e}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Errors while writing simulator output files.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file that could not be written.
    #[error(transparent)]
    Write(#[from] dsgrid_io::temp::WriteError),
    /// An I/O error on a named path.
    #[error("{path}: {cause}")]
    Io {
        /// The path being written or read.
        path: String,
        /// The operating-system error.
        cause: std::io::Error,
    },
    /// An input file could not be read (missing, not a regular file, over the input cap).
    #[error("{0}")]
    Read(dsgrid_io::read::ReadError),
    /// A PCD file that does not follow the format.
    #[error("{path}: malformed PCD: {message}")]
    Pcd {
        /// The file.
        path: String,
        /// What was wrong.
        message: String,
    },
}
