//! The tables of the scores against what the sensor saw and per object:
//! `traffic_scores.csv`, `objects.csv`, `precision_recall.csv` and `step_convergence.csv`.

use crate::output::{f, OutDir};
use crate::EvalError;

use super::rows::*;
use super::scores::*;
#[cfg(doc)]
use crate::drive::tracking::run_convergence;

/// Written with `d` digits, blank where not finite ("inf" for +∞).
fn num(v: f64, d: usize) -> String {
    if v.is_finite() {
        f(v, d)
    } else if v == f64::INFINITY {
        "inf".into()
    } else {
        String::new()
    }
}

/// Median detection delay over the seen movers of `class` (all when None), s: infinite
/// when more than half were never detected; NaN without any seen.
pub fn delay_median(s: &Scores, class: Option<&str>) -> f64 {
    let d: Vec<f64> = s.movers_of(class).filter_map(MoverScore::delay).collect();
    if d.is_empty() {
        return f64::NAN;
    }
    let mut d = d;
    d.sort_by(f64::total_cmp);
    let n = d.len();
    // Infinite where a middle one was never detected.
    if n % 2 == 1 {
        d[n / 2]
    } else {
        0.5 * (d[n / 2 - 1] + d[n / 2])
    }
}

/// RMS of the velocity errors after detection of the movers of `class`, m/s (NaN without).
pub fn velocity_rmse(s: &Scores, class: Option<&str>) -> f64 {
    crate::drive::tracking::rms(s.movers_of(class).flat_map(|m| m.errors.iter().copied()))
}

/// Writes the four tables.
pub(super) fn write_score_tables(out: &OutDir, rows: &[Row], tau: f64) -> Result<(), EvalError> {
    write_traffic(out, rows, tau)?;
    write_objects(out, rows)?;
    write_precision_recall(out, rows)?;
    write_steps(out, rows)
}

/// `traffic_scores.csv`: one row per tracker on the traffic drive.
fn write_traffic(out: &OutDir, rows: &[Row], tau: f64) -> Result<(), EvalError> {
    let traffic: Vec<Vec<String>> = rows
        .iter()
        .filter(|r| r.case == "traffic")
        .map(|r| {
            let s = &r.scores;
            vec![
                r.tracker.to_string(),
                num(100.0 * s.static_dynamic_share(), 4),
                num(100.0 * s.never_observed_share(), 2),
                num(s.average_precision(0), 4),
                num(s.f1(0, tau), 4),
                num(delay_median(s, None), 2),
                num(velocity_rmse(s, Some("car")), 3),
                num(s.false_objects_per_frame(), 3),
                s.movers_of(None)
                    .filter(|m| m.delay().is_some())
                    .count()
                    .to_string(),
                s.movers_of(None)
                    .filter(|m| m.detected.is_some())
                    .count()
                    .to_string(),
                s.structure_observed.to_string(),
                s.static_dynamic.to_string(),
                s.visible.to_string(),
                s.footprint.to_string(),
            ]
        })
        .collect();
    out.csv(
        "traffic_scores.csv",
        &[
            "tracker",
            "static_dynamic_pct",
            "never_observed_pct",
            "average_precision_visible",
            "f1_visible",
            "detection_delay_median_s",
            "car_velocity_rmse_mps",
            "false_moving_objects_per_frame",
            "movers_seen",
            "movers_detected",
            "observed_structure_cell_frames",
            "static_dynamic_cell_frames",
            "visible_footprint_cell_frames",
            "footprint_cell_frames",
        ],
        &traffic,
    )
}

