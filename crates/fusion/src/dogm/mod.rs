//! Dempster–Shafer dynamic occupancy grid (DS-DOGM, Nuss et al. 2018): a particle filter
//! whose particles carry *all* of a cell's occupied mass — static and moving alike — with
//! the cell's free mass kept beside them, combined with each measurement by Dempster's
//! rule.
//!
//! **The concept.** Every cell holds DS masses m(O), m(F), m(Ω) = 1 − m(O) − m(F). The
//! occupied mass is represented by particles (position, velocity, weight); the free mass is
//! one number per cell. A cycle:
//!
//! 1. *predict* — each particle moves with its velocity and gains Gaussian noise on
//!    position and velocity; its weight is multiplied by the persistence probability p_S.
//!    A cell's predicted occupied mass is the weight of the particles that landed in it
//!    (capped at 1); its predicted free mass is the old one discounted by α₀^dt, and no
//!    more than what the occupied mass leaves;
//! 2. *update* — Dempster's rule with the measurement's mass in the cell;
//! 3. *split* — the posterior occupied mass is shared between the particles that predicted
//!    it (persistent, ρ_p) and new-born mass (ρ_b), by the birth probability p_B applied to
//!    the part the prediction did not explain:
//!    ρ_b = m(O)·p_B(1 − m_pred)/(m_pred + p_B(1 − m_pred));
//! 4. *weigh* — a cell's persistent particles are rescaled to sum to ρ_p: the filter learns
//!    velocity from *which cells* particles land in, not from a likelihood within a cell;
//! 5. *statistics* — per cell, the weighted mean and covariance of the persistent
//!    particles' velocities; a cell is *dynamic* when its pignistic P(O) reaches
//!    `occupied_threshold` and its mean velocity is `mahalanobis_threshold` away from zero
//!    in its own covariance (v̄ᵀΣ⁻¹v̄);
//! 6. *birth and resample* — `newborn_particles` births are spread over the cells by ρ_b
//!    (position uniform in the cell, velocity N(0, σ_B²) per axis), and the joint set of
//!    persistent and new-born particles is resampled to `particles` equally weighted ones.
//!
//! Unlike the HBOF ([`crate::hbof`]) there is no static part: a wall is tracked by
//! particles of near-zero velocity, and births happen wherever occupied mass is not
//! explained by the prediction (a wall seen for the first time too), not only where a free
//! prior conflicts with an occupied measurement.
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
//! and every index the tracker takes or gives is a cell of [`Tracker::geometry`], the
//! window now.
//!
//! **Young cells** (a departure from the paper and the CUDA code). A cell that entered the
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

mod predict;
mod resample;
mod update;

use serde::{Deserialize, Serialize};

use crate::grid::GridGeometry;
use crate::hbof::sort::Scratch;
use crate::hbof::Particles;
use crate::tracker::{CellVelocity, Tracker, TrackerInput};
use crate::window::Window;

/// Parameters of the DS-DOGM (defaults: Nuss et al. / TheCodez's demo, converted to metres
/// at 0.2 m per cell).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DogmParams {
    /// Persistent particles ν after each resampling (default 300,000).
    pub particles: usize,
    /// Birth particles ν_B spread over the cells each cycle (default 30,000).
    pub newborn_particles: usize,
    /// Persistence probability p_S: a particle's weight is multiplied by it each cycle
    /// (default 0.99).
    pub persistence: f64,
    /// Birth probability p_B: the prior share of the unpredicted occupied mass that is
    /// new-born (default 0.02).
    pub birth_probability: f64,
    /// Standard deviation of the position noise per axis and cycle, m (default 0.02).
    pub position_noise: f64,
    /// Standard deviation of the velocity noise per axis and cycle, m/s (default 0.2).
    pub velocity_noise: f64,
    /// Standard deviation of a new-born particle's velocity per axis, m/s (default 6.0).
    pub newborn_velocity_std: f64,
    /// Largest speed per axis of the particles placed on the first measurement, m/s
    /// (default 6.0).
    pub initial_velocity_max: f64,
    /// Free-mass discount α₀ per second: the free mass is multiplied by α₀^dt each cycle
    /// (default 0.01).
    pub free_discount: f64,
    /// Pignistic P(O) a dynamic cell reaches (default 0.7).
    pub occupied_threshold: f64,
    /// Squared Mahalanobis distance of the mean velocity from zero, v̄ᵀΣ⁻¹v̄, at which a
    /// cell counts as dynamic (default 4).
    pub mahalanobis_threshold: f64,
    /// Cycles a cell that entered the moving grid is *young* for from its first
    /// measurement since (default 10; 0: never, as Nuss et al. and TheCodez's code; module
    /// documentation). In that first cycle the particles predicted into it carry no weight;
    /// while young, the part of its occupied mass the prediction does not explain is all
    /// new-born (p_B = 1) instead of raising the weights of the few particles that reached
    /// it.
    pub young_cycles: u32,
    /// Seed of every random draw (default 0).
    pub seed: u64,
}

