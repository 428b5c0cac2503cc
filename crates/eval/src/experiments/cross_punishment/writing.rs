//! The experiment's tables, figure, report and claims.

use super::conditions::*;
use crate::category_chart::{CategoryChart, CategorySeries};
use crate::drive::tracking::CONVERGED_MPS;
use crate::output::{Claim, ExperimentReport, OutDir, Verdict};
use crate::plot::{write_panels, LineChart, OffScale, Series, PALETTE};
use crate::EvalError;

/// `conditions.csv` and `hash_recall.csv`.
pub(super) fn write_tables(
    out: &OutDir,
    summary_rows: &[Vec<String>],
    recall_rows: &[Vec<String>],
) -> Result<(), EvalError> {
    out.csv(
        "conditions.csv",
        &[
            "axis",
            "value",
            "condition",
            "variant",
            "runs",
            "median_convergence_s",
            "q25_convergence_s",
            "q75_convergence_s",
            "runs_never_converged",
            "rms_convergence_s",
            "mean_punished_particles",
            "mean_punished_cells",
            "mean_weight_share_moved",
            "time_saved_mean_s",
            "time_saved_half_width_s",
            "time_saved_verdict",
            "sweep_condition",
        ],
        summary_rows,
    )?;
    out.csv(
        "hash_recall.csv",
        &[
            "axis",
            "value",
            "condition",
            "colliding_particles_in_sample",
            "found_by_hash",
            "recall",
        ],
        recall_rows,
    )
}

/// The conditions figure: convergence time against each swept axis.
pub(super) fn write_figure(
    out: &OutDir,
    table: &[(Condition, Vec<VariantResult>)],
) -> Result<(), EvalError> {
    // One figure: median convergence time (quartiles as thin lines) per swept axis.
    let mut charts = Vec::new();
    for (&axis, (x_label, log_x)) in PLOTTED.iter().zip([
        ("particles N", true),
        ("speed (m/s)", false),
        ("object length (m)", false),
    ]) {
        let rows: Vec<&(Condition, Vec<VariantResult>)> =
            table.iter().filter(|(c, _)| c.axis == axis).collect();
        let mut series = Vec::new();
        let mut off_scale = Vec::new();
        // The variants side by side about each measured value, so equal times stay visible.
        let span = rows
            .iter()
            .map(|(c, _)| c.value)
            .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
        let dodge = |x: f64, v: usize| {
            let k = v as f64 - 1.0;
            if log_x {
                x * 1.06f64.powf(k)
            } else {
                x + k * 0.025 * (span.1 - span.0)
            }
        };
        for (v, name) in VARIANTS.iter().enumerate() {
            // Only quantiles of runs that converged are times; the others are off scale.
            let pts = |q: usize| -> Vec<(f64, f64)> {
                rows.iter()
                    .filter(|(_, r)| !quantile_never(&r[v], QUANTILES[q]))
                    .map(|(c, r)| (dodge(c.value, v), r[v].quartiles[q]))
                    .collect()
            };
            series.push(Series {
                label: format!("{name}: median"),
                points: pts(0),
                color: PALETTE[v],
                dashed: false,
            });
            series.push(Series {
                label: format!("{name}: quartiles"),
                points: pts(1),
                color: crate::drive::tracking::lighten(PALETTE[v]),
                dashed: false,
            });
            series.push(Series {
                label: String::new(),
                points: pts(2),
                color: crate::drive::tracking::lighten(PALETTE[v]),
                dashed: false,
            });
            for (c, r) in rows.iter().filter(|(_, r)| quantile_never(&r[v], 0.5)) {
                off_scale.push(OffScale {
                    x: dodge(c.value, v),
                    label: format!(
                        "{name}, {}: never converged in {} of {} runs",
                        c.label, r[v].never, r[v].runs
                    ),
                    color: PALETTE[v],
                });
            }
        }
        charts.push(LineChart {
            title: format!("convergence time to {CONVERGED_MPS} m/s against {axis}"),
            x_label: x_label.into(),
            y_label: "s".into(),
            series,
            log_x,
            markers: true,
            off_scale,
            ..Default::default()
        });
    }
    write_panels(&out.stem("conditions"), &charts, 3, (620, 420))?;
    write_saved(out, table)
}

/// `time_saved.png`: what the claim rests on — per distinct condition (the crossing scene
/// included) and variant, the convergence time cross-punishment saves per run, with its 95 %
/// interval, against the margin of one frame either side.
fn write_saved(out: &OutDir, table: &[(Condition, Vec<VariantResult>)]) -> Result<(), EvalError> {
    let rows = distinct(table);
    let chart = CategoryChart {
        title: "Convergence time saved by cross-punishment, paired per run".into(),
        x_label: "condition".into(),
        y_label: "time saved (s; > 0: faster)".into(),
        categories: rows.iter().map(|(c, _)| c.label.clone()).collect(),
        series: (1..VARIANTS.len())
            .map(|v| CategorySeries {
                label: VARIANTS[v].into(),
                values: rows.iter().map(|(_, r)| r[v].saved.value).collect(),
                intervals: rows
                    .iter()
                    .map(|(_, r)| {
                        let e = &r[v].saved;
                        (e.value - e.half_width, e.value + e.half_width)
                    })
                    .collect(),
                color: PALETTE[v],
            })
            .collect(),
        reference_lines: vec![
            (SAVED_MARGIN_S, "margin: ± one frame".into()),
            (-SAVED_MARGIN_S, String::new()),
        ],
        ..Default::default()
    };
    crate::plot::write_figure(&out.stem("time_saved"), (1300, 450), &chart)
}

