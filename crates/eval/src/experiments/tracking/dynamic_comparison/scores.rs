//! Scores against what the sensor saw, and per object: the precision–recall curve of a
//! tracker's dynamic cells over the labelling rule's mass threshold τ, against the movers'
//! *visible* footprints; its static cells called dynamic over the structure the DS map
//! observed in the last second; and the movers found as objects — how soon, how well their
//! velocity was known, and how many objects were found where nothing moves.
//!
//! - A mover's **footprint** in a frame: the cells it covered while the frame's revolution
//!   was taken (its outline at the frame's time, half a period and a period later — a car
//!   at 10 m/s moves 1 m in one revolution), grown by one cell (a return on its surface
//!   falls in a cell whose centre may lie just outside the outline).
//! - Its **visible footprint**: the cells of its footprint that a return hit in that frame,
//!   or in the last [`VISIBLE_MEMORY_FRAMES`] frames at the same place on the mover (kept in
//!   the mover's own frame), while a return hits it now. Cells of a footprint that are not
//!   visible are neither a hit nor a false alarm; a dynamic cell off every footprint is a
//!   false alarm.
//! - **Observed structure**: cells of static structure the frame's measurement reached
//!   (occupied or free) within the last [`OBSERVED_FRAMES`] frames; those never reached
//!   are counted apart (never observed).
//! - **Objects**: the rule's dynamic cells clustered (8-connected, [`cluster_velocities`]);
//!   each cluster belongs to the nearest mover whose centre lies within the gate (half the
//!   mover's footprint diagonal plus [`GATE_MARGIN_M`]), else it is a false object. A mover
//!   is *detected* at the first frame its largest cluster's velocity is within
//!   max([`DETECTION_MPS`], [`DETECTION_SHARE`] × its speed) of the truth; its *delay*
//!   runs from the first frame a return hit it while it moved (a step object standing
//!   before its step is not yet a moving object to find).

use dsgrid_fusion::cluster::{cluster_velocities, Cluster};
use dsgrid_fusion::label::LabelRule;
use dsgrid_fusion::tracker::{CellVelocity, Tracker};
use dsgrid_fusion::GridGeometry;
use dsgrid_sim::MoverTruth;

use crate::drive::tracking::CONVERGED_MPS;

/// Frames a hit keeps a footprint cell visible (0.5 s at 10 Hz).
pub const VISIBLE_MEMORY_FRAMES: usize = 5;
/// Frames a measurement keeps a structure cell observed (1 s at 10 Hz).
pub const OBSERVED_FRAMES: usize = 10;
/// Added to half a mover's footprint diagonal for the gate of its objects, m.
pub const GATE_MARGIN_M: f64 = 1.0;
/// A detection's velocity is within this of the truth, m/s…
pub const DETECTION_MPS: f64 = 1.0;
/// …or within this share of the mover's speed, whichever is larger.
pub const DETECTION_SHARE: f64 = 0.3;
/// Bins of the moving mass for the τ sweep (τ = j / BINS).
pub const BINS: usize = 100;

/// The (Mahalanobis distance d, least speed v_min) pairs each tracker's precision–recall
/// curve is drawn for, beside the configured rule's: no test, and a stricter speed.
pub const RULE_VARIANTS: [(f64, f64); 2] = [(0.0, 0.0), (2.0, 1.0)];

/// The label of a rule's (d, v_min) in tables.
pub fn rule_label(d: f64, v_min: f64) -> String {
    format!("d {d} v_min {v_min}")
}

/// One mover of one run, scored as an object.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MoverScore {
    /// Its class: pedestrian (a cylinder), box (a box under 2 m²), car (under 15 m²),
    /// truck.
    pub class: &'static str,
    /// The first time a return hit it while it moved, s.
    pub first_visible: Option<f64>,
    /// The time it was detected, s.
    pub detected: Option<f64>,
    /// The velocity error of its object in every frame after its detection that it had
    /// one, m/s.
    pub errors: Vec<f64>,
    /// The last frame its object's velocity was not within [`CONVERGED_MPS`] of the truth
    /// (or it had no object), s; None while it always was.
    pub last_off: Option<f64>,
}

