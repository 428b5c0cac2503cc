//! The measured run-to-run spread of the claims decided on one run.
//!
//! A claim measured on one simulated run (the roll in a turn, the urban drive, the heading
//! error, the moving box) decides against a fixed margin. That is honest only where the
//! effect's spread over seeds is far below its distance from the margin: then another seed
//! gives the same verdict. `scripts/seed_spread.py` measures it — the experiments rerun with
//! every bundled scenario's seed + 0 … 4 (`reproduce --seed-offset K`), each single-run
//! effect's mean and standard deviation over those runs, and how many standard deviations the
//! nearer margin (±margin) is from the mean — into `tests/data/seed_spread.csv`, which this
//! module bundles. The claims quote it ([`describe`]); a test fails where a margin sits within
//! [`FAR`] standard deviations of the mean (the claim must then be decided over seeds), and
//! the quick run's test fails where a single-run effect has no row.

use dsgrid_sim::export::csv_fields as fields;

/// How many standard deviations of the run-to-run spread a fixed margin must be from the
/// effect's mean.
pub const FAR: f64 = 3.0;

/// The bundled measurement.
const TABLE: &str = include_str!("../../../tests/data/seed_spread.csv");

/// One single-run effect's spread over seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Spread {
    /// The experiment.
    pub experiment: String,
    /// The effect's name in `claims.csv` (`part`).
    pub part: String,
    /// Runs it was measured over.
    pub seeds: usize,
    /// The margin.
    pub margin: f64,
    /// Mean effect.
    pub mean: f64,
    /// Standard deviation over the runs.
    pub std: f64,
    /// Distance of the nearer margin from the mean, in standard deviations (∞ without spread).
    pub margin_distance_std: f64,
}

/// Every row of the bundled table.
pub fn all() -> Vec<Spread> {
    parse(TABLE)
}

fn parse(text: &str) -> Vec<Spread> {
    let mut lines = text.lines();
    let header = lines.next().map(fields).unwrap_or_default();
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(e), Some(p), Some(n), Some(m), Some(mean), Some(std), Some(d)) = (
        col("experiment"),
        col("part"),
        col("seeds"),
        col("margin"),
        col("mean"),
        col("std"),
        col("margin_distance_std"),
    ) else {
        return Vec::new();
    };
    lines
        .map(fields)
        .filter_map(|r| {
            let num = |i: usize| r.get(i).and_then(|v| v.parse::<f64>().ok());
            Some(Spread {
                experiment: r.get(e)?.clone(),
                part: r.get(p)?.clone(),
                seeds: r.get(n)?.parse().ok()?,
                margin: num(m)?,
                mean: num(mean)?,
                std: num(std)?,
                margin_distance_std: num(d)?,
            })
        })
        .collect()
}

/// The measured spread of `experiment`'s effect `part`.
pub fn of(experiment: &str, part: &str) -> Option<Spread> {
    all()
        .into_iter()
        .find(|s| s.experiment == experiment && s.part == part)
}

/// The spread in words for a claim's text: "over 5 seeds 0.61 ± 0.02 (mean ± std), the
/// margin 14 std away" — or that it was not measured.
pub fn describe(experiment: &str, part: &str) -> String {
    match of(experiment, part) {
        Some(s) => format!(
            "run-to-run spread of {part} over {} seeds {} ± {} (mean ± std), the margin {} std from the mean (tests/data/seed_spread.csv)",
            s.seeds,
            crate::output::sig(s.mean),
            crate::output::sig(s.std),
            if s.margin_distance_std.is_infinite() {
                "∞".to_string()
            } else {
                crate::output::sig(s.margin_distance_std)
            }
        ),
        None => format!("run-to-run spread of {part}: not measured"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_fixed_margin_is_far_from_its_effect_over_seeds() {
        let rows = all();
        assert!(rows.len() >= 6, "{rows:?}");
        for s in &rows {
            assert!(s.seeds >= 5, "{s:?}");
            assert!(
                s.margin_distance_std >= FAR,
                "{} / {}: the margin is {} std from the mean over {} seeds: decide it over seeds",
                s.experiment,
                s.part,
                s.margin_distance_std,
                s.seeds
            );
            // The distance is the table's own arithmetic.
            let d = (s.mean - s.margin).abs().min((s.mean + s.margin).abs());
            if s.std > 0.0 {
                assert!((d / s.std - s.margin_distance_std).abs() <= 0.01 * s.margin_distance_std);
            }
        }
    }

    #[test]
    fn rows_parse_with_quoted_fields() {
        let t = "experiment,claim,part,seeds,margin,mean,std,min,max,margin_distance_std,verdicts\nx,\"a, \"\"b\"\"\",p q,5,0.1,0.5,0.02,0.4,0.6,20,holds\ny,c,r,5,0.1,0.1,0,0.1,0.1,inf,holds\n";
        let rows = parse(t);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].part, "p q");
        assert_eq!(rows[0].margin_distance_std, 20.0);
        assert!(rows[1].margin_distance_std.is_infinite());
        assert_eq!(fields("a,\"b,c\",d"), vec!["a", "b,c", "d"]);
        assert_eq!(fields("x,\"a \"\"b\"\"\",y"), vec!["x", "a \"b\"", "y"]);
    }
}
