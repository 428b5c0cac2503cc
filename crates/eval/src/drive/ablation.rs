//! DS against Bayes, fairly: where the difference between the DS grid and the
//! log-odds grid of the static comparison comes from.
//!
//! Both grids get the same ground-separated points, yet differ in four things at once:
//! the **algebra** (Dempster's rule on m(O), m(F), m(Ω) against adding log-odds), the
//! **decision rule** (the DS argmax needs m(F) > m(Ω), about eight ground points in a cell;
//! the log-odds grid calls a cell free after one), the **decay** (β = 0.98 per cycle against
//! none) and — for neither by default — the **free-space information** of the beams. The
//! variants below change one thing at a time, on the same points in the same pass of the
//! drive, scored against the analytic truth:
//!
//! | variant | grid | decision |
//! |---|---|---|
//! | `ds` | DS, β = 0.98, ground cells only (`ds_mean` of the comparison) | argmax |
//! | `ds_pignistic`, `ds_belief_0.25` | the same grid | BetP(O) vs 1/2; Bel > 0.25 |
//! | `ds_no_decay`, `ds_no_decay_pignistic` | DS, β = 1 | argmax; pignistic |
//! | `log_odds` | log-odds, ground cells only, no forgetting | p vs 1/2 |
//! | `log_odds_forgetting` | log-odds forgetting β per cycle | p vs 1/2 |
//! | `ds_swept`, `ds_swept_no_decay_pignistic` | DS with the sensor model's swept free space | argmax; pignistic, β = 1 |
//! | `log_odds_swept` | log-odds with the same swept free space | p vs 1/2 |
//! | `log_odds_beams_2d` | log-odds clearing each beam's 2-D path | p vs 1/2 |
//! | `octomap` | OctoMap on the voxels of the band, projected | OctoMap's |
//!
//! The pignistic rule without decay is the log-odds grid's own decision on DS masses, so
//! `ds_no_decay_pignistic` against `log_odds` (and `ds_swept_no_decay_pignistic` against
//! `log_odds_swept`) isolates the algebra: the information is equal.

use dsgrid_fusion::baseline::{LogOddsGrid, LogOddsParams, Misses};
use dsgrid_fusion::decision::Decision;
use dsgrid_fusion::ground::Label;
use dsgrid_fusion::sensor_model::ScanInput;
use dsgrid_fusion::{CellState, EvidentialGrid, GridGeometry, Pipeline, PipelineConfig};
use nalgebra::Point3;
use rayon::prelude::*;

use crate::metrics::Confusion;
use crate::output::{f, Claim, OutDir, Verdict};
use crate::plot::{write_panels, LineChart, Series, PALETTE};
use crate::verdict::Effect;
use crate::EvalError;

/// The belief a state needs under the `ds_belief_0.25` rule.
pub const BELIEF_THRESHOLD: f64 = 0.25;

/// Where a variant's grid comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Source {
    /// The comparison's DS grid (α_MD mean).
    Ds,
    /// One of the ablation's own DS grids ([`DS_GRIDS`]).
    DsExtra(usize),
    /// The comparison's log-odds grid.
    LogOdds,
    /// One of the ablation's own log-odds grids ([`LOG_ODDS_GRIDS`]).
    LogOddsExtra(usize),
    /// The comparison's OctoMap grid.
    OctoMap,
}

/// The extra DS grids: (name, decay, swept free space).
pub const DS_GRIDS: [(&str, bool, bool); 3] = [
    ("ds_no_decay", false, false),
    ("ds_swept", true, true),
    ("ds_swept_no_decay", false, true),
];

/// The extra log-odds grids: (name, forgetting as the DS decay, misses).
pub const LOG_ODDS_GRIDS: [(&str, bool, MissKind); 3] = [
    ("log_odds_forgetting", true, MissKind::Cells),
    ("log_odds_swept", false, MissKind::Swept),
    ("log_odds_beams_2d", false, MissKind::Beams),
];

/// [`Misses`] without its parameters (they come from the config).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissKind {
    /// Ground cells only.
    Cells,
    /// The DS sensor model's swept free space.
    Swept,
    /// Each beam's 2-D path.
    Beams,
}

/// A variant: name, its grid, the decision rule (DS grids only), what it changes.
#[derive(Debug, Clone, Copy)]
pub struct Variant {
    /// Column name.
    pub name: &'static str,
    /// Its grid.
    pub source: Source,
    /// How DS masses become states (log-odds grids: p against 1/2 always).
    pub decision: Decision,
    /// What the variant is, for the table.
    pub what: &'static str,
}

