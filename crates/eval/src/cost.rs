//! What a run costs: the wall-clock and CPU time of each experiment, and of the stages inside
//! it (simulate, fuse, track, score, draw, write), so that the next regression is visible the
//! day it lands.
//!
//! `reproduce` runs the experiments one after another, each using every worker thread, and
//! takes an experiment's CPU time as the process's CPU time (user + system, all threads) over
//! its run: nothing else runs meanwhile, so none of it belongs to another experiment.
//!
//! Inside an experiment a [`Meter`] records stages in two ways, and says which:
//! - a **phase** ([`Meter::phase`]) is a stretch of the experiment's own sequential work
//!   (the work it hands to other threads included): its wall time is the time it took, its
//!   CPU the process's over that time; phases must not overlap;
//! - a **task** ([`Meter::task`]) is one piece of work among many run in parallel (a seed of
//!   a Monte-Carlo loop): its CPU is the calling thread's, and both times are summed over the
//!   tasks, so a task's wall column is busy time, not elapsed time. A thread that waits
//!   inside a task for work it handed out may run a piece of another task meanwhile (that
//!   is how the thread pool keeps busy), and that piece counts in the waiting task's stage:
//!   the split between task stages is approximate; the experiment's total is not.
//!
//! A task may also run inside a phase (a piece of the phase's parallel work measured apart):
//! it is recorded *within* that phase (`cost.csv`'s `within` column) and its time is part of
//! the phase's, not added to it — the report lists it in brackets after its phase, so the
//! top-level stages add up to at most the experiment's total. (`fuse: octomap`, the OctoMap
//! baseline's share of a mapping run's `fuse`, is such a task.)
//!
//! Times of several calls of one stage add up.

use std::sync::Mutex;
use std::time::Instant;

use cpu_time::{ProcessTime, ThreadTime};

/// How a stage was measured (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageKind {
    /// Sequential work of the experiment: elapsed wall time, process CPU time.
    Phase,
    /// Work run in parallel with other tasks: busy time and thread CPU time, summed.
    Task,
}

impl StageKind {
    /// The name in `cost.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            StageKind::Phase => "phase",
            StageKind::Task => "task",
        }
    }
}

/// The time one stage took.
#[derive(Debug, Clone, PartialEq)]
pub struct StageCost {
    /// The stage's name: simulate, fuse, track, score, draw, write, …
    pub stage: &'static str,
    /// How it was measured.
    pub kind: StageKind,
    /// Wall-clock seconds (busy seconds summed over tasks).
    pub wall_s: f64,
    /// CPU seconds.
    pub cpu_s: f64,
    /// Calls measured.
    pub calls: u64,
    /// The phase it ran within (a task run while a phase was under way), if any.
    pub within: Option<&'static str>,
}

/// What one experiment cost.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Cost {
    /// The experiment's id.
    pub id: String,
    /// Wall-clock seconds of the whole experiment.
    pub wall_s: f64,
    /// CPU seconds of the whole experiment (all threads).
    pub cpu_s: f64,
    /// Its stages, in the order they were first measured.
    pub stages: Vec<StageCost>,
}

/// The process's CPU time in seconds (0 where the platform does not tell).
fn process_cpu() -> f64 {
    ProcessTime::try_now().map_or(0.0, |t| t.as_duration().as_secs_f64())
}

/// The calling thread's CPU time in seconds (0 where the platform does not tell).
fn thread_cpu() -> f64 {
    ThreadTime::try_now().map_or(0.0, |t| t.as_duration().as_secs_f64())
}

/// Measures an experiment and its stages (module docs).
#[derive(Debug)]
pub struct Meter {
    wall: Instant,
    cpu: f64,
    stages: Mutex<Vec<StageCost>>,
    /// The phase under way, if any (phases are sequential).
    current: Mutex<Option<&'static str>>,
}

impl Default for Meter {
    fn default() -> Meter {
        Meter::start()
    }
}

impl Meter {
    /// Starts measuring now.
    pub fn start() -> Meter {
        Meter {
            wall: Instant::now(),
            cpu: process_cpu(),
            stages: Mutex::new(Vec::new()),
            current: Mutex::new(None),
        }
    }

