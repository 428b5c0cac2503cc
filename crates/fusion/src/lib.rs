//! # dsgrid-fusion — evidential occupancy grids from LiDAR point clouds
//!
//! **The concept.** A Dempster–Shafer occupancy grid keeps, per cell, how much evidence says
//! *occupied*, how much says *free*, and how much is still *unknown* ([`mass::Mass`]).
//! Unlike a Bayesian grid, "unknown" is explicit: a cell no sensor has seen is not 50 %
//! occupied, it is unobserved — and a path planner can tell known free space from
//! unexplored space (thesis ch. 2, SPEC §3).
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
//! dynamic mass is. [`cluster`] groups dynamic cells into objects afterwards. The tracker
//! sits behind [`hbof::Tracker`], so a second one (e.g. a random-finite-set grid) can take
//! its place.
//!
//! **Plain inputs.** Everything takes points in the world frame, laser origins and a ground
//! height — never simulator types — so recorded data flows through unchanged.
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
pub mod cluster;
pub mod config;
pub mod evidential;
pub mod grid;
pub mod ground;
pub mod hbof;
pub mod io;
pub mod mass;
pub mod rng;
pub mod sensor_model;

pub use config::PipelineConfig;
pub use evidential::{CellMass, EvidentialGrid, FuseStats};
pub use grid::GridGeometry;
pub use mass::{CellState, Mass};

use nalgebra::Point3;

use ground::{CubicFilter, GroundMethod, GroundSeparator, Label, RansacPlane, ZDifference};
use sensor_model::{FaultTolerant, ScanInput, SensorModel, Vlp16Model};

/// Errors of the fusion crate.
#[derive(Debug, thiserror::Error)]
pub enum FusionError {
    /// A config file does not parse.
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// File name.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser expected.
        message: String,
    },
    /// A config value is out of range.
    #[error("{file}: {field}: {message}")]
    Config {
        /// File name.
        file: String,
        /// Field path.
        field: String,
        /// The rule.
        message: String,
    },
    /// A map file is malformed.
    #[error("{path}: {message}")]
    Map {
        /// The file (stem).
        path: String,
        /// What is wrong.
        message: String,
    },
    /// An input file could not be read (missing, not a regular file, over the input cap).
    #[error("{0}")]
    Read(dsgrid_io::read::ReadError),
    /// An I/O error on a named path.
    #[error("{path}: {cause}")]
    Io {
        /// The path.
        path: String,
        /// The operating-system error.
        cause: std::io::Error,
    },
}

/// The ground separator a config selects.
pub fn separator(config: &PipelineConfig, geometry: &GridGeometry) -> Box<dyn GroundSeparator> {
    match config.ground.method {
        GroundMethod::Cubic => Box::new(CubicFilter {
            params: config.ground.cubic,
        }),
        GroundMethod::ZDifference => Box::new(ZDifference::for_grid(config.ground.zdiff, geometry)),
        GroundMethod::Ransac => Box::new(RansacPlane {
            params: config.ground.ransac,
        }),
    }
}

/// The sensor model a config selects.
pub fn sensor_model(config: &PipelineConfig) -> Box<dyn SensorModel> {
    if config.use_fault_tolerant {
        Box::new(FaultTolerant {
            params: config.fault_tolerant,
        })
    } else {
        Box::new(Vlp16Model {
            params: config.sensor_model,
        })
    }
}

/// The DS mapping pipeline: ground separation → sensor model → Dempster fusion, with decay
/// once per cycle.
pub struct Pipeline {
    grid: EvidentialGrid,
    separator: Box<dyn GroundSeparator>,
    model: Box<dyn SensorModel>,
    ground_z: f32,
    labels: Vec<Label>,
    measurement: Vec<CellMass>,
}

impl Pipeline {
    /// A pipeline on an empty grid.
    pub fn new(config: &PipelineConfig, geometry: GridGeometry) -> Pipeline {
        Pipeline {
            grid: EvidentialGrid::new(geometry, config.decay.beta),
            separator: separator(config, &geometry),
            model: sensor_model(config),
            ground_z: config.ground.cubic.band.ground_z,
            labels: Vec::new(),
            measurement: Vec::new(),
        }
    }

    /// Fuses one scan: points in the world frame, laser origins (one per point or one for
    /// all). Several scans of one cycle are added one after the other.
    pub fn add_scan(&mut self, points: &[Point3<f32>], origins: &[Point3<f32>]) -> FuseStats {
        self.separator.separate(points, &mut self.labels);
        let scan = ScanInput {
            points,
            labels: &self.labels,
            origins,
            ground_z: self.ground_z,
        };
        self.model
            .measure(&scan, self.grid.geometry(), &mut self.measurement);
        self.grid.fuse(&self.measurement)
    }

    /// Ends a cycle: the decay step.
    pub fn end_cycle(&mut self) {
        self.grid.decay();
    }

    /// The evidential grid.
    pub fn grid(&self) -> &EvidentialGrid {
        &self.grid
    }

    /// Labels of the last scan's points.
    pub fn labels(&self) -> &[Label] {
        &self.labels
    }

    /// The last scan's measurement.
    pub fn measurement(&self) -> &[CellMass] {
        &self.measurement
    }
}
