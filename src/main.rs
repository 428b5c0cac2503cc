//! `dsgrid` — the command-line program: parses arguments, shows progress, calls the
//! libraries. No algorithms live here.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use dsgrid_eval::{scenarios, simulation};
use dsgrid_sim::{export, Scenario, Simulator};

/// LiDAR perception research toolkit: VLP-16 simulator, Dempster–Shafer grids, HBOF tracking.
#[derive(Parser)]
#[command(name = "dsgrid", version, about, long_about = None)]
struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate scenario files; exits non-zero at the first invalid one.
    Check {
        /// Scenario files (RON).
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Simulate a scenario: per frame one PCD per sensor, poses.csv, movers.csv.
    Simulate {
        /// Scenario file (RON).
        file: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
    /// Run every experiment and write the report (for now: the simulation summary).
    Reproduce {
        /// Output folder.
        #[arg(long, value_name = "DIR", default_value = "out")]
        out: PathBuf,
        /// Comma-separated experiment ids to run (default: all).
        #[arg(long, value_name = "ID,…", value_delimiter = ',')]
        only: Vec<String>,
        /// Shorten every run to a smoke test (20 frames per scenario).
        #[arg(long)]
        quick: bool,
    },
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
        println!(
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

fn simulate(file: &Path, out: &Path) -> Result<()> {
    let scenario = Scenario::load(file)?;
    let sim = Simulator::new(&scenario);
    let bar = progress_bar(sim.frame_count(), &scenario.name);
    export::write_simulation(&sim, out, |k| bar.set_position(k as u64))?;
    bar.finish_and_clear();
    println!(
        "{}: {} frames × {} sensors written to {}",
        scenario.name,
        sim.frame_count(),
        scenario.sensors.len(),
        out.display()
    );
    Ok(())
}

fn reproduce(out: &Path, only: &[String], quick: bool) -> Result<()> {
    let known: Vec<&str> = scenarios::BUNDLED.iter().map(|(n, _)| *n).collect();
    for id in only {
        if !known.contains(&id.as_str()) {
            bail!(
                "--only: unknown experiment {id:?}; expected one of {}",
                known.join(", ")
            );
        }
    }
    let mut rows = Vec::new();
    for name in known
        .iter()
        .filter(|n| only.is_empty() || only.iter().any(|o| o == *n))
    {
        let scenario = scenarios::bundled(name)
            .context("bundled scenario list is inconsistent")?
            .with_context(|| format!("bundled scenario {name}"))?;
        let frames = quick.then_some(20);
        let n = frames.unwrap_or(usize::MAX).min(scenario.frame_count());
        let bar = progress_bar(n, name);
        rows.push(simulation::summarize(&scenario, frames, &|| bar.inc(1)));
        bar.finish_and_clear();
    }
    let dir = out.join("simulation");
    simulation::write_summaries(&dir, &rows)?;
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap_or_default();
    let report = format!(
        "# dsgrid reproduce\n\n{}\n## Simulation (SPEC §1)\n\nFull VLP-16 resolution, two sensors per frame.\n\n{md}",
        if quick { "Quick smoke run (`--quick`): 20 frames per scenario.\n" } else { "" }
    );
    export::write_atomic(&out.join("report.md"), report.as_bytes())?;
    print!("{md}");
    println!("report: {}", out.join("report.md").display());
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    if let Some(n) = cli.threads {
        if n == 0 {
            bail!("--threads: expected at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("--threads: cannot start the thread pool")?;
    }
    match cli.command {
        Command::Check { files } => check(&files),
        Command::Simulate { file, out } => simulate(&file, &out),
        Command::Reproduce { out, only, quick } => reproduce(&out, &only, quick),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