impl MoverScore {
    /// Detection delay, s (infinite when never detected; None when never seen).
    pub fn delay(&self) -> Option<f64> {
        let seen = self.first_visible?;
        Some(self.detected.map_or(f64::INFINITY, |d| d - seen))
    }

    /// Whether its object converged by `by` (s): from the frame after `last_off` on, every
    /// frame to the run's end had an object within [`CONVERGED_MPS`] of the truth.
    pub fn converged_by(&self, by: f64) -> bool {
        self.last_off.is_none_or(|t| t < by - 1e-9)
    }
}

/// One tracker's scores (mergeable over runs).
#[derive(Debug, Clone, PartialEq)]
pub struct Scores {
    /// Per (d, v_min) — the configured rule's, then [`RULE_VARIANTS`] — and moving-mass
    /// bin: candidate cell-frames on a visible footprint.
    pub tp: Vec<[u64; BINS]>,
    /// The same off every footprint.
    pub fp: Vec<[u64; BINS]>,
    /// Visible footprint cell-frames (the positives).
    pub visible: u64,
    /// Whole footprint cell-frames.
    pub footprint: u64,
    /// Structure cell-frames observed in the last second.
    pub structure_observed: u64,
    /// Structure cell-frames never observed yet.
    pub structure_never: u64,
    /// All structure cell-frames.
    pub structure_all: u64,
    /// Cells the configured rule calls dynamic on observed structure, summed over frames.
    pub static_dynamic: u64,
    /// Frames scored for objects.
    pub frames: u64,
    /// Clusters matched to no mover, summed over frames.
    pub false_objects: u64,
    /// The movers, run by run.
    pub movers: Vec<MoverScore>,
}

impl Default for Scores {
    fn default() -> Self {
        Scores {
            tp: vec![[0; BINS]; 1 + RULE_VARIANTS.len()],
            fp: vec![[0; BINS]; 1 + RULE_VARIANTS.len()],
            visible: 0,
            footprint: 0,
            structure_observed: 0,
            structure_never: 0,
            structure_all: 0,
            static_dynamic: 0,
            frames: 0,
            false_objects: 0,
            movers: Vec::new(),
        }
    }
}

/// The bin of a moving mass.
fn bin(mass: f64) -> usize {
    ((mass * BINS as f64) as usize).min(BINS - 1)
}

impl Scores {
    /// Adds another run's scores.
    pub fn merge(&mut self, o: &Scores) {
        for (a, b) in self.tp.iter_mut().zip(&o.tp) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        for (a, b) in self.fp.iter_mut().zip(&o.fp) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        self.visible += o.visible;
        self.footprint += o.footprint;
        self.structure_observed += o.structure_observed;
        self.structure_never += o.structure_never;
        self.structure_all += o.structure_all;
        self.static_dynamic += o.static_dynamic;
        self.frames += o.frames;
        self.false_objects += o.false_objects;
        self.movers.extend(o.movers.iter().cloned());
    }

    /// Counts one frame's candidate cells (`moving`, the tracker's
    /// [`Tracker::moving_cells`]) against the visible and whole footprints (sorted).
    pub fn add_cells(
        &mut self,
        moving: &[CellVelocity],
        rules: &[LabelRule],
        (visible, footprint): (&[u32], &[u32]),
    ) {
        self.visible += visible.len() as u64;
        self.footprint += footprint.len() as u64;
        for (k, rule) in rules.iter().enumerate() {
            let any_mass = LabelRule {
                min_moving_mass: f64::MIN_POSITIVE,
                ..*rule
            };
            for c in moving.iter().filter(|c| any_mass.is_dynamic(c)) {
                if visible.binary_search(&c.index).is_ok() {
                    self.tp[k][bin(c.dynamic_mass)] += 1;
                } else if footprint.binary_search(&c.index).is_err() {
                    self.fp[k][bin(c.dynamic_mass)] += 1;
                }
            }
        }
    }

