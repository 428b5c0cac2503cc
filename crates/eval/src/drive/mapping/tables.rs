//! A mapping run's tables, figures and claims.

use dsgrid_fusion::CellState;

use crate::metrics::STATE_NAMES;
use crate::output::{f, Claim, ExperimentReport, OutDir};
use crate::plot::{write_panels, LineChart, Series, PALETTE};
use crate::verdict::{Effect, Verdict};
use crate::EvalError;

use super::setup::*;

pub(super) fn write_tables(r: &MappingResult, out: &OutDir) -> Result<(), EvalError> {
    let mut header = vec![
        "frame".to_string(),
        "time_s".to_string(),
        "truth".to_string(),
        "algorithm".to_string(),
    ];
    for t in STATE_NAMES {
        for a in STATE_NAMES {
            header.push(format!("truth_{t}_algo_{a}_cells"));
        }
    }
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut rows = Vec::new();
    for (k, c) in r.confusion.iter().enumerate() {
        for (t, truth) in TRUTHS.iter().enumerate() {
            for (a, algo) in ALGORITHMS.iter().enumerate() {
                let mut row = vec![
                    k.to_string(),
                    f(r.times[k], 3),
                    truth.to_string(),
                    algo.to_string(),
                ];
                row.extend(c[t][a].counts.iter().flatten().map(|v| v.to_string()));
                rows.push(row);
            }
        }
    }
    out.csv("confusion.csv", &header, &rows)?;
    let mut rows = Vec::new();
    for (t, truth) in TRUTHS.iter().enumerate() {
        for (a, algo) in ALGORITHMS.iter().enumerate() {
            let last = r.confusion.last().map(|c| c[t][a]).unwrap_or_default();
            rows.push(vec![
                truth.to_string(),
                algo.to_string(),
                f(
                    r.mean(t, a, |c| {
                        c.get(CellState::Occupied, CellState::Occupied) as f64
                    }),
                    1,
                ),
                f(
                    r.mean(t, a, |c| c.get(CellState::Empty, CellState::Empty) as f64),
                    1,
                ),
                f(
                    r.mean(t, a, |c| {
                        c.get(CellState::Occupied, CellState::Empty) as f64
                    }),
                    1,
                ),
                f(
                    r.mean(t, a, |c| {
                        c.get(CellState::Empty, CellState::Occupied) as f64
                    }),
                    1,
                ),
                f(
                    r.mean(t, a, |c| c.occupied_read_as_empty_m2(r.cell_area)),
                    3,
                ),
                f(r.mean(t, a, |c| c.known_free_m2(r.cell_area)), 1),
                f(last.occ_precision(), 4),
                f(last.occ_recall(), 4),
            ]);
        }
    }
    out.csv(
        "summary.csv",
        &[
            "truth",
            "algorithm",
            "mean_occ_occ_cells",
            "mean_emp_emp_cells",
            "mean_occ_read_emp_cells",
            "mean_emp_read_occ_cells",
            "mean_occupied_read_as_empty_m2",
            "mean_known_free_m2",
            "final_occ_precision",
            "final_occ_recall",
        ],
        &rows,
    )
}

const LABELS: [&str; ALGORITHM_COUNT] = [
    "DS (α_MD mean)",
    "DS (α_MD per point)",
    "Z-difference",
    "log-odds",
    "OctoMap (voxels of the band)",
];

pub(super) fn figures(
    setup: &MappingSetup,
    r: &MappingResult,
    out: &OutDir,
) -> Result<ExperimentReport, EvalError> {
    use CellState::*;
    let panels = [
        ("truth OCC / algorithm OCC", Occupied, Occupied),
        ("truth EMP / algorithm EMP", Empty, Empty),
        ("truth OCC / algorithm EMP", Occupied, Empty),
        ("truth EMP / algorithm OCC", Empty, Occupied),
    ];
    let mut report = ExperimentReport {
        id: out.id.clone(),
        title: format!("Static mapping: {}", setup.scenario.name),
        ..Default::default()
    };
    for (t, truth) in TRUTHS.iter().enumerate() {
        let charts: Vec<LineChart> = panels
            .iter()
            .map(|(title, ts, als)| LineChart {
                title: format!("{title} ({truth} truth)"),
                x_label: "time (s)".into(),
                y_label: "cells".into(),
                series: (0..ALGORITHM_COUNT)
                    .map(|a| Series {
                        label: LABELS[a].into(),
                        points: r
                            .times
                            .iter()
                            .zip(&r.confusion)
                            .map(|(t0, c)| (*t0, c[t][a].get(*ts, *als) as f64))
                            .collect(),
                        color: PALETTE[a],
                        // DS per point nearly equals DS mean: dashed over it, both show.
                        dashed: ALGORITHMS[a] == "ds_per_point",
                    })
                    .collect(),
                ..Default::default()
            })
            .collect();
        let name = format!("fig4_3_{truth}_truth");
        write_panels(&out.stem(&name), &charts, 2, (620, 420))?;
        report.figures.push(out.figure(
            &name,
            "Fig. 4.3",
            &format!(
                "Confusion cells over the drive against the {truth} truth: top row higher is better, bottom row lower is better; Z-difference reads all unknown space as empty."
            ),
        ));
    }
    for k in &setup.render_frames {
        if *k < r.times.len() {
            report.figures.push(crate::output::FigureEntry {
                png: format!("{}/map_{k:04}.png", out.id),
                thesis: "Fig. 4.1/4.4".into(),
                caption: format!(
                    "DS map (α_MD mean) at t = {:.1} s: {}.",
                    r.times[*k],
                    crate::render::COLOURS
                ),
            });
        }
    }
    for (t, truth) in TRUTHS.iter().enumerate() {
        for (a, algo) in ALGORITHMS.iter().enumerate() {
            report.headline.push((
                format!("{algo}: mean OCC/OCC cells ({truth} truth)"),
                f(r.mean(t, a, |c| c.get(Occupied, Occupied) as f64), 0),
            ));
        }
        for (a, algo) in ALGORITHMS.iter().enumerate() {
            report.headline.push((
                format!("{algo}: mean occupied read as empty, m² ({truth} truth)"),
                f(
                    r.mean(t, a, |c| c.occupied_read_as_empty_m2(r.cell_area)),
                    2,
                ),
            ));
        }
    }
    for (a, algo) in ALGORITHMS.iter().enumerate() {
        report.headline.push((
            format!("{algo}: mean known free area, m²"),
            f(r.mean(1, a, |c| c.known_free_m2(r.cell_area)), 0),
        ));
    }
    report.claims = claims(r, &report.id);
    Ok(report)
}

