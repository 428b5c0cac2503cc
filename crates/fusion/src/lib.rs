//! # dsgrid-fusion — evidential occupancy grids from LiDAR point clouds
//!
//! **The concept.** A Dempster–Shafer occupancy grid keeps, per cell, how much evidence says
//! *occupied*, how much says *free*, and how much is still *unknown* ([`mass::Mass`]).
//! Unlike a Bayesian grid, "unknown" is explicit: a cell no sensor has seen is not 50 %
//! occupied, it is unobserved — and a path planner can tell known free space from
//! unexplored space (thesis ch. 2, METHOD.md §3).
//!
//! **The pipeline** for one scan: [`ground`] separation labels points as ground or
//! obstacle → a [`sensor_model`](mod@sensor_model) turns the labelled points into evidence per cell →
//! [`evidential::EvidentialGrid::fuse`] combines it with the prior by Dempster's rule → after
//! each cycle the grid decays towards unknown. [`baseline`] holds the two methods it is
//! compared with (the thesis's Z-difference detector and a Bayesian log-odds grid).
//!
//! **Dynamic objects.** [`hbof`] tracks velocities per cell without segmenting or
//! associating objects: velocity particles carry occupancy from cell to cell, an occupied
//! measurement where the grid believed free space (the appearing conflict) spawns particles
//! of unknown velocity, and a fixed number of particles is redrawn every cycle where the
//! dynamic mass is. [`cluster`] groups dynamic cells into objects afterwards. Trackers
//! sit behind one interface, [`tracker::Tracker`] (its input, per-cell masses and
//! velocities), apart from any implementation, so a second one (e.g. a random-finite-set
//! grid) can take the HBOF's place.
//!
//! **Plain inputs.** Everything takes points in the world frame, laser origins and a ground
//! height — never simulator types — so recorded data flows through unchanged. A sweep's
//! returns are placed in the world each at its own firing time by [`deskew::Sweep`], from
//! whatever poses the caller has (odometry's motion over the revolution, a trajectory).
//!
//! ```
//! use dsgrid_fusion::{Pipeline, PipelineConfig};
//! use dsgrid_fusion::mass::CellState;
//! use nalgebra::Point3;
//!
//! let config = PipelineConfig::default(); // thesis values
//! let mut pipeline = Pipeline::new(&config, config.grid.geometry());
//! // A pole at (5, 0) and ground around it, seen from a sensor 1.9 m up.
//! let mut points = vec![Point3::new(5.0, 0.0, 0.5), Point3::new(5.0, 0.0, 1.2)];
//! points.extend((0..20).map(|i| Point3::new(3.0 + 0.01 * i as f32, 1.0, 0.0)));
//! let origin = [Point3::new(0.0, 0.0, 1.9)];
//! for _ in 0..5 {
//!     pipeline.add_scan(&points, &origin);
//!     pipeline.end_cycle();
//! }
//! let g = pipeline.grid();
//! let pole = g.geometry().index_of(5.0, 0.0).unwrap();
//! assert_eq!(g.state_at(pole), CellState::Occupied);
//! let ground = g.geometry().index_of(3.05, 1.0).unwrap();
//! assert_eq!(g.state_at(ground), CellState::Empty);
//! ```

pub mod baseline;
pub mod cell_mass;
pub mod cluster;
pub mod config;
pub mod decision;
pub mod deskew;
pub mod dogm;
mod error;
pub mod evidential;
pub mod grid;
pub mod ground;
pub mod hbof;
pub mod label;
pub mod map_server;
pub mod mass;
pub mod math;
pub mod particles;
mod pipeline;
pub mod rng;
pub mod rules;
pub mod self_filter;
pub mod sensor_model;
pub mod tracker;
pub mod trackers;
pub mod window;

pub use cell_mass::CellMass;
pub use config::PipelineConfig;
pub use error::FusionError;
pub use evidential::{EvidentialGrid, FuseStats};
pub use grid::GridGeometry;
pub use mass::{CellState, Mass};
pub use pipeline::{sensor_model, separator, Pipeline};
