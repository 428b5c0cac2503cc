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

use rayon::prelude::*;

use dsgrid_fusion::trackers::{TrackerKind, TrackerSpec};
use dsgrid_fusion::{GridGeometry, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

use crate::cost::Meter;
use crate::dynamic::cells_in_polygon;
use crate::output::{f, Claim, ExperimentReport, OutDir, Progress};
use crate::plot::{write_figure, LineChart, Series, PALETTE};
use crate::verdict::Effect;
use crate::EvalError;

use crate::drive::tracking::*;

/// The trackers compared, in table order: (id, label). Besides the three the thesis's
/// question asks about, variants that test the explanations: the HBOF with four times the
/// particles (is the budget what a car lacks?) and twice the acceleration noise (is the lag
/// how fast the velocity hypotheses may change?), and the DS-DOGM with four times the
/// particles and births (its particles carry the static mass too: is the budget what makes
/// it call structure dynamic?).
pub const TRACKERS: [(&str, &str); 6] = [
    ("hbof", "HBOF"),
    ("hbof_cp", "HBOF + cross-punishment"),
    ("hbof_4n", "HBOF, 4 × N"),
    ("hbof_2a", "HBOF, 2 × σ_a"),
    ("dogm", "DS-DOGM"),
    ("dogm_4n", "DS-DOGM, 4 × N"),
];

/// The trackers of run `r`, in [`TRACKERS`] order: every seed offset by `r`; the DS-DOGM
/// at the HBOF's particle count N (and at 4 × N with 4 × the births).
fn specs(tc: &TrackingConfig, r: u64) -> [TrackerSpec; 6] {
    let h = dsgrid_fusion::hbof::HbofParams {
        seed: tc.hbof.seed.wrapping_add(r),
        ..tc.hbof
    };
    let d = dsgrid_fusion::dogm::DogmParams {
        particles: tc.hbof.particles,
        seed: tc.dogm.seed.wrapping_add(r),
        ..tc.dogm
    };
    let dogm = TrackerSpec::Dogm(d);
    let dogm_4n = TrackerSpec::Dogm(dsgrid_fusion::dogm::DogmParams {
        particles: 4 * d.particles,
        newborn_particles: 4 * d.newborn_particles,
        ..d
    });
    use dsgrid_fusion::hbof::HbofParams as P;
    [
        TrackerSpec::Hbof(P {
            cross_punishment: false,
            ..h
        }),
        TrackerSpec::Hbof(P {
            cross_punishment: true,
            ..h
        }),
        TrackerSpec::Hbof(P {
            cross_punishment: false,
            particles: 4 * h.particles,
            ..h
        }),
        TrackerSpec::Hbof(P {
            cross_punishment: false,
            accel_std: 2.0 * h.accel_std,
            ..h
        }),
        dogm,
        dogm_4n,
    ]
}

/// One case of the comparison.
pub struct Case {
    /// Id in the CSVs.
    pub id: &'static str,
    /// Label in tables and figures.
    pub label: String,
    /// The scene.
    pub scenario: Scenario,
    /// The tracking grid (fixed, or following the vehicle).
    pub grid: TrackingGrid,
    /// Monte-Carlo runs.
    pub runs: usize,
    /// Frames tracked (all when None).
    pub frames: Option<usize>,
    /// A step response (convergence is measured) rather than a continuous motion (lag is).
    pub step: bool,
}

/// The cases: the moving box and the pedestrians once each (their own grids), the three
/// step responses `runs` times, and the drive through traffic once (its grid following the
/// vehicle).
pub fn cases(
    (moving_box, box_grid): (Scenario, GridGeometry),
    (pedestrians, walk_grid): (Scenario, GridGeometry),
    (traffic, traffic_grid): (Scenario, TrackingGrid),
    resolution: f64,
    runs: usize,
    frames: Option<usize>,
) -> Result<Vec<Case>, EvalError> {
    let motion = |v: f64| (40.0 / v).min(3.5);
    let step = |id, label: &str, speed: f64, half: [f64; 3], y: f64| -> Result<Case, EvalError> {
        Ok(Case {
            id,
            label: label.into(),
            scenario: step_scene(speed, half, y, motion(speed))?,
            grid: path_grid(speed, motion(speed), y, resolution).into(),
            runs,
            frames: None,
            step: true,
        })
    };
    Ok(vec![
        Case {
            id: "moving_box",
            label: "moving box (sine)".into(),
            scenario: moving_box,
            grid: box_grid.into(),
            runs: 1,
            frames,
            step: false,
        },
        Case {
            id: "pedestrians",
            label: "pedestrians".into(),
            scenario: pedestrians,
            grid: walk_grid.into(),
            runs: 1,
            frames,
            step: false,
        },
        step(
            "step_box",
            "0.5 m box, 5 m/s step",
            5.0,
            [0.25, 0.25, 0.5],
            2.0,
        )?,
        step("step_car", "4.5 × 1.8 m car, 5 m/s step", 5.0, CAR, 3.0)?,
        step(
            "step_car_fast",
            "4.5 × 1.8 m car, 15 m/s step",
            15.0,
            CAR,
            3.0,
        )?,
        Case {
            id: "traffic",
            label: "driving 10 m/s through traffic (grid following the vehicle)".into(),
            scenario: traffic,
            grid: traffic_grid,
            runs: 1,
            frames,
            step: false,
        },
    ])
}

/// Half extents of the car-sized object, m.
pub const CAR: [f64; 3] = [2.25, 0.9, 0.75];

/// Dynamic-cell classification counts: (true positives, false positives, false negatives).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counts {
    /// Dynamic cells on a mover's footprint.
    pub tp: u64,
    /// Dynamic cells off every footprint.
    pub fp: u64,
    /// Footprint cells not listed as dynamic.
    pub fn_: u64,
    /// Cells of static structure (under the scene's static objects), summed over frames.
    pub static_cells: u64,
    /// Dynamic cells on static structure.
    pub static_fp: u64,
    /// Of those, the ones whose mean velocity points within 45° of the vehicle's heading.
    pub static_fp_along: u64,
    /// Summed over those on static structure: their mean speed, m/s.
    pub static_fp_speed: f64,
    /// Cells of static structure the DS map first read as known at most
    /// `YOUNG_FRAMES` (5) frames before, summed over frames.
    pub static_young: u64,
    /// Dynamic cells on static structure among those.
    pub static_fp_young: u64,
}

