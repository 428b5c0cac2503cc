//! Helpers shared by the tracking experiments: settings files, sample columns, chart series.

use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;

use crate::output::{f, OutDir};
use crate::plot::{LineChart, Series};
use crate::EvalError;

use super::config::TrackingConfig;
use super::track::Sample;

/// Writes the resolved settings next to a result: `config.ron` (pipeline), `tracker.ron`
/// and, where given, `scenario.ron`.
pub(crate) fn write_settings(
    out: &OutDir,
    pipeline: &PipelineConfig,
    tc: &TrackingConfig,
    scenario: Option<&Scenario>,
) -> Result<(), EvalError> {
    out.write("config.ron", &pipeline.to_ron())?;
    out.write("tracker.ron", &tc.to_ron())?;
    if let Some(s) = scenario {
        out.write("scenario.ron", &s.to_ron())?;
    }
    Ok(())
}

/// The velocity columns of a tracked sample's CSV row, after its frame, time (and name).
pub(crate) const VELOCITY_COLUMNS: [&str; 6] = [
    "true_vx_mps",
    "true_vy_mps",
    "est_vx_mps",
    "est_vy_mps",
    "particle_spread_mps",
    "detected",
];

/// A sample's cells under [`VELOCITY_COLUMNS`].
pub(crate) fn velocity_cells(x: &Sample) -> [String; 6] {
    [
        f(x.truth[0], 4),
        f(x.truth[1], 4),
        f(x.estimate[0], 4),
        f(x.estimate[1], 4),
        f(x.spread, 4),
        u8::from(x.detected).to_string(),
    ]
}

pub(crate) fn series(label: &str, points: Vec<(f64, f64)>, color: (u8, u8, u8)) -> Series {
    Series {
        label: label.into(),
        points,
        color,
        dashed: false,
    }
}

pub(crate) fn chart(title: &str, y: &str, series: Vec<Series>) -> LineChart {
    LineChart {
        title: title.into(),
        x_label: "time (s)".into(),
        y_label: y.into(),
        series,
        ..Default::default()
    }
}

pub(crate) fn heading_deg(v: [f64; 2]) -> f64 {
    v[1].atan2(v[0]).to_degrees()
}

pub(crate) fn angle_diff_deg(a: f64, b: f64) -> f64 {
    (a - b + 540.0).rem_euclid(360.0) - 180.0
}

/// A lighter shade of `c` (for secondary curves).
pub fn lighten(c: (u8, u8, u8)) -> (u8, u8, u8) {
    let l = |x: u8| x + (255 - x) / 2;
    (l(c.0), l(c.1), l(c.2))
}
