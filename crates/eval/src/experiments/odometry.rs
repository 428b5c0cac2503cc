//! How well does LiDAR odometry give the poses?
//!
//! The odometry of [`dsgrid_align::odometry`] on the bundled `urban_static` and `roll_turn`
//! drives, per sensor and both together (through their mounts), with and without
//! deskewing, above the ground (`min_height` 0.3 m, what `dsgrid run --poses odometry`
//! uses) and — for both sensors, deskewed — with every point as KISS-ICP takes them. Each
//! run starts at the true first pose. Scored against the true `base_link` path:
//!
//! - ATE: the RMS position error over the frames (anchored at the first pose, no further
//!   alignment);
//! - RPE, the KITTI metric: over every stretch of the path of length L starting at a frame,
//!   the translation error of the relative pose as a share of L (%) and its rotation error
//!   per 100 m (°/100 m), averaged; L = 100 m as KITTI's shortest, or half the path where the
//!   path is shorter (quick runs);
//! - the registration time per frame.
//!
//! And the map: both sensors' scans placed with the deskewed two-sensor odometry poses and
//! with the true ones, DS-fused: occupied cells and false obstacles against the analytic
//! truth of the scene.

use dsgrid_align::odometry::{Odometry, OdometryParams};
use dsgrid_fusion::{CellState, Pipeline, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};
use nalgebra::Isometry3;

use crate::metrics::ds_states;
use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::plot::{write_panels, LineChart, Series, PALETTE};
use crate::EvalError;

/// One odometry variant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// Which sensors: `Some(k)` one, `None` both.
    pub sensor: Option<usize>,
    /// Deskew with the points' times.
    pub deskew: bool,
    /// Leave out points below this height over base_link's ground plane.
    pub min_height: Option<f64>,
}

impl Variant {
    fn label(&self, names: &[String]) -> String {
        format!(
            "{}{}{}",
            self.sensor.map_or("both".to_string(), |k| names[k].clone()),
            if self.deskew { ", deskewed" } else { "" },
            if self.min_height.is_none() {
                ", every point"
            } else {
                ""
            }
        )
    }
}

/// The variants, in table order.
pub fn variants() -> Vec<Variant> {
    let above = Some(crate::poses::ODOMETRY_MIN_HEIGHT_M);
    let mut v = Vec::new();
    for sensor in [Some(0), Some(1), None] {
        for deskew in [true, false] {
            v.push(Variant {
                sensor,
                deskew,
                min_height: above,
            });
        }
    }
    v.push(Variant {
        sensor: None,
        deskew: true,
        min_height: None,
    });
    v
}

/// A variant's scores on one drive.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// RMS position error, metres.
    pub ate_m: f64,
    /// KITTI translation error, %.
    pub rpe_percent: f64,
    /// KITTI rotation error, °/100 m.
    pub rpe_deg_per_100m: f64,
    /// Registration time per frame, ms.
    pub ms_per_frame: f64,
    /// The stretch length of the RPE, metres.
    pub segment_m: f64,
    /// The estimated poses.
    pub poses: Vec<Isometry3<f64>>,
}

/// ATE and KITTI RPE of `poses` against `truth` (both per frame).
pub fn score(poses: &[Isometry3<f64>], truth: &[Isometry3<f64>]) -> (f64, f64, f64, f64) {
    let n = poses.len().min(truth.len());
    let ate = (poses[..n]
        .iter()
        .zip(&truth[..n])
        .map(|(p, t)| (p.translation.vector - t.translation.vector).norm_squared())
        .sum::<f64>()
        / n.max(1) as f64)
        .sqrt();
    let mut along = vec![0.0];
    for k in 1..n {
        along.push(
            along[k - 1] + (truth[k].translation.vector - truth[k - 1].translation.vector).norm(),
        );
    }
    let total = along.last().copied().unwrap_or(0.0);
    let segment = if total >= 200.0 { 100.0 } else { total / 2.0 };
    let (mut t_sum, mut r_sum, mut count) = (0.0, 0.0, 0usize);
    if segment > 0.0 {
        for i in 0..n {
            let Some(j) = (i..n).find(|&j| along[j] - along[i] >= segment) else {
                break;
            };
            let want = truth[i].inverse() * truth[j];
            let got = poses[i].inverse() * poses[j];
            let e = want.inverse() * got;
            let length = along[j] - along[i];
            t_sum += e.translation.vector.norm() / length;
            r_sum += e.rotation.angle().to_degrees() / length;
            count += 1;
        }
    }
    let c = count.max(1) as f64;
    (ate, 100.0 * t_sum / c, 100.0 * r_sum / c, segment)
}

