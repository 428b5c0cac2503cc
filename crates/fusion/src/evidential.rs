//! The evidential grid: one Dempster–Shafer mass per cell, fused frame by frame.
//!
//! **Storage that scales.** Cells live in square tiles of [`TILE`] × [`TILE`] cells, allocated
//! the first time a measurement touches them; inside a tile, m(O), m(F) and the decay stamp
//! are separate arrays (struct of arrays, 12 bytes per cell). A 1 km × 200 m map at 0.1 m
//! (20 M cells) costs memory only where the sensors have looked.
//!
//! **Lazy decay** (METHOD.md §3.4). Decay multiplies m(O) and m(F) by β once per cycle, so β can
//! be applied when a cell is next read or fused: each cell stores the number of decays that
//! had happened when it was written, and a read applies β^(decays now − decays then). The
//! cyclic decay step is then O(1) instead of a pass over the whole map — the thesis's main
//! bottleneck. [`EvidentialGrid::decay_dense`] is the per-cycle pass it replaces, kept as the
//! reference the tests and benchmarks compare against.
//!
//! **A grid that follows the vehicle.** [`EvidentialGrid::follow`] moves the grid by whole
//! cells over a lattice fixed in the world ([`crate::window`]), axis-aligned. Tiles are
//! tiles of that lattice, stored in a ring of tile slots one tile larger than the grid on
//! each axis, so the tiles a grid overlaps always have slots of their own; a shift moves no
//! cell. The cells that leave are cleared and a tile left without written cells is freed,
//! so every written cell lies inside the grid, the cells that enter are unknown, and a
//! drive of any length holds at most the ring's tiles — memory stays flat. Cell indices are
//! always the grid's as it is now (row-major from its lower-left cell).

use std::path::Path;

use rayon::prelude::*;

use crate::cell_mass::CellMass;
use crate::error::FusionError;
use crate::grid::GridGeometry;
use crate::mass::{CellState, Mass};
use crate::window::Window;

/// Edge length of a storage tile in cells.
pub const TILE: usize = 64;
const TILE_CELLS: usize = TILE * TILE;
/// Stamp of a cell that was never written.
const NEVER: u32 = u32::MAX;
/// β^n is tabulated up to this n.
const POW_TABLE: usize = 4096;

/// Statistics of one fusion call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FuseStats {
    /// Cells fused.
    pub cells: usize,
    /// Cells whose combination was in total conflict (the measurement replaced the prior).
    pub total_conflicts: usize,
    /// Sum of the conflict K over the fused cells.
    pub conflict_sum: f64,
}

struct Tile {
    occupied: Vec<f32>,
    free: Vec<f32>,
    stamp: Vec<u32>,
    written: u32,
}

impl Tile {
    fn new() -> Box<Tile> {
        Box::new(Tile {
            occupied: vec![0.0; TILE_CELLS],
            free: vec![0.0; TILE_CELLS],
            stamp: vec![NEVER; TILE_CELLS],
            written: 0,
        })
    }
}

/// Where a grid's tiles are stored: lattice tiles in a ring of `tw × th` tile slots.
#[derive(Debug, Clone, Copy)]
struct Ring {
    /// The grid's first lattice cell's place inside its tile (column, row).
    sub: (usize, usize),
    /// The ring slot (column, row) of the grid's first tile.
    off: (usize, usize),
    tw: usize,
    th: usize,
}

impl Ring {
    /// The ring of `tw × th` slots for `window` where it is now.
    fn of(window: &Window, tw: usize, th: usize) -> Ring {
        let (fx, fy) = window.first_cell();
        let t = TILE as i64;
        Ring {
            sub: (fx.rem_euclid(t) as usize, fy.rem_euclid(t) as usize),
            off: (
                fx.div_euclid(t).rem_euclid(tw as i64) as usize,
                fy.div_euclid(t).rem_euclid(th as i64) as usize,
            ),
            tw,
            th,
        }
    }

