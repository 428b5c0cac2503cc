//! The HBOF's state: the static part per slot, the particles grouped by slot, the last
//! cycle's statistics and timings; what can be read of it.

use super::motion;
use super::params::HbofParams;
use crate::grid::GridGeometry;
use crate::particles::{sort, Particles};
use crate::tracker::CellVelocity;
use crate::window::Window;

/// Statistics of one cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    /// Particles after the motion model that stayed in the grid.
    pub particles_in_grid: usize,
    /// Total dynamic mass before drawing.
    pub dynamic_mass: f64,
    /// Mass newly identified as dynamic this cycle (from K_App).
    pub newborn_mass: f64,
    /// Particles punished by cross-punishment.
    pub punished: usize,
    /// Cells holding a punished particle.
    pub punished_cells: usize,
    /// Weight cross-punishment took away, Σ w·(1 − γ) (before any per-cell rescaling).
    pub punished_weight: f64,
    /// Total particle weight when cross-punishment ran.
    pub particle_weight: f64,
}

/// Wall-clock time of each phase of the last cycle (for choosing N and for profiling; not
/// part of the results, which never depend on timing).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimings {
    /// Motion model and the new cell of every particle.
    pub motion: std::time::Duration,
    /// Grouping the particles by cell.
    pub sort: std::time::Duration,
    /// Cross-punishment (zero when off).
    pub punish: std::time::Duration,
    /// Per-cell update and dynamics identification.
    pub update: std::time::Duration,
    /// Drawing the next particle set.
    pub draw: std::time::Duration,
}

/// The HBOF tracker.
pub struct Hbof {
    pub(super) params: HbofParams,
    pub(super) geometry: GridGeometry,
    /// The grid's place on the world lattice; per-cell state is stored by its slot.
    pub(super) window: Window,
    /// P(occupied, v = 0) per slot.
    pub(super) p_occ0: Vec<f32>,
    /// P(empty, v = 0) per slot.
    pub(super) p_emp0: Vec<f32>,
    pub(super) particles: Particles,
    /// Particle index range of each slot after the last draw: `cell_start[s]..cell_start[s+1]`.
    pub(super) cell_start: Vec<u32>,
    pub(super) cycle: u64,
    pub(super) stats: StepStats,
    pub(super) timings: StepTimings,
    pub(super) scratch: sort::Scratch,
}

impl Hbof {
    /// A tracker on `geometry` with every cell unknown (P(occ, 0) = P(emp, 0) = ½) and no
    /// particles.
    pub fn new(geometry: GridGeometry, params: HbofParams) -> Hbof {
        let n = geometry.len();
        Hbof {
            params,
            geometry,
            window: Window::new(geometry),
            p_occ0: vec![0.5; n],
            p_emp0: vec![0.5; n],
            particles: Particles::default(),
            cell_start: vec![0; n + 1],
            cycle: 0,
            stats: StepStats::default(),
            timings: StepTimings::default(),
            scratch: sort::Scratch::default(),
        }
    }

    /// Parameters.
    pub fn params(&self) -> &HbofParams {
        &self.params
    }

    /// The particles (grouped by cell after each step).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Replaces the particles (for experiments and tests that place them by hand).
    pub fn set_particles(&mut self, particles: Particles) {
        self.particles = particles;
        self.regroup();
    }

    /// Static part (P(occ, 0), P(emp, 0)) of a cell.
    pub fn static_part(&self, index: usize) -> (f64, f64) {
        let s = self.window.slot(index);
        (f64::from(self.p_occ0[s]), f64::from(self.p_emp0[s]))
    }

    /// Dynamic mass Σw of a cell.
    pub fn dynamic_mass(&self, index: usize) -> f64 {
        self.slot_mass(self.window.slot(index))
    }

    /// Σw of the particles in slot `s`.
    pub(super) fn slot_mass(&self, s: usize) -> f64 {
        let (a, b) = (self.cell_start[s] as usize, self.cell_start[s + 1] as usize);
        self.particles.w[a..b].iter().map(|&w| f64::from(w)).sum()
    }

    /// The grid's place on the world lattice and its ring-buffer slots.
    pub fn window(&self) -> &Window {
        &self.window
    }

    /// Statistics of the last step.
    pub fn stats(&self) -> StepStats {
        self.stats
    }

    /// Phase timings of the last step.
    pub fn timings(&self) -> StepTimings {
        self.timings
    }

    /// Cycles run.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    /// Groups particles by cell (counting sort), dropping those outside the grid.
    pub(super) fn regroup(&mut self) {
        motion::cell_indices(&self.particles, &self.window, &mut self.scratch.cells);
        sort::counting_sort(&mut self.particles, &mut self.cell_start, &mut self.scratch);
    }

    /// Weighted mean velocity and covariance of the particles of known velocity in `cells`
    /// (indices outside the grid ignored); None without any.
    pub(super) fn weighted_velocity(&self, cells: &[u32]) -> Option<([f64; 2], [[f64; 2]; 2])> {
        let p = &self.particles;
        let known = || {
            cells
                .iter()
                .map(|&c| c as usize)
                .filter(|&c| c < self.geometry.len())
                .map(|c| self.window.slot(c))
                .flat_map(|s| self.cell_start[s] as usize..self.cell_start[s + 1] as usize)
                .filter(|&i| p.unknown[i] == 0)
        };
        let (mut sw, mut mx, mut my) = (0.0, 0.0, 0.0);
        for i in known() {
            let w = f64::from(p.w[i]);
            sw += w;
            mx += w * f64::from(p.vx[i]);
            my += w * f64::from(p.vy[i]);
        }
        if sw <= 0.0 {
            return None;
        }
        let mean = [mx / sw, my / sw];
        let mut cov = [[0.0; 2]; 2];
        for i in known() {
            let w = f64::from(p.w[i]) / sw;
            let (dx, dy) = (f64::from(p.vx[i]) - mean[0], f64::from(p.vy[i]) - mean[1]);
            cov[0][0] += w * dx * dx;
            cov[0][1] += w * dx * dy;
            cov[1][1] += w * dy * dy;
        }
        cov[1][0] = cov[0][1];
        Some((mean, cov))
    }

    /// Velocity estimate of one cell from its particles of known velocity (None without
    /// any); `dynamic_mass` counts all of them.
    pub fn cell_velocity(&self, index: usize) -> Option<CellVelocity> {
        let (mean, covariance) = self.weighted_velocity(&[index as u32])?;
        Some(CellVelocity {
            index: index as u32,
            dynamic_mass: self.dynamic_mass(index),
            mean,
            covariance,
        })
    }

    /// Weight-averaged velocity and weighted spread (RMS distance of the particle velocities
    /// from the mean) of the particles of known velocity in `cells`; None without any.
    pub fn velocity_of(&self, cells: &[u32]) -> Option<([f64; 2], f64)> {
        let (mean, cov) = self.weighted_velocity(cells)?;
        Some((mean, (cov[0][0] + cov[1][1]).max(0.0).sqrt()))
    }
}
