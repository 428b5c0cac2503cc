//! OctoMap's occupancy mapping (Hornung et al. 2013) on the voxels of the obstacle band,
//! projected to the 2-D grid: the Bayesian baseline with OctoMap's own inverse sensor model.
//!
//! Every return is a beam from its laser origin: each voxel the beam passes through before
//! the voxel of its return gets logit(p_miss), the return's voxel logit(p_hit) — whatever
//! the return is (OctoMap knows no ground label: a ground return's voxel lies below the band
//! and is not projected, the beam's way through the band is). Per scan each voxel is updated
//! once, a hit before a miss (`insertPointCloud`); log-odds are clamped. The walk is
//! OctoMap's `computeRayKeys` (Amanatides & Woo in 3-D, ties stepped in the higher axis as
//! it does). Voxels are the grid's cells in x and y and `resolution`-high layers aligned at
//! multiples of the resolution in z (as OctoMap's keys are); the layers kept are those lying
//! wholly inside the obstacle band, [`Band::ground_max`, `Band::obstacle_max`] above the
//! ground. A column is OCC when one of its voxels is occupied (log-odds ≥ 0, OctoMap's
//! `isNodeOccupied` at p = 0.5), EMP when a voxel was observed and none is occupied, and UNK
//! when none was observed — the 2-D projection octomap_server makes. With the grid's origin
//! at a multiple of the resolution the voxels are OctoMap's own.
//!
//! Unlike the 2-D [`super::Misses::Beams`] clearing, a beam that passes over a low obstacle
//! (a car's roof) does not clear it: it crosses the voxels above.

use super::beam::{axis, clip};
use super::log_odds::{logit, LogOddsParams};
use crate::grid::GridGeometry;
use crate::ground::Band;
use crate::mass::CellState;
use crate::sensor_model::ScanInput;

/// Columns per tile side: voxels are stored in tiles of 16 × 16 columns, allocated when a
/// beam first reaches them.
const TILE: usize = 16;
/// Layers per mask word.
const WORD: usize = 64;

#[derive(Debug, Clone)]
struct Tile {
    /// Log-odds per voxel (column-major: the layers of a column together); NaN unobserved.
    log_odds: Box<[f32]>,
}

/// The voxel band and its 2-D projection (see the module docs).
#[derive(Debug, Clone)]
pub struct OctoMapGrid {
    geometry: GridGeometry,
    /// World z key (z / resolution, floored) of layer 0.
    key0: i64,
    layers: usize,
    tiles_x: usize,
    tiles: Vec<Option<Tile>>,
    /// This scan's misses and hits: one bit per layer, `words` words per column, the
    /// columns in tiles of [`TILE`] × [`TILE`] as the voxels are ([`OctoMapGrid::slot`]):
    /// a beam's walk stays in a few kilobytes for many steps, where a row-major layout
    /// jumps a grid row (tens of kilobytes on a drive's map) at every step in y.
    miss: Vec<u64>,
    hit: Vec<u64>,
    words: usize,
    /// The columns marked this scan, as slots.
    touched: Vec<u32>,
    hit_step: f32,
    miss_step: f32,
    min: f32,
    max: f32,
}

impl OctoMapGrid {
    /// The layers [`OctoMapGrid::new`] keeps at `resolution` inside `band`: (world z key of
    /// the lowest, how many).
    fn band_layers(resolution: f64, band: &Band) -> (i64, usize) {
        let lo = f64::from(band.ground_z) + f64::from(band.ground_max);
        let hi = f64::from(band.ground_z) + f64::from(band.obstacle_max);
        // Layers [k·res, (k+1)·res) wholly inside [lo, hi] (a hair of tolerance for the
        // decimal band limits).
        let eps = 1e-9 * resolution;
        let key0 = ((lo - eps) / resolution).ceil() as i64;
        let key1 = ((hi + eps) / resolution).floor() as i64;
        (key0, (key1 - key0).max(0) as usize)
    }

    /// Bytes per column when every column is observed (the voxels' log-odds and the scan
    /// masks): what a memory budget reserves.
    pub fn bytes_per_column(resolution: f64, band: &Band) -> usize {
        let layers = Self::band_layers(resolution, band).1;
        4 * layers + 16 * layers.div_ceil(WORD).max(1)
    }

