//! The experiments of METHOD.md §5 and beyond, each in its own file that declares itself —
//! id, title, thesis figure, what it runs, its place in the report — with
//! `inventory::submit!` of an [`Experiment`]. `reproduce` finds them all through
//! [`all`]: there is no list to keep. Each receives one [`Context`] (the configs, quick or
//! full, its output folder, progress), writes its own folder (resolved config, CSVs with
//! units in the column names, PNG and SVG figures) and returns what the report shows.
//! Adding an experiment costs one file: the build finds it.

// One module per file of this folder, found by the build (`build.rs`): an experiment is
// its file alone.
include!(concat!(env!("OUT_DIR"), "/experiments.rs"));

use std::path::Path;

use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;

use crate::cost::{Cost, Meter};
use crate::output::{ExperimentReport, OutDir, Progress};
use crate::{scenarios, EvalError};

/// An experiment as it declares itself.
pub struct Experiment {
    /// Id: the folder name and what `--only` takes.
    pub id: &'static str,
    /// Title in the report.
    pub title: &'static str,
    /// The thesis figure or section it reproduces ("—" for new ones).
    pub thesis: &'static str,
    /// What it runs, in a few words.
    pub runs: &'static str,
    /// Its place in the report: ascending.
    pub order: u32,
    /// Runs it.
    pub run: fn(&Context<'_>) -> Result<ExperimentReport, EvalError>,
}

inventory::collect!(Experiment);

/// Every experiment, in report order.
pub fn all() -> Vec<&'static Experiment> {
    let mut v: Vec<&'static Experiment> = inventory::iter::<Experiment>.into_iter().collect();
    v.sort_by_key(|e| (e.order, e.id));
    v
}

/// Every experiment's id, in report order.
pub fn ids() -> Vec<&'static str> {
    all().iter().map(|e| e.id).collect()
}

/// The experiment `id`.
pub fn find(id: &str) -> Option<&'static Experiment> {
    all().into_iter().find(|e| e.id == id)
}

/// Options shared by all experiments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Shorten every run to a smoke test.
    pub quick: bool,
    /// Pipeline parameters.
    pub config: PipelineConfig,
    /// Added to the seed of every bundled scenario an experiment loads ([`Context::scenario`]):
    /// the same experiment on other sensor noise and scene relief, to measure a single-run
    /// claim's run-to-run spread (0: the scenarios' own seeds).
    pub seed_offset: u64,
}

/// What one experiment receives.
pub struct Context<'a> {
    /// Shorten the run to a smoke test.
    pub quick: bool,
    /// Pipeline parameters.
    pub config: PipelineConfig,
    /// Added to each bundled scenario's seed ([`Options::seed_offset`]).
    pub seed_offset: u64,
    /// Its output folder.
    pub out: OutDir,
    /// Progress callback.
    pub progress: Progress<'a>,
    /// Measures its stages ([`crate::cost`]).
    pub meter: Meter,
}

impl Context<'_> {
    /// The bundled sweep `name` (`sweeps/NAME.ron`) on this run's pipeline config and the
    /// bundled scenario and tracker config its file names (by file stem), after `edit`
    /// (what a quick run shortens); also returns the scenario, as edited.
    pub fn bundled_sweep(
        &self,
        name: &str,
        edit: impl FnOnce(&mut crate::sweep::SweepFile, &mut Scenario),
    ) -> Result<(crate::sweep::Sweep, Scenario), EvalError> {
        let source = format!("sweeps/{name}.ron");
        let text = crate::sweep::bundled(name).ok_or_else(|| EvalError::Sweep {
            file: source.clone(),
            message: "not bundled with this dsgrid".into(),
        })?;
        let mut file = crate::sweep::SweepFile::parse(text, &source)?;
        let stem = |p: &Path| {
            p.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let mut scenario = self.scenario(&stem(&file.scenario))?;
        let tracker = match &file.tracker {
            Some(p) => self.tracker(&stem(p))?,
            None => crate::drive::tracking::TrackingConfig::default(),
        };
        edit(&mut file, &mut scenario);
        let sweep = crate::sweep::Sweep::on(file, source, &scenario, &self.config, &tracker)?;
        Ok((sweep, scenario))
    }

    /// A bundled scenario by name.
    pub fn scenario(&self, name: &str) -> Result<Scenario, EvalError> {
        match scenarios::bundled(name) {
            Some(s) => {
                let mut s = s?;
                s.seed = s.seed.wrapping_add(self.seed_offset);
                Ok(s)
            }
            None => Err(EvalError::UnknownScenario {
                name: name.to_string(),
                bundled: crate::bundled::names(scenarios::BUNDLED),
            }),
        }
    }

    /// `Some(quick)` frames in a quick run, all otherwise.
    pub fn frames(&self, quick: usize) -> Option<usize> {
        self.quick.then_some(quick)
    }

    /// A bundled tracker config; quick runs track with at most 20,000 particles (2,000 DS-DOGM
    /// births).
    pub fn tracker(&self, name: &str) -> Result<crate::drive::tracking::TrackingConfig, EvalError> {
        let mut tc = crate::drive::tracking::TrackingConfig::bundled(name)?;
        if self.quick {
            tc.hbof.particles = tc.hbof.particles.min(20_000);
            tc.dogm.particles = tc.dogm.particles.min(20_000);
            tc.dogm.newborn_particles = tc.dogm.newborn_particles.min(2_000);
        }
        Ok(tc)
    }
}

/// Runs one experiment by id into `root/<id>`; its report and what it cost.
pub fn run_one(
    id: &str,
    root: &Path,
    opts: &Options,
    progress: Progress<'_>,
) -> Result<(ExperimentReport, Cost), EvalError> {
    let e = find(id).ok_or_else(|| EvalError::UnknownExperiment {
        id: id.to_string(),
        known: ids().join(", "),
    })?;
    let ctx = Context {
        quick: opts.quick,
        config: opts.config,
        seed_offset: opts.seed_offset,
        out: OutDir::new(root, id)?,
        progress,
        meter: Meter::start(),
    };
    let report = (e.run)(&ctx)?;
    Ok((report, ctx.meter.finish(id)))
}

/// Runs the experiments `ids` one after another in report order, each with every worker
/// thread (so that each one's wall and CPU time are its own, [`crate::cost`]); their
/// reports and costs.
pub fn run_all(
    ids: &[&str],
    root: &Path,
    opts: &Options,
    progress: Progress<'_>,
) -> Result<(Vec<ExperimentReport>, Vec<Cost>), EvalError> {
    let order = self::ids();
    let mut ids = ids.to_vec();
    ids.sort_by_key(|id| order.iter().position(|i| i == id).unwrap_or(usize::MAX));
    let mut reports = Vec::new();
    let mut costs = Vec::new();
    for id in ids {
        let (r, c) = run_one(id, root, opts, progress)?;
        reports.push(r);
        costs.push(c);
    }
    Ok((reports, costs))
}