/// Every variant, in table order.
pub const VARIANTS: [Variant; 12] = [
    Variant {
        name: "ds",
        source: Source::Ds,
        decision: Decision::Argmax,
        what: "DS; β = 0.98; ground cells; argmax",
    },
    Variant {
        name: "ds_pignistic",
        source: Source::Ds,
        decision: Decision::Pignistic,
        what: "the same grid; pignistic decision",
    },
    Variant {
        name: "ds_belief_0.25",
        source: Source::Ds,
        decision: Decision::Belief {
            threshold: BELIEF_THRESHOLD,
        },
        what: "the same grid; Bel > 0.25 decision",
    },
    Variant {
        name: "ds_no_decay",
        source: Source::DsExtra(0),
        decision: Decision::Argmax,
        what: "DS; β = 1; argmax",
    },
    Variant {
        name: "ds_no_decay_pignistic",
        source: Source::DsExtra(0),
        decision: Decision::Pignistic,
        what: "DS; β = 1; pignistic: the log-odds grid's information and decision",
    },
    Variant {
        name: "log_odds",
        source: Source::LogOdds,
        decision: Decision::Pignistic,
        what: "log-odds; ground cells; no forgetting",
    },
    Variant {
        name: "log_odds_forgetting",
        source: Source::LogOddsExtra(0),
        decision: Decision::Pignistic,
        what: "log-odds forgetting β = 0.98 per cycle",
    },
    Variant {
        name: "ds_swept",
        source: Source::DsExtra(1),
        decision: Decision::Argmax,
        what: "DS; β = 0.98; swept free space; argmax",
    },
    Variant {
        name: "ds_swept_no_decay_pignistic",
        source: Source::DsExtra(2),
        decision: Decision::Pignistic,
        what: "DS; β = 1; swept free space; pignistic",
    },
    Variant {
        name: "log_odds_swept",
        source: Source::LogOddsExtra(1),
        decision: Decision::Pignistic,
        what: "log-odds with the same swept free space",
    },
    Variant {
        name: "log_odds_beams_2d",
        source: Source::LogOddsExtra(2),
        decision: Decision::Pignistic,
        what: "log-odds clearing each beam's 2-D path",
    },
    Variant {
        name: "octomap",
        source: Source::OctoMap,
        decision: Decision::Pignistic,
        what: "OctoMap on the band's voxels; projected",
    },
];

/// The measures, each with whether higher is better.
pub const MEASURES: [(&str, bool); 4] = [
    ("mean_occ_occ_cells", true),
    ("mean_known_free_m2", true),
    ("mean_occupied_read_as_empty_m2", false),
    ("mean_false_obstacle_cells", false),
];

fn measure(c: &Confusion, m: usize, cell_area: f64) -> f64 {
    match m {
        0 => c.get(CellState::Occupied, CellState::Occupied) as f64,
        1 => c.known_free_m2(cell_area),
        2 => c.occupied_read_as_empty_m2(cell_area),
        _ => c.get(CellState::Empty, CellState::Occupied) as f64,
    }
}

/// The ablation's own grids and its per-frame scores.
pub struct Ablation {
    ds: Vec<Pipeline>,
    log_odds: Vec<LogOddsGrid>,
    geometry: GridGeometry,
    /// `scores[frame][variant]` against the analytic truth.
    pub scores: Vec<[Confusion; 12]>,
    /// Frame times, s.
    pub times: Vec<f64>,
}

/// The comparison's grids the ablation reads besides its own, with the states the
/// comparison already scored (not computed twice per frame).
pub struct Shared<'a> {
    /// DS, α_MD mean (read with the other decision rules).
    pub ds: &'a EvidentialGrid,
    /// Its argmax states.
    pub ds_states: &'a [CellState],
    /// Log-odds, ground cells: its states.
    pub log_odds: &'a [CellState],
    /// OctoMap: its states.
    pub octomap: &'a [CellState],
}

/// The share by which DS must beat log-odds on a measure to count as an advantage (5 %).
pub const ADVANTAGE_MARGIN: f64 = 0.05;