    /// An unobserved map over `geometry`, the layers inside `band`, OctoMap's parameters
    /// from `params` (its `misses` and `forgetting` do not apply).
    pub fn new(geometry: GridGeometry, band: &Band, params: &LogOddsParams) -> OctoMapGrid {
        let (key0, layers) = Self::band_layers(geometry.resolution, band);
        let tiles_x = geometry.width.div_ceil(TILE);
        let tiles_y = geometry.height.div_ceil(TILE);
        let words = layers.div_ceil(WORD).max(1);
        OctoMapGrid {
            geometry,
            key0,
            layers,
            tiles_x,
            tiles: vec![None; tiles_x * tiles_y],
            miss: vec![0; tiles_x * tiles_y * TILE * TILE * words],
            hit: vec![0; tiles_x * tiles_y * TILE * TILE * words],
            words,
            touched: Vec::new(),
            hit_step: logit(params.p_hit) as f32,
            miss_step: logit(params.p_miss) as f32,
            min: logit(params.p_min) as f32,
            max: logit(params.p_max) as f32,
        }
    }

    /// The geometry of the projection.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The voxel layers: (world z of the lowest layer's floor, how many).
    pub fn layers(&self) -> (f64, usize) {
        (self.key0 as f64 * self.geometry.resolution, self.layers)
    }

    /// Bytes held by the voxel tiles and the scan masks.
    pub fn memory_bytes(&self) -> usize {
        let per_tile = TILE * TILE * self.layers * 4;
        self.tiles.iter().flatten().count() * per_tile + (self.miss.len() + self.hit.len()) * 8
    }

    /// The mask slot of column (ix, iy): its tile's, then its place in the tile.
    #[inline]
    fn slot(&self, ix: usize, iy: usize) -> usize {
        ((iy / TILE) * self.tiles_x + ix / TILE) * (TILE * TILE) + (iy % TILE) * TILE + ix % TILE
    }

    /// Column (ix, iy) of a mask slot.
    #[cfg(test)]
    fn column_of_slot(&self, slot: usize) -> (usize, usize) {
        let (tile, at) = (slot / (TILE * TILE), slot % (TILE * TILE));
        (
            (tile % self.tiles_x) * TILE + at % TILE,
            (tile / self.tiles_x) * TILE + at / TILE,
        )
    }

    fn column(&self, index: usize) -> Option<&[f32]> {
        let (ix, iy) = self.geometry.cell_of_index(index);
        let tile = self.tiles[(iy / TILE) * self.tiles_x + ix / TILE].as_ref()?;
        let c = ((iy % TILE) * TILE + ix % TILE) * self.layers;
        Some(&tile.log_odds[c..c + self.layers])
    }

    /// Log-odds of voxel `layer` of column `index` (None unobserved).
    pub fn voxel(&self, index: usize, layer: usize) -> Option<f32> {
        self.column(index).map(|c| c[layer]).filter(|l| !l.is_nan())
    }

    /// The largest log-odds of an observed voxel in the column (None: none observed).
    fn column_max(&self, index: usize) -> Option<f32> {
        self.column(index)?
            .iter()
            .copied()
            .filter(|l| !l.is_nan())
            .reduce(f32::max)
    }

    /// The projected state (module docs).
    pub fn state(&self, index: usize) -> CellState {
        match self.column_max(index) {
            None => CellState::Unknown,
            Some(l) if l >= 0.0 => CellState::Occupied,
            Some(_) => CellState::Empty,
        }
    }

    /// The occupancy probability of the column's most occupied voxel (0.5 unobserved).
    pub fn probability(&self, index: usize) -> f64 {
        self.column_max(index)
            .map_or(0.5, |l| 1.0 - 1.0 / (1.0 + f64::from(l).exp()))
    }