    fn add(
        &self,
        stage: &'static str,
        kind: StageKind,
        within: Option<&'static str>,
        (wall_s, cpu_s): (f64, f64),
    ) {
        let mut stages = self.stages.lock().unwrap_or_else(|e| e.into_inner());
        match stages
            .iter_mut()
            .find(|s| s.stage == stage && s.kind == kind && s.within == within)
        {
            Some(s) => {
                s.wall_s += wall_s;
                s.cpu_s += cpu_s;
                s.calls += 1;
            }
            None => stages.push(StageCost {
                stage,
                kind,
                wall_s,
                cpu_s,
                calls: 1,
                within,
            }),
        }
    }

    /// Runs `f` as (part of) the sequential phase `stage` and returns its result.
    pub fn phase<T>(&self, stage: &'static str, f: impl FnOnce() -> T) -> T {
        let set = |v| *self.current.lock().unwrap_or_else(|e| e.into_inner()) = v;
        set(Some(stage));
        let out = self.measure(stage, StageKind::Phase, None, process_cpu, f);
        set(None);
        out
    }

    /// Runs `f` as one task of the parallel stage `stage` and returns its result.
    pub fn task<T>(&self, stage: &'static str, f: impl FnOnce() -> T) -> T {
        let within = *self.current.lock().unwrap_or_else(|e| e.into_inner());
        self.measure(stage, StageKind::Task, within, thread_cpu, f)
    }

    /// Runs `f`, adding its wall time and the CPU time `cpu` tells to `stage`.
    fn measure<T>(
        &self,
        stage: &'static str,
        kind: StageKind,
        within: Option<&'static str>,
        cpu: fn() -> f64,
        f: impl FnOnce() -> T,
    ) -> T {
        let (wall, cpu0) = (Instant::now(), cpu());
        let out = f();
        self.add(
            stage,
            kind,
            within,
            (wall.elapsed().as_secs_f64(), (cpu() - cpu0).max(0.0)),
        );
        out
    }

    /// What was measured so far, as experiment `id`'s cost.
    pub fn finish(&self, id: &str) -> Cost {
        let stages = self.stages.lock().unwrap_or_else(|e| e.into_inner());
        Cost {
            id: id.to_string(),
            wall_s: self.wall.elapsed().as_secs_f64(),
            cpu_s: (process_cpu() - self.cpu).max(0.0),
            stages: stages.clone(),
        }
    }
}

/// `f` as a task of `stage` of `meter`, or just `f` without a meter.
pub fn task<T>(meter: Option<&Meter>, stage: &'static str, f: impl FnOnce() -> T) -> T {
    match meter {
        Some(m) => m.task(stage, f),
        None => f(),
    }
}

/// Header of `cost.csv`.
pub const CSV_HEADER: &str = "experiment,stage,kind,within,calls,wall_s,cpu_s";

/// `cost.csv`: per experiment a row `total` and a row per stage.
pub fn csv(costs: &[Cost]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for c in costs {
        s.push_str(&format!(
            "{},total,experiment,,1,{:.3},{:.3}\n",
            c.id, c.wall_s, c.cpu_s
        ));
        for st in &c.stages {
            s.push_str(&format!(
                "{},{},{},{},{},{:.3},{:.3}\n",
                c.id,
                st.stage,
                st.kind.as_str(),
                st.within.unwrap_or(""),
                st.calls,
                st.wall_s,
                st.cpu_s
            ));
        }
    }
    s
}

