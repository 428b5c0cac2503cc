//! `real_data` — dsgrid on real Velodyne captures recorded by others (`../shared/real`, or
//! the folder `DSGRID_REAL_DATA` names; skipped with a notice where it is absent).
//!
//! Per capture: its returns as dsgrid decodes them (and, where `DSGRID_DECODE_REFERENCE`
//! names the CSV `scripts/check_real.py` writes, against velodyne_decoder's: returns matched,
//! median and p99 position difference); the map with a recording's defaults and with the
//! thesis model (cells per state); the map's stability over the revolutions of a static
//! capture (the share of the cells within reach that a revolution changes, over the second
//! half of the capture); LiDAR odometry on the capture — on a static one the drift over the
//! capture is its error, on the HDL-32E drive its speed and course change are compared with
//! the `$GPRMC` sentences' — and a figure of each map beside its last revolution's cloud.
//! Each capture's recording file is written next to its results, so `dsgrid run` repeats it.

use std::path::Path;

use dsgrid_fusion::{CellState, EvidentialGrid, PipelineConfig};
use nalgebra::Point3;

use super::{Context, Experiment};
use crate::drive::recording;
use crate::output::{f, Claim, ExperimentReport, OutDir, Verdict};
use crate::verdict::Effect;
use crate::EvalError;

/// A capture of the folder and how to read it.
struct Source {
    /// Its name (the file's stem).
    name: &'static str,
    /// The sensor's data entry in a recording file, `{dir}` the folder.
    data: &'static str,
    /// Whether the sensor stood still.
    still: bool,
}

/// The captures, as `../shared/real/README.md` lists them.
const SOURCES: [Source; 6] = [
    Source {
        name: "veloview_vlp16_test_90deg_50frames",
        data: r#"pcap: "{dir}/veloview_vlp16_test_90deg_50frames.pcap""#,
        still: true,
    },
    Source {
        name: "mrpt_sample_velodyne_vlp16_gps",
        data: r#"pcap: "{dir}/mrpt_sample_velodyne_vlp16_gps.pcap""#,
        still: true,
    },
    Source {
        name: "rust_lidar_utils_vlp16_example",
        data: r#"pcap: "{dir}/rust_lidar_utils_vlp16_example.pcap""#,
        still: true,
    },
    Source {
        name: "nebula_vlp16_dual",
        data: r#"bag: (file: "{dir}/nebula_vlp16_dual.mcap", topic: "/velodyne_packets"), returns: Both"#,
        still: true,
    },
    Source {
        name: "nebula_vlp32c",
        data: r#"bag: (file: "{dir}/nebula_vlp32c.mcap", topic: "/sensing/lidar/front/velodyne_packets")"#,
        still: true,
    },
    Source {
        name: "rust_lidar_utils_hdl32e_driving",
        data: r#"pcap: "{dir}/rust_lidar_utils_hdl32e_driving.pcap""#,
        still: false,
    },
];

/// Mount height written where `height: Auto` finds no ground, metres.
const FALLBACK_HEIGHT_M: f64 = 1.4;
/// How far past the poses a capture's map reaches, metres.
const MARGIN_M: f64 = 40.0;
/// Drift a static capture's odometry may show and still be said to stand still: 5 cm and
/// 0.5° (margins 1 cm, 0.1°).
const STILL_CM: (f64, f64) = (5.0, 1.0);
const STILL_DEG: (f64, f64) = (0.5, 0.1);
/// The HDL-32E drive's odometry speed against the GPS's: within 10 % (margin 2 %).
const SPEED_SHARE: (f64, f64) = (0.10, 0.02);

/// What one capture gave.
struct Measured {
    name: &'static str,
    still: bool,
    model: String,
    /// Where the mount came from (`ground` or `given`), its height (m), roll and pitch (°).
    mount: Mount,
    revolutions: usize,
    returns: usize,
    /// Cells occupied / empty / unknown, recording default; empty with the thesis model.
    cells: [usize; 3],
    thesis_empty: usize,
    /// Mean share of the cells within reach a revolution changes, second half.
    changed: Option<f64>,
    /// Odometry: drift (cm, degrees) from the first pose to the last; duration (s).
    drift: Option<(f64, f64, f64)>,
    /// HDL-32E drive: (odometry speed, GPS speed, odometry yaw change, GPS course change).
    gps: Option<(f64, f64, f64, f64)>,
    /// The odometry's speed from each pose to the next, m/s.
    speeds: Vec<f64>,
}

