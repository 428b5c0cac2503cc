//! Sensor models: one labelled scan → sparse (cell, mass) measurements (METHOD.md §3.2–3.3).
//!
//! The grid knows nothing about sensors; a [`SensorModel`] turns a scan into evidence per
//! cell (thesis "Sensor Model Base", App. D). Cells are independent. Per cell and scan the
//! model counts ground points n_G and obstacle points n_O and assigns
//!
//! | case | m(O) | m(F) | m(Ω) |
//! |---|---|---|---|
//! | no points | 0 | 0 | 1 |
//! | ground only | 0 | 1 − α_MD^n_G | α_MD^n_G |
//! | obstacle (n_O > 0) | 1 − α_FA^n_O | 0 | α_FA^n_O |
//!
//! with the false-alarm rate α_FA and the missed-detection rate α_MD = 1 − A_beam / A_cell
//! of the beam footprint on the ground (Eq. 2.12–2.13), either averaged over 2–30 m
//! (`Mean`, what the thesis ran) or per ground point (`PerPoint`: m(F) = 1 − Π α_MD,i).
//! The [`FaultTolerant`] variant ([`fault_tolerant`]) spreads each point over the cells
//! around it with a Gaussian of the pose uncertainty (Eq. 2.14), giving fractional counts.

//!
//! Files: [`vlp16`] (the count model and its BPA table), [`free_space`] (the swept free
//! space), [`fault_tolerant`] (the Gaussian kernel).

pub mod fault_tolerant;
pub mod free_space;
pub mod vlp16;

pub use fault_tolerant::{
    FaultTolerant, FaultTolerantParams, COUNT_CUTOFF, MAX_RANGE, OFFSETS, RANGE_BAND, STRIPE_CELLS,
};
pub use free_space::{sweep_free_space, FreeSpaceParams, VLP16_COLUMNS};
pub use vlp16::{alpha_md, mean_alpha_md, AlphaMdMode, Counts, Vlp16Model, Vlp16Params};

use nalgebra::Point3;

use crate::cell_mass::CellMass;
use crate::grid::GridGeometry;
use crate::ground::Label;

/// One scan after ground separation, in the world frame.
#[derive(Debug, Clone, Copy)]
pub struct ScanInput<'a> {
    /// Points in the world frame.
    pub points: &'a [Point3<f32>],
    /// One label per point.
    pub labels: &'a [Label],
    /// Laser origin in the world frame: one per point, or a single one for the whole scan.
    pub origins: &'a [Point3<f32>],
    /// World z of the ground level (for the sensor height in α_MD).
    pub ground_z: f32,
}

impl ScanInput<'_> {
    /// The laser origin of point `i`: its own, or the scan's single origin.
    pub fn origin(&self, i: usize) -> &Point3<f32> {
        if self.origins.len() == self.points.len() {
            &self.origins[i]
        } else {
            &self.origins[0]
        }
    }
}

/// Turns one scan into evidence for the cells it saw.
pub trait SensorModel: Send + Sync {
    /// Writes the measurement of `scan` on `geometry` into `out` (cleared first), one
    /// entry per cell with evidence, ordered by cell index. Points outside the grid are
    /// ignored.
    fn measure(&self, scan: &ScanInput<'_>, geometry: &GridGeometry, out: &mut Vec<CellMass>);
}
