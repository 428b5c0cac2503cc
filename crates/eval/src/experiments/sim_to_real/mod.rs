//! `sim_to_real` — do simulated scans have a real VLP-16's errors? The statistics of
//! [`crate::sensor_stats`] on the real VLP-16 captures of `../shared/real` (or the folder
//! `DSGRID_REAL_DATA` names; skipped with a notice where absent) against the same statistics
//! of the bundled room `sim_to_real` simulated at each capture's rotation rate, with the
//! sensor's error model on (the defaults, three seeds) and as dsgrid simulated it before the
//! model (white noise of 15 mm, 0.4 m minimum range, no error model; the same seeds). Both go the
//! same way: packets in a pcap, read back by dsgrid's reader.
//!
//! Each statistic has a *tolerance*, a factor k: the simulated value agrees when it lies in
//! the real captures' range [lo, hi] widened to [lo / k, k · hi]. The effect is
//! ln k − d, d the log-distance outside the range (0 inside), over the seeds against a
//! margin of ln 1.1 (10 %); a value of zero where the real one is not is infinitely far. A
//! correlation has an absolute tolerance t instead ([lo − t, hi + t], margin t / 4).
//!
//! The fit: for the parameters that scale a statistic, the default times the real median
//! over the simulated mean (`fit.csv`, and the `errors:` block in `fitted_errors.ron`) — the
//! defaults of [`dsgrid_sim::sensor_errors::SensorErrors`] are a fixed point of it, up to
//! the rounding of a default. `dsgrid fit-errors` prints the same fit.

mod fitting;
mod statistics;
mod tables;

use super::{Context, Experiment};
use crate::output::{f, Claim, ExperimentReport};
use crate::verdict::Verdict;
use crate::EvalError;
pub use fitting::*;
pub use statistics::*;
use tables::*;

fn sim_to_real_experiment(ctx: &Context<'_>) -> Result<ExperimentReport, EvalError> {
    let out = &ctx.out;
    let mut report = ExperimentReport {
        id: out.id.clone(),
        title: "Simulated errors against real VLP-16 captures".into(),
        ..ExperimentReport::default()
    };
    let Some(dir) = crate::drive::recording::shared_captures() else {
        report.skipped = Some(crate::drive::recording::absent_notice(&out.id));
        report
            .headline
            .push(("captures".into(), "absent: skipped".into()));
        return Ok(report);
    };
    (ctx.progress)("sim_to_real", 0, 1);
    let room = ctx.scenario("sim_to_real")?;
    let m = run(&room, &dir)?;
    let table = rows(&m);
    let fitted = fit(&table, &room.sensors[0]);
    write_tables(out, &m, &table, &fitted)?;
    let (mut after_ok, mut before_ok, mut decided) = (Vec::new(), Vec::new(), Vec::new());
    let (mut after_parts, mut before_parts) = (Vec::new(), Vec::new());
    let mut differs = Vec::new();
    for row in &table {
        if let Some((a, b)) = verdicts(row) {
            decided.push(row.statistic.name);
            after_parts.push(a.verdict());
            before_parts.push(b.verdict());
            if a.verdict() == Verdict::Holds {
                after_ok.push(row.statistic.name);
            } else {
                differs.push(describe(row, &a));
            }
            if b.verdict() == Verdict::Holds {
                before_ok.push(row.statistic.name);
            }
        }
    }
    report.headline = vec![
        (
            "real captures measured".into(),
            m.real
                .iter()
                .map(|r| {
                    format!(
                        "{} ({} Hz{})",
                        r.name,
                        r.hz,
                        if r.stats.is_some() {
                            ""
                        } else {
                            ", too few revolutions"
                        }
                    )
                })
                .collect::<Vec<_>>()
                .join(", "),
        ),
        (
            "statistics within tolerance: error model / before".into(),
            format!(
                "{} / {} of {}",
                after_ok.len(),
                before_ok.len(),
                decided.len()
            ),
        ),
        (
            "the fit against the defaults (largest departure)".into(),
            fitted
                .iter()
                .max_by(|a, b| (a.2 / a.1 - 1.0).abs().total_cmp(&(b.2 / b.1 - 1.0).abs()))
                .map_or("—".into(), |(n, d, v)| {
                    format!(
                        "{n}: {} fitted, {} default (×{})",
                        f(*v, 5),
                        f(*d, 5),
                        f(v / d, 3)
                    )
                }),
        ),
    ];
    report.claims.push(Claim {
        claim: "With the error model on (the defaults), every statistic of a simulated scan falls within the real VLP-16 captures' range widened by its tolerance".into(),
        figure: "—".into(),
        measured: format!(
            "{} of {} within over {} seeds; still different: {}",
            after_ok.len(),
            decided.len(),
            SEEDS.len(),
            if differs.is_empty() { "none".into() } else { differs.join("; ") }
        ),
        verdict: Verdict::all(&after_parts), effects: Vec::new(), });
    report.claims.push(Claim {
        claim: "Without it (white noise of 15 mm, as before), every statistic falls within the real range".into(),
        figure: "—".into(),
        measured: format!("{} of {} within: {}", before_ok.len(), decided.len(), before_ok.join(", ")),
        verdict: Verdict::all(&before_parts), effects: Vec::new(), });
    report.notes.push(
        "Each capture compared with the room `sim_to_real` simulated at its rotation rate for as many whole revolutions (8 to 50), read back from pcap by dsgrid's reader; tolerances and values in sim_to_real.csv, the fit in fit.csv and fitted_errors.ron."
            .into(),
    );
    report.notes.push(
        "Not compared: the floor's residual at grazing incidence and the intensity's correlation with cos θ (both need the scene's normals, which a real capture does not carry)."
            .into(),
    );
    Ok(report)
}

inventory::submit! {
    Experiment {
        id: "sim_to_real",
        title: "Simulated errors against real VLP-16 captures",
        thesis: "—",
        runs: "the room sim_to_real at each real capture's rate, with and without the error model, against the captures' statistics",
        order: 66,
        run: sim_to_real_experiment,
    }
}