    /// The slot of the grid's tile (`rx`, `ry`), counted from its first tile (each less
    /// than the ring's size).
    #[inline]
    fn slot(&self, rx: usize, ry: usize) -> usize {
        let (tx, ty) = (rx + self.off.0, ry + self.off.1);
        let tx = if tx >= self.tw { tx - self.tw } else { tx };
        let ty = if ty >= self.th { ty - self.th } else { ty };
        ty * self.tw + tx
    }

    /// The tile slot and the cell inside the tile of the grid's cell (`ix`, `iy`).
    #[inline]
    fn locate(&self, ix: usize, iy: usize) -> (usize, usize) {
        let (lx, ly) = (ix + self.sub.0, iy + self.sub.1);
        (
            self.slot(lx / TILE, ly / TILE),
            (ly % TILE) * TILE + lx % TILE,
        )
    }
}

/// A Dempster–Shafer occupancy grid with tiled storage and lazy decay.
pub struct EvidentialGrid {
    geometry: GridGeometry,
    window: Window,
    ring: Ring,
    beta: f64,
    tiles: Vec<Option<Box<Tile>>>,
    decays: u32,
    pow: Vec<f64>,
}

impl EvidentialGrid {
    /// An empty (all unknown) grid with decay factor `beta` (thesis: 0.98).
    pub fn new(geometry: GridGeometry, beta: f64) -> EvidentialGrid {
        // One tile more than the grid needs: a grid at any offset on the lattice overlaps
        // at most ⌈W / TILE⌉ + 1 tiles per axis.
        let tw = geometry.width.div_ceil(TILE) + 1;
        let th = geometry.height.div_ceil(TILE) + 1;
        let window = Window::new(geometry);
        let pow = (0..POW_TABLE).map(|n| beta.powi(n as i32)).collect();
        EvidentialGrid {
            geometry,
            window,
            ring: Ring::of(&window, tw, th),
            beta,
            tiles: (0..tw * th).map(|_| None).collect(),
            decays: 0,
            pow,
        }
    }

    /// Moves the grid with the vehicle (module documentation): centres it on the lattice
    /// point nearest to (`x`, `y`), world metres, by whole cells. The cells that leave are
    /// cleared (and tiles left empty freed); those that enter are unknown. Indices after it
    /// refer to the moved grid.
    pub fn follow(&mut self, x: f64, y: f64) {
        let before = self.ring;
        let entered = self.window.center_on(x, y);
        if entered.shift == (0, 0) {
            return;
        }
        let (w, h) = (self.geometry.width, self.geometry.height);
        // The cells that left, in the grid as it was: the trailing columns and rows.
        let leaving = |s: i64, n: usize| -> std::ops::Range<usize> {
            let k = s.unsigned_abs().min(n as u64) as usize;
            if s > 0 {
                0..k
            } else {
                n - k..n
            }
        };
        let (cols, rows) = (leaving(entered.shift.0, w), leaving(entered.shift.1, h));
        for iy in 0..h {
            let xs = if rows.contains(&iy) {
                0..w
            } else {
                cols.clone()
            };
            for ix in xs {
                let (t, c) = before.locate(ix, iy);
                if let Some(tile) = self.tiles[t].as_mut() {
                    if tile.stamp[c] != NEVER {
                        tile.stamp[c] = NEVER;
                        tile.occupied[c] = 0.0;
                        tile.free[c] = 0.0;
                        tile.written -= 1;
                    }
                }
            }
        }
        for t in &mut self.tiles {
            if t.as_ref().is_some_and(|tile| tile.written == 0) {
                *t = None;
            }
        }
        self.geometry = self.window.geometry();
        self.ring = Ring::of(&self.window, before.tw, before.th);
    }

    /// The grid's place on the world lattice.
    pub fn window(&self) -> &Window {
        &self.window
    }

    /// The grid geometry.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Decay factor β.
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// Decay cycles applied so far.
    pub fn cycles(&self) -> u32 {
        self.decays
    }

