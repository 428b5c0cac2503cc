//! `sim_to_real` — do simulated scans have a real VLP-16's errors? The statistics of
//! [`crate::sensor_stats`] on the real VLP-16 captures of `../shared/real` (or the folder
//! `DSGRID_REAL_DATA` names; skipped with a notice where absent) against the same statistics
//! of the bundled room `sim_to_real` simulated at each capture's rotation rate, with the
//! sensor's error model on (the defaults, three seeds) and as dsgrid simulated it before the
//! model (white noise of 15 mm, 0.4 m minimum range, no error model; the same seeds). Both go the
//! same way: packets in a pcap, read back by dsgrid's reader.
//!
//! Each statistic has a *tolerance*, a factor k: the simulated value agrees when it lies in
//! the real captures' range [lo, hi] widened to [lo / k, k · hi]. The effect is
//! ln k − d, d the log-distance outside the range (0 inside), over the seeds against a
//! margin of ln 1.1 (10 %); a value of zero where the real one is not is infinitely far. A
//! correlation has an absolute tolerance t instead ([lo − t, hi + t], margin t / 4).
//!
//! The fit: for the parameters that scale a statistic, the default times the real median
//! over the simulated mean (`fit.csv`, and the `errors:` block in `fitted_errors.ron`) — the
//! defaults of [`dsgrid_sim::sensor_errors::SensorErrors`] are a fixed point of it, up to
//! the rounding of a default. `dsgrid fit-errors` prints the same fit.

use std::path::Path;

use dsgrid_formats::bag::{read_sensor_topic, SensorTopic};
use dsgrid_formats::recording::{read_capture, read_packets, Capture, ReadOptions};
use dsgrid_sim::pcap_export::PcapStream;
use dsgrid_sim::scenario::Vlp16;
use dsgrid_sim::sensor_errors::SensorErrors;
use dsgrid_sim::{Scenario, Simulator};
use rayon::prelude::*;

use super::{Context, Experiment};
use crate::output::{f, Claim, ExperimentReport};
use crate::sensor_stats::{measure, SensorStats};
use crate::verdict::{Effect, Verdict};
use crate::EvalError;

/// The real VLP-16 captures with several revolutions: file and, for a bag, its topic.
pub const CAPTURES: [(&str, Option<&str>); 3] = [
    ("veloview_vlp16_test_90deg_50frames.pcap", None),
    ("mrpt_sample_velodyne_vlp16_gps.pcap", None),
    ("nebula_vlp16_dual.mcap", Some("/velodyne_packets")),
];

/// Seeds of the simulated runs, with the error model and as before.
const SEEDS: [u64; 3] = [26, 27, 28];
/// Margin of every verdict: 10 % in log terms.
const MARGIN: f64 = 0.095_310_179_804_324_86; // ln 1.1

/// One statistic: its name in the tables, unit, how it is read and scaled for display, the
/// tolerance.
pub struct Statistic {
    /// Column name (with its unit).
    pub name: &'static str,
    /// Reads it from the statistics (display units).
    pub get: fn(&SensorStats) -> Option<f64>,
    /// Tolerance: a factor k (the range widened to [lo / k, k · hi]) or, for a correlation
    /// (which may be negative), an absolute width t ([lo − t, hi + t]).
    pub tolerance: f64,
    /// Whether `tolerance` is absolute.
    pub absolute: bool,
}

