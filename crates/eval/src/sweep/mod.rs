//! Parameter sweeps: the sweep file, its points, and each item's resolved inputs.
//!
//! **The concept.** A sweep asks how a result changes with a parameter: the map with α_FA,
//! the tracker with N, the estimate with the movers' speed. A sweep file names a base
//! scenario, a base pipeline config and a base tracker config, and its *axes*: each a field
//! path into one of the three ([`dsgrid_io::field_path`]: `sensor_model.alpha_fa`,
//! `hbof.particles`, `movers[0].trajectory.vx.after`, `sensors[0].pitch`) with a list of
//! values or a range. The axes combine as a full grid (every combination) or a zip (the
//! k-th value of every axis together); each *point* runs with `seeds` seeds, and a point
//! with a seed is an *item*. An axis may carry *linked* fields (`with`), set with it value
//! by value: one axis of conditions that are each several fields (a speed, the run's
//! length for it and a grid over its path).
//!
//! A path names its file by its first field (`movers` is the scenario's, `hbof` the
//! tracker config's, `sensor_model` the pipeline config's); a field both configs have
//! (`grid`) must say which, `config.grid.resolution` or `tracker.grid.resolution`, and any
//! path may. Before anything runs, [`Sweep::check`] resolves every point: a wrong path, a
//! value of the wrong type or a value the rules refuse is an error naming the axis and the
//! value, in the words the file's own reader uses.
//!
//! ```ron
//! Sweep(
//!     scenario: "scenarios/moving_box.ron",
//!     tracker: Some("configs/moving_box.ron"),
//!     axes: [
//!         (path: "hbof.particles", values: [10000, 30000, 100000]),
//!         (path: "hbof.accel_std", range: Some((from: 1.0, to: 4.0, steps: 4))),
//!     ],
//!     seeds: 3,
//! )
//! ```

use std::path::{Path, PathBuf};

use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;
use serde::Deserialize;

use crate::drive::tracking::TrackingConfig;
use crate::EvalError;

pub mod folder;
pub mod item;
pub mod run;
pub mod slurm;
pub mod table;

/// A sweep file (module documentation); paths are relative to the file's folder.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Sweep")]
pub struct SweepFile {
    /// The base scenario.
    pub scenario: PathBuf,
    /// The base pipeline config (default: the thesis values).
    #[serde(default)]
    pub config: Option<PathBuf>,
    /// The base tracker config (default: the tracker defaults).
    #[serde(default)]
    pub tracker: Option<PathBuf>,
    /// The axes, at least one.
    pub axes: Vec<Axis>,
    /// How the axes combine (default `Grid`).
    #[serde(default)]
    pub combine: Combine,
    /// Seeds per point (default 1): seed s adds s to the scenario's and the trackers' seeds.
    #[serde(default = "one")]
    pub seeds: usize,
    /// The metrics to collect, by name ([`item::METRICS`]; default: the mapping metrics,
    /// and the tracking metrics when the scenario has movers).
    #[serde(default)]
    pub metrics: Vec<String>,
    /// Run the items one after another, each with every thread (default: as many at once
    /// as there are threads): for sweeps whose timing metrics are the result, so no item's
    /// cycles are timed while another item runs.
    #[serde(default)]
    pub one_at_a_time: bool,
    /// Draw every sensor's mount of each item around the scenario's, uniformly, from the
    /// item's seed (a Monte-Carlo over rigs; default none).
    #[serde(default)]
    pub perturb_mounts: Option<MountSpread>,
    /// Also keep every item's tracker samples, per mover and frame (`series.csv`: the
    /// time series a Monte-Carlo over seeds aggregates, such as the RMS error over runs
    /// against time; default false).
    #[serde(default)]
    pub series: bool,
}

/// How far [`SweepFile::perturb_mounts`] draws each mount from the scenario's: uniform in
/// ±`roll_pitch_deg` (roll and pitch), ±`yaw_deg` and ±`position_m` per axis.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountSpread {
    /// Roll and pitch, degrees (at most 45).
    pub roll_pitch_deg: f32,
    /// Yaw, degrees (at most 180).
    pub yaw_deg: f32,
    /// Position per axis, metres (at most 1).
    pub position_m: f32,
}

/// Stream tag of the drawn mounts.
const STREAM_MOUNTS: u64 = 41;

impl MountSpread {
    /// The first field out of its range, as `(field, expected, found)`.
    fn invalid(&self) -> Option<(&'static str, &'static str, f32)> {
        [
            (
                self.roll_pitch_deg,
                45.0,
                "roll_pitch_deg",
                "an angle in [0, 45]°",
            ),
            (self.yaw_deg, 180.0, "yaw_deg", "an angle in [0, 180]°"),
            (self.position_m, 1.0, "position_m", "an offset in [0, 1] m"),
        ]
        .into_iter()
        .find(|(v, max, _, _)| !(0.0..=*max).contains(v))
        .map(|(v, _, name, expected)| (name, expected, v))
    }

