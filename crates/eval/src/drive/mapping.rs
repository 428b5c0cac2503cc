//! Static mapping comparison (thesis §4.1, Fig. 4.3): one drive, five algorithms fed from
//! the same cubic-filtered points — DS with α_MD `mean`, DS with α_MD `per_point`, the
//! Z-difference detector, the Bayesian log-odds grid and the same grid clearing every
//! beam's path as OctoMap does — scored per frame against the thesis-style truth
//! (noise-free ideal fusion) and the analytic truth (scene geometry).

use dsgrid_fusion::baseline::{LogOddsGrid, OctoMapGrid, ZDiffDetector};
use dsgrid_fusion::ground::{CubicFilter, GroundSeparator};
use dsgrid_fusion::sensor_model::AlphaMdMode;
use dsgrid_fusion::{CellState, GridGeometry, Pipeline, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

use crate::cost::Meter;
use crate::metrics::{ds_states, Confusion, STATE_NAMES};
use crate::output::{f, Claim, ExperimentReport, OutDir, Progress};
use crate::plot::{write_panels, LineChart, Series, PALETTE};
use crate::render::{self, View};
use crate::truth::{analytic, analytic_static, IdealFusion};
use crate::verdict::{Effect, Verdict};
use crate::{bridge, EvalError};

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
    /// Write every algorithm's final map into `maps/` ([`export_maps`]).
    pub export_maps: bool,
    /// Run the DS-against-Bayes ablation alongside ([`crate::drive::ablation`]).
    pub ablation: bool,
}

/// Every algorithm's map as nav_msgs/OccupancyGrid values (row-major from the origin cell),
/// in [`ALGORITHMS`] order: the DS grids as their map_server export, the Z-difference
/// detector 100 / 0, the log-odds grids their probability in percent (−1 never observed).
pub fn occupancy_values(
    ds: [&dsgrid_fusion::EvidentialGrid; 2],
    zdiff: &[CellState],
    log_odds: &LogOddsGrid,
    octomap: &OctoMapGrid,
) -> [Vec<i8>; ALGORITHM_COUNT] {
    let percent = |state: &dyn Fn(usize) -> CellState, p: &dyn Fn(usize) -> f64| -> Vec<i8> {
        (0..zdiff.len())
            .map(|i| log_odds_value(state(i), p(i)))
            .collect()
    };
    [
        ds[0].to_occupancy_grid(),
        ds[1].to_occupancy_grid(),
        zdiff
            .iter()
            .map(|s| if *s == CellState::Occupied { 100 } else { 0 })
            .collect(),
        percent(&|i| log_odds.state(i), &|i| log_odds.probability(i)),
        percent(&|i| octomap.state(i), &|i| octomap.probability(i)),
    ]
}

/// A log-odds cell as a nav_msgs value: −1 unobserved, else its probability in percent,
/// an occupied cell at least 51 as the DS export has it
/// ([`dsgrid_fusion::map_server::occupancy_value`]; a free cell's p < 1/2 rounds to at
/// most 50).
fn log_odds_value(state: CellState, p: f64) -> i8 {
    let v = (100.0 * p).round() as i8;
    match state {
        CellState::Unknown => -1,
        CellState::Occupied => v.max(dsgrid_fusion::map_server::OCCUPIED_MIN),
        CellState::Empty => v,
    }
}

