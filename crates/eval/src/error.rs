//! The evaluation harness's errors, one enum every module returns.

/// Errors of the evaluation harness.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A figure could not be drawn or written.
    #[error("{path}: cannot draw the figure: {message}")]
    Plot {
        /// The figure file.
        path: String,
        /// The backend's message.
        message: String,
    },
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] dsgrid_sim::OutputError),
    /// A file that could not be written.
    #[error(transparent)]
    Write(#[from] dsgrid_io::temp::WriteError),
    /// A fusion-side error (config, map files).
    #[error(transparent)]
    Fusion(#[from] dsgrid_fusion::FusionError),
    /// A scenario could not be loaded.
    #[error(transparent)]
    Scenario(#[from] dsgrid_sim::ScenarioError),
    /// A run that would exceed a resource budget ([`dsgrid_io::budget`]).
    #[error(transparent)]
    Budget(#[from] dsgrid_io::budget::OverBudget),
    /// A recording file, or a file it names, that cannot be used.
    #[error("{file}: {message}")]
    Recording {
        /// The file.
        file: String,
        /// What is wrong, with its position.
        message: String,
    },
    /// A sweep file whose axes or values cannot be used.
    #[error("{file}: {message}")]
    Sweep {
        /// The sweep file.
        file: String,
        /// What is wrong: the axis, its value, the rule.
        message: String,
    },
    /// An experiment id that does not exist.
    #[error("unknown experiment {id:?}; expected one of {known}")]
    UnknownExperiment {
        /// The id asked for.
        id: String,
        /// Every experiment's id, comma-separated.
        known: String,
    },
    /// A scenario name that is not bundled.
    #[error("no bundled scenario {name:?}; bundled are {bundled}")]
    UnknownScenario {
        /// The name asked for.
        name: String,
        /// Every bundled scenario's name, comma-separated.
        bundled: String,
    },
}
