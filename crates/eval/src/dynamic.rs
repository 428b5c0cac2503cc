//! The dynamic pipeline: evidential mapping plus cell-level tracking, frame by frame.
//!
//! Per frame: each scan is ground-separated and turned into evidence (the mapping
//! [`Pipeline`]'s own separate-and-measure, not a copy of it); the scans' evidence is
//! combined per cell (Dempster) into one measurement; the tracker steps with that
//! measurement and the grid's prior at the measured cells (after decay, before fusion —
//! K_App needs the prior); then the grid fuses the measurement and decays.

use dsgrid_fusion::cell_mass::merge_by_cell;
use dsgrid_fusion::tracker::{Tracker, TrackerInput};
use dsgrid_fusion::trackers::TrackerSpec;
use dsgrid_fusion::{CellMass, EvidentialGrid, GridGeometry, Pipeline, PipelineConfig};
use nalgebra::Point2;

use crate::bridge::WorldScan;
use crate::cost::Meter;

/// Evidential grid + cell-level trackers (any [`Tracker`]). The grid does not depend on the
/// trackers, so several trackers (variants of one run: with and without cross-punishment,
/// say, or two kinds of tracker) can share one grid: each is fed the same measurement and
/// prior it would get alone, and is bit for bit the tracker of a mapper of its own.
pub struct DynamicMapper {
    pipeline: Pipeline,
    /// The trackers, in the order they were given.
    pub trackers: Vec<Box<dyn Tracker>>,
    dt: f64,
    /// Wall time of each tracker's last step, milliseconds.
    pub last_step_ms: Vec<f64>,
    /// The last frame's measurement, sorted by cell of the grid then (what the sensor saw).
    last_measurement: Vec<CellMass>,
}

/// Combines per-scan measurements (each sorted by cell) into one, Dempster per cell: a
/// linear merge, pairwise.
pub fn combine_measurements(parts: &[Vec<CellMass>]) -> Vec<CellMass> {
    let mut acc: Vec<CellMass> = parts.first().cloned().unwrap_or_default();
    let mut out = Vec::new();
    for part in parts.iter().skip(1) {
        merge_by_cell(&acc, part, |a, b| a.dempster(&b).mass, &mut out);
        std::mem::swap(&mut acc, &mut out);
    }
    acc
}

/// Memory of the dynamic pipeline per grid cell, bytes, from its structures: the DS grid
/// (24), the tracker's per-cell state (20, the larger of the two: the DS-DOGM's occupied,
/// free and static-layer masses, its particle index and first-measured cycle; the HBOF's
/// static probabilities and particle index, 12), the measurement and prior of a cycle
/// (52), its cell updates (32).
pub const BYTES_PER_CELL: u64 = 128;
/// Memory per particle, bytes: five f32 arrays, double-buffered (40), its cell (4), the
/// draw's and the cross-punishment's scratch (12).
pub const BYTES_PER_PARTICLE: u64 = 56;

/// Refuses, before anything is allocated, a tracking grid and particle set whose memory
/// exceeds the budget ([`dsgrid_io::budget`]), naming the inputs that drive it.
pub fn check_budget(
    g: &GridGeometry,
    particles: usize,
    what: &str,
) -> Result<(), crate::EvalError> {
    let cells = g.width as f64 * g.height as f64;
    let need = dsgrid_io::budget::product(&[cells, BYTES_PER_CELL as f64]).saturating_add(
        dsgrid_io::budget::product(&[particles as f64, BYTES_PER_PARTICLE as f64]),
    );
    let driver = format!("{what}: {} and {particles} particles", g.describe());
    dsgrid_io::budget::memory("the tracker", &driver, need)?;
    Ok(())
}

impl DynamicMapper {
    /// A mapper on `geometry` running at `dt` seconds per frame, with the tracker `spec`.
    pub fn new(
        config: &PipelineConfig,
        spec: TrackerSpec,
        geometry: GridGeometry,
        dt: f64,
    ) -> DynamicMapper {
        DynamicMapper::from_specs(config, &[spec], geometry, dt)
    }

    /// A mapper whose one grid feeds a tracker per entry of `specs`.
    pub fn from_specs(
        config: &PipelineConfig,
        specs: &[TrackerSpec],
        geometry: GridGeometry,
        dt: f64,
    ) -> DynamicMapper {
        let trackers = specs.iter().map(|s| s.build(geometry)).collect();
        DynamicMapper::with_trackers(config, trackers, geometry, dt)
    }

    /// A mapper whose one grid on `geometry` feeds `trackers` (each on that grid).
    pub fn with_trackers(
        config: &PipelineConfig,
        trackers: Vec<Box<dyn Tracker>>,
        geometry: GridGeometry,
        dt: f64,
    ) -> DynamicMapper {
        DynamicMapper {
            pipeline: Pipeline::new(config, geometry),
            last_step_ms: vec![0.0; trackers.len()],
            last_measurement: Vec::new(),
            trackers,
            dt,
        }
    }

    /// The first tracker (the only one of a mapper made by [`DynamicMapper::new`]).
    pub fn tracker(&self) -> &dyn Tracker {
        self.trackers[0].as_ref()
    }

    /// The evidential grid.
    pub fn grid(&self) -> &EvidentialGrid {
        self.pipeline.grid()
    }