    #[inline]
    fn locate(&self, index: usize) -> (usize, usize) {
        let (ix, iy) = (index % self.geometry.width, index / self.geometry.width);
        self.ring.locate(ix, iy)
    }

    #[inline]
    fn factor(&self, stamp: u32) -> f64 {
        decay_factor(&self.pow, self.beta, self.decays, stamp)
    }

    #[inline]
    fn read(&self, tile: &Tile, cell: usize) -> Mass {
        let stamp = tile.stamp[cell];
        if stamp == NEVER {
            return Mass::VACUOUS;
        }
        Mass::new(f64::from(tile.occupied[cell]), f64::from(tile.free[cell]))
            .scaled(self.factor(stamp))
    }

    /// The current (decayed) mass of the cell with row-major `index`.
    pub fn mass_at(&self, index: usize) -> Mass {
        let (t, c) = self.locate(index);
        self.tiles[t]
            .as_ref()
            .map_or(Mass::VACUOUS, |tile| self.read(tile, c))
    }

    /// The current mass of cell (ix, iy).
    pub fn mass(&self, ix: usize, iy: usize) -> Mass {
        self.mass_at(iy * self.geometry.width + ix)
    }

    /// The state (OCC/EMP/UNK) of the cell with row-major `index`.
    pub fn state_at(&self, index: usize) -> CellState {
        self.mass_at(index).state()
    }

    /// Fuses one measurement into the grid by Dempster's rule; cells outside the grid are
    /// ignored. Measurements of several sensors in one cycle are fused one after the other.
    pub fn fuse(&mut self, measurement: &[CellMass]) -> FuseStats {
        let mut stats = FuseStats::default();
        let n = self.geometry.len();
        let w = self.geometry.width;
        // Measurements come in cell order: the row of the previous cell saves the division
        // (any order stays correct; 11 % of a cubic frame's time, measured).
        let (mut row_start, mut iy) = (0usize, 0usize);
        for z in measurement {
            let index = z.index as usize;
            if index >= n {
                continue;
            }
            if index < row_start || index - row_start >= w {
                iy = index / w;
                row_start = iy * w;
            }
            let ix = index - row_start;
            let (t, c) = self.ring.locate(ix, iy);
            let tile = self.tiles[t].get_or_insert_with(Tile::new);
            let stamp = tile.stamp[c];
            let prior = if stamp == NEVER {
                tile.written += 1;
                Mass::VACUOUS
            } else {
                let k = decay_factor(&self.pow, self.beta, self.decays, stamp);
                Mass::new(f64::from(tile.occupied[c]), f64::from(tile.free[c])).scaled(k)
            };
            let combined = prior.dempster(&z.mass);
            tile.occupied[c] = combined.mass.occupied as f32;
            tile.free[c] = combined.mass.free as f32;
            tile.stamp[c] = self.decays;
            stats.cells += 1;
            stats.total_conflicts += usize::from(combined.total_conflict);
            stats.conflict_sum += combined.conflict;
        }
        stats
    }

    /// The cyclic decay step, lazily: O(1), applied to each cell when it is next read.
    pub fn decay(&mut self) {
        self.decays = self.decays.wrapping_add(1);
        if self.decays == NEVER {
            // After 4·10⁹ cycles: fold the decay into the stored masses and restart.
            self.decays = 0;
            self.decay_dense();
        }
    }

    /// The per-cycle dense decay pass over every stored cell (the thesis's method): same
    /// result as [`EvidentialGrid::decay`], at a cost proportional to the allocated map.
    pub fn decay_dense(&mut self) {
        let beta = self.beta;
        let decays = self.decays;
        let pow = &self.pow;
        let factor = |stamp: u32| decay_factor(pow, beta, decays, stamp);
        self.tiles.par_iter_mut().flatten().for_each(|tile| {
            for c in 0..TILE_CELLS {
                if tile.stamp[c] == NEVER {
                    continue;
                }
                let k = factor(tile.stamp[c]) * beta;
                let m = Mass::new(f64::from(tile.occupied[c]), f64::from(tile.free[c])).scaled(k);
                tile.occupied[c] = m.occupied as f32;
                tile.free[c] = m.free as f32;
                tile.stamp[c] = decays;
            }
        });
    }

