//! `alpha_md` (thesis Fig. 2.2): the missed-detection rate α_MD of the sensor model over
//! ground distance, from its formula.

use dsgrid_fusion::sensor_model::{alpha_md, mean_alpha_md};
use dsgrid_fusion::PipelineConfig;

use super::{Context, Experiment};
use crate::output::{f, ExperimentReport, OutDir};
use crate::plot::{write_figure, LineChart, Series, PALETTE};
use crate::EvalError;

/// α_MD(d) for ground distances 0–50 m, at the sensor height of the bundled rigs (1.9 m).
pub fn alpha_md_experiment(
    config: &PipelineConfig,
    out: &OutDir,
) -> Result<ExperimentReport, EvalError> {
    let h = 1.9;
    let m = &config.sensor_model;
    let area = config.grid.resolution * config.grid.resolution;
    let pts: Vec<(f64, f64)> = (0..=500)
        .map(|k| {
            let d = k as f64 * 0.1;
            (
                d,
                alpha_md((d * d + h * h).sqrt(), h, m.beam_divergence_deg, area),
            )
        })
        .collect();
    let mean = mean_alpha_md(2.0, 30.0, h, m.beam_divergence_deg, area);
    out.csv(
        "alpha_md.csv",
        &["ground_distance_m", "alpha_md"],
        &pts.iter()
            .map(|(d, a)| vec![f(*d, 1), f(*a, 6)])
            .collect::<Vec<_>>(),
    )?;
    let chart = LineChart {
        title: format!(
            "Missed-detection rate α_MD (h = {h} m, δ = {}°, {} m cells)",
            m.beam_divergence_deg, config.grid.resolution
        ),
        x_label: "ground distance (m)".into(),
        y_label: "α_MD".into(),
        series: vec![Series {
            label: "α_MD = 1 − A_beam / A_cell".into(),
            points: pts.clone(),
            color: PALETTE[0],
            dashed: false,
        }],
        reference_lines: vec![(mean, format!("mean over 2–30 m = {mean:.4}"))],
        ..Default::default()
    };
    write_figure(&out.stem("alpha_md"), (900, 560), &chart)?;
    let at50 = pts.last().map_or(0.0, |p| p.1);
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Missed-detection rate α_MD".into(),
        figures: vec![out.figure(
            "alpha_md",
            "Fig. 2.2",
            &format!(
                "α_MD falls linearly with distance (A_beam = π h l sin²δ); with h = {h} m it reaches {at50:.3} at 50 m, {} the thesis's 85 %.",
                if at50 < 0.85 { "below" } else if at50 > 0.85 { "above" } else { "at" }
            ),
        )],
        headline: vec![
            ("α_MD mean over 2–30 m".into(), f(mean, 4)),
            ("α_MD at 50 m".into(), f(at50, 4)),
        ],
        notes: vec![],
        claims: Vec::new(),
        skipped: None,
    })
}

inventory::submit! {
    Experiment {
        id: "alpha_md",
        title: "Missed-detection rate α_MD",
        thesis: "Fig. 2.2",
        runs: "the formula of the sensor model at the configured divergence and cell size",
        order: 70,
        run: |ctx: &Context<'_>| alpha_md_experiment(&ctx.config, &ctx.out),
    }
}