    /// Every sensor of `scenario` moved by a draw from its seed's own stream.
    pub fn apply(&self, scenario: &mut Scenario) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(dsgrid_io::seed::stream(
            scenario.seed,
            &[STREAM_MOUNTS],
        ));
        let (angle, yaw, offset) = (self.roll_pitch_deg, self.yaw_deg, self.position_m);
        for sensor in &mut scenario.sensors {
            sensor.roll += rng.random_range(-angle..=angle);
            sensor.pitch += rng.random_range(-angle..=angle);
            sensor.yaw += rng.random_range(-yaw..=yaw);
            for p in &mut sensor.position {
                *p += rng.random_range(-offset..=offset);
            }
        }
    }
}

fn one() -> usize {
    1
}

impl SweepFile {
    /// Parses a sweep file's text (`source` names it in errors).
    pub fn parse(text: &str, source: &str) -> Result<SweepFile, EvalError> {
        Ok(dsgrid_fusion::rules::parse_ron(text, source)?)
    }
}

/// The text of a sweep bundled under `sweeps/` ([`crate::bundled::SWEEPS`]), by its file
/// stem.
pub fn bundled(name: &str) -> Option<&'static str> {
    crate::bundled::find(crate::bundled::SWEEPS, name)
}

/// Which file an axis's path belongs to (its prefix, or the one file with its first field)
/// and the path within it; `at` names the axis in the error.
fn axis_target(
    fields: &[(Target, Vec<String>); 3],
    a: &Axis,
    at: &str,
) -> Result<(Target, String), String> {
    let first = a.path.split(['.', '[']).next().unwrap_or("");
    let prefixed = fields
        .iter()
        .find(|(t, _)| t.prefix() == first && a.path.len() > first.len())
        .map(|(t, _)| (*t, a.path[first.len() + 1..].to_string()));
    Ok(match prefixed {
        Some(p) => p,
        None => {
            let owners: Vec<Target> = fields
                .iter()
                .filter(|(_, f)| f.iter().any(|n| n == first))
                .map(|(t, _)| *t)
                .collect();
            match owners[..] {
                [t] => (t, a.path.clone()),
                [] => {
                    return Err(format!(
                        "{at}: {first:?} is a field of none of the scenario, the pipeline config and the tracker config (start the path with one of their fields, or with scenario., config. or tracker.)"
                    ))
                }
                _ => {
                    return Err(format!(
                        "{at}: {first:?} is a field of {}: write {}",
                        owners
                            .iter()
                            .map(|t| format!("the {}", t.prefix()))
                            .collect::<Vec<_>>()
                            .join(" and of "),
                        owners
                            .iter()
                            .map(|t| format!("{}.{}", t.prefix(), a.path))
                            .collect::<Vec<_>>()
                            .join(" or ")
                    ))
                }
            }
        }
    })
}

/// An axis's values as RON text: listed, or `steps` evenly spaced over its range.
fn axis_values(a: &Axis, at: &str) -> Result<Vec<String>, String> {
    Ok(match (&a.range, a.values.is_empty()) {
        (Some(_), false) => return Err(format!("{at}: give values or range, not both")),
        (None, true) => return Err(format!("{at}: expected values or a range")),
        (None, false) => a
            .values
            .iter()
            .map(|v| match v {
                ron::Value::String(s) => s.clone(),
                other => ron::to_string(other).expect("a value always serialises"),
            })
            .collect(),
        (Some(r), true) => {
            if !(r.from.is_finite() && r.to.is_finite() && (2..=MAX_ITEMS).contains(&r.steps)) {
                return Err(format!(
                    "{at}.range: expected finite from and to and 2..={MAX_ITEMS} steps"
                ));
            }
            (0..r.steps)
                .map(|i| {
                    let f = i as f64 / (r.steps - 1) as f64;
                    // The span may overflow (±1e308): then weigh the ends instead.
                    let span = r.to - r.from;
                    let v = if span.is_finite() {
                        r.from + span * f
                    } else {
                        r.from * (1.0 - f) + r.to * f
                    };
                    format!("{v:?}")
                })
                .collect()
        }
    })
}

/// One axis: a field path and its values, listed or as a range.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// The field (module documentation).
    pub path: String,
    /// The values: numbers, booleans, or RON text in a string (`"Constant(4.0)"`).
    #[serde(default)]
    pub values: Vec<ron::Value>,
    /// Evenly spaced values `from` … `to` (both included), instead of `values`.
    #[serde(default)]
    pub range: Option<Range>,
    /// Fields that change with this axis: each with as many values, the k-th set with this
    /// axis's k-th (a *linked* axis: one condition is several fields; default none).
    #[serde(default)]
    pub with: Vec<Axis>,
}