impl Ablation {
    /// The extra grids of `config` (cubic ground separation) on `geometry`.
    pub fn new(config: &PipelineConfig, geometry: GridGeometry) -> Ablation {
        let ds = DS_GRIDS
            .iter()
            .map(|&(_, decay, swept)| {
                let mut c = *config;
                if !decay {
                    c.decay.beta = 1.0;
                }
                if swept && c.sensor_model.free_space.is_none() {
                    c.sensor_model.free_space = Some(Default::default());
                }
                Pipeline::new(&c, geometry)
            })
            .collect();
        let log_odds = LOG_ODDS_GRIDS
            .iter()
            .map(|&(_, forgetting, misses)| {
                let swept = config.sensor_model.free_space.unwrap_or_default();
                let params = LogOddsParams {
                    forgetting: if forgetting { config.decay.beta } else { 1.0 },
                    misses: match misses {
                        MissKind::Cells => Misses::Cells,
                        MissKind::Swept => Misses::Swept(swept),
                        MissKind::Beams => Misses::Beams,
                    },
                    ..config.log_odds
                };
                LogOddsGrid::new(geometry, params)
            })
            .collect();
        Ablation {
            ds,
            log_odds,
            geometry,
            scores: Vec::new(),
            times: Vec::new(),
        }
    }

    /// Adds one scan (its cubic labels for the log-odds grids).
    pub fn add_scan(
        &mut self,
        points: &[Point3<f32>],
        origins: &[Point3<f32>],
        labels: &[Label],
        ground_z: f32,
    ) {
        let scan = ScanInput {
            points,
            labels,
            origins,
            ground_z,
        };
        rayon::join(
            || {
                self.ds.par_iter_mut().for_each(|p| {
                    p.add_scan(points, origins);
                })
            },
            || self.log_odds.par_iter_mut().for_each(|g| g.update(&scan)),
        );
    }

    /// Ends a cycle of every grid.
    pub fn end_cycle(&mut self) {
        self.ds.iter_mut().for_each(Pipeline::end_cycle);
        self.log_odds.iter_mut().for_each(LogOddsGrid::end_cycle);
    }

    /// Scores every variant against `truth` at time `t`.
    pub fn score(&mut self, shared: &Shared<'_>, truth: &[CellState], t: f64) {
        // Each variant's states counted as they are decided (no raster per variant).
        let score = |v: &Variant| -> Confusion {
            let ds = |g: &EvidentialGrid| {
                Confusion::of_states(truth, |i| v.decision.state(&g.mass_at(i)))
            };
            match v.source {
                Source::Ds if v.decision == Decision::Argmax => {
                    Confusion::of(truth, shared.ds_states)
                }
                Source::Ds => ds(shared.ds),
                Source::DsExtra(k) => ds(self.ds[k].grid()),
                Source::LogOdds => Confusion::of(truth, shared.log_odds),
                Source::LogOddsExtra(k) => {
                    let g = &self.log_odds[k];
                    Confusion::of_states(truth, |i| g.state(i))
                }
                Source::OctoMap => Confusion::of(truth, shared.octomap),
            }
        };
        let mut row = [Confusion::default(); 12];
        for (r, v) in row.iter_mut().zip(&VARIANTS) {
            *r = score(v);
        }
        self.scores.push(row);
        self.times.push(t);
    }

    /// Mean over frames of measure `m` of variant `v`.
    pub fn mean(&self, v: usize, m: usize) -> f64 {
        let area = self.geometry.cell_area();
        self.scores
            .iter()
            .map(|r| measure(&r[v], m, area))
            .sum::<f64>()
            / self.scores.len().max(1) as f64
    }

    fn index(name: &str) -> usize {
        VARIANTS
            .iter()
            .position(|v| v.name == name)
            .expect("a variant")
    }

