//! How well does the thesis's calibration (App. B) recover two mounts, and what does its
//! error cost a map?
//!
//! Monte Carlo on the bundled `calibration` scene (standing vehicle, 1 cm relief, one wall
//! 6–8 m ahead): per run both sensors' mounts are drawn around the bundled rig — roll and
//! pitch ±5°, yaw ±20°, position ±10 cm per axis, uniform, from a seeded stream — the scene
//! is simulated for a few frames with its range noise, and `dsgrid calibrate`'s method
//! ([`dsgrid_align::calibration`]) recovers sensor 2 in sensor 1's frame from the
//! accumulated clouds, the baseline measured from the drawn mounts. Scored: the rotation
//! (°) and translation (cm) error of that relative transform, as CDFs.
//!
//! Map quality: the bundled rig is calibrated once; its calibrated mounts, placed with the
//! calibrated vehicle frame at the true rig's (the convention the method cannot observe:
//! where `base_link` lies relative to the sensors), map the first seconds of `urban_static`
//! beside the true mounts, every scan placed with the same estimated ego pose. Scored: the
//! occupied cells of both DS maps, their overlap, and the false obstacles of each against
//! the analytic truth.

use dsgrid_fusion::{CellState, Pipeline, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};
use nalgebra::Isometry3;

use crate::drive::tracking::quantile;
use crate::sweep::{MountSpread, Sweep};

use crate::metrics::ds_states;
use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::plot::{write_panels, LineChart, Series, PALETTE};
use crate::EvalError;

/// Frames accumulated per calibration (the sweep metrics' own).
pub const FRAMES: usize = crate::sweep::item::CALIBRATION_FRAMES;
/// Seconds of urban_static mapped with the calibrated mounts.
pub const MAP_SECONDS: f64 = 10.0;
/// The bundled sweep file of the Monte-Carlo (`sweeps/calibration.ron`).
pub const SWEEP: &str = "calibration";

/// One Monte-Carlo run.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Rotation error of the relative mount, degrees (None: the calibration failed).
    pub rotation_deg: Option<f64>,
    /// Translation error, centimetres.
    pub translation_cm: Option<f64>,
    /// The same after the ICP refinement.
    pub refined: Option<(f64, f64)>,
}

impl Trial {
    /// Whether the calibration failed.
    pub fn failed(&self) -> bool {
        self.rotation_deg.is_none()
    }
}

/// Runs the experiment: the Monte-Carlo `sweep` (its items' rigs drawn around
/// `scenario`'s) into `out`'s `sweep/` folder, then the map comparison over `map_seconds`
/// of `urban`.
pub fn run(
    sweep: &Sweep,
    scenario: &Scenario,
    urban: &Scenario,
    config: &PipelineConfig,
    map_seconds: f64,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let trials = monte_carlo(sweep, out, progress)?;
    write_trials(out, &trials)?;
    let errors = Errors::of(&trials);
    let runs = trials.len();
    write_cdf(out, &errors, runs)?;
    let bundled =
        crate::drive::calibrate::from_scenario(scenario, "calibration", FRAMES, None, None)?;
    let map = MapComparison::run(&bundled, urban, config, map_seconds)?;
    map.write(out)?;
    out.write("mounts.ron", &bundled.mounts_ron())?;
    out.write("scenario.ron", &scenario.to_ron())?;
    let spread = sweep.file.perturb_mounts.ok_or_else(|| EvalError::Sweep {
        file: SWEEP.into(),
        message: "expected perturb_mounts".into(),
    })?;
    Ok(report(
        out,
        &trials,
        &errors,
        &bundled,
        &map,
        (spread, map_seconds),
    ))
}

