//! `dsgrid simulate` output: per frame one PCD per sensor, `poses.csv`, `movers.csv`, and the
//! resolved scenario. Every file is written under a temporary name and renamed when complete,
//! so an interrupted run never leaves a half-written file under a final name.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Isometry3;

use crate::error::OutputError;
use crate::pcd::PcdCloud;
use crate::simulator::{Frame, Simulator};
use dsgrid_io::temp::write_atomic;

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

/// Splits a CSV row into its fields: the inverse of [`csv_field`] (a quoted field may hold
/// commas, `""` is a quote inside it).
pub fn csv_fields(row: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted, mut chars) =
        (Vec::new(), String::new(), false, row.chars().peekable());
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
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

/// The output formats of `dsgrid simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formats {
    /// `pcd/<frame>_<sensor>.pcd` (the default).
    pub pcd: bool,
    /// `pcap/<sensor>.pcap`: VLP-16 UDP packets ([`crate::pcap_export`]).
    pub pcap: bool,
    /// `kitti/<sensor>/…`: a KITTI odometry sequence ([`crate::kitti_export`]).
    pub kitti: bool,
    /// `bag/simulation.mcap`: a ROS 2 bag ([`crate::mcap_export`]).
    pub mcap: bool,
}

impl Default for Formats {
    fn default() -> Self {
        Formats {
            pcd: true,
            pcap: false,
            kitti: false,
            mcap: false,
        }
    }
}

impl Formats {
    /// Parses a comma-separated list of `pcd`, `pcap`, `kitti`, `mcap`.
    pub fn parse(list: &str) -> Result<Formats, String> {
        let mut f = Formats {
            pcd: false,
            pcap: false,
            kitti: false,
            mcap: false,
        };
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            match name {
                "pcd" => f.pcd = true,
                "pcap" => f.pcap = true,
                "kitti" => f.kitti = true,
                "mcap" => f.mcap = true,
                other => {
                    return Err(format!(
                    "unknown format {other:?}; expected a comma-separated list of pcd, pcap, kitti, mcap"
                ))
                }
            }
        }
        if !(f.pcd || f.pcap || f.kitti || f.mcap) {
            return Err(
                "no format given; expected a comma-separated list of pcd, pcap, kitti, mcap".into(),
            );
        }
        Ok(f)
    }
}

/// An MCAP writer's error as an output error naming the file.
fn mcap_error(path: &Path, e: mcap::McapError) -> OutputError {
    OutputError::Io {
        path: path.display().to_string(),
        cause: std::io::Error::other(e.to_string()),
    }
}

/// Bytes of one pcap record of a VLP-16 data packet: record header 16, frame headers 42,
/// payload 1,206.
pub const PCAP_PACKET_BYTES: u64 = 16 + 42 + 1206;

/// An upper bound of the bytes `dsgrid simulate` writes for `scenario` in `formats`: every
/// beam of every firing returns (a real scene returns fewer), plus headers and the CSV rows.
pub fn estimated_bytes_of(scenario: &crate::Scenario, formats: &Formats) -> u64 {
    let hz = scenario.rotation_hz();
    // The densest sensor bounds every scan.
    let (firings, rays, per_packet) = scenario
        .sensors
        .iter()
        .map(|s| {
            let f = crate::lidar::Firing::of(s.model, hz);
            let per_packet = crate::pcap_export::cycles_per_packet(&f) as f64;
            (f.max_columns() as f64, f.rays() as f64, per_packet)
        })
        .fold((0.0f64, 0.0f64, 24.0f64), |a, b| {
            (a.0.max(b.0), a.1.max(b.1), a.2.min(b.2))
        });
    let scans = scenario.frame_count() as f64 * scenario.sensors.len() as f64;
    let mut per_scan = 0.0;
    if formats.pcd {
        per_scan += rays * PCD_POINT_BYTES as f64 + 1024.0;
    }
    if formats.pcap {
        per_scan += (firings / per_packet + 1.0) * PCAP_PACKET_BYTES as f64;
    }
    if formats.kitti {
        per_scan += rays * 16.0 + 300.0;
    }
    if formats.mcap {
        per_scan += rays * dsgrid_formats::ros2::POINT_STEP as f64 + 1024.0;
    }
    let rows = scenario.frame_count() as f64 * (200.0 + 150.0 * scenario.movers.len() as f64);
    let total = scans * per_scan + rows;
    if total < u64::MAX as f64 {
        total as u64
    } else {
        u64::MAX
    }
}