    /// Cells that have received at least one measurement.
    pub fn observed_cells(&self) -> usize {
        self.tiles
            .iter()
            .flatten()
            .map(|t| t.written as usize)
            .sum()
    }

    /// Allocated tiles.
    pub fn allocated_tiles(&self) -> usize {
        self.tiles.iter().flatten().count()
    }

    /// Heap bytes held by the grid (tiles, tile table and the decay table).
    pub fn memory_bytes(&self) -> usize {
        let tile_bytes = TILE_CELLS * (4 + 4 + 4) + std::mem::size_of::<Tile>();
        self.allocated_tiles() * tile_bytes
            + self.tiles.len() * std::mem::size_of::<Option<Box<Tile>>>()
            + self.pow.len() * 8
    }

    /// Row-major indices of all cells in allocated tiles with the current mass of each,
    /// skipping cells never written. For metrics and renderings.
    pub fn for_each_observed(&self, f: impl FnMut(usize, Mass)) {
        let (w, h) = (self.geometry.width, self.geometry.height);
        if w > 0 && h > 0 {
            self.for_each_observed_in(0..=w - 1, 0..=h - 1, f);
        }
    }

    /// [`EvidentialGrid::for_each_observed`] within the columns `cols` and rows `rows`:
    /// only the allocated tiles the span overlaps are visited, so a window of a large map
    /// costs its written cells, not its area (every other cell is unknown, never written).
    pub fn for_each_observed_in(
        &self,
        cols: std::ops::RangeInclusive<usize>,
        rows: std::ops::RangeInclusive<usize>,
        mut f: impl FnMut(usize, Mass),
    ) {
        let w = self.geometry.width;
        let r = self.ring;
        let (rx0, rx1) = (
            (*cols.start() + r.sub.0) / TILE,
            ((*cols.end() + r.sub.0) / TILE).min(r.tw - 1),
        );
        let (ry0, ry1) = (
            (*rows.start() + r.sub.1) / TILE,
            ((*rows.end() + r.sub.1) / TILE).min(r.th - 1),
        );
        for ry in ry0..=ry1 {
            for rx in rx0..=rx1 {
                let Some(tile) = &self.tiles[r.slot(rx, ry)] else {
                    continue;
                };
                for c in 0..TILE_CELLS {
                    // A written cell lies inside the grid (`fuse` writes only those, and
                    // `follow` clears those that leave), so the cells outside it are
                    // never visited.
                    if tile.stamp[c] == NEVER {
                        continue;
                    }
                    let (ix, iy) = (
                        (rx * TILE + c % TILE).wrapping_sub(r.sub.0),
                        (ry * TILE + c / TILE).wrapping_sub(r.sub.1),
                    );
                    if !cols.contains(&ix) || !rows.contains(&iy) {
                        continue;
                    }
                    f(iy * w + ix, self.read(tile, c));
                }
            }
        }
    }

    /// The "get grid" export pass: every cell's state and value in the nav_msgs/OccupancyGrid
    /// convention, row-major from the origin cell. UNK cells are −1; OCC and EMP cells carry
    /// 100 · m(O) / (m(O) + m(F)), the occupancy of the committed mass, so OCC ⇔ > 50.
    pub fn to_occupancy_grid(&self) -> Vec<i8> {
        let w = self.geometry.width;
        let r = self.ring;
        let mut out = vec![-1i8; self.geometry.len()];
        out.par_chunks_mut(w).enumerate().for_each(|(iy, row)| {
            let ly = iy + r.sub.1;
            let (ry, cy) = (ly / TILE, ly % TILE);
            for rx in 0..r.tw {
                let Some(tile) = &self.tiles[r.slot(rx, ry)] else {
                    continue;
                };
                // The tile's columns in the grid: lattice columns rx·TILE .. +TILE from the
                // grid's first tile, less the first cell's place in it.
                let x0 = (rx * TILE).saturating_sub(r.sub.0).min(w);
                let x1 = ((rx + 1) * TILE).saturating_sub(r.sub.0).min(w);
                for (ix, v) in (x0..x1).zip(row[x0..x1].iter_mut()) {
                    let m = self.read(tile, cy * TILE + ix + r.sub.0 - rx * TILE);
                    *v = crate::map_server::occupancy_value(&m);
                }
            }
        });
        out
    }

