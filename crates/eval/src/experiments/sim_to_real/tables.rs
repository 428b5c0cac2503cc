//! The comparison's tables.

use super::fitting::*;
use super::statistics::*;
use crate::output::f;
use crate::verdict::Effect;
use crate::EvalError;

/// "name 1.23 vs real 2.00–3.00 (effect …)".
pub(super) fn describe(row: &Row, e: &Effect) -> String {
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

pub(super) fn write_tables(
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