/// Simulates every frame and writes the output folder: `scenario.ron`, `poses.csv`,
/// `movers.csv` and the clouds in `formats`. `progress` is called after each frame with the
/// number of frames done.
pub fn write_simulation(
    sim: &Simulator,
    dir: &Path,
    formats: &Formats,
    progress: impl Fn(usize),
) -> Result<(), OutputError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |cause| OutputError::Io { path, cause }
    };
    let pcd_dir = dir.join("pcd");
    if formats.pcd {
        create_dir(&pcd_dir)?;
    }
    write_atomic(
        &dir.join("scenario.ron"),
        sim.scenario().to_ron().as_bytes(),
    )?;
    let names: Vec<String> = sim
        .scenario()
        .sensors
        .iter()
        .map(|s| s.name.clone())
        .collect();
    // pcap: one stream per sensor into a temporary file, committed at the end.
    let mut pcaps = Vec::new();
    if formats.pcap {
        create_dir(&dir.join("pcap"))?;
        for (k, name) in names.iter().enumerate() {
            let path = dir.join("pcap").join(format!("{name}.pcap"));
            let tmp = dsgrid_io::temp::TempFile::new(&path);
            let file = tmp.create().map_err(io(&path))?;
            let stream = crate::pcap_export::PcapStream::new(
                std::io::BufWriter::new(file),
                k,
                sim.firing_of(k),
                sim.scenario().start_time,
            )
            .map_err(io(&path))?;
            pcaps.push((path, tmp, stream));
        }
    }
    let mut bag = None;
    if formats.mcap {
        create_dir(&dir.join("bag"))?;
        let path = dir.join("bag").join("simulation.mcap");
        let tmp = dsgrid_io::temp::TempFile::new(&path);
        let file = tmp.create().map_err(io(&path))?;
        let stream = crate::mcap_export::McapStream::new(
            std::io::BufWriter::with_capacity(1 << 22, file),
            sim,
        )
        .map_err(|e| mcap_error(&path, e))?;
        bag = Some((path, tmp, stream));
    }
    let kitti_dirs: Vec<std::path::PathBuf> =
        names.iter().map(|n| dir.join("kitti").join(n)).collect();
    if formats.kitti {
        for d in &kitti_dirs {
            create_dir(&d.join("velodyne"))?;
        }
    }
    let mut kitti_poses = vec![String::new(); names.len()];
    let mut kitti_times = String::new();
    let mut first_poses = Vec::new();
    let mut poses = format!("{POSES_HEADER}\n");
    let mut movers = format!("{MOVERS_HEADER}\n");
    for k in 0..sim.frame_count() {
        let frame = sim.frame(k);
        if k == 0 {
            first_poses = frame.scans.iter().map(|s| s.world_from_sensor).collect();
        }
        for (s, scan) in frame.scans.iter().enumerate() {
            if formats.pcd {
                PcdCloud::from_scan(scan).write(&pcd_dir.join(pcd_name(k, &scan.sensor_name)))?;
            }
            if let Some((path, _, stream)) = pcaps.get_mut(s) {
                stream
                    .add_scan(scan, sim.columns_of(s, k))
                    .map_err(io(path))?;
            }
            if formats.kitti {
                let bin = kitti_dirs[s].join("velodyne").join(format!("{k:06}.bin"));
                write_atomic(&bin, &crate::kitti_export::encode_bin(scan))?;
                crate::kitti_export::pose_line(
                    &mut kitti_poses[s],
                    &first_poses[s],
                    &scan.world_from_sensor,
                );
            }
        }
        if formats.kitti {
            let _ = writeln!(kitti_times, "{:e}", frame.time - sim.frame_time(0));
        }
        if let Some((path, _, stream)) = bag.as_mut() {
            stream.add_frame(&frame).map_err(|e| mcap_error(path, e))?;
        }
        pose_row(&mut poses, &frame);
        mover_rows(&mut movers, &frame);
        progress(k + 1);
    }
    if let Some((path, tmp, stream)) = bag {
        let mut out = stream.finish().map_err(|e| mcap_error(&path, e))?;
        std::io::Write::flush(&mut out).map_err(io(&path))?;
        drop(out);
        tmp.commit().map_err(io(&path))?;
    }
    for (path, tmp, stream) in pcaps {
        stream.finish().map_err(io(&path))?;
        tmp.commit().map_err(io(&path))?;
    }
    if formats.kitti {
        for (d, p) in kitti_dirs.iter().zip(&kitti_poses) {
            write_atomic(&d.join("poses.txt"), p.as_bytes())?;
            write_atomic(&d.join("times.txt"), kitti_times.as_bytes())?;
        }
    }
    write_atomic(&dir.join("poses.csv"), poses.as_bytes())?;
    Ok(write_atomic(&dir.join("movers.csv"), movers.as_bytes())?)
}