/// `steps` evenly spaced values from `from` to `to`, both included.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values, at least 2.
    pub steps: usize,
}

/// How the axes combine into points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Combine {
    /// Every combination of the axes' values (the last axis varies fastest).
    #[default]
    Grid,
    /// The k-th values of all axes together (the axes have equal lengths).
    Zip,
}

/// Which of the three files a path is into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// The scenario.
    Scenario,
    /// The pipeline config.
    Config,
    /// The tracker config.
    Tracker,
}

impl Target {
    /// The word a path may start with to name the file.
    pub fn prefix(self) -> &'static str {
        match self {
            Target::Scenario => "scenario",
            Target::Config => "config",
            Target::Tracker => "tracker",
        }
    }
}

/// Most values an axis may list, and most items a sweep may have.
pub const MAX_ITEMS: usize = 100_000;

/// A loaded sweep: its file, the base files' resolved texts, the axes' values as RON text.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file as read.
    pub file: SweepFile,
    /// Where it was read from (named in errors).
    pub source: String,
    /// Per axis, linked fields included (each after its axis): the file it goes into, its
    /// path within that file, its values (RON text).
    pub axes: Vec<(Target, String, Vec<String>)>,
    /// Per entry of `axes`: its path as the sweep file writes it (its CSV column).
    pub names: Vec<String>,
    /// Per entry of `axes`: where the sweep file has it (`axes[1]`, `axes[1].with[0]`).
    pub places: Vec<String>,
    /// Per entry of `axes`: the sweep file's axis it belongs to (linked fields share it).
    pub dims: Vec<usize>,
    /// The metrics collected, in column order.
    pub metrics: Vec<&'static item::Metric>,
    base: [String; 3],
}

/// The inputs of one item.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The scenario.
    pub scenario: Scenario,
    /// The pipeline config.
    pub config: PipelineConfig,
    /// The tracker config.
    pub tracker: TrackingConfig,
}

fn pretty<T: serde::Serialize>(v: &T) -> String {
    ron::ser::to_string_pretty(v, ron::ser::PrettyConfig::default())
        .expect("a resolved file always serialises")
}

/// The top-level field names of pretty RON `text`.
fn top_fields(text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.len() - l.trim_start().len() == 4)
        .filter_map(|l| l.trim_start().split_once(": ").map(|(n, _)| n.to_string()))
        .collect()
}

/// The metrics `names` asks for (all that apply when empty), checked against the
/// catalogue and the base scenario (`scenario`, pretty RON): tracking metrics need movers.
fn metrics_of(names: &[String], scenario: &str) -> Result<Vec<&'static item::Metric>, String> {
    let movers = !scenario.contains("movers: [],") && scenario.contains("movers: [");
    if names.is_empty() {
        return Ok(item::METRICS
            .iter()
            .filter(|m| m.run == item::Run::Mapping || (movers && m.run == item::Run::Tracking))
            .collect());
    }
    let mut out: Vec<&'static item::Metric> = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let Some(m) = item::find(name) else {
            return Err(format!(
                "metrics[{k}]: no metric {name:?}; expected one of {}",
                item::METRICS
                    .iter()
                    .map(|m| m.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        };
        if m.run == item::Run::Tracking && !movers {
            return Err(format!(
                "metrics[{k}]: {name} measures the tracker, but the scenario has no movers"
            ));
        }
        if out.contains(&m) {
            return Err(format!("metrics[{k}]: {name} is listed twice"));
        }
        out.push(m);
    }
    Ok(out)
}

impl Sweep {
    /// Reads a sweep file and its base files; checks the axes' shape (see
    /// [`Sweep::check`] for their values).
    pub fn load(path: &Path) -> Result<Sweep, EvalError> {
        let source = path.display().to_string();
        let text = dsgrid_io::read::input_text(path).map_err(dsgrid_fusion::FusionError::from)?;
        let file = SweepFile::parse(&text, &source)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let scenario = Scenario::load(&dir.join(&file.scenario))?;
        let config = match &file.config {
            Some(p) => PipelineConfig::load(&dir.join(p))?,
            None => PipelineConfig::default(),
        };
        let tracker = match &file.tracker {
            Some(p) => TrackingConfig::load(&dir.join(p))?,
            None => TrackingConfig::default(),
        };
        Sweep::on(file, source, &scenario, &config, &tracker)
    }

    /// A sweep of `file` (read from `source`) on base files given as values: a bundled
    /// sweep that an experiment runs on its own scenario and configs.
    pub fn on(
        file: SweepFile,
        source: String,
        scenario: &Scenario,
        config: &PipelineConfig,
        tracker: &TrackingConfig,
    ) -> Result<Sweep, EvalError> {
        Sweep::new(
            file,
            source,
            [pretty(scenario), pretty(config), pretty(tracker)],
        )
    }