    /// Integrates one scan: every return's beam from its origin.
    pub fn update(&mut self, scan: &ScanInput<'_>) {
        if self.layers == 0 {
            return;
        }
        for (i, p) in scan.points.iter().enumerate() {
            let o = scan.origin(i);
            let from = [f64::from(o.x), f64::from(o.y), f64::from(o.z)];
            let to = [f64::from(p.x), f64::from(p.y), f64::from(p.z)];
            self.beam(from, to);
        }
        let (words, layers) = (self.words, self.layers);
        let n = TILE * TILE * layers;
        // In slot order the voxels are visited tile by tile, column by column: the order
        // they lie in memory (each column is updated alone, so any order gives the same).
        self.touched.sort_unstable();
        for &slot in &self.touched {
            let slot = slot as usize;
            let tile = self.tiles[slot / (TILE * TILE)].get_or_insert_with(|| Tile {
                log_odds: vec![f32::NAN; n].into_boxed_slice(),
            });
            let base = (slot % (TILE * TILE)) * layers;
            for k in 0..words {
                let m = slot * words + k;
                let (hits, misses) = (self.hit[m], self.miss[m] & !self.hit[m]);
                for (mut bits, step) in [(hits, self.hit_step), (misses, self.miss_step)] {
                    while bits != 0 {
                        let layer = k * WORD + bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        let l = &mut tile.log_odds[base + layer];
                        let prior = if l.is_nan() { 0.0 } else { *l };
                        *l = (prior + step).clamp(self.min, self.max);
                    }
                }
                self.hit[m] = 0;
                self.miss[m] = 0;
            }
        }
        self.touched.clear();
    }

    /// Marks voxel (ix, iy, world z key) as hit this scan, if it lies in the band.
    #[inline]
    fn put_hit(&mut self, key: [i64; 3]) {
        let g = &self.geometry;
        let kz = key[2] - self.key0;
        if key[0] < 0
            || key[1] < 0
            || kz < 0
            || key[0] >= g.width as i64
            || key[1] >= g.height as i64
            || kz >= self.layers as i64
        {
            return;
        }
        let slot = self.slot(key[0] as usize, key[1] as usize);
        let kz = kz as usize;
        let words = &mut [&mut self.miss, &mut self.hit];
        let first = slot * self.words;
        let fresh = (first..first + self.words).all(|m| words[0][m] | words[1][m] == 0);
        if fresh {
            self.touched.push(slot as u32);
        }
        words[1][first + kz / WORD] |= 1u64 << (kz % WORD);
    }

    /// One beam from `from` to `to` (world coordinates): the end voxel gets a hit, every
    /// voxel of the band the segment passes through a miss (the end voxel's miss loses to
    /// its hit, as in OctoMap's `computeRayKeys`, which leaves the end key out). The
    /// segment is clipped to the band's box, then walked column by column (the 2-D
    /// Amanatides–Woo walk); in each column the layers between the heights where the
    /// segment enters and leaves it are the voxels it crosses — the voxels a 3-D walk
    /// visits (tested against one), at the cost of a 2-D walk. At most width + height
    /// steps.
    fn beam(&mut self, from: [f64; 3], to: [f64; 3]) {
        let g = self.geometry;
        let res = g.resolution;
        let a = [
            (from[0] - g.origin_x) / res,
            (from[1] - g.origin_y) / res,
            from[2] / res - self.key0 as f64,
        ];
        let b = [
            (to[0] - g.origin_x) / res,
            (to[1] - g.origin_y) / res,
            to[2] / res - self.key0 as f64,
        ];
        if !a.iter().chain(&b).all(|v| v.is_finite()) {
            return;
        }
        let floor = floor_i64;
        self.put_hit([floor(b[0]), floor(b[1]), floor(b[2]) + self.key0]);
        if [floor(a[0]), floor(a[1]), floor(a[2])] == [floor(b[0]), floor(b[1]), floor(b[2])] {
            return;
        }
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let size = [g.width as f64, g.height as f64, self.layers as f64];
        let Some((t0, t1)) = clip(a, d, size) else {
            return;
        };
        let at = |i: usize, t: f64| a[i] + t * d[i];
        let clamp = |v: f64, n: usize| floor_i64(v).clamp(0, n as i64 - 1);
        let (mut ix, mut iy) = (clamp(at(0, t0), g.width), clamp(at(1, t0), g.height));
        let (sx, mut tx, dtx) = axis(d[0], ix, a[0]);
        let (sy, mut ty, dty) = axis(d[1], iy, a[1]);
        let top = self.layers as i64 - 1;
        // The layer where the segment enters the column: where it left the one before (⌊⌋
        // is monotonic, so ⌊min(za, zb)⌋ = min(⌊za⌋, ⌊zb⌋): one floor per column). The
        // times are finite or +∞, never NaN: plain comparisons pick the minimum.
        let mut enter_layer = floor_i64(at(2, t0));
        for _ in 0..=(g.width + g.height) {
            let next = if tx < ty { tx } else { ty };
            let leave = if next < t1 { next } else { t1 };
            let leave_layer = floor_i64(at(2, leave));
            let lo = enter_layer.min(leave_layer).clamp(0, top) as usize;
            let hi = enter_layer.max(leave_layer).clamp(0, top) as usize;
            self.miss_layers(self.slot(ix as usize, iy as usize), lo, hi);
            if leave >= t1 {
                return;
            }
            if tx < ty || (tx == ty && sx != 0) {
                ix += sx;
                tx += dtx;
            } else {
                iy += sy;
                ty += dty;
            }
            if ix < 0 || iy < 0 || ix >= g.width as i64 || iy >= g.height as i64 {
                return;
            }
            enter_layer = leave_layer;
        }
    }

