//! One DS-DOGM cycle (placement, prediction, sort, update, births and resampling), and the
//! DS-DOGM behind the [`Tracker`] interface.

use super::state::{Dogm, DogmTimings, OccupiedCell, UNMEASURED};
use super::{predict, resample, update};
use crate::grid::GridGeometry;
use crate::tracker::{CellVelocity, Tracker, TrackerInput};

impl Tracker for Dogm {
    /// One cycle (module documentation): on the first measurement with occupied mass the
    /// particles are placed; then predict, sort, update, births and resampling. The
    /// `prior` of the input is not used: the DOGM keeps its own posterior masses.
    fn step(&mut self, input: &TrackerInput<'_>) {
        self.cycle += 1;
        let clock = std::time::Instant::now();
        if self.particles.is_empty() && !self.params.static_layer {
            predict::initialise(self, input.measurement);
        }
        predict::predict(self, input.dt);
        let predicted = clock.elapsed();
        crate::particles::sort::counting_sort(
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
            self.static_mass[s] = 0.0;
            self.known_since[s] = UNMEASURED;
        }
        let (w, window) = (self.geometry.width, self.window);
        self.cells.retain(|c| {
            let local = window.local(c.index as usize);
            !(entered.columns.contains(&(local % w)) || entered.rows.contains(&(local / w)))
        });
    }

    fn name(&self) -> &'static str {
        "dogm"
    }

    fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    fn cycles(&self) -> u64 {
        self.cycle
    }

    /// (m(O) less the persistent dynamic mass ρ_p, m(F)): the DS masses, so the two and the
    /// dynamic mass leave m(Ω) out. With the static layer m(O) − ρ_p is the static mass and
    /// the new-born mass (of unknown velocity yet).
    fn static_part(&self, index: usize) -> (f64, f64) {
        let (o, f) = self.masses(index);
        (o - self.dynamic_mass(index), f)
    }

    /// ρ_p of a cell with persistent particles, else 0.
    fn dynamic_mass(&self, index: usize) -> f64 {
        self.cell(index)
            .filter(|c| c.has_velocity)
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

    /// The cells with persistent particles, ρ_p their moving mass.
    fn moving_cells(&self) -> Vec<CellVelocity> {
        let mut out: Vec<CellVelocity> = self
            .cells
            .iter()
            .filter(|c| c.has_velocity)
            .map(|c| self.velocity(c))
            .collect();
        // Slot order is cell order until the grid moves.
        out.sort_unstable_by_key(|v| v.index);
        out
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
