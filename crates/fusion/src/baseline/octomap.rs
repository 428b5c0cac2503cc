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

use rayon::prelude::*;

use super::beam::{axis, clip};
use super::log_odds::{logit, LogOddsParams};
use crate::grid::GridGeometry;
use crate::ground::Band;
use crate::mass::CellState;
use crate::sensor_model::ScanInput;

/// Columns per tile side: voxels are stored in tiles of 16 × 16 columns, allocated when a
/// beam first reaches them.
const TILE: usize = 16;
/// Columns per tile.
const TILE_COLUMNS: usize = TILE * TILE;
/// Layers per mask word.
const WORD: usize = 64;
/// Most parts a scan's beams are walked in, in parallel (each part marks its own masks).
pub const MAX_PARTS: usize = 2;
/// Fewest beams a part walks (a smaller scan is walked in fewer parts).
const MIN_BEAMS_PER_PART: usize = 4096;

#[derive(Debug, Clone)]
struct Tile {
    /// Log-odds per voxel (column-major: the layers of a column together); NaN unobserved.
    log_odds: Box<[f32]>,
}

impl Tile {
    /// A tile of `layers`-high columns, every voxel unobserved.
    fn unobserved(layers: usize) -> Tile {
        Tile {
            log_odds: vec![f32::NAN; TILE_COLUMNS * layers].into_boxed_slice(),
        }
    }
}

/// Where voxels and mask words lie: the grid, the band's layers, the tiling.
#[derive(Debug, Clone, Copy)]
struct Layout {
    geometry: GridGeometry,
    /// World z key (z / resolution, floored) of layer 0.
    key0: i64,
    layers: usize,
    tiles_x: usize,
    /// Mask words per column.
    words: usize,
}

impl Layout {
    /// The mask slot of column (ix, iy): its tile's, then its place in the tile. In slot
    /// order a beam's walk stays in a few kilobytes for many steps, where a row-major
    /// layout jumps a grid row (tens of kilobytes on a drive's map) at every step in y.
    #[inline]
    fn slot(&self, ix: usize, iy: usize) -> usize {
        ((iy / TILE) * self.tiles_x + ix / TILE) * TILE_COLUMNS + (iy % TILE) * TILE + ix % TILE
    }

    /// Where column (ix, iy)'s voxels are: its tile, and the offset of its first layer in
    /// the tile's log-odds (the tiles hold their columns in slot order).
    #[inline]
    fn voxels_at(&self, ix: usize, iy: usize) -> (usize, usize) {
        let slot = self.slot(ix, iy);
        (slot / TILE_COLUMNS, (slot % TILE_COLUMNS) * self.layers)
    }

    /// Column (ix, iy) of a mask slot.
    #[cfg(test)]
    fn column_of_slot(&self, slot: usize) -> (usize, usize) {
        let (tile, at) = (slot / TILE_COLUMNS, slot % TILE_COLUMNS);
        (
            (tile % self.tiles_x) * TILE + at % TILE,
            (tile / self.tiles_x) * TILE + at / TILE,
        )
    }
}

/// A scan's misses and hits from some of its beams: one bit per layer, `words` words per
/// column, in slot order (zero between scans). Each part of a scan's beams marks its own;
/// the parts' marks are then united (a union: the result does not depend on how the beams
/// were split).
#[derive(Debug, Clone)]
struct Marks {
    miss: Vec<u64>,
    hit: Vec<u64>,
    /// The columns marked this scan, as slots.
    touched: Vec<u32>,
}

impl Marks {
    fn new(l: &Layout, tiles: usize) -> Marks {
        let words = tiles * TILE_COLUMNS * l.words;
        Marks {
            miss: vec![0; words],
            hit: vec![0; words],
            touched: Vec::new(),
        }
    }

    /// Bytes held by the masks.
    fn bytes(&self) -> usize {
        (self.miss.len() + self.hit.len()) * 8
    }