/// How many frames after the DS map first reads a cell as known (occupied or free) the cell
/// counts as newly seen (0.5 s at 10 Hz).
pub const YOUNG_FRAMES: usize = 5;

impl Counts {
    /// Counts one frame: `dynamic` and `footprint` sorted and deduplicated.
    pub fn add(&mut self, dynamic: &[u32], footprint: &[u32]) {
        let hits = dynamic
            .iter()
            .filter(|c| footprint.binary_search(c).is_ok())
            .count() as u64;
        self.tp += hits;
        self.fp += dynamic.len() as u64 - hits;
        self.fn_ += footprint.len() as u64 - hits;
    }

    /// Counts one frame's dynamic cells on static structure (`structure` sorted), with the
    /// direction of each one's velocity against the vehicle's `heading` (a unit vector).
    pub fn add_static(
        &mut self,
        dynamic: &[dsgrid_fusion::tracker::CellVelocity],
        (structure, young): (&[u32], &[u32]),
        heading: [f64; 2],
    ) {
        self.static_cells += structure.len() as u64;
        self.static_young += young.len() as u64;
        self.static_fp_young += dynamic
            .iter()
            .filter(|c| young.binary_search(&c.index).is_ok())
            .count() as u64;
        for c in dynamic
            .iter()
            .filter(|c| structure.binary_search(&c.index).is_ok())
        {
            let speed = c.mean[0].hypot(c.mean[1]);
            self.static_fp += 1;
            self.static_fp_speed += speed;
            let along = c.mean[0] * heading[0] + c.mean[1] * heading[1];
            self.static_fp_along += u64::from(along >= speed * std::f64::consts::FRAC_1_SQRT_2);
        }
    }

    /// Share of the dynamic cells on static structure whose velocity points within 45° of
    /// the vehicle's heading (a quarter if the directions were uniform; NaN without any).
    pub fn static_along_share(&self) -> f64 {
        self.static_fp_along as f64 / self.static_fp as f64
    }

    /// How much likelier a newly seen cell of static structure is to be called dynamic than
    /// one of static structure at large: (dynamic among the newly seen / newly seen) over
    /// (dynamic / all); 1 when age does not matter (NaN without any).
    pub fn static_young_ratio(&self) -> f64 {
        (self.static_fp_young as f64 / self.static_young as f64)
            / (self.static_fp as f64 / self.static_cells as f64)
    }

    /// Mean speed of the dynamic cells on static structure, m/s (NaN without any).
    pub fn static_mean_speed(&self) -> f64 {
        self.static_fp_speed / self.static_fp as f64
    }

    /// Share of static-structure cells listed as dynamic (NaN without structure).
    pub fn static_share(&self) -> f64 {
        self.static_fp as f64 / self.static_cells as f64
    }

    /// Adds another run's counts.
    pub fn merge(&mut self, o: &Counts) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.fn_ += o.fn_;
        self.static_cells += o.static_cells;
        self.static_fp += o.static_fp;
        self.static_fp_along += o.static_fp_along;
        self.static_fp_speed += o.static_fp_speed;
        self.static_young += o.static_young;
        self.static_fp_young += o.static_fp_young;
    }

    /// (precision, recall, F1); NaN where undefined.
    pub fn scores(&self) -> (f64, f64, f64) {
        let (tp, fp, fn_) = (self.tp as f64, self.fp as f64, self.fn_ as f64);
        let p = tp / (tp + fp);
        let r = tp / (tp + fn_);
        (p, r, 2.0 * p * r / (p + r))
    }
}

/// One tracker's run of one case.
#[derive(Debug, Clone, Default)]
struct TrackerRun {
    samples: Vec<Vec<Sample>>,
    cycle_ms: Vec<f64>,
    counts: Counts,
    /// The DS map at the last frame (shared by the trackers of a run): its OCC cells within
    /// one cell of the truth's OCC, and all its OCC cells.
    map_occ: (u64, u64),
}

