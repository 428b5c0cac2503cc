//! What is compared: the real captures, the simulated variants of each, the statistics of
//! both and whether they agree.

use std::path::Path;

use dsgrid_formats::bag::{read_sensor_topic, SensorTopic};
use dsgrid_formats::recording::{read_capture, read_packets, Capture, ReadOptions};
use dsgrid_sim::pcap_export::PcapStream;
use dsgrid_sim::scenario::Vlp16;
use dsgrid_sim::sensor_errors::SensorErrors;
use dsgrid_sim::{Scenario, Simulator};
use rayon::prelude::*;

use crate::sensor_stats::{measure, SensorStats};
use crate::verdict::Effect;
use crate::EvalError;

/// The real VLP-16 captures with several revolutions: file and, for a bag, its topic.
pub const CAPTURES: [(&str, Option<&str>); 3] = [
    ("veloview_vlp16_test_90deg_50frames.pcap", None),
    ("mrpt_sample_velodyne_vlp16_gps.pcap", None),
    ("nebula_vlp16_dual.mcap", Some("/velodyne_packets")),
];

/// Seeds of the simulated runs, with the error model and as before.
pub(super) const SEEDS: [u64; 3] = [26, 27, 28];
/// Margin of every verdict: 10 % in log terms.
pub(super) const MARGIN: f64 = 0.095_310_179_804_324_86; // ln 1.1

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
pub(super) const fn within(
    name: &'static str,
    get: fn(&SensorStats) -> Option<f64>,
    k: f64,
) -> Statistic {
    Statistic {
        name,
        get,
        tolerance: k,
        absolute: false,
    }
}

/// A statistic with an absolute tolerance.
pub(super) const fn plus_minus(
    name: &'static str,
    get: fn(&SensorStats) -> Option<f64>,
    t: f64,
) -> Statistic {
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
pub(super) struct Fitted {
    pub(super) name: &'static str,
    pub(super) statistic: &'static str,
    pub(super) get: fn(&Vlp16) -> f64,
}

pub(super) fn errors_of(s: &Vlp16) -> SensorErrors {
    s.errors.clone().unwrap_or_default()
}

pub(super) const FITTED: [Fitted; 6] = [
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

pub(super) fn recording_error(file: &Path, message: String) -> EvalError {
    EvalError::Recording {
        file: file.display().to_string(),
        message,
    }
}

/// Rotation rate from the scans' start times (the median period), Hz.
pub(super) fn rotation_hz(capture: &Capture) -> f64 {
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
pub(super) fn outside(x: f64, lo: f64, hi: f64) -> f64 {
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
