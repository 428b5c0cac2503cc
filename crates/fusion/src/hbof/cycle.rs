//! One HBOF cycle as thesis Algorithm 1 (predict, reallocate, cross-punish, update, draw),
//! and the HBOF behind the [`Tracker`] interface.

use super::state::{Hbof, StepStats, StepTimings};
use super::{cross_punish, draw, motion, update};
use crate::grid::GridGeometry;
use crate::particles::sort;
use crate::tracker::{CellVelocity, Tracker, TrackerInput};

/// Wall time of consecutive phases.
struct PhaseClock(std::time::Instant);

impl PhaseClock {
    fn start() -> PhaseClock {
        PhaseClock(std::time::Instant::now())
    }

    /// Time since the last lap (or the start).
    fn lap(&mut self) -> std::time::Duration {
        let now = std::time::Instant::now();
        let d = now - self.0;
        self.0 = now;
        d
    }
}

/// The phases of [`Tracker::step`], in the order of thesis Algorithm 1.
impl Hbof {
    /// Prediction (Eq. 3.8): Gaussian acceleration, then constant-velocity motion over
    /// `dt`; each particle's new cell into the scratch.
    pub(super) fn predict(&mut self, dt: f64) {
        motion::apply_motion_model(
            &mut self.particles,
            dt,
            &self.params,
            self.cycle,
            &self.window,
            &mut self.scratch.cells,
        );
    }

    /// Reallocation: particles belong to the cell they are in now (counting sort by cell);
    /// those leaving the grid are dropped.
    pub(super) fn reallocate(&mut self) {
        sort::counting_sort(&mut self.particles, &mut self.cell_start, &mut self.scratch);
    }

    /// Cross-punishment (Eq. 3.16, optional): particles on a collision course are
    /// down-weighted; what it did goes into `stats`.
    pub(super) fn cross_punish(&mut self, stats: &mut StepStats) {
        let p = cross_punish::punish(
            &mut self.particles,
            Some(&self.cell_start),
            &self.geometry,
            &self.params,
        );
        stats.punished = p.punished;
        stats.punished_cells = p.cells;
        stats.punished_weight = p.weight_moved;
        stats.particle_weight = p.weight_total;
    }
}

impl Tracker for Hbof {
    /// Thesis Algorithm 1: predict, reallocate, (cross-punish), update, draw and normalise.
    fn step(&mut self, input: &TrackerInput<'_>) {
        self.cycle += 1;
        let mut stats = StepStats::default();
        let mut timings = StepTimings::default();
        let mut clock = PhaseClock::start();
        self.predict(input.dt);
        timings.motion = clock.lap();
        self.reallocate();
        timings.sort = clock.lap();
        if self.params.cross_punishment {
            self.cross_punish(&mut stats);
            timings.punish = clock.lap();
        }
        stats.particles_in_grid = self.particles.len();
        // Update (Eq. 3.7, 3.9–3.11, 3.2): static and dynamic parts per cell, births from
        // the appearing conflict K_App.
        let cells = update::update_cells(self, input);
        stats.newborn_mass = cells.iter().map(|c| c.newborn).sum();
        timings.update = clock.lap();
        // Draw N particles and normalise each cell's weights to its dynamic mass (Eq. 3.12).
        stats.dynamic_mass = draw::draw_particles(self, &cells);
        timings.draw = clock.lap();
        self.stats = stats;
        self.timings = timings;
    }

    /// The cells holding particles of known velocity, their dynamic mass counting all.
    fn moving_cells(&self) -> Vec<CellVelocity> {
        let start = &self.cell_start;
        (0..self.geometry.len())
            .filter(|&c| {
                let s = self.window.slot(c);
                start[s + 1] > start[s]
            })
            .filter_map(|c| self.cell_velocity(c))
            .collect()
    }

    fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Moves the grid with the vehicle (module documentation): the cells that enter become
    /// unknown, the particles of those that leave lose their weight.
    fn follow(&mut self, x: f64, y: f64) {
        let entered = self.window.center_on(x, y);
        if entered.shift == (0, 0) {
            return;
        }
        self.geometry = self.window.geometry();
        for s in self.window.entered_slots(&entered) {
            self.p_occ0[s] = 0.5;
            self.p_emp0[s] = 0.5;
            let (a, b) = (self.cell_start[s] as usize, self.cell_start[s + 1] as usize);
            self.particles.w[a..b].fill(0.0);
        }
    }

    fn name(&self) -> &'static str {
        "hbof"
    }

    fn cycles(&self) -> u64 {
        self.cycle
    }

    fn static_part(&self, index: usize) -> (f64, f64) {
        Hbof::static_part(self, index)
    }

    fn dynamic_mass(&self, index: usize) -> f64 {
        Hbof::dynamic_mass(self, index)
    }

    fn cell_velocity(&self, index: usize) -> Option<CellVelocity> {
        Hbof::cell_velocity(self, index)
    }

    fn velocity_distribution(&self, cells: &[u32]) -> Option<([f64; 2], [[f64; 2]; 2])> {
        self.weighted_velocity(cells)
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
