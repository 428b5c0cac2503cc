//! What a mapping run is given (the scenario, config, grid, frames and outputs) and what it
//! gives back (the confusion counts per frame), with the grid fitted to a scenario and the
//! memory budget it is checked against.

use dsgrid_fusion::baseline::OctoMapGrid;
use dsgrid_fusion::{GridGeometry, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

use crate::metrics::Confusion;
use crate::EvalError;

/// The algorithms compared, in table order.
pub const ALGORITHMS: [&str; ALGORITHM_COUNT] =
    ["ds_mean", "ds_per_point", "zdiff", "log_odds", "octomap"];
/// How many algorithms are compared.
pub const ALGORITHM_COUNT: usize = 5;
/// The truths, in table order.
pub const TRUTHS: [&str; 2] = ["thesis", "analytic"];

/// What to run.
#[derive(Debug, Clone)]
pub struct MappingSetup {
    /// The scenario.
    pub scenario: Scenario,
    /// Pipeline parameters (the grid is placed by `geometry`; with `grid.follow_vehicle`
    /// every map and truth follows the vehicle from there).
    pub config: PipelineConfig,
    /// The evaluated map (where it starts, when it follows the vehicle).
    pub geometry: GridGeometry,
    /// Frames to run (all when `None`).
    pub frames: Option<usize>,
    /// Frames to render as PNG.
    pub render_frames: Vec<usize>,
    /// Render an animated GIF of the run (every `gif_every`-th frame; 0: none).
    pub gif_every: usize,
    /// Where the vehicle poses come from (default: the scenario's estimated poses).
    pub poses: crate::poses::PoseChoice,
    /// Write every algorithm's final map into `maps/` ([`export_maps`](crate::drive::mapping::export_maps)).
    pub export_maps: bool,
    /// Run the DS-against-Bayes ablation alongside ([`crate::drive::ablation`]).
    pub ablation: bool,
}

/// Per-frame confusion of every algorithm against every truth.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingResult {
    /// Frame times in seconds.
    pub times: Vec<f64>,
    /// `confusion[frame][truth][algorithm]`.
    pub confusion: Vec<[[Confusion; ALGORITHM_COUNT]; 2]>,
    /// Cell area in m².
    pub cell_area: f64,
}

impl MappingResult {
    /// Mean over frames of a quantity of one truth/algorithm pair.
    pub fn mean(&self, truth: usize, algo: usize, q: impl Fn(&Confusion) -> f64) -> f64 {
        let n = self.confusion.len().max(1) as f64;
        self.confusion
            .iter()
            .map(|c| q(&c[truth][algo]))
            .sum::<f64>()
            / n
    }
}

/// The stage of the OctoMap baseline's updates in a mapping run's cost: a task inside the
/// `fuse` phase, so `fuse` less it is what the run's maps cost without the baseline.
pub const OCTOMAP_STAGE: &str = "fuse: octomap";

/// Peak memory of a mapping run per grid cell besides the OctoMap grid's, bytes: measured
/// as the growth of the peak resident size of `dsgrid run scenarios/urban_static.ron` from
/// 0.1 m to 0.05 m cells (72 B per cell: two DS grids, the log-odds grid, the truth rasters,
/// the renderings), rounded up.
pub const BYTES_PER_CELL: u64 = 80;

/// Refuses, before anything is allocated, a mapping grid whose memory exceeds the budget
/// ([`dsgrid_io::budget`]), naming the extent and resolution that drive it: per cell
/// [`BYTES_PER_CELL`] and, where an OctoMap grid over `octomap_band` is kept, its voxel
/// column ([`OctoMapGrid::bytes_per_column`], every column observed).
pub fn check_budget(
    g: &GridGeometry,
    octomap_band: Option<&dsgrid_fusion::ground::Band>,
) -> Result<(), EvalError> {
    let cells = g.width as f64 * g.height as f64;
    let voxels = octomap_band.map_or(0, |b| OctoMapGrid::bytes_per_column(g.resolution, b));
    let per_cell = (BYTES_PER_CELL as usize + voxels) as f64;
    let driver = format!(
        "{}: the scene's extent (objects, ego and movers over the whole run, plus margin) at grid.resolution",
        g.describe()
    );
    dsgrid_io::budget::memory(
        "the mapping grids",
        &driver,
        dsgrid_io::budget::product(&[cells, per_cell]),
    )?;
    Ok(())
}

/// How far past the scene's extent (objects, ego and movers over the run) each use of
/// [`scene_geometry`] reaches, metres: the one home of these margins.
pub mod margin {
    /// `dsgrid run` on a user's scenario: room for ground returns past the outermost
    /// object, whatever the scene.
    pub const USER_RUN: f64 = 20.0;
    /// The bundled `urban_static` street, closed by buildings on both sides.
    pub const URBAN_STATIC: f64 = 10.0;
    /// `roll_turn`: the rolled body throws the low rings' ground returns far to the side.
    pub const ROLL_TURN: f64 = 25.0;
    /// `pose_error`: scored per range band around the objects only.
    pub const POSE_ERROR: f64 = 5.0;
}

/// A geometry that covers the scenario's objects and ego path with a margin ([`margin`]),
/// its origin at a multiple of the resolution.
pub fn scene_geometry(sim: &Simulator, resolution: f64, margin: f64) -> GridGeometry {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut grow = |x: f64, y: f64| {
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    };
    for o in sim.scene().objects() {
        grow(f64::from(o.aabb.mins.x), f64::from(o.aabb.mins.y));
        grow(f64::from(o.aabb.maxs.x), f64::from(o.aabb.maxs.y));
    }
    for k in 0..sim.frame_count() {
        let p = sim.ego_pose(sim.frame_time(k)).translation.vector;
        grow(p.x, p.y);
        for m in sim.mover_truth(sim.frame_time(k)) {
            grow(
                f64::from(m.pose.translation.x),
                f64::from(m.pose.translation.y),
            );
        }
    }
    let mut g = GridGeometry::centered(
        (x0 + x1) / 2.0,
        (y0 + y1) / 2.0,
        (x1 - x0) + 2.0 * margin,
        (y1 - y0) + 2.0 * margin,
        resolution,
    );
    // Cell borders at multiples of the resolution, as OctoMap's voxel keys and most map
    // tools have them (the shift is less than a cell; the margin absorbs it).
    g.origin_x = (g.origin_x / resolution).floor() * resolution;
    g.origin_y = (g.origin_y / resolution).floor() * resolution;
    g
}

/// The window of a grid that follows the vehicle (`grid.follow_vehicle`): `grid`'s size at
/// its resolution, its cell borders at multiples of the resolution as
/// [`scene_geometry`]'s are; where it starts does not matter (it is centred on the vehicle
/// before the first frame).
pub fn window_geometry(grid: &dsgrid_fusion::config::GridParams) -> GridGeometry {
    let mut g = grid.geometry();
    let res = g.resolution;
    g.origin_x = (g.origin_x / res).floor() * res;
    g.origin_y = (g.origin_y / res).floor() * res;
    g
}