/// The statistics compared, display units in their names.
pub const STATISTICS: [Statistic; 18] = [
    within(
        "range_spread_under_4m_mm",
        |s| s.range_spread_m[0].map(|v| 1e3 * v),
        1.5,
    ),
    within(
        "range_spread_4_25m_mm",
        |s| s.range_spread_m[1].map(|v| 1e3 * v),
        1.5,
    ),
    within(
        "residual_p95_mm",
        |s| (s.surface_cells > 0).then_some(1e3 * s.residual_p95_m),
        1.5,
    ),
    within(
        "residual_repeating_share",
        |s| (s.surface_cells > 0).then_some(s.residual_repeating),
        1.3,
    ),
    plus_minus(
        "residual_neighbour_correlation",
        |s| (s.surface_cells > 0).then_some(s.residual_neighbours),
        0.15,
    ),
    within("laser_bias_mm", |s| s.laser_bias_m.map(|v| 1e3 * v), 2.0),
    within(
        "vertical_residual_mm",
        |s| s.vertical_residual_m.map(|v| 1e3 * v),
        1.5,
    ),
    within("missing_pct", |s| Some(100.0 * s.missing_share), 2.0),
    within("missing_in_runs_share", |s| Some(s.missing_in_runs), 1.5),
    within(
        "missing_repeating_share",
        |s| Some(s.missing_repeating),
        1.5,
    ),
    within(
        "isolated_misses_at_edges_share",
        |s| Some(s.misses_at_edges),
        1.5,
    ),
    within(
        "isolated_misses_by_dark_share",
        |s| Some(s.misses_by_dark),
        1.5,
    ),
    within(
        "edges_with_mixed_point_share",
        |s| (s.edges > 0).then_some(s.edges_mixed),
        1.5,
    ),
    within(
        "intensity_laser_spread",
        |s| Some(s.intensity_laser_spread),
        1.5,
    ),
    within(
        "intensity_ring_noise",
        |s| Some(s.intensity_ring_noise),
        1.5,
    ),
    within(
        "azimuth_residual_deg",
        |s| Some(s.azimuth_residual_deg),
        1.5,
    ),
    within("azimuth_jitter_deg", |s| Some(s.azimuth_jitter_deg), 1.5),
    within("min_range_m", |s| Some(s.min_range_m), 1.1),
];

/// A statistic with a tolerance factor.
const fn within(name: &'static str, get: fn(&SensorStats) -> Option<f64>, k: f64) -> Statistic {
    Statistic {
        name,
        get,
        tolerance: k,
        absolute: false,
    }
}

/// A statistic with an absolute tolerance.
const fn plus_minus(name: &'static str, get: fn(&SensorStats) -> Option<f64>, t: f64) -> Statistic {
    Statistic {
        name,
        get,
        tolerance: t,
        absolute: true,
    }
}

/// A parameter of the sensor fitted by scaling: its name, the statistic it scales (by its
/// name in [`STATISTICS`]), and how it is read from the sensor. The others are not fitted:
/// the range noise's growth with range (the only far band is one capture's, and its 31 mm
/// would need 3 mm/m — 7 cm at 20 m, beyond the datasheet's ±3 cm; the default 1.25 mm/m
/// gives the ±3 cm at 20 m), the detection, footprint and mixing (chosen by the statistics
/// of misses and mixed points with `dsgrid fit-errors --set`, not scaled), the pattern's
/// and the encoder error's correlation lengths and the jitter.
struct Fitted {
    name: &'static str,
    statistic: &'static str,
    get: fn(&Vlp16) -> f64,
}

fn errors_of(s: &Vlp16) -> SensorErrors {
    s.errors.clone().unwrap_or_default()
}

const FITTED: [Fitted; 6] = [
    Fitted {
        name: "range_noise_std",
        statistic: "range_spread_under_4m_mm",
        get: |s| f64::from(s.range_noise_std),
    },
    Fitted {
        name: "pattern_m",
        statistic: "vertical_residual_mm",
        get: |s| f64::from(errors_of(s).pattern_m),
    },
    Fitted {
        name: "laser_bias_m",
        statistic: "laser_bias_mm",
        get: |s| f64::from(errors_of(s).laser_bias_m),
    },
    Fitted {
        name: "laser_gain",
        statistic: "intensity_laser_spread",
        get: |s| f64::from(errors_of(s).laser_gain),
    },
    Fitted {
        name: "intensity_noise",
        statistic: "intensity_ring_noise",
        get: |s| f64::from(errors_of(s).intensity_noise),
    },
    Fitted {
        name: "azimuth_error_deg",
        statistic: "azimuth_residual_deg",
        get: |s| f64::from(errors_of(s).azimuth_error_deg),
    },
];

