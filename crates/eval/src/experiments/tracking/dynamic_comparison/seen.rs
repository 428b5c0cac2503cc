//! What the sensor saw over one run: which structure cells the measurements reached in the
//! last second, which footprint cells of each mover a return hit (kept in the mover's own
//! frame), and every tracker's scores against them (the `scores` module).

use std::collections::HashMap;

use dsgrid_fusion::label::LabelRule;
use dsgrid_fusion::GridGeometry;
use dsgrid_sim::Simulator;

use super::scores::*;
use crate::dynamic::{cells_in_polygon, DynamicMapper};

/// The run's memory of what was seen, and its trackers' scores.
pub(super) struct Seen {
    /// The configured rule and its variants ([`rules`]).
    rules: Vec<LabelRule>,
    /// Per world cell of static structure: the last frame a measurement reached it.
    last_measured: HashMap<(i64, i64), usize>,
    /// Per mover: the last frame a return hit each place on it (its frame, in cells).
    hits: Vec<HashMap<(i64, i64), usize>>,
    /// This frame: the structure cells observed (sorted), the count never observed, the
    /// visible and the swept footprint cells (sorted).
    frame: (Vec<u32>, u64, Vec<u32>, Vec<u32>),
    /// Per tracker, in the mapper's order.
    pub(super) scores: Vec<Scores>,
}

impl Seen {
    /// Nothing seen yet; `trackers` trackers scored under `label`.
    pub(super) fn new(sim: &Simulator, label: &LabelRule, trackers: usize) -> Seen {
        let classes: Vec<&'static str> = sim
            .scenario()
            .movers
            .iter()
            .map(|m| class_of(&m.shape))
            .collect();
        let movers: Vec<MoverScore> = classes
            .iter()
            .map(|&class| MoverScore {
                class,
                ..MoverScore::default()
            })
            .collect();
        Seen {
            rules: rules(label),
            last_measured: HashMap::new(),
            hits: vec![HashMap::new(); classes.len()],
            frame: (Vec::new(), 0, Vec::new(), Vec::new()),
            scores: (0..trackers)
                .map(|_| Scores {
                    movers: movers.clone(),
                    ..Scores::default()
                })
                .collect(),
        }
    }

    /// Frame `k`: what the mapper's last measurement reached of the structure (`occ`, the
    /// grid's structure cells, sorted; `corner` the grid's lower corner on the world
    /// lattice) and of the movers, and every tracker's objects scored. Returns each
    /// tracker's cells of the frame.
    pub(super) fn frame(
        &mut self,
        (k, sim): (usize, &Simulator),
        frame: &dsgrid_sim::Frame,
        mapper: &DynamicMapper,
        (occ, corner): (&[u32], (i64, i64)),
        label: &LabelRule,
    ) -> Vec<FrameCells> {
        let g = mapper.geometry();
        let measured = mapper.last_measurement();
        let key = |i: u32| {
            (
                corner.0 + (i as usize % g.width) as i64,
                corner.1 + (i as usize / g.width) as i64,
            )
        };
        let (mut observed, mut never) = (Vec::new(), 0u64);
        for &i in occ {
            if measured.binary_search_by_key(&i, |m| m.index).is_ok() {
                self.last_measured.insert(key(i), k);
            }
            match self.last_measured.get(&key(i)) {
                Some(&f) if k - f < OBSERVED_FRAMES => observed.push(i),
                Some(_) => {}
                None => never += 1,
            }
        }
        let period = sim.scenario().frame_period();
        let later: Vec<Vec<dsgrid_sim::MoverTruth>> = [0.5, 1.0]
            .iter()
            .map(|&f| sim.mover_truth(frame.time + f * period))
            .collect();
        let (visible, swept, hit_now) =
            visible_footprints((frame, &later), &g, measured, &mut self.hits, k);
        let cells: Vec<FrameCells> = mapper
            .trackers
            .iter()
            .map(|t| frame_objects(t.as_ref(), label, &g))
            .collect();
        for (s, c) in self.scores.iter_mut().zip(&cells) {
            add_objects(
                &mut s.movers,
                &mut s.false_objects,
                &c.clusters,
                (&frame.movers, &hit_now),
                frame.time,
            );
            s.frames += 1;
        }
        self.frame = (observed, never, visible, swept);
        cells
    }

