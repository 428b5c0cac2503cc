//! `dsgrid` — the command-line program: parses arguments, shows progress, calls the
//! libraries. No algorithms live here.

/// `println!` that ends the program quietly (exit 141, as a shell reports a process ended
/// by SIGPIPE) when standard output is a closed pipe (`dsgrid … | head`), instead of
/// panicking.
macro_rules! say {
    ($($t:tt)*) => {
        $crate::say::say_line(format_args!($($t)*))
    };
}

mod args;
mod outdir;
mod run;
mod say;
mod sweep;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Instant;

use dsgrid_eval::drive::tracking::TrackingConfig;
use dsgrid_eval::experiments;
use dsgrid_eval::report;
use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::{export, Scenario, Simulator};
use run::UserRun;

/// LiDAR perception research toolkit: VLP-16 simulator, Dempster–Shafer grids, HBOF tracking.
#[derive(Parser)]
#[command(name = "dsgrid", version, about, long_about = None)]
struct Cli {
    /// Worker threads (default: all cores; at most 4 × the cores). Results do not depend
    /// on it.
    #[arg(long, global = true, value_name = "N", allow_negative_numbers = true, value_parser = thread_count)]
    threads: Option<usize>,
    /// Memory budget of a run's largest structures, e.g. 4G (default: half the RAM).
    #[arg(long, global = true, value_name = "SIZE", value_parser = dsgrid_io::budget::parse_size)]
    max_memory: Option<u64>,
    /// Bytes a run may write, e.g. 100G (default 50G).
    #[arg(long, global = true, value_name = "SIZE", value_parser = dsgrid_io::budget::parse_size)]
    max_output: Option<u64>,
    /// Largest input file read, e.g. 1G (default 256M).
    #[arg(long, global = true, value_name = "SIZE", value_parser = dsgrid_io::budget::parse_size)]
    max_input: Option<u64>,
    /// Replace an earlier dsgrid run in the output folder (its files are removed first).
    #[arg(long, global = true)]
    force: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate scenario files; exits non-zero at the first invalid one.
    Check {
        /// Scenario files (RON).
        #[arg(required = true, value_parser = args::path_arg)]
        files: Vec<PathBuf>,
    },
    /// Simulate a scenario: the clouds (PCD per frame and sensor, VLP-16 pcap per sensor,
    /// KITTI folder per sensor), poses.csv, movers.csv.
    Simulate {
        /// Scenario file (RON).
        #[arg(value_parser = args::path_arg)]
        file: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, value_name = "DIR", value_parser = args::path_arg)]
        out: PathBuf,
        /// Comma-separated output formats: pcd, pcap, kitti, mcap.
        #[arg(long, value_name = "LIST", default_value = "pcd")]
        format: String,
    },
    /// Calibrate two LiDARs from a ground plane and a wall (thesis App. B): a scenario's
    /// first frames or a recording's first revolutions of a standing vehicle; prints the
    /// mounts in the scenario's sensor syntax and their errors against the stated mounts.
    Calibrate {
        /// Scenario or recording file (RON) with two sensors.
        #[arg(value_parser = args::path_arg)]
        file: PathBuf,
        /// Also write mounts.ron, planes.csv and summary.txt here.
        #[arg(long, value_name = "DIR", value_parser = args::path_arg)]
        out: Option<PathBuf>,
        /// Frames (revolutions) of each sensor to accumulate.
        #[arg(long, value_name = "N", default_value_t = 5)]
        frames: usize,
        /// Measured distance between the two sensor centres, metres (default: the file's
        /// mounts, as a tape measure gives it).
        #[arg(long, value_name = "M")]
        baseline: Option<f64>,
        /// Side of the first sensor the second is on: right or left (default: as the file's
        /// mounts have it).
        #[arg(long, value_name = "SIDE")]
        side: Option<String>,
    },
    /// Run every experiment and write DIR/report.md and DIR/report.html.
    Reproduce {
        /// Output folder.
        #[arg(long, value_name = "DIR", default_value = "out", value_parser = args::path_arg)]
        out: PathBuf,
        /// Comma-separated experiment ids to run (default: all).
        #[arg(long, value_name = "ID,…", value_delimiter = ',')]
        only: Vec<String>,
        /// Shorten every run to a smoke test.
        #[arg(long)]
        quick: bool,
        /// Pipeline parameters (RON; default: the thesis values, configs/thesis.ron).
        #[arg(long, value_name = "CONFIG.ron", value_parser = args::path_arg)]
        config: Option<PathBuf>,
        /// Add K to the seed of every bundled scenario the experiments load (other sensor
        /// noise and scene relief): a single-run claim's run-to-run spread, run by run
        /// (scripts/seed_spread.py; claims.csv holds each run's effects).
        #[arg(long, value_name = "K", default_value_t = 0)]
        seed_offset: u64,
    },
    /// Fit the sensor error model to the real VLP-16 captures (experiment sim_to_real):
    /// prints each statistic, real against the simulated room, and the fitted fields of the
    /// sensor in scenario syntax.
    FitErrors {
        /// Folder of the real captures (default: ../shared/real or DSGRID_REAL_DATA).
        #[arg(long, value_name = "DIR", value_parser = args::path_arg)]
        real: Option<PathBuf>,
        /// Error-model fields to simulate with instead of the defaults, in scenario syntax,
        /// e.g. "gain_range_m: 45, mixing_length_m: 0.8".
        #[arg(long, value_name = "FIELDS")]
        set: Option<String>,
        /// White range noise to simulate with, metres (default: the sensor's default).
        #[arg(long, value_name = "M", allow_negative_numbers = true)]
        range_noise_std: Option<f32>,
    },
    /// One scenario end to end: simulate, fuse with every algorithm, score, draw.
    Run {
        /// Scenario file (RON).
        #[arg(value_parser = args::path_arg)]
        file: PathBuf,
        /// Pipeline parameters (RON; default: the thesis values, for a recording
        /// configs/recording.ron: the thesis values with the swept free space).
        #[arg(long, value_name = "CONFIG.ron", value_parser = args::path_arg)]
        config: Option<PathBuf>,
        /// Tracker settings (RON, the shape of configs/pedestrians.ron) for scenarios with
        /// movers (default: the HBOF defaults on the scene's grid); a recording is tracked
        /// only with them, on their grid.
        #[arg(long, value_name = "TRACKER.ron", value_parser = args::path_arg)]
        tracker: Option<PathBuf>,
        /// Output folder.
        #[arg(long, value_name = "DIR", default_value = "out/run", value_parser = args::path_arg)]
        out: PathBuf,
        /// Also write the run as a ROS 2 bag, DIR/bag/run.mcap: the simulation's clouds and
        /// poses, every algorithm's map (nav_msgs/OccupancyGrid), the DS cells and the
        /// tracker's velocities and clusters
        #[arg(long)]
        bag: bool,
        /// Where the maps' vehicle poses come from: truth, estimate (the scenario's
        /// pose_error; default) or odometry (LiDAR odometry on the scans, from the true
        /// first pose). Scenarios only.
        #[arg(long, value_name = "SOURCE", default_value = "estimate")]
        poses: String,
    },
    /// A parameter sweep (SWEEP.ron: axes over a scenario, a pipeline config and a tracker
    /// config, seeds per point, metrics): every item in parallel, or one shard of them;
    /// `dsgrid sweep merge DIR` builds the tables and figures from shards.
    #[command(args_conflicts_with_subcommands = true)]
    Sweep {
        #[command(subcommand)]
        action: Option<sweep::Action>,
        #[command(flatten)]
        args: sweep::Args,
    },
}