/// A real capture's statistics and rotation rate.
pub struct Real {
    /// Its file name.
    pub name: String,
    /// Rotation rate, Hz.
    pub hz: f64,
    /// Its statistics (`None` with fewer than three whole revolutions).
    pub stats: Option<SensorStats>,
}

impl Real {
    /// Whole revolutions to simulate for it: as many as it has, 8 to 50.
    pub fn revolutions(&self) -> usize {
        self.stats
            .as_ref()
            .map_or(8, |s| s.revolutions.clamp(8, 50))
    }
}

fn recording_error(file: &Path, message: String) -> EvalError {
    EvalError::Recording {
        file: file.display().to_string(),
        message,
    }
}

/// Rotation rate from the scans' start times (the median period), Hz.
fn rotation_hz(capture: &Capture) -> f64 {
    let mut periods: Vec<f64> = capture
        .scan_start_us
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|&p| p > 0.0)
        .collect();
    periods.sort_by(f64::total_cmp);
    periods
        .get(periods.len() / 2)
        .map_or(10.0, |p| (1e6 / p * 2.0).round() / 2.0)
}

/// Reads one real capture with dsgrid's reader and measures it.
pub fn read_real(dir: &Path, file: &str, topic: Option<&str>) -> Result<Real, EvalError> {
    let path = dir.join(file);
    let bytes = dsgrid_io::read::input_bytes(&path)
        .map_err(|e| EvalError::from(dsgrid_fusion::FusionError::Read(e)))?;
    let options = ReadOptions::default();
    let capture = match topic {
        None => {
            read_capture(&bytes, &options).map_err(|e| recording_error(&path, e.to_string()))?
        }
        Some(topic) => match read_sensor_topic(&bytes, topic) {
            Ok(SensorTopic::Packets(p)) => {
                read_packets(&p, &options).map_err(|e| recording_error(&path, e.to_string()))?
            }
            Ok(SensorTopic::Clouds(_)) => {
                return Err(recording_error(
                    &path,
                    format!("{topic} carries clouds, not packets"),
                ))
            }
            Err(e) => return Err(recording_error(&path, e.to_string())),
        },
    };
    Ok(Real {
        name: file.to_string(),
        hz: rotation_hz(&capture),
        stats: measure(&capture.scans, capture.model.lasers().len()),
    })
}

/// The two simulated sensors compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The defaults: the error model on.
    Errors,
    /// As dsgrid simulated before the error model: 15 mm white noise, 0.4 m minimum range.
    Before,
}

/// The room at `hz` for `revolutions` whole revolutions, seed `seed`, as `variant` simulates
/// it, written as pcap, read back and measured.
pub fn simulated(
    room: &Scenario,
    (hz, revolutions): (f64, usize),
    seed: u64,
    variant: Variant,
) -> Result<Option<SensorStats>, EvalError> {
    let mut s = room.clone();
    s.seed = seed;
    // Two more revolutions than measured: the first and last are cut.
    s.duration = (revolutions + 2) as f64 / hz;
    for sensor in &mut s.sensors {
        sensor.rotation_hz = hz as f32;
        // With the error model: the room's sensor as it stands.
        if variant == Variant::Before {
            sensor.range_noise_std = 0.015;
            sensor.min_range = 0.4;
            sensor.errors = None;
        }
    }
    let sim = Simulator::new(&s);
    let firing = sim.firing_of(0);
    let write = || -> std::io::Result<Vec<u8>> {
        let mut stream = PcapStream::new(Vec::new(), 0, firing, 0.0)?;
        for k in 0..sim.frame_count() {
            let frame = sim.frame(k);
            stream.add_scan(&frame.scans[0], sim.columns_of(0, k))?;
        }
        stream.finish()
    };
    let bytes =
        write().map_err(|e| recording_error(Path::new("sim_to_real.pcap"), e.to_string()))?;
    let capture = read_capture(&bytes, &ReadOptions::default())
        .map_err(|e| recording_error(Path::new("sim_to_real.pcap"), e.to_string()))?;
    Ok(measure(&capture.scans, firing.lasers()))
}

