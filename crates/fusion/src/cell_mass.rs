//! A measurement as the grids take it: sparse, one mass per touched cell, sorted by cell —
//! and the linear merge that combines two such measurements.

use crate::mass::Mass;

/// One cell's new evidence: the row-major cell index and the measured mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellMass {
    /// Row-major index in the grid geometry.
    pub index: u32,
    /// The measurement's mass for the cell.
    pub mass: Mass,
}

/// Merges two measurements sorted by cell (one entry per cell each) into `out`, sorted by
/// cell: a cell in one of them is copied, a cell in both gets `both(a's mass, b's mass)`.
pub fn merge_by_cell(
    a: &[CellMass],
    b: &[CellMass],
    both: impl Fn(Mass, Mass) -> Mass,
    out: &mut Vec<CellMass>,
) {
    out.clear();
    out.reserve(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].index.cmp(&b[j].index) {
            std::cmp::Ordering::Less => {
                out.push(a[i]);
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                out.push(b[j]);
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                out.push(CellMass {
                    index: a[i].index,
                    mass: both(a[i].mass, b[j].mass),
                });
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
}