/// The share by which one algorithm's count must beat the other's for the mapping claims
/// (5 %).
pub const MAPPING_MARGIN: f64 = 0.05;

/// Thesis §4.1.2, checked against both truths: the DS grid (α_MD mean) finds more truly
/// occupied cells than the Z-difference detector, by at least [`MAPPING_MARGIN`] of the
/// other's count; and it reads occupied cells as empty at a lower *rate* — the share of
/// the cells it calls EMP that are truly occupied, lower by [`MAPPING_MARGIN`] of the
/// other's — not merely fewer of them: a map that calls almost nothing empty makes few such
/// errors by calling little, so the count would hold trivially (the area each calls EMP is
/// given beside it). Per truth a part, both parts holding holds. `experiment`: whose
/// measured run-to-run spread the text quotes ([`crate::seed_spread`]).
pub fn claims(r: &MappingResult, experiment: &str) -> Vec<Claim> {
    use CellState::*;
    let (ds, zd) = (0, 2);
    let occ = |t: usize, a: usize| r.mean(t, a, |c| c.get(Occupied, Occupied) as f64);
    let missed = |t: usize, a: usize| r.mean(t, a, |c| c.get(Occupied, Empty) as f64);
    let called_empty = |t: usize, a: usize| r.mean(t, a, |c| c.known_free_m2(1.0));
    // Of the cells called EMP (summed over frames), the truly occupied share.
    let false_empty = |t: usize, a: usize| missed(t, a) / called_empty(t, a);
    let text = |q: &dyn Fn(usize, usize) -> f64| {
        TRUTHS
            .iter()
            .enumerate()
            .map(|(t, name)| format!("{:.0} vs {:.0} ({name} truth)", q(t, ds), q(t, zd)))
            .chain(std::iter::once(format!(
                "margin {:.0} %",
                100.0 * MAPPING_MARGIN
            )))
            .collect::<Vec<_>>()
            .join(", ")
    };
    // Per truth the effect, named.
    let per_truth = |what: &str, effect: &dyn Fn(usize) -> Effect| -> Vec<(String, Effect)> {
        TRUTHS
            .iter()
            .enumerate()
            .map(|(t, name)| (format!("{what} ({name} truth)"), effect(t)))
            .collect()
    };
    let verdict = |effects: &[(String, Effect)]| {
        Verdict::all(&effects.iter().map(|e| e.1.verdict()).collect::<Vec<_>>())
    };
    // The experiment's single-run effects' measured spread over seeds.
    let spread = |effects: &[(String, Effect)]| {
        effects
            .iter()
            .map(|(part, _)| crate::seed_spread::describe(experiment, part))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let finds = per_truth("DS finds more OCC/OCC cells, share", &|t| {
        Effect::lower(occ(t, zd), occ(t, ds), MAPPING_MARGIN)
    });
    let fewer = per_truth("DS's false-empty rate lower, share", &|t| {
        Effect::lower(false_empty(t, ds), false_empty(t, zd), MAPPING_MARGIN)
    });
    vec![
        Claim {
            claim: "fusion finds more of the occupied cells than the Z-difference detector".into(),
            figure: "Fig. 4.3".into(),
            measured: format!(
                "mean OCC/OCC cells, DS vs Z-difference: {}; {}",
                text(&occ),
                spread(&finds)
            ),
            verdict: verdict(&finds),
            effects: finds,
        },
        Claim {
            claim: "fusion reads fewer occupied cells as empty than the Z-difference detector"
                .into(),
            figure: "Fig. 4.3".into(),
            measured: format!(
                "share of the cells called EMP that are truly occupied, DS vs Z-difference: {} (margin {:.0} % of the other's share); mean OCC read as EMP {}; mean area called EMP {}; {}",
                TRUTHS
                    .iter()
                    .enumerate()
                    .map(|(t, name)| format!(
                        "{:.2} % vs {:.2} % ({name} truth)",
                        100.0 * false_empty(t, ds),
                        100.0 * false_empty(t, zd)
                    ))
                    .collect::<Vec<_>>()
                    .join(", "),
                100.0 * MAPPING_MARGIN,
                text(&missed),
                TRUTHS
                    .iter()
                    .enumerate()
                    .map(|(t, name)| format!(
                        "{:.0} vs {:.0} m² ({name} truth)",
                        called_empty(t, ds) * r.cell_area,
                        called_empty(t, zd) * r.cell_area
                    ))
                    .collect::<Vec<_>>()
                    .join(", "),
                spread(&fewer)
            ),
            verdict: verdict(&fewer),
            effects: fewer,
        },
    ]
}