/// The Monte-Carlo calibrations: the sweep run (in parallel, each item's rig from its
/// own seed), one trial per item from its results.
fn monte_carlo(
    sweep: &Sweep,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<Vec<Trial>, EvalError> {
    let table = crate::sweep::run::run_in(sweep, out, progress)?;
    let (rot, tr) = (
        table.require("calib_rotation_deg")?,
        table.require("calib_translation_cm")?,
    );
    let (rrot, rtr) = (
        table.require("calib_refined_rotation_deg")?,
        table.require("calib_refined_translation_cm")?,
    );
    let finite = |v: f64| v.is_finite().then_some(v);
    Ok((0..table.rows.len())
        .map(|k| {
            let v = |c: usize| table.value(k, c);
            Trial {
                rotation_deg: finite(v(rot)),
                translation_cm: finite(v(tr)),
                refined: finite(v(rrot)).zip(finite(v(rtr))),
            }
        })
        .collect())
}

/// `trials.csv`: one row per run.
fn write_trials(out: &OutDir, trials: &[Trial]) -> Result<(), EvalError> {
    let rows: Vec<Vec<String>> = trials
        .iter()
        .enumerate()
        .map(|(k, t)| {
            vec![
                k.to_string(),
                t.rotation_deg.map_or(String::new(), |v| f(v, 4)),
                t.translation_cm.map_or(String::new(), |v| f(v, 3)),
                t.refined.map_or(String::new(), |v| f(v.0, 4)),
                t.refined.map_or(String::new(), |v| f(v.1, 3)),
                if t.failed() {
                    "calibration failed".into()
                } else {
                    String::new()
                },
            ]
        })
        .collect();
    out.csv(
        "trials.csv",
        &[
            "run",
            "rotation_error_deg",
            "translation_error_cm",
            "refined_rotation_error_deg",
            "refined_translation_error_cm",
            "failure",
        ],
        &rows,
    )
}

/// The sorted errors of the runs that succeeded: plane method and refined, rotation (°)
/// and translation (cm).
struct Errors {
    rot: Vec<f64>,
    tr: Vec<f64>,
    rrot: Vec<f64>,
    rtr: Vec<f64>,
}

impl Errors {
    fn of(trials: &[Trial]) -> Errors {
        let sorted = |get: &dyn Fn(&Trial) -> Option<f64>| {
            let mut v: Vec<f64> = trials.iter().filter_map(get).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        Errors {
            rot: sorted(&|t| t.rotation_deg),
            tr: sorted(&|t| t.translation_cm),
            rrot: sorted(&|t| t.refined.map(|r| r.0)),
            rtr: sorted(&|t| t.refined.map(|r| r.1)),
        }
    }
}

/// The CDF figure of both methods' errors.
fn write_cdf(out: &OutDir, e: &Errors, runs: usize) -> Result<(), EvalError> {
    let (rot, tr, rrot, rtr) = (&e.rot, &e.tr, &e.rrot, &e.rtr);
    let cdf = |v: &[f64]| -> Vec<(f64, f64)> {
        v.iter()
            .enumerate()
            .map(|(i, x)| (*x, (i + 1) as f64 / runs.max(1) as f64))
            .collect()
    };
    let charts = [
        LineChart {
            title: "rotation error of sensor 2 in sensor 1's frame".into(),
            x_label: "error (°)".into(),
            y_label: "share of runs".into(),
            series: vec![
                Series {
                    label: "planes (App. B)".into(),
                    points: cdf(rot),
                    color: PALETTE[0],
                    dashed: false,
                },
                Series {
                    label: "planes + ICP".into(),
                    points: cdf(rrot),
                    color: PALETTE[1],
                    dashed: false,
                },
            ],
            ..Default::default()
        },
        LineChart {
            title: "translation error".into(),
            x_label: "error (cm)".into(),
            y_label: "share of runs".into(),
            series: vec![
                Series {
                    label: "planes (App. B)".into(),
                    points: cdf(tr),
                    color: PALETTE[0],
                    dashed: false,
                },
                Series {
                    label: "planes + ICP".into(),
                    points: cdf(rtr),
                    color: PALETTE[1],
                    dashed: false,
                },
            ],
            ..Default::default()
        },
    ];
    write_panels(&out.stem("cdf"), &charts, 2, (560, 400))
}

/// 10 s of urban_static mapped with the bundled rig's calibrated mounts and with the true
/// ones.
struct MapComparison {
    occ_true: usize,
    occ_est: usize,
    both: usize,
    false_true: usize,
    false_est: usize,
}

impl MapComparison {
    fn run(
        bundled: &crate::drive::calibrate::CalibrationRun,
        urban: &Scenario,
        config: &PipelineConfig,
        map_seconds: f64,
    ) -> Result<MapComparison, EvalError> {
        let truth_mounts = bundled.stated;
        let frame = dsgrid_align::calibration::vehicle_frame(&truth_mounts);
        let estimated = bundled.calibration.mounts.map(|m| frame * m);
        let mut urban = urban.clone();
        urban.duration = urban.duration.min(map_seconds);
        let sim = Simulator::new(&urban);
        let g = crate::drive::mapping::scene_geometry(
            &sim,
            config.grid.resolution,
            crate::drive::mapping::margin::URBAN_STATIC,
        );
        crate::drive::mapping::check_budget(&g, Some(&config.ground.band))?;
        let mut cubic = *config;
        cubic.ground.method = dsgrid_fusion::ground::GroundMethod::Cubic;
        let mut maps = [Pipeline::new(&cubic, g), Pipeline::new(&cubic, g)];
        let urban_mounts: Vec<Isometry3<f64>> = urban
            .sensors
            .iter()
            .map(|s| dsgrid_sim::simulator::mount_of(s).cast::<f64>())
            .collect();
        // The calibrated mounts as offsets from the calibration rig's true ones, applied to
        // urban_static's rig (the same bundled rig).
        let offsets: Vec<Isometry3<f64>> = (0..2)
            .map(|i| truth_mounts[i].inverse() * estimated[i])
            .collect();
        for k in 0..sim.frame_count() {
            let fr = sim.frame(k);
            let ego = fr.ego_estimated.cast::<f64>();
            for (i, scan) in fr.scans.iter().enumerate() {
                for (m, mount) in maps
                    .iter_mut()
                    .zip([urban_mounts[i], urban_mounts[i] * offsets[i]])
                {
                    let (world, origins) = crate::bridge::placed(scan, (ego * mount).cast());
                    m.add_scan(&world, &origins);
                }
            }
            for m in &mut maps {
                m.end_cycle();
            }
        }
        let band = config.ground.band;
        let analytic = crate::truth::analytic_static(&sim, &band, &g);
        let states = [ds_states(maps[0].grid()), ds_states(maps[1].grid())];
        let occupied = |s: &[CellState]| s.iter().filter(|c| **c == CellState::Occupied).count();
        let both = states[0]
            .iter()
            .zip(&states[1])
            .filter(|(a, b)| **a == CellState::Occupied && **b == CellState::Occupied)
            .count();
        let false_obstacles = |s: &[CellState]| {
            s.iter()
                .zip(&analytic)
                .filter(|(c, t)| **c == CellState::Occupied && **t == CellState::Empty)
                .count()
        };
        let (occ_true, occ_est) = (occupied(&states[0]), occupied(&states[1]));
        let (false_true, false_est) = (false_obstacles(&states[0]), false_obstacles(&states[1]));
        Ok(MapComparison {
            occ_true,
            occ_est,
            both,
            false_true,
            false_est,
        })
    }

    /// Occupied cells in both maps as a share of those in either.
    fn jaccard(&self) -> f64 {
        self.both as f64 / (self.occ_true + self.occ_est - self.both).max(1) as f64
    }

    /// `map.csv`.
    fn write(&self, out: &OutDir) -> Result<(), EvalError> {
        let (occ_true, occ_est, false_true, false_est) =
            (self.occ_true, self.occ_est, self.false_true, self.false_est);
        out.csv(
            "map.csv",
            &["mounts", "occupied_cells", "false_obstacle_cells"],
            &[
                vec!["true".into(), occ_true.to_string(), false_true.to_string()],
                vec![
                    "calibrated".into(),
                    occ_est.to_string(),
                    false_est.to_string(),
                ],
            ],
        )
    }
}

/// The report entry: headline numbers, the CDF caption and the notes from the run.
fn report(
    out: &OutDir,
    trials: &[Trial],
    e: &Errors,
    bundled: &crate::drive::calibrate::CalibrationRun,
    map: &MapComparison,
    (spread, map_seconds): (MountSpread, f64),
) -> ExperimentReport {
    let (rot, tr, rrot, rtr) = (&e.rot, &e.tr, &e.rrot, &e.rtr);
    let runs = trials.len();
    let failures = trials.iter().filter(|t| t.failed()).count();
    let MapComparison {
        occ_true,
        occ_est,
        both,
        false_true,
        false_est,
    } = *map;
    let jaccard = map.jaccard();
    let (brot, btr) = bundled.relative_error();
    let tilt = bundled.ground_errors().map(|(up, _)| up);
    let headline = vec![
        ("runs".to_string(), runs.to_string()),
        ("failed calibrations".to_string(), failures.to_string()),
        (
            "rotation error, median, °".to_string(),
            f(quantile(rot, 0.5), 3),
        ),
        (
            "rotation error, 95th percentile, °".to_string(),
            f(quantile(rot, 0.95), 3),
        ),
        (
            "translation error, median, cm".to_string(),
            f(quantile(tr, 0.5), 2),
        ),
        (
            "translation error, 95th percentile, cm".to_string(),
            f(quantile(tr, 0.95), 2),
        ),
        (
            "planes + ICP: rotation error, median / 95th percentile, °".to_string(),
            format!(
                "{} / {}",
                f(quantile(rrot, 0.5), 3),
                f(quantile(rrot, 0.95), 3)
            ),
        ),
        (
            "planes + ICP: translation error, median / 95th percentile, cm".to_string(),
            format!(
                "{} / {}",
                f(quantile(rtr, 0.5), 2),
                f(quantile(rtr, 0.95), 2)
            ),
        ),
        ("bundled rig: rotation error, °".to_string(), f(brot, 3)),
        (
            "bundled rig: translation error, cm".to_string(),
            f(100.0 * btr, 2),
        ),
        (
            "urban_static map: occupied cells, true / calibrated mounts".to_string(),
            format!("{occ_true} / {occ_est}"),
        ),
        (
            "urban_static map: occupied cells in both, share of either".to_string(),
            f(jaccard, 4),
        ),
        (
            "urban_static map: false obstacle cells, true / calibrated mounts".to_string(),
            format!("{false_true} / {false_est}"),
        ),
    ];
    let caption = format!(
        "CDF over {runs} Monte-Carlo rigs (roll/pitch ±{}°, yaw ±{}°, position ±{} cm around the bundled rig; {FRAMES} frames each) of the error of sensor 2's mount in sensor 1's frame recovered by the thesis's plane method: median {} ° and {} cm, 95th percentile {} ° and {} cm; refined by ICP of the clouds: median {} ° and {} cm; {failures} of {runs} calibrations failed. The baseline (the distance between the two sensors, which App. B measures by hand) is taken exactly from the drawn mounts: the translation error is the method's alone, without the error of that measurement, which adds to it along the direction the ground and the wall leave unobserved.",
        spread.roll_pitch_deg,
        spread.yaw_deg,
        spread.position_m * 100.0,
        f(quantile(rot, 0.5), 3),
        f(quantile(tr, 0.5), 2),
        f(quantile(rot, 0.95), 3),
        f(quantile(tr, 0.95), 2),
        f(quantile(rrot, 0.5), 3),
        f(quantile(rtr, 0.5), 2),
    );
    ExperimentReport {
        id: out.id.clone(),
        title: "Two-LiDAR calibration from a ground plane and a wall (App. B)".into(),
        figures: vec![out.figure("cdf", "App. B", &caption)],
        headline,
        notes: vec![
            refinement_note(
                [quantile(rrot, 0.5), quantile(rtr, 0.5)],
                [quantile(rot, 0.5), quantile(tr, 0.5)],
            ),
            format!(
                "The bundled rig's calibrated mounts map {map_seconds:.0} s of urban_static to {occ_est} occupied cells against {occ_true} with the true mounts, {both} of them in both maps; false obstacles {false_est} against {false_true}. The calibrated vehicle frame is placed at the true rig's: the method cannot observe where base_link lies relative to the sensors. Its sensors' roll/pitch over the ground is off by {} ° and {} ° against base_link: the planes give the attitude over the mean ground in view, while the vehicle stands tilted on its wheels over the scene's relief.",
                f(tilt[0], 3),
                f(tilt[1], 3)
            ),
        ],
        claims: Vec::new(),
        skipped: None,
    }
}

/// The note on the ICP refinement, its verdict read from the medians (rotation °,
/// translation cm) of the refined and the plane-method mounts: it improves on the plane
/// method when both medians are lower, is worse when both are higher, and is mixed else.
pub fn refinement_note(refined: [f64; 2], planes: [f64; 2]) -> String {
    let better = refined[0] < planes[0] && refined[1] < planes[1];
    let worse = refined[0] > planes[0] && refined[1] > planes[1];
    let verdict = if better {
        "improves on the plane method"
    } else if worse {
        "does not improve on the plane method (both medians are higher)"
    } else {
        "improves on the plane method in one of rotation and translation only"
    };
    format!(
        "The ICP refinement of the overlapping clouds (point-to-plane, seeded by the planes) {verdict} on this simulated scene: median {} ° and {} cm against {} ° and {} cm. A ground and one wall leave the translation along their intersection unobserved by either method. The mounts written are the plane method's.",
        f(refined[0], 3),
        f(refined[1], 2),
        f(planes[0], 3),
        f(planes[1], 2)
    )
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "calibration",
        title: "Two-LiDAR calibration from a ground plane and a wall",
        thesis: "App. B",
        runs: "the bundled sweep sweeps/calibration.ron (scenario calibration, 100 Monte-Carlo rigs), and urban_static mapped with the calibrated mounts (10 rigs and 2 s when quick)",
        order: 50,
        run: |ctx: &crate::experiments::Context<'_>| {
            let (sweep, scenario) = ctx.bundled_sweep(SWEEP, |file, _| {
                if ctx.quick {
                    file.seeds = 10;
                }
            })?;
            run(
                &sweep,
                &scenario,
                &ctx.scenario("urban_static")?,
                &ctx.config,
                if ctx.quick { 2.0 } else { MAP_SECONDS },
                &ctx.out,
                ctx.progress,
            )
        },
    }
}