/// `--threads`: a whole number ≥ 1 (negative numbers are read as a value, so that they get
/// this message rather than "unexpected argument"); the upper limit is checked with the
/// command's other arguments.
fn thread_count(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i128>().map(usize::try_from) {
        Ok(Ok(n)) if n >= 1 => Ok(n),
        _ => Err(format!(
            "expected a thread count in 1..={} (at most {} × the cores; leave --threads out to use every core), found {s:?}",
            dsgrid_io::budget::max_threads(),
            dsgrid_io::budget::THREADS_PER_CORE,
        )),
    }
}

fn progress_bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    let style =
        ProgressStyle::with_template("{msg:>14} [{bar:40}] {pos}/{len} frames ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
    bar.set_style(style);
    bar.set_message(what.to_string());
    bar
}

fn check(files: &[PathBuf]) -> Result<()> {
    for file in files {
        let s = Scenario::load(file)?;
        say!(
            "{}: ok — {} objects, {} movers, {} sensors, {} frames at {} Hz",
            file.display(),
            s.world.objects.len(),
            s.movers.len(),
            s.sensors.len(),
            s.frame_count(),
            s.rotation_hz()
        );
    }
    Ok(())
}

fn fit_errors(real: Option<&Path>, set: Option<&str>, range_noise_std: Option<f32>) -> Result<()> {
    use dsgrid_eval::experiments::sim_to_real;
    let dir = match real {
        Some(d) if d.is_dir() => d.to_path_buf(),
        Some(d) => bail!("--real {}: not a folder", d.display()),
        None => dsgrid_eval::drive::recording::shared_captures().context(
            "no folder of real captures: ../shared/real is absent and DSGRID_REAL_DATA unset (give --real DIR)",
        )?,
    };
    let (_, text) = dsgrid_eval::scenarios::BUNDLED
        .iter()
        .find(|(n, _)| *n == "sim_to_real")
        .context("the bundled room sim_to_real")?;
    // The overrides are parsed as the error model's own fields (so text that closes the
    // structure and adds a field or a sensor is refused, not pasted in), set on the room's
    // sensor and checked by the scenario's own validation, named as `--set` gave them.
    let mut room = Scenario::from_bytes(text.as_bytes(), "scenarios/sim_to_real.ron")?;
    let sensor = room
        .sensors
        .first_mut()
        .context("the bundled room sim_to_real has no sensor")?;
    if let Some(n) = range_noise_std {
        sensor.range_noise_std = n;
    }
    if let Some(set) = set {
        sensor.errors = Some(set_fields(set)?);
    }
    let errors = dsgrid_sim::validate::validate(&room);
    if !errors.is_empty() {
        return Err(dsgrid_sim::ScenarioError::Invalid {
            file: "--set/--range-noise-std".into(),
            errors,
        }
        .into());
    }
    say!(
        "{}",
        sim_to_real::fit_report(&room, &dir)?.trim_end_matches('\n')
    );
    Ok(())
}

