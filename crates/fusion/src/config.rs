//! The pipeline configuration: one documented parameter struct per component, thesis values
//! as defaults, read from RON (`configs/thesis.ron`). Unknown fields and out-of-range values
//! are errors that name the field.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::baseline::{LogOddsParams, ZDiffDetectorParams};
use crate::error::FusionError;
use crate::ground::{Band, GroundMethod, RansacParams, ZDiffParams};
use crate::rules::{Rules, Validate};
#[cfg(test)]
use crate::sensor_model::AlphaMdMode;
use crate::sensor_model::{FaultTolerantParams, FreeSpaceParams, Vlp16Params};

use crate::rules::{
    parse_ron, MAX_COORDINATE_M, MAX_RANSAC_ITERATIONS, MAX_STEP_M, MIN_RESOLUTION_M,
};

/// Size and resolution of the evaluation grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridParams {
    /// Cell edge in metres (default 0.1, thesis).
    pub resolution: f64,
    /// Extent along x in metres (default 60).
    pub size_x: f64,
    /// Extent along y in metres (default 60).
    pub size_y: f64,
    /// World x of the grid centre in metres (default 0).
    pub center_x: f64,
    /// World y of the grid centre in metres (default 0).
    pub center_y: f64,
    /// Whether the grid moves with the vehicle (default false: fixed in the world). When it
    /// does, it stays axis-aligned and moves by whole cells of a lattice fixed in the world:
    /// before each frame it is centred on the point (`center_x`, `center_y`) of the
    /// vehicle's frame (x forward, y left) at its pose, so the centre is read relative to
    /// the vehicle and `size_x` × `size_y` is the window's size; the cells that enter are
    /// unknown and what leaves is forgotten ([`crate::window`]).
    pub follow_vehicle: bool,
}

impl Default for GridParams {
    fn default() -> Self {
        GridParams {
            resolution: 0.1,
            size_x: 60.0,
            size_y: 60.0,
            center_x: 0.0,
            center_y: 0.0,
            follow_vehicle: false,
        }
    }
}

impl GridParams {
    /// The grid geometry (where it starts, when it follows the vehicle).
    pub fn geometry(&self) -> crate::grid::GridGeometry {
        crate::grid::GridGeometry::centered(
            self.center_x,
            self.center_y,
            self.size_x,
            self.size_y,
            self.resolution,
        )
    }

    /// When the grid follows the vehicle: its centre in the vehicle's frame (x forward, y
    /// left), metres; None when it stays fixed in the world.
    pub fn follow(&self) -> Option<[f64; 2]> {
        self.follow_vehicle
            .then_some([self.center_x, self.center_y])
    }
}

/// Ground separation settings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundParams {
    /// The method the DS pipeline uses (default `Cubic`).
    pub method: GroundMethod,
    /// The obstacle band every separator, the Z-difference detector and the ground truth
    /// use: ground level (the one home of the ground height), the largest ground height and
    /// the largest obstacle height above it (defaults 0, 0.15 m, 2.0 m).
    pub band: Band,
    /// Z-difference separation parameters.
    pub zdiff: ZDiffParams,
    /// RANSAC plane parameters.
    pub ransac: RansacParams,
}

/// Decay of the evidential grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DecayParams {
    /// Factor β in (0, 1] applied to m(O) and m(F) once per cycle (default 0.98 [2.3]).
    pub beta: f64,
}

impl Default for DecayParams {
    fn default() -> Self {
        DecayParams { beta: 0.98 }
    }
}

/// Everything the fusion pipeline and its baselines need.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Evaluation grid.
    pub grid: GridParams,
    /// Ground separation.
    pub ground: GroundParams,
    /// VLP-16 sensor model.
    pub sensor_model: Vlp16Params,
    /// Fault-tolerant kernel settings (used when `use_fault_tolerant`; the model's α_FA,
    /// α_MD and free space are `sensor_model`'s).
    pub fault_tolerant: FaultTolerantParams,
    /// Whether the DS pipeline spreads points with the fault-tolerant kernel (default false).
    pub use_fault_tolerant: bool,
    /// Decay.
    pub decay: DecayParams,
    /// Bayesian log-odds baseline.
    pub log_odds: LogOddsParams,
    /// Z-difference detector baseline.
    pub zdiff_detector: ZDiffDetectorParams,
    /// The vehicle's own returns dropped before separation (default off).
    pub self_filter: crate::self_filter::SelfFilter,
}

impl PipelineConfig {
    /// The defaults of a recording's map (`configs/recording.ron`): the thesis values with
    /// the swept free space ([`FreeSpaceParams`]) on, so that a real capture's floor is
    /// seen free where its beams crossed it, not only where ground returns land.
    pub fn recording() -> PipelineConfig {
        let mut c = PipelineConfig::default();
        c.sensor_model.free_space = Some(FreeSpaceParams::default());
        c
    }

