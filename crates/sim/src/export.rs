//! `dsgrid simulate` output: per frame one PCD per sensor, `poses.csv`, `movers.csv`, and the
//! resolved scenario. Every file is written under a temporary name and renamed when complete,
//! so an interrupted run never leaves a half-written file under a final name.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Isometry3;

use crate::error::OutputError;
use crate::pcd::PcdCloud;
use crate::simulator::{Frame, Simulator};

/// Writes `bytes` to `path` atomically: a unique temporary name first, then a rename
/// ([`dsgrid_io::temp`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    dsgrid_io::temp::write_atomic(path, bytes).map_err(|cause| OutputError::Io {
        path: path.display().to_string(),
        cause,
    })
}

/// Creates a directory and its parents, naming it in the error.
pub fn create_dir(path: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(path).map_err(|cause| OutputError::Io {
        path: path.display().to_string(),
        cause,
    })
}

/// Quotes a CSV field when it needs it (RFC 4180).
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Header of `poses.csv`.
pub const POSES_HEADER: &str = "frame,time_s,true_x_m,true_y_m,true_z_m,true_roll_deg,true_pitch_deg,true_yaw_deg,est_x_m,est_y_m,est_z_m,est_roll_deg,est_pitch_deg,est_yaw_deg";

/// Header of `movers.csv`.
pub const MOVERS_HEADER: &str =
    "frame,time_s,id,name,x_m,y_m,z_m,yaw_deg,vx_mps,vy_mps,vz_mps,yaw_rate_dps";

fn pose_columns(out: &mut String, p: &Isometry3<f32>) {
    let t = p.translation.vector;
    let (r, pi, y) = p.rotation.euler_angles();
    let _ = write!(
        out,
        ",{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
        t.x + 0.0,
        t.y + 0.0,
        t.z + 0.0,
        r.to_degrees() + 0.0,
        pi.to_degrees() + 0.0,
        y.to_degrees() + 0.0
    );
}

/// Appends a frame's line to `poses.csv` text.
pub fn pose_row(out: &mut String, f: &Frame) {
    let _ = write!(out, "{},{:.6}", f.index, f.time);
    pose_columns(out, &f.ego_true);
    pose_columns(out, &f.ego_estimated);
    out.push('\n');
}

/// Appends a frame's lines to `movers.csv` text.
pub fn mover_rows(out: &mut String, f: &Frame) {
    for m in &f.movers {
        let t = m.pose.translation.vector;
        let yaw = m.pose.rotation.euler_angles().2;
        let _ = writeln!(
            out,
            "{},{:.6},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            f.index,
            f.time,
            m.id,
            csv_field(&m.name),
            t.x,
            t.y,
            t.z,
            yaw.to_degrees(),
            m.velocity.x,
            m.velocity.y,
            m.velocity.z,
            m.yaw_rate.to_degrees()
        );
    }
}

/// File name of a frame's cloud for one sensor.
pub fn pcd_name(frame: usize, sensor: &str) -> String {
    format!("{frame:06}_{sensor}.pcd")
}

/// Bytes of one point in a PCD file (`x y z intensity ring time`).
pub const PCD_POINT_BYTES: u64 = 22;

/// An upper bound of the bytes `dsgrid simulate` writes for `scenario`: every beam of every
/// firing returns (a real scene returns fewer), plus 1 KiB of header per file and the CSV
/// rows.
pub fn estimated_bytes(scenario: &crate::Scenario) -> u64 {
    let hz = f64::from(scenario.rotation_hz());
    let firings = (1.0 / (hz * crate::lidar::FIRING_CYCLE_S)).ceil();
    let per_scan = firings * crate::lidar::LASERS as f64 * PCD_POINT_BYTES as f64 + 1024.0;
    let frames = scenario.frame_count() as f64;
    let rows = frames * (200.0 + 150.0 * scenario.movers.len() as f64);
    let total = frames * scenario.sensors.len() as f64 * per_scan + rows;
    if total < u64::MAX as f64 {
        total as u64
    } else {
        u64::MAX
    }
}

/// Simulates every frame and writes the output folder:
/// `scenario.ron`, `pcd/<frame>_<sensor>.pcd`, `poses.csv`, `movers.csv`.
/// `progress` is called after each frame with the number of frames done.
pub fn write_simulation(
    sim: &Simulator,
    dir: &Path,
    progress: impl Fn(usize),
) -> Result<(), OutputError> {
    let pcd_dir = dir.join("pcd");
    create_dir(&pcd_dir)?;
    write_atomic(
        &dir.join("scenario.ron"),
        sim.scenario().to_ron().as_bytes(),
    )?;
    let mut poses = format!("{POSES_HEADER}\n");
    let mut movers = format!("{MOVERS_HEADER}\n");
    for k in 0..sim.frame_count() {
        let frame = sim.frame(k);
        for scan in &frame.scans {
            PcdCloud::from_scan(scan).write(&pcd_dir.join(pcd_name(k, &scan.sensor_name)))?;
        }
        pose_row(&mut poses, &frame);
        mover_rows(&mut movers, &frame);
        progress(k + 1);
    }
    write_atomic(&dir.join("poses.csv"), poses.as_bytes())?;
    write_atomic(&dir.join("movers.csv"), movers.as_bytes())
}