/// The DS map's OCC cells at the end of a run against the analytic truth then (static
/// objects and movers): (those within one cell of a truth OCC cell, all of them). A map
/// that smears objects as the vehicle moves has OCC cells where nothing is.
fn map_occupancy(
    grid: &dsgrid_fusion::EvidentialGrid,
    truth: &[dsgrid_fusion::CellState],
) -> (u64, u64) {
    use dsgrid_fusion::CellState::Occupied;
    let g = grid.geometry();
    let (w, h) = (g.width, g.height);
    let (mut near, mut all) = (0, 0);
    for i in 0..g.len() {
        if grid.state_at(i) != Occupied {
            continue;
        }
        all += 1;
        let (ix, iy) = (i % w, i / w);
        let hit = (iy.saturating_sub(1)..=(iy + 1).min(h - 1)).any(|y| {
            (ix.saturating_sub(1)..=(ix + 1).min(w - 1)).any(|x| truth[y * w + x] == Occupied)
        });
        near += u64::from(hit);
    }
    (near, all)
}

/// Frames from this time on are scored (the trackers start with no particles; a step
/// starts at t = 0).
pub const SCORED_FROM_S: f64 = 1.0;

/// Runs case `c`'s run `r`: the three trackers on one simulation.
fn run_one(
    c: &Case,
    base: &Simulator,
    pipeline: &PipelineConfig,
    tc: &TrackingConfig,
    r: usize,
    meter: &Meter,
) -> Vec<TrackerRun> {
    let sim = if r == 0 {
        None
    } else {
        Some(meter.task("simulate", || {
            base.reseeded(c.scenario.seed.wrapping_add(r as u64))
        }))
    };
    let sim = sim.as_ref().unwrap_or(base);
    let specs = specs(tc, r as u64);
    let mut counts = [Counts::default(); TRACKERS.len()];
    let band = pipeline.ground.band;
    // The static truth where the grid is (recomputed when it moves) and its OCC cells.
    let mut structure: Option<(GridGeometry, Vec<dsgrid_fusion::CellState>, Vec<u32>)> = None;
    // Per world cell of static structure: the frame the DS map first read it as known.
    let mut first_known: std::collections::HashMap<(i64, i64), usize> = Default::default();
    let mut map_occ = (0, 0);
    let runs = track_on(
        sim,
        pipeline,
        &specs,
        c.grid,
        c.frames,
        &mut |k, n, frame, mapper| {
            let g = mapper.geometry();
            if structure.as_ref().is_none_or(|s| s.0 != g) {
                let states = crate::truth::analytic_static(sim, &band, &g);
                let occ = (0..g.len() as u32)
                    .filter(|&i| states[i as usize] == dsgrid_fusion::CellState::Occupied)
                    .collect();
                structure = Some((g, states, occ));
            }
            let (_, states, occ) = structure.as_ref().expect("computed above");
            if k + 1 == n {
                let truth = crate::truth::analytic(sim, states, &band, &g, frame.time);
                map_occ = map_occupancy(mapper.grid(), &truth);
            }
            let lattice = |v: f64| (v / g.resolution).round() as i64;
            let (c0, r0) = (lattice(g.origin_x), lattice(g.origin_y));
            let young: Vec<u32> = occ
                .iter()
                .copied()
                .filter(|&i| {
                    let key = (
                        c0 + (i as usize % g.width) as i64,
                        r0 + (i as usize / g.width) as i64,
                    );
                    let known =
                        mapper.grid().state_at(i as usize) != dsgrid_fusion::CellState::Unknown;
                    let first = match first_known.get(&key) {
                        Some(&f) => Some(f),
                        None if known => {
                            first_known.insert(key, k);
                            Some(k)
                        }
                        None => None,
                    };
                    first.is_some_and(|f| k - f <= YOUNG_FRAMES)
                })
                .collect();
            if frame.time < SCORED_FROM_S {
                return;
            }
            let mut footprint: Vec<u32> = frame
                .movers
                .iter()
                .flat_map(|m| cells_in_polygon(&m.footprint, &g))
                .collect();
            footprint.sort_unstable();
            footprint.dedup();
            let x = frame.ego_true.rotation * nalgebra::Vector3::x();
            let heading = [f64::from(x.x), f64::from(x.y)];
            let norm = heading[0].hypot(heading[1]).max(1e-12);
            let heading = [heading[0] / norm, heading[1] / norm];
            for (k, t) in mapper.trackers.iter().enumerate() {
                let cells = t.cell_velocities();
                let dynamic: Vec<u32> = cells.iter().map(|v| v.index).collect();
                counts[k].add(&dynamic, &footprint);
                counts[k].add_static(&cells, (occ, &young), heading);
            }
        },
        Some(meter),
    );
    runs.into_iter()
        .zip(counts)
        .map(|(run, counts)| TrackerRun {
            samples: run.samples,
            cycle_ms: run.cycle_ms,
            counts,
            map_occ,
        })
        .collect()
}

