//! Running a sweep's items: in parallel on the local cores, all of them or one shard's.
//!
//! Item k is point ⌊k / seeds⌋ with seed k mod seeds. A shard K of N runs the items with
//! k mod N = K (so every shard gets points spread over the whole sweep, and the shards'
//! items are disjoint and cover it). Items run in parallel (each also parallel inside);
//! each writes its own file when done ([`super::folder`]), so the order they finish in
//! changes nothing, and a sweep run whole merges at the end into the same tables and
//! figures `dsgrid sweep merge` builds from shards.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use super::folder::{self, csv_field, Claim, Folder};
use super::{item, Sweep};
use crate::EvalError;

/// One shard of a sweep: of the groups of items that share one simulation (a seed's
/// points that differ only in the tracker, in item order, at most a few items each), those
/// with group number mod `count` = `index` — so a shard never splits what one simulation
/// serves ([`Shard::items`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K, in 0..count.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl Shard {
    /// `K/N` (`--shard`), 0 ≤ K < N.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || format!("expected K/N with 0 ≤ K < N (e.g. 0/4), found {text:?}");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            k.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard a job scheduler gives this process, from `env` (the variable's value):
    /// a Slurm array task (`SLURM_ARRAY_TASK_ID` from `SLURM_ARRAY_TASK_MIN`, of
    /// `SLURM_ARRAY_TASK_COUNT`), a Kubernetes indexed Job (`JOB_COMPLETION_INDEX`) or a GNU
    /// parallel job (`PARALLEL_SEQ`, from 1), the last two of `DSGRID_SHARD_COUNT` shards.
    pub fn from_env(env: impl Fn(&str) -> Option<String>) -> Result<Shard, String> {
        let number = |name: &str| -> Result<Option<usize>, String> {
            env(name)
                .map(|v| {
                    v.trim()
                        .parse::<usize>()
                        .map_err(|_| format!("{name}: expected a whole number, found {v:?}"))
                })
                .transpose()
        };
        let count_of = |name: &str| -> Result<usize, String> {
            number("DSGRID_SHARD_COUNT")?.ok_or_else(|| {
                format!("{name} is set, but not how many shards there are: set DSGRID_SHARD_COUNT (the Job's completions, or the number of jobs)")
            })
        };
        let (index, count, from) = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = number("SLURM_ARRAY_TASK_COUNT")?.ok_or(
                "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not (Slurm sets both for an array job)",
            )?;
            (id.checked_sub(min), count, "SLURM_ARRAY_TASK_ID")
        } else if let Some(i) = number("JOB_COMPLETION_INDEX")? {
            (
                Some(i),
                count_of("JOB_COMPLETION_INDEX")?,
                "JOB_COMPLETION_INDEX",
            )
        } else if let Some(s) = number("PARALLEL_SEQ")? {
            (s.checked_sub(1), count_of("PARALLEL_SEQ")?, "PARALLEL_SEQ")
        } else {
            return Err("no shard in the environment: none of SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX, PARALLEL_SEQ is set (give --shard K/N instead)".into());
        };
        match index {
            Some(index) if index < count => Ok(Shard { index, count }),
            _ => Err(format!(
                "{from}: the shard's index is not below the {count} shards"
            )),
        }
    }

    /// This shard's items of `sweep`, in item order.
    pub fn items(&self, sweep: &Sweep) -> Vec<usize> {
        let all: Vec<usize> = (0..sweep.items()).collect();
        let mut mine: Vec<usize> = groups(sweep, &all)
            .into_iter()
            .enumerate()
            .filter(|(g, _)| g % self.count == self.index)
            .flat_map(|(_, items)| items)
            .collect();
        mine.sort_unstable();
        mine
    }
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outcome {
    /// Items run now.
    pub ran: usize,
    /// Items of this run (or shard) already there, kept.
    pub kept: usize,
    /// Items of the whole sweep.
    pub items: usize,
    /// Whether the tables and figures were built (a whole sweep, every item there).
    pub merged: bool,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// CPU time of the process over the run, s.
    pub cpu_s: f64,
    /// Summed over the items run: their own work (the item's runs), s.
    pub work_s: f64,
    /// Summed over the items run: what the sweep adds to each (resolving its inputs from
    /// the sweep file, writing its result), s.
    pub overhead_s: f64,
}