/// `--set FIELDS`: the sensor error model's fields (`gain_range_m: 45, …`), parsed as that
/// structure alone; a syntax error names the column of the text as given.
fn set_fields(set: &str) -> Result<dsgrid_sim::sensor_errors::SensorErrors> {
    dsgrid_io::syntax::parse_ron(&format!("({set})"), "--set").map_err(|mut e| {
        // One column for the opening parenthesis added; an error at the closing one is at
        // the end of the text.
        if e.line == 1 {
            e.column = e.column.saturating_sub(1).clamp(1, set.chars().count().max(1));
        }
        anyhow::anyhow!(
            "--set {set:?}: column {}: {} (expected the error model's fields, e.g. \"gain_range_m: 45, mixing_length_m: 0.8\")",
            e.column,
            e.message
        )
    })
}

fn calibrate(
    file: &Path,
    out: Option<&Path>,
    frames: usize,
    baseline: Option<f64>,
    side: Option<&str>,
    force: bool,
) -> Result<()> {
    use dsgrid_align::calibration::Side;
    let side = match side {
        None => None,
        Some("right") => Some(Side::Right),
        Some("left") => Some(Side::Left),
        Some(other) => bail!("--side: expected right or left, found {other:?}"),
    };
    if frames == 0 {
        bail!("--frames: expected at least 1");
    }
    let text = dsgrid_io::read::input_text(file).with_context(|| file.display().to_string())?;
    let input = file.display().to_string();
    let run = if dsgrid_eval::drive::recording::is_recording(&text) {
        let loaded = dsgrid_eval::drive::recording::load(file)?;
        dsgrid_eval::drive::calibrate::from_recording(&loaded, &input, frames, baseline, side)?
    } else {
        let scenario = Scenario::load(file)?;
        dsgrid_eval::drive::calibrate::from_scenario(&scenario, &input, frames, baseline, side)?
    };
    if let Some(out) = out {
        let folder = outdir::claim(out, force)?;
        run.write(out)?;
        folder.finish("calibrate")?;
    }
    say!("{}", run.summary().trim_end_matches('\n'));
    Ok(())
}

fn simulate(file: &Path, out: &Path, format: &str, force: bool) -> Result<()> {
    let formats = export::Formats::parse(format).map_err(|e| anyhow::anyhow!("--format: {e}"))?;
    let scenario = Scenario::load(file)?;
    let bytes = export::estimated_bytes_of(&scenario, &formats);
    let scans = (scenario.frame_count() * scenario.sensors.len()).max(1) as u64;
    dsgrid_io::budget::output(
        "the simulation output",
        &format!(
            "{} frames × {} sensors of at most {} per scan: duration = {} s in {}",
            scenario.frame_count(),
            scenario.sensors.len(),
            dsgrid_io::num::bytes(bytes / scans),
            scenario.duration,
            file.display()
        ),
        bytes,
    )?;
    let folder = outdir::claim(out, force)?;
    let sim = Simulator::new(&scenario);
    let bar = progress_bar(sim.frame_count(), &scenario.name);
    export::write_simulation(&sim, out, &formats, |k| bar.set_position(k as u64))?;
    bar.finish_and_clear();
    folder.finish("simulate")?;
    say!(
        "{}: {} frames × {} sensors written to {}",
        scenario.name,
        sim.frame_count(),
        scenario.sensors.len(),
        out.display()
    );
    Ok(())
}