    /// (precision, recall) of rule `k` at τ = j / [`BINS`] (NaN where undefined).
    pub fn at(&self, k: usize, j: usize) -> (f64, f64) {
        let tp: u64 = self.tp[k][j.min(BINS)..].iter().sum();
        let fp: u64 = self.fp[k][j.min(BINS)..].iter().sum();
        (
            tp as f64 / (tp + fp) as f64,
            tp as f64 / self.visible as f64,
        )
    }

    /// F1 of rule `k` at τ (NaN where undefined).
    pub fn f1(&self, k: usize, tau: f64) -> f64 {
        let (p, r) = self.at(k, (tau * BINS as f64).round() as usize);
        2.0 * p * r / (p + r)
    }

    /// Average precision of rule `k` over τ: Σ_j (R_j − R_{j+1})·P_j from the highest
    /// threshold down (the step-wise area under the precision–recall curve; recall ends
    /// where the rule's other tests stop it, below 1). NaN without positives.
    pub fn average_precision(&self, k: usize) -> f64 {
        if self.visible == 0 {
            return f64::NAN;
        }
        let mut ap = 0.0;
        let mut recall_above = 0.0;
        for j in (0..BINS).rev() {
            let (p, r) = self.at(k, j);
            if r > recall_above && p.is_finite() {
                ap += (r - recall_above) * p;
            }
            recall_above = recall_above.max(r);
        }
        ap
    }

    /// Share of the observed structure cell-frames called dynamic (NaN without).
    pub fn static_dynamic_share(&self) -> f64 {
        self.static_dynamic as f64 / self.structure_observed as f64
    }

    /// Share of the structure cell-frames never observed (NaN without structure).
    pub fn never_observed_share(&self) -> f64 {
        self.structure_never as f64 / self.structure_all as f64
    }

    /// False moving objects per scored frame.
    pub fn false_objects_per_frame(&self) -> f64 {
        self.false_objects as f64 / self.frames as f64
    }

    /// The movers of `class` (every class when None).
    pub fn movers_of<'a>(&'a self, class: Option<&'a str>) -> impl Iterator<Item = &'a MoverScore> {
        self.movers
            .iter()
            .filter(move |m| class.is_none_or(|c| m.class == c))
    }
}

/// The class of a mover by its shape (see [`MoverScore::class`]).
pub fn class_of(shape: &dsgrid_sim::scenario::Shape) -> &'static str {
    match shape {
        dsgrid_sim::scenario::Shape::Cylinder { .. } => "pedestrian",
        dsgrid_sim::scenario::Shape::Box { half_extents, .. } => {
            let area = 4.0 * f64::from(half_extents[0]) * f64::from(half_extents[1]);
            if area < 2.0 {
                "box"
            } else if area < 15.0 {
                "car"
            } else {
                "truck"
            }
        }
        _ => "other",
    }
}

/// The gate of a mover's objects: half its footprint's diagonal plus [`GATE_MARGIN_M`], m.
fn gate(m: &MoverTruth) -> f64 {
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in &m.footprint {
        let q = [f64::from(p.x), f64::from(p.y)];
        for i in 0..2 {
            lo[i] = lo[i].min(q[i]);
            hi[i] = hi[i].max(q[i]);
        }
    }
    0.5 * (hi[0] - lo[0]).hypot(hi[1] - lo[1]) + GATE_MARGIN_M
}

