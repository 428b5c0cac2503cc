//! A Bayesian log-odds occupancy grid (Moravec & Elfes; OctoMap's sensor model, Hornung et
//! al. 2013) fed from the same ground-separated points as the evidential grid.

use serde::{Deserialize, Serialize};

use super::beam::cells_before;
use crate::cell_mass::CellMass;
use crate::error::FusionError;
use crate::grid::GridGeometry;
use crate::ground::Label;
use crate::mass::CellState;
use crate::rules::{Rules, Validate};
use crate::sensor_model::{sweep_free_space, FreeSpaceParams, ScanInput};

/// Parameters of the [`LogOddsGrid`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogOddsParams {
    /// P(occupied | obstacle point in the cell) (default 0.7, OctoMap).
    pub p_hit: f64,
    /// P(occupied | only ground points in the cell) (default 0.4, OctoMap).
    pub p_miss: f64,
    /// Lower clamping probability (default 0.12, OctoMap).
    pub p_min: f64,
    /// Upper clamping probability (default 0.97, OctoMap).
    pub p_max: f64,
    /// Fraction of each cell's log-odds kept per cycle, in (0, 1] (default 1: OctoMap never
    /// forgets). Set to the DS grid's decay β for the decay-equivalent forgetting: both
    /// shrink their evidence by β per cycle towards "no information" (p = 1/2, m(Ω) = 1).
    pub forgetting: f64,
    /// Which cells a scan reports as free (default [`Misses::Cells`]).
    pub misses: Misses,
}

/// Where a scan's misses (logit(p_miss)) go; each cell is updated once per scan, a hit
/// before a miss.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum Misses {
    /// Only the cells ground points land in — the information the DS sensor model has
    /// without its swept free space.
    #[default]
    Cells,
    /// OctoMap's inverse sensor model: every cell a beam passes through on its 2-D path from
    /// the sensor to its return, and the cell of a ground return ([`cells_before`]).
    Beams,
    /// The DS sensor model's swept free space ([`FreeSpaceParams`]) and the ground cells:
    /// the same free-space information the DS grid gets with `free_space: Some(…)`.
    Swept(FreeSpaceParams),
}

impl Default for LogOddsParams {
    fn default() -> Self {
        LogOddsParams {
            p_hit: 0.7,
            p_miss: 0.4,
            p_min: 0.12,
            p_max: 0.97,
            forgetting: 1.0,
            misses: Misses::Cells,
        }
    }
}