/// The report entry: the caption's findings, headline, notes and claims.
pub(super) fn report(
    out: &OutDir,
    table: &[(Condition, Vec<VariantResult>)],
    recall_rows: &[Vec<String>],
    runs: usize,
) -> ExperimentReport {
    // The figure plots the swept axes; the two-object scene is a single point, in the notes.
    let (plotted, single): (Vec<_>, Vec<_>) = findings(table)
        .into_iter()
        .zip(table)
        .partition(|(_, (c, _))| PLOTTED.contains(&c.axis));
    let sentences: Vec<String> = plotted.into_iter().map(|(s, _)| s).collect();
    let single: Vec<String> = single.into_iter().map(|(s, _)| s).collect();
    let recall_text = recall_rows
        .iter()
        .map(|r| format!("{}: {} of {}", r[2], r[4], r[3]))
        .collect::<Vec<_>>()
        .join(", ");
    let mut headline = Vec::new();
    for (c, r) in table {
        headline.push((
            format!("{}: median convergence off / reshape / lose", c.label),
            format!(
                "{} / {} / {}",
                median_text(&r[0]),
                median_text(&r[1]),
                median_text(&r[2])
            ),
        ));
    }
    ExperimentReport {
        id: out.id.clone(),
        title: "Cross-punishment: conditions, variants, what it does".into(),
        figures: vec![out.figure(
            "conditions",
            "Fig. 4.11 (extended)",
            &format!("Per-run convergence time to {CONVERGED_MPS} m/s ({runs} runs per point): median (dark) and quartiles (light) over all runs, a run that never converges ranked last (a quantile that falls on such runs is not a time and is not drawn), without cross-punishment, with it reshaping each cell (dsgrid) and with the punished weight lost (thesis); markers are the measured conditions (no line through fewer than three); the variants sit side by side about each measured value; a condition whose median run never converges is a triangle in the band above the data, its count in the legend. {}", sentences.join(" ")),
        ), out.figure("time_saved", "Fig. 4.11 (extended)", &saved_caption(table))],
        headline,
        notes: vec![
            format!("The hashed candidate search against the exhaustive reference, on {RECALL_SAMPLE} sampled particles 1 s after the step in run 0 (colliding particles found by the hash): {recall_text}."),
            colliding_sentence(recall_rows),
            format!("Not in the figure: {}", single.join(" ")),
            "The thesis multiplies the weights of colliding particles by γ (Eq. 3.16) and normalises each cell afterwards (Eq. 3.12): the punished weight is lost to the cell's static part. That is the `lose` variant; dsgrid's default `reshape` keeps each cell's dynamic mass. Per cycle: conditions.csv (particles punished, cells, share of the weight moved).".into(),
        ],
        claims: claims(table),
        skipped: None,
    }
}

/// The caption of `time_saved.png`, from the numbers it draws: where each variant is faster,
/// slower or no different than without cross-punishment.
pub fn saved_caption(table: &[(Condition, Vec<VariantResult>)]) -> String {
    let rows = distinct(table);
    let per_variant: Vec<String> = (1..VARIANTS.len())
        .map(|v| {
            let of = |word: &str| {
                let names: Vec<&str> = rows
                    .iter()
                    .filter(|(_, r)| saved_word(&r[v]) == word)
                    .map(|(c, _)| c.label.as_str())
                    .collect();
                if names.is_empty() {
                    format!("{word} in none")
                } else {
                    format!("{word} in {} ({})", names.len(), names.join(", "))
                }
            };
            format!(
                "{}: {}, {}, {}, {}",
                VARIANTS[v],
                of("faster"),
                of("slower"),
                of("no different"),
                of("undecided")
            )
        })
        .collect();
    format!(
        "The convergence time cross-punishment saves per run, paired (one simulation for the three variants; a run that never converges counted at its end + one frame), mean and 95 % interval, per distinct condition ({} of them, the crossing scene included), against the margin of one frame ({} s) either side. {}.",
        rows.len(),
        crate::output::sig(SAVED_MARGIN_S),
        per_variant.join("; ")
    )
}