/// One tracker's numbers on one case.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Case id.
    pub case: &'static str,
    /// Tracker id.
    pub tracker: &'static str,
    /// Runs.
    pub runs: usize,
    /// Velocity RMSE, m/s.
    pub rmse: f64,
    /// Lag of the estimate, s (continuous cases; the mean over movers).
    pub lag: Option<f64>,
    /// Convergence time per run, s (step cases; never-converged runs at the run's end + one
    /// frame), and whether each converged.
    pub convergence: Vec<(f64, bool)>,
    /// Classification counts.
    pub counts: Counts,
    /// NEES values of the scored, detected samples with a regular covariance.
    pub nees: Vec<f64>,
    /// Mean tracker cycle, ms.
    pub cycle_ms: f64,
    /// Median over runs of the velocity spread on the object at 1 s after the start.
    pub spread_1s: f64,
    /// Share of the DS map's OCC cells at each run's end within one cell of the truth's
    /// (over the runs; NaN without OCC cells).
    pub map_precision: f64,
}

impl Row {
    fn of(c: &Case, tracker: &'static str, runs: &[TrackerRun], dt: f64) -> Row {
        let scored = || {
            runs.iter()
                .flat_map(|r| r.samples.iter().flatten())
                .filter(|s| s.time >= SCORED_FROM_S)
        };
        let rmse =
            rms(scored().map(|s| (s.estimate[0] - s.truth[0]).hypot(s.estimate[1] - s.truth[1])));
        let lag = (!c.step)
            .then(|| {
                let lags: Vec<f64> = runs[0]
                    .samples
                    .iter()
                    .filter_map(|m| {
                        let end = m.last()?.time;
                        let margin = MAX_LAG_S + dt;
                        turn_lag(m, (SCORED_FROM_S + margin, end - margin), dt)
                    })
                    .collect();
                (!lags.is_empty()).then(|| mean(&lags))
            })
            .flatten();
        let convergence = if c.step {
            runs.iter()
                .map(|r| {
                    let t = run_convergence(&r.samples);
                    let end = r
                        .samples
                        .first()
                        .and_then(|m| m.last())
                        .map_or(0.0, |s| s.time);
                    (t, t <= end)
                })
                .collect()
        } else {
            Vec::new()
        };
        let mut counts = Counts::default();
        for r in runs {
            counts.merge(&r.counts);
        }
        let (near, all) = runs
            .iter()
            .fold((0, 0), |a, r| (a.0 + r.map_occ.0, a.1 + r.map_occ.1));
        let spreads: Vec<f64> = runs
            .iter()
            .filter_map(|r| {
                let m = r.samples.first()?;
                m.iter()
                    .find(|s| s.time >= SCORED_FROM_S - 1e-9)
                    .map(|s| s.spread)
            })
            .collect();
        let cycles: Vec<f64> = runs
            .iter()
            .flat_map(|r| r.cycle_ms.iter().copied())
            .collect();
        Row {
            case: c.id,
            tracker,
            runs: runs.len(),
            rmse,
            lag,
            convergence,
            counts,
            nees: scored().filter_map(nees).collect(),
            cycle_ms: mean(&cycles),
            spread_1s: quantile(&spreads, 0.5),
            map_precision: near as f64 / all as f64,
        }
    }

    /// Median convergence time over the runs that converged, s (NaN without).
    pub fn median_converged(&self) -> f64 {
        let t: Vec<f64> = self
            .convergence
            .iter()
            .filter(|c| c.1)
            .map(|c| c.0)
            .collect();
        quantile(&t, 0.5)
    }

    /// Runs that never converged.
    pub fn never(&self) -> usize {
        self.convergence.iter().filter(|c| !c.1).count()
    }

    /// Quantile `q` of the convergence times, never-converged runs counted as their end.
    pub fn convergence_quantile(&self, q: f64) -> f64 {
        let t: Vec<f64> = self.convergence.iter().map(|c| c.0).collect();
        quantile(&t, q)
    }

    /// Mean NEES (NaN without samples).
    pub fn nees_mean(&self) -> f64 {
        if self.nees.is_empty() {
            f64::NAN
        } else {
            mean(&self.nees)
        }
    }
}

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

/// Steps of each stretch of the traffic drive the aliasing comparison carries a grid
/// through (2 s at 10 Hz: 20 m at the drive's speed, a third of the grid's length).
pub const ALIASING_HORIZON: usize = 20;

/// `aliasing.csv`: the ways to carry a grid through the traffic drive, against the exact
/// occupancy at each stretch's end.
fn write_aliasing(out: &OutDir, a: &crate::drive::aliasing::Aliasing) -> Result<(), EvalError> {
    let nan_blank = |v: f64| {
        if v.is_finite() {
            f(v, 5)
        } else {
            String::new()
        }
    };
    let rows: Vec<Vec<String>> = [
        ("axis_aligned_whole_cells", a.aligned),
        ("rotating_bilinear", a.rotating_bilinear),
        ("rotating_nearest", a.rotating_nearest),
    ]
    .iter()
    .map(|(way, c)| {
        vec![
            (*way).to_string(),
            a.horizon.to_string(),
            a.stretches.to_string(),
            c.cells.to_string(),
            nan_blank(c.mean_error),
            nan_blank(c.lost),
            nan_blank(c.ghosts),
        ]
    })
    .collect();
    out.csv(
        "aliasing.csv",
        &[
            "grid",
            "steps_per_stretch",
            "stretches",
            "cells_compared",
            "mean_abs_occupancy_error",
            "occupied_lost_share",
            "free_ghost_share",
        ],
        &rows,
    )
}

