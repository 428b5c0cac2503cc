//! The machinery every command and experiment drives: map a scenario with every algorithm,
//! score it against the truths and export it ([`mapping`]), with DS against Bayes one
//! change at a time alongside ([`ablation`]); track its movers and score the estimates
//! ([`tracking`]); read, map and write a recording ([`recording`]); calibrate two sensors
//! ([`calibrate`]). It sits below the experiments and the `dsgrid` program's commands:
//! neither depends on the other, and no experiment on another.

pub mod ablation;
pub mod aliasing;
pub mod calibrate;
pub mod mapping;
pub mod recording;
pub mod tracking;