    /// Reads and validates a RON config file.
    pub fn load(path: &Path) -> Result<PipelineConfig, FusionError> {
        let text = dsgrid_io::read::input_text(path)?;
        PipelineConfig::from_str(&text, &path.display().to_string())
    }

    /// Parses and validates RON text; `file` names the source in errors.
    pub fn from_str(text: &str, file: &str) -> Result<PipelineConfig, FusionError> {
        let config: PipelineConfig = parse_ron(text, file)?;
        config.validate(file)?;
        Ok(config)
    }

    /// Pretty RON of the resolved configuration (written next to every result).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("a config always serialises")
    }

    /// Checks every range rule; the error names the first offending field.
    pub fn validate(&self, file: &str) -> Result<(), FusionError> {
        let r = Rules { file };
        r.component(&self.grid, "grid")?;
        r.component(&self.self_filter, "self_filter")?;
        r.component(&self.ground, "ground")?;
        r.component(&self.sensor_model, "sensor_model")?;
        r.component(&self.fault_tolerant, "fault_tolerant")?;
        r.component(&self.decay, "decay")?;
        r.component(&self.log_odds, "log_odds")?;
        r.component(&self.zdiff_detector, "zdiff_detector")
    }
}

impl Validate for GridParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let f = |name: &str| format!("{field}.{name}");
        r.check(
            (MIN_RESOLUTION_M..=10.0).contains(&self.resolution),
            &f("resolution"),
            "a cell edge in [0.01, 10] m",
            self.resolution,
        )?;
        for (v, name) in [(self.size_x, "size_x"), (self.size_y, "size_y")] {
            r.check(
                v >= self.resolution && v <= 2.0 * MAX_COORDINATE_M,
                &f(name),
                &format!(
                    "an extent of at least one cell (resolution = {} m) and at most 2·10⁶ m",
                    dsgrid_io::num::readable(self.resolution)
                ),
                v,
            )?;
        }
        r.coordinate(self.center_x, &f("center_x"))?;
        r.coordinate(self.center_y, &f("center_y"))
    }
}

impl Validate for GroundParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let f = |name: &str| format!("{field}.{name}");
        r.component(&self.band, &f("band"))?;
        r.height_up_to(self.zdiff.lambda, MAX_STEP_M, &f("zdiff.lambda"))?;
        let rs = &self.ransac;
        r.check(
            (1..=MAX_RANSAC_ITERATIONS).contains(&rs.iterations),
            &f("ransac.iterations"),
            "a count in 1..=100000",
            rs.iterations as f64,
        )?;
        r.check(
            (3..=1_000_000).contains(&rs.sample_size),
            &f("ransac.sample_size"),
            "a count in 3..=10⁶",
            rs.sample_size as f64,
        )?;
        r.height_up_to(rs.inlier_distance, MAX_STEP_M, &f("ransac.inlier_distance"))?;
        r.check(
            rs.max_tilt_deg > 0.0 && rs.max_tilt_deg < 90.0,
            &f("ransac.max_tilt_deg"),
            "an angle in (0, 90)°",
            rs.max_tilt_deg,
        )?;
        r.check(
            rs.fit_max_height > 0.0 && rs.fit_max_height <= 10.0,
            &f("ransac.fit_max_height"),
            "a height in (0, 10] m above the nominal ground",
            rs.fit_max_height,
        )
    }
}

