//! The output folder of a mapped recording: the map files, the tracker's clusters, the
//! summary and the report.

use std::path::Path;

use super::load::Loaded;
use super::map::{Mapped, Revolution};
use super::scans::CaptureInfo;
use crate::EvalError;

/// Writes the map of a recording into `out`: `map.pgm`/`map.yaml` (ROS map_server), `map.png`,
/// `summary.csv`, `poses.tum` (the trajectory the map was made with), `revolutions.csv` and
/// `report.md`. Returns the headline numbers.
pub fn write(
    loaded: &Loaded,
    mapped: &Mapped,
    out: &Path,
) -> Result<Vec<(String, String)>, EvalError> {
    let grid = &mapped.grid;
    let g = *grid.geometry();
    grid.write_map_server(&out.join("map"))?;
    let (cx, cy) = g.center_of(g.width / 2, g.height / 2);
    let view = crate::render::View {
        center_x: cx,
        center_y: cy,
        size_m: (g.width.max(g.height) as f64) * g.resolution,
        scale: 1,
    };
    crate::render::write_png(
        &out.join("map.png"),
        &crate::render::render(grid, &[], &view),
    )?;
    let (mut occupied, mut free) = (0usize, 0usize);
    for i in 0..g.len() {
        match grid.state_at(i) {
            dsgrid_fusion::CellState::Occupied => occupied += 1,
            dsgrid_fusion::CellState::Empty => free += 1,
            _ => {}
        }
    }
    let mut csv = String::from("sensor,revolutions_fused,revolutions_without_pose\n");
    for (k, s) in loaded.recording.sensors.iter().enumerate() {
        csv.push_str(&format!(
            "{},{},{}\n",
            dsgrid_sim::export::csv_field(&s.name),
            mapped.scans[k],
            mapped.unposed[k]
        ));
    }
    dsgrid_io::temp::write_atomic(&out.join("summary.csv"), csv.as_bytes())?;
    let mut files = String::from("`map.pgm`/`map.yaml` (ROS map_server), `map.png`, `summary.csv`");
    let mut tracked = None;
    if let Some(clusters) = &mapped.clusters {
        crate::drive::tracking::write_objects(&out.join("tracking.csv"), clusters)?;
        files.push_str(", `tracking.csv` (per frame the clusters of dynamic cells the HBOF found: centroid, mean velocity, cells, dynamic mass)");
        tracked = Some(clusters.len() as f64 / mapped.frames.max(1) as f64);
    }
    let mut headline = vec![
        (
            "revolutions fused".to_string(),
            mapped.scans.iter().sum::<usize>().to_string(),
        ),
        ("returns fused".to_string(), mapped.points.to_string()),
        ("occupied cells".to_string(), occupied.to_string()),
        ("empty cells".to_string(), free.to_string()),
    ];
    if let Some(per_frame) = tracked {
        headline.push((
            "clusters of dynamic cells per frame (mean)".to_string(),
            format!("{per_frame:.2}"),
        ));
    }
    let mut report = format!(
        "# {} — map of a recording\n\n{} from {} sensors.\n\n| quantity | value |\n|---|---:|\n",
        loaded.recording.name,
        g.describe(),
        loaded.recording.sensors.len()
    );
    for (q, v) in &headline {
        report.push_str(&format!("| {q} | {v} |\n"));
    }
    if !mapped.captures.is_empty() {
        report.push_str("\n## Captures\n\n");
        for c in &mapped.captures {
            report.push_str(&format!("- **{}**:\n", c.sensor));
            for line in &c.summary {
                report.push_str(&format!("  - {}\n", line.trim()));
            }
        }
        if mapped.captures.iter().any(|c| !c.positions.is_empty()) {
            write_gps(&out.join("gps.csv"), &mapped.captures)?;
            files.push_str(", `gps.csv` (the `$GPRMC` sentences of the position packets: time, fix, position, speed and course over ground)");
        }
    }
    let mounts = mount_lines(loaded);
    if !mounts.is_empty() {
        report.push_str("\n## Mounts from the ground\n\n");
        report.push_str(&mounts.concat());
    }
    if !mapped.revolutions.is_empty() {
        let poses = write_poses(&out.join("poses.tum"), loaded, mapped)?;
        files.push_str(&format!(
            ", `poses.tum` (the {poses} poses of `base_link` in the map frame the revolutions of {} were placed with, at their start on the capture's clock: TUM, `t x y z qx qy qz qw`)",
            loaded.recording.sensors[0].name
        ));
        write_revolutions(&out.join("revolutions.csv"), loaded, mapped)?;
        report.push_str(&revolution_lines(loaded, mapped));
        files.push_str(", `revolutions.csv` (per revolution its returns, those labelled ground and obstacle, and the cells by state within reach of the sensor after it, and how many of them it changed)");
    }
    report.push_str(&format!(
        "\nA recording has no ground truth: the metrics that need one (confusion against the \
         truth, tracking errors) are left out. Files: {files}.\n"
    ));
    dsgrid_io::temp::write_atomic(&out.join("report.md"), report.as_bytes())?;
    Ok(headline)
}