    /// Scores this frame's cells (after [`Seen::frame`]): the τ sweep against the visible
    /// and the swept footprints, and the rule's dynamic cells on observed structure (`occ`,
    /// the structure cells, sorted).
    pub(super) fn cells(&mut self, cells: &[FrameCells], occ: &[u32]) {
        let (observed, never, visible, swept) = &self.frame;
        for (s, c) in self.scores.iter_mut().zip(cells) {
            s.add_cells(&c.moving, &self.rules, (visible, swept));
            s.structure_observed += observed.len() as u64;
            s.structure_never += never;
            s.structure_all += occ.len() as u64;
            s.static_dynamic += c
                .dynamic
                .iter()
                .filter(|d| observed.binary_search(&d.index).is_ok())
                .count() as u64;
        }
    }
}

/// The cells a mover covered while the frame's revolution was taken: its footprint at the
/// frame's time, half a frame period later and a frame period later (`later`, the same
/// movers in order), each grown by one cell (a return on its surface falls in a cell whose
/// centre may lie just outside its outline). Sorted.
pub(super) fn swept_cells(
    g: &GridGeometry,
    now: &dsgrid_sim::MoverTruth,
    later: &[&dsgrid_sim::MoverTruth],
) -> Vec<u32> {
    let mut cells: Vec<u32> = std::iter::once(now)
        .chain(later.iter().copied())
        .flat_map(|m| cells_in_polygon(&m.footprint, g))
        .collect();
    cells.sort_unstable();
    cells.dedup();
    let (w, h) = (g.width as i64, g.height as i64);
    let mut grown: Vec<u32> = cells
        .iter()
        .flat_map(|&i| {
            let (x, y) = ((i as usize % g.width) as i64, (i as usize / g.width) as i64);
            (-1..=1).flat_map(move |dy| (-1..=1).map(move |dx| (x + dx, y + dy)))
        })
        .filter(|&(x, y)| (0..w).contains(&x) && (0..h).contains(&y))
        .map(|(x, y)| (y * w + x) as u32)
        .collect();
    grown.sort_unstable();
    grown.dedup();
    grown
}

/// The frame's visible footprint cells (sorted, all movers), its swept footprint cells
/// ([`swept_cells`], sorted, all movers) and whether a return hit each mover now: `hits`
/// keeps, per mover, the last frame each place on it (its frame at the frame's time, in
/// cells of `g`) was hit.
fn visible_footprints(
    (frame, later): (&dsgrid_sim::Frame, &[Vec<dsgrid_sim::MoverTruth>]),
    g: &GridGeometry,
    measured: &[dsgrid_fusion::CellMass],
    hits: &mut [HashMap<(i64, i64), usize>],
    k: usize,
) -> (Vec<u32>, Vec<u32>, Vec<bool>) {
    let occupied = |i: u32| {
        measured
            .binary_search_by_key(&i, |m| m.index)
            .is_ok_and(|j| measured[j].mass.occupied > 0.0)
    };
    let (mut visible, mut swept) = (Vec::new(), Vec::new());
    let mut hit_now = Vec::with_capacity(frame.movers.len());
    for (j, m) in frame.movers.iter().enumerate() {
        let on_it = |i: u32| {
            let (ix, iy) = g.cell_of_index(i as usize);
            let (x, y) = g.center_of(ix, iy);
            let p = m
                .pose
                .inverse_transform_point(&nalgebra::Point3::new(x as f32, y as f32, 0.0));
            let q = |v: f32| (f64::from(v) / g.resolution).round() as i64;
            (q(p.x), q(p.y))
        };
        let after: Vec<&dsgrid_sim::MoverTruth> = later.iter().filter_map(|l| l.get(j)).collect();
        let cells = swept_cells(g, m, &after);
        let memory = &mut hits[m.id];
        let mut hit = false;
        for &i in &cells {
            if occupied(i) {
                memory.insert(on_it(i), k);
                hit = true;
            }
        }
        if hit {
            visible.extend(cells.iter().copied().filter(|&i| {
                memory
                    .get(&on_it(i))
                    .is_some_and(|&f| k - f < VISIBLE_MEMORY_FRAMES)
            }));
        }
        swept.extend(cells);
        hit_now.push(hit);
    }
    for v in [&mut visible, &mut swept] {
        v.sort_unstable();
        v.dedup();
    }
    (visible, swept, hit_now)
}