    /// The miss and hit words of the column at `slot`; the column is recorded as touched
    /// when it had no mark yet.
    #[inline]
    fn column(&mut self, l: &Layout, slot: usize) -> (&mut [u64], &mut [u64]) {
        let w = l.words;
        let at = slot * w;
        let (miss, hit) = (&mut self.miss[at..at + w], &mut self.hit[at..at + w]);
        if miss.iter().zip(hit.iter()).all(|(m, h)| m | h == 0) {
            self.touched.push(slot as u32);
        }
        (miss, hit)
    }

    /// Marks voxel (ix, iy, world z key) as hit this scan, if it lies in the band.
    #[inline]
    fn put_hit(&mut self, l: &Layout, key: [i64; 3]) {
        let g = &l.geometry;
        let kz = key[2] - l.key0;
        if key[0] < 0
            || key[1] < 0
            || kz < 0
            || key[0] >= g.width as i64
            || key[1] >= g.height as i64
            || kz >= l.layers as i64
        {
            return;
        }
        let kz = kz as usize;
        let (_, hit) = self.column(l, l.slot(key[0] as usize, key[1] as usize));
        hit[kz / WORD] |= 1u64 << (kz % WORD);
    }

    /// Marks layers `lo..=hi` of the column at mask slot `slot` as missed this scan.
    #[inline]
    fn miss_layers(&mut self, l: &Layout, slot: usize, lo: usize, hi: usize) {
        let (miss, _) = self.column(l, slot);
        for (k, word) in miss
            .iter_mut()
            .enumerate()
            .take(hi / WORD + 1)
            .skip(lo / WORD)
        {
            let from = if k == lo / WORD { lo % WORD } else { 0 };
            let to = if k == hi / WORD { hi % WORD } else { WORD - 1 };
            *word |= (u64::MAX >> (WORD - 1 - to)) & (u64::MAX << from);
        }
    }

    /// Adds `other`'s marks to these and clears `other`'s.
    fn absorb(&mut self, other: &mut Marks, l: &Layout) {
        let w = l.words;
        for &slot in &other.touched {
            let slot = slot as usize;
            let (miss, hit) = self.column(l, slot);
            for k in 0..w {
                miss[k] |= std::mem::take(&mut other.miss[slot * w + k]);
                hit[k] |= std::mem::take(&mut other.hit[slot * w + k]);
            }
        }
        other.touched.clear();
    }

    /// One beam from `from` to `to` (world coordinates): the end voxel gets a hit, every
    /// voxel of the band the segment passes through a miss (the end voxel's miss loses to
    /// its hit, as in OctoMap's `computeRayKeys`, which leaves the end key out). The
    /// segment is clipped to the band's box, then walked column by column (the 2-D
    /// Amanatides–Woo walk); in each column the layers between the heights where the
    /// segment enters and leaves it are the voxels it crosses — the voxels a 3-D walk
    /// visits (tested against one), at the cost of a 2-D walk. At most width + height
    /// steps.
    fn beam(&mut self, l: &Layout, from: [f64; 3], to: [f64; 3]) {
        let g = l.geometry;
        let res = g.resolution;
        let a = [
            (from[0] - g.origin_x) / res,
            (from[1] - g.origin_y) / res,
            from[2] / res - l.key0 as f64,
        ];
        let b = [
            (to[0] - g.origin_x) / res,
            (to[1] - g.origin_y) / res,
            to[2] / res - l.key0 as f64,
        ];
        if !a.iter().chain(&b).all(|v| v.is_finite()) {
            return;
        }
        let floor = floor_i64;
        self.put_hit(l, [floor(b[0]), floor(b[1]), floor(b[2]) + l.key0]);
        if [floor(a[0]), floor(a[1]), floor(a[2])] == [floor(b[0]), floor(b[1]), floor(b[2])] {
            return;
        }
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let size = [g.width as f64, g.height as f64, l.layers as f64];
        let Some((t0, t1)) = clip(a, d, size) else {
            return;
        };
        let at = |i: usize, t: f64| a[i] + t * d[i];
        let clamp = |v: f64, n: usize| floor_i64(v).clamp(0, n as i64 - 1);
        let (mut ix, mut iy) = (clamp(at(0, t0), g.width), clamp(at(1, t0), g.height));
        let (sx, mut tx, dtx) = axis(d[0], ix, a[0]);
        let (sy, mut ty, dty) = axis(d[1], iy, a[1]);
        let top = l.layers as i64 - 1;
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
            self.miss_layers(l, l.slot(ix as usize, iy as usize), lo, hi);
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
}

/// The voxel band and its 2-D projection (see the module docs).
#[derive(Debug, Clone)]
pub struct OctoMapGrid {
    layout: Layout,
    /// Where the grid is on the world lattice ([`OctoMapGrid::follow`]).
    window: crate::window::Window,
    tiles: Vec<Option<Tile>>,
    /// Per column in slot order, the largest log-odds of its observed voxels (NaN: none
    /// observed), kept by [`OctoMapGrid::update`] for the columns it changes: the
    /// projection reads one number per cell.
    top: Vec<f32>,
    /// The scan masks of each part a scan's beams are walked in (grown to the parts used).
    marks: Vec<Marks>,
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

