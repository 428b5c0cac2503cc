//! What a sensor model takes (one separated scan) and what it is (a scan → evidence per cell).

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
