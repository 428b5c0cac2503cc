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
//! [`Hbof::step`] reads as thesis Algorithm 1. Particles are stored struct-of-arrays and
//! grouped by cell every cycle with a counting sort; cells are processed in parallel, and
//! every random draw comes from a stream identified by (seed, cycle, cell or block), so
//! results are identical for any number of threads.
//!
//! **The moving grid.** [`Tracker::follow`] moves the grid with the vehicle by whole cells
//! ([`crate::window`]): the grid stays axis-aligned in the world, the per-cell state (the
//! static part, the particle ranges) lives in ring-buffer slots, so a shift copies nothing,
//! and the particles keep their world positions. Cells that enter are unknown (½, ½) and
//! the particles of the cells that leave lose their weight at once and their place at the
//! next cycle's reallocation. Before the first shift every slot is its cell's index.
//!
//! **Limitations.** The measurement likelihood comes from the evidential measurement through the plausibility
//! (METHOD.md §4, a choice), not from a dedicated sensor model.

mod cross_punish;
mod draw;
pub(crate) mod motion;
pub(crate) mod sort;
pub(crate) mod storage;
mod update;
#[cfg(test)]
mod window_tests;

use serde::{Deserialize, Serialize};

use crate::grid::GridGeometry;
use crate::tracker::{CellVelocity, Tracker, TrackerInput};
use crate::window::Window;

pub use cross_punish::{
    apply_gammas, collision_time, exhaustive_gamma, exhaustive_gammas, gamma, hashed_gammas,
    punish, PunishStats,
};
pub use update::{update_cell, CellUpdate};

/// Parameters of the HBOF tracker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HbofParams {
    /// Total particles N drawn per cycle (default 200,000).
    pub particles: usize,
    /// Transition probability ε between occupied and empty per cycle (default 0.02; the
    /// thesis uses 0.01–0.05).
    pub epsilon: f64,
    /// Standard deviation of the Gaussian acceleration per axis, m/s² (default 2.0).
    pub accel_std: f64,
    /// Largest speed per axis of new particles, m/s (default 15 [1.1.3]).
    pub v_max: f64,
    /// Punish particles on a collision course (Eq. 3.16; default false).
    pub cross_punishment: bool,
    /// What happens to the weight cross-punishment takes away (default `Reshape`).
    pub punish_mode: PunishMode,
    /// Weight factor of a collision at t = 0, in (0, 1] (default 0.5).
    pub gamma_max: f64,
    /// Collision horizon T_max in seconds (default 1.0).
    pub t_max: f64,
    /// Neighbours in the space-time hash bucket each particle is tested against, per
    /// sample time, in the cross-punishment search (default 4: the two before and the two
    /// after; an odd count acts as the next even one).
    pub punish_candidates: usize,
    /// Sample times K per sign of the space-time hash, τ = ±T_max·k/K for k = 1..K
    /// (default 4). Fewer is cheaper and finds fewer collisions: each sample time costs
    /// one pass that buckets every particle and one of pair tests.
    pub punish_samples: usize,
    /// Dynamic mass above which a cell counts as dynamic for outputs and clusters
    /// (default 0.3).
    pub dynamic_threshold: f64,
    /// The thesis's weight scaling before normalisation (§3.3.2): a cell's new particles
    /// get raw weights summing to count / 3 (each 1/N scaled by N/3) and the cell is then
    /// normalised with its static part, so a cell that drew ≥ 3 particles becomes mostly
    /// dynamic whatever its mass was — the dynamic mass then follows the particle count,
    /// not the evidence. Default false: plain normalisation, the new weights sum to the
    /// cell's dynamic mass (Eq. 3.12).
    pub thesis_weight_scaling: bool,
    /// Seed of every random draw (default 0).
    pub seed: u64,
}

impl HbofParams {
    /// Checks every range rule ([`crate::config::Validate`]); the error names
    /// `prefix.field` in `file`.
    pub fn validate(&self, file: &str, prefix: &str) -> Result<(), crate::FusionError> {
        crate::config::Rules { file }.component(self, prefix)
    }
}

impl Default for HbofParams {
    fn default() -> Self {
        HbofParams {
            particles: 200_000,
            epsilon: 0.02,
            accel_std: 2.0,
            v_max: 15.0,
            cross_punishment: false,
            punish_mode: PunishMode::Reshape,
            gamma_max: 0.5,
            t_max: 1.0,
            punish_candidates: 4,
            punish_samples: 4,
            dynamic_threshold: 0.3,
            thesis_weight_scaling: false,
            seed: 0,
        }
    }
}

/// Where the weight taken by cross-punishment goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PunishMode {
    /// Each cell's weights are rescaled afterwards so its dynamic mass is unchanged: the
    /// punishment reshapes the cell's velocity distribution only (dsgrid's default).
    Reshape,
    /// The punished weight is lost: the cell's update renormalises it with the static part
    /// (Eq. 3.12), as the thesis describes (§3.4: γ "multiplied with every particle").
    Lose,
}

