//! The dynamic experiments of METHOD.md §5 (thesis §4.3): HBOF velocity tracking on simulated
//! movers against their ground-truth velocity.
//!
//! - `moving_box` (Fig. 4.7): tracked vx, vy of a 0.5 m box against its sine/cosine
//!   references, RMSE over the run and outside the zero-crossing windows;
//! - `pedestrians` (Fig. 4.8–4.10): speed and heading of three pedestrians, map renderings
//!   with per-cell and clustered velocity arrows;
//! - `step_response` (Fig. 4.11): Monte-Carlo runs with and without cross-punishment, the
//!   RMS error and the run-to-run spread of the estimate over time, convergence times;
//! - `particle_sweep`: velocity error and cycle time against the particle count N;
//! - `dynamic_comparison` (§5.4): the HBOF without and with cross-punishment against the
//!   DS-DOGM — RMSE, lag, convergence, dynamic-cell classification, NEES, cycle time.
//!
//! An object's estimate is the weight-averaged velocity of the particles in the cells of its
//! ground-truth footprint (METHOD.md §5); where those cells hold no particle the tracker has not
//! detected motion and the estimate is zero. The tracker's measurement comes from the DS
//! sensor model with beam-swept free space on (see `FreeSpaceParams`): with ground-point
//! free evidence alone most cells stay unmeasured and wrong velocities are never refuted.

// One module per file of this folder, found by the build (`build.rs`).
include!(concat!(env!("OUT_DIR"), "/tracking_experiments.rs"));

pub use dynamic_comparison::{convergence_text, Case, Counts, Row, CAR, SCORED_FROM_S, TRACKERS};
pub use moving_box::*;
pub use particle_sweep::*;
pub use pedestrians::*;
pub use step_response::*;
