//! `dynamic_comparison` (thesis §5.4): does the Dempster–Shafer method make a difference
//! for dynamic tracking — "evaluated with focus on the converging delay, especially when
//! the shapes of the objects cover a big connected area"?
//!
//! The trackers run on one simulation and one grid per run (each bit for bit what it would
//! be alone): the HBOF without cross-punishment, the HBOF with it (`Reshape`) and the
//! DS-DOGM at the same particle budget, and two HBOF variants that test the explanations —
//! four times the particles, twice the acceleration noise. The cases: the moving box (a sine), the three
//! pedestrians, and step responses — the 0.5 m box at 5 m/s and a 4.5 × 1.8 m car-sized
//! object at 5 and 15 m/s, `runs` Monte-Carlo runs each. Per tracker and case, against the
//! simulator's exact truth:
//!
//! - velocity RMSE (the magnitude of the velocity error vector, frames from 1 s on);
//! - the lag of the estimate (moving box and pedestrians): the shift that best aligns
//!   estimate and truth ([`turn_lag`]);
//! - the convergence time after a step: the first time after which every mover's error
//!   stays below [`CONVERGED_MPS`], its median and 90th percentile over the runs and the runs that
//!   never converge;
//! - cell-level dynamic classification: precision, recall and F1 of the cells the tracker
//!   lists as dynamic against the movers' footprint cells, frames from 1 s on;
//! - consistency: the NEES (v̂ − v)ᵀΣ⁻¹(v̂ − v) of the object's pooled velocity with the
//!   pooled covariance of its velocity hypotheses, its mean against the χ² 95 % interval of
//!   the mean of that many 2-dof samples (which assumes independent frames; consecutive
//!   frames are not, so the interval is narrower than the truth's), and the share above the
//!   single-sample 95 % bound 5.99;
//! - the tracker's mean cycle time;
//! - the spread of the velocity hypotheses on the object 1 s after the step: what stays
//!   unrefuted on a big connected area.

mod cases;
mod rows;
mod runs;
mod score_tables;
mod scores;
mod seen;
mod tables;
mod text;

use rayon::prelude::*;

use dsgrid_fusion::{GridGeometry, PipelineConfig};
use dsgrid_sim::Simulator;

use crate::cost::Meter;
use crate::output::{ExperimentReport, OutDir, Progress};
use crate::EvalError;

use crate::drive::tracking::*;
pub use cases::*;
pub use rows::*;
pub use runs::*;
pub use scores::*;
use tables::*;
pub use text::*;