/// Log-distance of `x` outside [lo, hi] (0 inside; infinite for a non-positive value where
/// the range is positive).
fn outside(x: f64, lo: f64, hi: f64) -> f64 {
    if x >= lo && x <= hi {
        0.0
    } else if x <= 0.0 {
        f64::INFINITY
    } else if x < lo {
        (lo / x).ln()
    } else {
        (x / hi).ln()
    }
}

/// The verdict effect of simulated `values` against the real range [lo, hi] with the
/// tolerance of `st`: per value the tolerance less its distance outside the range — in log
/// terms for a factor (margin ln 1.1), plainly for an absolute tolerance (margin a quarter
/// of it) — over the values.
pub fn agreement(values: &[f64], lo: f64, hi: f64, st: &Statistic) -> Effect {
    let k = st.tolerance;
    if st.absolute {
        let e: Vec<f64> = values
            .iter()
            .map(|&x| k - (lo - x).max(x - hi).max(0.0))
            .collect();
        return Effect::over_seeds(&e, k / 4.0);
    }
    let e: Vec<f64> = values
        .iter()
        .map(|&x| (k.ln() - outside(x, lo, hi)).max(-10.0))
        .collect();
    Effect::over_seeds(&e, MARGIN)
}

/// Everything measured: the real captures, and per capture the simulated runs.
pub struct Measured {
    /// The real captures.
    pub real: Vec<Real>,
    /// Per real capture with statistics, its runs with the error model (one per seed).
    pub errors: Vec<Vec<SensorStats>>,
    /// Per real capture with statistics, the runs as before (one per seed).
    pub before: Vec<SensorStats>,
    /// Every simulated run: (capture index among those with statistics, rate Hz, seed,
    /// variant, its statistics).
    pub runs: Vec<(usize, f64, u64, Variant, SensorStats)>,
}

/// Measures the real captures in `dir` and `room` at their rates (its sensor's errors as
/// the room gives them, and as before).
pub fn run(room: &Scenario, dir: &Path) -> Result<Measured, EvalError> {
    let real: Vec<Real> = CAPTURES
        .iter()
        .map(|(file, topic)| read_real(dir, file, *topic))
        .collect::<Result<_, _>>()?;
    let rates: Vec<(f64, usize)> = real
        .iter()
        .filter(|r| r.stats.is_some())
        .map(|r| (r.hz, r.revolutions()))
        .collect();
    let runs: Vec<(usize, u64, Variant)> = rates
        .iter()
        .enumerate()
        .flat_map(|(c, _)| {
            SEEDS
                .iter()
                .map(move |&s| (c, s, Variant::Errors))
                .chain(SEEDS.iter().map(move |&s| (c, s, Variant::Before)))
        })
        .collect();
    let stats: Vec<Option<SensorStats>> = runs
        .par_iter()
        .map(|&(c, seed, variant)| simulated(room, rates[c], seed, variant))
        .collect::<Result<_, _>>()?;
    let mut with_errors = vec![Vec::new(); rates.len()];
    let mut before = Vec::new();
    let mut all = Vec::new();
    for (&(c, seed, variant), s) in runs.iter().zip(stats) {
        let s = s.ok_or_else(|| {
            recording_error(
                Path::new("sim_to_real.pcap"),
                "fewer than three whole revolutions".into(),
            )
        })?;
        match variant {
            Variant::Errors => with_errors[c].push(s.clone()),
            Variant::Before => before.push(s.clone()),
        }
        all.push((c, rates[c].0, seed, variant, s));
    }
    Ok(Measured {
        real,
        errors: with_errors,
        before,
        runs: all,
    })
}

/// Per statistic: the real range, the simulated values with errors and before.
pub struct Row {
    /// The statistic.
    pub statistic: &'static Statistic,
    /// Real (lo, hi, √(lo · hi)) over the captures, `None` where no capture has it.
    pub real: Option<(f64, f64, f64)>,
    /// Simulated with the error model, every capture's rate and seed.
    pub errors: Vec<f64>,
    /// Simulated as before, every capture's rate and seed.
    pub before: Vec<f64>,
}