    /// A sweep of `file` (read from `source`) on the base files' pretty texts (scenario,
    /// pipeline config, tracker config).
    pub fn new(file: SweepFile, source: String, base: [String; 3]) -> Result<Sweep, EvalError> {
        let src = source.clone();
        let bad = |message: String| EvalError::Sweep {
            file: src.clone(),
            message,
        };
        if file.axes.is_empty() && file.seeds < 2 {
            return Err(bad(
                "axes: expected at least one axis (or, for a Monte-Carlo over seeds alone, seeds ≥ 2)".into(),
            ));
        }
        if let Some((field, expected, found)) = file.perturb_mounts.and_then(|m| m.invalid()) {
            return Err(bad(format!(
                "perturb_mounts.{field}: expected {expected}, found {found}"
            )));
        }
        if !(1..=1000).contains(&file.seeds) {
            return Err(bad(format!(
                "seeds: expected 1..=1000 seeds per point, found {}",
                file.seeds
            )));
        }
        let fields = [
            (Target::Scenario, top_fields(&base[0])),
            (Target::Config, top_fields(&base[1])),
            (Target::Tracker, top_fields(&base[2])),
        ];
        let mut axes: Vec<(Target, String, Vec<String>)> = Vec::new();
        let (mut names, mut places, mut dims) = (Vec::new(), Vec::new(), Vec::new());
        let flat = file.axes.iter().enumerate().flat_map(|(k, a)| {
            std::iter::once((k, format!("axes[{k}]"), a)).chain(
                a.with
                    .iter()
                    .enumerate()
                    .map(move |(j, w)| (k, format!("axes[{k}].with[{j}]"), w)),
            )
        });
        for (k, place, a) in flat {
            let at = format!("{place} ({})", a.path);
            if place.contains(".with[") && !a.with.is_empty() {
                return Err(bad(format!(
                    "{at}: a linked field cannot have its own `with` (list every field in the axis's)"
                )));
            }
            let (target, path) = axis_target(&fields, a, &at).map_err(&bad)?;
            // A renamed field of a config is found under its old name too.
            let path = match target {
                Target::Scenario => path,
                Target::Config | Target::Tracker => dsgrid_fusion::rules::current_path(&path),
            };
            let values = axis_values(a, &at).map_err(&bad)?;
            if values.len() > MAX_ITEMS {
                return Err(bad(format!("{at}: at most {MAX_ITEMS} values")));
            }
            if let Some(lead) = dims.iter().position(|&d| d == k) {
                let n = axes[lead].2.len();
                if values.len() != n {
                    return Err(bad(format!(
                        "{at}: a linked field needs as many values as its axis: {} values, axes[{k}] has {n}",
                        values.len()
                    )));
                }
            }
            axes.push((target, path, values));
            names.push(a.path.clone());
            places.push(place);
            dims.push(k);
        }
        let metrics = metrics_of(&file.metrics, &base[0]).map_err(&bad)?;
        let sweep = Sweep {
            file,
            source,
            axes,
            names,
            places,
            dims,
            metrics,
            base,
        };
        if let (Combine::Zip, Some(first)) = (sweep.file.combine, sweep.axes.first()) {
            let n = first.2.len();
            if let Some((k, a)) = sweep.axes.iter().enumerate().find(|(_, a)| a.2.len() != n) {
                return Err(bad(format!(
                    "{} ({}): zipped axes need equal lengths: {} values, axes[0] has {n}",
                    sweep.places[k],
                    sweep.names[k],
                    a.2.len()
                )));
            }
        }
        let items = sweep.points().saturating_mul(sweep.file.seeds);
        if items > MAX_ITEMS {
            return Err(bad(format!(
                "{items} items (points × seeds): at most {MAX_ITEMS}"
            )));
        }
        Ok(sweep)
    }

    /// Number of points.
    pub fn points(&self) -> usize {
        let lengths = self
            .file
            .axes
            .iter()
            .enumerate()
            .map(|(k, _)| self.length_of(k));
        match self.file.combine {
            Combine::Grid => lengths.fold(1usize, |p, n| p.saturating_mul(n)),
            Combine::Zip => self.axes.first().map_or(1, |a| a.2.len()),
        }
    }

    /// The number of values of the sweep file's axis `k` (1 when there is none).
    pub fn length_of(&self, k: usize) -> usize {
        self.dims
            .iter()
            .position(|&d| d == k)
            .map_or(1, |i| self.axes[i].2.len())
    }

    /// Number of items: points × seeds.
    pub fn items(&self) -> usize {
        self.points().saturating_mul(self.file.seeds)
    }

