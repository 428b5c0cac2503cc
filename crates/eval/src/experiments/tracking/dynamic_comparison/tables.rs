//! The comparison's tables and figures: comparison.csv, convergence.csv, aliasing.csv.

use crate::category_chart::{CategoryChart, CategorySeries};
use crate::output::{f, OutDir};
use crate::plot::{write_figure, write_panels, PALETTE};
use crate::EvalError;

use super::cases::*;
use super::rows::*;
use crate::drive::tracking::*;

/// `aliasing.csv`: the ways to carry a grid through the traffic drive, against the exact
/// occupancy at each stretch's end.
pub(super) fn write_aliasing(
    out: &OutDir,
    a: &crate::drive::aliasing::Aliasing,
) -> Result<(), EvalError> {
    let nan_blank = |v: f64| {
        if v.is_finite() {
            f(v, 5)
        } else {
            String::new()
        }
    };
    let rows: Vec<Vec<String>> = [
        ("axis_aligned_whole_cells", a.aligned),
        ("rotating_bilinear", a.rotating_bilinear),
        ("rotating_nearest", a.rotating_nearest),
    ]
    .iter()
    .map(|(way, c)| {
        vec![
            (*way).to_string(),
            a.horizon.to_string(),
            a.stretches.to_string(),
            c.cells.to_string(),
            nan_blank(c.mean_error),
            nan_blank(c.lost),
            nan_blank(c.ghosts),
        ]
    })
    .collect();
    out.csv(
        "aliasing.csv",
        &[
            "grid",
            "steps_per_stretch",
            "stretches",
            "cells_compared",
            "mean_abs_occupancy_error",
            "occupied_lost_share",
            "free_ghost_share",
        ],
        &rows,
    )
}

/// The aliasing comparison, from its numbers.
pub(super) fn aliasing_text(a: &crate::drive::aliasing::Aliasing) -> String {
    let pct = |v: f64| format!("{:.2} %", 100.0 * v);
    format!(
        "Why the grid stays axis-aligned: carrying the static world's exact occupancy with no measurement through the traffic drive, in {} stretches of {} steps, the grid that moves by whole cells arrives with a mean occupancy error of {:.4} over {} cells ({} of the occupied cells lost, {} of the free ones turned occupied); a grid turning with the vehicle and resampled each step arrives with {:.4} ({} lost, {} ghosts) by bilinear and {:.4} ({} lost, {} ghosts) by nearest-neighbour resampling (dynamic_comparison/aliasing.csv).",
        a.stretches,
        a.horizon,
        a.aligned.mean_error,
        a.aligned.cells,
        pct(a.aligned.lost),
        pct(a.aligned.ghosts),
        a.rotating_bilinear.mean_error,
        pct(a.rotating_bilinear.lost),
        pct(a.rotating_bilinear.ghosts),
        a.rotating_nearest.mean_error,
        pct(a.rotating_nearest.lost),
        pct(a.rotating_nearest.ghosts),
    )
}

/// `comparison.csv` (one row per case and tracker) and `convergence.csv` (one row per step
/// run).
pub(super) fn write_tables(out: &OutDir, rows: &[Row]) -> Result<(), EvalError> {
    let opt = |v: Option<f64>, d: usize| v.map_or(String::new(), |v| f(v, d));
    let nan_blank = |v: f64, d: usize| {
        if v.is_finite() {
            f(v, d)
        } else {
            String::new()
        }
    };
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let (p, rc, f1) = r.counts.scores();
            let (lo, hi) = nees_bounds(r.nees.len().max(1));
            let above = r.nees.iter().filter(|&&v| v > CHI2_2DOF_95).count() as f64
                / r.nees.len().max(1) as f64;
            let step = !r.convergence.is_empty();
            vec![
                r.case.to_string(),
                r.tracker.to_string(),
                r.runs.to_string(),
                f(r.rmse, 4),
                opt(r.lag, 2),
                if step {
                    nan_blank(r.median_converged(), 2)
                } else {
                    String::new()
                },
                if step {
                    f(r.convergence_quantile(0.9), 2)
                } else {
                    String::new()
                },
                if step {
                    r.never().to_string()
                } else {
                    String::new()
                },
                nan_blank(p, 4),
                nan_blank(rc, 4),
                nan_blank(f1, 4),
                r.counts.tp.to_string(),
                r.counts.fp.to_string(),
                r.counts.fn_.to_string(),
                nan_blank(r.nees_mean(), 3),
                f(lo, 3),
                f(hi, 3),
                r.nees.len().to_string(),
                f(above, 4),
                nan_blank(r.spread_1s, 3),
                r.counts.static_cells.to_string(),
                r.counts.static_fp.to_string(),
                nan_blank(r.counts.static_share(), 5),
                nan_blank(r.counts.static_along_share(), 4),
                nan_blank(r.counts.static_mean_speed(), 3),
                nan_blank(r.counts.static_young_ratio(), 3),
                nan_blank(r.map_precision, 4),
                f(r.cycle_ms, 3),
            ]
        })
        .collect();
    out.csv(
        "comparison.csv",
        &[
            "case",
            "tracker",
            "runs",
            "rmse_mps",
            "lag_s",
            "convergence_median_s",
            "convergence_p90_s",
            "never_converged",
            "precision",
            "recall",
            "f1",
            "true_dynamic_cells",
            "false_dynamic_cells",
            "missed_footprint_cells",
            "nees_mean",
            "nees_mean_lo95",
            "nees_mean_hi95",
            "nees_samples",
            "nees_above_5.99_share",
            "spread_at_1s_mps",
            "static_structure_cells",
            "false_dynamic_static_cells",
            "false_dynamic_static_share",
            "false_dynamic_static_along_heading_share",
            "false_dynamic_static_mean_speed_mps",
            "false_dynamic_static_newly_seen_ratio",
            "map_occ_precision",
            "cycle_ms",
        ],
        &table,
    )?;
    write_convergence(out, rows)
}