    /// Bytes per column when every column is observed (the voxels' log-odds, the column's
    /// largest one, and the scan masks of [`MAX_PARTS`] parts): what a memory budget
    /// reserves.
    pub fn bytes_per_column(resolution: f64, band: &Band) -> usize {
        let layers = Self::band_layers(resolution, band).1;
        4 * layers + 4 + 16 * layers.div_ceil(WORD).max(1) * MAX_PARTS
    }

    /// An unobserved map over `geometry`, the layers inside `band`, OctoMap's parameters
    /// from `params` (its `misses` and `forgetting` do not apply).
    pub fn new(geometry: GridGeometry, band: &Band, params: &LogOddsParams) -> OctoMapGrid {
        let (key0, layers) = Self::band_layers(geometry.resolution, band);
        let tiles_x = geometry.width.div_ceil(TILE);
        let tiles_y = geometry.height.div_ceil(TILE);
        let layout = Layout {
            geometry,
            key0,
            layers,
            tiles_x,
            words: layers.div_ceil(WORD).max(1),
        };
        OctoMapGrid {
            marks: vec![Marks::new(&layout, tiles_x * tiles_y)],
            window: crate::window::Window::new(geometry),
            layout,
            tiles: vec![None; tiles_x * tiles_y],
            top: vec![f32::NAN; tiles_x * tiles_y * TILE_COLUMNS],
            hit_step: logit(params.p_hit) as f32,
            miss_step: logit(params.p_miss) as f32,
            min: logit(params.p_min) as f32,
            max: logit(params.p_max) as f32,
        }
    }

    /// The geometry of the projection.
    pub fn geometry(&self) -> &GridGeometry {
        &self.layout.geometry
    }

    /// Moves the grid with the vehicle as [`crate::EvidentialGrid::follow`] moves the DS
    /// map (the same window on the same lattice): centred on the lattice point nearest to
    /// (`x`, `y`), by whole cells; the columns that enter are unobserved and what leaves is
    /// forgotten. The observed columns are copied into their new tiles; the voxel layers do
    /// not move. Indices after it refer to the moved grid.
    pub fn follow(&mut self, x: f64, y: f64) {
        let (sx, sy) = self.window.center_on(x, y).shift;
        if (sx, sy) == (0, 0) {
            return;
        }
        let l = self.layout;
        let (w, h, layers) = (l.geometry.width, l.geometry.height, l.layers);
        let (tiles, columns) = (self.tiles.len(), self.top.len());
        let old_tiles = std::mem::replace(&mut self.tiles, vec![None; tiles]);
        let old_top = std::mem::replace(&mut self.top, vec![f32::NAN; columns]);
        for iy in 0..h {
            let fy = iy as i64 + sy;
            if !(0..h as i64).contains(&fy) {
                continue;
            }
            for ix in 0..w {
                let fx = ix as i64 + sx;
                if !(0..w as i64).contains(&fx) {
                    continue;
                }
                let (fx, fy) = (fx as usize, fy as usize);
                // A column with no observed voxel has nothing to carry.
                let top = old_top[l.slot(fx, fy)];
                let ((from_tile, c), (to_tile, d)) = (l.voxels_at(fx, fy), l.voxels_at(ix, iy));
                let Some(src) = old_tiles[from_tile].as_ref().filter(|_| !top.is_nan()) else {
                    continue;
                };
                let dst = self.tiles[to_tile].get_or_insert_with(|| Tile::unobserved(layers));
                dst.log_odds[d..d + layers].copy_from_slice(&src.log_odds[c..c + layers]);
                self.top[l.slot(ix, iy)] = top;
            }
        }
        self.layout.geometry = self.window.geometry();
    }

