//! Metrics: 3 × 3 confusion counts of cell states against a truth, and what follows from
//! them (METHOD.md §5, thesis Fig. 4.3).

use dsgrid_fusion::evidential::EvidentialGrid;
use dsgrid_fusion::map_server::state_of_value;
use dsgrid_fusion::CellState;
use rayon::prelude::*;

/// Index of a state in confusion tables: OCC 0, EMP 1, UNK 2.
pub fn state_index(s: CellState) -> usize {
    match s {
        CellState::Occupied => 0,
        CellState::Empty => 1,
        CellState::Unknown => 2,
    }
}

/// Short names of the states in table order.
pub const STATE_NAMES: [&str; 3] = ["occ", "emp", "unk"];

/// Confusion counts: `counts[truth][algorithm]` in cells.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Confusion {
    /// Cells per (truth state, algorithm state), indices by [`state_index`].
    pub counts: [[u64; 3]; 3],
}

impl Confusion {
    /// The counts of `truth` against the state `algorithm(i)` of each cell `i`, computed as
    /// they are counted (no raster of the algorithm's states is made).
    pub fn of_states(
        truth: &[CellState],
        algorithm: impl Fn(usize) -> CellState + Sync,
    ) -> Confusion {
        truth
            .par_chunks(1 << 16)
            .enumerate()
            .map(|(k, t)| {
                let mut c = Confusion::default();
                for (i, t) in (k << 16..).zip(t) {
                    c.counts[state_index(*t)][state_index(algorithm(i))] += 1;
                }
                c
            })
            .reduce(Confusion::default, |mut x, y| {
                for i in 0..3 {
                    for j in 0..3 {
                        x.counts[i][j] += y.counts[i][j];
                    }
                }
                x
            })
    }

    /// Counts `algorithm` against `truth` (same length, same geometry).
    pub fn of(truth: &[CellState], algorithm: &[CellState]) -> Confusion {
        assert_eq!(
            truth.len(),
            algorithm.len(),
            "truth and algorithm rasters differ in size"
        );
        Confusion::of_states(truth, |i| algorithm[i])
    }

    /// Cells with truth `t` read as `a`.
    pub fn get(&self, t: CellState, a: CellState) -> u64 {
        self.counts[state_index(t)][state_index(a)]
    }

    /// Precision of OCC: truly occupied among the cells read OCC (NaN-free: 0 when none).
    pub fn occ_precision(&self) -> f64 {
        let read = (0..3).map(|t| self.counts[t][0]).sum::<u64>();
        ratio(self.counts[0][0], read)
    }

    /// Recall of OCC: cells read OCC among the truly occupied ones (0 when none).
    pub fn occ_recall(&self) -> f64 {
        ratio(self.counts[0][0], self.counts[0].iter().sum())
    }

    /// Area the algorithm reads as EMP, m².
    pub fn known_free_m2(&self, cell_area: f64) -> f64 {
        (0..3).map(|t| self.counts[t][1]).sum::<u64>() as f64 * cell_area
    }

    /// Truly occupied area read as EMP — the dangerous error — m².
    pub fn occupied_read_as_empty_m2(&self, cell_area: f64) -> f64 {
        self.counts[0][1] as f64 * cell_area
    }

    /// Total cells counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().flatten().sum()
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

/// States of every cell of an evidential grid (the export pass).
pub fn ds_states(grid: &EvidentialGrid) -> Vec<CellState> {
    grid.to_occupancy_grid()
        .into_iter()
        .map(state_of_value)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use CellState::*;

    #[test]
    fn hand_made_grids() {
        let truth = [
            Occupied, Occupied, Occupied, Empty, Empty, Empty, Unknown, Empty,
        ];
        let algo = [
            Occupied, Empty, Unknown, Occupied, Empty, Empty, Empty, Unknown,
        ];
        let c = Confusion::of(&truth, &algo);
        assert_eq!(c.counts, [[1, 1, 1], [1, 2, 1], [0, 1, 0]]);
        assert_eq!(c.total(), 8);
        assert!((c.occ_precision() - 0.5).abs() < 1e-12);
        assert!((c.occ_recall() - 1.0 / 3.0).abs() < 1e-12);
        assert!((c.known_free_m2(0.01) - 0.04).abs() < 1e-12);
        assert!((c.occupied_read_as_empty_m2(0.01) - 0.01).abs() < 1e-12);
        assert_eq!(Confusion::of(&[], &[]).occ_precision(), 0.0);
    }
}
