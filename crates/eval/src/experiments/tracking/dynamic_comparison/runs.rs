//! One run of every tracker on a case, and what it counts: the dynamic-cell classification
//! against the truth, the map's occupancy.

use dsgrid_fusion::{GridGeometry, PipelineConfig};
use dsgrid_sim::Simulator;

use crate::cost::Meter;
use crate::dynamic::cells_in_polygon;

use super::cases::*;
use super::scores::*;
use super::seen::Seen;
use crate::drive::tracking::*;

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
pub(super) struct TrackerRun {
    pub(super) samples: Vec<Vec<Sample>>,
    pub(super) cycle_ms: Vec<f64>,
    pub(super) counts: Counts,
    /// The scores against what the sensor saw, and per object (the `scores` module).
    pub(super) scores: Scores,
    /// The DS map at the last frame (shared by the trackers of a run): its OCC cells within
    /// one cell of the truth's OCC, and all its OCC cells.
    pub(super) map_occ: (u64, u64),
}

/// The DS map's OCC cells at the end of a run against the analytic truth then (static
/// objects and movers): (those within one cell of a truth OCC cell, all of them). A map
/// that smears objects as the vehicle moves has OCC cells where nothing is.
pub(super) fn map_occupancy(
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

/// Runs case `c`'s run `r`: the three trackers on one simulation.
pub(super) fn run_one(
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
    let mut seen = Seen::new(sim, &tc.label, TRACKERS.len());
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
            let per_tracker = seen.frame((k, sim), frame, mapper, (occ, (c0, r0)), &tc.label);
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
            seen.cells(&per_tracker, occ);
            let x = frame.ego_true.rotation * nalgebra::Vector3::x();
            let heading = [f64::from(x.x), f64::from(x.y)];
            let norm = heading[0].hypot(heading[1]).max(1e-12);
            let heading = [heading[0] / norm, heading[1] / norm];
            for (k, cells) in per_tracker.iter().enumerate() {
                let dynamic: Vec<u32> = cells.dynamic.iter().map(|v| v.index).collect();
                counts[k].add(&dynamic, &footprint);
                counts[k].add_static(&cells.dynamic, (occ, &young), heading);
            }
        },
        Some(meter),
    );
    runs.into_iter()
        .zip(counts)
        .zip(seen.scores)
        .map(|((run, counts), scores)| TrackerRun {
            samples: run.samples,
            cycle_ms: run.cycle_ms,
            counts,
            scores,
            map_occ,
        })
        .collect()
}