/// Progress bars keyed by stage, shared by experiments running in parallel.
struct Bars {
    multi: MultiProgress,
    bars: Mutex<HashMap<String, ProgressBar>>,
}

impl Bars {
    fn new() -> Bars {
        Bars {
            multi: MultiProgress::new(),
            bars: Mutex::new(HashMap::new()),
        }
    }

    fn update(&self, stage: &str, done: u64, total: u64) {
        let Ok(mut bars) = self.bars.lock() else {
            return;
        };
        let bar = bars
            .entry(stage.to_string())
            .or_insert_with(|| self.multi.add(progress_bar(total as usize, stage)));
        bar.set_length(total);
        bar.set_position(done);
        if done >= total {
            bar.finish_and_clear();
        }
    }
}

fn load_config(path: Option<&Path>) -> Result<PipelineConfig> {
    Ok(match path {
        Some(p) => PipelineConfig::load(p)?,
        None => PipelineConfig::default(),
    })
}

fn reproduce(
    out: &Path,
    only: &[String],
    (quick, seed_offset): (bool, u64),
    config: Option<&Path>,
    force: bool,
) -> Result<()> {
    let all = experiments::ids();
    for id in only {
        if !all.contains(&id.as_str()) {
            bail!(
                "--only: unknown experiment {id:?}; expected one of {}",
                all.join(", ")
            );
        }
    }
    let ids: Vec<&str> = all
        .iter()
        .copied()
        .filter(|id| only.is_empty() || only.iter().any(|o| o == id))
        .collect();
    let opts = experiments::Options {
        quick,
        config: load_config(config)?,
        seed_offset,
    };
    if opts.config.grid.follow_vehicle {
        bail!(
            "--config {}: grid.follow_vehicle: the experiments place their own grids, fixed or following as each measures; a grid that follows the vehicle is for dsgrid run",
            config.map_or(String::new(), |p| p.display().to_string())
        );
    }
    let folder = outdir::claim(out, force)?;
    let start = Instant::now();
    let bars = Bars::new();
    let (reports, costs) = experiments::run_all(&ids, out, &opts, &|s: &str, d: u64, t: u64| {
        bars.update(s, d, t)
    })?;
    let secs = start.elapsed().as_secs_f64();
    let preface = format!(
        "Reproduction of Högger (2016) with dsgrid {}: experiments {} in {:.0} s{}.",
        env!("CARGO_PKG_VERSION"),
        ids.join(", "),
        secs,
        if quick {
            " (quick smoke run: shortened durations)"
        } else {
            ""
        }
    ) + &if seed_offset > 0 {
        format!(" Every bundled scenario's seed + {seed_offset} (--seed-offset).")
    } else {
        String::new()
    };
    report::write(out, "dsgrid reproduce", &preface, &reports, &costs)?;
    folder.finish("reproduce")?;
    for r in &reports {
        for (q, v) in &r.headline {
            say!("{:<16} {q}: {v}", r.id);
        }
    }
    say!(
        "report: {} ({secs:.0} s)",
        out.join("report.html").display()
    );
    Ok(())
}

fn run_scenario(
    file: &Path,
    config: Option<&Path>,
    tracker: Option<&Path>,
    out: &Path,
    (force, bag, poses): (bool, bool, &str),
) -> Result<()> {
    let poses = dsgrid_eval::poses::PoseChoice::parse(poses)
        .map_err(|e| anyhow::anyhow!("--poses: {e}"))?;
    let text = dsgrid_io::read::input_text(file).with_context(|| file.display().to_string())?;
    if dsgrid_eval::drive::recording::is_recording(&text) {
        if poses != dsgrid_eval::poses::PoseChoice::Estimate {
            bail!("--poses: a recording's poses come from its file (its poses: entry)");
        }
        return run_recording(file, config, tracker, out, force, bag);
    }
    let scenario = Scenario::load(file)?;
    if let (Some(t), true) = (tracker, scenario.movers.is_empty()) {
        bail!(
            "--tracker {}: {} has no movers, so there is nothing to track and the tracker would not run; drop --tracker, or add movers to the scenario",
            t.display(),
            file.display()
        );
    }
    let config = load_config(config)?;
    let tracker = tracker.map(TrackingConfig::load).transpose()?;
    let plan = UserRun::plan(scenario, config, tracker, poses)?;
    let folder = outdir::claim(out, force)?;
    let bars = Bars::new();
    let progress = |s: &str, d: u64, t: u64| bars.update(s, d, t);
    let reports = plan.run(out, &file.display().to_string(), &progress, bag)?;
    folder.finish("run")?;
    for (q, v) in reports.iter().flat_map(|r| &r.headline) {
        say!("{q}: {v}");
    }
    say!("report: {}", out.join("report.html").display());
    Ok(())
}

