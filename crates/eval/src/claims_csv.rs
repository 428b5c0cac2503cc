//! `claims.csv`: the report's claims table as data — per claim its verdict, and per effect it
//! was decided on the effect, its 95 % half-width, the margin, the seeds and the part's own
//! verdict — so that a claim's numbers can be compared across runs (other seeds, another
//! build) without reading the report's sentences.

use dsgrid_sim::export::csv_field;

use crate::output::ExperimentReport;

/// Header of `claims.csv`.
pub const HEADER: &str =
    "experiment,claim,verdict,part,effect,half_width,margin,seeds,part_verdict";

/// `claims.csv`: a row per (claim, effect); a claim decided on no effect gets one row with
/// the effect's columns empty.
pub fn csv(reports: &[ExperimentReport]) -> String {
    let mut s = format!("{HEADER}\n");
    for r in reports {
        for c in &r.claims {
            let head = [r.id.as_str(), c.claim.as_str(), c.verdict.as_str()]
                .map(csv_field)
                .join(",");
            if c.effects.is_empty() {
                s.push_str(&format!("{head},,,,,,\n"));
            }
            for (part, e) in &c.effects {
                s.push_str(&format!(
                    "{head},{},{},{},{},{},{}\n",
                    csv_field(part),
                    e.value,
                    e.half_width,
                    e.margin,
                    e.seeds,
                    csv_field(e.verdict().as_str())
                ));
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::Claim;
    use crate::verdict::{Effect, Verdict};

    #[test]
    fn a_row_per_effect_and_one_for_a_claim_without() {
        let report = ExperimentReport {
            id: "x".into(),
            claims: vec![
                Claim {
                    claim: "a, with a comma".into(),
                    figure: "Fig. 1".into(),
                    measured: String::new(),
                    verdict: Verdict::Partly,
                    effects: vec![
                        ("near".into(), Effect::single(0.5, 0.02)),
                        ("far".into(), Effect::single(0.0, 0.02)),
                    ],
                },
                Claim {
                    claim: "b".into(),
                    figure: String::new(),
                    measured: String::new(),
                    verdict: Verdict::Holds,
                    effects: Vec::new(),
                },
            ],
            ..Default::default()
        };
        let text = csv(&[report]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], HEADER);
        assert_eq!(lines.len(), 4);
        assert_eq!(
            lines[1],
            "x,\"a, with a comma\",partly,near,0.5,0,0.02,1,holds"
        );
        assert!(lines[2].ends_with(",far,0,0,0.02,1,no different (within the margin)"));
        assert_eq!(lines[3], "x,b,holds,,,,,,");
        assert!(lines.iter().all(|l| l.matches(',').count() >= 8));
    }
}