impl Validate for DecayParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        r.check(
            self.beta > 0.0 && self.beta <= 1.0,
            &format!("{field}.beta"),
            "a value in (0, 1]",
            self.beta,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_thesis_values() {
        let c = PipelineConfig::default();
        assert_eq!(c.grid.resolution, 0.1);
        assert_eq!(c.sensor_model.alpha_fa, 0.15);
        assert_eq!(
            c.sensor_model.alpha_md,
            AlphaMdMode::Mean {
                from: 2.0,
                to: 30.0
            }
        );
        assert_eq!(c.sensor_model.beam_divergence_deg, 0.17);
        assert_eq!(c.decay.beta, 0.98);
        assert_eq!(c.ground.method, GroundMethod::Cubic);
        assert_eq!(
            (c.ground.band.ground_max, c.ground.band.obstacle_max),
            (0.15, 2.0)
        );
        assert_eq!(
            (
                c.log_odds.p_hit,
                c.log_odds.p_miss,
                c.log_odds.p_min,
                c.log_odds.p_max
            ),
            (0.7, 0.4, 0.12, 0.97)
        );
        c.validate("defaults").unwrap();
    }

    /// Every DS-DOGM field out of its range is refused, naming the field: the edge of each
    /// range passes, one step past it does not.
    #[test]
    fn dogm_params_are_refused_out_of_range_naming_the_field() {
        use crate::dogm::DogmParams;
        let d = DogmParams::default();
        d.validate("t.ron", "dogm").unwrap();
        let edges = [
            DogmParams {
                particles: 1,
                newborn_particles: 100_000_000,
                ..d
            },
            DogmParams {
                persistence: 1.0,
                free_discount: 1.0,
                ..d
            },
            DogmParams {
                position_noise_m: 10.0,
                velocity_noise_mps: 100.0,
                ..d
            },
            DogmParams {
                newborn_velocity_std_mps: 0.0,
                initial_velocity_max_mps: 100.0,
                ..d
            },
            DogmParams {
                static_discount: 1.0,
                young_cycles: 1_000,
                ..d
            },
            DogmParams {
                static_discount: 1e-9,
                young_cycles: 0,
                ..d
            },
        ];
        for e in edges {
            e.validate("t.ron", "dogm")
                .unwrap_or_else(|err| panic!("{e:?}: {err}"));
        }
        let bad: [(&str, DogmParams); 14] = [
            ("particles", DogmParams { particles: 0, ..d }),
            (
                "newborn_particles",
                DogmParams {
                    newborn_particles: 100_000_001,
                    ..d
                },
            ),
            (
                "persistence",
                DogmParams {
                    persistence: 0.0,
                    ..d
                },
            ),
            (
                "persistence",
                DogmParams {
                    persistence: 1.01,
                    ..d
                },
            ),
            (
                "birth_probability",
                DogmParams {
                    birth_probability: 1.0,
                    ..d
                },
            ),
            (
                "position_noise_m",
                DogmParams {
                    position_noise_m: 10.5,
                    ..d
                },
            ),
            (
                "velocity_noise_mps",
                DogmParams {
                    velocity_noise_mps: -0.1,
                    ..d
                },
            ),
            (
                "newborn_velocity_std_mps",
                DogmParams {
                    newborn_velocity_std_mps: 101.0,
                    ..d
                },
            ),
            (
                "initial_velocity_max_mps",
                DogmParams {
                    initial_velocity_max_mps: f64::NAN,
                    ..d
                },
            ),
            (
                "free_discount",
                DogmParams {
                    free_discount: 0.0,
                    ..d
                },
            ),
            (
                "free_discount",
                DogmParams {
                    free_discount: 1.5,
                    ..d
                },
            ),
            (
                "static_discount",
                DogmParams {
                    static_discount: 0.0,
                    ..d
                },
            ),
            (
                "static_discount",
                DogmParams {
                    static_discount: 1.5,
                    ..d
                },
            ),
            (
                "young_cycles",
                DogmParams {
                    young_cycles: 1_001,
                    ..d
                },
            ),
        ];
        for (field, p) in bad {
            let e = p.validate("t.ron", "dogm").unwrap_err().to_string();
            assert!(e.contains(&format!("dogm.{field}")), "{field}: {e}");
        }
    }

    #[test]
    fn bundled_thesis_config_is_the_defaults() {
        let text = include_str!("../../../configs/thesis.ron");
        assert_eq!(
            PipelineConfig::from_str(text, "configs/thesis.ron").unwrap(),
            PipelineConfig::default()
        );
    }

    #[test]
    fn bundled_recording_config_is_the_recording_defaults() {
        let text = include_str!("../../../configs/recording.ron");
        let c = PipelineConfig::from_str(text, "configs/recording.ron").unwrap();
        assert_eq!(c, PipelineConfig::recording());
        assert_ne!(c, PipelineConfig::default());
    }

    /// A grid follows the vehicle only when asked, centred on its own centre read in the
    /// vehicle's frame.
    #[test]
    fn a_grid_follows_at_its_centre_only_when_asked() {
        let mut g = GridParams {
            center_x: 15.0,
            center_y: -2.5,
            ..GridParams::default()
        };
        assert_eq!(g.follow(), None);
        g.follow_vehicle = true;
        assert_eq!(g.follow(), Some([15.0, -2.5]));
    }

    #[test]
    fn errors_name_the_field() {
        let err = |t: &str| {
            PipelineConfig::from_str(t, "c.ron")
                .unwrap_err()
                .to_string()
        };
        let e = err("(sensor_model: (alpha_fa: 1.5))");
        assert!(
            e.contains("c.ron: sensor_model.alpha_fa: expected a value in (0, 1), found 1.5"),
            "{e}"
        );
        let e = err("(decay: (beta: 0))");
        assert!(e.contains("decay.beta: expected a value in (0, 1]"), "{e}");
        let e = err("(grid: (resolution: -0.1))");
        assert!(
            e.contains("grid.resolution: expected a cell edge in [0.01, 10] m, found -0.1"),
            "{e}"
        );
        // Each case names its own field and prints the number readably.
        for (text, expect) in [
            ("(grid: (resolution: 0.001))", "grid.resolution: expected a cell edge in [0.01, 10] m, found 0.001"),
            ("(grid: (center_y: inf))", "grid.center_y: expected a finite coordinate within ±10⁶ m, found inf"),
            ("(grid: (center_x: 1e300))", "grid.center_x: expected a finite coordinate within ±10⁶ m, found 1e300"),
            ("(sensor_model: (alpha_md: Mean(from: -1, to: 30)))", "sensor_model.alpha_md.from: expected a distance in [0, 100] m, found -1"),
            ("(sensor_model: (alpha_md: Mean(from: 2, to: 1)))", "sensor_model.alpha_md.to: expected a distance in (from = 2, 100] m, found 1"),
            ("(decay: (beta: NaN))", "decay.beta: expected a value in (0, 1], found NaN"),
            ("(ground: (ransac: (iterations: 1000000000000)))", "ground.ransac.iterations: expected a count in 1..=100000, found 1e12"),
            ("(sensor_model: (free_space: Some((azimuth_bins: 0))))", "sensor_model.free_space.azimuth_bins: expected a count in 1..=100000, found 0"),
            ("(log_odds: (forgetting: 0))", "log_odds.forgetting: expected a fraction kept per cycle in (0, 1], found 0"),
            ("(log_odds: (forgetting: 1.5))", "log_odds.forgetting: expected a fraction kept per cycle in (0, 1], found 1.5"),
            ("(log_odds: (misses: Swept((margin: -1))))", "log_odds.misses.Swept.margin_m: expected a distance in [0, 10] m, found -1"),
            ("(sensor_model: (free_space: Some((margin: NaN))))", "sensor_model.free_space.margin_m: expected a distance in [0, 10] m, found NaN"),
            ("(sensor_model: (free_space: Some((min_range: 50, max_range: 10))))", "sensor_model.free_space.max_range_m: expected a distance in (min_range_m = 50, 200] m, found 10"),
            ("(ground: (ransac: (iterations: 7.5)))", "this field takes a whole number"),
            ("\u{feff}(decay: (beta: 2))", "decay.beta: expected a value in (0, 1], found 2"),
            ("(ground: (band: (ground_z: 1e30)))", "ground.band.ground_z: expected a finite coordinate within ±10⁶ m, found 1e30"),
            ("(ground: (band: (ground_max: -5, obstacle_max: -4)))", "ground.band.ground_max: expected a height in [0, 50) m above the ground, found -5"),
            ("(ground: (band: (ground_max: 0.3, obstacle_max: 1e30)))", "ground.band.obstacle_max: expected a height above ground_max = 0.3 and at most 50 m, found 1e30"),
            ("(ground: (band: (ground_max: 0.3, obstacle_max: 0.2)))", "ground.band.obstacle_max: expected a height above ground_max = 0.3"),
            ("(ground: (zdiff: (lambda: 1e30)))", "ground.zdiff.lambda: expected a height in (0, 10] m, found 1e30"),
            ("(ground: (ransac: (inlier_distance: 1e30)))", "ground.ransac.inlier_distance: expected a height in (0, 10] m, found 1e30"),
            ("(ground: (ransac: (inlier_distance: 0)))", "ground.ransac.inlier_distance: expected a height in (0, 10] m, found 0"),
            ("(grid: (resolution: 10, size_x: 0.01))", "grid.size_x: expected an extent of at least one cell (resolution = 10 m) and at most 2·10⁶ m, found 0.01"),
            ("(grid: (size_y: 3e6))", "grid.size_y: expected an extent of at least one cell (resolution = 0.1 m) and at most 2·10⁶ m, found 3000000"),
            ("(zdiff_detector: (lambda: 11))", "zdiff_detector.lambda: expected a height in (0, 10] m, found 11"),
            ("(ground: (zdiff: (lambda: 1e308)))", "ground.zdiff.lambda: expected a height in (0, 10] m, found inf (this field is single precision"),
        ] {
            let e = err(text);
            assert!(e.contains(expect), "{text}: {e}");
        }
        let e = err("(grid: (resolutoin: 0.1))");
        assert!(e.starts_with("c.ron:1:") && e.contains("resolutoin"), "{e}");
        let e = err("(fault_tolerant: (sigma: 100, radius_sigmas: 100))");
        assert!(
            e.contains("fault_tolerant.radius_sigmas: expected a kernel radius"),
            "{e}"
        );
        let e = err("(fault_tolerant: (heading_sigma_deg: -1))");
        assert!(e.contains("fault_tolerant.heading_sigma_deg"), "{e}");
        let e = err("(decay: (beta: 0.98)");
        assert!(e.starts_with("c.ron:1:"), "{e}");
    }
}
