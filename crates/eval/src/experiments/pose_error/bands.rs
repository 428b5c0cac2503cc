//! The range bands pose_error scores, what is measured per band and model, and
//! `seeds.csv`, what each seed of the claim measured per band.

use crate::output::{f, OutDir};
use crate::EvalError;

/// Range bands scored, metres from the vehicle: [10, 20), …, [50, 60].
pub const BANDS: [(f64, f64); 5] = [
    (10.0, 20.0),
    (20.0, 30.0),
    (30.0, 40.0),
    (40.0, 50.0),
    (50.0, 60.0),
];

/// The two pipelines, in table order.
pub const MODELS: [&str; 2] = ["plain", "fault_tolerant"];

/// Per band and model, what was measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BandScore {
    /// Cells of the band that the noise-free, exact-pose fusion sees OCC.
    pub truth_occ: u64,
    /// Mean over frames of truly occupied cells read as OCC.
    pub occ_occ: f64,
    /// Mean over frames of truly empty cells read as OCC.
    pub false_occ: f64,
}

impl BandScore {
    /// OCC/OCC as a share of the truly occupied cells.
    pub fn recall(&self) -> f64 {
        self.occ_occ / self.truth_occ.max(1) as f64
    }
}

/// Per model (plain, fault-tolerant) and band what was measured.
pub type Scores = [[BandScore; BANDS.len()]; 2];

/// `seeds.csv`: per seed and band the share found by each model and the gain.
pub(super) fn write_seeds(out: &OutDir, first: u64, per_seed: &[Scores]) -> Result<(), EvalError> {
    let rows: Vec<Vec<String>> = per_seed
        .iter()
        .enumerate()
        .flat_map(|(k, s)| {
            (0..BANDS.len()).map(move |b| {
                vec![
                    (first.wrapping_add(k as u64)).to_string(),
                    f(BANDS[b].0, 0),
                    f(BANDS[b].1, 0),
                    f(s[0][b].recall(), 4),
                    f(s[1][b].recall(), 4),
                    f(s[1][b].recall() - s[0][b].recall(), 4),
                    f(s[1][b].false_occ - s[0][b].false_occ, 2),
                ]
            })
        })
        .collect();
    out.csv(
        "seeds.csv",
        &[
            "seed",
            "band_from_m",
            "band_to_m",
            "plain_occ_recall",
            "fault_tolerant_occ_recall",
            "recall_gain",
            "false_obstacle_cells_added",
        ],
        &rows,
    )
}
