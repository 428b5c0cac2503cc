//! The comparison's report: its findings, generated from the rows, and its claims.

use dsgrid_fusion::trackers::TrackerKind;

use crate::output::{f, Claim, ExperimentReport, OutDir};
use crate::verdict::Effect;

use super::cases::*;
use super::rows::*;
use super::tables::*;
use crate::drive::tracking::*;

/// "0.90 s (never in 3 of 30 runs)" or "never in 30 of 30 runs".
pub fn convergence_text(r: &Row) -> String {
    let m = r.median_converged();
    let never = r.never();
    match (m.is_finite(), never) {
        (true, 0) => format!("{m:.2} s"),
        (true, n) => format!("{m:.2} s, never in {n} of {} runs", r.runs),
        (false, n) => format!("never in {n} of {} runs", r.runs),
    }
}

/// What a variant changes against `base` in runs converged: "more runs converge" or "no
/// more runs converge" beyond [`CLAIM_MARGIN`] of the runs, "fewer" the other way.
pub(super) fn effect_of(base: &Row, variant: &Row) -> &'static str {
    let share = |r: &Row| (r.runs - r.never()) as f64 / r.runs.max(1) as f64;
    let d = share(variant) - share(base);
    if d >= CLAIM_MARGIN {
        "more runs converge: it is part of what the car lacks"
    } else if d <= -CLAIM_MARGIN {
        "fewer runs converge"
    } else {
        "no more runs converge: it is not what the car lacks"
    }
}

/// The answer to the thesis's question, from the numbers.
pub(super) fn answer(rows: &[Row], mahalanobis: f64) -> Option<String> {
    let car = |t| row(rows, "step_car", t);
    let bx = |t| row(rows, "step_box", t);
    let (h, cp, d) = (car("hbof")?, car("hbof_cp")?, car("dogm")?);
    let (bh, bd) = (bx("hbof")?, bx("dogm")?);
    let (ph, pd) = (
        row(rows, "pedestrians", "hbof")?,
        row(rows, "pedestrians", "dogm")?,
    );
    let (h4, h2) = (car("hbof_4n")?, car("hbof_2a")?);
    let (mh, m2, md) = (
        row(rows, "moving_box", "hbof")?,
        row(rows, "moving_box", "hbof_2a")?,
        row(rows, "moving_box", "dogm")?,
    );
    let recall = |r: &Row| r.counts.scores().1;
    let lag = |r: &Row| r.lag.map_or("—".to_string(), |l| format!("{l:.2} s"));
    Some(format!(
        "The thesis asks (§5.4) whether the DS fusion method makes a difference to tracking's converging delay on objects that cover a big connected area. On the 4.5 × 1.8 m object stepping to 5 m/s the median convergence below {CONVERGED_MPS} m/s (over the runs converged within {CONVERGED_WITHIN_S} s of the step, staying so) is {} for the HBOF, {} with cross-punishment and {} for the DS-DOGM; on the 0.5 m box {} and {}. What the HBOF lacks on the car: with 4 × N particles it converges {} ({}), with twice the acceleration noise {} ({}). One second after the step the velocity hypotheses on the car still spread {:.2} m/s (HBOF) and {:.2} m/s (DS-DOGM), {:.1}× and {:.1}× their spread on the box ({:.2} and {:.2} m/s). Both are what a tracker that refutes a velocity only where it carries mass into cells measured free should show: inside a big connected area a wrong velocity keeps landing on occupied cells, so the hypotheses of the cells that were static when the step began are not weeded out but must drift to the new speed through the motion model's noise. The moving box's estimate lags its sine by {} (HBOF), {} with twice the acceleration noise and {} (DS-DOGM). Under the one labelling rule (Mahalanobis distance ≥ {}) on the pedestrians (0.75 m/s) the DS-DOGM's dynamic-cell recall is {:.3} against the HBOF's {:.3}.",
        convergence_text(h),
        convergence_text(cp),
        convergence_text(d),
        convergence_text(bh),
        convergence_text(bd),
        convergence_text(h4),
        effect_of(h, h4),
        convergence_text(h2),
        effect_of(h, h2),
        h.spread_1s,
        d.spread_1s,
        h.spread_1s / bh.spread_1s,
        d.spread_1s / bd.spread_1s,
        bh.spread_1s,
        bd.spread_1s,
        lag(mh),
        lag(m2),
        lag(md),
        f(mahalanobis, 1),
        recall(pd),
        recall(ph),
    ))
}