/// logit(p) = ln(p / (1 − p)).
pub(crate) fn logit(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// A dense Bayesian log-odds occupancy grid (4 bytes per cell).
#[derive(Debug, Clone)]
pub struct LogOddsGrid {
    geometry: GridGeometry,
    /// Where the grid is on the world lattice ([`LogOddsGrid::follow`]).
    window: crate::window::Window,
    log_odds: Vec<f32>,
    observed: Vec<bool>,
    hit: f32,
    miss: f32,
    min: f32,
    max: f32,
    forgetting: f32,
    misses: Misses,
    /// Per cell this scan: 0 untouched, [`MISS`], [`HIT`]; reset after each scan.
    mark: Vec<u8>,
    /// The cells marked this scan.
    touched: Vec<u32>,
    /// The swept free space of the scan ([`Misses::Swept`]).
    swept: Vec<CellMass>,
}

const MISS: u8 = 1;
const HIT: u8 = 2;

impl LogOddsGrid {
    /// An unobserved grid.
    pub fn new(geometry: GridGeometry, params: LogOddsParams) -> LogOddsGrid {
        LogOddsGrid {
            geometry,
            window: crate::window::Window::new(geometry),
            log_odds: vec![0.0; geometry.len()],
            observed: vec![false; geometry.len()],
            hit: logit(params.p_hit) as f32,
            miss: logit(params.p_miss) as f32,
            min: logit(params.p_min) as f32,
            max: logit(params.p_max) as f32,
            forgetting: params.forgetting as f32,
            misses: params.misses,
            mark: vec![0; geometry.len()],
            touched: Vec::new(),
            swept: Vec::new(),
        }
    }

    /// The geometry.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Integrates one labelled scan: every cell it reports is updated once, a hit
    /// (a cell with an obstacle point) before a miss (see [`Misses`]).
    pub fn update(&mut self, scan: &ScanInput<'_>) {
        let g = self.geometry;
        let (mark, touched) = (&mut self.mark, &mut self.touched);
        let mut put = |c: usize, v: u8| {
            if mark[c] == 0 {
                touched.push(c as u32);
            }
            mark[c] = mark[c].max(v);
        };
        if let Misses::Swept(params) = &self.misses {
            sweep_free_space(params, scan, &g, &mut self.swept);
            for z in &self.swept {
                put(z.index as usize, MISS);
            }
        }
        let beams = self.misses == Misses::Beams;
        for (i, (p, l)) in scan.points.iter().zip(scan.labels).enumerate() {
            if *l == Label::Dropped {
                continue;
            }
            let (x, y) = (f64::from(p.x), f64::from(p.y));
            if beams {
                let o = scan.origin(i);
                cells_before(&g, (f64::from(o.x), f64::from(o.y)), (x, y), |c| {
                    put(c, MISS)
                });
            }
            if let Some(c) = g.index_of(x, y) {
                put(c, if *l == Label::Obstacle { HIT } else { MISS });
            }
        }
        for &c in touched.iter() {
            let c = c as usize;
            let l = &mut self.log_odds[c];
            let step = if mark[c] == HIT { self.hit } else { self.miss };
            *l = (*l + step).clamp(self.min, self.max);
            self.observed[c] = true;
            mark[c] = 0;
        }
        touched.clear();
    }

    /// Moves the grid with the vehicle as [`crate::EvidentialGrid::follow`] moves the DS
    /// map (the same window on the same lattice): centred on the lattice point nearest to
    /// (`x`, `y`), by whole cells; the cells that enter are unobserved and what leaves is
    /// forgotten. The cells are copied along ([`crate::window::shift_dense`]); indices after
    /// it refer to the moved grid.
    pub fn follow(&mut self, x: f64, y: f64) {
        let shift = self.window.center_on(x, y).shift;
        if shift == (0, 0) {
            return;
        }
        let (w, h) = (self.geometry.width, self.geometry.height);
        crate::window::shift_dense(&mut self.log_odds, w, h, shift, 0.0);
        crate::window::shift_dense(&mut self.observed, w, h, shift, false);
        self.geometry = self.window.geometry();
    }

    /// Ends a cycle: every cell keeps `forgetting` of its log-odds.
    pub fn end_cycle(&mut self) {
        if self.forgetting < 1.0 {
            let f = self.forgetting;
            self.log_odds.iter_mut().for_each(|l| *l *= f);
        }
    }

    /// Occupancy probability of a cell (0.5 when never observed).
    pub fn probability(&self, index: usize) -> f64 {
        1.0 - 1.0 / (1.0 + f64::from(self.log_odds[index]).exp())
    }

    /// State: UNK if never observed, OCC if p > 0.5, EMP if p < 0.5, UNK at exactly 0.5.
    pub fn state(&self, index: usize) -> CellState {
        let l = self.log_odds[index];
        if !self.observed[index] || l == 0.0 {
            CellState::Unknown
        } else if l > 0.0 {
            CellState::Occupied
        } else {
            CellState::Empty
        }
    }
}

impl Validate for LogOddsParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let lo = self;
        let f = |name: &str| format!("{field}.{name}");
        r.check(
            lo.p_hit > 0.5 && lo.p_hit < 1.0,
            &f("p_hit"),
            "a probability in (0.5, 1)",
            lo.p_hit,
        )?;
        r.check(
            lo.p_miss > 0.0 && lo.p_miss < 0.5,
            &f("p_miss"),
            "a probability in (0, 0.5)",
            lo.p_miss,
        )?;
        r.check(
            lo.p_min > 0.0 && lo.p_min < 0.5,
            &f("p_min"),
            "a probability in (0, 0.5)",
            lo.p_min,
        )?;
        r.check(
            lo.p_max > 0.5 && lo.p_max < 1.0,
            &f("p_max"),
            "a probability in (0.5, 1)",
            lo.p_max,
        )?;
        r.check(
            lo.forgetting > 0.0 && lo.forgetting <= 1.0,
            &f("forgetting"),
            "a fraction kept per cycle in (0, 1]",
            lo.forgetting,
        )?;
        if let crate::baseline::Misses::Swept(fs) = &lo.misses {
            r.component(fs, &f("misses.Swept"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    /// One scan of `points` from a single origin.
    fn scan<'a>(
        points: &'a [Point3<f32>],
        labels: &'a [Label],
        origin: &'a [Point3<f32>],
    ) -> ScanInput<'a> {
        ScanInput {
            points,
            labels,
            origins: origin,
            ground_z: 0.0,
        }
    }

    const O: [Point3<f32>; 1] = [Point3::new(0.5, 0.5, 1.9)];

    #[test]
    fn log_odds_clamps_at_the_configured_probabilities() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 1.0,
            width: 2,
            height: 1,
        };
        let mut grid = LogOddsGrid::new(g, LogOddsParams::default());
        let pts = [Point3::new(0.5f32, 0.5, 0.5), Point3::new(1.5, 0.5, 0.0)];
        let labels = [Label::Obstacle, Label::Ground];
        assert_eq!(grid.state(0), CellState::Unknown);
        grid.update(&scan(&pts, &labels, &O));
        assert!((grid.probability(0) - 0.7).abs() < 1e-6);
        assert!((grid.probability(1) - 0.4).abs() < 1e-6);
        for _ in 0..50 {
            grid.update(&scan(&pts, &labels, &O));
        }
        assert!((grid.probability(0) - 0.97).abs() < 1e-6);
        assert!((grid.probability(1) - 0.12).abs() < 1e-6);
        assert_eq!(
            (grid.state(0), grid.state(1)),
            (CellState::Occupied, CellState::Empty)
        );
        // Back from the upper clamp: one miss lowers by |logit(0.4)|.
        grid.update(&scan(&pts[..1], &[Label::Ground], &O));
        let expected = 1.0 - 1.0 / (1.0 + (logit(0.97) + logit(0.4)).exp());
        assert!((grid.probability(0) - expected).abs() < 1e-6);
        // A hit and a miss in one cell in one scan: the hit wins, applied once, in
        // either order.
        for labels in [
            [Label::Ground, Label::Obstacle],
            [Label::Obstacle, Label::Ground],
        ] {
            let mut g2 = LogOddsGrid::new(g, LogOddsParams::default());
            g2.update(&scan(&[pts[0], pts[0]], &labels, &O));
            assert!((g2.probability(0) - 0.7).abs() < 1e-6);
        }
        // Dropped points say nothing.
        let mut g3 = LogOddsGrid::new(g, LogOddsParams::default());
        g3.update(&scan(&pts, &[Label::Dropped; 2], &O));
        assert_eq!(
            (g3.state(0), g3.state(1)),
            (CellState::Unknown, CellState::Unknown)
        );
    }

    /// OctoMap's clearing: the cells along the beam get one miss each per scan, the
    /// endpoint the hit; a cell both crossed and hit in one scan takes the hit.
    #[test]
    fn beams_clear_their_path_once_per_scan() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 1.0,
            width: 6,
            height: 3,
        };
        let params = LogOddsParams {
            misses: Misses::Beams,
            ..Default::default()
        };
        let mut grid = LogOddsGrid::new(g, params);
        // Two beams along row 1 from (0.5, 1.5): a wall at x = 4.5, a ground return at 2.5,
        // and an obstacle point at 2.5 in row 0 whose beam crosses (1, 0) or (1, 1).
        let origin = [Point3::new(0.5f32, 1.5, 1.9)];
        let pts = [
            Point3::new(4.5f32, 1.5, 1.0),
            Point3::new(2.5, 1.6, 0.0),
            Point3::new(2.5, 1.4, 0.0),
        ];
        let labels = [Label::Obstacle, Label::Ground, Label::Ground];
        grid.update(&scan(&pts, &labels, &origin));
        let p = |ix: usize, iy: usize| grid.probability(iy * 6 + ix);
        for ix in 0..4 {
            assert!(
                (p(ix, 1) - 0.4).abs() < 1e-6,
                "cell ({ix}, 1): {}",
                p(ix, 1)
            );
        }
        assert!((p(4, 1) - 0.7).abs() < 1e-6);
        assert_eq!(grid.state(5 + 6), CellState::Unknown);
        assert_eq!(grid.state(2), CellState::Unknown);
        // Without beams only the ground cell and the wall are seen.
        let mut cells = LogOddsGrid::new(g, LogOddsParams::default());
        cells.update(&scan(&pts, &labels, &origin));
        let seen: Vec<usize> = (0..g.len())
            .filter(|&i| cells.state(i) != CellState::Unknown)
            .collect();
        assert_eq!(seen, [8, 10]);
        // The wall cell crossed by a longer beam in the same scan keeps its hit.
        let mut grid = LogOddsGrid::new(g, params);
        let far = [Point3::new(4.5f32, 1.5, 1.0), Point3::new(5.5, 1.5, 1.5)];
        grid.update(&scan(&far, &[Label::Obstacle; 2], &origin));
        assert!((grid.probability(4 + 6) - 0.7).abs() < 1e-6);
        // A beam per point from its own origin.
        let mut own = LogOddsGrid::new(g, params);
        let origins = [Point3::new(0.5f32, 0.5, 1.9), Point3::new(0.5, 2.5, 1.9)];
        let two = [Point3::new(2.5f32, 0.5, 1.0), Point3::new(2.5, 2.5, 1.0)];
        own.update(&scan(&two, &[Label::Obstacle; 2], &origins));
        for (ix, iy) in [(0, 0), (1, 0), (0, 2), (1, 2)] {
            assert_eq!(own.state(iy * 6 + ix), CellState::Empty, "({ix}, {iy})");
        }
        assert_eq!(own.state(6), CellState::Unknown);
    }

    /// Forgetting shrinks every cell's log-odds by the factor per cycle; 1 keeps them.
    #[test]
    fn forgetting_shrinks_towards_one_half() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 1.0,
            width: 2,
            height: 1,
        };
        let pts = [Point3::new(0.5f32, 0.5, 0.5), Point3::new(1.5, 0.5, 0.0)];
        let labels = [Label::Obstacle, Label::Ground];
        for forgetting in [1.0, 0.9] {
            let mut grid = LogOddsGrid::new(
                g,
                LogOddsParams {
                    forgetting,
                    ..Default::default()
                },
            );
            grid.update(&scan(&pts, &labels, &O));
            for _ in 0..3 {
                grid.end_cycle();
            }
            let k = (forgetting as f32).powi(3);
            let l = |p: f64| f64::from(logit(p) as f32 * k);
            assert!((grid.probability(0) - 1.0 / (1.0 + (-l(0.7)).exp())).abs() < 1e-6);
            assert!((grid.probability(1) - 1.0 / (1.0 + (-l(0.4)).exp())).abs() < 1e-6);
            assert_eq!(
                (grid.state(0), grid.state(1)),
                (CellState::Occupied, CellState::Empty)
            );
        }
    }

    /// With the DS model's swept free space the log-odds grid clears the same cells the DS
    /// sensor model gives free mass.
    #[test]
    fn swept_misses_are_the_ds_models_free_cells() {
        let g = GridGeometry::centered(0.0, 0.0, 20.0, 20.0, 0.2);
        let fs = FreeSpaceParams::default();
        let origin = [Point3::new(0.0f32, 0.0, 1.9)];
        // Two returns per azimuth column of the sweep.
        let n = 2 * fs.azimuth_bins;
        let pts: Vec<Point3<f32>> = (0..n)
            .map(|k| {
                let a = k as f32 * std::f32::consts::TAU / n as f32;
                Point3::new(6.0 * a.cos(), 6.0 * a.sin(), 0.5)
            })
            .collect();
        let labels = vec![Label::Obstacle; pts.len()];
        let s = scan(&pts, &labels, &origin);
        let mut swept = Vec::new();
        sweep_free_space(&fs, &s, &g, &mut swept);
        assert!(swept.len() > 1000, "{}", swept.len());
        let mut grid = LogOddsGrid::new(
            g,
            LogOddsParams {
                misses: Misses::Swept(fs),
                ..Default::default()
            },
        );
        grid.update(&s);
        for z in &swept {
            assert_eq!(grid.state(z.index as usize), CellState::Empty);
        }
        let occupied = (0..g.len())
            .filter(|&i| grid.state(i) == CellState::Occupied)
            .count();
        let empty = (0..g.len())
            .filter(|&i| grid.state(i) == CellState::Empty)
            .count();
        assert_eq!(empty, swept.len());
        assert!(occupied > 100, "{occupied}");
    }
}