/// Scores one frame's objects: `clusters` of the rule's dynamic cells against the
/// `movers` (their scores in `scores`, by position; `hit` whether a return hit each now),
/// at `time`.
pub fn add_objects(
    scores: &mut [MoverScore],
    false_objects: &mut u64,
    clusters: &[Cluster],
    (movers, hit): (&[MoverTruth], &[bool]),
    time: f64,
) {
    // Each cluster to the nearest mover within its gate.
    let mut best: Vec<Option<&Cluster>> = vec![None; movers.len()];
    for c in clusters {
        let near = movers
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let t = m.pose.translation.vector;
                let d = (c.centroid[0] - f64::from(t.x)).hypot(c.centroid[1] - f64::from(t.y));
                (i, d, gate(m))
            })
            .filter(|&(_, d, g)| d <= g)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match near {
            None => *false_objects += 1,
            Some((i, _, _)) => {
                if best[i].is_none_or(|b| c.mass > b.mass) {
                    best[i] = Some(c);
                }
            }
        }
    }
    for ((s, m), (&hit, found)) in scores.iter_mut().zip(movers).zip(hit.iter().zip(best)) {
        let moving = m.velocity.x != 0.0 || m.velocity.y != 0.0;
        if hit && moving && s.first_visible.is_none() {
            s.first_visible = Some(time);
        }
        let Some(c) = found else {
            s.last_off = Some(time);
            continue;
        };
        let v = [f64::from(m.velocity.x), f64::from(m.velocity.y)];
        let error = (c.velocity[0] - v[0]).hypot(c.velocity[1] - v[1]);
        if error >= CONVERGED_MPS {
            s.last_off = Some(time);
        }
        if s.detected.is_none()
            && s.first_visible.is_some()
            && error <= DETECTION_MPS.max(DETECTION_SHARE * v[0].hypot(v[1]))
        {
            s.detected = Some(time);
        }
        if s.detected.is_some() {
            s.errors.push(error);
        }
    }
}

/// The configured rule and the [`RULE_VARIANTS`] (each with the configured τ).
pub fn rules(label: &LabelRule) -> Vec<LabelRule> {
    std::iter::once(*label)
        .chain(RULE_VARIANTS.iter().map(|&(d, v)| LabelRule {
            min_mahalanobis: d,
            min_speed_mps: v,
            ..*label
        }))
        .collect()
}

/// One tracker's frame: candidates, the rule's dynamic cells and their clusters.
pub fn frame_objects(t: &dyn Tracker, label: &LabelRule, g: &GridGeometry) -> FrameCells {
    let moving = t.moving_cells();
    let dynamic: Vec<CellVelocity> = moving
        .iter()
        .filter(|c| label.is_dynamic(c))
        .copied()
        .collect();
    let clusters = cluster_velocities(&dynamic, g);
    FrameCells {
        moving,
        dynamic,
        clusters,
    }
}

/// What one tracker shows in a frame ([`frame_objects`]).
pub struct FrameCells {
    /// Every cell with moving mass and a velocity.
    pub moving: Vec<CellVelocity>,
    /// Those the rule calls dynamic.
    pub dynamic: Vec<CellVelocity>,
    /// Their clusters.
    pub clusters: Vec<Cluster>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(index: u32, mass: f64) -> CellVelocity {
        CellVelocity {
            index,
            dynamic_mass: mass,
            mean: [3.0, 0.0],
            covariance: [[0.1, 0.0], [0.0, 0.1]],
        }
    }

    /// Hits on the visible footprint and false alarms off every footprint, by mass; cells
    /// on the footprint's unseen part count neither; precision, recall, F1 and AP from
    /// the bins.
    #[test]
    fn the_curve_counts_hits_on_the_visible_and_alarms_off_every_footprint() {
        let mut s = Scores::default();
        let rules = rules(&LabelRule::default());
        // Visible 1, 2; footprint 1..=4; cell 3 unseen, cells 8 and 9 off it.
        let moving = [
            cell(1, 0.9),
            cell(2, 0.5),
            cell(3, 0.9),
            cell(8, 0.6),
            cell(9, 0.2),
        ];
        s.add_cells(&moving, &rules, (&[1, 2], &[1, 2, 3, 4]));
        assert_eq!((s.visible, s.footprint), (2, 4));
        // τ = 0.7: cell 1 only. τ = 0.55: 1 and 8. τ = 0.3: 1, 2, 8. τ = 0.1: all four.
        assert_eq!(s.at(0, 70), (1.0, 0.5));
        assert_eq!(s.at(0, 55), (0.5, 0.5));
        let (p, r) = s.at(0, 30);
        assert!((p - 2.0 / 3.0).abs() < 1e-12 && r == 1.0);
        assert_eq!(s.at(0, 10), (0.5, 1.0));
        assert!((s.f1(0, 0.3) - 0.8).abs() < 1e-12);
        // AP: recall 0.5 at precision 1 (τ ≥ 0.61), then 0.5 more at 2/3 (τ 0.51–0.6's
        // precision 0.5 adds no recall).
        assert!((s.average_precision(0) - (0.5 + 0.5 * 2.0 / 3.0)).abs() < 1e-12);
        let mut m = Scores::default();
        m.merge(&s);
        m.merge(&s);
        assert_eq!(m.at(0, 30), s.at(0, 30));
        assert_eq!(m.visible, 4);
        assert!(Scores::default().average_precision(0).is_nan());
    }