/// `dsgrid run RECORDING.ron`: the recording's captures mapped with its poses; tracked with
/// `--tracker`; its bag with `--bag`.
fn run_recording(
    file: &Path,
    config: Option<&Path>,
    tracker: Option<&Path>,
    out: &Path,
    force: bool,
    bag: bool,
) -> Result<()> {
    let loaded = dsgrid_eval::drive::recording::load(file)?;
    // A recording's default: the thesis values with the swept free space.
    let config = match config {
        Some(p) => PipelineConfig::load(p)?,
        None => PipelineConfig::recording(),
    };
    let tracker = tracker.map(TrackingConfig::load).transpose()?;
    let folder = outdir::claim(out, force)?;
    let bag_path = out.join("bag").join("run.mcap");
    if bag {
        std::fs::create_dir_all(out.join("bag"))
            .with_context(|| out.join("bag").display().to_string())?;
    }
    let mapped = dsgrid_eval::drive::recording::map(
        &loaded,
        dsgrid_eval::drive::recording::MapOptions {
            config: &config,
            margin: RECORDING_MARGIN_M,
            tracker: tracker.as_ref(),
            bag: bag.then_some(bag_path.as_path()),
        },
    )?;
    let headline = dsgrid_eval::drive::recording::write(&loaded, &mapped, out)?;
    folder.finish("run")?;
    for (q, v) in headline {
        say!("{q}: {v}");
    }
    say!("report: {}", out.join("report.md").display());
    Ok(())
}

/// How far past the poses' extent a recording's map reaches, metres (a VLP-16 sees the
/// ground to about 40 m from 1.9 m up).
const RECORDING_MARGIN_M: f64 = 40.0;

fn run(cli: Cli) -> Result<()> {
    let defaults = dsgrid_io::budget::Budget::default();
    dsgrid_io::budget::set(dsgrid_io::budget::Budget {
        memory: cli.max_memory.unwrap_or(defaults.memory),
        output: cli.max_output.unwrap_or(defaults.output),
        input: cli.max_input.unwrap_or(defaults.input),
    });
    if let Some(n) = cli.threads {
        let cap = dsgrid_io::budget::max_threads();
        if n > cap {
            bail!(
                "--threads: expected 1..={cap} ({} × the {} cores), found {n}",
                dsgrid_io::budget::THREADS_PER_CORE,
                cap / dsgrid_io::budget::THREADS_PER_CORE
            );
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("--threads: cannot start the thread pool")?;
    }
    match cli.command {
        Command::Check { files } => check(&files),
        Command::Simulate { file, out, format } => simulate(&file, &out, &format, cli.force),
        Command::Calibrate {
            file,
            out,
            frames,
            baseline,
            side,
        } => calibrate(
            &file,
            out.as_deref(),
            frames,
            baseline,
            side.as_deref(),
            cli.force,
        ),
        Command::Reproduce {
            out,
            only,
            quick,
            config,
            seed_offset,
        } => reproduce(
            &out,
            &only,
            (quick, seed_offset),
            config.as_deref(),
            cli.force,
        ),
        Command::FitErrors {
            real,
            set,
            range_noise_std,
        } => fit_errors(real.as_deref(), set.as_deref(), range_noise_std),
        Command::Run {
            file,
            config,
            tracker,
            out,
            bag,
            poses,
        } => run_scenario(
            &file,
            config.as_deref(),
            tracker.as_deref(),
            &out,
            (cli.force, bag, &poses),
        ),
        Command::Sweep { action, args } => sweep::command(action, args, cli.force),
    }
}

/// An error and its causes, each after a colon — less what is said twice: a cause whose
/// words the message already holds is left out, and a cause that starts with the message
/// (a file named as context, then by its reader) replaces it.
fn message(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if c.starts_with(&text) {
            text = c;
        } else if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text
}

fn main() -> ExitCode {
    // SIGINT/SIGTERM: remove this run's temporary files, then exit 130.
    let _ = ctrlc::set_handler(|| {
        let removed = dsgrid_io::temp::remove_pending();
        eprintln!("\ninterrupted: {removed} temporary files removed; finished files are kept");
        std::process::exit(130);
    });
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            ExitCode::FAILURE
        }
    }
}