/// Runs every case and writes the folder.
pub fn run(
    cases: &[Case],
    base: &PipelineConfig,
    tc: &TrackingConfig,
    out: &OutDir,
    progress: Progress<'_>,
    meter: &Meter,
) -> Result<ExperimentReport, EvalError> {
    let pipeline = tc.pipeline(base);
    let sims: Vec<Simulator> = meter.phase("simulate", || {
        cases.iter().map(|c| Simulator::new(&c.scenario)).collect()
    });
    let jobs: Vec<(usize, usize)> = cases
        .iter()
        .enumerate()
        .flat_map(|(i, c)| (0..c.runs).map(move |r| (i, r)))
        .collect();
    let done = std::sync::atomic::AtomicU64::new(0);
    let results: Vec<Vec<TrackerRun>> = jobs
        .par_iter()
        .map(|&(i, r)| {
            let res = run_one(&cases[i], &sims[i], &pipeline, tc, r, meter);
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress("dynamic_comparison", k, jobs.len() as u64);
            res
        })
        .collect();
    let rows: Vec<Row> = meter.phase("score", || {
        let mut rows = Vec::new();
        for (i, c) in cases.iter().enumerate() {
            let mine: Vec<&Vec<TrackerRun>> = jobs
                .iter()
                .zip(&results)
                .filter(|((j, _), _)| *j == i)
                .map(|(_, r)| r)
                .collect();
            let dt = c.scenario.frame_period();
            for (t, (id, _)) in TRACKERS.iter().enumerate() {
                let runs: Vec<TrackerRun> = mine.iter().map(|r| r[t].clone()).collect();
                rows.push(Row::of(c, id, &runs, dt));
            }
        }
        rows
    });
    // The moving grid's alternative on the same drive: a grid turning with the vehicle.
    let aliasing = meter.phase("score", || {
        cases.iter().zip(&sims).find_map(|(c, sim)| {
            let center = c.grid.follow?;
            let n = c
                .frames
                .map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
            let poses: Vec<_> = (0..n).map(|k| sim.ego_pose(sim.frame_time(k))).collect();
            Some(crate::drive::aliasing::aliasing(
                sim.scene().objects(),
                &pipeline.ground.band,
                &poses,
                &c.grid.geometry,
                center,
                ALIASING_HORIZON,
            ))
        })
    });
    meter.phase("write", || -> Result<(), EvalError> {
        write_tables(out, &rows)?;
        score_tables::write_score_tables(out, &rows, tc.label.min_moving_mass)?;
        if let Some(a) = &aliasing {
            write_aliasing(out, a)?;
        }
        out.write("tracker.ron", &tc.to_ron())?;
        out.write("config.ron", &pipeline.to_ron())
    })?;
    meter.phase("draw", || write_figures(out, cases, &rows))?;
    let mut report = report(out, cases, &rows, tc);
    report.notes.extend(aliasing.as_ref().map(aliasing_text));
    Ok(report)
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "dynamic_comparison",
        title: "Dynamic trackers compared: HBOF against DS-DOGM",
        thesis: "§5.4",
        runs: "HBOF without and with cross-punishment (and at 4 × N, 2 × σ_a) and the DS-DOGM (with and without its static layer) on moving_box, pedestrians, three step responses (0.5 m box, 4.5 × 1.8 m car at 5 and 15 m/s; the config's runs each) and the traffic drive on a grid following the vehicle (2 runs and 40 frames when quick)",
        order: 125,
        run: |ctx: &crate::experiments::Context<'_>| {
            let tc = ctx.tracker("dynamic_comparison")?;
            let runs = if ctx.quick { 2 } else { tc.runs };
            let grid = |name: &str| -> Result<GridGeometry, EvalError> { Ok(ctx.tracker(name)?.geometry()) };
            let cases = cases(
                (ctx.scenario("moving_box")?, grid("moving_box")?),
                (ctx.scenario("pedestrians")?, grid("pedestrians")?),
                (ctx.scenario("traffic")?, ctx.tracker("traffic")?.tracking_grid()),
                tc.grid.resolution,
                runs,
                ctx.frames(40),
            )?;
            run(&cases, &ctx.config, &tc, &ctx.out, ctx.progress, &ctx.meter)
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verdict::Verdict;

    fn with_never(never: usize, runs: usize) -> Row {
        Row {
            case: "step_car",
            tracker: "hbof",
            runs,
            rmse: 0.0,
            lag: None,
            convergence: (0..runs).map(|k| (3.0, k >= never)).collect(),
            within_s: CONVERGED_WITHIN_S,
            counts: Counts::default(),
            scores: Scores::default(),
            nees: Vec::new(),
            cycle_ms: 1.0,
            spread_1s: 1.0,
            map_precision: f64::NAN,
        }
    }

    /// The detection claim holds when the DS-DOGM finds the car sooner by more than a frame
    /// over the paired runs, does not hold when later, is no different within a frame and undecided where its interval straddles one; a
    /// run never detected counts as its end.
    #[test]
    fn the_detection_claim_follows_the_paired_delays() {
        let with_delays = |tracker: &'static str, delays: &[Option<f64>]| {
            let mut r = with_never(0, delays.len());
            r.tracker = tracker;
            r.scores.movers = delays
                .iter()
                .map(|&d| MoverScore {
                    first_visible: Some(0.0),
                    detected: d,
                    ..MoverScore::default()
                })
                .collect();
            r
        };
        let verdict = |h: &[Option<f64>], d: &[Option<f64>]| {
            detection_claim(&[with_delays("hbof", h), with_delays("dogm", d)])
                .unwrap()
                .verdict
        };
        let slow: Vec<Option<f64>> = (0..20).map(|k| Some(1.5 + 0.01 * k as f64)).collect();
        let fast: Vec<Option<f64>> = (0..20).map(|k| Some(1.0 + 0.01 * k as f64)).collect();
        assert_eq!(verdict(&slow, &fast), Verdict::Holds);
        assert_eq!(verdict(&fast, &slow), Verdict::DoesNotHold);
        assert_eq!(verdict(&fast, &fast), Verdict::NoDifferent);
        // Sooner by a frame on average, half the runs by two: the interval straddles it.
        let mixed: Vec<Option<f64>> = (0..20)
            .map(|k| Some(1.0 + 0.01 * k as f64 + 0.2 * (k % 2) as f64))
            .collect();
        assert_eq!(verdict(&mixed, &fast), Verdict::Undecided);
        // Never detected: the run's end (3 s), 1.5 s later than 1.5 s.
        let never = vec![None; 20];
        assert_eq!(verdict(&never, &slow), Verdict::Holds);
    }

    /// A run's object converged by 2.5 s when it was last off before then (or never).
    #[test]
    fn object_convergence_counts_the_runs_last_off_before_the_bound() {
        let mut r = with_never(0, 3);
        r.scores.movers = [None, Some(2.4), Some(2.5)]
            .into_iter()
            .map(|last_off| MoverScore {
                last_off,
                ..MoverScore::default()
            })
            .collect();
        r.within_s = 2.5;
        assert_eq!(r.object_converged(), 2);
        r.within_s = 2.4;
        assert_eq!(r.object_converged(), 1);
    }

    /// The layer's effect is the share it removes; none where the share grows.
    #[test]
    fn the_layer_verdict_is_the_share_it_removes() {
        assert_eq!(
            layer_verdict(0.004),
            "the static layer removes 99.6 % of it"
        );
        assert_eq!(
            layer_verdict(1.5),
            "the static layer removes none of it (1.50 × the share without)"
        );
    }

    /// A variant helps when it converges in at least a tenth more of the runs.
    #[test]
    fn a_variant_helps_by_a_tenth_of_the_runs() {
        let base = with_never(20, 30);
        assert!(effect_of(&base, &with_never(5, 30)).starts_with("more"));
        assert!(effect_of(&base, &with_never(18, 30)).starts_with("no more"));
        assert!(effect_of(&base, &with_never(24, 30)).starts_with("fewer"));
        assert_eq!(base.never(), 20);
        assert_eq!(convergence_text(&base), "3.00 s, never in 20 of 30 runs");
        assert_eq!(
            convergence_text(&with_never(30, 30)),
            "never in 30 of 30 runs"
        );
        assert_eq!(convergence_text(&with_never(0, 30)), "3.00 s");
    }

    /// The claim holds when the DS-DOGM converges in more of the paired runs beyond a tenth,
    /// does not hold when in fewer, and cannot tell when the same runs converge.
    #[test]
    fn the_claim_follows_the_paired_runs() {
        let with_objects = |tracker: &'static str, never: usize| {
            let mut r = with_never(0, 30);
            r.tracker = tracker;
            // The first `never` runs' objects were last off after the bound.
            r.scores.movers = (0..30)
                .map(|k| MoverScore {
                    last_off: (k < never).then_some(CONVERGED_WITHIN_S + 0.1),
                    ..MoverScore::default()
                })
                .collect();
            r
        };
        let verdict = |hbof: usize, dogm: usize| {
            claim(&[with_objects("hbof", hbof), with_objects("dogm", dogm)])
                .unwrap()
                .verdict
        };
        assert_eq!(verdict(20, 5), Verdict::Holds);
        assert_eq!(verdict(5, 20), Verdict::DoesNotHold);
        assert_eq!(verdict(10, 10), Verdict::NoDifferent);
        // One run more: the interval reaches past the margin.
        assert_eq!(verdict(11, 10), Verdict::Undecided);
        // The case's own bound decides: last off at 2.6 s is converged by 2.7 s, not by 2.5.
        let late = |tracker: &'static str, within_s: f64| {
            let mut r = with_objects(tracker, 0);
            r.within_s = within_s;
            for (k, m) in r.scores.movers.iter_mut().enumerate() {
                m.last_off = (tracker == "dogm" && k < 20).then_some(2.6);
            }
            r
        };
        let bound = |w: f64| claim(&[late("hbof", w), late("dogm", w)]).unwrap().verdict;
        assert_eq!(bound(2.5), Verdict::DoesNotHold);
        assert_eq!(bound(2.7), Verdict::NoDifferent);
        // The pooled estimate's convergence does not decide it.
        let mut pooled = with_objects("dogm", 20);
        pooled.convergence = (0..30).map(|_| (1.0, true)).collect();
        assert_eq!(
            claim(&[with_objects("hbof", 20), pooled]).unwrap().verdict,
            Verdict::NoDifferent
        );
    }

    #[test]
    fn classification_counts_and_scores() {
        let mut c = Counts::default();
        c.add(&[1, 2, 3, 9], &[2, 3, 4]);
        c.add(&[], &[5]);
        assert_eq!((c.tp, c.fp, c.fn_), (2, 2, 2));
        let (p, r, f1) = c.scores();
        assert!((p - 0.5).abs() < 1e-12 && (r - 0.5).abs() < 1e-12 && (f1 - 0.5).abs() < 1e-12);
        assert!(Counts::default().scores().0.is_nan());
    }

    /// Dynamic cells on static structure: counted with their speed and whether they point
    /// within 45° of the heading; cells off the structure are not.
    #[test]
    fn static_false_dynamic_cells_carry_their_direction() {
        let cell = |index: u32, mean: [f64; 2]| dsgrid_fusion::tracker::CellVelocity {
            index,
            dynamic_mass: 0.5,
            mean,
            covariance: [[1.0, 0.0], [0.0, 1.0]],
        };
        let mut c = Counts::default();
        // Heading +y: (0, 3) is along it, (3, 3.2) just within 45°, (3, 0) across, (0, −2)
        // against; cell 7 is off the structure.
        let cells = [
            cell(1, [0.0, 3.0]),
            cell(2, [3.0, 3.2]),
            cell(4, [3.0, 0.0]),
            cell(5, [0.0, -2.0]),
            cell(7, [0.0, 9.0]),
        ];
        c.add_static(&cells, (&[1, 2, 3, 4, 5], &[1, 3]), [0.0, 1.0]);
        assert_eq!((c.static_cells, c.static_fp, c.static_fp_along), (5, 4, 2));
        // Newly seen: cells 1 and 3, one of them dynamic: (1/2) / (4/5).
        assert_eq!((c.static_young, c.static_fp_young), (2, 1));
        assert!((c.static_young_ratio() - 0.625).abs() < 1e-12);
        assert!((c.static_along_share() - 0.5).abs() < 1e-12);
        let speed = (3.0 + 3.0f64.hypot(3.2) + 3.0 + 2.0) / 4.0;
        assert!((c.static_mean_speed() - speed).abs() < 1e-12);
        let mut m = Counts::default();
        m.merge(&c);
        m.merge(&c);
        assert_eq!((m.static_fp, m.static_fp_along), (8, 4));
        assert!(Counts::default().static_along_share().is_nan());
    }

    fn sample(e: [f64; 2], cov: [[f64; 2]; 2]) -> Sample {
        Sample {
            time: 2.0,
            truth: [1.0, 0.0],
            estimate: [1.0 + e[0], e[1]],
            detected: true,
            spread: 0.0,
            covariance: cov,
        }
    }

    #[test]
    fn nees_is_the_quadratic_form_of_the_error() {
        let s = sample([1.0, 2.0], [[4.0, 1.0], [1.0, 2.0]]);
        // Σ⁻¹ = [[2, −1], [−1, 4]] / 7.
        let expected = (2.0 - 4.0 + 16.0) / 7.0;
        assert!((nees(&s).unwrap() - expected).abs() < 1e-12);
        assert_eq!(nees(&sample([1.0, 0.0], [[0.0; 2]; 2])), None);
        let mut undetected = s;
        undetected.detected = false;
        assert_eq!(nees(&undetected), None);
    }

    /// The interval of the mean of k 2-dof χ² samples holds 2 and narrows with k; at k = 1
    /// it is near the exact 2-dof quantiles (0.0506, 7.38).
    #[test]
    fn nees_bounds_bracket_two_and_narrow() {
        let (lo1, hi1) = nees_bounds(1);
        assert!((hi1 - 7.378).abs() < 0.35 && lo1 < 0.2, "{lo1} {hi1}");
        let (lo, hi) = nees_bounds(1000);
        assert!(lo < 2.0 && hi > 2.0 && hi - lo < 0.4, "{lo} {hi}");
        // χ²(2000) 95 % interval / 1000: (1.878, 2.126).
        assert!(
            (lo - 1.878).abs() < 0.005 && (hi - 2.126).abs() < 0.005,
            "{lo} {hi}"
        );
    }
}