/// The aliasing comparison, from its numbers.
fn aliasing_text(a: &crate::drive::aliasing::Aliasing) -> String {
    let pct = |v: f64| format!("{:.2} %", 100.0 * v);
    format!(
        "Why the grid stays axis-aligned: carrying the static world's exact occupancy with no measurement through the traffic drive, in {} stretches of {} steps, the grid that moves by whole cells arrives with a mean occupancy error of {:.4} over {} cells ({} of the occupied cells lost, {} of the free ones turned occupied); a grid turning with the vehicle and resampled each step arrives with {:.4} ({} lost, {} ghosts) by bilinear and {:.4} ({} lost, {} ghosts) by nearest-neighbour resampling (dynamic_comparison/aliasing.csv).",
        a.stretches,
        a.horizon,
        a.aligned.mean_error,
        a.aligned.cells,
        pct(a.aligned.lost),
        pct(a.aligned.ghosts),
        a.rotating_bilinear.mean_error,
        pct(a.rotating_bilinear.lost),
        pct(a.rotating_bilinear.ghosts),
        a.rotating_nearest.mean_error,
        pct(a.rotating_nearest.lost),
        pct(a.rotating_nearest.ghosts),
    )
}

/// `comparison.csv` (one row per case and tracker) and `convergence.csv` (one row per step
/// run).
fn write_tables(out: &OutDir, rows: &[Row]) -> Result<(), EvalError> {
    let opt = |v: Option<f64>, d: usize| v.map_or(String::new(), |v| f(v, d));
    let nan_blank = |v: f64, d: usize| {
        if v.is_finite() {
            f(v, d)
        } else {
            String::new()
        }
    };
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let (p, rc, f1) = r.counts.scores();
            let (lo, hi) = nees_bounds(r.nees.len().max(1));
            let above = r.nees.iter().filter(|&&v| v > CHI2_2DOF_95).count() as f64
                / r.nees.len().max(1) as f64;
            let step = !r.convergence.is_empty();
            vec![
                r.case.to_string(),
                r.tracker.to_string(),
                r.runs.to_string(),
                f(r.rmse, 4),
                opt(r.lag, 2),
                if step {
                    nan_blank(r.median_converged(), 2)
                } else {
                    String::new()
                },
                if step {
                    f(r.convergence_quantile(0.9), 2)
                } else {
                    String::new()
                },
                if step {
                    r.never().to_string()
                } else {
                    String::new()
                },
                nan_blank(p, 4),
                nan_blank(rc, 4),
                nan_blank(f1, 4),
                r.counts.tp.to_string(),
                r.counts.fp.to_string(),
                r.counts.fn_.to_string(),
                nan_blank(r.nees_mean(), 3),
                f(lo, 3),
                f(hi, 3),
                r.nees.len().to_string(),
                f(above, 4),
                nan_blank(r.spread_1s, 3),
                r.counts.static_cells.to_string(),
                r.counts.static_fp.to_string(),
                nan_blank(r.counts.static_share(), 5),
                nan_blank(r.counts.static_along_share(), 4),
                nan_blank(r.counts.static_mean_speed(), 3),
                nan_blank(r.counts.static_young_ratio(), 3),
                nan_blank(r.map_precision, 4),
                f(r.cycle_ms, 3),
            ]
        })
        .collect();
    out.csv(
        "comparison.csv",
        &[
            "case",
            "tracker",
            "runs",
            "rmse_mps",
            "lag_s",
            "convergence_median_s",
            "convergence_p90_s",
            "never_converged",
            "precision",
            "recall",
            "f1",
            "true_dynamic_cells",
            "false_dynamic_cells",
            "missed_footprint_cells",
            "nees_mean",
            "nees_mean_lo95",
            "nees_mean_hi95",
            "nees_samples",
            "nees_above_5.99_share",
            "spread_at_1s_mps",
            "static_structure_cells",
            "false_dynamic_static_cells",
            "false_dynamic_static_share",
            "false_dynamic_static_along_heading_share",
            "false_dynamic_static_mean_speed_mps",
            "false_dynamic_static_newly_seen_ratio",
            "map_occ_precision",
            "cycle_ms",
        ],
        &table,
    )?;
    let conv: Vec<Vec<String>> = rows
        .iter()
        .flat_map(|r| {
            r.convergence.iter().enumerate().map(move |(k, (t, ok))| {
                vec![
                    r.case.to_string(),
                    r.tracker.to_string(),
                    k.to_string(),
                    f(*t, 2),
                    u8::from(*ok).to_string(),
                ]
            })
        })
        .collect();
    out.csv(
        "convergence.csv",
        &["case", "tracker", "run", "convergence_s", "converged"],
        &conv,
    )
}