    /// The voxel layers: (world z of the lowest layer's floor, how many).
    pub fn layers(&self) -> (f64, usize) {
        let l = &self.layout;
        (l.key0 as f64 * l.geometry.resolution, l.layers)
    }

    /// Bytes held by the voxel tiles and the scan masks.
    pub fn memory_bytes(&self) -> usize {
        let per_tile = TILE_COLUMNS * self.layout.layers * 4;
        let marks: usize = self.marks.iter().map(Marks::bytes).sum();
        self.tiles.iter().flatten().count() * per_tile + self.top.len() * 4 + marks
    }

    fn column(&self, index: usize) -> Option<&[f32]> {
        let l = &self.layout;
        let (ix, iy) = l.geometry.cell_of_index(index);
        let (tile, c) = l.voxels_at(ix, iy);
        Some(&self.tiles[tile].as_ref()?.log_odds[c..c + l.layers])
    }

    /// Log-odds of voxel `layer` of column `index` (None unobserved).
    pub fn voxel(&self, index: usize, layer: usize) -> Option<f32> {
        self.column(index).map(|c| c[layer]).filter(|l| !l.is_nan())
    }

    /// The largest log-odds of an observed voxel in the column (None: none observed).
    fn column_max(&self, index: usize) -> Option<f32> {
        let (ix, iy) = self.layout.geometry.cell_of_index(index);
        self.top
            .get(self.layout.slot(ix, iy))
            .copied()
            .filter(|l| !l.is_nan())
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

    /// Integrates one scan: every return's beam from its origin. The beams are walked in up
    /// to [`MAX_PARTS`] parts in parallel, each marking its own masks; the marks are united,
    /// then every marked voxel is updated once. The result does not depend on the parts.
    pub fn update(&mut self, scan: &ScanInput<'_>) {
        let l = self.layout;
        if l.layers == 0 {
            return;
        }
        let n = scan.points.len();
        let parts = rayon::current_num_threads()
            .min(n.div_ceil(MIN_BEAMS_PER_PART))
            .clamp(1, MAX_PARTS);
        while self.marks.len() < parts {
            self.marks.push(Marks::new(&l, self.tiles.len()));
        }
        let chunk = n.div_ceil(parts);
        self.marks[..parts]
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, marks)| {
                for i in k * chunk..((k + 1) * chunk).min(n) {
                    let (o, p) = (scan.origin(i), scan.points[i]);
                    let from = [f64::from(o.x), f64::from(o.y), f64::from(o.z)];
                    let to = [f64::from(p.x), f64::from(p.y), f64::from(p.z)];
                    marks.beam(&l, from, to);
                }
            });
        let (marks, others) = self.marks.split_at_mut(1);
        let marks = &mut marks[0];
        for other in &mut others[..parts - 1] {
            marks.absorb(other, &l);
        }
        let (words, layers) = (l.words, l.layers);
        let (hit_step, miss_step, min, max) = (self.hit_step, self.miss_step, self.min, self.max);
        // The marked columns tile by tile (in slot order: the order their voxels lie in
        // memory); each tile is updated alone, so the tiles run in parallel, and each
        // column alone, so any order gives the same.
        marks.touched.sort_unstable();
        // Each marked tile with its voxels, masks and column maxima (disjoint chunks).
        let mut per_tile = self
            .tiles
            .iter_mut()
            .zip(marks.miss.chunks_mut(TILE_COLUMNS * words))
            .zip(marks.hit.chunks_mut(TILE_COLUMNS * words))
            .zip(self.top.chunks_mut(TILE_COLUMNS));
        let mut next = 0;
        let mut jobs = Vec::new();
        for slots in marks
            .touched
            .chunk_by(|a, b| *a as usize / TILE_COLUMNS == *b as usize / TILE_COLUMNS)
        {
            let t = slots[0] as usize / TILE_COLUMNS;
            let Some((((tile, miss), hit), top)) = per_tile.nth(t - next) else {
                break;
            };
            next = t + 1;
            jobs.push((t, slots, tile, miss, hit, top));
        }
        jobs.into_par_iter()
            .for_each(|(t, slots, tile, miss, hit, top)| {
                let tile = tile.get_or_insert_with(|| Tile::unobserved(layers));
                for &slot in slots {
                    let c = slot as usize - t * TILE_COLUMNS;
                    let (at, base) = (c * words, c * layers);
                    for k in 0..words {
                        let (hits, misses) = (hit[at + k], miss[at + k] & !hit[at + k]);
                        for (mut bits, step) in [(hits, hit_step), (misses, miss_step)] {
                            while bits != 0 {
                                let layer = k * WORD + bits.trailing_zeros() as usize;
                                bits &= bits - 1;
                                let l = &mut tile.log_odds[base + layer];
                                let prior = if l.is_nan() { 0.0 } else { *l };
                                *l = (prior + step).clamp(min, max);
                            }
                        }
                        hit[at + k] = 0;
                        miss[at + k] = 0;
                    }
                    top[c] = tile.log_odds[base..base + layers]
                        .iter()
                        .copied()
                        .filter(|l| !l.is_nan())
                        .reduce(f32::max)
                        .unwrap_or(f32::NAN);
                }
            });
        marks.touched.clear();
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
        let g = m.layout.geometry;
        let res = g.resolution;
        let grid = |p: [f64; 3]| {
            [
                (p[0] - g.origin_x) / res,
                (p[1] - g.origin_y) / res,
                p[2] / res - m.layout.key0 as f64,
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
        let size = [g.width as f64, g.height as f64, m.layout.layers as f64];
        let Some((t0, t1)) = clip(a, d, size) else {
            return keys;
        };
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
            (step[i], t_max[i], t_delta[i]) = axis(d[i], cur[i], a[i]);
        }
        let offset = [0, 0, m.layout.key0];
        for _ in 0..=(g.width + g.height + m.layout.layers) {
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
        let l = m.layout;
        let marks = &mut m.marks[0];
        marks.beam(&l, from, to);
        let res = l.geometry.resolution;
        let end = [
            ((to[0] - l.geometry.origin_x) / res).floor() as i64,
            ((to[1] - l.geometry.origin_y) / res).floor() as i64,
            (to[2] / res).floor() as i64,
        ];
        // Each marked column is listed once (the list is the scan's work).
        let listed: BTreeSet<u32> = marks.touched.iter().copied().collect();
        assert_eq!(listed.len(), marks.touched.len(), "a column listed twice");
        let mut out = BTreeSet::new();
        for &slot in &marks.touched.clone() {
            let slot = slot as usize;
            let (ix, iy) = l.column_of_slot(slot);
            let (miss, _) = marks.column(&l, slot);
            for layer in 0..l.layers {
                if miss[layer / WORD] >> (layer % WORD) & 1 == 1 {
                    let key = [ix as i64, iy as i64, layer as i64 + l.key0];
                    if key != end {
                        out.insert(key);
                    }
                }
            }
        }
        marks.miss.fill(0);
        marks.hit.fill(0);
        marks.touched.clear();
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
            4 * 18 + 4 + 16 * MAX_PARTS
        );
        // 0.02 m: 92 layers in two mask words.
        assert_eq!(
            OctoMapGrid::bytes_per_column(0.02, &Band::default()),
            4 * 92 + 4 + 32 * MAX_PARTS
        );
    }

