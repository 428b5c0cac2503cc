//! The commands of the `dsgrid` program that go beyond the experiments: `dsgrid run` on a
//! scenario ([`run`], with its ROS 2 bag, [`run_bag`]) or on a recording ([`recording`]),
//! and `dsgrid calibrate` ([`calibrate`]). They drive the same machinery as the experiments
//! ([`crate::drive`]).

pub mod calibrate;
pub mod recording;
pub mod run;
pub mod run_bag;