/// `objects.csv`: per case, tracker and class of mover.
fn write_objects(out: &OutDir, rows: &[Row]) -> Result<(), EvalError> {
    let mut objects = Vec::new();
    for r in rows {
        let mut classes: Vec<&str> = r.scores.movers.iter().map(|m| m.class).collect();
        classes.sort_unstable();
        classes.dedup();
        for class in classes {
            let s = &r.scores;
            let seen: Vec<&MoverScore> = s
                .movers_of(Some(class))
                .filter(|m| m.delay().is_some())
                .collect();
            let within2 = seen
                .iter()
                .filter(|m| m.delay().is_some_and(|d| d <= 2.0))
                .count();
            objects.push(vec![
                r.case.to_string(),
                r.tracker.to_string(),
                class.to_string(),
                seen.len().to_string(),
                seen.iter()
                    .filter(|m| m.detected.is_some())
                    .count()
                    .to_string(),
                within2.to_string(),
                num(delay_median(s, Some(class)), 2),
                num(velocity_rmse(s, Some(class)), 3),
                num(s.false_objects_per_frame(), 3),
            ]);
        }
    }
    out.csv(
        "objects.csv",
        &[
            "case",
            "tracker",
            "class",
            "movers_seen",
            "detected",
            "detected_within_2s",
            "detection_delay_median_s",
            "velocity_rmse_after_detection_mps",
            "false_moving_objects_per_frame",
        ],
        &objects,
    )
}

/// `precision_recall.csv`: each tracker's curve over τ, per rule.
fn write_precision_recall(out: &OutDir, rows: &[Row]) -> Result<(), EvalError> {
    let mut pr = Vec::new();
    for r in rows {
        let labels = std::iter::once(String::from("configured"))
            .chain(RULE_VARIANTS.iter().map(|&(d, v)| rule_label(d, v)));
        for (k, label) in labels.enumerate() {
            for j in (0..BINS).step_by(5) {
                let (p, rc) = r.scores.at(k, j);
                pr.push(vec![
                    r.case.to_string(),
                    r.tracker.to_string(),
                    label.clone(),
                    f(j as f64 / BINS as f64, 2),
                    num(p, 4),
                    num(rc, 4),
                ]);
            }
        }
    }
    out.csv(
        "precision_recall.csv",
        &["case", "tracker", "rule", "tau", "precision", "recall"],
        &pr,
    )
}

/// `step_convergence.csv`: per tracker and step object, the runs converged within
/// `within_s` of the step ([`Row::within_s`]) and staying so to the run's end — by
/// the pooled velocity of the hypotheses on the footprint ([`run_convergence`], the
/// thesis's estimate) and by the velocity of the object found ([`Row::object_converged`]).
fn write_steps(out: &OutDir, rows: &[Row]) -> Result<(), EvalError> {
    let steps: Vec<Vec<String>> = rows
        .iter()
        .filter(|r| !r.convergence.is_empty())
        .map(|r| {
            vec![
                r.tracker.to_string(),
                r.case.to_string(),
                r.runs.to_string(),
                r.converged().to_string(),
                r.object_converged().to_string(),
                f(r.within_s, 2),
            ]
        })
        .collect();
    out.csv(
        "step_convergence.csv",
        &[
            "tracker",
            "object",
            "runs",
            "converged_runs",
            "object_converged_runs",
            "within_s",
        ],
        &steps,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen(delay: Option<f64>, errors: Vec<f64>) -> MoverScore {
        MoverScore {
            class: "car",
            first_visible: Some(1.0),
            detected: delay.map(|d| 1.0 + d),
            errors,
            last_off: None,
        }
    }

    /// The median counts the undetected as never: infinite once they are the middle; the
    /// never-seen are left out; the RMSE pools the errors after detection.
    #[test]
    fn the_delay_median_counts_the_undetected_as_never() {
        let mut s = Scores {
            movers: vec![
                seen(Some(0.5), vec![3.0]),
                seen(Some(1.5), vec![4.0]),
                seen(None, Vec::new()),
                MoverScore::default(),
            ],
            ..Scores::default()
        };
        assert!((delay_median(&s, None) - 1.5).abs() < 1e-12);
        s.movers.push(seen(None, Vec::new()));
        assert_eq!(delay_median(&s, Some("car")), f64::INFINITY);
        assert!(delay_median(&s, Some("truck")).is_nan());
        assert!((velocity_rmse(&s, Some("car")) - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(num(f64::INFINITY, 2), "inf");
        assert_eq!(num(f64::NAN, 2), "");
    }
}
