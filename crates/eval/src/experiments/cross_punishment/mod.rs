//! When does cross-punishment help, and what does it do? (thesis §3.4)
//!
//! The thesis proposes cross-punishment (Eq. 3.16) to shorten the convergence time and
//! shows one step response (Fig. 4.11). Here the step response is varied along the axes
//! on which convergence could be slow enough for it to matter — the particle count N, the
//! object's speed, its size (the 0.5 m box and a 4.5 m × 1.8 m car) — and a scene where two
//! objects pass each other closely (`scenarios/crossing.ron`). Each condition runs the
//! sweep files' Monte-Carlo seeds (100) in three variants: without cross-punishment, with it as dsgrid does it
//! by default (each cell's punished weight is redistributed in the cell, `Reshape`), and as
//! the thesis describes it (the punished weight is lost, `Lose`). The Monte-Carlo is two
//! bundled sweep files run through `dsgrid sweep`'s runner (`sweeps/cross_punishment.ron`,
//! the conditions as one linked axis, and `sweeps/cross_punishment_crossing.ron`), every
//! run's samples kept: a seed's trackers on one scene (the particle counts at 5 m/s, the
//! three variants) run on one simulation and grid, and the 0.5 m box at 5 m/s and
//! N = 30,000 that the three axes share is one condition.
//!
//! Measured per condition and variant: the convergence time of every run (the first time
//! after which that run's velocity error stays below 0.5 m/s; the run's length when it
//! never does) — median and quartiles over the runs —, the RMS-error convergence time over
//! the runs (as `step_response`), and what cross-punishment did per cycle: particles
//! punished, cells touched, share of the particle weight moved. Once per condition the
//! hashed candidate search is checked against the exhaustive O(N²) reference on a sample of
//! particles: the share of truly colliding particles it finds.

mod conditions;
mod writing;

use crate::cost::Meter;
use crate::output::{ExperimentReport, OutDir, Progress};
use crate::sweep::Sweep;
use crate::EvalError;
pub use conditions::*;
pub use writing::*;

