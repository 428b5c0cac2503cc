//! `dsgrid sweep`: a sweep file run on the local cores (with a progress bar), one shard of
//! it, its Slurm script, or its shards merged.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use dsgrid_eval::sweep::folder::Claim;
use dsgrid_eval::sweep::run::Shard;
use dsgrid_eval::sweep::{slurm, Sweep};
use indicatif::{ProgressBar, ProgressStyle};

/// `dsgrid sweep merge DIR`.
#[derive(clap::Subcommand)]
pub enum Action {
    /// Check that every item of the sweep in DIR is there once, of one manifest, and build
    /// its tables, figures and report (what a whole run builds at its end).
    Merge {
        /// The sweep's output folder.
        #[arg(value_parser = crate::args::path_arg)]
        dir: PathBuf,
    },
}

/// The arguments of `dsgrid sweep SWEEP.ron`.
#[derive(clap::Args)]
pub struct Args {
    /// Sweep file (RON; the README's "Parameter sweeps" and sweeps/ show its fields).
    #[arg(value_parser = crate::args::path_arg)]
    file: Option<PathBuf>,
    /// Output folder (shared by all shards).
    #[arg(long, value_name = "DIR", default_value = "out/sweep", value_parser = crate::args::path_arg)]
    out: PathBuf,
    /// Continue a sweep already in DIR: run only the items not there yet.
    #[arg(long)]
    resume: bool,
    /// Run only shard K of N: the items with index mod N = K (no merge; a shard keeps the
    /// items it finished before).
    #[arg(
        long,
        value_name = "K/N",
        allow_hyphen_values = true,
        conflicts_with = "shard_from_env"
    )]
    shard: Option<String>,
    /// Take the shard from a scheduler's environment: a Slurm array task, a Kubernetes
    /// indexed Job (JOB_COMPLETION_INDEX, with DSGRID_SHARD_COUNT) or GNU parallel
    /// (PARALLEL_SEQ, with DSGRID_SHARD_COUNT).
    #[arg(long)]
    shard_from_env: bool,
    /// Print the batch script that runs the sweep on a cluster instead of running it:
    /// `slurm` (an array job and its merge).
    #[arg(long, value_name = "SCHEDULER")]
    emit: Option<String>,
    /// With --emit: items per array task (default: the items spread over at most 100
    /// tasks).
    #[arg(long, value_name = "N")]
    items_per_task: Option<usize>,
    /// With --emit: CPUs per task (default 2).
    #[arg(long, value_name = "N", default_value_t = 2)]
    cpus_per_task: usize,
    /// With --emit: a further sbatch argument for both jobs, repeatable (e.g.
    /// --sbatch-arg=--time=2:00:00 --sbatch-arg=--mem=8G --sbatch-arg=--account=lab
    /// --sbatch-arg=--partition=cpu).
    #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
}

/// Runs `dsgrid sweep`.
pub fn command(action: Option<Action>, args: Args, force: bool) -> Result<()> {
    if let Some(Action::Merge { dir }) = action {
        let m = dsgrid_eval::sweep::table::merge(&dir)?;
        say!(
            "{}: {} items merged (manifest {}): results.csv, summary.csv, figures/, report.md",
            dir.display(),
            m.items,
            m.hash
        );
        return Ok(());
    }
    let Some(file) = args.file.clone() else {
        bail!("give a sweep file (dsgrid sweep SWEEP.ron --out DIR), or merge a sweep's folder (dsgrid sweep merge DIR)");
    };
    let sweep = Sweep::load(&file)?;
    if let Some(scheduler) = &args.emit {
        return emit(scheduler, &sweep, &file, &args);
    }
    let shard = match (&args.shard, args.shard_from_env) {
        (Some(s), _) => Some(Shard::parse(s).map_err(|e| anyhow::anyhow!("--shard: {e}"))?),
        (None, true) => Some(
            Shard::from_env(|name| std::env::var(name).ok())
                .map_err(|e| anyhow::anyhow!("--shard-from-env: {e}"))?,
        ),
        (None, false) => None,
    };
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{msg:>14} [{bar:40}] {pos}/{len} items ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(match shard {
        Some(s) => format!("shard {}/{}", s.index, s.count),
        None => "sweep".into(),
    });
    let claim = Claim {
        resume: args.resume,
        force,
    };
    let outcome = dsgrid_eval::sweep::run::run(&sweep, &args.out, claim, shard, &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    let threads = rayon::current_num_threads() as f64;
    say!(
        "{}: {} items run, {} kept from before, of {} in the sweep; {:.1} s wall, {:.1} s CPU ({:.0} % of {} threads)",
        args.out.display(),
        outcome.ran,
        outcome.kept,
        outcome.items,
        outcome.wall_s,
        outcome.cpu_s,
        100.0 * outcome.cpu_s / (outcome.wall_s * threads).max(1e-9),
        threads
    );
    if outcome.ran > 0 {
        say!(
            "per item: {:.3} s of work, {:.2} ms resolving and writing ({:.2} % of the work)",
            outcome.work_s / outcome.ran as f64,
            1e3 * outcome.overhead_s / outcome.ran as f64,
            100.0 * outcome.overhead_s / outcome.work_s.max(1e-12)
        );
    }
    if outcome.merged {
        say!(
            "results: {} (summary.csv, results.csv, figures/)",
            args.out.join("report.md").display()
        );
    } else {
        say!(
            "shard done; when every shard is: dsgrid sweep merge {}",
            args.out.display()
        );
    }
    Ok(())
}

/// `--emit SCHEDULER`: the batch script on standard output.
fn emit(scheduler: &str, sweep: &Sweep, file: &Path, args: &Args) -> Result<()> {
    if scheduler != "slurm" {
        bail!("--emit: expected slurm, found {scheduler:?}");
    }
    if args.cpus_per_task == 0 || args.items_per_task == Some(0) {
        bail!("--cpus-per-task and --items-per-task: expected at least 1");
    }
    let absolute = |p: &Path| -> Result<String> {
        Ok(std::path::absolute(p)
            .with_context(|| p.display().to_string())?
            .display()
            .to_string())
    };
    let program = std::env::current_exe().context("the dsgrid program's path")?;
    let items = sweep.items();
    let script = slurm::Script {
        sweep: &absolute(file)?,
        out: &absolute(&args.out)?,
        program: &program.display().to_string(),
        items,
        items_per_task: args.items_per_task.unwrap_or(items.div_ceil(100).max(1)),
        cpus: args.cpus_per_task,
        extra: &args.sbatch_args,
    };
    crate::say::say_line(format_args!("{}", script.text().trim_end()));
    Ok(())
}
