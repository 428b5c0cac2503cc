//! Ground separation (METHOD.md §2): split a point cloud into ground and obstacle points.
//!
//! Three interchangeable methods behind one trait, [`GroundSeparator`]:
//! - [`CubicFilter`] — static height thresholds in the world frame (thesis default);
//! - [`ZDifference`] — per-cell height spread (thesis Algorithm 2);
//! - [`RansacPlane`] — fit the ground plane and measure heights along its normal, which
//!   compensates a vehicle roll or pitch the pose estimate does not contain (Fig. 4.6).
//!
//! All of them drop points above the obstacle band (default 2 m, the vehicle's height
//! [1.1.3]): overhanging canopies and tree crowns are not obstacles for the vehicle.

mod band;
mod cubic;
mod ransac;
mod separator;
mod zdiff;

pub use band::Band;
pub use cubic::CubicFilter;
pub use ransac::{Plane, RansacParams, RansacPlane};
pub use separator::{GroundMethod, GroundSeparator, Label};
pub use zdiff::{cell_height_ranges, CellHeights, ZDiffParams, ZDifference};