/// Runs every capture of the folder.
pub fn real_data_experiment(ctx: &Context<'_>) -> Result<ExperimentReport, EvalError> {
    let out = &ctx.out;
    let mut report = ExperimentReport {
        id: out.id.clone(),
        title: "Real captures".into(),
        ..ExperimentReport::default()
    };
    let Some(dir) = crate::drive::recording::shared_captures() else {
        report.skipped = Some(crate::drive::recording::absent_notice(&out.id));
        report.headline.push((
            "real captures (../shared/real or DSGRID_REAL_DATA)".into(),
            "absent: skipped".into(),
        ));
        return Ok(report);
    };
    let dir = std::path::absolute(&dir).map_err(|e| EvalError::Recording {
        file: dir.display().to_string(),
        message: e.to_string(),
    })?;
    out.write("still.tum", "0 0 0 0 0 0 0 1\n4000000000 0 0 0 0 0 0 1\n")?;
    let mut measured = Vec::new();
    for (k, source) in SOURCES.iter().enumerate() {
        (ctx.progress)("real_data", k as u64, SOURCES.len() as u64);
        measured.push(measure(source, &dir, out)?);
        report.figures.push(out.figure(
            source.name,
            "—",
            &format!(
                "{}: its fullest revolution's returns (left, green) and the map with a recording's defaults (right: {}).",
                source.name,
                crate::render::COLOURS
            ),
        ));
    }
    write_table(out, &measured, reference()?.as_deref())?;
    report.headline = headline(&measured);
    report.claims = claims(&measured);
    report
        .notes
        .push(match std::env::var("DSGRID_DECODE_REFERENCE") {
            Ok(p) => format!("Decoded returns compared with velodyne_decoder's from {p}."),
            Err(_) => "The decode against velodyne_decoder's is measured by scripts/check_real.py \
                   (CI); set DSGRID_DECODE_REFERENCE to the CSV it writes to see it here."
                .into(),
        });
    Ok(report)
}

/// The recording file of `source` with `poses` and `height`.
fn recording_text(source: &Source, dir: &Path, poses: &str, height: &str) -> String {
    format!(
        "Recording(name: \"{}\", sensors: [(name: \"lidar\", {}, position: (0, 0, {FALLBACK_HEIGHT_M}){height})], poses: {poses})\n",
        source.name,
        source.data.replace("{dir}", &dir.display().to_string())
    )
}