    /// The grid where it is now (the DS map's and every tracker's: they move together).
    pub fn geometry(&self) -> GridGeometry {
        *self.pipeline.grid().geometry()
    }

    /// Moves the DS map and every tracker with the vehicle, by whole cells of one world
    /// lattice: centred on the lattice point nearest to (`x`, `y`), world metres
    /// ([`dsgrid_fusion::window`]). Call it before a frame; cell indices after it refer to
    /// the moved grid.
    pub fn follow(&mut self, x: f64, y: f64) {
        self.pipeline.follow(x, y);
        for t in &mut self.trackers {
            t.follow(x, y);
        }
        debug_assert!(self
            .trackers
            .iter()
            .all(|t| *t.geometry() == *self.pipeline.grid().geometry()));
    }

    /// Processes one frame's scans.
    pub fn add_frame(&mut self, scans: &[WorldScan]) {
        self.add_frame_metered(scans, None);
    }

    /// [`DynamicMapper::add_frame`], its grid's work and its trackers' counted as the tasks
    /// `grid` and `track` of `meter` ([`crate::cost`]).
    pub fn add_frame_metered(&mut self, scans: &[WorldScan], meter: Option<&Meter>) {
        let (mut measurement, mut prior) = (Vec::new(), Vec::new());
        crate::cost::task(meter, "grid", || {
            let mut parts = Vec::new();
            for (points, origin) in scans {
                let mut part = Vec::new();
                self.pipeline.measure(points, origin, &mut part);
                parts.push(part);
            }
            measurement = combine_measurements(&parts);
            prior = measurement
                .iter()
                .map(|c| self.pipeline.grid().mass_at(c.index as usize))
                .collect();
        });
        let input = TrackerInput {
            measurement: &measurement,
            prior: &prior,
            dt: self.dt,
        };
        crate::cost::task(meter, "track", || {
            for (tracker, ms) in self.trackers.iter_mut().zip(&mut self.last_step_ms) {
                let t0 = std::time::Instant::now();
                tracker.step(&input);
                *ms = t0.elapsed().as_secs_f64() * 1e3;
            }
        });
        crate::cost::task(meter, "grid", || {
            self.pipeline.fuse(&measurement);
            self.pipeline.end_cycle();
        });
        self.last_measurement = measurement;
    }

    /// The last frame's measurement: one mass per measured cell, sorted by cell (the
    /// cells a return or a beam's free space reached in that frame).
    pub fn last_measurement(&self) -> &[CellMass] {
        &self.last_measurement
    }
}

/// Row-major indices of the cells whose centres lie inside a polygon (world x, y).
pub fn cells_in_polygon(polygon: &[Point2<f32>], g: &GridGeometry) -> Vec<u32> {
    if polygon.len() < 3 {
        return Vec::new();
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in polygon {
        x0 = x0.min(f64::from(p.x));
        y0 = y0.min(f64::from(p.y));
        x1 = x1.max(f64::from(p.x));
        y1 = y1.max(f64::from(p.y));
    }
    let inside = |x: f64, y: f64| {
        let mut c = false;
        let n = polygon.len();
        for i in 0..n {
            let (a, b) = (polygon[i], polygon[(i + n - 1) % n]);
            let (ax, ay, bx, by) = (
                f64::from(a.x),
                f64::from(a.y),
                f64::from(b.x),
                f64::from(b.y),
            );
            if (ay > y) != (by > y) && x < (bx - ax) * (y - ay) / (by - ay) + ax {
                c = !c;
            }
        }
        c
    };
    let mut out = Vec::new();
    let Some((cols, rows)) = g.cell_span(x0, y0, x1, y1) else {
        return out;
    };
    for iy in rows {
        for ix in cols.clone() {
            let (x, y) = g.center_of(ix, iy);
            if inside(x, y) {
                out.push((iy * g.width + ix) as u32);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use dsgrid_fusion::Mass;

    #[test]
    fn combined_measurement_is_dempster_per_cell_in_cell_order() {
        let cm = |index: u32, mass: Mass| CellMass { index, mass };
        let a = vec![
            cm(1, Mass::free(0.3)),
            cm(4, Mass::occupied(0.6)),
            cm(9, Mass::free(0.5)),
        ];
        let b = vec![
            cm(0, Mass::occupied(0.2)),
            cm(4, Mass::occupied(0.5)),
            cm(9, Mass::free(0.5)),
        ];
        let c = vec![cm(4, Mass::free(0.1)), cm(12, Mass::free(0.9))];
        let out = combine_measurements(&[a, b, c]);
        assert_eq!(
            out.iter().map(|c| c.index).collect::<Vec<_>>(),
            vec![0, 1, 4, 9, 12]
        );
        let m4 = Mass::occupied(0.6)
            .dempster(&Mass::occupied(0.5))
            .mass
            .dempster(&Mass::free(0.1))
            .mass;
        assert!((out[2].mass.occupied - m4.occupied).abs() < 1e-12);
        assert!((out[2].mass.free - m4.free).abs() < 1e-12);
        // Two free 0.5 masses: m(F) = 1 − 0.5·0.5.
        assert!((out[3].mass.free - 0.75).abs() < 1e-12);
        assert!(combine_measurements(&[]).is_empty());
    }
}
