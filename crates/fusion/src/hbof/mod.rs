//! Hybrid Bayesian Occupancy Filter (HBOF) with continuous velocity particles (thesis ch. 3,
//! METHOD.md §4): association-free tracking of dynamic objects at the cell level.
//!
//! **The concept.** Every cell holds a static part — P(occupied, v = 0) and P(empty, v = 0)
//! — and a set of velocity particles whose weights add up to P(occupied, v ≠ 0). Particles
//! carry mass from cell to cell as they move; measurements confirm or refute the cells they
//! land in; a conflict between a free prior and an occupied measurement (K_App, Eq. 3.2) is
//! the sign that something moved in, and becomes new particles of unknown velocity. A fixed
//! total of N particles is redrawn every cycle, concentrated where the dynamic mass is, so
//! the cost per cycle is constant. No object is ever segmented or associated: velocities
//! are per cell, and [`crate::cluster`] groups dynamic cells into objects afterwards.
//!
//! [`Tracker::step`](crate::tracker::Tracker::step) of [`Hbof`] reads as thesis Algorithm 1. Particles are stored struct-of-arrays and
//! grouped by cell every cycle with a counting sort; cells are processed in parallel, and
//! every random draw comes from a stream identified by (seed, cycle, cell or block), so
//! results are identical for any number of threads.
//!
//! **The moving grid.** [`Tracker::follow`](crate::tracker::Tracker::follow) moves the grid with the vehicle by whole cells
//! ([`crate::window`]): the grid stays axis-aligned in the world, the per-cell state (the
//! static part, the particle ranges) lives in ring-buffer slots, so a shift copies nothing,
//! and the particles keep their world positions. Cells that enter are unknown (½, ½) and
//! the particles of the cells that leave lose their weight at once and their place at the
//! next cycle's reallocation. Before the first shift every slot is its cell's index.
//!
//! **Limitations.** The measurement likelihood comes from the evidential measurement through the plausibility
//! (METHOD.md §4, a choice), not from a dedicated sensor model.

mod cross_punish;
mod cycle;
mod draw;
pub(crate) mod motion;
mod params;
mod state;
#[cfg(test)]
mod tests;
mod update;
#[cfg(test)]
mod window_tests;

pub use crate::particles::Particles;
pub use params::{HbofParams, PunishMode};
pub use state::{Hbof, StepStats, StepTimings};

pub use cross_punish::{
    apply_gammas, collision_time, exhaustive_gamma, exhaustive_gammas, gamma, hashed_gammas,
    punish, PunishStats,
};
pub use update::{update_cell, CellUpdate};
