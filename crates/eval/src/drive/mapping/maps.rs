//! The five maps of a mapping run, fed the same points frame by frame, and their cells as
//! the values the map files and the bag carry.

use dsgrid_fusion::baseline::{LogOddsGrid, OctoMapGrid, ZDiffDetector};
use dsgrid_fusion::ground::{CubicFilter, GroundSeparator};
use dsgrid_fusion::sensor_model::AlphaMdMode;
use dsgrid_fusion::{CellState, GridGeometry, Pipeline, PipelineConfig};

use crate::bridge;
use crate::cost::Meter;
use crate::metrics::ds_states;

use super::setup::*;

/// Every algorithm's map as nav_msgs/OccupancyGrid values (row-major from the origin cell),
/// in [`ALGORITHMS`] order: the DS grids as their map_server export, the Z-difference
/// detector 100 / 0, the log-odds grids their probability in percent (−1 never observed).
pub fn occupancy_values(
    ds: [&dsgrid_fusion::EvidentialGrid; 2],
    zdiff: &[CellState],
    log_odds: &LogOddsGrid,
    octomap: &OctoMapGrid,
) -> [Vec<i8>; ALGORITHM_COUNT] {
    let percent = |state: &dyn Fn(usize) -> CellState, p: &dyn Fn(usize) -> f64| -> Vec<i8> {
        (0..zdiff.len())
            .map(|i| log_odds_value(state(i), p(i)))
            .collect()
    };
    [
        ds[0].to_occupancy_grid(),
        ds[1].to_occupancy_grid(),
        zdiff
            .iter()
            .map(|s| if *s == CellState::Occupied { 100 } else { 0 })
            .collect(),
        percent(&|i| log_odds.state(i), &|i| log_odds.probability(i)),
        percent(&|i| octomap.state(i), &|i| octomap.probability(i)),
    ]
}

/// A log-odds cell as a nav_msgs value: −1 unobserved, else its probability in percent,
/// an occupied cell at least 51 as the DS export has it
/// ([`dsgrid_fusion::map_server::occupancy_value`]; a free cell's p < 1/2 rounds to at
/// most 50).
pub(super) fn log_odds_value(state: CellState, p: f64) -> i8 {
    let v = (100.0 * p).round() as i8;
    match state {
        CellState::Unknown => -1,
        CellState::Occupied => v.max(dsgrid_fusion::map_server::OCCUPIED_MIN),
        CellState::Empty => v,
    }
}

/// The five maps of a run (DS with α_MD mean and per point, Z-difference, log-odds,
/// OctoMap), fed the same scans.
pub(super) struct Maps {
    pub(super) ds_mean: Pipeline,
    pub(super) ds_pp: Pipeline,
    pub(super) log_odds: LogOddsGrid,
    pub(super) octomap: OctoMapGrid,
    pub(super) zdiff: ZDiffDetector,
    pub(super) cubic: CubicFilter,
    pub(super) band: dsgrid_fusion::ground::Band,
    pub(super) g: GridGeometry,
}

impl Maps {
    /// The maps of `config` (its ground separation the cubic filter) on `g`.
    pub(super) fn new(config: &PipelineConfig, g: GridGeometry) -> Maps {
        let mut per_point = *config;
        per_point.sensor_model.alpha_md = AlphaMdMode::PerPoint;
        Maps {
            ds_mean: Pipeline::new(config, g),
            ds_pp: Pipeline::new(&per_point, g),
            log_odds: LogOddsGrid::new(g, config.log_odds),
            octomap: OctoMapGrid::new(g, &config.ground.band, &config.log_odds),
            zdiff: ZDiffDetector {
                params: config.zdiff_detector,
                band: config.ground.band,
            },
            cubic: CubicFilter {
                band: config.ground.band,
            },
            band: config.ground.band,
            g,
        }
    }

