//! Tracking a scenario's movers with the HBOF and scoring it: the tracker config of the
//! tracking experiments and of `dsgrid run` ([`config`]), the tracking loop and its
//! per-frame samples ([`track`](mod@track)), every mover of any scenario tracked and scored
//! ([`movers`](mod@movers)), the tracking metrics every experiment and sweep scores with, one definition
//! each ([`metrics`]), the step scenes and their grids ([`step_scene`](mod@step_scene)), and what the
//! tracking figures share ([`common`]).
//!
//! An object's estimate is the weight-averaged velocity of the particles in the cells of its
//! ground-truth footprint (METHOD.md §5); where those cells hold no particle the tracker has
//! not detected motion and the estimate is zero.

pub mod common;
pub mod config;
pub mod metrics;
pub mod movers;
pub mod objects;
pub mod step_scene;
pub mod track;

pub use common::*;
pub use config::*;
pub use metrics::*;
pub use movers::*;
pub use objects::*;
pub use step_scene::*;
pub use track::*;