/// `convergence.csv`: per step run the pooled estimate's convergence time, whether it
/// converged within the case's bound, and whether the object found did.
fn write_convergence(out: &OutDir, rows: &[Row]) -> Result<(), EvalError> {
    let conv: Vec<Vec<String>> = rows
        .iter()
        .flat_map(|r| {
            r.convergence.iter().enumerate().map(move |(k, (t, ok))| {
                let object = r
                    .scores
                    .movers
                    .get(k)
                    .is_some_and(|m| m.converged_by(r.within_s));
                vec![
                    r.case.to_string(),
                    r.tracker.to_string(),
                    k.to_string(),
                    f(*t, 2),
                    u8::from(*ok).to_string(),
                    u8::from(object).to_string(),
                ]
            })
        })
        .collect();
    out.csv(
        "convergence.csv",
        &[
            "case",
            "tracker",
            "run",
            "convergence_s",
            "converged",
            "object_converged",
        ],
        &conv,
    )
}

/// One figure per quantity: the cases as named categories, a point per tracker (no line
/// between cases: they have no order); and `converged.png`, the counts the convergence claim
/// rests on, as bars.
pub(super) fn write_figures(out: &OutDir, cases: &[Case], rows: &[Row]) -> Result<(), EvalError> {
    type Pick = fn(&Row) -> Option<f64>;
    let quantities: [(&str, &str, &str, Pick); 6] = [
        ("rmse", "Velocity RMSE", "RMSE (m/s)", |r| Some(r.rmse)),
        ("lag", "Lag of the estimate", "lag (s)", |r| r.lag),
        (
            "convergence",
            "Median convergence after the step (converged runs)",
            "time (s)",
            |r| Some(r.median_converged()).filter(|v| v.is_finite()),
        ),
        ("f1", "Dynamic-cell F1 against the footprints", "F1", |r| {
            Some(r.counts.scores().2).filter(|v| v.is_finite())
        }),
        (
            "nees",
            "Mean NEES (2 dof: 2 when consistent)",
            "mean NEES",
            |r| Some(r.nees_mean()).filter(|v| v.is_finite() && *v > 0.0),
        ),
        (
            "cycle",
            "Mean tracker cycle (N particles each; hbof_4n 4 × N)",
            "cycle (ms)",
            |r| Some(r.cycle_ms),
        ),
    ];
    let names: Vec<String> = cases.iter().map(|c| c.id.to_string()).collect();
    for (stem, title, y, pick) in quantities {
        let series: Vec<CategorySeries> = TRACKERS
            .iter()
            .enumerate()
            .map(|(t, (id, label))| CategorySeries {
                label: (*label).into(),
                values: cases
                    .iter()
                    .map(|c| row(rows, c.id, id).and_then(pick).unwrap_or(f64::NAN))
                    .collect(),
                intervals: Vec::new(),
                color: PALETTE[t],
            })
            .collect();
        let chart = CategoryChart {
            title: title.into(),
            x_label: "case".into(),
            y_label: y.into(),
            categories: names.clone(),
            series,
            log_y: stem == "nees",
            reference_lines: if stem == "nees" {
                vec![(2.0, "consistent: 2".into())]
            } else {
                Vec::new()
            },
            ..Default::default()
        };
        write_figure(&out.stem(stem), (1000, 450), &chart)?;
    }
    write_converged(out, cases, rows)
}

/// `converged.png`: per step case and tracker, how many runs converged within the case's
/// bound — the pooled estimate and the object found — the counts behind the convergence claim.
fn write_converged(out: &OutDir, cases: &[Case], rows: &[Row]) -> Result<(), EvalError> {
    let steps: Vec<&Case> = cases
        .iter()
        .filter(|c| {
            rows.iter()
                .any(|r| r.case == c.id && !r.convergence.is_empty())
        })
        .collect();
    if steps.is_empty() {
        return Ok(());
    }
    let runs = rows
        .iter()
        .filter(|r| !r.convergence.is_empty())
        .map(|r| r.runs)
        .max()
        .unwrap_or(0);
    type Count = fn(&Row) -> usize;
    let panels: [(&str, Count); 2] = [
        ("pooled estimate", Row::converged),
        ("object found", Row::object_converged),
    ];
    let charts: Vec<CategoryChart> = panels
        .iter()
        .map(|(what, count)| CategoryChart {
            title: format!("Step runs whose {what} converged (of {runs})"),
            x_label: "step case".into(),
            y_label: "runs".into(),
            categories: steps.iter().map(|c| c.id.to_string()).collect(),
            series: TRACKERS
                .iter()
                .enumerate()
                .map(|(t, (id, label))| CategorySeries {
                    label: (*label).into(),
                    values: steps
                        .iter()
                        .map(|c| row(rows, c.id, id).map_or(f64::NAN, |r| count(r) as f64))
                        .collect(),
                    intervals: Vec::new(),
                    color: PALETTE[t],
                })
                .collect(),
            bars: true,
            ..Default::default()
        })
        .collect();
    write_panels(&out.stem("converged"), &charts, 1, (1000, 400))
}

/// The row of `tracker` on `case`.
pub(super) fn row<'a>(rows: &'a [Row], case: &str, tracker: &str) -> Option<&'a Row> {
    rows.iter().find(|r| r.case == case && r.tracker == tracker)
}