    /// Writes `ablation.csv`, `decomposition.csv` and the figure; returns the claims, the
    /// headline lines and the notes.
    pub fn write(&self, out: &OutDir) -> Result<AblationReport, EvalError> {
        let mut header = vec!["variant", "what"];
        header.extend(MEASURES.iter().map(|m| m.0));
        header.extend(["final_occ_precision", "final_occ_recall"]);
        let rows: Vec<Vec<String>> = VARIANTS
            .iter()
            .enumerate()
            .map(|(v, var)| {
                let last = self.scores.last().map(|r| r[v]).unwrap_or_default();
                let mut row = vec![var.name.to_string(), var.what.to_string()];
                row.extend((0..MEASURES.len()).map(|m| f(self.mean(v, m), 3)));
                row.push(f(last.occ_precision(), 4));
                row.push(f(last.occ_recall(), 4));
                row
            })
            .collect();
        out.csv("ablation.csv", &header, &rows)?;
        // The chain from log-odds to the DS grid, one change per step.
        let chain = [
            ("algebra", "log_odds", "ds_no_decay_pignistic"),
            ("decision rule", "ds_no_decay_pignistic", "ds_no_decay"),
            ("decay", "ds_no_decay", "ds"),
        ];
        let mut header = vec!["step", "from", "to"];
        header.extend(MEASURES.iter().map(|m| m.0));
        let mut rows = Vec::new();
        for (step, a, b) in chain {
            let mut row = vec![step.to_string(), a.to_string(), b.to_string()];
            row.extend((0..MEASURES.len()).map(|m| {
                f(
                    self.mean(Self::index(b), m) - self.mean(Self::index(a), m),
                    3,
                )
            }));
            rows.push(row);
        }
        out.csv("decomposition.csv", &header, &rows)?;
        let figure = self.figure(out)?;
        let mut report = AblationReport {
            figure: Some(figure),
            ..Default::default()
        };
        let total =
            |m: usize| self.mean(Self::index("ds"), m) - self.mean(Self::index("log_odds"), m);
        for (m, (name, _)) in MEASURES.iter().enumerate() {
            let parts: Vec<String> = chain
                .iter()
                .map(|(step, a, b)| {
                    let d = self.mean(Self::index(b), m) - self.mean(Self::index(a), m);
                    format!("{step} {}", f(d, 1))
                })
                .collect();
            report.notes.push(format!(
                "{name}: ds − log_odds = {} = {} (decomposition.csv).",
                f(total(m), 1),
                parts.join(" + ")
            ));
        }
        report.claims = self.claims();
        for v in [
            "ds",
            "log_odds",
            "ds_no_decay_pignistic",
            "ds_swept",
            "octomap",
        ] {
            let i = Self::index(v);
            report.headline.push((
                format!("ablation {v}: mean known free m² / occupied read as empty m² / false obstacle cells (analytic truth)"),
                format!("{} / {} / {}", f(self.mean(i, 1), 0), f(self.mean(i, 2), 2), f(self.mean(i, 3), 0)),
            ));
        }
        Ok(report)
    }

    /// Per measure: with equal information and the same decision, does DS beat log-odds by
    /// more than [`ADVANTAGE_MARGIN`]? Holds where it does in neither pair (the ground cells
    /// alone, the swept free space), partly in one, does not hold in both.
    /// The thesis (ch. 5): "no advantage compared to the Bayesian theory in log-odds form".
    fn claims(&self) -> Vec<Claim> {
        let pairs = [
            ("ground cells only", "ds_no_decay_pignistic", "log_odds"),
            (
                "swept free space",
                "ds_swept_no_decay_pignistic",
                "log_odds_swept",
            ),
        ];
        MEASURES
            .iter()
            .enumerate()
            .map(|(m, (name, higher))| {
                let values = pairs.map(|(info, d, l)| {
                    (
                        info,
                        self.mean(Self::index(d), m),
                        self.mean(Self::index(l), m),
                    )
                });
                advantage_claim(name, *higher, &values)
            })
            .collect()
    }

    fn figure(&self, out: &OutDir) -> Result<crate::output::FigureEntry, EvalError> {
        let shown = [
            "log_odds",
            "ds_no_decay_pignistic",
            "ds_no_decay",
            "ds",
            "ds_swept",
            "log_odds_swept",
            "octomap",
            "log_odds_beams_2d",
        ];
        let area = self.geometry.cell_area();
        let titles = [
            "truth OCC read OCC, cells",
            "known free area, m²",
            "occupied read as empty, m²",
            "false obstacles, cells",
        ];
        let charts: Vec<LineChart> = titles
            .iter()
            .enumerate()
            .map(|(m, title)| LineChart {
                title: title.to_string(),
                x_label: "time (s)".into(),
                y_label: title.rsplit(", ").next().unwrap_or("").into(),
                series: shown
                    .iter()
                    .enumerate()
                    .map(|(k, name)| Series {
                        label: name.to_string(),
                        points: self
                            .times
                            .iter()
                            .zip(&self.scores)
                            .map(|(t, r)| (*t, measure(&r[Self::index(name)], m, area)))
                            .collect(),
                        color: PALETTE[k % PALETTE.len()],
                        dashed: false,
                    })
                    .collect(),
                ..Default::default()
            })
            .collect();
        write_panels(&out.stem("ablation"), &charts, 2, (620, 420))?;
        Ok(out.figure(
            "ablation",
            "ch. 5",
            "DS against log-odds one change at a time (analytic truth): log_odds → ds_no_decay_pignistic changes the algebra, → ds_no_decay the decision, → ds the decay; ds_swept, log_odds_swept and octomap add the beams' free space. Numbers in ablation.csv and decomposition.csv.",
        ))
    }
}