/// Runs every variant over `frames` frames (all when `None`) of each drive, and the maps of
/// the first drive.
pub fn run(
    drives: &[Scenario],
    config: &PipelineConfig,
    frames: Option<usize>,
    out: &OutDir,
    progress: Progress<'_>,
    meter: &crate::cost::Meter,
) -> Result<ExperimentReport, EvalError> {
    let variants = variants();
    let mut rows = Vec::new();
    let mut headline = Vec::new();
    let mut charts = Vec::new();
    let mut map_note = String::new();
    let mut notes = Vec::new();
    for (d, scenario) in drives.iter().enumerate() {
        let drive = register(scenario, d == 0, config, frames, &variants, progress, meter)?;
        let series = score_variants(scenario, &variants, &drive, &mut rows, &mut headline);
        if drive.bare > 0 {
            notes.push(format!(
                "{}: {} of {} frames have no return {} m or more above the ground — nothing above it for the odometry to hold, so it keeps its prediction there.",
                scenario.name,
                drive.bare,
                drive.truth.len(),
                crate::poses::ODOMETRY_MIN_HEIGHT_M
            ));
        }
        charts.push(LineChart {
            title: format!("{}: true path and odometry (both sensors)", scenario.name),
            x_label: "x (m)".into(),
            y_label: "y (m)".into(),
            series,
            ..Default::default()
        });
        if let Some(maps) = &drive.maps {
            map_note = score_maps(out, scenario, config, &drive, maps, &mut headline)?;
        }
    }
    out.csv(
        "odometry.csv",
        &[
            "scenario",
            "variant",
            "sensors",
            "deskew",
            "min_height_m",
            "ate_m",
            "rpe_translation_percent",
            "rpe_rotation_deg_per_100m",
            "rpe_segment_m",
            "registration_ms_per_frame",
            "rejected_registrations",
        ],
        &rows,
    )?;
    write_panels(&out.stem("paths"), &charts, 2, (560, 460))?;
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "LiDAR odometry as a pose source (KISS-ICP manner)".into(),
        figures: vec![out.figure(
            "paths",
            "—",
            "True base_link path and the two-sensor odometry's, above the ground (deskewed or not) and with every point; per variant ATE and KITTI RPE in the headline and odometry.csv.",
        )],
        headline,
        notes: std::iter::once(map_note).chain(notes).collect(),
        claims: Vec::new(),
        skipped: None,
    })
}

/// One drive registered by every variant, with the first drive also mapped with the true
/// and the odometry poses.
struct Drive {
    odometries: Vec<Odometry>,
    /// Registration time per variant.
    spent: Vec<std::time::Duration>,
    truth: Vec<Isometry3<f64>>,
    /// Frames without a point above the ground.
    bare: usize,
    /// The variant whose poses map the drive (both sensors, deskewed, above the ground).
    both: usize,
    /// With the true poses, with the odometry's.
    maps: Option<[Pipeline; 2]>,
    sim: Simulator,
    g: dsgrid_fusion::GridGeometry,
    names: Vec<String>,
}