/// The mount's source (`ground`, or `given` where it has no ground plane), height, roll
/// and pitch.
type Mount = (&'static str, f64, f64, f64);

/// Loads `source` with its mount from its ground where it has one.
fn load(
    source: &Source,
    dir: &Path,
    out: &OutDir,
    poses: &str,
    file: &str,
) -> Result<(recording::Loaded, Mount), EvalError> {
    let auto = recording_text(source, dir, poses, ", height: Auto");
    out.write(file, &auto)?;
    match recording::load(&out.path(file)) {
        Ok(l) => {
            let m = l.mounts[0].expect("height: Auto");
            let mount = (
                "ground",
                f64::from(m.height),
                f64::from(m.roll_deg),
                f64::from(m.pitch_deg),
            );
            Ok((l, mount))
        }
        Err(_) => {
            out.write(file, &recording_text(source, dir, poses, ""))?;
            let mount = ("given", FALLBACK_HEIGHT_M, 0.0, 0.0);
            Ok((recording::load(&out.path(file))?, mount))
        }
    }
}

fn measure(source: &Source, dir: &Path, out: &OutDir) -> Result<Measured, EvalError> {
    let name = source.name;
    // A drive is mapped with its odometry; a static capture where it stood.
    let map_poses = if source.still {
        "Tum(\"still.tum\")"
    } else {
        "Odometry"
    };
    let (loaded, mount) = load(source, dir, out, map_poses, &format!("{name}.ron"))?;
    let config = PipelineConfig::recording();
    let options = |config| recording::MapOptions {
        config,
        margin: MARGIN_M,
        tracker: None,
        bag: None,
    };
    let mapped = recording::map(&loaded, options(&config))?;
    let thesis = recording::map(&loaded, options(&PipelineConfig::default()))?;
    let cells = count(&mapped.grid);
    let model = mapped
        .captures
        .first()
        .and_then(|c| c.summary.first())
        .and_then(|l| l.split(", read as ").nth(1))
        .and_then(|l| l.split(' ').next())
        .unwrap_or("?")
        .to_string();
    let half = &mapped.revolutions[mapped.revolutions.len() / 2..];
    let changed = (source.still && mapped.revolutions.len() >= 4).then(|| {
        half.iter()
            .map(|r| r.changed as f64 / r.cells.iter().sum::<usize>().max(1) as f64)
            .sum::<f64>()
            / half.len() as f64
    });
    let (odometry, _) = load(
        source,
        dir,
        out,
        "Odometry",
        &format!("{name}_odometry.ron"),
    )?;
    let drift = drift(&odometry);
    let speeds = {
        let (p, t) = (odometry.poses.poses(), odometry.poses.times());
        p.windows(2)
            .zip(t.windows(2))
            .map(|(p, t)| {
                (p[1].translation.vector - p[0].translation.vector).norm() / (t[1] - t[0])
            })
            .collect()
    };
    let gps = (!source.still)
        .then(|| gps_check(&odometry, &mapped))
        .flatten();
    write_figure(out, name, &loaded, &mapped)?;
    Ok(Measured {
        name,
        still: source.still,
        model,
        mount,
        revolutions: mapped.scans[0],
        returns: mapped.points,
        cells,
        thesis_empty: count(&thesis.grid)[1],
        changed,
        drift,
        gps,
        speeds,
    })
}

/// Cells occupied, empty, unknown.
fn count(grid: &EvidentialGrid) -> [usize; 3] {
    let mut n = [0; 3];
    for i in 0..grid.geometry().len() {
        n[match grid.state_at(i) {
            CellState::Occupied => 0,
            CellState::Empty => 1,
            CellState::Unknown => 2,
        }] += 1;
    }
    n
}

/// The odometry's last pose against its first: (cm, degrees, seconds).
fn drift(loaded: &recording::Loaded) -> Option<(f64, f64, f64)> {
    let (poses, times) = (loaded.poses.poses(), loaded.poses.times());
    let (first, last) = (poses.first()?, poses.last()?);
    if poses.len() < 2 {
        return None;
    }
    let d = first.inverse() * last;
    Some((
        100.0 * d.translation.vector.norm(),
        d.rotation.angle().to_degrees(),
        times[times.len() - 1] - times[0],
    ))
}

/// The drive's odometry against its `$GPRMC` sentences: (odometry speed m/s, GPS mean
/// speed m/s, odometry yaw change °, GPS course change °) over the capture.
fn gps_check(
    loaded: &recording::Loaded,
    mapped: &recording::Mapped,
) -> Option<(f64, f64, f64, f64)> {
    let fixes: Vec<_> = mapped
        .captures
        .first()?
        .positions
        .iter()
        .filter(|p| p.rmc.valid)
        .collect();
    let (a, b) = (fixes.first()?, fixes.last()?);
    let gps_speed = fixes.iter().map(|p| p.rmc.speed_mps).sum::<f64>() / fixes.len() as f64;
    let course = (b.rmc.course_deg - a.rmc.course_deg + 540.0).rem_euclid(360.0) - 180.0;
    let (poses, times) = (loaded.poses.poses(), loaded.poses.times());
    let path: f64 = poses
        .windows(2)
        .map(|w| (w[1].translation.vector - w[0].translation.vector).norm())
        .sum();
    let duration = times.last()? - times.first()?;
    let yaw = |p: &nalgebra::Isometry3<f64>| p.rotation.euler_angles().2.to_degrees();
    // Course is clockwise from north, yaw counter-clockwise: a left turn lowers the course.
    let turn = -(yaw(poses.last()?) - yaw(poses.first()?));
    (duration > 0.0).then(|| (path / duration, gps_speed, turn, course))
}

/// `NAME.png`: the fullest revolution's points and the map, side by side, 30 m across.
fn write_figure(
    out: &OutDir,
    name: &str,
    loaded: &recording::Loaded,
    mapped: &recording::Mapped,
) -> Result<(), EvalError> {
    let g = *mapped.grid.geometry();
    // The fullest posed revolution (the first and last may be partial; the earliest of
    // equals), as the mapping counted it; read again up to it.
    let no_revolution = || EvalError::Recording {
        file: name.to_string(),
        message: "no revolution within the poses".into(),
    };
    let best = mapped
        .revolutions
        .iter()
        .rev()
        .max_by_key(|r| r.returns)
        .ok_or_else(no_revolution)?;
    let mut scans = recording::RecordingScans::open(&loaded.recording, &loaded.dir)?;
    let (t, _, last) = loop {
        match scans.next_scan()? {
            Some(s) if s.0 == best.time && s.1 == best.sensor => break s,
            Some(_) => {}
            None => return Err(no_revolution()),
        }
    };
    let sensor = (loaded.poses.at(t).expect("posed")
        * recording::mount(&loaded.recording.sensors[0]))
    .cast::<f32>();
    let points: Vec<Point3<f32>> = last.iter().map(|p| sensor * Point3::from(p.xyz)).collect();
    let view = crate::render::View {
        center_x: f64::from(sensor.translation.vector.x),
        center_y: f64::from(sensor.translation.vector.y),
        size_m: 30.0,
        scale: 2,
    };
    let blank = EvidentialGrid::new(g, 1.0);
    let cloud = crate::render::render(&blank, &points, &view);
    let map = crate::render::render(&mapped.grid, &[], &view);
    crate::render::write_png(
        &out.path(&format!("{name}.png")),
        &crate::render::side_by_side(&cloud, &map),
    )
}

/// velodyne_decoder's counts and differences per capture, from `DSGRID_DECODE_REFERENCE`.
fn reference() -> Result<Option<String>, EvalError> {
    match std::env::var_os("DSGRID_DECODE_REFERENCE") {
        None => Ok(None),
        Some(p) => dsgrid_io::read::input_text(Path::new(&p))
            .map(Some)
            .map_err(|e| EvalError::from(dsgrid_fusion::FusionError::Read(e))),
    }
}

/// `real_data.csv`: one row per capture.
fn write_table(out: &OutDir, m: &[Measured], reference: Option<&str>) -> Result<(), EvalError> {
    let decoded = |name: &str| -> Vec<String> {
        reference
            .and_then(|r| r.lines().find(|l| l.split(',').next() == Some(name)))
            .map(|l| l.split(',').skip(2).take(4).map(str::to_string).collect())
            .unwrap_or_else(|| vec![String::new(); 4])
    };
    let opt = |v: Option<f64>, d| v.map_or(String::new(), |v| f(v, d));
    let rows: Vec<Vec<String>> = m
        .iter()
        .map(|c| {
            let mut row = vec![
                c.name.to_string(),
                c.model.clone(),
                c.still.to_string(),
                c.mount.0.to_string(),
                f(c.mount.1, 3),
                f(c.mount.2, 2),
                f(c.mount.3, 2),
                c.revolutions.to_string(),
                c.returns.to_string(),
            ];
            row.extend(decoded(c.name));
            row.extend(c.cells.iter().map(usize::to_string));
            row.push(c.thesis_empty.to_string());
            row.push(opt(c.changed.map(|v| 100.0 * v), 3));
            row.push(opt(c.drift.map(|d| d.0), 2));
            row.push(opt(c.drift.map(|d| d.1), 3));
            row.push(opt(c.drift.map(|d| d.2), 3));
            for k in 0..4 {
                row.push(opt(c.gps.map(|g| [g.0, g.1, g.2, g.3][k]), 2));
            }
            row
        })
        .collect();
    out.csv(
        "real_data.csv",
        &[
            "capture",
            "model",
            "still",
            "mount_from",
            "mount_height_m",
            "mount_roll_deg",
            "mount_pitch_deg",
            "revolutions",
            "returns",
            "velodyne_decoder_returns",
            "matched_share",
            "median_diff_mm",
            "p99_diff_mm",
            "occupied_cells",
            "empty_cells",
            "unknown_cells",
            "thesis_model_empty_cells",
            "changed_per_revolution_pct",
            "odometry_drift_cm",
            "odometry_drift_deg",
            "duration_s",
            "odometry_speed_mps",
            "gps_speed_mps",
            "odometry_turn_deg",
            "gps_course_change_deg",
        ],
        &rows,
    )
}

fn headline(m: &[Measured]) -> Vec<(String, String)> {
    let mut h = vec![(
        "captures read".to_string(),
        format!(
            "{} ({} returns)",
            m.len(),
            m.iter().map(|c| c.returns).sum::<usize>()
        ),
    )];
    for c in m {
        h.push((
            format!(
                "{} ({}): EMP cells, recording default / thesis model",
                c.name, c.model
            ),
            format!("{} / {}", c.cells[1], c.thesis_empty),
        ));
    }
    h
}

/// The claims, each decided by its numbers against a stated margin.
fn claims(m: &[Measured]) -> Vec<Claim> {
    let mut claims = Vec::new();
    // The default's free space: at least twice the thesis model's EMP cells everywhere.
    let ratios: Vec<(String, f64)> = m
        .iter()
        .map(|c| {
            (
                c.name.to_string(),
                c.cells[1] as f64 / c.thesis_empty.max(1) as f64,
            )
        })
        .collect();
    let worst = ratios.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
    let effect = Effect::single(worst.log2() - 1.0, 0.5);
    claims.push(Claim {
        claim: "A recording's default map (swept free space) finds free space the thesis model does not, on every real capture".into(),
        figure: "—".into(),
        measured: format!(
            "EMP cells default / thesis, lowest ratio {worst:.1}× (claim: ≥ 2×; effect log₂ ratio − 1 = {})",
            effect.describe("", 2)
        ),
        verdict: effect.verdict(), effects: Vec::new(), });
    // Static captures: odometry stands still.
    let still: Vec<&Measured> = m.iter().filter(|c| c.still && c.revolutions >= 4).collect();
    let cm = still
        .iter()
        .filter_map(|c| c.drift)
        .map(|d| d.0)
        .fold(0.0, f64::max);
    let deg = still
        .iter()
        .filter_map(|c| c.drift)
        .map(|d| d.1)
        .fold(0.0, f64::max);
    let (e_cm, e_deg) = (
        Effect::single(STILL_CM.0 - cm, STILL_CM.1),
        Effect::single(STILL_DEG.0 - deg, STILL_DEG.1),
    );
    claims.push(Claim {
        claim: format!(
            "LiDAR odometry on a static real capture stays within {} cm and {}°",
            STILL_CM.0, STILL_DEG.0
        ),
        figure: "—".into(),
        measured: format!(
            "largest drift over {} static captures of ≥ 4 revolutions: {cm:.2} cm ({}), {deg:.3}° ({})",
            still.len(),
            e_cm.describe("cm", 2),
            e_deg.describe("°", 3)
        ),
        verdict: Verdict::all(&[e_cm.verdict(), e_deg.verdict()]), effects: Vec::new(), });
    if let Some((c, (odo, gps, turn, course))) = m.iter().find_map(|c| c.gps.map(|g| (c, g))) {
        let steps: Vec<String> = c.speeds.iter().map(|v| format!("{v:.1}")).collect();
        let share = (odo - gps).abs() / gps.max(1e-9);
        let e = Effect::single(SPEED_SHARE.0 - share, SPEED_SHARE.1);
        claims.push(Claim {
            claim: format!(
                "LiDAR odometry on the HDL-32E drive gives the GPS's speed within {:.0} %",
                100.0 * SPEED_SHARE.0
            ),
            figure: "—".into(),
            measured: format!(
                "odometry {odo:.2} m/s, $GPRMC {gps:.2} m/s: {:.1} % apart ({}); from revolution to revolution {} m/s; turn {turn:+.2}° vs course change {course:+.2}°",
                100.0 * share,
                e.describe("", 3),
                steps.join(", ")
            ),
            verdict: e.verdict(), effects: Vec::new(), });
    }
    claims
}

inventory::submit! {
    Experiment {
        id: "real_data",
        title: "Real Velodyne captures",
        thesis: "—",
        runs: "the captures of ../shared/real: decode, maps, stability, odometry",
        order: 65,
        run: real_data_experiment,
    }
}
