//! Simulation summary: how many frames and points each scenario produces and how long one
//! frame takes to simulate — the first row of `dsgrid reproduce`.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use dsgrid_sim::{export, OutputError, Scenario, Simulator};

/// Summary of one simulated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationSummary {
    /// Scenario name.
    pub scenario: String,
    /// Frames simulated.
    pub frames: usize,
    /// Sensors per frame.
    pub sensors: usize,
    /// Rays cast per frame (all sensors).
    pub rays_per_frame: usize,
    /// Mean returns per scan (one sensor, one frame).
    pub mean_points_per_scan: f64,
    /// Mean wall-clock time to simulate one frame, milliseconds.
    pub mean_ms_per_frame: f64,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
}

/// Simulates `frames` frames of a scenario (all when `None`) and summarises them.
/// `progress` is called after each frame.
pub fn summarize(
    scenario: &Scenario,
    frames: Option<usize>,
    progress: &dyn Fn(),
) -> SimulationSummary {
    let sim = Simulator::new(scenario);
    let n = frames.map_or(sim.frame_count(), |f| f.min(sim.frame_count()));
    let mut points = 0usize;
    let start = Instant::now();
    for k in 0..n {
        let frame = sim.frame(k);
        points += frame.scans.iter().map(|s| s.len()).sum::<usize>();
        progress();
    }
    let secs = start.elapsed().as_secs_f64();
    let sensors = scenario.sensors.len();
    SimulationSummary {
        scenario: scenario.name.clone(),
        frames: n,
        sensors,
        rays_per_frame: sim.rays_per_frame(),
        mean_points_per_scan: points as f64 / (n * sensors).max(1) as f64,
        mean_ms_per_frame: 1e3 * secs / n.max(1) as f64,
        real_time_factor: n as f64 * sim.firing().revolution_s() / secs.max(1e-12),
    }
}

/// Header of `summary.csv`.
pub const SUMMARY_HEADER: &str =
    "scenario,frames,sensors,rays_per_frame,mean_points_per_scan,mean_ms_per_frame,real_time_factor";

/// Writes `summary.csv` and `summary.md` into `dir`.
pub fn write_summaries(dir: &Path, rows: &[SimulationSummary]) -> Result<(), OutputError> {
    export::create_dir(dir)?;
    let mut csv = format!("{SUMMARY_HEADER}\n");
    let mut md = String::from(
        "| scenario | frames | sensors | rays/frame | points/scan | ms/frame | × real time |\n|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{:.1},{:.3},{:.2}",
            r.scenario,
            r.frames,
            r.sensors,
            r.rays_per_frame,
            r.mean_points_per_scan,
            r.mean_ms_per_frame,
            r.real_time_factor
        );
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.0} | {:.2} | {:.1} |",
            r.scenario,
            r.frames,
            r.sensors,
            r.rays_per_frame,
            r.mean_points_per_scan,
            r.mean_ms_per_frame,
            r.real_time_factor
        );
    }
    dsgrid_io::temp::write_atomic(&dir.join("summary.csv"), csv.as_bytes())?;
    Ok(dsgrid_io::temp::write_atomic(
        &dir.join("summary.md"),
        md.as_bytes(),
    )?)
}