/// How selective the collision criterion is, from the recall rows (sample size, colliding).
pub(super) fn colliding_sentence(rows: &[Vec<String>]) -> String {
    let shares: Vec<f64> = rows
        .iter()
        .filter_map(|r| r[3].parse::<f64>().ok())
        .map(|c| c / RECALL_SAMPLE as f64)
        .collect();
    if shares.is_empty() {
        return String::new();
    }
    let lo = shares.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = shares.iter().copied().fold(0.0, f64::max);
    let reading = if lo >= 0.9 {
        "nearly every particle crosses some other (the unknown-velocity particles of a new object spread uniformly over ±v_max), so Eq. 3.16 does not single out the wrong velocities: it lowers almost all of them alike"
    } else {
        "the criterion separates colliding from non-colliding particles"
    };
    let (lo, hi) = (format!("{:.0}", 100.0 * lo), format!("{:.0}", 100.0 * hi));
    let range = if lo == hi { lo } else { format!("{lo}–{hi}") };
    format!(
        "By the exhaustive test, {range} % of the sampled particles are on a collision course with at least one other particle within T_max: {reading}."
    )
}

/// The median convergence time in words: "never in k of n runs" when more than half of the
/// runs never converge (the median is then the run's end, not a time).
pub fn median_text(v: &VariantResult) -> String {
    if 2 * v.never > v.runs {
        format!("never in {} of {} runs", v.never, v.runs)
    } else {
        format!("{:.2} s", v.quartiles[0])
    }
}

/// A variant's time saved in words: "faster", "slower", "no different" or "undecided".
pub fn saved_word(v: &VariantResult) -> &'static str {
    match v.saved.verdict() {
        Verdict::Holds => "faster",
        Verdict::DoesNotHold => "slower",
        Verdict::NoDifferent => "no different",
        Verdict::Partly | Verdict::Undecided => "undecided",
    }
}

/// One sentence per condition, from its numbers.
pub fn findings(table: &[(Condition, Vec<VariantResult>)]) -> Vec<String> {
    table
        .iter()
        .map(|(c, r)| {
            let time = median_text;
            format!(
                "{}: {} without, {} reshaping ({}, {}), {} losing weight ({}, {}).",
                c.label,
                time(&r[0]),
                time(&r[1]),
                saved_word(&r[1]),
                r[1].saved.describe("s", 2),
                time(&r[2]),
                saved_word(&r[2]),
                r[2].saved.describe("s", 2)
            )
        })
        .collect()
}

/// The distinct conditions of the table: a condition whose runs another row already read
/// (the reference box at 5 m/s on every axis) is counted once.
pub fn distinct(
    table: &[(Condition, Vec<VariantResult>)],
) -> Vec<&(Condition, Vec<VariantResult>)> {
    let mut seen = Vec::new();
    table
        .iter()
        .filter(|(c, _)| {
            let new = !seen.contains(&c.runs_of);
            seen.push(c.runs_of);
            new
        })
        .collect()
}

/// The thesis's claim (Fig. 4.11: cross-punishment improves the convergence time), checked
/// in every distinct condition and both variants (reshape, dsgrid's default; lose, the
/// thesis's): per (condition, variant) the time saved, paired per run, against one frame —
/// faster (holds), slower (does not hold), no different, undecided; the claim's verdict
/// combines them ([`Verdict::all`]: holds where every part does, partly where some part
/// does, else does not hold, no different or undecided).
pub fn claims(table: &[(Condition, Vec<VariantResult>)]) -> Vec<Claim> {
    let rows = distinct(table);
    let mut parts = Vec::new();
    let mut said = Vec::new();
    let mut effects = Vec::new();
    for (v, variant) in VARIANTS.iter().enumerate().skip(1) {
        effects.extend(rows.iter().map(|(c, r)| {
            (
                format!("{variant}, {}: time saved per run, s", c.label),
                r[v].saved,
            )
        }));
        let verdicts: Vec<Verdict> = rows.iter().map(|(_, r)| r[v].saved.verdict()).collect();
        parts.extend(&verdicts);
        let count = |w: &str| rows.iter().filter(|(_, r)| saved_word(&r[v]) == w).count();
        let named = |w: &str| {
            let names: Vec<&str> = rows
                .iter()
                .filter(|(_, r)| saved_word(&r[v]) == w)
                .map(|(c, _)| c.label.as_str())
                .collect();
            if names.is_empty() {
                String::new()
            } else {
                format!(" ({})", names.join(", "))
            }
        };
        said.push(format!(
            "{variant}: faster in {}{}, slower in {}{}, no different in {}, undecided in {}",
            count("faster"),
            named("faster"),
            count("slower"),
            named("slower"),
            count("no different"),
            count("undecided")
        ));
    }
    let verdict = Verdict::all(&parts);
    vec![Claim {
        claim: "cross-punishment improves the convergence time".into(),
        figure: "Fig. 4.11".into(),
        measured: format!(
            "over {} distinct conditions, the convergence time saved per run against no cross-punishment (paired runs, 95 % interval, margin one frame): {} (cross_punishment/conditions.csv)",
            rows.len(),
            said.join("; ")
        ),
        verdict,
        effects,
    }]
}