    /// Marks layers `lo..=hi` of the column at mask slot `slot` as missed this scan.
    #[inline]
    fn miss_layers(&mut self, slot: usize, lo: usize, hi: usize) {
        let first = slot * self.words;
        if (first..first + self.words).all(|m| self.miss[m] | self.hit[m] == 0) {
            self.touched.push(slot as u32);
        }
        for k in lo / WORD..=hi / WORD {
            let from = if k == lo / WORD { lo % WORD } else { 0 };
            let to = if k == hi / WORD { hi % WORD } else { WORD - 1 };
            let bits = (u64::MAX >> (WORD - 1 - to)) & (u64::MAX << from);
            self.miss[first + k] |= bits;
        }
    }
}

/// ⌊v⌋ for finite v within ±2⁶³ (without the libm call `f64::floor` makes on a baseline
/// x86-64 target; the walk takes two per column).
#[inline]
fn floor_i64(v: f64) -> i64 {
    let i = v as i64;
    if (i as f64) > v {
        i - 1
    } else {
        i
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground::Label;
    use nalgebra::Point3;
    use std::collections::BTreeSet;

    fn grid() -> OctoMapGrid {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.5,
            width: 12,
            height: 4,
        };
        OctoMapGrid::new(g, &Band::default(), &LogOddsParams::default())
    }

    fn insert(m: &mut OctoMapGrid, points: &[Point3<f32>], origin: Point3<f32>) {
        let labels = vec![Label::Obstacle; points.len()];
        m.update(&ScanInput {
            points,
            labels: &labels,
            origins: &[origin],
            ground_z: 0.0,
        });
    }

    /// OctoMap's `computeRayKeys` as a 3-D Amanatides–Woo walk (the reference the
    /// column-by-column walk is tested against): the band voxels before the end voxel.
    fn ray_keys(m: &OctoMapGrid, from: [f64; 3], to: [f64; 3]) -> BTreeSet<[i64; 3]> {
        let mut keys = BTreeSet::new();
        let g = m.geometry;
        let res = g.resolution;
        let grid = |p: [f64; 3]| {
            [
                (p[0] - g.origin_x) / res,
                (p[1] - g.origin_y) / res,
                p[2] / res - m.key0 as f64,
            ]
        };
        let (a, b) = (grid(from), grid(to));
        if !a.iter().chain(&b).all(|v| v.is_finite()) {
            return keys;
        }
        let key = |p: [f64; 3]| {
            [
                p[0].floor() as i64,
                p[1].floor() as i64,
                p[2].floor() as i64,
            ]
        };
        let end = key(b);
        let start = key(a);
        if start == end {
            return keys;
        }
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        // The part t ∈ [t0, t1] of the segment inside the box.
        let size = [g.width as f64, g.height as f64, m.layers as f64];
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for i in 0..3 {
            for (p, q) in [(-d[i], a[i]), (d[i], size[i] - a[i])] {
                if p == 0.0 {
                    if q < 0.0 {
                        return keys;
                    }
                } else {
                    let r = q / p;
                    if p < 0.0 {
                        t0 = t0.max(r);
                    } else {
                        t1 = t1.min(r);
                    }
                }
            }
        }
        if t0 > t1 {
            return keys;
        }
        // Start where the segment enters the box (the origin's voxel when inside).
        let mut cur = if t0 == 0.0 {
            start
        } else {
            let mut k = key([a[0] + t0 * d[0], a[1] + t0 * d[1], a[2] + t0 * d[2]]);
            for i in 0..3 {
                k[i] = k[i].clamp(0, size[i] as i64 - 1);
            }
            k
        };
        let mut step = [0i64; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        for i in 0..3 {
            if d[i] > 0.0 {
                step[i] = 1;
                t_max[i] = (cur[i] as f64 + 1.0 - a[i]) / d[i];
                t_delta[i] = 1.0 / d[i];
            } else if d[i] < 0.0 {
                step[i] = -1;
                t_max[i] = (cur[i] as f64 - a[i]) / d[i];
                t_delta[i] = -1.0 / d[i];
            }
        }
        let offset = [0, 0, m.key0];
        for _ in 0..=(g.width + g.height + m.layers) {
            if cur == end {
                return keys;
            }
            keys.insert([cur[0], cur[1], cur[2] + offset[2]]);
            // OctoMap: x only when strictly below both, y when strictly below z, else z.
            let dim = if t_max[0] < t_max[1] {
                if t_max[0] < t_max[2] {
                    0
                } else {
                    2
                }
            } else if t_max[1] < t_max[2] {
                1
            } else {
                2
            };
            if t_max[dim] > t1 {
                return keys;
            }
            cur[dim] += step[dim];
            t_max[dim] += t_delta[dim];
            if cur[dim] < 0 || cur[dim] >= size[dim] as i64 {
                return keys;
            }
        }
        keys
    }

    /// The voxels the column walk marks for one beam, the end voxel left out.
    fn marked(m: &mut OctoMapGrid, from: [f64; 3], to: [f64; 3]) -> BTreeSet<[i64; 3]> {
        m.beam(from, to);
        let res = m.geometry.resolution;
        let end = [
            ((to[0] - m.geometry.origin_x) / res).floor() as i64,
            ((to[1] - m.geometry.origin_y) / res).floor() as i64,
            (to[2] / res).floor() as i64,
        ];
        let mut out = BTreeSet::new();
        for &slot in &m.touched {
            let slot = slot as usize;
            let (ix, iy) = m.column_of_slot(slot);
            for layer in 0..m.layers {
                let w = slot * m.words + layer / WORD;
                if m.miss[w] >> (layer % WORD) & 1 == 1 {
                    let key = [ix as i64, iy as i64, layer as i64 + m.key0];
                    if key != end {
                        out.insert(key);
                    }
                }
            }
        }
        for w in m.miss.iter_mut().chain(m.hit.iter_mut()) {
            *w = 0;
        }
        m.touched.clear();
        out
    }

    /// The column walk visits the voxels of the 3-D walk, for random beams from inside and
    /// outside the box, at 0.1 m (18 layers) and 0.02 m (92 layers: two mask words).
    #[test]
    fn column_walk_visits_the_voxels_of_the_3d_walk() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for res in [0.1, 0.02] {
            let g = GridGeometry {
                origin_x: -3.0,
                origin_y: 2.0,
                resolution: res,
                width: (8.0 / res) as usize,
                height: (6.0 / res) as usize,
            };
            let mut m = OctoMapGrid::new(g, &Band::default(), &LogOddsParams::default());
            let mut total = 0;
            for _ in 0..400 {
                let mut p = || {
                    [
                        rng.random_range(-4.0..6.0),
                        rng.random_range(1.0..9.0),
                        rng.random_range(-0.5..2.6),
                    ]
                };
                let (from, to) = (p(), p());
                let reference = ray_keys(&m, from, to);
                total += reference.len();
                assert_eq!(
                    marked(&mut m, from, to),
                    reference,
                    "{from:?} → {to:?} at {res} m"
                );
            }
            assert!(total > 10_000, "{total}");
        }
    }

    #[test]
    fn floor_of_negative_and_positive_values() {
        for v in [-2.5, -2.0, -0.1, -0.0, 0.0, 0.3, 1.0, 7.99, 1e12, -1e12] {
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
    }

    #[test]
    fn layers_lie_inside_the_band() {
        let m = grid();
        // Band 0.15–2.0 m at 0.5 m voxels: [0.5, 1.0), [1.0, 1.5), [1.5, 2.0).
        assert_eq!(m.layers(), (0.5, 3));
        let g = GridGeometry::centered(0.0, 0.0, 10.0, 10.0, 0.1);
        let m = OctoMapGrid::new(g, &Band::default(), &LogOddsParams::default());
        // 0.1 m voxels: [0.2, 0.3) … [1.9, 2.0).
        assert_eq!(m.layers().1, 18);
        assert!((m.layers().0 - 0.2).abs() < 1e-12);
        assert_eq!(
            OctoMapGrid::bytes_per_column(0.1, &Band::default()),
            4 * 18 + 16
        );
        // 0.02 m: 92 layers in two mask words.
        assert_eq!(
            OctoMapGrid::bytes_per_column(0.02, &Band::default()),
            4 * 92 + 32
        );
    }

    /// A beam over a low wall to a high one: the low wall's column keeps its hit, the
    /// voxels the beam crossed are free, the ground beyond the sensor's reach unknown.
    #[test]
    fn beams_over_low_obstacles_do_not_clear_them() {
        let mut m = grid();
        let o = Point3::new(0.25f32, 1.25, 1.75);
        // The low wall at x = 2.25 (voxel layer 0), then a beam over it at 1.75 m to x = 5.25.
        insert(&mut m, &[Point3::new(2.25, 1.25, 0.75)], o);
        for _ in 0..5 {
            insert(&mut m, &[Point3::new(5.25, 1.25, 1.75)], o);
        }
        let idx = |ix: usize, iy: usize| iy * 12 + ix;
        assert_eq!(m.state(idx(4, 2)), CellState::Occupied);
        assert_eq!(m.state(idx(10, 2)), CellState::Occupied);
        for ix in [0, 1, 2, 3, 5, 6, 7, 8, 9] {
            assert_eq!(m.state(idx(ix, 2)), CellState::Empty, "column {ix}");
        }
        assert_eq!(m.state(idx(11, 2)), CellState::Unknown);
        assert_eq!(m.state(idx(4, 0)), CellState::Unknown);
        // Six updates of the far wall's voxel: clamped at p_max.
        let l = m.voxel(idx(10, 2), 2).unwrap();
        assert!((l - logit(0.97) as f32).abs() < 1e-6, "{l}");
        // The low wall's voxel kept its single hit; the beam's voxels above it 5 misses.
        assert!((m.voxel(idx(4, 2), 0).unwrap() - logit(0.7) as f32).abs() < 1e-6);
        let five = (5.0 * logit(0.4) as f32).max(logit(0.12) as f32);
        assert!((m.voxel(idx(4, 2), 2).unwrap() - five).abs() < 1e-5);
        assert!(m.probability(idx(4, 2)) > 0.69);
        assert_eq!(m.probability(idx(11, 2)), 0.5);
    }

    /// A hit and a miss of one voxel in one scan: the hit, once; a ground return's beam
    /// clears the band on its way down and leaves its own (sub-band) voxel out.
    #[test]
    fn one_update_per_voxel_per_scan_and_ground_beams() {
        let mut m = grid();
        let o = Point3::new(0.25f32, 1.25, 1.75);
        // Two beams to the same voxel and one through it to beyond.
        insert(
            &mut m,
            &[
                Point3::new(2.25, 1.25, 1.75),
                Point3::new(2.3, 1.3, 1.8),
                Point3::new(4.25, 1.25, 1.75),
            ],
            o,
        );
        assert!((m.voxel(2 * 12 + 4, 2).unwrap() - logit(0.7) as f32).abs() < 1e-6);
        let mut m = grid();
        // To the ground at x = 5.25: the beam falls 1.75 m over 5 m, below 0.5 m after x ≈ 3.8.
        insert(&mut m, &[Point3::new(5.25, 1.25, 0.0)], o);
        for ix in 0..=7 {
            assert_eq!(m.state(2 * 12 + ix), CellState::Empty, "column {ix}");
        }
        for ix in 8..12 {
            assert_eq!(m.state(2 * 12 + ix), CellState::Unknown, "column {ix}");
        }
    }

    /// Beams from outside the grid and to far outside it, and non-finite points.
    #[test]
    fn beams_are_clipped_to_the_band() {
        let mut m = grid();
        insert(
            &mut m,
            &[
                Point3::new(100.0, 1.25, 1.75),
                Point3::new(f32::NAN, 0.0, 1.0),
            ],
            Point3::new(-20.0, 1.25, 1.75),
        );
        for ix in 0..12 {
            assert_eq!(m.state(2 * 12 + ix), CellState::Empty, "column {ix}");
        }
        assert_eq!(m.state(0), CellState::Unknown);
        assert!(m.memory_bytes() > 0);
    }
}
