//! # dsgrid-eval — experiments, metrics, figures and the report
//!
//! What users run to get numbers. It wires `dsgrid-sim` into `dsgrid-fusion`
//! ([`bridge`]), scores the maps against ground truth ([`truth`], [`metrics`]) and writes
//! each experiment of METHOD.md §5 ([`experiments`]) as a self-describing folder — the resolved
//! config, CSV tables with units in the column names, PNG and SVG figures ([`plot`]), map
//! renderings in the thesis's colours ([`render`]) — and one report ([`report`]) that puts
//! every figure next to the thesis figure it reproduces.
//!
//! Three floors: at the bottom the shared pieces (the bundled files, metrics, truths,
//! figures, the run's bag as an output sink); [`drive`] is the machinery (map a scenario
//! or recording with every algorithm, track it, score it, export it, calibrate); on top
//! [`experiments`] — the thesis's and dsgrid's own, each declaring itself in one file or
//! folder, none importing another — and [`sweep`]. The `dsgrid` program's commands use
//! `drive` and the experiments; the library knows nothing of them.
pub mod bag_sink;
pub mod bridge;
pub mod bundled;
pub mod cost;
pub mod drive;
pub mod dynamic;
mod error;
pub mod experiments;
pub mod metrics;
pub mod output;
pub mod poses;
pub mod scenarios;
pub mod seed_spread;
pub mod sensor_stats;
pub mod sequential;
pub mod simulation;
pub mod sweep;
pub mod truth;
pub mod verdict;

pub mod category_chart;
pub mod claims_csv;
pub(crate) mod legend;
pub mod map_figure;
pub mod plot;
pub mod render;
pub mod report;

pub use error::EvalError;
