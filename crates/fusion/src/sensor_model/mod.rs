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
mod scan;
pub mod vlp16;

pub use fault_tolerant::{
    FaultTolerant, FaultTolerantParams, COUNT_CUTOFF, OFFSETS, RANGE_BAND, STRIPE_CELLS,
};
pub use free_space::{sweep_free_space, FreeSpaceParams, VLP16_COLUMNS};
pub use scan::{ScanInput, SensorModel};
pub use vlp16::{alpha_md, mean_alpha_md, AlphaMdMode, Counts, Vlp16Model, Vlp16Params, MAX_RANGE};