    /// Moves every map with the vehicle, onto the same window of the same lattice (the DS
    /// maps by ring-buffer slots, the Bayesian grids by copying their cells along).
    pub(super) fn follow(&mut self, x: f64, y: f64) {
        self.ds_mean.follow(x, y);
        self.ds_pp.follow(x, y);
        self.log_odds.follow(x, y);
        self.octomap.follow(x, y);
        self.g = *self.ds_mean.grid().geometry();
        debug_assert_eq!(self.g, *self.log_odds.geometry());
        debug_assert_eq!(self.g, *self.octomap.geometry());
    }

    /// One frame's scans into every map (and the ablation's); the five maps' cell states
    /// after it, in [`ALGORITHMS`] order. The OctoMap baseline's updates are metered apart
    /// as the task [`OCTOMAP_STAGE`] (what the baseline costs the run).
    pub(super) fn add_frame(
        &mut self,
        clouds: &[bridge::WorldScan],
        ablation: Option<&mut crate::drive::ablation::Ablation>,
        meter: &Meter,
    ) -> [Vec<CellState>; ALGORITHM_COUNT] {
        let (g, band) = (self.g, self.band);
        // Every map takes the frame's scans in order; the maps are independent of each
        // other and run in parallel (each one's updates in the order they had alone).
        let labels: Vec<Vec<dsgrid_fusion::ground::Label>> = clouds
            .iter()
            .map(|(points, _)| {
                let mut labels = Vec::new();
                self.cubic.separate(points, &mut labels);
                labels
            })
            .collect();
        let scans: Vec<dsgrid_fusion::sensor_model::ScanInput<'_>> = clouds
            .iter()
            .zip(&labels)
            .map(
                |((points, origin), labels)| dsgrid_fusion::sensor_model::ScanInput {
                    points,
                    labels,
                    origins: origin,
                    ground_z: band.ground_z,
                },
            )
            .collect();
        let ds = |p: &mut Pipeline| {
            for (points, origin) in clouds {
                p.add_scan(points, origin);
            }
            p.end_cycle();
        };
        let (ds_mean, ds_pp) = (&mut self.ds_mean, &mut self.ds_pp);
        let (log_odds, octomap) = (&mut self.log_odds, &mut self.octomap);
        rayon::join(
            || rayon::join(|| ds(ds_mean), || ds(ds_pp)),
            || {
                rayon::join(
                    || {
                        meter.task(OCTOMAP_STAGE, || {
                            for scan in &scans {
                                octomap.update(scan);
                            }
                        })
                    },
                    || {
                        for scan in &scans {
                            log_odds.update(scan);
                        }
                        log_odds.end_cycle();
                        if let Some(a) = ablation {
                            for scan in &scans {
                                a.add_scan(scan.points, scan.origins, scan.labels, band.ground_z);
                            }
                            a.end_cycle();
                        }
                    },
                )
            },
        );
        let refs: Vec<&[nalgebra::Point3<f32>]> = clouds.iter().map(|c| c.0.as_slice()).collect();
        let mut zd = vec![CellState::Empty; g.len()];
        for i in self.zdiff.detect(&refs, &g) {
            zd[i as usize] = CellState::Occupied;
        }
        use rayon::prelude::*;
        let (log_odds, octomap) = (&self.log_odds, &self.octomap);
        let ((lo, om), (ds_mean, ds_pp)) = rayon::join(
            || {
                rayon::join(
                    || {
                        (0..g.len())
                            .into_par_iter()
                            .map(|i| log_odds.state(i))
                            .collect()
                    },
                    || {
                        (0..g.len())
                            .into_par_iter()
                            .map(|i| octomap.state(i))
                            .collect()
                    },
                )
            },
            || {
                rayon::join(
                    || ds_states(self.ds_mean.grid()),
                    || ds_states(self.ds_pp.grid()),
                )
            },
        );
        [ds_mean, ds_pp, zd, lo, om]
    }

    /// The five maps as nav_msgs values (Z-difference from its `states`).
    pub(super) fn values(
        &self,
        states: &[Vec<CellState>; ALGORITHM_COUNT],
    ) -> [Vec<i8>; ALGORITHM_COUNT] {
        occupancy_values(
            [self.ds_mean.grid(), self.ds_pp.grid()],
            &states[2],
            &self.log_odds,
            &self.octomap,
        )
    }
}
