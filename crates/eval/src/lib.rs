//! # dsgrid-eval — experiments, metrics and reports
//!
//! What users run to get numbers: it wires `dsgrid-sim` into `dsgrid-fusion`, compares with
//! ground truth and writes CSV tables and figures. So far it holds the bundled scenarios and
//! the simulation summary that `dsgrid reproduce` writes; the experiments of SPEC §5 follow.

pub mod bridge;
pub mod scenarios;
pub mod simulation;