/// The comparison table.
pub fn rows(m: &Measured) -> Vec<Row> {
    STATISTICS
        .iter()
        .map(|st| {
            let mut real: Vec<f64> = m
                .real
                .iter()
                .filter_map(|r| r.stats.as_ref().and_then(st.get))
                .collect();
            real.sort_by(f64::total_cmp);
            Row {
                statistic: st,
                // The fit's target: the range's geometric middle.
                real: (!real.is_empty()).then(|| {
                    let (lo, hi) = (real[0], real[real.len() - 1]);
                    (lo, hi, (lo * hi).sqrt())
                }),
                errors: m.errors.iter().flatten().filter_map(st.get).collect(),
                before: m.before.iter().filter_map(st.get).collect(),
            }
        })
        .collect()
}

/// The verdicts of one row: (with errors, before).
pub fn verdicts(row: &Row) -> Option<(Effect, Effect)> {
    let (lo, hi, _) = row.real?;
    Some((
        agreement(&row.errors, lo, hi, row.statistic),
        agreement(&row.before, lo, hi, row.statistic),
    ))
}

/// The fit: per fitted parameter, (name, value simulated, fitted value) with `sensor` the
/// sensor simulated.
pub fn fit(table: &[Row], sensor: &Vlp16) -> Vec<(&'static str, f64, f64)> {
    FITTED
        .iter()
        .filter_map(|p| {
            let row = table.iter().find(|r| r.statistic.name == p.statistic)?;
            let (_, _, real) = row.real?;
            let sim = row.errors.iter().sum::<f64>() / row.errors.len().max(1) as f64;
            let d = (p.get)(sensor);
            (sim > 0.0).then(|| (p.name, d, d * real / sim))
        })
        .collect()
}

/// The fit as a sensor's fields in a scenario file: `range_noise_std` and its `errors:`
/// entry (the fitted fields; the others keep their defaults).
pub fn fit_ron(fit: &[(&str, f64, f64)]) -> String {
    let value = |(name, _, v): &(&str, f64, f64)| format!("{name}: {}", f(*v, 5));
    let base: Vec<String> = fit
        .iter()
        .filter(|p| p.0 == "range_noise_std")
        .map(value)
        .collect();
    let fields: Vec<String> = fit
        .iter()
        .filter(|p| p.0 != "range_noise_std")
        .map(value)
        .collect();
    format!(
        "{}, errors: Some(({}))\n",
        base.join(", "),
        fields.join(", ")
    )
}

/// `dsgrid fit-errors`: the comparison and the fit as text — a table of every statistic
/// (real range, simulated mean over the seeds, verdict) and the fitted fields.
pub fn fit_report(room: &Scenario, dir: &Path) -> Result<String, EvalError> {
    let m = run(room, dir)?;
    let table = rows(&m);
    let mut text = String::new();
    for r in &m.real {
        text.push_str(&format!(
            "# {}: {} Hz, {}\n",
            r.name,
            r.hz,
            r.stats
                .as_ref()
                .map_or("too few revolutions".to_string(), |s| format!(
                    "{} whole revolutions",
                    s.revolutions
                ))
        ));
    }
    text.push_str(&format!(
        "{:34} {:>11} {:>11} {:>11}  verdict\n",
        "statistic", "real_lo", "real_hi", "simulated"
    ));
    for row in &table {
        let mean = row.errors.iter().sum::<f64>() / row.errors.len().max(1) as f64;
        let (lo, hi) = row.real.map_or((f64::NAN, f64::NAN), |r| (r.0, r.1));
        let verdict = verdicts(row).map_or("—", |v| v.0.verdict().as_str());
        text.push_str(&format!(
            "{:34} {lo:>11.5} {hi:>11.5} {mean:>11.5}  {verdict}\n",
            row.statistic.name
        ));
    }
    let fitted = fit(&table, &room.sensors[0]);
    for (n, d, v) in &fitted {
        text.push_str(&format!(
            "# fit {n}: {} -> {} (x{})\n",
            f(*d, 5),
            f(*v, 5),
            f(v / d, 3)
        ));
    }
    text.push_str(&fit_ron(&fitted));
    Ok(text)
}