    /// A slow cell passes the rule without tests, not the one with v_min 1 m/s.
    #[test]
    fn the_variants_apply_their_own_tests() {
        let mut s = Scores::default();
        let slow = CellVelocity {
            mean: [0.7, 0.0],
            ..cell(1, 0.9)
        };
        s.add_cells(&[slow], &rules(&LabelRule::default()), (&[1], &[1]));
        let hits: Vec<u64> = s.tp.iter().map(|t| t.iter().sum()).collect();
        assert_eq!(hits, vec![1, 1, 0]);
    }

    fn mover(x: f32, vx: f32) -> MoverTruth {
        let p = |dx: f32, dy: f32| nalgebra::Point2::new(x + dx, dy);
        MoverTruth {
            id: 0,
            name: "car".into(),
            pose: nalgebra::Isometry3::translation(x, 0.0, 0.0),
            velocity: nalgebra::Vector3::new(vx, 0.0, 0.0),
            yaw_rate: 0.0,
            footprint: vec![p(-2.0, -1.5), p(2.0, -1.5), p(2.0, 1.5), p(-2.0, 1.5)],
        }
    }

    fn cluster(x: f64, vx: f64, mass: f64) -> Cluster {
        Cluster {
            cells: vec![0],
            velocity: [vx, 0.0],
            centroid: [x, 0.0],
            footprint: [x, 0.0, x, 0.0],
            mass,
        }
    }

    /// A mover is detected at the first frame its heaviest cluster in the gate (2.5 + 1 m
    /// here) is within max(1 m/s, 30 %) of its velocity, its delay from the first hit;
    /// clusters outside every gate are false objects.
    #[test]
    fn objects_are_matched_in_the_gate_and_detected_within_the_tolerance() {
        let mut s = vec![MoverScore::default()];
        let mut false_objects = 0;
        // Hit while standing: not yet a moving object.
        add_objects(
            &mut s,
            &mut false_objects,
            &[],
            (&[mover(0.0, 0.0)], &[true]),
            -0.1,
        );
        assert_eq!(s[0].first_visible, None);
        let m = [mover(0.0, 10.0)];
        add_objects(&mut s, &mut false_objects, &[], (&m, &[false]), 0.0);
        assert_eq!(s[0].first_visible, None);
        add_objects(
            &mut s,
            &mut false_objects,
            &[cluster(1.0, 5.0, 1.0)],
            (&m, &[true]),
            0.1,
        );
        assert_eq!((s[0].first_visible, s[0].detected), (Some(0.1), None));
        // The heavier of two clusters decides: 7.5 m/s is 2.5 off, within 3.
        let two = [
            cluster(1.0, 5.0, 1.0),
            cluster(-1.0, 7.5, 2.0),
            cluster(4.0, 10.0, 5.0),
        ];
        add_objects(&mut s, &mut false_objects, &two, (&m, &[true]), 0.3);
        assert_eq!(s[0].detected, Some(0.3));
        assert!((s[0].delay().unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(s[0].errors, vec![2.5]);
        // Off by 2.5 m/s at 0.3 s; within 0.5 from 0.4 s on: converged by 0.5, not by 0.3.
        add_objects(
            &mut s,
            &mut false_objects,
            &[cluster(0.5, 9.7, 1.0)],
            (&m, &[true]),
            0.4,
        );
        assert_eq!(s[0].last_off, Some(0.3));
        assert!(s[0].converged_by(0.4) && !s[0].converged_by(0.3));
        // A frame without an object is off too.
        add_objects(&mut s, &mut false_objects, &[], (&m, &[true]), 0.5);
        assert!(!s[0].converged_by(0.5) && s[0].converged_by(0.6));
        assert_eq!(false_objects, 1);
        assert_eq!(MoverScore::default().delay(), None);
    }
}