/// One figure per quantity: the cases along x (numbered as in the table), one marked
/// series per tracker.
fn write_figures(out: &OutDir, cases: &[Case], rows: &[Row]) -> Result<(), EvalError> {
    type Pick = fn(&Row) -> Option<f64>;
    let quantities: [(&str, &str, &str, Pick); 6] = [
        ("rmse", "Velocity RMSE", "RMSE (m/s)", |r| Some(r.rmse)),
        ("lag", "Lag of the estimate", "lag (s)", |r| r.lag),
        (
            "convergence",
            "Median convergence after the step (converged runs)",
            "time (s)",
            |r| Some(r.median_converged()).filter(|v| v.is_finite()),
        ),
        ("f1", "Dynamic-cell F1 against the footprints", "F1", |r| {
            Some(r.counts.scores().2).filter(|v| v.is_finite())
        }),
        (
            "nees",
            "Mean NEES (2 dof: 2 when consistent)",
            "mean NEES",
            |r| Some(r.nees_mean()).filter(|v| v.is_finite() && *v > 0.0),
        ),
        (
            "cycle",
            "Tracker cycle at the same particle budget",
            "cycle (ms)",
            |r| Some(r.cycle_ms),
        ),
    ];
    let x_label = cases
        .iter()
        .enumerate()
        .map(|(i, c)| format!("{} {}", i + 1, c.id))
        .collect::<Vec<_>>()
        .join(", ");
    for (stem, title, y, pick) in quantities {
        let series: Vec<Series> = TRACKERS
            .iter()
            .enumerate()
            .map(|(t, (id, label))| Series {
                label: (*label).into(),
                points: cases
                    .iter()
                    .enumerate()
                    .filter_map(|(i, c)| {
                        let row = rows.iter().find(|r| r.case == c.id && r.tracker == *id)?;
                        pick(row).map(|v| ((i + 1) as f64, v))
                    })
                    .collect(),
                color: PALETTE[t],
            })
            .collect();
        let chart = LineChart {
            title: title.into(),
            x_label: format!("case ({x_label})"),
            y_label: y.into(),
            series,
            markers: true,
            log_y: stem == "nees",
            reference_lines: if stem == "nees" {
                vec![(2.0, "consistent: 2".into())]
            } else {
                Vec::new()
            },
            ..Default::default()
        };
        write_figure(&out.stem(stem), (900, 450), &chart)?;
    }
    Ok(())
}

/// The row of `tracker` on `case`.
fn row<'a>(rows: &'a [Row], case: &str, tracker: &str) -> Option<&'a Row> {
    rows.iter().find(|r| r.case == case && r.tracker == tracker)
}

/// "0.90 s (never in 3 of 30 runs)" or "never in 30 of 30 runs".
pub fn convergence_text(r: &Row) -> String {
    let m = r.median_converged();
    let never = r.never();
    match (m.is_finite(), never) {
        (true, 0) => format!("{m:.2} s"),
        (true, n) => format!("{m:.2} s, never in {n} of {} runs", r.runs),
        (false, n) => format!("never in {n} of {} runs", r.runs),
    }
}

/// What a variant changes against `base` in runs converged: "more runs converge" or "no
/// more runs converge" beyond [`CLAIM_MARGIN`] of the runs, "fewer" the other way.
fn effect_of(base: &Row, variant: &Row) -> &'static str {
    let share = |r: &Row| (r.runs - r.never()) as f64 / r.runs.max(1) as f64;
    let d = share(variant) - share(base);
    if d >= CLAIM_MARGIN {
        "more runs converge: it is part of what the car lacks"
    } else if d <= -CLAIM_MARGIN {
        "fewer runs converge"
    } else {
        "no more runs converge: it is not what the car lacks"
    }
}

/// The answer to the thesis's question, from the numbers.
fn answer(rows: &[Row], mahalanobis: f64) -> Option<String> {
    let car = |t| row(rows, "step_car", t);
    let bx = |t| row(rows, "step_box", t);
    let (h, cp, d) = (car("hbof")?, car("hbof_cp")?, car("dogm")?);
    let (bh, bd) = (bx("hbof")?, bx("dogm")?);
    let (ph, pd) = (
        row(rows, "pedestrians", "hbof")?,
        row(rows, "pedestrians", "dogm")?,
    );
    let (h4, h2) = (car("hbof_4n")?, car("hbof_2a")?);
    let (mh, m2, md) = (
        row(rows, "moving_box", "hbof")?,
        row(rows, "moving_box", "hbof_2a")?,
        row(rows, "moving_box", "dogm")?,
    );
    let recall = |r: &Row| r.counts.scores().1;
    let lag = |r: &Row| r.lag.map_or("—".to_string(), |l| format!("{l:.2} s"));
    Some(format!(
        "The thesis asks (§5.4) whether the DS fusion method makes a difference to tracking's converging delay on objects that cover a big connected area. On the 4.5 × 1.8 m object stepping to 5 m/s the median convergence below {CONVERGED_MPS} m/s (converged runs) is {} for the HBOF, {} with cross-punishment and {} for the DS-DOGM; on the 0.5 m box {} and {}. What the HBOF lacks on the car: with 4 × N particles it converges {} ({}), with twice the acceleration noise {} ({}). One second after the step the velocity hypotheses on the car still spread {:.2} m/s (HBOF) and {:.2} m/s (DS-DOGM), {:.1}× and {:.1}× their spread on the box ({:.2} and {:.2} m/s). Both are what a tracker that refutes a velocity only where it carries mass into cells measured free should show: inside a big connected area a wrong velocity keeps landing on occupied cells, so the hypotheses of the cells that were static when the step began are not weeded out but must drift to the new speed through the motion model's noise. The moving box's estimate lags its sine by {} (HBOF), {} with twice the acceleration noise and {} (DS-DOGM). The DS-DOGM's dynamic test (v̄ᵀΣ⁻¹v̄ ≥ {}) finds few slow movers: on the pedestrians (0.75 m/s) its dynamic-cell recall is {:.3} against the HBOF's {:.3}.",
        convergence_text(h),
        convergence_text(cp),
        convergence_text(d),
        convergence_text(bh),
        convergence_text(bd),
        convergence_text(h4),
        effect_of(h, h4),
        convergence_text(h2),
        effect_of(h, h2),
        h.spread_1s,
        d.spread_1s,
        h.spread_1s / bh.spread_1s,
        d.spread_1s / bd.spread_1s,
        bh.spread_1s,
        bd.spread_1s,
        lag(mh),
        lag(m2),
        lag(md),
        f(mahalanobis, 1),
        recall(pd),
        recall(ph),
    ))
}

