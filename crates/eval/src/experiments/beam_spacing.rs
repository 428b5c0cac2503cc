//! `beam_spacing` (thesis Fig. C.1): the vertical spacing of adjacent VLP-16 channels on a
//! target over its distance.

use dsgrid_sim::lidar::ELEVATIONS_DEG;

use super::{Context, Experiment};
use crate::output::{f, ExperimentReport, OutDir};
use crate::plot::{write_figure, LineChart, Series, PALETTE};
use crate::EvalError;

/// Spacing between adjacent VLP-16 channels on a target at distance 0–120 m.
pub fn beam_spacing_experiment(out: &OutDir) -> Result<ExperimentReport, EvalError> {
    let mut el: Vec<f64> = ELEVATIONS_DEG.iter().map(|&e| f64::from(e)).collect();
    el.sort_by(f64::total_cmp);
    // Symmetric pairs: (−1, 1) is the centre, (13, 15) the outermost.
    let pairs: Vec<(f64, f64)> = (0..el.len() - 1)
        .map(|k| (el[k], el[k + 1]))
        .filter(|p| p.0 >= -1.0)
        .collect();
    let series: Vec<Series> = pairs
        .iter()
        .enumerate()
        .map(|(i, &(a, b))| Series {
            label: format!("{a:+.0}° / {b:+.0}°"),
            points: (0..=120)
                .map(|d| {
                    let d = f64::from(d);
                    (d, d * (b.to_radians().tan() - a.to_radians().tan()))
                })
                .collect(),
            color: PALETTE[i % PALETTE.len()],
            dashed: false,
        })
        .collect();
    let header: Vec<String> = std::iter::once("distance_m".to_string())
        .chain(
            pairs
                .iter()
                .map(|(a, b)| format!("spacing_{a:+.0}_{b:+.0}_deg_m")),
        )
        .collect();
    let rows: Vec<Vec<String>> = (0..=120)
        .map(|d| {
            std::iter::once(d.to_string())
                .chain(series.iter().map(|s| f(s.points[d].1, 4)))
                .collect()
        })
        .collect();
    out.csv(
        "beam_spacing.csv",
        &header.iter().map(String::as_str).collect::<Vec<_>>(),
        &rows,
    )?;
    let chart = LineChart {
        title: "Vertical beam spacing on an obstacle (level VLP-16)".into(),
        x_label: "distance (m)".into(),
        y_label: "spacing (m)".into(),
        series,
        ..Default::default()
    };
    write_figure(&out.stem("beam_spacing"), (900, 560), &chart)?;
    let at = |d: f64| d * (1f64.to_radians().tan() - (-1f64).to_radians().tan());
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Vertical beam spacing".into(),
        figures: vec![out.figure(
            "beam_spacing",
            "Fig. C.1",
            &{
                let outer = pairs.last().map_or(0.0, |&(a, b)| {
                    50.0 * (b.to_radians().tan() - a.to_radians().tan())
                });
                let hits = (1.75 / at(50.0)).floor() as usize;
                format!(
                    "Spacing grows linearly with distance and is larger for the outer channels: at 50 m the central beams are {:.2} m apart (the outermost {outer:.2} m), so a 1.75 m pedestrian there is hit by {hits} or {} lasers.",
                    at(50.0),
                    hits + 1
                )
            },
        )],
        headline: vec![
            ("central beam spacing at 20 m, m".into(), f(at(20.0), 3)),
            ("central beam spacing at 100 m, m".into(), f(at(100.0), 3)),
        ],
        notes: vec![],
        claims: Vec::new(),
        skipped: None,
    })
}

inventory::submit! {
    Experiment {
        id: "beam_spacing",
        title: "Vertical beam spacing of the VLP-16",
        thesis: "Fig. C.1",
        runs: "the sensor's elevations",
        order: 80,
        run: |ctx: &Context<'_>| beam_spacing_experiment(&ctx.out),
    }
}