/// Writes the final maps into `out/maps/`: per algorithm `ALG.pgm` + `ALG.yaml` (ROS
/// map_server), `ALG_occupancy.npy` (int8, shape (height, width), row 0 the origin's row:
/// the nav_msgs/OccupancyGrid data), and for the DS grids `ALG_masses.npy` (float32,
/// shape (height, width, 2): m(O), m(F)); the resolution and origin are in the YAML.
pub fn export_maps(
    out: &OutDir,
    g: &GridGeometry,
    values: &[Vec<i8>; ALGORITHM_COUNT],
    ds: [&dsgrid_fusion::EvidentialGrid; 2],
) -> Result<(), EvalError> {
    let dir = out.path("maps");
    dsgrid_sim::export::create_dir(&dir)?;
    let npy = |name: String, bytes: Option<Vec<u8>>| -> Result<(), EvalError> {
        let path = dir.join(name);
        let bytes = bytes.expect("shape from the grid");
        Ok(dsgrid_io::temp::write_atomic(&path, &bytes)?)
    };
    for (algo, v) in ALGORITHMS.iter().zip(values) {
        dsgrid_fusion::map_server::write_map_server(&dir.join(algo), g, v)?;
        npy(
            format!("{algo}_occupancy.npy"),
            dsgrid_formats::npy::encode(&[g.height, g.width], v),
        )?;
    }
    for (algo, grid) in ALGORITHMS.iter().zip(ds) {
        let mut masses = vec![0.0f32; 2 * g.len()];
        for i in 0..g.len() {
            let m = grid.mass_at(i);
            masses[2 * i] = m.occupied as f32;
            masses[2 * i + 1] = m.free as f32;
        }
        npy(
            format!("{algo}_masses.npy"),
            dsgrid_formats::npy::encode(&[g.height, g.width, 2], &masses),
        )?;
    }
    Ok(())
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

/// The five maps of a run (DS with α_MD mean and per point, Z-difference, log-odds,
/// OctoMap), fed the same scans.
struct Maps {
    ds_mean: Pipeline,
    ds_pp: Pipeline,
    log_odds: LogOddsGrid,
    octomap: OctoMapGrid,
    zdiff: ZDiffDetector,
    cubic: CubicFilter,
    band: dsgrid_fusion::ground::Band,
    g: GridGeometry,
}

impl Maps {
    /// The maps of `config` (its ground separation the cubic filter) on `g`.
    fn new(config: &PipelineConfig, g: GridGeometry) -> Maps {
        let mut per_point = *config;
        per_point.sensor_model.alpha_md = AlphaMdMode::PerPoint;
        Maps {
            ds_mean: Pipeline::new(config, g),
            ds_pp: Pipeline::new(&per_point, g),
            log_odds: LogOddsGrid::new(g, config.log_odds),
            octomap: OctoMapGrid::new(g, &config.ground.band, &config.log_odds),
            zdiff: ZDiffDetector {
                params: config.zdiff_detector,
                band: config.ground.band,
            },
            cubic: CubicFilter {
                band: config.ground.band,
            },
            band: config.ground.band,
            g,
        }
    }

    /// Moves every map with the vehicle, onto the same window of the same lattice (the DS
    /// maps by ring-buffer slots, the Bayesian grids by copying their cells along).
    fn follow(&mut self, x: f64, y: f64) {
        self.ds_mean.follow(x, y);
        self.ds_pp.follow(x, y);
        self.log_odds.follow(x, y);
        self.octomap.follow(x, y);
        self.g = *self.ds_mean.grid().geometry();
        debug_assert_eq!(self.g, *self.log_odds.geometry());
        debug_assert_eq!(self.g, *self.octomap.geometry());
    }

    /// One frame's scans into every map (and the ablation's); the five maps' cell states
    /// after it, in [`ALGORITHMS`] order. The OctoMap baseline's updates are metered apart
    /// as the task [`OCTOMAP_STAGE`] (what the baseline costs the run).
    fn add_frame(
        &mut self,
        clouds: &[bridge::WorldScan],
        ablation: Option<&mut crate::drive::ablation::Ablation>,
        meter: &Meter,
    ) -> [Vec<CellState>; ALGORITHM_COUNT] {
        let (g, band) = (self.g, self.band);
        // Every map takes the frame's scans in order; the maps are independent of each
        // other and run in parallel (each one's updates in the order they had alone).
        let labels: Vec<Vec<dsgrid_fusion::ground::Label>> = clouds
            .iter()
            .map(|(points, _)| {
                let mut labels = Vec::new();
                self.cubic.separate(points, &mut labels);
                labels
            })
            .collect();
        let scans: Vec<dsgrid_fusion::sensor_model::ScanInput<'_>> = clouds
            .iter()
            .zip(&labels)
            .map(
                |((points, origin), labels)| dsgrid_fusion::sensor_model::ScanInput {
                    points,
                    labels,
                    origins: origin,
                    ground_z: band.ground_z,
                },
            )
            .collect();
        let ds = |p: &mut Pipeline| {
            for (points, origin) in clouds {
                p.add_scan(points, origin);
            }
            p.end_cycle();
        };
        let (ds_mean, ds_pp) = (&mut self.ds_mean, &mut self.ds_pp);
        let (log_odds, octomap) = (&mut self.log_odds, &mut self.octomap);
        rayon::join(
            || rayon::join(|| ds(ds_mean), || ds(ds_pp)),
            || {
                rayon::join(
                    || {
                        meter.task(OCTOMAP_STAGE, || {
                            for scan in &scans {
                                octomap.update(scan);
                            }
                        })
                    },
                    || {
                        for scan in &scans {
                            log_odds.update(scan);
                        }
                        log_odds.end_cycle();
                        if let Some(a) = ablation {
                            for scan in &scans {
                                a.add_scan(scan.points, scan.origins, scan.labels, band.ground_z);
                            }
                            a.end_cycle();
                        }
                    },
                )
            },
        );
        let refs: Vec<&[nalgebra::Point3<f32>]> = clouds.iter().map(|c| c.0.as_slice()).collect();
        let mut zd = vec![CellState::Empty; g.len()];
        for i in self.zdiff.detect(&refs, &g) {
            zd[i as usize] = CellState::Occupied;
        }
        use rayon::prelude::*;
        let (log_odds, octomap) = (&self.log_odds, &self.octomap);
        let ((lo, om), (ds_mean, ds_pp)) = rayon::join(
            || {
                rayon::join(
                    || {
                        (0..g.len())
                            .into_par_iter()
                            .map(|i| log_odds.state(i))
                            .collect()
                    },
                    || {
                        (0..g.len())
                            .into_par_iter()
                            .map(|i| octomap.state(i))
                            .collect()
                    },
                )
            },
            || {
                rayon::join(
                    || ds_states(self.ds_mean.grid()),
                    || ds_states(self.ds_pp.grid()),
                )
            },
        );
        [ds_mean, ds_pp, zd, lo, om]
    }

    /// The five maps as nav_msgs values (Z-difference from its `states`).
    fn values(&self, states: &[Vec<CellState>; ALGORITHM_COUNT]) -> [Vec<i8>; ALGORITHM_COUNT] {
        occupancy_values(
            [self.ds_mean.grid(), self.ds_pp.grid()],
            &states[2],
            &self.log_odds,
            &self.octomap,
        )
    }
}

/// Runs the comparison and writes its folder: `confusion.csv`, `summary.csv`, the four
/// panels of Fig. 4.3 per truth, map renderings, `config.ron`, `scenario.ron`.
/// With `bag`, every frame and, once per [`crate::bag_sink::MAP_PERIOD_S`], every
/// algorithm's map and the DS grid's cells go into it too.
pub fn run(
    setup: &MappingSetup,
    out: &OutDir,
    progress: Progress<'_>,
    mut bag: Option<&mut crate::bag_sink::RunBag>,
    meter: &Meter,
) -> Result<(ExperimentReport, MappingResult), EvalError> {
    check_budget(&setup.geometry, Some(&setup.config.ground.band))?;
    let follow = setup.config.grid.follow();
    if follow.is_some() && setup.ablation {
        return Err(EvalError::Fusion(dsgrid_fusion::FusionError::Config {
            file: "the pipeline config".into(),
            field: "grid.follow_vehicle".into(),
            message: "the DS-against-Bayes ablation runs on a fixed grid: set it to false".into(),
        }));
    }
    let sim = Simulator::new(&setup.scenario);
    let mut g = setup.geometry;
    let n = setup
        .frames
        .map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let mut config = setup.config;
    config.ground.method = dsgrid_fusion::ground::GroundMethod::Cubic;
    let mut maps = Maps::new(&config, g);
    let band = config.ground.band;
    let mut ideal = IdealFusion::new(&setup.scenario, &config, g);
    let mut static_truth = analytic_static(&sim, &band, &g);
    let mut result = MappingResult {
        times: Vec::new(),
        confusion: Vec::new(),
        cell_area: g.cell_area(),
    };
    let mut gif = Vec::new();
    let mut ablation = setup
        .ablation
        .then(|| crate::drive::ablation::Ablation::new(&config, g));
    let mut source = setup.poses.source();
    let mut pose_sse = 0.0;
    for k in 0..n {
        let (frame, clouds, pose) = meter.phase("simulate", || {
            let frame = sim.frame(k);
            let pose = source.pose(&frame);
            // The estimate keeps the simulator's own placement (each scan's estimated
            // sensor pose, bit for bit what every experiment's CSVs were made with);
            // another source places the scans through the mounts.
            let placed = match setup.poses {
                crate::poses::PoseChoice::Estimate => bridge::estimated_scans(&frame),
                _ => crate::poses::scans_with_pose(&frame, &pose),
            };
            let clouds = bridge::self_filtered(placed, &config.self_filter);
            (frame, clouds, pose)
        });
        pose_sse +=
            f64::from((pose.translation.vector - frame.ego_true.translation.vector).norm_squared());
        if let Some([dx, dy]) = follow {
            // Every map and both truths on the window centred at the mapping pose.
            meter.phase("truth", || {
                let at = pose.transform_point(&nalgebra::Point3::new(dx as f32, dy as f32, 0.0));
                let (x, y) = (f64::from(at.x), f64::from(at.y));
                maps.follow(x, y);
                ideal.follow(x, y);
                if maps.g != g {
                    g = maps.g;
                    static_truth = analytic_static(&sim, &band, &g);
                }
            });
        }
        let states = meter.phase("fuse", || maps.add_frame(&clouds, ablation.as_mut(), meter));
        let truths = meter.phase("truth", || {
            [
                ideal.step(k),
                analytic(&sim, &static_truth, &band, &g, frame.time),
            ]
        });
        meter.phase("score", || {
            result.times.push(frame.time);
            result.confusion.push(confusion(&truths, &states));
            if let Some(a) = ablation.as_mut() {
                let shared = crate::drive::ablation::Shared {
                    ds: maps.ds_mean.grid(),
                    ds_states: &states[0],
                    log_odds: &states[3],
                    octomap: &states[4],
                };
                a.score(&shared, &truths[1], frame.time);
            }
        });
        meter.phase("write", || {
            export_frame(
                setup,
                out,
                &maps,
                &states,
                bag.as_deref_mut(),
                &frame,
                (k, n),
            )
        })?;
        meter.phase("draw", || {
            render_frame(setup, out, &maps, &clouds, &frame, k, &mut gif)
        })?;
        progress(&setup.scenario.name, k as u64 + 1, n as u64);
    }
    if !gif.is_empty() {
        meter.phase("draw", || {
            render::write_gif(&out.path("run.gif"), &gif, 100 * setup.gif_every as u32)
        })?;
    }
    meter.phase("write", || -> Result<(), EvalError> {
        out.write("config.ron", &config.to_ron())?;
        out.write("scenario.ron", &setup.scenario.to_ron())?;
        write_tables(&result, out)
    })?;
    let mut report = meter.phase("draw", || figures(setup, &result, out))?;
    if let Some(a) = &ablation {
        let extra = meter.phase("draw", || a.write(out))?;
        report.figures.extend(extra.figure);
        report.headline.extend(extra.headline);
        report.notes.extend(extra.notes);
        report.claims.extend(extra.claims);
    }
    report.headline.push((
        format!(
            "poses ({}): RMS position error against the truth, m",
            setup.poses.name()
        ),
        f((pose_sse / n.max(1) as f64).sqrt(), 3),
    ));
    Ok((report, result))
}

/// One frame's confusion counts: per truth and algorithm.
fn confusion(
    truths: &[Vec<CellState>; 2],
    states: &[Vec<CellState>; ALGORITHM_COUNT],
) -> [[Confusion; ALGORITHM_COUNT]; 2] {
    let mut row = [[Confusion::default(); ALGORITHM_COUNT]; 2];
    for (t, truth) in truths.iter().enumerate() {
        for (a, s) in states.iter().enumerate() {
            row[t][a] = Confusion::of(truth, s);
        }
    }
    row
}

/// Frame `k` of `n` into the bag (its maps when due), and the maps' files after the last.
fn export_frame(
    setup: &MappingSetup,
    out: &OutDir,
    maps: &Maps,
    states: &[Vec<CellState>; ALGORITHM_COUNT],
    mut bag: Option<&mut crate::bag_sink::RunBag>,
    frame: &dsgrid_sim::Frame,
    (k, n): (usize, usize),
) -> Result<(), EvalError> {
    let g = maps.g;
    let last = k + 1 == n;
    let bag_maps = bag.as_deref_mut().is_some_and(|b| b.map_due(k, last));
    if bag_maps || (last && setup.export_maps) {
        let values = maps.values(states);
        if let Some(bag) = bag.as_deref_mut().filter(|_| bag_maps) {
            for (algo, v) in ALGORITHMS.iter().zip(&values) {
                bag.map(algo, frame.time, &g, v)?;
            }
            bag.cells(frame.time, maps.ds_mean.grid())?;
        }
        if last && setup.export_maps {
            export_maps(out, &g, &values, [maps.ds_mean.grid(), maps.ds_pp.grid()])?;
        }
    }
    if let Some(bag) = bag {
        bag.frame(frame)?;
    }
    Ok(())
}

/// The DS map rendered at the setup's render frames, and every `gif_every`-th frame into
/// the animation.
fn render_frame(
    setup: &MappingSetup,
    out: &OutDir,
    maps: &Maps,
    clouds: &[bridge::WorldScan],
    frame: &dsgrid_sim::Frame,
    k: usize,
    gif: &mut Vec<render::Image>,
) -> Result<(), EvalError> {
    let ego = frame.ego_true.translation.vector;
    let all_points: Vec<_> = clouds.iter().flat_map(|c| c.0.iter().copied()).collect();
    if setup.render_frames.contains(&k) {
        let view = View {
            center_x: f64::from(ego.x) + 10.0,
            center_y: f64::from(ego.y),
            size_m: 50.0,
            scale: 2,
        };
        let img = render::render(maps.ds_mean.grid(), &all_points, &view);
        render::write_png(&out.path(&format!("map_{k:04}.png")), &img)?;
    }
    if setup.gif_every > 0 && k % setup.gif_every == 0 {
        let view = View {
            center_x: f64::from(ego.x) + 10.0,
            center_y: f64::from(ego.y),
            size_m: 40.0,
            scale: 1,
        };
        gif.push(render::render(maps.ds_mean.grid(), &all_points, &view));
    }
    Ok(())
}

fn write_tables(r: &MappingResult, out: &OutDir) -> Result<(), EvalError> {
    let mut header = vec![
        "frame".to_string(),
        "time_s".to_string(),
        "truth".to_string(),
        "algorithm".to_string(),
    ];
    for t in STATE_NAMES {
        for a in STATE_NAMES {
            header.push(format!("truth_{t}_algo_{a}_cells"));
        }
    }
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut rows = Vec::new();
    for (k, c) in r.confusion.iter().enumerate() {
        for (t, truth) in TRUTHS.iter().enumerate() {
            for (a, algo) in ALGORITHMS.iter().enumerate() {
                let mut row = vec![
                    k.to_string(),
                    f(r.times[k], 3),
                    truth.to_string(),
                    algo.to_string(),
                ];
                row.extend(c[t][a].counts.iter().flatten().map(|v| v.to_string()));
                rows.push(row);
            }
        }
    }
    out.csv("confusion.csv", &header, &rows)?;
    let mut rows = Vec::new();
    for (t, truth) in TRUTHS.iter().enumerate() {
        for (a, algo) in ALGORITHMS.iter().enumerate() {
            let last = r.confusion.last().map(|c| c[t][a]).unwrap_or_default();
            rows.push(vec![
                truth.to_string(),
                algo.to_string(),
                f(
                    r.mean(t, a, |c| {
                        c.get(CellState::Occupied, CellState::Occupied) as f64
                    }),
                    1,
                ),
                f(
                    r.mean(t, a, |c| c.get(CellState::Empty, CellState::Empty) as f64),
                    1,
                ),
                f(
                    r.mean(t, a, |c| {
                        c.get(CellState::Occupied, CellState::Empty) as f64
                    }),
                    1,
                ),
                f(
                    r.mean(t, a, |c| {
                        c.get(CellState::Empty, CellState::Occupied) as f64
                    }),
                    1,
                ),
                f(
                    r.mean(t, a, |c| c.occupied_read_as_empty_m2(r.cell_area)),
                    3,
                ),
                f(r.mean(t, a, |c| c.known_free_m2(r.cell_area)), 1),
                f(last.occ_precision(), 4),
                f(last.occ_recall(), 4),
            ]);
        }
    }
    out.csv(
        "summary.csv",
        &[
            "truth",
            "algorithm",
            "mean_occ_occ_cells",
            "mean_emp_emp_cells",
            "mean_occ_read_emp_cells",
            "mean_emp_read_occ_cells",
            "mean_occupied_read_as_empty_m2",
            "mean_known_free_m2",
            "final_occ_precision",
            "final_occ_recall",
        ],
        &rows,
    )
}

const LABELS: [&str; ALGORITHM_COUNT] = [
    "DS (α_MD mean)",
    "DS (α_MD per point)",
    "Z-difference",
    "log-odds",
    "OctoMap (voxels of the band)",
];

fn figures(
    setup: &MappingSetup,
    r: &MappingResult,
    out: &OutDir,
) -> Result<ExperimentReport, EvalError> {
    use CellState::*;
    let panels = [
        ("truth OCC / algorithm OCC", Occupied, Occupied),
        ("truth EMP / algorithm EMP", Empty, Empty),
        ("truth OCC / algorithm EMP", Occupied, Empty),
        ("truth EMP / algorithm OCC", Empty, Occupied),
    ];
    let mut report = ExperimentReport {
        id: out.id.clone(),
        title: format!("Static mapping: {}", setup.scenario.name),
        ..Default::default()
    };
    for (t, truth) in TRUTHS.iter().enumerate() {
        let charts: Vec<LineChart> = panels
            .iter()
            .map(|(title, ts, als)| LineChart {
                title: format!("{title} ({truth} truth)"),
                x_label: "time (s)".into(),
                y_label: "cells".into(),
                series: (0..ALGORITHM_COUNT)
                    .map(|a| Series {
                        label: LABELS[a].into(),
                        points: r
                            .times
                            .iter()
                            .zip(&r.confusion)
                            .map(|(t0, c)| (*t0, c[t][a].get(*ts, *als) as f64))
                            .collect(),
                        color: PALETTE[a],
                    })
                    .collect(),
                ..Default::default()
            })
            .collect();
        let name = format!("fig4_3_{truth}_truth");
        write_panels(&out.stem(&name), &charts, 2, (620, 420))?;
        report.figures.push(out.figure(
            &name,
            "Fig. 4.3",
            &format!(
                "Confusion cells over the drive against the {truth} truth: top row higher is better, bottom row lower is better; Z-difference reads all unknown space as empty."
            ),
        ));
    }
    for k in &setup.render_frames {
        if *k < r.times.len() {
            report.figures.push(crate::output::FigureEntry {
                png: format!("{}/map_{k:04}.png", out.id),
                thesis: "Fig. 4.1/4.4".into(),
                caption: format!(
                    "DS map (α_MD mean) at t = {:.1} s: orange→yellow belief of empty, blue→red→turquoise→yellow belief of occupied, grey unknown, green points, 1 m grid.",
                    r.times[*k]
                ),
            });
        }
    }
    for (t, truth) in TRUTHS.iter().enumerate() {
        for (a, algo) in ALGORITHMS.iter().enumerate() {
            report.headline.push((
                format!("{algo}: mean OCC/OCC cells ({truth} truth)"),
                f(r.mean(t, a, |c| c.get(Occupied, Occupied) as f64), 0),
            ));
        }
        for (a, algo) in ALGORITHMS.iter().enumerate() {
            report.headline.push((
                format!("{algo}: mean occupied read as empty, m² ({truth} truth)"),
                f(
                    r.mean(t, a, |c| c.occupied_read_as_empty_m2(r.cell_area)),
                    2,
                ),
            ));
        }
    }
    for (a, algo) in ALGORITHMS.iter().enumerate() {
        report.headline.push((
            format!("{algo}: mean known free area, m²"),
            f(r.mean(1, a, |c| c.known_free_m2(r.cell_area)), 0),
        ));
    }
    report.claims = claims(r);
    Ok(report)
}

/// The share by which one algorithm's count must beat the other's for the mapping claims
/// (5 %).
pub const MAPPING_MARGIN: f64 = 0.05;

/// Thesis §4.1.2, checked against both truths: the DS grid (α_MD mean) finds more truly
/// occupied cells than the Z-difference detector and reads fewer occupied cells as empty,
/// each by at least [`MAPPING_MARGIN`] of the other's count; per truth a part, both parts
/// holding holds.
pub fn claims(r: &MappingResult) -> Vec<Claim> {
    use CellState::*;
    let (ds, zd) = (0, 2);
    let occ = |t: usize, a: usize| r.mean(t, a, |c| c.get(Occupied, Occupied) as f64);
    let missed = |t: usize, a: usize| r.mean(t, a, |c| c.get(Occupied, Empty) as f64);
    let text = |q: &dyn Fn(usize, usize) -> f64| {
        TRUTHS
            .iter()
            .enumerate()
            .map(|(t, name)| format!("{:.0} vs {:.0} ({name} truth)", q(t, ds), q(t, zd)))
            .chain(std::iter::once(format!(
                "margin {:.0} %",
                100.0 * MAPPING_MARGIN
            )))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let verdict = |effect: &dyn Fn(usize) -> Effect| {
        Verdict::all(
            &(0..TRUTHS.len())
                .map(|t| effect(t).verdict())
                .collect::<Vec<_>>(),
        )
    };
    vec![
        Claim {
            claim: "fusion finds more of the occupied cells than the Z-difference detector".into(),
            figure: "Fig. 4.3".into(),
            measured: format!("mean OCC/OCC cells, DS vs Z-difference: {}", text(&occ)),
            verdict: verdict(&|t| Effect::lower(occ(t, zd), occ(t, ds), MAPPING_MARGIN)),
        },
        Claim {
            claim: "fusion reads fewer occupied cells as empty than the Z-difference detector"
                .into(),
            figure: "Fig. 4.3".into(),
            measured: format!(
                "mean OCC read as EMP, DS vs Z-difference: {}",
                text(&missed)
            ),
            verdict: verdict(&|t| Effect::lower(missed(t, ds), missed(t, zd), MAPPING_MARGIN)),
        },
    ]
}

#[cfg(test)]
mod follow_tests;

#[cfg(test)]
mod tests {
    use super::*;
    use dsgrid_fusion::map_server::state_of_value;

    /// A log-odds or OctoMap cell's value reads back as its state, at p just above and
    /// below 1/2 too.
    #[test]
    fn log_odds_values_read_back_as_their_states() {
        let cases = [
            (CellState::Occupied, 0.502, 51),
            (CellState::Occupied, 0.5, 51),
            (CellState::Occupied, 0.97, 97),
            (CellState::Empty, 0.497, 50),
            (CellState::Empty, 0.12, 12),
            (CellState::Unknown, 0.5, -1),
        ];
        for (state, p, value) in cases {
            assert_eq!(log_odds_value(state, p), value, "{state:?} {p}");
            assert_eq!(state_of_value(value), state);
        }
    }
}