/// Runs the two sweeps into `out`'s `sweep/` and `sweep_crossing/` folders, the hash's
/// recall check on seed 0 of each condition, and writes the experiment's tables, figure
/// and report.
pub fn run(
    sweeps: &[Sweep; 2],
    out: &OutDir,
    progress: Progress<'_>,
    meter: &Meter,
) -> Result<ExperimentReport, EvalError> {
    let dirs = [out.path("sweep"), out.path("sweep_crossing")];
    let claim = crate::sweep::folder::Claim {
        resume: false,
        force: true,
    };
    let total = (sweeps[0].items() + sweeps[1].items()) as u64;
    let mut runs = Vec::new();
    let mut before = 0u64;
    for (sweep, dir) in sweeps.iter().zip(&dirs) {
        meter.phase("sweep", || {
            crate::sweep::run::run_metered(
                sweep,
                dir,
                claim,
                None,
                &|k, _| progress(&out.id, before + k, total),
                Some(meter),
            )
        })?;
        runs.push(runs_of(sweep, dir)?);
        before += sweep.items() as u64;
    }
    let points = points(sweeps)?;
    let conds = conditions(&points);
    let n = sweeps[0].file.seeds;
    let mut rows = Vec::new();
    // A condition that reads the same runs as one before it (the reference box on every
    // axis) has that one's recall: the same point, computed once.
    let mut recalls: Vec<((usize, usize), (usize, usize))> = Vec::new();
    for (c, p) in conds {
        let recall = match recalls.iter().find(|(of, _)| *of == c.runs_of) {
            Some((_, r)) => *r,
            None => {
                let r = meter.phase("recall", || recall_of(&sweeps[p.sweep], &p, meter))?;
                recalls.push((c.runs_of, r));
                r
            }
        };
        rows.push((c, &runs[p.sweep][p.condition], recall));
    }
    let (table, summary_rows, recall_rows) = tabulate(&rows, n);
    // The base files (the crossing sweep's first point is the base tracker config).
    let base = sweeps[1].resolve(0, 0)?;
    meter.phase("write", || -> Result<(), EvalError> {
        write_tables(out, &summary_rows, &recall_rows)?;
        out.write("tracker.ron", &base.tracker.to_ron())?;
        out.write("config.ron", &base.tracker.pipeline(&base.config).to_ron())?;
        out.write("crossing.ron", &base.scenario.to_ron())
    })?;
    meter.phase("draw", || write_figure(out, &table))?;
    Ok(report(out, &table, &recall_rows, n))
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "cross_punishment",
        title: "Cross-punishment: conditions, variants, what it does",
        thesis: "Fig. 4.11, §3.4",
        runs: "the bundled sweeps sweeps/cross_punishment.ron (the step-response object over N, speed and size) and sweeps/cross_punishment_crossing.ron (scenario crossing), 100 runs per condition (2 runs at a tenth of the particles when quick)",
        order: 120,
        run: |ctx: &crate::experiments::Context<'_>| {
            // Quick: 2 seeds, a tenth of every particle count the conditions set (the
            // crossing scene runs at the quick tracker config's).
            let load = |name: &str| {
                ctx.bundled_sweep(name, |file, _| {
                    if ctx.quick {
                        file.seeds = 2;
                        let first = &mut file.axes[0];
                        if first.path == "hbof.particles" {
                            for v in first.values.iter_mut() {
                                if let Ok(n) = v.clone().into_rust::<u64>() {
                                    *v = ron::Value::from(n / 10);
                                }
                            }
                        }
                    }
                })
                .map(|(sweep, _)| sweep)
            };
            let sweeps = [load(SWEEPS[0])?, load(SWEEPS[1])?];
            run(&sweeps, &ctx.out, ctx.progress, &ctx.meter)
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(runs: usize, never: usize) -> VariantResult {
        VariantResult {
            quartiles: [0.0; 3],
            never,
            runs,
            rms_convergence: None,
            punishment: (0.0, 0.0, 0.0),
            saved: crate::verdict::Effect::single(0.0, SAVED_MARGIN_S),
        }
    }

    /// A condition whose variants save `reshape` and `lose` seconds per run (a spread of
    /// ±0.02 s over 20 paired runs), read from `runs_of`.
    fn condition(
        label: &str,
        runs_of: (usize, usize),
        saves: [f64; 2],
    ) -> (Condition, Vec<VariantResult>) {
        let with = |s: f64| VariantResult {
            saved: crate::verdict::Effect::over_seeds(
                &(0..20)
                    .map(|k| s + 0.02 * f64::from(k % 3) - 0.02)
                    .collect::<Vec<_>>(),
                SAVED_MARGIN_S,
            ),
            ..result(20, 0)
        };
        (
            Condition {
                axis: "speed",
                value: 0.0,
                label: label.into(),
                runs_of,
            },
            vec![result(20, 0), with(saves[0]), with(saves[1])],
        )
    }

    /// The share of colliding particles as a range, one number where both ends round alike.
    #[test]
    fn the_colliding_share_is_one_number_when_its_ends_agree() {
        let row = |colliding: usize| {
            vec![
                String::new(),
                String::new(),
                String::new(),
                colliding.to_string(),
            ]
        };
        let all = colliding_sentence(&[row(RECALL_SAMPLE), row(RECALL_SAMPLE)]);
        assert!(all.contains("By the exhaustive test, 100 % of"), "{all}");
        let half = colliding_sentence(&[row(RECALL_SAMPLE / 2), row(RECALL_SAMPLE)]);
        assert!(half.contains("50–100 %"), "{half}");
    }

    /// The claim counts each distinct condition once, decides each variant per condition
    /// by the paired time saved against one frame, and has all outcomes: faster everywhere
    /// holds, slower everywhere does not hold, within a frame everywhere is no different,
    /// a mix with a faster part is partly.
    #[test]
    fn the_claim_counts_distinct_conditions_and_says_slower() {
        use crate::verdict::Verdict;
        let verdict = |t: &[(Condition, Vec<VariantResult>)]| claims(t)[0].verdict;
        let faster = [
            condition("a", (0, 0), [0.3, 0.3]),
            condition("b", (0, 1), [0.2, 0.4]),
        ];
        assert_eq!(verdict(&faster), Verdict::Holds);
        let slower = [
            condition("a", (0, 0), [-0.3, -0.3]),
            condition("b", (0, 1), [-0.2, -0.4]),
        ];
        assert_eq!(verdict(&slower), Verdict::DoesNotHold);
        assert!(claims(&slower)[0].measured.contains("slower in 2 (a, b)"));
        let same = [condition("a", (0, 0), [0.0, 0.01])];
        assert_eq!(verdict(&same), Verdict::NoDifferent);
        // Lose faster in one condition, reshape no different, lose slower in another.
        let mixed = [
            condition("a", (0, 0), [0.0, 0.3]),
            condition("b", (0, 1), [0.0, -0.3]),
        ];
        assert_eq!(verdict(&mixed), Verdict::Partly);
        // The same runs under three axes: one condition.
        let shared = [
            condition("a", (0, 4), [0.3, 0.3]),
            condition("a again", (0, 4), [0.3, 0.3]),
            condition("b", (0, 1), [0.3, 0.3]),
        ];
        assert_eq!(distinct(&shared).len(), 2);
        assert!(claims(&shared)[0]
            .measured
            .starts_with("over 2 distinct conditions"));
    }

    /// The bundled sweep's conditions are the documented ones: each point's scene is the
    /// step scene of its speed and size (1 s at rest, min(40 m / v, 3.5 s) of motion) on
    /// the bundled step_response scene, its grid the path's, its variants off, reshape and
    /// lose; the table takes the 0.5 m box at 5 m/s and N = 30,000 once for all three axes.
    #[test]
    fn the_bundled_conditions_are_the_step_scenes_and_share_the_reference() {
        use crate::drive::tracking::{path_grid, step_scene};
        use dsgrid_fusion::hbof::PunishMode;
        let tc = crate::drive::tracking::TrackingConfig::bundled("step_response").unwrap();
        let config = dsgrid_fusion::PipelineConfig::default();
        let load = |name: &str, scenario: &str| {
            let file =
                crate::sweep::SweepFile::parse(crate::sweep::bundled(name).unwrap(), name).unwrap();
            let scenario = crate::scenarios::bundled(scenario).unwrap().unwrap();
            Sweep::on(file, name.into(), &scenario, &config, &tc).unwrap()
        };
        let sweeps = [
            load(SWEEPS[0], "step_response"),
            load(SWEEPS[1], "crossing"),
        ];
        let motion = |v: f64| (40.0 / v).min(3.5);
        for p in 0..sweeps[0].points() {
            let r = sweeps[0].resolve(p, 0).unwrap();
            let m = &r.scenario.movers[0];
            let dsgrid_sim::scenario::Shape::Box {
                half_extents: h, ..
            } = m.shape
            else {
                panic!("a box")
            };
            let dsgrid_sim::scenario::Trajectory::Velocity {
                start,
                vx: dsgrid_sim::scenario::Profile::Step { after, .. },
                ..
            } = &m.trajectory
            else {
                panic!("a step")
            };
            let (v, y) = (f64::from(*after), f64::from(start.y));
            let want = step_scene(v, h.map(f64::from), y, motion(v)).unwrap();
            assert_eq!(r.scenario.duration, want.duration, "point {p}");
            assert_eq!(r.scenario.movers, want.movers, "point {p}");
            assert_eq!(r.scenario.sensors, want.sensors, "point {p}");
            assert_eq!(
                r.tracker.geometry(),
                path_grid(v, motion(v), y, 0.1),
                "point {p}"
            );
            let variant = (r.tracker.hbof.cross_punishment, r.tracker.hbof.punish_mode);
            let want = [
                (false, PunishMode::Reshape),
                (true, PunishMode::Reshape),
                (true, PunishMode::Lose),
            ][p % 3];
            assert_eq!(variant, want, "point {p}");
        }
        let conds = conditions(&points(&sweeps).unwrap());
        let rows: Vec<(&str, String, usize)> = conds
            .iter()
            .map(|(c, p)| (c.axis, c.label.clone(), p.sweep * 100 + p.condition))
            .collect();
        let want = [
            ("particles", "N = 5000", 0),
            ("particles", "N = 15000", 1),
            ("particles", "N = 30000", 2),
            ("particles", "N = 100000", 3),
            ("speed", "1 m/s", 4),
            ("speed", "5 m/s", 2),
            ("speed", "10 m/s", 5),
            ("speed", "15 m/s", 6),
            ("size", "0.5 m object", 2),
            ("size", "4.5 m object", 7),
            ("crossing", "two objects passing", 100),
        ]
        .map(|(a, l, k)| (a, l.to_string(), k));
        assert_eq!(rows, want);
    }

    /// A quantile is off scale exactly when its nearest-rank run is one that never
    /// converged (they sort last).
    #[test]
    fn quantiles_of_runs_that_never_converged_are_off_scale() {
        assert!(quantile_never(&result(100, 99), 0.5));
        assert!(!quantile_never(&result(100, 0), 0.75));
        // 25 never: the 75 % quantile (index 74) is the last run that converged.
        assert!(!quantile_never(&result(100, 25), 0.75));
        assert!(quantile_never(&result(100, 26), 0.75));
        // The median's nearest rank is round(49.5) = 50: 49 never leave it a time.
        assert!(!quantile_never(&result(100, 49), 0.5));
        assert!(quantile_never(&result(100, 50), 0.5));
        assert!(!quantile_never(&result(0, 0), 0.5));
    }
}
