//! Dempster–Shafer dynamic occupancy grid (DS-DOGM, Nuss et al. 2018) with a static layer:
//! per cell a static occupied mass and a free mass kept as grid state, and a particle filter
//! whose particles carry only the *moving* occupied mass, all combined with each
//! measurement on the frame {static, dynamic, free}.
//!
//! **The concept.** Every cell holds DS masses m(O) = S + ρ_p + ρ_b (static, persistent
//! dynamic, new-born dynamic), m(F) and m(Ω). A cycle:
//!
//! 1. *predict* — each particle moves with its velocity and gains Gaussian noise on
//!    position and velocity; its weight is multiplied by the persistence probability p_S.
//!    A cell's predicted dynamic mass is the weight of the particles that landed in it
//!    (capped at 1); its static and free masses are the old ones discounted by β₀^dt and
//!    α₀^dt, each no more than what the others leave;
//! 2. *update* — the measurement's occupied mass supports {static, dynamic}, its free mass
//!    {free} (METHOD.md §4.1 has the equations): occupied evidence where free space was
//!    predicted (the *appearing conflict*, the HBOF's K_App) is dynamic mass — raising the
//!    particles that predicted the cell, the rest new-born; occupied evidence on the
//!    unknown is shared between the particles and the static mass in proportion to their
//!    predicted masses, so a cell seen for the first time is static until a conflict shows
//!    motion; free evidence on occupied mass is normalised away as Dempster's rule does;
//! 3. *weigh* — a cell's persistent particles are rescaled to sum to ρ_p: the filter learns
//!    velocity from *which cells* particles land in, not from a likelihood within a cell;
//! 4. *statistics* — per cell, the weighted mean and covariance of the persistent
//!    particles' velocities ([`crate::tracker::Tracker::moving_cells`]); which cells are
//!    dynamic is the one labelling rule's ([`crate::label`]), not the filter's;
//! 5. *birth and resample* — `newborn_particles` births are spread over the cells by ρ_b
//!    (position uniform in the cell, velocity N(0, σ_B²) per axis), and the joint set of
//!    persistent and new-born particles is resampled to `particles` equally weighted ones.
//!
//! **The paper's filter** (`static_layer: false`): no static mass; the particles carry all
//! occupied mass, walls included (tracked by particles of near-zero velocity), and the
//! posterior occupied mass is split into persistent and new-born by the birth probability
//! p_B applied to the part the prediction did not explain,
//! ρ_b = m(O)·p_B(1 − m_pred)/(m_pred + p_B(1 − m_pred)) — births wherever occupied mass is
//! not explained, a wall seen for the first time too. Driving through traffic that calls
//! several per cent of the structure's cells dynamic (particles sliding along a wall keep
//! landing in occupied cells); the static layer is dsgrid's answer, METHOD.md §4.1.
//!
//! **One weight for all.** Resampling leaves every particle with the same weight W/ν, and
//! prediction multiplies each by the same p_S, so the particles store only their motion and
//! the tracker one weight ([`Dogm::particle_weight`]): a cell's predicted mass is its
//! particle count times p_S times that weight, its persistent particles share ρ_p equally
//! (the rescaling of step 4 is one number per cell), their moments in step 5 are plain
//! ones, and step 6 draws them by index. This is the same filter as per-particle weights,
//! with fewer passes over the particles (the sort moves four arrays, not six).
//!
//! **Determinism.** Every random draw comes from a stream identified by (seed, purpose,
//! cycle, block or cell); sums are taken in cell order; results are bit-identical for any
//! number of threads.
//!
//! **Choices where the sources differ** (the paper, and TheCodez's open CUDA implementation
//! at commit b30864c): work in metres and m/s (the CUDA code works in cells); the process
//! noise is per cycle, not scaled by dt (as the CUDA code); new-born and initial particles
//! are placed uniformly in their cell (as the paper; the code puts them at the centre);
//! births are allocated and particles resampled *systematically* (one uniform offset per
//! cycle: lower variance than the code's multinomial draw, same expectation); a particle
//! leaving the grid is dropped at once rather than kept with weight zero until resampling.
//! **The moving grid.** [`Tracker::follow`](crate::tracker::Tracker::follow) moves the grid with the vehicle by whole cells
//! ([`crate::window`]): the grid stays axis-aligned in the world, the per-cell state lives in
//! a ring buffer (a shift copies nothing; the cells that enter are cleared to vacuous),
//! particles keep their world positions (those that leave are dropped at the next cycle),
//! and every index the tracker takes or gives is a cell of [`Tracker::geometry`](crate::tracker::Tracker::geometry), the
//! window now.
//!
//! **Young cells** (a departure from the paper and the CUDA code, for the paper's filter
//! only: with the static layer a newly seen cell is static anyway). A cell that entered the
//! moving grid is *young* for [`DogmParams::young_cycles`] cycles from its first
//! measurement since: in that cycle the particles predicted into it carry no weight (the
//! cell had no state for them to explain), and while young the occupied mass the
//! prediction does not explain is all new-born (p_B = 1). Without this, nothing flows into
//! the edge of the measured from the unmeasured side, so the few particles that reach it
//! are raised cycle after cycle; those that stay at the edge longest move with it, and as
//! the edge moves with the vehicle — the grid's leading edge, or the sensor's range ahead
//! — a wall along the drive takes the vehicle's velocity (along its own length its motion
//! is unobservable). On a 0.6 m wall beside a 20 m grid following at 10 m/s, 11,460 of the
//! wall's 12,000 cell-frames are dynamic without young cells and 37 with them; measured only
//! 7 m around the vehicle (7,600 wall cell-frames measured), 8,781 against 28 (test
//! `structure_along_the_drive_stays_static_while_the_grid_follows`). Cells of the first
//! grid are never young, so a grid that stands still is the paper's filter. (Making every
//! cell young after its masses were vacuous — an object's own occluded inside too — stops
//! the filter following a car that moves into it.)

mod cycle;
mod layer;
mod params;
mod predict;
mod resample;
mod state;
mod update;

pub use params::DogmParams;
pub use state::{Dogm, DogmStats, DogmTimings, OccupiedCell};

#[cfg(test)]
mod layer_tests;
#[cfg(test)]
mod tests;