/// The claim "with equal information and decision DS has no advantage over log-odds" on
/// measure `name` (`higher`: more is better) from per pair (information, DS's value,
/// log-odds's value): per pair DS's advantage as a share — how much more (or, where lower
/// is better, less) DS has than log-odds — against [`ADVANTAGE_MARGIN`]. Holds where DS wins
/// in no pair, partly in one, does not hold in more.
pub fn advantage_claim(name: &str, higher: bool, values: &[(&str, f64, f64)]) -> Claim {
    let effects: Vec<(String, Effect)> = values
        .iter()
        .map(|&(info, a, b)| {
            let advantage = if higher {
                Effect::single(a / b.abs().max(f64::MIN_POSITIVE) - 1.0, ADVANTAGE_MARGIN)
            } else {
                Effect::lower(a, b, ADVANTAGE_MARGIN)
            };
            (
                format!("DS advantage over log-odds, {info}, {name}, share"),
                advantage,
            )
        })
        .collect();
    let parts: Vec<String> = values
        .iter()
        .zip(&effects)
        .map(|(&(info, a, b), (part, e))| {
            let who = match e.verdict() {
                Verdict::Holds => "DS wins",
                Verdict::DoesNotHold => "log-odds wins",
                _ => "within 5 %",
            };
            format!(
                "{info}: DS {} vs log-odds {} ({who}); {}",
                f(a, 2),
                f(b, 2),
                crate::seed_spread::describe("urban_static", part)
            )
        })
        .collect();
    let ds_wins = effects
        .iter()
        .filter(|e| e.1.verdict() == Verdict::Holds)
        .count();
    Claim {
        claim: format!(
            "with equal information and decision the DS grid has no advantage over log-odds ({name})"
        ),
        figure: "ch. 5".into(),
        measured: parts.join("; "),
        verdict: match ds_wins {
            0 => Verdict::Holds,
            1 => Verdict::Partly,
            _ => Verdict::DoesNotHold,
        },
        effects,
    }
}

#[cfg(test)]
mod claim_tests {
    use super::*;

    #[test]
    fn an_advantage_beyond_the_margin_in_both_pairs_does_not_hold() {
        let v = |a: f64, b: f64| [("ground", a, b), ("swept", a, b)];
        // More is better: DS 10 % ahead in both pairs.
        assert_eq!(
            advantage_claim("m", true, &v(110.0, 100.0)).verdict,
            Verdict::DoesNotHold
        );
        // Less is better: DS 10 % lower in both.
        assert_eq!(
            advantage_claim("m", false, &v(90.0, 100.0)).verdict,
            Verdict::DoesNotHold
        );
        // Within the margin, or log-odds ahead: no advantage.
        assert_eq!(
            advantage_claim("m", true, &v(103.0, 100.0)).verdict,
            Verdict::Holds
        );
        assert_eq!(
            advantage_claim("m", false, &v(120.0, 100.0)).verdict,
            Verdict::Holds
        );
        let one = [("ground", 110.0, 100.0), ("swept", 100.0, 100.0)];
        let c = advantage_claim("m", true, &one);
        assert_eq!(c.verdict, Verdict::Partly);
        assert_eq!(c.effects.len(), 2);
        assert!((c.effects[0].1.value - 0.1).abs() < 1e-12);
        assert!(c.measured.contains("DS wins") && c.measured.contains("within 5 %"));
    }
}

/// What the ablation adds to the static comparison's report.
#[derive(Debug, Clone, Default)]
pub struct AblationReport {
    /// Its figure.
    pub figure: Option<crate::output::FigureEntry>,
    /// Headline lines.
    pub headline: Vec<(String, String)>,
    /// Notes: the decomposition per measure.
    pub notes: Vec<String>,
    /// Claims rows.
    pub claims: Vec<Claim>,
}