/// The drive through traffic, from the numbers: static structure called dynamic, the DS
/// map's smear, the velocity error.
/// Whether the DS-DOGM's particle budget causes its static false-dynamic cells, from
/// `ratio`, their share at 4 × N over the share at N: the main cause when 4 × N removes more
/// than half of it.
fn budget_verdict(ratio: f64) -> String {
    if ratio < 0.5 {
        format!(
            "the budget is the main cause, 4 × N removes {:.0} % of it",
            100.0 * (1.0 - ratio)
        )
    } else if ratio < 1.0 {
        format!(
            "the budget is not the main cause, 4 × N removes only {:.0} % of it",
            100.0 * (1.0 - ratio)
        )
    } else {
        "the budget is not the cause, 4 × N removes none of it".to_string()
    }
}

fn traffic_text(rows: &[Row], per_cell: f64) -> Option<String> {
    let r = |t| row(rows, "traffic", t);
    let (h, cp, d, d4) = (r("hbof")?, r("hbof_cp")?, r("dogm")?, r("dogm_4n")?);
    let share = |x: &Row| {
        format!(
            "{:.2} % ({} of {} cell-frames)",
            100.0 * x.counts.static_share(),
            x.counts.static_fp,
            x.counts.static_cells
        )
    };
    let direction = |x: &Row| {
        format!(
            "{:.0} % within 45° of the heading, mean speed {:.1} m/s; a cell the DS map first read within the last {YOUNG_FRAMES} frames is {:.1} × as likely to be called dynamic as structure at large",
            100.0 * x.counts.static_along_share(),
            x.counts.static_mean_speed(),
            x.counts.static_young_ratio()
        )
    };
    let ratio = d4.counts.static_share() / d.counts.static_share();
    Some(format!(
        "Driving 10 m/s through traffic on a grid that follows the vehicle (axis-aligned, whole cells): of the cells under static structure — parked cars, house fronts, poles — the HBOF lists {} as dynamic, with cross-punishment {}, the DS-DOGM {}. The static cells listed as dynamic move, by their estimate, {} (HBOF) and {} (DS-DOGM), where a quarter would point within 45° of the heading if the directions were uniform. The DS-DOGM's particles carry the static mass too, and at N its window holds {:.3} particles per cell: at 4 × N it lists {} ({:.2} × the share at N: {}), with dynamic-cell F1 {:.3} against {:.3}. At the end of the drive {:.1} % of the DS map's OCC cells lie within one cell of an object (static or moving) where the analytic truth has it. Velocity RMSE over the six movers from 1 s on: HBOF {:.2} m/s, DS-DOGM {:.2} m/s; dynamic-cell F1 {:.3} and {:.3}.",
        share(h),
        share(cp),
        share(d),
        direction(h),
        direction(d),
        per_cell,
        share(d4),
        ratio,
        budget_verdict(ratio),
        d4.counts.scores().2,
        d.counts.scores().2,
        100.0 * h.map_precision,
        h.rmse,
        d.rmse,
        h.counts.scores().2,
        d.counts.scores().2,
    ))
}

/// "The DS-DOGM converges on a car-sized object in more runs than the HBOF": per run the
/// difference of the two trackers' outcomes (1 converged, 0 never; the runs are paired: one
/// simulation), its mean over the runs against a margin of a tenth of the runs.
fn claim(rows: &[Row]) -> Option<Claim> {
    let (h, d) = (
        row(rows, "step_car", "hbof")?,
        row(rows, "step_car", "dogm")?,
    );
    let diffs: Vec<f64> = h
        .convergence
        .iter()
        .zip(&d.convergence)
        .map(|(a, b)| f64::from(u8::from(b.1)) - f64::from(u8::from(a.1)))
        .collect();
    if diffs.is_empty() {
        return None;
    }
    let effect = Effect::over_seeds(&diffs, CLAIM_MARGIN);
    Some(Claim {
        claim: "on a big connected area the DS method changes the converging delay: the DS-DOGM converges on a 4.5 × 1.8 m object in more runs than the HBOF".into(),
        figure: "§5.4".into(),
        measured: format!(
            "within the run after a 5 m/s step: HBOF {}, DS-DOGM {}; paired share of runs converged, DS-DOGM − HBOF: {} (dynamic_comparison/convergence.csv)",
            convergence_text(h),
            convergence_text(d),
            effect.describe("", 2)
        ),
        verdict: effect.verdict(),
    })
}