/// Every frame of `scenario` registered by every variant (and mapped, when `mapped`).
fn register(
    scenario: &Scenario,
    mapped: bool,
    config: &PipelineConfig,
    frames: Option<usize>,
    variants: &[Variant],
    progress: Progress<'_>,
    meter: &crate::cost::Meter,
) -> Result<Drive, EvalError> {
    let sim = Simulator::new(scenario);
    let n = frames.map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let names: Vec<String> = scenario.sensors.iter().map(|s| s.name.clone()).collect();
    let mut odometries: Vec<Odometry> = variants
        .iter()
        .map(|v| {
            Odometry::new(OdometryParams {
                deskew: v.deskew,
                min_height: v.min_height,
                ..OdometryParams::default()
            })
        })
        .collect();
    let mut spent = vec![std::time::Duration::ZERO; variants.len()];
    // Frames without a point above the ground: nothing for the default odometry to hold.
    let mut bare = 0usize;
    let mut truth = Vec::new();
    let g = crate::drive::mapping::scene_geometry(
        &sim,
        config.grid.resolution,
        crate::drive::mapping::margin::URBAN_STATIC,
    );
    if mapped {
        crate::drive::mapping::check_budget(&g, Some(&config.ground.band))?;
    }
    let mut cubic = *config;
    cubic.ground.method = dsgrid_fusion::ground::GroundMethod::Cubic;
    let mut maps = mapped.then(|| [Pipeline::new(&cubic, g), Pipeline::new(&cubic, g)]);
    let both = variants
        .iter()
        .position(|v| v.sensor.is_none() && v.deskew && v.min_height.is_some())
        .expect("listed");
    for k in 0..n {
        let (frame, clouds) = meter.phase("simulate", || {
            let frame = sim.frame(k);
            // Each sensor's cloud and both together, once per frame for all variants.
            let clouds: Vec<_> = (0..frame.scans.len())
                .map(Some)
                .chain([None])
                .map(|only| crate::poses::base_link_cloud(&frame, only))
                .collect();
            (frame, clouds)
        });
        let cloud_of = |sensor: Option<usize>| &clouds[sensor.unwrap_or(frame.scans.len())];
        let above = cloud_of(None)
            .0
            .iter()
            .any(|p| p.z >= crate::poses::ODOMETRY_MIN_HEIGHT_M);
        bare += usize::from(!above);
        let true_pose = frame.ego_true.cast::<f64>();
        truth.push(true_pose);
        for (v, (odo, t)) in variants.iter().zip(odometries.iter_mut().zip(&mut spent)) {
            let (points, times) = cloud_of(v.sensor);
            let t0 = std::time::Instant::now();
            meter.phase("register", || odo.register(points, times, frame.time));
            *t += t0.elapsed();
        }
        if let Some(maps) = maps.as_mut() {
            meter.phase("fuse", || {
                let estimated = (truth[0] * odometries[both].poses()[k]).cast::<f32>();
                for (m, pose) in maps.iter_mut().zip([frame.ego_true, estimated]) {
                    for (points, origin) in crate::poses::scans_with_pose(&frame, &pose) {
                        m.add_scan(&points, &origin);
                    }
                    m.end_cycle();
                }
            });
        }
        progress(&scenario.name, k as u64 + 1, n as u64);
    }
    Ok(Drive {
        odometries,
        spent,
        truth,
        bare,
        both,
        maps,
        sim,
        g,
        names,
    })
}

/// Per variant: ATE and KITTI RPE into `rows` and `headline`; the paths of the two-sensor
/// variants (and the truth) as series.
fn score_variants(
    scenario: &Scenario,
    variants: &[Variant],
    drive: &Drive,
    rows: &mut Vec<Vec<String>>,
    headline: &mut Vec<(String, String)>,
) -> Vec<Series> {
    let (truth, names, both) = (&drive.truth, &drive.names, drive.both);
    let n = truth.len();
    let mut series = vec![Series {
        label: "truth".into(),
        points: truth
            .iter()
            .map(|p| (p.translation.x, p.translation.y))
            .collect(),
        color: (60, 60, 60),
        dashed: false,
    }];
    for (i, (v, odo)) in variants.iter().zip(&drive.odometries).enumerate() {
        let poses: Vec<Isometry3<f64>> = odo.poses().iter().map(|p| truth[0] * p).collect();
        let (ate, rpe_t, rpe_r, segment) = score(&poses, truth);
        let ms = drive.spent[i].as_secs_f64() * 1e3 / n.max(1) as f64;
        rows.push(vec![
            scenario.name.clone(),
            v.label(names).replace(',', ";"),
            v.sensor.map_or("both".into(), |k| names[k].clone()),
            u8::from(v.deskew).to_string(),
            v.min_height.map_or(String::new(), |h| f(h, 2)),
            f(ate, 4),
            f(rpe_t, 3),
            f(rpe_r, 3),
            f(segment, 1),
            f(ms, 2),
            odo.rejected.to_string(),
        ]);
        headline.push((
            format!(
                "{}, {}: ATE m / RPE % / RPE °/100 m",
                scenario.name,
                v.label(names)
            ),
            format!("{} / {} / {}", f(ate, 3), f(rpe_t, 2), f(rpe_r, 2)),
        ));
        if i == both {
            headline.push((
                format!(
                    "{}, both sensors deskewed: registration ms per frame",
                    scenario.name
                ),
                f(ms, 2),
            ));
        }
        if v.sensor.is_none() {
            series.push(Series {
                label: v.label(names),
                points: poses
                    .iter()
                    .map(|p| (p.translation.x, p.translation.y))
                    .collect(),
                color: PALETTE[(i + 1) % PALETTE.len()],
                dashed: false,
            });
        }
    }
    series
}

