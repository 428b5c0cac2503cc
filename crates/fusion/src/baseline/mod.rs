//! Baselines the evidential grid is compared with (METHOD.md §3.6), fed from the same
//! ground-separated points.
//!
//! - [`ZDiffDetector`] — thesis Algorithm 2 as an obstacle detector: per frame, a cell whose
//!   points span more than λ in height is OCC, every other cell UNKNOWN; no memory. A path
//!   planner reads its UNKNOWN as empty (thesis 4.1.2), so the evaluation counts it as EMP.
//! - [`LogOddsGrid`] — the Bayesian occupancy grid the thesis recommends for the two-state
//!   static case (ch. 5) but never measured: per scan, each cell with an obstacle point gets
//!   logit(p_hit), each cell the scan reports free logit(p_miss), and the log-odds are
//!   clamped. Defaults are OctoMap's (Hornung et al. 2013): p_hit = 0.7, p_miss = 0.4,
//!   clamping to [0.12, 0.97]. Which cells are free is [`Misses`]: only the cells ground
//!   points land in (the DS model's information), OctoMap's clearing along each beam
//!   ([`beam::cells_before`]), or the DS model's swept free space; [`LogOddsParams::forgetting`]
//!   gives it the DS grid's decay.
//! - [`OctoMapGrid`] — OctoMap itself: the same log-odds on 3-D voxels of the obstacle band,
//!   every beam clearing the voxels it passes through, projected to 2-D. A 2-D grid that
//!   clears along beams ([`Misses::Beams`]) erases what beams pass over; the voxels do not.
//!
//! Files: [`zdiff`] (the detector), [`log_odds`] (the 2-D grid), [`beam`] (the 2-D
//! traversal), [`octomap`] (the voxel band).

pub mod beam;
pub mod log_odds;
pub mod octomap;
pub mod zdiff;

pub use log_odds::{LogOddsGrid, LogOddsParams, Misses};
pub use octomap::OctoMapGrid;
pub use zdiff::{ZDiffDetector, ZDiffDetectorParams};
