//! Ground truth for the static and dynamic mapping experiments (METHOD.md §5).
//!
//! - [`analytic`]: rasterised from the scene geometry. A cell is OCC where an object's
//!   cross-section inside the obstacle band (0.15–2 m above the ground) covers the cell's
//!   centre, EMP everywhere else in the map. Movers are placed at the frame time. It does
//!   not inherit anything from the sensor model — the honest truth.
//! - [`IdealFusion`]: the thesis's truth [4.1.1]: the same drive seen by a noise-free sensor
//!   and fused without decay, three states. It only knows what the sensors could see.

use dsgrid_fusion::ground::Band;
use dsgrid_fusion::{CellState, GridGeometry, Pipeline, PipelineConfig};
use dsgrid_sim::world::{Placed, Ray};
use dsgrid_sim::{Scenario, Simulator};
use nalgebra::{Point3, Vector3};

use crate::bridge;

/// Marks as OCC every cell whose centre's vertical segment through the obstacle band meets
/// one of `solids`; other cells keep their state. Only cells under each solid's bounding
/// box are tested.
pub fn rasterize(
    solids: &[Placed],
    band: &Band,
    geometry: &GridGeometry,
    states: &mut [CellState],
) {
    let (lo, hi) = (
        band.ground_z + band.ground_max,
        band.ground_z + band.obstacle_max,
    );
    for s in solids {
        if s.aabb.maxs.z < lo || s.aabb.mins.z > hi {
            continue;
        }
        let Some((cols, rows)) = geometry.cell_span(
            f64::from(s.aabb.mins.x),
            f64::from(s.aabb.mins.y),
            f64::from(s.aabb.maxs.x),
            f64::from(s.aabb.maxs.y),
        ) else {
            continue;
        };
        for iy in rows {
            for ix in cols.clone() {
                let (x, y) = geometry.center_of(ix, iy);
                let ray = Ray::new(Point3::new(x as f32, y as f32, lo), Vector3::z());
                if s.cast(&ray, hi - lo).is_some() {
                    states[iy * geometry.width + ix] = CellState::Occupied;
                }
            }
        }
    }
}

/// Analytic truth of the static world: OCC under objects in the band, EMP elsewhere.
pub fn analytic_static(sim: &Simulator, band: &Band, geometry: &GridGeometry) -> Vec<CellState> {
    let mut states = vec![CellState::Empty; geometry.len()];
    rasterize(sim.scene().objects(), band, geometry, &mut states);
    states
}

/// Analytic truth at time `t`: the static truth plus the movers where they are then.
pub fn analytic(
    sim: &Simulator,
    static_truth: &[CellState],
    band: &Band,
    geometry: &GridGeometry,
    t: f64,
) -> Vec<CellState> {
    let mut states = static_truth.to_vec();
    rasterize(&sim.movers_at(t), band, geometry, &mut states);
    states
}

/// The scenario as a noise-free sensor sees it: no range noise, no dropout, no error model
/// (every ray that hits returns), exact pose.
pub fn noise_free(scenario: &Scenario) -> Scenario {
    let mut s = scenario.clone();
    for l in &mut s.sensors {
        l.range_noise_std = 0.0;
        l.dropout = 0.0;
        l.errors = None;
    }
    s.ego.pose_error = dsgrid_sim::scenario::PoseError::None;
    s.ego.planar_estimate = false;
    s
}

/// The thesis-style truth: noise-free frames into a DS pipeline that never decays.
pub struct IdealFusion {
    sim: Simulator,
    pipeline: Pipeline,
}

impl IdealFusion {
    /// An ideal fusion of `scenario` on `geometry` with `config`'s ground separation and
    /// sensor model, β = 1.
    pub fn new(
        scenario: &Scenario,
        config: &PipelineConfig,
        geometry: GridGeometry,
    ) -> IdealFusion {
        let mut ideal = *config;
        ideal.decay.beta = 1.0;
        IdealFusion {
            sim: Simulator::new(&noise_free(scenario)),
            pipeline: Pipeline::new(&ideal, geometry),
        }
    }

    /// Moves the truth's grid with the vehicle ([`Pipeline::follow`]).
    pub fn follow(&mut self, x: f64, y: f64) {
        self.pipeline.follow(x, y);
    }

    /// Adds frame `k` and returns the truth states after it.
    pub fn step(&mut self, k: usize) -> Vec<CellState> {
        for scan in &self.sim.frame(k).scans {
            let (points, origin) = bridge::estimated_world_points(scan);
            self.pipeline.add_scan(&points, &origin);
        }
        self.pipeline.end_cycle();
        crate::metrics::ds_states(self.pipeline.grid())
    }
}