impl Default for DogmParams {
    fn default() -> Self {
        DogmParams {
            particles: 300_000,
            newborn_particles: 30_000,
            persistence: 0.99,
            birth_probability: 0.02,
            position_noise: 0.02,
            velocity_noise: 0.2,
            newborn_velocity_std: 6.0,
            initial_velocity_max: 6.0,
            free_discount: 0.01,
            occupied_threshold: 0.7,
            mahalanobis_threshold: 4.0,
            young_cycles: 10,
            seed: 0,
        }
    }
}

impl DogmParams {
    /// Checks every range rule ([`crate::config::Validate`]); the error names
    /// `prefix.field` in `file`.
    pub fn validate(&self, file: &str, prefix: &str) -> Result<(), crate::FusionError> {
        crate::config::Rules { file }.component(self, prefix)
    }
}

/// [`Dogm`]'s mark of a cell not measured since it entered the moving grid (in
/// `known_since`).
const UNMEASURED: u32 = u32::MAX;
/// Its mark of a cell of the first grid: never young.
const FROM_THE_START: u32 = u32::MAX - 1;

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
    /// Whether the cell counts as dynamic (module documentation, step 5).
    pub dynamic: bool,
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
    /// Cells counted as dynamic.
    pub dynamic_cells: usize,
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
    params: DogmParams,
    /// The grid now ([`Window::geometry`]).
    geometry: GridGeometry,
    /// Where the grid is on the world lattice, and its ring-buffer slots.
    window: Window,
    /// Posterior m(O) per slot.
    occupied: Vec<f32>,
    /// Posterior m(F) per slot (the only per-cell state carried to the next cycle).
    free: Vec<f32>,
    /// Positions and velocities only ([`crate::hbof::storage::resize_motion`]): every
    /// particle weighs [`Dogm::particle_weight`].
    particles: Particles,
    /// The weight every particle shares after a resampling, W/ν (1/ν when placed).
    weight: f32,
    /// Particle index range of each slot: `cell_start[s]..cell_start[s + 1]`.
    cell_start: Vec<u32>,
    /// Cells with occupied mass after the last update, in slot order.
    cells: Vec<OccupiedCell>,
    /// Per slot: the cycle its cell was first measured since it entered the moving grid
    /// ([`UNMEASURED`] until then, [`FROM_THE_START`] for the cells of the first grid).
    known_since: Vec<u32>,
    /// Whether the grid has moved (until then no cell is young, and `known_since` is not
    /// read).
    moved: bool,
    cycle: u64,
    stats: DogmStats,
    timings: DogmTimings,
    scratch: Scratch,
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

    /// Posterior (m(O), m(F)) of cell `index`.
    pub fn masses(&self, index: usize) -> (f64, f64) {
        let s = self.window.slot(index);
        (f64::from(self.occupied[s]), f64::from(self.free[s]))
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
    fn cell(&self, index: usize) -> Option<&OccupiedCell> {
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
    fn velocity(&self, c: &OccupiedCell) -> CellVelocity {
        CellVelocity {
            index: self.window.local(c.index as usize) as u32,
            dynamic_mass: if c.dynamic { c.persistent } else { 0.0 },
            mean: c.mean,
            covariance: c.covariance,
        }
    }
}

impl Tracker for Dogm {
    /// One cycle (module documentation): on the first measurement with occupied mass the
    /// particles are placed; then predict, sort, update, births and resampling. The
    /// `prior` of the input is not used: the DOGM keeps its own posterior masses.
    fn step(&mut self, input: &TrackerInput<'_>) {
        self.cycle += 1;
        let clock = std::time::Instant::now();
        if self.particles.is_empty() {
            predict::initialise(self, input.measurement);
        }
        predict::predict(self, input.dt);
        let predicted = clock.elapsed();
        crate::hbof::sort::counting_sort(
            &mut self.particles,
            &mut self.cell_start,
            &mut self.scratch,
        );
        let sorted = clock.elapsed();
        let particles_in_grid = self.particles.len();
        self.cells = update::update_cells(self, input.measurement, input.dt);
        let updated = clock.elapsed();
        let mut stats = resample::resample(self);
        stats.particles_in_grid = particles_in_grid;
        stats.persistent_mass = self.cells.iter().map(|c| c.persistent).sum();
        stats.newborn_mass = self.cells.iter().map(|c| c.newborn).sum();
        stats.dynamic_cells = self.cells.iter().filter(|c| c.dynamic).count();
        self.stats = stats;
        let done = clock.elapsed();
        self.timings = DogmTimings {
            predict: predicted,
            sort: sorted - predicted,
            update: updated - sorted,
            resample: done - updated,
        };
    }

    /// The cells that enter are vacuous; those that leave are forgotten, with the
    /// particles in them at the next cycle (module documentation).
    fn follow(&mut self, x: f64, y: f64) {
        let entered = self.window.center_on(x, y);
        if entered.shift == (0, 0) {
            return;
        }
        self.geometry = self.window.geometry();
        self.moved = true;
        for s in self.window.entered_slots(&entered) {
            self.occupied[s] = 0.0;
            self.free[s] = 0.0;
            self.known_since[s] = UNMEASURED;
        }
        let (w, window) = (self.geometry.width, self.window);
        self.cells.retain(|c| {
            let local = window.local(c.index as usize);
            !(entered.columns.contains(&(local % w)) || entered.rows.contains(&(local / w)))
        });
    }

    fn name(&self) -> &'static str {
        crate::tracker::TrackerKind::Dogm.name()
    }

    fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    fn cycles(&self) -> u64 {
        self.cycle
    }

    /// (m(O) less the dynamic mass, m(F)): the DS masses, so the two and the dynamic mass
    /// leave m(Ω) out.
    fn static_part(&self, index: usize) -> (f64, f64) {
        let (o, f) = self.masses(index);
        (o - self.dynamic_mass(index), f)
    }

    /// ρ_p of a cell counted as dynamic, else 0.
    fn dynamic_mass(&self, index: usize) -> f64 {
        self.cell(index)
            .filter(|c| c.dynamic)
            .map_or(0.0, |c| c.persistent)
    }

    fn cell_velocity(&self, index: usize) -> Option<CellVelocity> {
        self.cell(index)
            .filter(|c| c.has_velocity)
            .map(|c| self.velocity(c))
    }

    /// The persistent particles' velocity moments pooled over `cells`: each cell's mean
    /// and covariance weighted by its ρ_p — the moments of the union of their particles.
    fn velocity_distribution(&self, cells: &[u32]) -> Option<([f64; 2], [[f64; 2]; 2])> {
        let found: Vec<&OccupiedCell> = cells
            .iter()
            .filter_map(|&c| self.cell(c as usize))
            .filter(|c| c.has_velocity)
            .collect();
        let total: f64 = found.iter().map(|c| c.persistent).sum();
        if total <= 0.0 {
            return None;
        }
        let mut mean = [0.0; 2];
        for c in &found {
            mean[0] += c.persistent * c.mean[0] / total;
            mean[1] += c.persistent * c.mean[1] / total;
        }
        let mut cov = [[0.0; 2]; 2];
        for c in &found {
            let w = c.persistent / total;
            let d = [c.mean[0] - mean[0], c.mean[1] - mean[1]];
            for i in 0..2 {
                for j in 0..2 {
                    cov[i][j] += w * (c.covariance[i][j] + d[i] * d[j]);
                }
            }
        }
        Some((mean, cov))
    }

    fn cell_velocities(&self) -> Vec<CellVelocity> {
        let mut out: Vec<CellVelocity> = self
            .cells
            .iter()
            .filter(|c| c.dynamic)
            .map(|c| self.velocity(c))
            .collect();
        // Slot order is cell order until the grid moves.
        out.sort_unstable_by_key(|v| v.index);
        out
    }
}

#[cfg(test)]
mod tests;