fn sim_to_real_experiment(ctx: &Context<'_>) -> Result<ExperimentReport, EvalError> {
    let out = &ctx.out;
    let mut report = ExperimentReport {
        id: out.id.clone(),
        title: "Simulated errors against real VLP-16 captures".into(),
        ..ExperimentReport::default()
    };
    let Some(dir) = crate::drive::recording::shared_captures() else {
        report.notes.push(
            "The folder of real captures (../shared/real, or DSGRID_REAL_DATA) is absent: \
             nothing compared."
                .into(),
        );
        report.headline.push(("captures".into(), "absent".into()));
        return Ok(report);
    };
    (ctx.progress)("sim_to_real", 0, 1);
    let room = ctx.scenario("sim_to_real")?;
    let m = run(&room, &dir)?;
    let table = rows(&m);
    let fitted = fit(&table, &room.sensors[0]);
    write_tables(out, &m, &table, &fitted)?;
    let (mut after_ok, mut before_ok, mut decided) = (Vec::new(), Vec::new(), Vec::new());
    let (mut after_parts, mut before_parts) = (Vec::new(), Vec::new());
    let mut differs = Vec::new();
    for row in &table {
        if let Some((a, b)) = verdicts(row) {
            decided.push(row.statistic.name);
            after_parts.push(a.verdict());
            before_parts.push(b.verdict());
            if a.verdict() == Verdict::Holds {
                after_ok.push(row.statistic.name);
            } else {
                differs.push(describe(row, &a));
            }
            if b.verdict() == Verdict::Holds {
                before_ok.push(row.statistic.name);
            }
        }
    }
    report.headline = vec![
        (
            "real captures measured".into(),
            m.real
                .iter()
                .map(|r| {
                    format!(
                        "{} ({} Hz{})",
                        r.name,
                        r.hz,
                        if r.stats.is_some() {
                            ""
                        } else {
                            ", too few revolutions"
                        }
                    )
                })
                .collect::<Vec<_>>()
                .join(", "),
        ),
        (
            "statistics within tolerance: error model / before".into(),
            format!(
                "{} / {} of {}",
                after_ok.len(),
                before_ok.len(),
                decided.len()
            ),
        ),
        (
            "the fit against the defaults (largest departure)".into(),
            fitted
                .iter()
                .max_by(|a, b| (a.2 / a.1 - 1.0).abs().total_cmp(&(b.2 / b.1 - 1.0).abs()))
                .map_or("—".into(), |(n, d, v)| {
                    format!(
                        "{n}: {} fitted, {} default (×{})",
                        f(*v, 5),
                        f(*d, 5),
                        f(v / d, 3)
                    )
                }),
        ),
    ];
    report.claims.push(Claim {
        claim: "With the error model on (the defaults), every statistic of a simulated scan falls within the real VLP-16 captures' range widened by its tolerance".into(),
        figure: "—".into(),
        measured: format!(
            "{} of {} within over {} seeds; still different: {}",
            after_ok.len(),
            decided.len(),
            SEEDS.len(),
            if differs.is_empty() { "none".into() } else { differs.join("; ") }
        ),
        verdict: Verdict::all(&after_parts),
    });
    report.claims.push(Claim {
        claim: "Without it (white noise of 15 mm, as before), every statistic falls within the real range".into(),
        figure: "—".into(),
        measured: format!("{} of {} within: {}", before_ok.len(), decided.len(), before_ok.join(", ")),
        verdict: Verdict::all(&before_parts),
    });
    report.notes.push(
        "Each capture compared with the room `sim_to_real` simulated at its rotation rate for as many whole revolutions (8 to 50), read back from pcap by dsgrid's reader; tolerances and values in sim_to_real.csv, the fit in fit.csv and fitted_errors.ron."
            .into(),
    );
    report.notes.push(
        "Not compared: the floor's residual at grazing incidence and the intensity's correlation with cos θ (both need the scene's normals, which a real capture does not carry)."
            .into(),
    );
    Ok(report)
}