/// Velocity particles, struct of arrays; index `i` of every vector is one particle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// World x, metres.
    pub x: Vec<f32>,
    /// World y, metres.
    pub y: Vec<f32>,
    /// Velocity x, m/s.
    pub vx: Vec<f32>,
    /// Velocity y, m/s.
    pub vy: Vec<f32>,
    /// Weight (a share of its cell's P(occupied, v ≠ 0)).
    pub w: Vec<f32>,
    /// 1 for a particle of *unknown velocity* (§3.3.3) drawn this cycle, its velocity a
    /// uniform guess; 0 once it has been through a measurement update and redrawn.
    /// Velocity estimates leave unknown-velocity particles out: they carry no information
    /// yet, so a new track has its first estimate one cycle after its particles are born
    /// (the thesis: "the algorithm takes two frames to generate the first velocity
    /// estimation").
    pub unknown: Vec<u8>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Appends one particle.
    pub fn push(&mut self, x: f32, y: f32, vx: f32, vy: f32, w: f32) {
        self.x.push(x);
        self.y.push(y);
        self.vx.push(vx);
        self.vy.push(vy);
        self.w.push(w);
        self.unknown.push(0);
    }
}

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
    params: HbofParams,
    geometry: GridGeometry,
    /// The grid's place on the world lattice; per-cell state is stored by its slot.
    window: Window,
    /// P(occupied, v = 0) per slot.
    p_occ0: Vec<f32>,
    /// P(empty, v = 0) per slot.
    p_emp0: Vec<f32>,
    particles: Particles,
    /// Particle index range of each slot after the last draw: `cell_start[s]..cell_start[s+1]`.
    cell_start: Vec<u32>,
    cycle: u64,
    stats: StepStats,
    timings: StepTimings,
    pub(crate) scratch: sort::Scratch,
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
    fn slot_mass(&self, s: usize) -> f64 {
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
    fn regroup(&mut self) {
        motion::cell_indices(&self.particles, &self.window, &mut self.scratch.cells);
        sort::counting_sort(&mut self.particles, &mut self.cell_start, &mut self.scratch);
    }

    /// Weighted mean velocity and covariance of the particles of known velocity in `cells`
    /// (indices outside the grid ignored); None without any.
    fn weighted_velocity(&self, cells: &[u32]) -> Option<([f64; 2], [[f64; 2]; 2])> {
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
    fn predict(&mut self, dt: f64) {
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
    fn reallocate(&mut self) {
        sort::counting_sort(&mut self.particles, &mut self.cell_start, &mut self.scratch);
    }

    /// Cross-punishment (Eq. 3.16, optional): particles on a collision course are
    /// down-weighted; what it did goes into `stats`.
    fn cross_punish(&mut self, stats: &mut StepStats) {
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

    fn cell_velocities(&self) -> Vec<CellVelocity> {
        let t = self.params.dynamic_threshold;
        let start = &self.cell_start;
        (0..self.geometry.len())
            .filter(|&c| {
                let s = self.window.slot(c);
                start[s + 1] > start[s]
            })
            .filter_map(|c| self.cell_velocity(c))
            .filter(|v| v.dynamic_mass > t)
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
        crate::tracker::TrackerKind::Hbof.name()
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

    fn as_hbof(&self) -> Option<&Hbof> {
        Some(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell_mass::CellMass;
    use crate::mass::Mass;

    fn one_cell_appears(scaling: bool) -> Hbof {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.1,
            width: 20,
            height: 20,
        };
        let params = HbofParams {
            particles: 300,
            thesis_weight_scaling: scaling,
            ..Default::default()
        };
        let mut h = Hbof::new(g, params);
        // Cell 210 turns occupied where the grid believed it free: K_App = 0.9 · 0.8.
        let measurement = [CellMass {
            index: 210,
            mass: Mass::occupied(0.9),
        }];
        let prior = [Mass::free(0.8)];
        h.step(&TrackerInput {
            measurement: &measurement,
            prior: &prior,
            dt: 0.1,
        });
        h
    }

    #[test]
    fn an_appearing_obstacle_becomes_unknown_velocity_particles() {
        let h = one_cell_appears(false);
        assert!((h.stats().newborn_mass - 0.72).abs() < 1e-9);
        assert_eq!(h.particles().len(), 300);
        assert!((h.dynamic_mass(210) - 0.72).abs() < 1e-5);
        let (o, e) = h.static_part(210);
        assert!((o + e + h.dynamic_mass(210) - 1.0).abs() < 1e-5);
        // Unknown velocities: uniform in ±v_max (mean near zero, spread near v_max/√3 per
        // axis), flagged, and left out of the estimate until they have been weighed once.
        let p = h.particles();
        assert!(p.unknown.iter().all(|&u| u == 1));
        let n = p.len() as f64;
        let mean = p.vx.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let sd = (p
            .vx
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        assert!(
            mean.abs() < 2.0 && (sd - 15.0 / 3f64.sqrt()).abs() < 1.5,
            "{mean} {sd}"
        );
        assert_eq!(h.cell_velocity(210), None);
        // Every other cell: unchanged static part, no particles.
        for c in (0..h.geometry().len()).filter(|&c| c != 210) {
            assert_eq!(h.dynamic_mass(c), 0.0);
            let (o, e) = h.static_part(c);
            assert!((o - 0.5).abs() < 1e-6 && (e - 0.5).abs() < 1e-6);
        }
    }

    #[test]
    fn the_draw_follows_the_updated_weights_within_a_cell() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.1,
            width: 10,
            height: 10,
        };
        let params = HbofParams {
            particles: 400,
            accel_std: 0.0,
            ..Default::default()
        };
        let mut h = Hbof::new(g, params);
        // Cell 55: two particles, weights 0.3 (vx = +1) and 0.1 (vx = −1), static 0.3/0.3.
        let mut p = Particles::default();
        p.push(0.55, 0.55, 1.0, 0.0, 0.3);
        p.push(0.55, 0.55, -1.0, 0.0, 0.1);
        h.set_particles(p);
        h.p_occ0[55] = 0.3;
        h.p_emp0[55] = 0.3;
        // An occupied measurement scales the dynamic part by ≈ 1.36 (no newborn: the prior
        // holds no free evidence); the other cells have no mass to draw.
        let z = Mass::occupied(0.9);
        let expected = update_cell(0.3, 0.3, 0.4, Some((z, Mass::VACUOUS)), 0.02);
        assert!(expected.weight_factor > 1.3);
        h.step(&TrackerInput {
            measurement: &[CellMass { index: 55, mass: z }],
            prior: &[Mass::VACUOUS],
            dt: 0.001,
        });
        let p = h.particles();
        assert_eq!(p.len(), 400);
        // Systematic resampling within the cell: 3 : 1, as the weights.
        let forward = p.vx.iter().filter(|&&v| v > 0.0).count();
        assert!((299..=301).contains(&forward), "{forward} of 400 forward");
        assert!(p.unknown.iter().all(|&u| u == 0));
        let dynamic = h.dynamic_mass(55);
        assert!(
            (dynamic - 0.4 * expected.weight_factor).abs() < 1e-5,
            "{dynamic}"
        );
        let (o, e) = h.static_part(55);
        assert!((o - expected.p_occ0).abs() < 1e-6 && (e - expected.p_emp0).abs() < 1e-6);
        assert!((o + e + dynamic - 1.0).abs() < 1e-5);
    }

    #[test]
    fn a_one_cell_grid_is_tracked_without_trouble() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.1,
            width: 1,
            height: 1,
        };
        for cross_punishment in [false, true] {
            let params = HbofParams {
                particles: 50,
                cross_punishment,
                ..Default::default()
            };
            let mut h = Hbof::new(g, params);
            let measurement = [CellMass {
                index: 0,
                mass: Mass::occupied(0.9),
            }];
            for _ in 0..3 {
                h.step(&TrackerInput {
                    measurement: &measurement,
                    prior: &[Mass::free(0.8)],
                    dt: 0.1,
                });
                let (o, e) = h.static_part(0);
                assert!((o + e + h.dynamic_mass(0) - 1.0).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn thesis_weight_scaling_follows_the_particle_count() {
        let h = one_cell_appears(true);
        // 300 particles → raw dynamic weight 100 against a static part of 0.28.
        let dynamic = h.dynamic_mass(210);
        assert!((dynamic - 100.0 / 100.28).abs() < 1e-4, "{dynamic}");
        let (o, e) = h.static_part(210);
        assert!((o + e + dynamic - 1.0).abs() < 1e-5);
    }

    #[test]
    fn parameters_are_validated_with_the_field_named() {
        assert!(HbofParams::default().validate("t.ron", "hbof").is_ok());
        let bad = HbofParams {
            gamma_max: 1.5,
            ..Default::default()
        };
        let e = bad.validate("t.ron", "hbof").unwrap_err().to_string();
        assert!(e.contains("t.ron") && e.contains("hbof.gamma_max"), "{e}");
        let bad = HbofParams {
            particles: 0,
            ..Default::default()
        };
        assert!(bad
            .validate("t.ron", "hbof")
            .unwrap_err()
            .to_string()
            .contains("hbof.particles"));
        for samples in [0, 65] {
            let bad = HbofParams {
                punish_samples: samples,
                ..Default::default()
            };
            let e = bad.validate("t.ron", "hbof").unwrap_err().to_string();
            assert!(e.contains("hbof.punish_samples"), "{e}");
        }
        for samples in [1, 64] {
            let ok = HbofParams {
                punish_samples: samples,
                ..Default::default()
            };
            assert!(ok.validate("t.ron", "hbof").is_ok());
        }
    }
}