    /// The binary obstacle map for a path planner: `true` where the cell state is OCC.
    pub fn obstacle_map(&self) -> Vec<bool> {
        self.to_occupancy_grid()
            .into_iter()
            .map(|v| crate::map_server::state_of_value(v) == CellState::Occupied)
            .collect()
    }

    /// Writes a map_server map: `<stem>.pgm` (P5, trinary: 0 occupied, 254 free, 205
    /// unknown; first row is the top, i.e. the largest y) and `<stem>.yaml`.
    pub fn write_map_server(&self, stem: &Path) -> Result<(), FusionError> {
        let grid = self.to_occupancy_grid();
        crate::map_server::write_map_server(stem, &self.geometry, &grid)
    }
}

/// β^(decays − stamp), from the table when short.
#[inline]
fn decay_factor(pow: &[f64], beta: f64, decays: u32, stamp: u32) -> f64 {
    let n = decays.wrapping_sub(stamp) as usize;
    if n < pow.len() {
        pow[n]
    } else {
        beta.powf(n as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A span's observed cells are the whole grid's that lie in it, with their masses.
    #[test]
    fn observed_cells_of_a_span_are_the_grids_in_it() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.1,
            width: 150,
            height: 130,
        };
        let mut grid = EvidentialGrid::new(g, 0.9);
        let cells: Vec<CellMass> = (0..g.len() as u32)
            .step_by(7)
            .map(|index| CellMass {
                index,
                mass: Mass::occupied(0.6),
            })
            .collect();
        grid.fuse(&cells);
        grid.decay();
        let mut all = Vec::new();
        grid.for_each_observed(|i, m| all.push((i, m)));
        assert_eq!(all.len(), cells.len());
        for (cols, rows) in [(0..=149, 0..=129), (60..=130, 5..=70), (63..=64, 127..=129)] {
            let mut got = Vec::new();
            grid.for_each_observed_in(cols.clone(), rows.clone(), |i, m| got.push((i, m)));
            got.sort_by_key(|p| p.0);
            let mut want: Vec<(usize, Mass)> = all
                .iter()
                .copied()
                .filter(|(i, _)| cols.contains(&(i % 150)) && rows.contains(&(i / 150)))
                .collect();
            want.sort_by_key(|p| p.0);
            assert!(!want.is_empty());
            assert_eq!(got, want, "{cols:?} × {rows:?}");
            assert!(got.iter().all(|(i, m)| *m == grid.mass_at(*i)));
        }
    }

    /// The memory figure is the tiles' arrays and headers, the tile table and the power
    /// table, exactly.
    #[test]
    fn memory_bytes_counts_tiles_table_and_powers() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.1,
            width: 200,
            height: 100,
        };
        let mut grid = EvidentialGrid::new(g, 0.98);
        // A 4 × 2-tile grid: a ring of 5 × 3 tile slots.
        let table = 5 * 3 * std::mem::size_of::<Option<Box<Tile>>>();
        assert_eq!(grid.memory_bytes(), table + POW_TABLE * 8);
        grid.fuse(&[
            CellMass {
                index: 5,
                mass: Mass::occupied(0.5),
            },
            CellMass {
                index: 150,
                mass: Mass::free(0.5),
            },
        ]);
        let tile = TILE_CELLS * 12 + std::mem::size_of::<Tile>();
        assert_eq!(grid.allocated_tiles(), 2);
        assert_eq!(grid.memory_bytes(), 2 * tile + table + POW_TABLE * 8);
    }
}