    /// The value index of every entry of `axes` at point `p` (< [`Sweep::points`]): a
    /// linked field's is its axis's.
    pub fn point(&self, p: usize) -> Vec<usize> {
        let per_axis = match self.file.combine {
            Combine::Zip => vec![p; self.file.axes.len()],
            Combine::Grid => {
                let mut rest = p;
                let mut out = vec![0; self.file.axes.len()];
                for k in (0..self.file.axes.len()).rev() {
                    let n = self.length_of(k).max(1);
                    out[k] = rest % n;
                    rest /= n;
                }
                out
            }
        };
        self.dims.iter().map(|&d| per_axis[d]).collect()
    }

    /// The inputs of point `p` with seed `seed`: every axis's value set, the seeds added,
    /// each file read back through its own rules. The error names the axes and the values
    /// ([`Sweep::check`] has already named any single value the rules refuse, so an error
    /// here is of the combination: it names every axis into that file).
    pub fn resolve(&self, p: usize, seed: u64) -> Result<Resolved, EvalError> {
        let mut texts = self.base.clone();
        let values = self.point(p);
        for (k, (t, path, vals)) in self.axes.iter().enumerate() {
            let i = file_index(*t);
            texts[i] = dsgrid_io::field_path::set(&texts[i], path, &vals[values[k]])
                .map_err(|e| self.axis_error(k, values[k], &e.to_string()))?;
        }
        let combination = |i: usize, message: String| {
            let named: Vec<String> = (0..self.axes.len())
                .filter(|&k| file_index(self.axes[k].0) == i)
                .map(|k| self.axis_value(k, values[k]))
                .collect();
            EvalError::Sweep {
                file: self.source.clone(),
                message: format!("{}: {message}", named.join(" with ")),
            }
        };
        let mut scenario = parse_scenario(&texts[0]).map_err(|e| combination(0, e))?;
        let config = parse_config(&texts[1]).map_err(|e| combination(1, e))?;
        let mut tracker = parse_tracker(&texts[2]).map_err(|e| combination(2, e))?;
        scenario.seed = scenario.seed.wrapping_add(seed);
        if let Some(spread) = &self.file.perturb_mounts {
            spread.apply(&mut scenario);
        }
        tracker.hbof.seed = tracker.hbof.seed.wrapping_add(seed);
        tracker.dogm.seed = tracker.dogm.seed.wrapping_add(seed);
        Ok(Resolved {
            scenario,
            config,
            tracker,
        })
    }

    /// `axes[k] (PATH) = VALUE`, the value its `v`-th.
    fn axis_value(&self, k: usize, v: usize) -> String {
        format!(
            "{} ({}) = {}",
            self.places[k], self.names[k], self.axes[k].2[v]
        )
    }

    fn axis_error(&self, k: usize, v: usize, message: &str) -> EvalError {
        EvalError::Sweep {
            file: self.source.clone(),
            message: format!("{}: {message}", self.axis_value(k, v)),
        }
    }

    /// Checks every axis value alone on the base files (an error names that axis and
    /// value), then resolves every point once (seed 0; an error names the combination):
    /// the sweep's inputs are all valid, or the first error — before anything runs.
    pub fn check(&self) -> Result<(), EvalError> {
        for (k, (t, path, vals)) in self.axes.iter().enumerate() {
            let i = file_index(*t);
            for (v, value) in vals.iter().enumerate() {
                let text = dsgrid_io::field_path::set(&self.base[i], path, value)
                    .map_err(|e| self.axis_error(k, v, &e.to_string()))?;
                let read = match t {
                    Target::Scenario => parse_scenario(&text).map(drop),
                    Target::Config => parse_config(&text).map(drop),
                    Target::Tracker => parse_tracker(&text).map(drop),
                };
                read.map_err(|e| self.axis_error(k, v, &e))?;
            }
        }
        for p in 0..self.points() {
            self.resolve(p, 0)?;
        }
        Ok(())
    }
}

/// The index of a target's text in [`Sweep::base`].
fn file_index(t: Target) -> usize {
    match t {
        Target::Scenario => 0,
        Target::Config => 1,
        Target::Tracker => 2,
    }
}

/// A reader's message without the line and column in the resolved text, which the user
/// never sees (`the tracker config:4:19: Expected integer` → `the tracker config: Expected
/// integer`).
fn unplaced(message: String, source: &str) -> String {
    let Some(rest) = message
        .strip_prefix(source)
        .and_then(|r| r.strip_prefix(':'))
    else {
        return message;
    };
    let mut parts = rest.splitn(3, ':');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(l), Some(c), Some(tail))
            if l.parse::<usize>().is_ok() && c.parse::<usize>().is_ok() =>
        {
            format!("{source}:{tail}")
        }
        _ => message,
    }
}

