//! The interface every cell-level tracker offers: what it takes each cycle and what it
//! tells about the cells, apart from any implementation.
//!
//! **The concept.** A cell-level (association-free) tracker keeps, per cell of a fixed
//! grid, how likely the cell is occupied by something static, free, or occupied by
//! something moving — and for the moving part a velocity distribution. Each cycle it takes
//! the frame's evidential measurement (a Dempster–Shafer mass per measured cell) with the
//! static grid's prior at the same cells, predicts its moving mass forward by the time
//! since the last cycle, and updates. No object is ever segmented: velocities are per cell,
//! and [`crate::cluster`] groups dynamic cells into objects afterwards.
//!
//! What every tracker answers, through [`Tracker`]:
//! - per cell, the static part (P(occupied, v = 0), P(empty, v = 0)) and the dynamic mass
//!   P(occupied, v ≠ 0);
//! - per cell, the velocity estimate with its covariance ([`CellVelocity`]), and the pooled
//!   estimate over a set of cells (a mover's footprint);
//! - every cell where it holds moving mass with a velocity ([`Tracker::moving_cells`]);
//!   which of them are dynamic is decided outside the trackers, by one rule for all
//!   (`dsgrid_fusion::label`, which builds on this interface).
//!
//! What only one tracker has (the HBOF's particles and cross-punishment statistics) is
//! reached by downcasting [`Tracker::as_any`]; the interface names no implementation.
//! Which tracker to build, and building it, is [`crate::trackers`]'s.
//!
//! Implementations: [`crate::hbof::Hbof`], the Hybrid Bayesian Occupancy Filter of the
//! thesis, and [`crate::dogm::Dogm`], the Dempster–Shafer dynamic occupancy grid of Nuss et
//! al. (2018) with a static layer (per-cell static and free mass beside particles that carry
//! only moving mass). Code that drives a tracker (the evaluation's mapping, clustering,
//! bags and recordings) holds a `Box<dyn Tracker>` and works with any of them.

use crate::cell_mass::CellMass;
use crate::grid::GridGeometry;
use crate::mass::Mass;

/// Velocity estimate of one dynamic cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellVelocity {
    /// Row-major cell index.
    pub index: u32,
    /// The tracker's moving occupied mass in the cell, P(occupied, v ≠ 0) (the HBOF's
    /// dynamic occupancy, the DS-DOGM's persistent dynamic mass ρ_p).
    pub dynamic_mass: f64,
    /// Weighted mean velocity (vx, vy), m/s.
    pub mean: [f64; 2],
    /// Weighted covariance [[xx, xy], [xy, yy]], (m/s)².
    pub covariance: [[f64; 2]; 2],
}

/// One cycle's input: the evidential measurement and the grid's prior at the same cells.
#[derive(Debug, Clone, Copy)]
pub struct TrackerInput<'a> {
    /// The frame's measurement, sorted by cell, one entry per cell.
    pub measurement: &'a [CellMass],
    /// The evidential grid's mass at each measured cell before this measurement (after
    /// decay), aligned with `measurement`.
    pub prior: &'a [Mass],
    /// Time since the previous cycle, seconds.
    pub dt: f64,
}

/// A cell-level tracker on the evidential grid (module documentation).
pub trait Tracker: Send + Sync {
    /// The tracker's name as the configuration and the report write it (`hbof`, …).
    fn name(&self) -> &'static str;
    /// One cycle: predict, update with the measurement, resample.
    fn step(&mut self, input: &TrackerInput<'_>);
    /// The grid the tracker works on (where it is now, after [`Tracker::follow`]).
    fn geometry(&self) -> &GridGeometry;
    /// Moves the grid with the vehicle: centres it on the lattice point nearest to
    /// (`x`, `y`), world metres, by whole cells ([`crate::window`]). Cells that enter are
    /// unknown; what was in the cells that leave is forgotten. The measurements and cell
    /// indices after it refer to the moved grid.
    fn follow(&mut self, x: f64, y: f64);
    /// Cycles run.
    fn cycles(&self) -> u64;
    /// Static part (P(occupied, v = 0), P(empty, v = 0)) of cell `index`.
    fn static_part(&self, index: usize) -> (f64, f64);
    /// Dynamic mass P(occupied, v ≠ 0) of cell `index`.
    fn dynamic_mass(&self, index: usize) -> f64;
    /// Velocity estimate of cell `index` (None where the tracker has no velocity there).
    fn cell_velocity(&self, index: usize) -> Option<CellVelocity>;
    /// Pooled velocity distribution over `cells` (indices outside the grid ignored): the
    /// weighted mean velocity (m/s) and covariance ((m/s)²) of the tracker's velocity
    /// hypotheses there; None without any velocity there.
    fn velocity_distribution(&self, cells: &[u32]) -> Option<([f64; 2], [[f64; 2]; 2])>;
    /// Pooled velocity estimate over `cells`: the mean of [`Tracker::velocity_distribution`]
    /// and its spread (RMS distance of the distribution from the mean, √(trace Σ), m/s).
    fn velocity_of(&self, cells: &[u32]) -> Option<([f64; 2], f64)> {
        let (mean, cov) = self.velocity_distribution(cells)?;
        Some((mean, (cov[0][0] + cov[1][1]).max(0.0).sqrt()))
    }
    /// Every cell where the tracker holds moving occupied mass with a velocity, in cell
    /// order, with that mass as `dynamic_mass`: the candidates that the labelling rule
    /// decides on (`label::LabelRule::dynamic_cells`).
    fn moving_cells(&self) -> Vec<CellVelocity>;
    /// The tracker as [`std::any::Any`], for what only one implementation has (the HBOF's
    /// particles and cross-punishment statistics): `t.as_any().downcast_ref::<Hbof>()`.
    fn as_any(&self) -> &dyn std::any::Any;
}