/// The stages of `c` in a few words: "fuse 30.2 s (octomap 11.0 s), simulate 12.1 s" (CPU
/// seconds, the largest first; the tasks run within a phase in brackets after it, part of
/// its time), so the top-level stages add up to at most the total.
pub fn stages_summary(c: &Cost) -> String {
    fn by_cpu(mut st: Vec<&StageCost>) -> Vec<&StageCost> {
        st.sort_by(|a, b| b.cpu_s.total_cmp(&a.cpu_s));
        st
    }
    by_cpu(c.stages.iter().filter(|s| s.within.is_none()).collect())
        .iter()
        .map(|s| {
            let inner = by_cpu(
                c.stages
                    .iter()
                    .filter(|t| s.kind == StageKind::Phase && t.within == Some(s.stage))
                    .collect(),
            );
            let mut text = format!("{} {:.1} s", s.stage, s.cpu_s);
            if !inner.is_empty() {
                let parts: Vec<String> = inner
                    .iter()
                    .map(|t| {
                        format!(
                            "{} {:.1} s",
                            t.stage.rsplit(": ").next().unwrap_or(t.stage),
                            t.cpu_s
                        )
                    })
                    .collect();
                text.push_str(&format!(" ({})", parts.join(", ")));
            }
            text
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Busy work of about `ms` milliseconds of CPU.
    fn spin(ms: u64) -> u64 {
        let until = Instant::now() + std::time::Duration::from_millis(ms);
        let mut x = 1u64;
        while Instant::now() < until {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
        }
        x
    }

    #[test]
    fn phases_and_tasks_add_up_per_stage() {
        let m = Meter::start();
        m.phase("simulate", || spin(30));
        m.phase("fuse", || spin(20));
        m.phase("simulate", || spin(30));
        let r: Vec<u64> = (0..4).map(|_| m.task("track", || spin(10))).collect();
        assert_eq!(r.len(), 4);
        let c = m.finish("x");
        assert_eq!(c.id, "x");
        let names: Vec<(&str, StageKind, u64)> = c
            .stages
            .iter()
            .map(|s| (s.stage, s.kind, s.calls))
            .collect();
        assert_eq!(
            names,
            [
                ("simulate", StageKind::Phase, 2),
                ("fuse", StageKind::Phase, 1),
                ("track", StageKind::Task, 4)
            ]
        );
        let sim = &c.stages[0];
        // Busy loops: the CPU is at least most of the wall time, and the stages' walls
        // are what they spun, within scheduling slack.
        assert!(sim.wall_s >= 0.06 && sim.wall_s < 1.0, "{sim:?}");
        assert!(c.stages[2].wall_s >= 0.04, "{:?}", c.stages[2]);
        assert!(c.wall_s >= 0.115, "{c:?}");
        let stage_wall: f64 = c.stages.iter().map(|s| s.wall_s).sum();
        assert!(c.wall_s >= stage_wall - 1e-9, "{c:?}");
        if ProcessTime::try_now().is_ok() {
            assert!(c.cpu_s >= 0.05, "{c:?}");
        }
        let table = csv(std::slice::from_ref(&c));
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert!(lines[1].starts_with("x,total,experiment,,1,"));
        assert!(lines[2].starts_with("x,simulate,phase,,2,"));
        assert!(lines[4].starts_with("x,track,task,,4,"));
        assert_eq!(lines.len(), 5);
        let summary = stages_summary(&c);
        assert!(
            summary.contains("simulate") && summary.contains("track"),
            "{summary}"
        );
    }

    /// A task run while a phase is under way is recorded within it and listed in brackets
    /// after it, not beside it: the top-level stages do not count it twice.
    #[test]
    fn tasks_within_a_phase_are_part_of_it() {
        let m = Meter::start();
        m.phase("track", || {
            m.task("simulate", || spin(10));
            m.task("track", || spin(10))
        });
        m.task("score", || spin(5));
        let c = m.finish("x");
        let within: Vec<(&str, Option<&str>)> =
            c.stages.iter().map(|s| (s.stage, s.within)).collect();
        assert_eq!(
            within,
            [
                ("simulate", Some("track")),
                ("track", Some("track")),
                ("track", None),
                ("score", None)
            ]
        );
        let summary = stages_summary(&c);
        assert!(summary.starts_with("track "), "{summary}");
        assert!(
            summary.contains(" s (") && summary.matches("simulate").count() == 1,
            "{summary}"
        );
        assert!(summary.ends_with(" s"), "{summary}");
        let lines = csv(std::slice::from_ref(&c));
        assert!(lines.contains("x,simulate,task,track,1,"), "{lines}");
    }
}
