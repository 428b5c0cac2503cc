//! Errors of the fusion crate: config syntax and rules, map files, reads and writes.

/// Errors of the fusion crate.
#[derive(Debug, thiserror::Error)]
pub enum FusionError {
    /// A config file does not parse.
    #[error(transparent)]
    Syntax(#[from] dsgrid_io::syntax::SyntaxError),
    /// A config value is out of range.
    #[error("{file}: {field}: {message}")]
    Config {
        /// File name.
        file: String,
        /// Field path.
        field: String,
        /// The rule.
        message: String,
    },
    /// A map file is malformed.
    #[error("{path}: {message}")]
    Map {
        /// The file (stem).
        path: String,
        /// What is wrong.
        message: String,
    },
    /// An input file could not be read (missing, not a regular file, over the input cap).
    #[error("{0}")]
    Read(#[from] dsgrid_io::read::ReadError),
    /// A file that could not be written.
    #[error(transparent)]
    Write(#[from] dsgrid_io::temp::WriteError),
    /// An I/O error on a named path.
    #[error("{path}: {cause}")]
    Io {
        /// The path.
        path: String,
        /// The operating-system error.
        cause: std::io::Error,
    },
}