    /// A column is listed once per scan however its marks came: a hit of one beam, then
    /// a miss of another in the same layer (its miss and hit words equal).
    #[test]
    fn a_column_marked_by_two_beams_is_listed_once() {
        let mut m = grid();
        let l = m.layout;
        let marks = &mut m.marks[0];
        // Ends in column (5, 2), layer 0 ([0.5, 1.0) m); then passes it in layer 0 only.
        marks.beam(&l, [0.25, 1.25, 1.9], [2.75, 1.25, 0.75]);
        marks.beam(&l, [0.25, 1.25, 0.75], [5.75, 1.25, 0.75]);
        let slot = l.slot(5, 2);
        let (miss, hit) = marks.column(&l, slot);
        assert_eq!((miss[0], hit[0]), (1, 1));
        let listed: BTreeSet<u32> = marks.touched.iter().copied().collect();
        assert_eq!(listed.len(), marks.touched.len(), "{:?}", marks.touched);
        assert!(listed.contains(&(slot as u32)));
    }

    /// The beams of a scan walked in one part or several (one per worker thread, up to
    /// MAX_PARTS) give the same voxels bit for bit, scan after scan (the second scan finds
    /// the first's masks cleared in every part), at one and at two mask words.
    #[test]
    fn the_voxels_do_not_depend_on_the_parts_the_beams_are_walked_in() {
        use rand::{Rng, SeedableRng};
        for (res, half) in [(0.1, 6.0), (0.02, 2.0)] {
            let g = GridGeometry::centered(0.0, 0.0, 2.0 * half, 1.5 * half, res);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let (x, y) = (half as f32 + 1.0, 0.75 * half as f32 + 1.0);
            let scans: Vec<Vec<Point3<f32>>> = (0..2)
                .map(|_| {
                    (0..2 * MIN_BEAMS_PER_PART * MAX_PARTS)
                        .map(|_| {
                            Point3::new(
                                rng.random_range(-x..x),
                                rng.random_range(-y..y),
                                rng.random_range(-0.3..2.4),
                            )
                        })
                        .collect()
                })
                .collect();
            let origin = Point3::new(0.3, -0.2, 1.9);
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut m = OctoMapGrid::new(g, &Band::default(), &LogOddsParams::default());
                    for pts in &scans {
                        insert(&mut m, pts, origin);
                    }
                    assert_eq!(m.marks.len(), threads.min(MAX_PARTS));
                    // Memory: the allocated voxel tiles, a maximum per column, the masks of
                    // each part.
                    let (slots, l) = (m.tiles.len() * TILE_COLUMNS, m.layout);
                    let voxels = m.tiles.iter().flatten().count() * TILE_COLUMNS * l.layers * 4;
                    let masks = m.marks.len() * slots * l.words * 16;
                    assert_eq!(m.memory_bytes(), voxels + slots * 4 + masks);
                    assert!(m.marks.iter().all(|k| k.touched.is_empty()));
                    let layers = m.layers().1;
                    // The kept column maximum is the voxels' (the projection reads it).
                    for i in 0..g.len() {
                        let max = (0..layers).filter_map(|k| m.voxel(i, k)).reduce(f32::max);
                        assert_eq!(m.column_max(i).map(f32::to_bits), max.map(f32::to_bits));
                    }
                    (0..g.len())
                        .flat_map(|i| (0..layers).map(move |k| (i, k)))
                        .map(|(i, k)| m.voxel(i, k).map(f32::to_bits))
                        .collect::<Vec<_>>()
                })
            };
            let one = run(1);
            assert!(one.iter().filter(|v| v.is_some()).count() > one.len() / 4);
            for threads in [2, 3, MAX_PARTS + 2] {
                assert!(run(threads) == one, "{threads} threads at {res} m");
            }
        }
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
