//! The DS-DOGM's state: the masses per slot, the particles grouped by slot with their one
//! shared weight, the occupied cells of the last update; what can be read of it.

use super::params::DogmParams;
use crate::grid::GridGeometry;
use crate::particles::sort::Scratch;
use crate::particles::Particles;
use crate::tracker::CellVelocity;
use crate::window::Window;

/// [`Dogm`]'s mark of a cell not measured since it entered the moving grid (in
/// `known_since`).
pub(super) const UNMEASURED: u32 = u32::MAX;
/// Its mark of a cell of the first grid: never young.
pub(super) const FROM_THE_START: u32 = u32::MAX - 1;

/// A cell holding occupied mass after the last update, with its split and its velocity
/// statistics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OccupiedCell {
    /// The cell's slot in the ring buffer ([`Window::slot`] of its index in the grid; the
    /// index itself until the grid first moves).
    pub index: u32,
    /// Predicted occupied mass m_pred (the particles' weight in the cell, capped at 1).
    pub predicted: f64,
    /// Persistent part ρ_p of the posterior occupied mass.
    pub persistent: f64,
    /// New-born part ρ_b of the posterior occupied mass.
    pub newborn: f64,
    /// Weighted mean velocity (vx, vy) of the persistent particles, m/s (zero without).
    pub mean: [f64; 2],
    /// Their weighted covariance [[xx, xy], [xy, yy]], (m/s)².
    pub covariance: [[f64; 2]; 2],
    /// Whether the cell has persistent particles of positive weight (a velocity).
    pub has_velocity: bool,
}

/// Statistics of one cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DogmStats {
    /// Particles after the prediction that stayed in the grid.
    pub particles_in_grid: usize,
    /// Σ ρ_p over the cells.
    pub persistent_mass: f64,
    /// Σ ρ_b over the cells.
    pub newborn_mass: f64,
    /// New-born mass of the cells that received no birth particle (lost to the budget).
    pub newborn_mass_lost: f64,
    /// Weight of the joint set that was resampled (the occupied mass carried on).
    pub resampled_mass: f64,
}

/// Wall-clock time of each phase of the last cycle (profiling only; results never depend
/// on timing).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DogmTimings {
    /// Initialisation (first measurement only), motion and the new cell of every particle.
    pub predict: std::time::Duration,
    /// Grouping the particles by cell.
    pub sort: std::time::Duration,
    /// Mass prediction, Dempster update, split, weights and velocity statistics.
    pub update: std::time::Duration,
    /// Births and resampling.
    pub resample: std::time::Duration,
}

/// The DS-DOGM tracker (module documentation).
pub struct Dogm {
    pub(super) params: DogmParams,
    /// The grid now ([`Window::geometry`]).
    pub(super) geometry: GridGeometry,
    /// Where the grid is on the world lattice, and its ring-buffer slots.
    pub(super) window: Window,
    /// Posterior m(O) per slot.
    pub(super) occupied: Vec<f32>,
    /// Posterior m(F) per slot (carried to the next cycle).
    pub(super) free: Vec<f32>,
    /// The static layer's static occupied mass per slot (carried to the next cycle; zero
    /// without the layer).
    pub(super) static_mass: Vec<f32>,
    /// Positions and velocities only ([`crate::particles::storage::resize_motion`]): every
    /// particle weighs [`Dogm::particle_weight`].
    pub(super) particles: Particles,
    /// The weight every particle shares after a resampling, W/ν (1/ν when placed).
    pub(super) weight: f32,
    /// Particle index range of each slot: `cell_start[s]..cell_start[s + 1]`.
    pub(super) cell_start: Vec<u32>,
    /// Cells with occupied mass after the last update, in slot order.
    pub(super) cells: Vec<OccupiedCell>,
    /// Per slot: the cycle its cell was first measured since it entered the moving grid
    /// ([`UNMEASURED`] until then, [`FROM_THE_START`] for the cells of the first grid).
    pub(super) known_since: Vec<u32>,
    /// Whether the grid has moved (until then no cell is young, and `known_since` is not
    /// read).
    pub(super) moved: bool,
    pub(super) cycle: u64,
    pub(super) stats: DogmStats,
    pub(super) timings: DogmTimings,
    pub(super) scratch: Scratch,
}

impl Dogm {
    /// A tracker on `geometry` with every cell vacuous and no particles.
    pub fn new(geometry: GridGeometry, params: DogmParams) -> Dogm {
        let n = geometry.len();
        Dogm {
            params,
            geometry,
            window: Window::new(geometry),
            occupied: vec![0.0; n],
            free: vec![0.0; n],
            static_mass: vec![0.0; n],
            particles: Particles::default(),
            weight: 0.0,
            cell_start: vec![0; n + 1],
            cells: Vec::new(),
            known_since: vec![FROM_THE_START; n],
            moved: false,
            cycle: 0,
            stats: DogmStats::default(),
            timings: DogmTimings::default(),
            scratch: Scratch::default(),
        }
    }

    /// Parameters.
    pub fn params(&self) -> &DogmParams {
        &self.params
    }

    /// The particles (grouped by cell after each step): their positions and velocities,
    /// without weights or marks — they all weigh [`Dogm::particle_weight`].
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The weight every particle shares: W/ν after a resampling (W the occupied mass
    /// carried on), 1/ν when first placed.
    pub fn particle_weight(&self) -> f32 {
        self.weight
    }

    /// Posterior (m(O), m(F)) of cell `index` (m(O) all occupied mass: static, persistent
    /// and new-born).
    pub fn masses(&self, index: usize) -> (f64, f64) {
        let s = self.window.slot(index);
        (f64::from(self.occupied[s]), f64::from(self.free[s]))
    }

    /// The static layer's static occupied mass of cell `index` (0 without the layer).
    pub fn static_mass(&self, index: usize) -> f64 {
        f64::from(self.static_mass[self.window.slot(index)])
    }

    /// The grid's place on the world lattice and its ring-buffer slots.
    pub fn window(&self) -> &Window {
        &self.window
    }

    /// The cells holding occupied mass after the last update, in slot order.
    pub fn occupied_cells(&self) -> &[OccupiedCell] {
        &self.cells
    }

    /// Statistics of the last step.
    pub fn stats(&self) -> DogmStats {
        self.stats
    }

    /// Phase timings of the last step.
    pub fn timings(&self) -> DogmTimings {
        self.timings
    }

    /// The occupied cell `index` (a cell of the grid), if it holds occupied mass.
    pub(super) fn cell(&self, index: usize) -> Option<&OccupiedCell> {
        if index >= self.geometry.len() {
            return None;
        }
        let slot = self.window.slot(index) as u64;
        let k = self
            .cells
            .binary_search_by_key(&slot, |c| u64::from(c.index))
            .ok()?;
        Some(&self.cells[k])
    }

    /// The velocity estimate of an occupied cell with a velocity, at its index in the grid.
    pub(super) fn velocity(&self, c: &OccupiedCell) -> CellVelocity {
        CellVelocity {
            index: self.window.local(c.index as usize) as u32,
            dynamic_mass: c.persistent,
            mean: c.mean,
            covariance: c.covariance,
        }
    }
}