fn parse_scenario(text: &str) -> Result<Scenario, String> {
    const SOURCE: &str = "the scenario";
    Scenario::from_bytes(text.as_bytes(), SOURCE).map_err(|e| unplaced(e.to_string(), SOURCE))
}

fn parse_config(text: &str) -> Result<PipelineConfig, String> {
    const SOURCE: &str = "the pipeline config";
    PipelineConfig::from_str(text, SOURCE).map_err(|e| unplaced(e.to_string(), SOURCE))
}

fn parse_tracker(text: &str) -> Result<TrackingConfig, String> {
    const SOURCE: &str = "the tracker config";
    TrackingConfig::from_str(text, SOURCE).map_err(|e| unplaced(e.to_string(), SOURCE))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(axes: &str, extra: &str) -> Result<Sweep, EvalError> {
        let text = format!("(scenario: \"s.ron\", axes: [{axes}], {extra})");
        let file: SweepFile = dsgrid_fusion::rules::parse_ron(&text, "sweep.ron")?;
        let scenario = crate::scenarios::bundled("moving_box").unwrap().unwrap();
        Sweep::new(
            file,
            "sweep.ron".into(),
            [
                pretty(&scenario),
                pretty(&PipelineConfig::default()),
                pretty(&TrackingConfig::default()),
            ],
        )
    }

    /// A sweep of seeds alone is a Monte-Carlo; `perturb_mounts` draws every item's rig
    /// around the scenario's, within the spread, from the item's seed: the same seed the
    /// same rig, another seed another.
    #[test]
    fn a_monte_carlo_over_rigs_draws_each_items_mounts() {
        assert!(message(sweep("", "seeds: 1")).contains("at least one axis"));
        // Left out, the metrics are the map's and (movers here) the tracker's: never a
        // calibration.
        let s = sweep("", "seeds: 2").unwrap();
        assert!(s.metrics.iter().any(|m| m.run == item::Run::Tracking));
        assert!(s.metrics.iter().all(|m| m.run != item::Run::Calibration));
        let spread = "perturb_mounts: Some((roll_pitch_deg: 5.0, yaw_deg: 20.0, position_m: 0.1))";
        let s = sweep("", &format!("seeds: 3, {spread}")).unwrap();
        assert_eq!((s.points(), s.items()), (1, 3));
        // The options are the sweep's: another one is another manifest.
        let hash = |extra: &str| folder::Manifest::of(&sweep("", extra).unwrap()).hash;
        assert_eq!(
            hash(&format!("seeds: 3, {spread}")),
            folder::Manifest::of(&s).hash
        );
        assert_ne!(hash("seeds: 3"), folder::Manifest::of(&s).hash);
        assert_ne!(hash("seeds: 3"), hash("seeds: 3, one_at_a_time: true"));
        let base = crate::scenarios::bundled("moving_box").unwrap().unwrap();
        let rig = |seed: u64| s.resolve(0, seed).unwrap().scenario.sensors;
        assert_eq!(rig(1), rig(1));
        assert_ne!(rig(1), rig(2));
        for seed in 0..3 {
            for (drawn, was) in rig(seed).iter().zip(&base.sensors) {
                assert!((drawn.roll - was.roll).abs() <= 5.0 && drawn.roll != was.roll);
                assert!((drawn.pitch - was.pitch).abs() <= 5.0);
                assert!((drawn.yaw - was.yaw).abs() <= 20.0);
                for (p, q) in drawn.position.iter().zip(&was.position) {
                    assert!((p - q).abs() <= 0.1 + 1e-6);
                }
            }
        }
        let e = message(sweep(
            "",
            "seeds: 2, perturb_mounts: Some((roll_pitch_deg: 5.0, yaw_deg: 200.0, position_m: 0.1))",
        ));
        assert!(
            e.contains("perturb_mounts.yaw_deg: expected an angle in [0, 180]°, found 200"),
            "{e}"
        );
        let e = message(sweep(
            "",
            "seeds: 2, perturb_mounts: Some((roll_pitch_deg: NaN, yaw_deg: 2.0, position_m: 0.1))",
        ));
        assert!(e.contains("perturb_mounts.roll_pitch_deg"), "{e}");
    }

    /// The sweeps under `sweeps/` read, resolve at every point, and name their metrics.
    #[test]
    fn the_bundled_sweeps_load_and_check() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sweeps");
        let mut names = Vec::new();
        for e in std::fs::read_dir(&dir).unwrap() {
            let path = e.unwrap().path();
            let sweep = Sweep::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            sweep
                .check()
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(!sweep.metrics.is_empty());
            names.push(path.file_name().unwrap().to_string_lossy().into_owned());
        }
        names.sort();
        assert_eq!(
            names,
            [
                "calibration.ron",
                "cross_punishment.ron",
                "cross_punishment_crossing.ron",
                "mapping.ron",
                "particle_sweep.ron",
                "step_response.ron",
                "tracking.ron"
            ]
        );
        assert!(bundled("particle_sweep").is_some());
    }

    fn message(r: Result<Sweep, EvalError>) -> String {
        match r {
            Ok(s) => s
                .check()
                .map(|_| String::new())
                .unwrap_or_else(|e| e.to_string()),
            Err(e) => e.to_string(),
        }
    }

    /// A grid of two axes has every combination, the last axis fastest; a zip pairs them;
    /// each point's files carry its values and the seed.
    #[test]
    fn points_combine_the_axes_and_carry_their_values() {
        let s = sweep(
            "(path: \"hbof.particles\", values: [1000, 2000]), (path: \"sensor_model.alpha_fa\", range: Some((from: 0.1, to: 0.3, steps: 3)))",
            "seeds: 2",
        )
        .unwrap();
        assert_eq!(s.points(), 6);
        assert_eq!(s.point(4), vec![1, 1]);
        s.check().unwrap();
        let r = s.resolve(5, 1).unwrap();
        assert_eq!(r.tracker.hbof.particles, 2000);
        assert!((r.config.sensor_model.alpha_fa - 0.3).abs() < 1e-12);
        let base = crate::scenarios::bundled("moving_box").unwrap().unwrap();
        assert_eq!(r.scenario.seed, base.seed + 1);
        assert_eq!(r.tracker.hbof.seed, TrackingConfig::default().hbof.seed + 1);
        let z = sweep(
            "(path: \"hbof.particles\", values: [1000, 2000]), (path: \"scenario.sensors[0].pitch\", values: [1.0, 2.0])",
            "combine: Zip",
        )
        .unwrap();
        assert_eq!(z.points(), 2);
        let r = z.resolve(1, 0).unwrap();
        assert_eq!(
            (r.tracker.hbof.particles, r.scenario.sensors[0].pitch),
            (2000, 2.0)
        );
        // No axes to zip, two seeds: one point, run twice (was a panic on axes[0]).
        let seeds = sweep("", "combine: Zip, seeds: 2").unwrap();
        assert_eq!((seeds.points(), seeds.file.seeds), (1, 2));
    }

    /// A field renamed with its unit is found by its old name in a sweep's path; the column
    /// keeps the path as written, and a scenario's own `min_range` is not renamed.
    #[test]
    fn renamed_fields_are_swept_by_their_old_names() {
        let s = sweep(
            "(path: \"hbof.accel_std\", values: [3.0]), (path: \"free_space.max_range\", values: [30.0]), (path: \"sensors[0].min_range\", values: [0.5])",
            "",
        )
        .unwrap();
        s.check().unwrap();
        let r = s.resolve(0, 0).unwrap();
        assert_eq!(r.tracker.hbof.accel_std_mps2, 3.0);
        assert_eq!(r.tracker.free_space.max_range_m, 30.0);
        assert_eq!(r.scenario.sensors[0].min_range, 0.5);
        assert_eq!(s.names[0], "hbof.accel_std");
    }

    /// A linked axis sets its fields together: its values count once in the grid, each
    /// field has its own column, and a linked field's error names it.
    #[test]
    fn linked_fields_move_with_their_axis() {
        let s = sweep(
            "(path: \"hbof.particles\", values: [1000, 2000, 3000], with: [(path: \"sensors[0].pitch\", values: [1.0, 2.0, 3.0]), (path: \"sensor_model.alpha_fa\", values: [0.1, 0.2, 0.3])]), (path: \"hbof.cross_punishment\", values: [false, true])",
            "",
        )
        .unwrap();
        assert_eq!(s.points(), 6);
        assert_eq!(s.dims, [0, 0, 0, 1]);
        assert_eq!(
            s.names,
            [
                "hbof.particles",
                "sensors[0].pitch",
                "sensor_model.alpha_fa",
                "hbof.cross_punishment"
            ]
        );
        assert_eq!(s.point(3), vec![1, 1, 1, 1]);
        assert_eq!(s.point(4), vec![2, 2, 2, 0]);
        s.check().unwrap();
        let r = s.resolve(5, 0).unwrap();
        assert_eq!(
            (
                r.tracker.hbof.particles,
                r.scenario.sensors[0].pitch,
                r.tracker.hbof.cross_punishment
            ),
            (3000, 3.0, true)
        );
        assert!((r.config.sensor_model.alpha_fa - 0.3).abs() < 1e-12);
        let header = folder::header(&s);
        assert!(
            header.starts_with("item,point,seed,hbof.particles,sensors[0].pitch,sensor_model.alpha_fa,hbof.cross_punishment,"),
            "{header}"
        );
        let e = message(sweep(
            "(path: \"hbof.particles\", values: [1000, 2000], with: [(path: \"sensors[0].pitch\", values: [1.0])])",
            "",
        ));
        assert!(
            e.contains("axes[0].with[0] (sensors[0].pitch): a linked field needs as many values as its axis: 1 values, axes[0] has 2"),
            "{e}"
        );
        let e = message(sweep(
            "(path: \"hbof.particles\", values: [1000, 2000], with: [(path: \"decay.beta\", values: [0.5, 1.5])])",
            "",
        ));
        assert!(
            e.contains("axes[0].with[0] (decay.beta) = 1.5: the pipeline config"),
            "{e}"
        );
        let e = message(sweep(
            "(path: \"hbof.particles\", values: [1], with: [(path: \"decay.beta\", values: [0.5], with: [(path: \"decay.beta\", values: [0.5])])])",
            "",
        ));
        assert!(e.contains("cannot have its own `with`"), "{e}");
    }

    /// A wrong path, an ambiguous one, a value of the wrong type and one the rules refuse
    /// are errors that name the axis (and the value), before anything runs.
    #[test]
    fn bad_axes_are_named_before_anything_runs() {
        let e = message(sweep("(path: \"hbof.particlez\", values: [1])", ""));
        assert!(
            e.contains("axes[0] (hbof.particlez) = 1") && e.contains("no field \"particlez\""),
            "{e}"
        );
        let e = message(sweep("(path: \"grid.resolution\", values: [0.2])", ""));
        assert!(
            e.contains("config.grid.resolution or tracker.grid.resolution"),
            "{e}"
        );
        let e = message(sweep("(path: \"colour\", values: [1])", ""));
        assert!(e.contains("\"colour\" is a field of none"), "{e}");
        // A value refused alone names its own axis, whatever the axes before it; values
        // fine alone but refused together name every axis into that file; a type error
        // gives no line and column of the resolved text the user never sees.
        let e = message(sweep(
            "(path: \"sensor_model.alpha_fa\", values: [0.1]), (path: \"decay.beta\", values: [1.5])",
            "",
        ));
        assert!(
            e.starts_with(
                "sweep.ron: axes[1] (decay.beta) = 1.5: the pipeline config: decay.beta:"
            ),
            "{e}"
        );
        let e = message(sweep(
            "(path: \"ground.band.ground_max\", values: [1.5]), (path: \"ground.band.obstacle_max\", values: [1.0])",
            "",
        ));
        assert!(
            e.contains("axes[0] (ground.band.ground_max) = 1.5 with axes[1] (ground.band.obstacle_max) = 1.0: the pipeline config: ground.band.obstacle_max"),
            "{e}"
        );
        let e = message(sweep("(path: \"hbof.particles\", values: [\"x\"])", ""));
        assert!(e.contains("= x: the tracker config: "), "{e}");
        assert!(
            !e.split("config:")
                .skip(1)
                .any(|t| t.starts_with(|c: char| c.is_ascii_digit())),
            "{e}"
        );
        let e = message(sweep("(path: \"hbof.particles\", values: [1.5])", ""));
        assert!(
            e.contains("axes[0] (hbof.particles) = 1.5") && e.contains("whole number"),
            "{e}"
        );
        let e = message(sweep(
            "(path: \"sensor_model.alpha_fa\", values: [0.2, 1.5])",
            "",
        ));
        assert!(
            e.contains("axes[0] (sensor_model.alpha_fa) = 1.5") && e.contains("alpha_fa"),
            "{e}"
        );
        let e = message(sweep(
            "(path: \"movers[0].trajectory.vx\", values: [\"Constant(500.0)\"])",
            "",
        ));
        assert!(
            e.contains("axes[0] (movers[0].trajectory.vx) = Constant(500.0)"),
            "{e}"
        );
        let e = message(sweep(
            "(path: \"hbof.particles\", values: [1, 2]), (path: \"hbof.epsilon\", values: [0.1])",
            "combine: Zip",
        ));
        assert!(e.contains("zipped axes need equal lengths"), "{e}");
        // A range whose span overflows: its values are the numbers written, not NaN.
        let e = message(sweep(
            "(path: \"sensor_model.alpha_fa\", range: Some((from: -1e308, to: 1e308, steps: 3)))",
            "",
        ));
        assert!(
            e.contains("axes[0] (sensor_model.alpha_fa) = -1e308") && !e.contains("NaN"),
            "{e}"
        );
        assert!(message(sweep("", "")).contains("at least one axis"));
        let e = message(sweep("(path: \"hbof.particles\")", ""));
        assert!(e.contains("expected values or a range"), "{e}");
        let e = message(sweep("(path: \"hbof.particles\", values: [1])", "seeds: 0"));
        assert!(e.contains("seeds"), "{e}");
    }
}