/// The scores against what the sensor saw and per object, from their numbers.
pub(super) fn seen_text(rows: &[Row], label: &dsgrid_fusion::label::LabelRule) -> Option<String> {
    use super::score_tables::{delay_median, velocity_rmse};
    let r = |t| row(rows, "traffic", t);
    let (h, d, dp) = (r("hbof")?, r("dogm")?, r("dogm_paper")?);
    let pct = |x: &Row| format!("{:.3} %", 100.0 * x.scores.static_dynamic_share());
    let secs = |v: f64| {
        if v.is_finite() {
            format!("{v:.2} s")
        } else {
            "never (over half not detected)".to_string()
        }
    };
    let steps = |t: &str| {
        ["step_box", "step_car", "step_car_fast"]
            .iter()
            .filter_map(|c| row(rows, c, t))
            .map(|x| {
                format!(
                    "{} {} of {} within {} s (its object's velocity: {})",
                    x.case,
                    x.converged(),
                    x.runs,
                    f(x.within_s, 2),
                    x.object_converged()
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    Some(format!(
        "Against what the sensor saw, on the traffic drive, under one labelling rule (moving mass ≥ {}, Mahalanobis distance ≥ {}, speed ≥ {} m/s): of the structure cell-frames the DS map measured in the last second ({:.1} % of all structure cell-frames were never observed and are not counted), the HBOF calls {} dynamic, the DS-DOGM {} ({} without its static layer). Average precision of the dynamic cells against the movers' visible footprints over the mass threshold: HBOF {:.3}, DS-DOGM {:.3}; F1 at the configured threshold {:.3} and {:.3}. As objects: median detection delay {} (HBOF) and {} (DS-DOGM), car velocity RMSE after detection {:.2} and {:.2} m/s, false moving objects per frame {:.2} and {:.2}. Step runs converged within {CONVERGED_WITHIN_S} s of the step, or a second before a shorter run's end (the pooled velocity of the hypotheses on the footprint below {CONVERGED_MPS} m/s error to the run's end; in brackets the object found) — HBOF: {}; DS-DOGM: {}. Tables: traffic_scores.csv, objects.csv, precision_recall.csv, step_convergence.csv.",
        label.min_moving_mass,
        label.min_mahalanobis,
        label.min_speed_mps,
        100.0 * h.scores.never_observed_share(),
        pct(h),
        pct(d),
        pct(dp),
        h.scores.average_precision(0),
        d.scores.average_precision(0),
        h.scores.f1(0, label.min_moving_mass),
        d.scores.f1(0, label.min_moving_mass),
        secs(delay_median(&h.scores, None)),
        secs(delay_median(&d.scores, None)),
        velocity_rmse(&h.scores, Some("car")),
        velocity_rmse(&d.scores, Some("car")),
        h.scores.false_objects_per_frame(),
        d.scores.false_objects_per_frame(),
        steps("hbof"),
        steps("dogm"),
    ))
}

/// What the static layer does to the DS-DOGM's static cells called dynamic: `ratio`, their
/// share with the layer over the share without it.
pub(super) fn layer_verdict(ratio: f64) -> String {
    if ratio < 1.0 {
        format!(
            "the static layer removes {:.1} % of it",
            100.0 * (1.0 - ratio)
        )
    } else {
        format!("the static layer removes none of it ({ratio:.2} × the share without)")
    }
}

pub(super) fn traffic_text(rows: &[Row], per_cell: f64) -> Option<String> {
    let r = |t| row(rows, "traffic", t);
    let (h, cp, d, dp) = (r("hbof")?, r("hbof_cp")?, r("dogm")?, r("dogm_paper")?);
    let share = |x: &Row| {
        format!(
            "{:.2} % ({} of {} cell-frames)",
            100.0 * x.counts.static_share(),
            x.counts.static_fp,
            x.counts.static_cells
        )
    };
    let direction = |x: &Row| {
        format!(
            "{:.0} % within 45° of the heading, mean speed {:.1} m/s; a cell the DS map first read within the last {YOUNG_FRAMES} frames is {:.1} × as likely to be called dynamic as structure at large",
            100.0 * x.counts.static_along_share(),
            x.counts.static_mean_speed(),
            x.counts.static_young_ratio()
        )
    };
    let ratio = d.counts.static_share() / dp.counts.static_share();
    Some(format!(
        "Driving 10 m/s through traffic on a grid that follows the vehicle (axis-aligned, whole cells): of the cells under static structure — parked cars, house fronts, poles — the HBOF lists {} as dynamic, with cross-punishment {}, the DS-DOGM {}. The static cells listed as dynamic move, by their estimate, {} (HBOF) and {} (DS-DOGM), where a quarter would point within 45° of the heading if the directions were uniform. Its window holds {:.3} particles per cell at N. Without its static layer (the paper's filter, whose particles carry the static mass too) the DS-DOGM lists {} ({:.3} × that share with the layer: {}), with dynamic-cell F1 {:.3} against {:.3}. At the end of the drive {:.1} % of the DS map's OCC cells lie within one cell of an object (static or moving) where the analytic truth has it. Velocity RMSE over the six movers from 1 s on: HBOF {:.2} m/s, DS-DOGM {:.2} m/s; dynamic-cell F1 {:.3} and {:.3}.",
        share(h),
        share(cp),
        share(d),
        direction(h),
        direction(d),
        per_cell,
        share(dp),
        ratio,
        layer_verdict(ratio),
        dp.counts.scores().2,
        d.counts.scores().2,
        100.0 * h.map_precision,
        h.rmse,
        d.rmse,
        h.counts.scores().2,
        d.counts.scores().2,
    ))
}

/// The thesis's question as one verdict: "the DS-DOGM converges on a car-sized object in
/// more runs than the HBOF" — per run (the runs are paired: one simulation for both) the
/// difference of the two trackers' outcomes, 1 where the object it found converged within
/// the case's bound ([`Row::within_s`], [`CONVERGED_WITHIN_S`]) of the 5 m/s step and stayed so to the run's end, 0 where not; the
/// mean over the runs against a margin of a tenth of the runs. The thesis's own estimate
/// (the pooled hypotheses on the true footprint) is given beside it.
pub(super) fn claim(rows: &[Row]) -> Option<Claim> {
    let (h, d) = (
        row(rows, "step_car", "hbof")?,
        row(rows, "step_car", "dogm")?,
    );
    if h.scores.movers.is_empty() || h.scores.movers.len() != d.scores.movers.len() {
        return None;
    }
    let ok = |m: &super::scores::MoverScore| f64::from(u8::from(m.converged_by(h.within_s)));
    let diffs: Vec<f64> = h
        .scores
        .movers
        .iter()
        .zip(&d.scores.movers)
        .map(|(a, b)| ok(b) - ok(a))
        .collect();
    let effect = Effect::over_seeds(&diffs, CLAIM_MARGIN);
    Some(Claim {
        claim: format!("on a big connected area the DS method changes the converging delay: the DS-DOGM's object converges on a 4.5 × 1.8 m object within {} s of a 5 m/s step in more runs than the HBOF's", f(h.within_s, 1)),
        figure: "§5.4".into(),
        measured: format!(
            "the object found converged (velocity within {CONVERGED_MPS} m/s to the run's end, a second after the bound) in {} (HBOF) and {} (DS-DOGM) of {} paired runs; by the thesis's pooled footprint estimate in {} and {}; paired share of runs, DS-DOGM − HBOF: {} (dynamic_comparison/step_convergence.csv)",
            h.object_converged(),
            d.object_converged(),
            diffs.len(),
            h.converged(),
            d.converged(),
            effect.describe("", 2)
        ),
        verdict: effect.verdict(), effects: vec![(
            "DS-DOGM − HBOF, objects converged, share of paired runs".into(),
            effect,
        )],
    })
}

/// The thesis's question asked of the objects found: on the 4.5 × 1.8 m object stepping to
/// 5 m/s, does the DS-DOGM find it (its object's velocity within max(1 m/s, 30 %) of the
/// truth) sooner than the HBOF? Paired per run (one simulation for both), a run's delay
/// counted as its end where never detected; margin one frame.
pub(super) fn detection_claim(rows: &[Row]) -> Option<Claim> {
    let (h, d) = (
        row(rows, "step_car", "hbof")?,
        row(rows, "step_car", "dogm")?,
    );
    let end = |r: &Row| r.convergence.iter().map(|c| c.0).fold(0.0f64, f64::max);
    let delay = |r: &Row| -> Vec<f64> {
        let cap = end(r);
        r.scores
            .movers
            .iter()
            .map(|m| m.delay().unwrap_or(f64::INFINITY).min(cap))
            .collect()
    };
    let (dh, dd) = (delay(h), delay(d));
    if dh.is_empty() || dh.len() != dd.len() {
        return None;
    }
    let diffs: Vec<f64> = dh.iter().zip(&dd).map(|(a, b)| a - b).collect();
    let frame = 0.1;
    let effect = Effect::over_seeds(&diffs, frame);
    let median = |v: &[f64]| quantile(v, 0.5);
    Some(Claim {
        claim: "on a big connected area the DS method finds the moving object sooner: the DS-DOGM detects a 4.5 × 1.8 m object stepping to 5 m/s (its object's velocity within 1 m/s or 30 %) sooner than the HBOF".into(),
        figure: "§5.4".into(),
        measured: format!(
            "median detection delay HBOF {:.2} s, DS-DOGM {:.2} s over {} paired runs (a margin of one frame); HBOF − DS-DOGM: {} (dynamic_comparison/objects.csv)",
            median(&dh),
            median(&dd),
            dh.len(),
            effect.describe("s", 2)
        ),
        verdict: effect.verdict(), effects: vec![(
            "HBOF − DS-DOGM, detection delay, s".into(),
            effect,
        )],
    })
}

pub(super) fn report(
    out: &OutDir,
    cases: &[Case],
    rows: &[Row],
    tc: &TrackingConfig,
) -> ExperimentReport {
    let mut headline = Vec::new();
    let main = ["hbof", "hbof_cp", "dogm"];
    for (id, label) in TRACKERS.into_iter().filter(|(id, _)| main.contains(id)) {
        if let Some(r) = row(rows, "step_car", id) {
            headline.push((
                format!("{label}: car 5 m/s step convergence"),
                convergence_text(r),
            ));
        }
        if let Some(r) = row(rows, "moving_box", id) {
            headline.push((
                format!("{label}: moving box RMSE, m/s / lag, s"),
                format!(
                    "{} / {}",
                    f(r.rmse, 3),
                    r.lag.map_or("—".to_string(), |l| f(l, 2))
                ),
            ));
        }
        if let Some(r) = row(rows, "pedestrians", id) {
            headline.push((
                format!("{label}: pedestrians dynamic-cell F1"),
                f(r.counts.scores().2, 3),
            ));
        }
    }
    let mut notes = vec![format!(
        "The trackers at N = {} particles (the DS-DOGM with {} births per cycle; the HBOF variants at 4 × N and at 2 × σ_a and the DS-DOGM without its static layer test the explanations), on one simulation and grid per run; step cases {} runs each. Cases: {}. Per case and tracker: dynamic_comparison/comparison.csv; per run: convergence.csv.",
        tc.hbof.particles,
        tc.dogm.newborn_particles,
        cases.iter().find(|c| c.step).map_or(0, |c| c.runs),
        cases
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{} {}", i + 1, c.label))
            .collect::<Vec<_>>()
            .join("; ")
    )];
    notes.extend(answer(rows, tc.label.min_mahalanobis));
    let traffic_cells = cases
        .iter()
        .find(|c| c.id == "traffic")
        .map_or(0, |c| c.grid.geometry.len());
    notes.extend(traffic_text(
        rows,
        tc.hbof.particles as f64 / traffic_cells.max(1) as f64,
    ));
    notes.extend(seen_text(rows, &tc.label));
    let fig = |stem: &str, what: &str| {
        out.figure(
            stem,
            "§5.4",
            &format!("{what}, per case (x) and tracker (series)."),
        )
    };
    ExperimentReport {
        id: out.id.clone(),
        title: format!(
            "Dynamic trackers compared: {} against {}",
            TrackerKind::Hbof.title(),
            TrackerKind::Dogm.title()
        ),
        figures: vec![
            fig("rmse", "Velocity RMSE from 1 s on"),
            fig("lag", "Lag of the estimate behind the truth"),
            fig(
                "convergence",
                &format!(
                    "Median convergence time after the step, over the runs converged within each case's bound ({})",
                    cases
                        .iter()
                        .filter(|c| c.step)
                        .map(|c| format!("{} {} s", c.id, f(c.within_s, 2)))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
            fig("f1", "Dynamic-cell F1 against the movers' footprints"),
            fig("nees", "Mean NEES of the pooled velocity"),
            fig("cycle", "Mean tracker cycle"),
            out.figure("converged", "§5.4", &converged_caption(cases, rows)),
        ],
        headline,
        notes,
        claims: claim(rows)
            .into_iter()
            .chain(detection_claim(rows))
            .collect(),
        skipped: None,
    }
}

/// The caption of `converged.png`: per step case the HBOF's and the DS-DOGM's counts of runs
/// converged within the case's bound, pooled estimate (object found), as `convergence.csv`
/// has them.
pub(super) fn converged_caption(cases: &[Case], rows: &[Row]) -> String {
    let per_case: Vec<String> = cases
        .iter()
        .filter(|c| c.step)
        .map(|c| {
            let counts = |t: &str| {
                super::tables::row(rows, c.id, t).map_or("—".to_string(), |r| {
                    format!("{} ({}) of {}", r.converged(), r.object_converged(), r.runs)
                })
            };
            format!(
                "{} (within {} s): HBOF {}, DS-DOGM {}",
                c.id,
                f(c.within_s, 2),
                counts("hbof"),
                counts("dogm")
            )
        })
        .collect();
    format!(
        "Step runs converged within each case's bound, per tracker: the pooled estimate (top) and the object found (bottom), the counts the convergence claim rests on — {}.",
        per_case.join("; ")
    )
}