/// "name 1.23 vs real 2.00–3.00 (effect …)".
fn describe(row: &Row, e: &Effect) -> String {
    let (lo, hi, _) = row.real.expect("decided");
    let mean = row.errors.iter().sum::<f64>() / row.errors.len().max(1) as f64;
    format!(
        "{} {} vs real {}–{} ({}{} tolerance; {})",
        row.statistic.name,
        f(mean, 4),
        f(lo, 4),
        f(hi, 4),
        if row.statistic.absolute { "±" } else { "×" },
        row.statistic.tolerance,
        e.describe("", 3)
    )
}

fn write_tables(
    out: &crate::output::OutDir,
    m: &Measured,
    table: &[Row],
    fitted: &[(&str, f64, f64)],
) -> Result<(), EvalError> {
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| f(v, 5));
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let mut rows = Vec::new();
    for row in table {
        let mut r = vec![
            row.statistic.name.to_string(),
            f(row.statistic.tolerance, 2),
            row.statistic.absolute.to_string(),
        ];
        for real in &m.real {
            r.push(opt(real.stats.as_ref().and_then(row.statistic.get)));
        }
        r.push(opt(row.real.map(|x| x.0)));
        r.push(opt(row.real.map(|x| x.1)));
        r.push(opt(mean(&row.errors)));
        r.push(opt(row.errors.iter().copied().reduce(f64::min)));
        r.push(opt(row.errors.iter().copied().reduce(f64::max)));
        r.push(opt(mean(&row.before)));
        match verdicts(row) {
            Some((a, b)) => {
                r.push(a.verdict().as_str().into());
                r.push(b.verdict().as_str().into());
            }
            None => r.extend([String::new(), String::new()]),
        }
        rows.push(r);
    }
    let mut header = vec![
        "statistic".to_string(),
        "tolerance".to_string(),
        "tolerance_absolute".to_string(),
    ];
    header.extend(m.real.iter().map(|r| format!("real_{}", r.name)));
    header.extend(
        [
            "real_lo",
            "real_hi",
            "sim_errors_mean",
            "sim_errors_min",
            "sim_errors_max",
            "sim_before",
            "verdict_errors",
            "verdict_before",
        ]
        .map(String::from),
    );
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    out.csv("sim_to_real.csv", &header, &rows)?;
    let run_rows: Vec<Vec<String>> = m
        .runs
        .iter()
        .map(|(c, hz, seed, variant, st)| {
            let mut r = vec![
                c.to_string(),
                f(*hz, 1),
                seed.to_string(),
                match variant {
                    Variant::Errors => "errors",
                    Variant::Before => "before",
                }
                .to_string(),
            ];
            r.extend(STATISTICS.iter().map(|x| opt((x.get)(st))));
            r
        })
        .collect();
    let mut run_header = vec!["capture", "rotation_hz", "seed", "variant"];
    run_header.extend(STATISTICS.iter().map(|x| x.name));
    out.csv("runs.csv", &run_header, &run_rows)?;
    let fit_rows: Vec<Vec<String>> = fitted
        .iter()
        .map(|(n, d, v)| vec![n.to_string(), f(*d, 6), f(*v, 6), f(v / d, 3)])
        .collect();
    out.csv(
        "fit.csv",
        &["parameter", "default", "fitted", "fitted_over_default"],
        &fit_rows,
    )?;
    out.write("fitted_errors.ron", &fit_ron(fitted))
}

inventory::submit! {
    Experiment {
        id: "sim_to_real",
        title: "Simulated errors against real VLP-16 captures",
        thesis: "—",
        runs: "the room sim_to_real at each real capture's rate, with and without the error model, against the captures' statistics",
        order: 66,
        run: sim_to_real_experiment,
    }
}