/// The first drive's maps against the analytic truth: `map.csv`, a headline, and the note.
fn score_maps(
    out: &OutDir,
    scenario: &Scenario,
    config: &PipelineConfig,
    drive: &Drive,
    maps: &[Pipeline; 2],
    headline: &mut Vec<(String, String)>,
) -> Result<String, EvalError> {
    let (sim, g) = (&drive.sim, drive.g);
    let band = config.ground.band;
    let analytic = crate::truth::analytic_static(sim, &band, &g);
    let states = [ds_states(maps[0].grid()), ds_states(maps[1].grid())];
    let occupied = |s: &[CellState]| s.iter().filter(|c| **c == CellState::Occupied).count();
    let false_obstacles = |s: &[CellState]| {
        s.iter()
            .zip(&analytic)
            .filter(|(c, t)| **c == CellState::Occupied && **t == CellState::Empty)
            .count()
    };
    let [a, b] = [occupied(&states[0]), occupied(&states[1])];
    let [fa, fb] = [false_obstacles(&states[0]), false_obstacles(&states[1])];
    out.csv(
        "map.csv",
        &[
            "scenario",
            "poses",
            "occupied_cells",
            "false_obstacle_cells",
        ],
        &[
            vec![
                scenario.name.clone(),
                "truth".into(),
                a.to_string(),
                fa.to_string(),
            ],
            vec![
                scenario.name.clone(),
                "odometry".into(),
                b.to_string(),
                fb.to_string(),
            ],
        ],
    )?;
    let note = format!(
        "{} mapped with the two-sensor deskewed odometry poses: {b} occupied and {fb} false obstacle cells, against {a} and {fa} with the true poses.",
        scenario.name
    );
    headline.push((
        format!(
            "{}: false obstacle cells, true / odometry poses",
            scenario.name
        ),
        format!("{fa} / {fb}"),
    ));
    Ok(note)
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "odometry",
        title: "LiDAR odometry as a pose source",
        thesis: "—",
        runs: "scenarios urban_static and roll_turn (30 frames when quick)",
        order: 60,
        run: |ctx: &crate::experiments::Context<'_>| {
            run(
                &[ctx.scenario("urban_static")?, ctx.scenario("roll_turn")?],
                &ctx.config,
                ctx.frames(30),
                &ctx.out,
                ctx.progress,
                &ctx.meter,
            )
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn ate_and_kitti_rpe_of_known_errors() {
        // 300 m straight at 1 m per frame, then a path 1 % too long.
        let truth: Vec<Isometry3<f64>> = (0..300)
            .map(|k| Isometry3::translation(k as f64, 0.0, 0.0))
            .collect();
        let (ate, t, r, seg) = score(&truth, &truth);
        assert_eq!((ate, t, r, seg), (0.0, 0.0, 0.0, 100.0));
        let long: Vec<Isometry3<f64>> = (0..300)
            .map(|k| Isometry3::translation(1.01 * k as f64, 0.0, 0.0))
            .collect();
        let (ate, t, r, _) = score(&long, &truth);
        assert!((t - 1.0).abs() < 1e-9 && r.abs() < 1e-9, "{t} {r}");
        let rms = ((0..300).map(|k| (0.01 * k as f64).powi(2)).sum::<f64>() / 300.0).sqrt();
        assert!((ate - rms).abs() < 1e-9);
        // A constant heading error of 1° per 100 m of path.
        let turned: Vec<Isometry3<f64>> = (0..300)
            .map(|k| {
                Isometry3::from_parts(
                    Translation3::new(k as f64, 0.0, 0.0),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, (0.01 * k as f64).to_radians()),
                )
            })
            .collect();
        let (_, _, r, _) = score(&turned, &truth);
        assert!((r - 1.0).abs() < 1e-6, "{r}");
        // A short path: half its length.
        let (_, _, _, seg) = score(&truth[..51], &truth[..51]);
        assert_eq!(seg, 25.0);
    }
}