/// Runs `sweep` into `out`: every item (or `shard`'s) not already there, in parallel,
/// calling `progress(done, total)` as items finish; then, for a whole sweep, merges
/// ([`super::table::merge`]). Each item's error names it.
pub fn run(
    sweep: &Sweep,
    out: &std::path::Path,
    claim: Claim,
    shard: Option<Shard>,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Outcome, EvalError> {
    run_metered(sweep, out, claim, shard, progress, None)
}

/// [`run`], with `meter` taking the items' tracking stages as its tasks (simulate, grid,
/// track, score: what an experiment that is a sweep reports it cost).
pub fn run_metered(
    sweep: &Sweep,
    out: &std::path::Path,
    claim: Claim,
    shard: Option<Shard>,
    progress: &(dyn Fn(u64, u64) + Sync),
    meter: Option<&crate::cost::Meter>,
) -> Result<Outcome, EvalError> {
    sweep.check()?;
    let started = Instant::now();
    let cpu0 = cpu_time::ProcessTime::now();
    // A shard's job may be retried by the scheduler: it always keeps its finished items.
    let claim = Claim {
        resume: claim.resume || shard.is_some(),
        ..claim
    };
    let (folder, done) = folder::claim(out, sweep, claim)?;
    let mine: Vec<usize> = match shard {
        Some(s) => s.items(sweep),
        None => (0..sweep.items()).collect(),
    };
    let todo: Vec<usize> = mine.iter().copied().filter(|k| !done.contains(k)).collect();
    let total = todo.len() as u64;
    let finished = AtomicUsize::new(0);
    let times = Mutex::new((0.0f64, 0.0f64));
    progress(0, total);
    let one = |group: &Vec<usize>| -> Result<(), EvalError> {
        let t0 = Instant::now();
        let rows = run_group(sweep, &folder, group, (&times, t0), meter)?;
        let t1 = Instant::now();
        for (&k, (row, series)) in group.iter().zip(&rows) {
            folder.write_item(k, row, series.as_deref())?;
        }
        if let Ok(mut t) = times.lock() {
            t.1 += t1.elapsed().as_secs_f64();
        }
        let n = finished.fetch_add(group.len(), Ordering::Relaxed) + group.len();
        progress(n as u64, total);
        Ok(())
    };
    let groups = groups(sweep, &todo);
    if sweep.file.one_at_a_time {
        groups.iter().try_for_each(one)?;
    } else {
        groups.par_iter().try_for_each(one)?;
    }
    let merged = shard.is_none();
    if merged {
        super::table::merge(out)?;
    }
    let (work_s, overhead_s) = times.into_inner().unwrap_or_default();
    Ok(Outcome {
        ran: todo.len(),
        kept: mine.len() - todo.len(),
        items: sweep.items(),
        merged,
        wall_s: started.elapsed().as_secs_f64(),
        cpu_s: cpu0.elapsed().as_secs_f64(),
        work_s,
        overhead_s,
    })
}

/// Runs `sweep` whole into the experiment folder `out`'s `sweep/` (replacing an earlier
/// run there), reporting progress under the experiment's id, and reads back its
/// `results.csv`: how an experiment that is a sweep runs it.
pub fn run_in(
    sweep: &Sweep,
    out: &crate::output::OutDir,
    progress: crate::output::Progress<'_>,
) -> Result<super::table::Table, EvalError> {
    let dir = out.path("sweep");
    let claim = Claim {
        resume: false,
        force: true,
    };
    run(sweep, &dir, claim, None, &|k, n| progress(&out.id, k, n))?;
    super::table::read(&dir.join("results.csv"))
}

/// Most items run together on one simulation (`groups`): the cross_punishment sweep's
/// twelve trackers of one scene (four particle counts × three variants) fit.
pub const GROUP: usize = 16;

/// The items `todo` in groups that differ only in their tracker — their points differ only
/// on axes into the tracker config's `tracker`, `hbof` or `dogm`, at the same seed — of at
/// most [`GROUP`] items, in item order within each: [`item::run_group`] runs a group on one
/// simulation and one grid.
fn groups(sweep: &Sweep, todo: &[usize]) -> Vec<Vec<usize>> {
    let tracker_only: Vec<bool> = sweep
        .axes
        .iter()
        .map(|(t, path, _)| {
            let field = path.split(['.', '[']).next().unwrap_or("");
            *t == super::Target::Tracker && ["tracker", "hbof", "dogm"].contains(&field)
        })
        .collect();
    let seeds = sweep.file.seeds;
    let mut open: std::collections::BTreeMap<(usize, Vec<&str>), usize> = Default::default();
    let mut out: Vec<Vec<usize>> = Vec::new();
    for &k in todo {
        let (point, seed) = (k / seeds, k % seeds);
        // Keyed by the values, not their indices: a linked axis may repeat a scene's
        // values under another tracker's.
        let rest: Vec<&str> = sweep
            .point(point)
            .into_iter()
            .zip(&sweep.axes)
            .zip(&tracker_only)
            .filter(|(_, only)| !**only)
            .map(|((v, a), _)| a.2[v].as_str())
            .collect();
        match open.get(&(seed, rest.clone())) {
            Some(&g) if out[g].len() < GROUP => out[g].push(k),
            _ => {
                open.insert((seed, rest), out.len());
                out.push(vec![k]);
            }
        }
    }
    out
}

/// The items `group`: their inputs resolved, their runs made together; their rows (CSV
/// fields) and, with `series`, their sample rows. Adds the work and the resolution time to
/// `times` (work, overhead); `t0` is
/// when it started.
fn run_group(
    sweep: &Sweep,
    folder: &Folder,
    group: &[usize],
    (times, t0): (&Mutex<(f64, f64)>, Instant),
    meter: Option<&crate::cost::Meter>,
) -> Result<Vec<(String, Option<String>)>, EvalError> {
    let seeds = sweep.file.seeds;
    let inputs = group
        .iter()
        .map(|&k| sweep.resolve(k / seeds, (k % seeds) as u64))
        .collect::<Result<Vec<_>, _>>()?;
    let resolved = t0.elapsed().as_secs_f64();
    debug_assert!(inputs
        .iter()
        .all(|i| i.scenario == inputs[0].scenario && i.config == inputs[0].config));
    let trackers: Vec<_> = inputs.iter().map(|i| i.tracker.clone()).collect();
    let values = item::run_group(
        &inputs[0].scenario,
        &inputs[0].config,
        &trackers,
        &sweep.metrics,
        sweep.file.series,
        meter,
    );
    let work: f64 = values
        .iter()
        .map(|v| *v.values.last().unwrap_or(&0.0))
        .sum();
    if let Ok(mut t) = times.lock() {
        t.0 += work;
        t.1 += resolved;
    }
    Ok(group
        .iter()
        .zip(&values)
        .map(|(&k, outcome)| {
            let (point, seed) = (k / seeds, k % seeds);
            let mut fields = vec![k.to_string(), point.to_string(), seed.to_string()];
            fields.extend(
                sweep
                    .axes
                    .iter()
                    .zip(sweep.point(point))
                    .map(|((_, _, values), v)| csv_field(&values[v])),
            );
            fields.extend(outcome.values.iter().map(|v| format!("{v}")));
            debug_assert_eq!(
                fields.len(),
                folder.manifest.header.split(',').count(),
                "a row has the header's columns"
            );
            let series = sweep
                .file
                .series
                .then(|| super::folder::series_rows(k, outcome.samples.as_deref().unwrap_or(&[])));
            (fields.join(","), series)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `one_at_a_time` runs every item on the calling thread; otherwise every item runs on
    /// the pool's workers (a caller outside the pool only waits).
    #[test]
    fn one_at_a_time_runs_the_items_on_the_callers_thread() {
        let mut scenario = crate::scenarios::bundled("urban_static").unwrap().unwrap();
        scenario.duration = 0.2;
        let config = dsgrid_fusion::PipelineConfig::default();
        let tracker = crate::drive::tracking::TrackingConfig::default();
        let dir = std::env::temp_dir().join(format!("dsgrid-sweep-threads-{}", std::process::id()));
        for sequential in [true, false] {
            let text = format!(
                "Sweep(scenario: \"s.ron\", axes: [], seeds: 4, metrics: [\"occ_occ_cells\"], one_at_a_time: {sequential})"
            );
            let file = super::super::SweepFile::parse(&text, "sweep.ron").unwrap();
            let sweep = Sweep::on(file, "sweep.ron".into(), &scenario, &config, &tracker).unwrap();
            let caller = std::thread::current().id();
            let threads = Mutex::new(Vec::new());
            let _ = std::fs::remove_dir_all(&dir);
            let outcome = run(&sweep, &dir, Claim::default(), None, &|_, _| {
                threads.lock().unwrap().push(std::thread::current().id());
            })
            .unwrap();
            assert_eq!(outcome.ran, 4);
            let threads = threads.into_inner().unwrap();
            // The first call (0 of 4) is the caller's; then one per item.
            assert_eq!(threads.len(), 5);
            assert_eq!(
                threads[1..].iter().all(|t| *t == caller),
                sequential,
                "one_at_a_time: {sequential}"
            );
            assert!(sequential || threads[1..].iter().all(|t| *t != caller));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Items that differ only in their tracker run together on one simulation: the same
    /// values, bit for bit, as each run alone (one shard each), timing aside; other axes and
    /// other seeds are not grouped.
    #[test]
    fn items_that_differ_only_in_their_tracker_share_a_simulation() {
        let mut scenario = crate::scenarios::bundled("step_response").unwrap().unwrap();
        scenario.duration = 1.5;
        let config = dsgrid_fusion::PipelineConfig::default();
        let tracker = crate::drive::tracking::TrackingConfig::bundled("step_response").unwrap();
        let sweep = |axes: &str| {
            let text = format!(
                "Sweep(scenario: \"s.ron\", axes: [{axes}], seeds: 2, metrics: [\"velocity_rmse_mps\", \"convergence_s\", \"cycle_ms\"], series: true)"
            );
            let file = super::super::SweepFile::parse(&text, "sweep.ron").unwrap();
            Sweep::on(file, "sweep.ron".into(), &scenario, &config, &tracker).unwrap()
        };
        let particles = "(path: \"hbof.particles\", values: [2000, 5000, 8000])";
        let s = sweep(particles);
        // Items: point-major, seed fastest; a group per seed.
        assert_eq!(
            groups(&s, &(0..6).collect::<Vec<_>>()),
            [vec![0, 2, 4], vec![1, 3, 5]]
        );
        assert_eq!(groups(&s, &[1, 4, 5]), [vec![1, 5], vec![4]]);
        let other = sweep(&format!(
            "{particles}, (path: \"free_space.mass\", values: [0.4, 0.5])"
        ));
        assert_eq!(groups(&other, &[0, 2, 4]), [vec![0, 4], vec![2]]);
        let counts: Vec<String> = (1..=20).map(|n| n.to_string()).collect();
        let wide = sweep(&format!(
            "(path: \"hbof.particles\", values: [{}])",
            counts.join(", ")
        ));
        let sizes: Vec<usize> = groups(&wide, &(0..40).step_by(2).collect::<Vec<_>>())
            .iter()
            .map(Vec::len)
            .collect();
        assert_eq!(sizes, [GROUP, 20 - GROUP]);
        // A linked axis that repeats the scene's values under other trackers groups by
        // the values: points 0 and 2 share the scene (speed 5), point 1 has its own.
        let linked = sweep(
            "(path: \"hbof.particles\", values: [2000, 5000, 8000], with: [(path: \"movers[0].trajectory.vx.after\", values: [5.0, 2.0, 5.0])])",
        );
        assert_eq!(
            groups(&linked, &(0..6).collect::<Vec<_>>()),
            [vec![0, 4], vec![1, 5], vec![2], vec![3]]
        );
        // Shards take whole groups, round robin: every item once, no group split.
        let shard = |index, count| Shard { index, count }.items(&linked);
        assert_eq!((shard(0, 2), shard(1, 2)), (vec![0, 2, 4], vec![1, 3, 5]));
        assert_eq!(shard(0, 3), [0, 3, 4]);
        let mut all: Vec<usize> = (0..3).flat_map(|i| shard(i, 3)).collect();
        all.sort_unstable();
        assert_eq!(all, (0..6).collect::<Vec<_>>());
        assert!(shard(3, 4).contains(&3) && shard(4, 5).is_empty());

        let dir = std::env::temp_dir().join(format!("dsgrid-sweep-groups-{}", std::process::id()));
        let quiet = |_: u64, _: u64| {};
        // Every item file of the folder `name`, checked.
        let items_of = |name: &str| {
            let resume = Claim {
                resume: true,
                force: false,
            };
            folder::claim(&dir.join(name), &s, resume)
                .unwrap()
                .0
                .items()
                .unwrap()
        };
        // item, point, seed, the axis, rmse, convergence (cycle_ms and item_s left out).
        let head = |items: &[folder::ItemFile]| -> Vec<Vec<String>> {
            items
                .iter()
                .map(|i| i.row.split(',').take(6).map(String::from).collect())
                .collect()
        };
        let _ = std::fs::remove_dir_all(dir.join("whole"));
        run(&s, &dir.join("whole"), Claim::default(), None, &quiet).unwrap();
        let whole_items = items_of("whole");
        let together = head(&whole_items);
        // The samples kept: one mover, every frame, per item; read back exactly (the RMSE
        // computed again from them is the item's, to the bit).
        let series = super::super::table::read_series(
            &dir.join("whole").join(super::super::table::SERIES),
            s.items(),
        )
        .unwrap();
        assert_eq!(series.len(), 6);
        for (row, movers) in together.iter().zip(&series) {
            assert_eq!(movers.len(), 1);
            assert_eq!(movers[0].len(), 15, "frames of 1.5 s at 10 Hz");
            let again = crate::drive::tracking::metrics::rmse_of(movers);
            assert_eq!(format!("{again}"), row[4]);
        }
        let _ = std::fs::remove_dir_all(dir.join("alone"));
        for k in 0..6 {
            // Six shards of one item each: every item alone.
            let out = dir.join("alone");
            run(
                &s,
                &out,
                Claim::default(),
                Some(Shard { index: k, count: 6 }),
                &quiet,
            )
            .unwrap();
        }
        let alone_items = items_of("alone");
        assert_eq!(together, head(&alone_items));
        let series_of = |items: &[folder::ItemFile]| -> Vec<String> {
            items.iter().map(|i| i.series.clone()).collect()
        };
        assert_eq!(series_of(&whole_items), series_of(&alone_items));
        assert!(
            together
                .iter()
                .all(|r| r[4].parse::<f64>().unwrap().is_finite()),
            "{together:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn shards_parse() {
        assert_eq!(Shard::parse("2/5"), Ok(Shard { index: 2, count: 5 }));
        for bad in ["5/5", "1", "a/2", "0/0", "-1/3", ""] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_shard_comes_from_the_scheduler() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |name: &str| {
                vars.iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, v)| v.to_string())
            }
        };
        const SLURM: &[(&str, &str)] = &[
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(
            Shard::from_env(env(SLURM)),
            Ok(Shard { index: 2, count: 4 })
        );
        const K8S: &[(&str, &str)] = &[("JOB_COMPLETION_INDEX", "0"), ("DSGRID_SHARD_COUNT", "2")];
        assert_eq!(Shard::from_env(env(K8S)), Ok(Shard { index: 0, count: 2 }));
        const PARALLEL: &[(&str, &str)] = &[("PARALLEL_SEQ", "3"), ("DSGRID_SHARD_COUNT", "3")];
        assert_eq!(
            Shard::from_env(env(PARALLEL)),
            Ok(Shard { index: 2, count: 3 })
        );
        for (vars, says) in [
            (&[][..], "no shard in the environment"),
            (&[("JOB_COMPLETION_INDEX", "1")][..], "DSGRID_SHARD_COUNT"),
            (
                &[("SLURM_ARRAY_TASK_ID", "1")][..],
                "SLURM_ARRAY_TASK_COUNT",
            ),
            (
                &[("PARALLEL_SEQ", "4"), ("DSGRID_SHARD_COUNT", "3")][..],
                "not below the 3 shards",
            ),
            (&[("PARALLEL_SEQ", "x")][..], "expected a whole number"),
        ] {
            let e = Shard::from_env(env(vars)).unwrap_err();
            assert!(e.contains(says), "{vars:?}: {e}");
        }
    }
}
