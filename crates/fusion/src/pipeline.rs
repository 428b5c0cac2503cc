//! The DS mapping pipeline of one scan — self-filter, ground separation, sensor model,
//! Dempster fusion — and the factories that build a config's separator and sensor model.

use nalgebra::Point3;

use crate::cell_mass::CellMass;
use crate::config::PipelineConfig;
use crate::evidential::{EvidentialGrid, FuseStats};
use crate::grid::GridGeometry;
use crate::ground::{CubicFilter, GroundMethod, GroundSeparator, Label, RansacPlane, ZDifference};
use crate::self_filter::SelfFilter;
use crate::sensor_model::{FaultTolerant, ScanInput, SensorModel, Vlp16Model};

/// The ground separator a config selects.
pub fn separator(config: &PipelineConfig, geometry: &GridGeometry) -> Box<dyn GroundSeparator> {
    match config.ground.method {
        GroundMethod::Cubic => Box::new(CubicFilter {
            band: config.ground.band,
        }),
        GroundMethod::ZDifference => Box::new(ZDifference::for_grid(
            config.ground.zdiff,
            config.ground.band,
            geometry,
        )),
        GroundMethod::Ransac => Box::new(RansacPlane {
            params: config.ground.ransac,
            band: config.ground.band,
        }),
    }
}

/// The sensor model a config selects.
pub fn sensor_model(config: &PipelineConfig) -> Box<dyn SensorModel> {
    if config.use_fault_tolerant {
        Box::new(FaultTolerant {
            params: config.fault_tolerant,
            model: config.sensor_model,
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
    self_filter: SelfFilter,
    /// The scan's points and origins after the self-filter (reused buffers).
    kept: (Vec<Point3<f32>>, Vec<Point3<f32>>),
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
            ground_z: config.ground.band.ground_z,
            self_filter: config.self_filter,
            kept: (Vec::new(), Vec::new()),
            labels: Vec::new(),
            measurement: Vec::new(),
        }
    }

    /// Fuses one scan: points in the world frame, laser origins (one per point or one for
    /// all). Several scans of one cycle are added one after the other.
    pub fn add_scan(&mut self, points: &[Point3<f32>], origins: &[Point3<f32>]) -> FuseStats {
        let mut measurement = std::mem::take(&mut self.measurement);
        self.measure(points, origins, &mut measurement);
        let stats = self.grid.fuse(&measurement);
        self.measurement = measurement;
        stats
    }

    /// Separates and measures one scan without fusing it: its evidence per cell into `out`
    /// (for callers that combine several scans, or hand the measurement to a tracker, first).
    pub fn measure(
        &mut self,
        points: &[Point3<f32>],
        origins: &[Point3<f32>],
        out: &mut Vec<CellMass>,
    ) {
        let mut kept = std::mem::take(&mut self.kept);
        let (points, origins) = if self.self_filter.is_off() {
            (points, origins)
        } else {
            self.self_filter
                .apply(points, origins, &mut kept.0, &mut kept.1);
            (kept.0.as_slice(), kept.1.as_slice())
        };
        self.separator.separate(points, &mut self.labels);
        let scan = ScanInput {
            points,
            labels: &self.labels,
            origins,
            ground_z: self.ground_z,
        };
        self.model.measure(&scan, self.grid.geometry(), out);
        self.kept = kept;
    }

    /// Fuses a measurement (sorted by cell) into the grid.
    pub fn fuse(&mut self, measurement: &[CellMass]) -> FuseStats {
        self.grid.fuse(measurement)
    }

    /// Moves the grid with the vehicle ([`EvidentialGrid::follow`]); the scans after it are
    /// measured on the moved grid.
    pub fn follow(&mut self, x: f64, y: f64) {
        self.grid.follow(x, y);
    }

    /// Ends a cycle: the decay step.
    pub fn end_cycle(&mut self) {
        self.grid.decay();
    }

    /// The evidential grid, the pipeline ended.
    pub fn into_grid(self) -> EvidentialGrid {
        self.grid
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
