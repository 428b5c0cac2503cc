//! `dsgrid fit-errors`: the error model fitted to the real captures, as RON and a report.

use std::path::Path;

use dsgrid_sim::scenario::Vlp16;
use dsgrid_sim::Scenario;

use super::statistics::*;
use crate::output::f;
use crate::EvalError;

/// The fit: per fitted parameter, (name, value simulated, fitted value) with `sensor` the
/// sensor simulated.
pub fn fit(table: &[Row], sensor: &Vlp16) -> Vec<(&'static str, f64, f64)> {
    FITTED
        .iter()
        .filter_map(|p| {
            let row = table.iter().find(|r| r.statistic.name == p.statistic)?;
            let (_, _, real) = row.real?;
            let sim = row.errors.iter().sum::<f64>() / row.errors.len().max(1) as f64;
            let d = (p.get)(sensor);
            (sim > 0.0).then(|| (p.name, d, d * real / sim))
        })
        .collect()
}

/// The fit as a sensor's fields in a scenario file: `range_noise_std` and its `errors:`
/// entry (the fitted fields; the others keep their defaults).
pub fn fit_ron(fit: &[(&str, f64, f64)]) -> String {
    let value = |(name, _, v): &(&str, f64, f64)| format!("{name}: {}", f(*v, 5));
    let base: Vec<String> = fit
        .iter()
        .filter(|p| p.0 == "range_noise_std")
        .map(value)
        .collect();
    let fields: Vec<String> = fit
        .iter()
        .filter(|p| p.0 != "range_noise_std")
        .map(value)
        .collect();
    format!(
        "{}, errors: Some(({}))\n",
        base.join(", "),
        fields.join(", ")
    )
}

/// `dsgrid fit-errors`: the comparison and the fit as text — a table of every statistic
/// (real range, simulated mean over the seeds, verdict) and the fitted fields.
pub fn fit_report(room: &Scenario, dir: &Path) -> Result<String, EvalError> {
    let m = run(room, dir)?;
    let table = rows(&m);
    let mut text = String::new();
    for r in &m.real {
        text.push_str(&format!(
            "# {}: {} Hz, {}\n",
            r.name,
            r.hz,
            r.stats
                .as_ref()
                .map_or("too few revolutions".to_string(), |s| format!(
                    "{} whole revolutions",
                    s.revolutions
                ))
        ));
    }
    text.push_str(&format!(
        "{:34} {:>11} {:>11} {:>11}  verdict\n",
        "statistic", "real_lo", "real_hi", "simulated"
    ));
    for row in &table {
        let mean = row.errors.iter().sum::<f64>() / row.errors.len().max(1) as f64;
        let (lo, hi) = row.real.map_or((f64::NAN, f64::NAN), |r| (r.0, r.1));
        let verdict = verdicts(row).map_or("—", |v| v.0.verdict().as_str());
        text.push_str(&format!(
            "{:34} {lo:>11.5} {hi:>11.5} {mean:>11.5}  {verdict}\n",
            row.statistic.name
        ));
    }
    let fitted = fit(&table, &room.sensors[0]);
    for (n, d, v) in &fitted {
        text.push_str(&format!(
            "# fit {n}: {} -> {} (x{})\n",
            f(*d, 5),
            f(*v, 5),
            f(v / d, 3)
        ));
    }
    text.push_str(&fit_ron(&fitted));
    Ok(text)
}