/// The report's line for each sensor whose mount its ground gave (`height: Auto`).
fn mount_lines(loaded: &Loaded) -> Vec<String> {
    loaded
        .recording
        .sensors
        .iter()
        .zip(&loaded.mounts)
        .filter_map(|(s, m)| m.map(|m| (s, m)))
        .map(|(s, m)| {
            format!(
                "- **{}** (`height: Auto`): {:.3} m above its ground plane, roll {:.2}°, pitch \
                 {:.2}° — {} of {} low returns within 5 cm of the plane, RMS {:.1} mm\n",
                s.name,
                m.height,
                m.roll_deg,
                m.pitch_deg,
                m.inliers,
                m.candidates,
                m.rms * 1e3
            )
        })
        .collect()
}

/// `poses.tum`: the pose of `base_link` in the map at the start of each fused revolution of
/// the first sensor (the frames' times), as TUM (`t x y z qx qy qz qw`, seconds on the
/// capture's clock); returns how many.
fn write_poses(path: &Path, loaded: &Loaded, mapped: &Mapped) -> Result<usize, EvalError> {
    let mut tum = String::from(
        "# dsgrid: base_link in the map frame at each revolution's start (TUM: t x y z qx qy qz qw)\n",
    );
    let mut n = 0;
    for r in mapped.revolutions.iter().filter(|r| r.sensor == 0) {
        let Some(p) = loaded.poses.at(r.time) else {
            continue;
        };
        let (t, q) = (p.translation.vector, p.rotation.quaternion().coords);
        tum.push_str(&format!(
            "{:.6} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9} {:.9}\n",
            r.time, t.x, t.y, t.z, q.x, q.y, q.z, q.w
        ));
        n += 1;
    }
    dsgrid_io::temp::write_atomic(path, tum.as_bytes())?;
    Ok(n)
}

/// `revolutions.csv`: one row per revolution fused.
fn write_revolutions(path: &Path, loaded: &Loaded, mapped: &Mapped) -> Result<(), EvalError> {
    let mut csv = String::from(
        "sensor,time_s,returns,ground,obstacle,occupied_cells,empty_cells,unknown_cells,changed_cells\n",
    );
    for r in &mapped.revolutions {
        csv.push_str(&format!(
            "{},{:.6},{},{},{},{},{},{},{}\n",
            dsgrid_sim::export::csv_field(&loaded.recording.sensors[r.sensor].name),
            r.time,
            r.returns,
            r.ground,
            r.obstacle,
            r.cells[0],
            r.cells[1],
            r.cells[2],
            r.changed
        ));
    }
    Ok(dsgrid_io::temp::write_atomic(path, csv.as_bytes())?)
}

/// The report's lines on the revolutions: per sensor the ground returns per revolution
/// and the cells by state within reach after its last.
fn revolution_lines(loaded: &Loaded, mapped: &Mapped) -> String {
    let mut text = String::from("\n## Revolutions\n\n");
    for (k, s) in loaded.recording.sensors.iter().enumerate() {
        let revs: Vec<&Revolution> = mapped
            .revolutions
            .iter()
            .filter(|r| r.sensor == k)
            .collect();
        let Some(last) = revs.last() else { continue };
        let mut ground: Vec<usize> = revs.iter().map(|r| r.ground).collect();
        ground.sort_unstable();
        let returns: usize = revs.iter().map(|r| r.returns).sum();
        let share = |n: usize| 100.0 * n as f64 / last.cells.iter().sum::<usize>().max(1) as f64;
        text.push_str(&format!(
            "- **{}**: {} revolutions; ground returns per revolution median {} (min {}, max {}), \
             {:.1} % of its returns; after its last revolution the cells within reach are \
             {:.1} % occupied, {:.1} % empty, {:.1} % unknown\n",
            s.name,
            revs.len(),
            ground[ground.len() / 2],
            ground[0],
            ground[ground.len() - 1],
            100.0 * ground.iter().sum::<usize>() as f64 / returns.max(1) as f64,
            share(last.cells[0]),
            share(last.cells[1]),
            share(last.cells[2])
        ));
    }
    text
}

/// `gps.csv`: per position packet its capture time and its sentence's fields.
fn write_gps(path: &Path, captures: &[CaptureInfo]) -> Result<(), EvalError> {
    let mut csv = String::from(
        "sensor,capture_time_s,utc_time_of_day_s,fix,latitude_deg,longitude_deg,speed_mps,course_deg\n",
    );
    let num = |v: f64, digits: usize| {
        if v.is_finite() {
            format!("{v:.digits$}")
        } else {
            String::new()
        }
    };
    for c in captures {
        for p in &c.positions {
            let r = &p.rmc;
            csv.push_str(&format!(
                "{},{:.6},{:.3},{},{},{},{},{}\n",
                dsgrid_sim::export::csv_field(&c.sensor),
                p.capture_us as f64 * 1e-6,
                r.time_of_day_s,
                u8::from(r.valid),
                num(r.latitude_deg, 7),
                num(r.longitude_deg, 7),
                num(r.speed_mps, 3),
                num(r.course_deg, 2)
            ));
        }
    }
    dsgrid_io::temp::write_atomic(path, csv.as_bytes())?;
    Ok(())
}