/// The margin of the convergence claim: a tenth of the runs.
pub const CLAIM_MARGIN: f64 = 0.1;

fn report(out: &OutDir, cases: &[Case], rows: &[Row], tc: &TrackingConfig) -> ExperimentReport {
    let mut headline = Vec::new();
    let main = ["hbof", "hbof_cp", "dogm"];
    for (id, label) in TRACKERS.into_iter().filter(|(id, _)| main.contains(id)) {
        if let Some(r) = row(rows, "step_car", id) {
            headline.push((
                format!("{label}: car 5 m/s step convergence"),
                convergence_text(r),
            ));
        }
        if let Some(r) = row(rows, "moving_box", id) {
            headline.push((
                format!("{label}: moving box RMSE, m/s / lag, s"),
                format!(
                    "{} / {}",
                    f(r.rmse, 3),
                    r.lag.map_or("—".to_string(), |l| f(l, 2))
                ),
            ));
        }
        if let Some(r) = row(rows, "pedestrians", id) {
            headline.push((
                format!("{label}: pedestrians dynamic-cell F1"),
                f(r.counts.scores().2, 3),
            ));
        }
    }
    let mut notes = vec![format!(
        "The trackers at N = {} particles (the DS-DOGM with {} births per cycle; the HBOF variants at 4 × N and at 2 × σ_a and the DS-DOGM at 4 × N test the explanations), on one simulation and grid per run; step cases {} runs each. Cases: {}. Per case and tracker: dynamic_comparison/comparison.csv; per run: convergence.csv.",
        tc.hbof.particles,
        tc.dogm.newborn_particles,
        cases.iter().find(|c| c.step).map_or(0, |c| c.runs),
        cases
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{} {}", i + 1, c.label))
            .collect::<Vec<_>>()
            .join("; ")
    )];
    notes.extend(answer(rows, tc.dogm.mahalanobis_threshold));
    let traffic_cells = cases
        .iter()
        .find(|c| c.id == "traffic")
        .map_or(0, |c| c.grid.geometry.len());
    notes.extend(traffic_text(
        rows,
        tc.hbof.particles as f64 / traffic_cells.max(1) as f64,
    ));
    let fig = |stem: &str, what: &str| {
        out.figure(
            stem,
            "§5.4",
            &format!("{what}, per case (x) and tracker (series)."),
        )
    };
    ExperimentReport {
        id: out.id.clone(),
        title: format!(
            "Dynamic trackers compared: {} against {}",
            TrackerKind::Hbof.title(),
            TrackerKind::Dogm.title()
        ),
        figures: vec![
            fig("rmse", "Velocity RMSE from 1 s on"),
            fig("lag", "Lag of the estimate behind the truth"),
            fig(
                "convergence",
                "Median convergence time after the step, over the runs that converged",
            ),
            fig("f1", "Dynamic-cell F1 against the movers' footprints"),
            fig("nees", "Mean NEES of the pooled velocity"),
            fig("cycle", "Mean tracker cycle"),
        ],
        headline,
        notes,
        claims: claim(rows).into_iter().collect(),
    }
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "dynamic_comparison",
        title: "Dynamic trackers compared: HBOF against DS-DOGM",
        thesis: "§5.4",
        runs: "HBOF without and with cross-punishment (and at 4 × N, 2 × σ_a) and the DS-DOGM on moving_box, pedestrians, three step responses (0.5 m box, 4.5 × 1.8 m car at 5 and 15 m/s; the config's runs each) and the traffic drive on a grid following the vehicle (2 runs and 40 frames when quick)",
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
            counts: Counts::default(),
            nees: Vec::new(),
            cycle_ms: 1.0,
            spread_1s: 1.0,
            map_precision: f64::NAN,
        }
    }

    /// The budget is the main cause only when 4 × N removes more than half of the static
    /// false-dynamic share; at half, or where the share grows, it is not.
    #[test]
    fn the_budget_is_the_main_cause_only_beyond_half() {
        assert_eq!(
            budget_verdict(0.46),
            "the budget is the main cause, 4 × N removes 54 % of it"
        );
        assert_eq!(
            budget_verdict(0.5),
            "the budget is not the main cause, 4 × N removes only 50 % of it"
        );
        assert_eq!(
            budget_verdict(0.9),
            "the budget is not the main cause, 4 × N removes only 10 % of it"
        );
        for grows in [1.0, 1.91] {
            assert_eq!(
                budget_verdict(grows),
                "the budget is not the cause, 4 × N removes none of it"
            );
        }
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
        let verdict = |hbof: usize, dogm: usize| {
            let mut d = with_never(dogm, 30);
            d.tracker = "dogm";
            claim(&[with_never(hbof, 30), d]).unwrap().verdict
        };
        assert_eq!(verdict(20, 5), Verdict::Holds);
        assert_eq!(verdict(5, 20), Verdict::DoesNotHold);
        assert_eq!(verdict(10, 10), Verdict::Undecided);
        // One run more is within the margin.
        assert_eq!(verdict(11, 10), Verdict::Undecided);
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
