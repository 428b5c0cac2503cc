//! # dsgrid-eval — experiments, metrics, figures and the report
//!
//! What users run to get numbers. It wires `dsgrid-sim` into `dsgrid-fusion`
//! ([`bridge`]), scores the maps against ground truth ([`truth`], [`metrics`]) and writes
//! each experiment of METHOD.md §5 ([`experiments`]) as a self-describing folder — the resolved
//! config, CSV tables with units in the column names, PNG and SVG figures ([`plot`]), map
//! renderings in the thesis's colours ([`render`]) — and one report ([`report`]) that puts
//! every figure next to the thesis figure it reproduces.
//!
//! Three layers: [`drive`] is the machinery (map a scenario or recording with every
//! algorithm, track it, score it, export it); [`experiments`] are the thesis's experiments
//! and dsgrid's own, each declaring itself in one file; [`commands`] are `dsgrid run` and
//! `dsgrid calibrate`. Experiments and commands both use `drive`, never each other.
pub mod bridge;
pub mod commands;
pub mod cost;
pub mod drive;
pub mod dynamic;
pub mod experiments;
pub mod metrics;
pub mod output;
pub mod poses;
pub mod scenarios;
pub mod sensor_stats;
pub mod simulation;
pub mod sweep;
pub mod truth;
pub mod verdict;

pub mod plot;
pub mod render;
pub mod report;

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
    #[error("unknown experiment {0:?}; expected one of {list}", list = experiments::ids().join(", "))]
    UnknownExperiment(String),
    /// A scenario name that is not bundled.
    #[error("no bundled scenario {0:?}; bundled are {list}", list = scenarios::BUNDLED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "))]
    UnknownScenario(String),
}
