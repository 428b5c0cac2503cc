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
//! - the cells whose dynamic mass exceeds the tracker's threshold.
//!
//! What only one tracker has is asked for by a method that names it: the HBOF's particles
//! and cross-punishment statistics through [`Tracker::as_hbof`].
//!
//! Implementations: [`crate::hbof::Hbof`], the Hybrid Bayesian Occupancy Filter of the
//! thesis, and [`crate::dogm::Dogm`], the Dempster–Shafer dynamic occupancy grid of Nuss et
//! al. (2018), whose particles carry all occupied mass (it has no static part: its
//! "static part" is its DS masses less the mass of the cells it counts as dynamic). Code that drives a tracker (the evaluation's mapping, clustering, bags and
//! recordings) holds a `Box<dyn Tracker>` and works with any of them.

use serde::{Deserialize, Serialize};

use crate::cell_mass::CellMass;
use crate::dogm::{Dogm, DogmParams};
use crate::grid::GridGeometry;
use crate::hbof::{Hbof, HbofParams};
use crate::mass::Mass;

/// Which tracker a tracking run uses (a tracker config's `tracker` field).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum TrackerKind {
    /// The Hybrid Bayesian Occupancy Filter of the thesis ([`crate::hbof`]).
    #[default]
    Hbof,
    /// The Dempster–Shafer dynamic occupancy grid of Nuss et al. (2018) ([`crate::dogm`]).
    Dogm,
}

impl TrackerKind {
    /// The name [`Tracker::name`] gives.
    pub fn name(self) -> &'static str {
        match self {
            TrackerKind::Hbof => "hbof",
            TrackerKind::Dogm => "dogm",
        }
    }

    /// The name figures and the report print (`HBOF`, `DS-DOGM`).
    pub fn title(self) -> &'static str {
        match self {
            TrackerKind::Hbof => "HBOF",
            TrackerKind::Dogm => "DS-DOGM",
        }
    }
}

/// A tracker to build: its kind with its settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackerSpec {
    /// An HBOF with these parameters.
    Hbof(HbofParams),
    /// A DS-DOGM with these parameters.
    Dogm(DogmParams),
}

impl TrackerSpec {
    /// The tracker on `geometry`, before its first cycle.
    pub fn build(&self, geometry: GridGeometry) -> Box<dyn Tracker> {
        match self {
            TrackerSpec::Hbof(p) => Box::new(Hbof::new(geometry, *p)),
            TrackerSpec::Dogm(p) => Box::new(Dogm::new(geometry, *p)),
        }
    }

    /// Particles it keeps (what its memory grows with).
    pub fn particles(&self) -> usize {
        match self {
            TrackerSpec::Hbof(p) => p.particles,
            TrackerSpec::Dogm(p) => p.particles + p.newborn_particles,
        }
    }
}

/// Velocity estimate of one dynamic cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellVelocity {
    /// Row-major cell index.
    pub index: u32,
    /// P(occupied, v ≠ 0).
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

/// vᵀΣ⁻¹v of a velocity (or a velocity error) against a 2 × 2 covariance: the DS-DOGM's
/// dynamic test (the mean velocity against its own spread) and the NEES of an estimate.
/// None where Σ is singular — its determinant below 10⁻¹² of the variances' product
/// (relative, so the test does not depend on the units), as with a single particle or no
/// velocity noise.
pub fn mahalanobis2(v: [f64; 2], c: [[f64; 2]; 2]) -> Option<f64> {
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    let scale = c[0][0] * c[1][1];
    let regular = det > 1e-12 * scale && scale > 0.0;
    if !regular {
        return None;
    }
    Some((c[1][1] * v[0] * v[0] - 2.0 * c[0][1] * v[0] * v[1] + c[0][0] * v[1] * v[1]) / det)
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
    /// Velocity estimates of the cells whose dynamic mass exceeds the tracker's threshold,
    /// in cell order.
    fn cell_velocities(&self) -> Vec<CellVelocity>;
    /// The HBOF behind this tracker, for what only the HBOF has (its particles, its
    /// cross-punishment statistics); None for any other tracker.
    fn as_hbof(&self) -> Option<&Hbof> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hbof::HbofParams;

    /// An HBOF seen through the interface answers as it does itself, names itself, and is
    /// the HBOF `as_hbof` gives back.
    #[test]
    fn an_hbof_behind_the_interface_answers_as_itself() {
        let g = GridGeometry::centered(0.0, 0.0, 4.0, 4.0, 0.2);
        let params = HbofParams {
            particles: 2_000,
            ..Default::default()
        };
        let mut t: Box<dyn Tracker> = Box::new(Hbof::new(g, params));
        // A block of cells turns occupied where the grid believed it free, twice, moving
        // one cell between the cycles: births, then velocities.
        for (cycle, first) in [(1, 40u32), (2, 41)] {
            let measurement: Vec<CellMass> = (first..first + 3)
                .map(|index| CellMass {
                    index,
                    mass: Mass::occupied(0.9),
                })
                .collect();
            let prior = vec![Mass::free(0.8); measurement.len()];
            t.step(&TrackerInput {
                measurement: &measurement,
                prior: &prior,
                dt: 0.1,
            });
            assert_eq!(t.cycles(), cycle);
        }
        assert_eq!(t.name(), "hbof");
        assert_eq!(t.name(), TrackerKind::Hbof.name());
        let spec = TrackerSpec::Hbof(params);
        assert_eq!(spec.particles(), 2_000);
        let built = spec.build(g);
        assert_eq!(
            (built.name(), built.geometry(), built.cycles()),
            ("hbof", &g, 0)
        );
        assert_eq!(t.geometry(), &g);
        let h = t.as_hbof().expect("an HBOF");
        assert_eq!(h.particles().len(), 2_000);
        let cells: Vec<u32> = (0..g.len() as u32).collect();
        assert!(t.velocity_of(&cells).is_some());
        assert_eq!(t.velocity_of(&cells), h.velocity_of(&cells));
        let mut dynamic = 0;
        for c in 0..g.len() {
            assert_eq!(t.static_part(c), h.static_part(c));
            assert_eq!(t.dynamic_mass(c), h.dynamic_mass(c));
            assert_eq!(t.cell_velocity(c), h.cell_velocity(c));
            dynamic += usize::from(t.dynamic_mass(c) > 0.0);
        }
        assert!(dynamic >= 3, "{dynamic}");
        let listed = t.cell_velocities();
        assert!(!listed.is_empty());
        assert!(listed
            .iter()
            .all(|v| v.dynamic_mass > params.dynamic_threshold
                && Some(*v) == t.cell_velocity(v.index as usize)));
    }
}
