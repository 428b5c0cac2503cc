//! The tracker settings of the dynamic experiments and of `dsgrid run` (`TrackingConfig`, RON).

use dsgrid_fusion::config::GridParams;
use dsgrid_fusion::dogm::DogmParams;
use dsgrid_fusion::hbof::HbofParams;
use dsgrid_fusion::label::LabelRule;
use dsgrid_fusion::sensor_model::FreeSpaceParams;
use dsgrid_fusion::trackers::{TrackerKind, TrackerSpec};
use dsgrid_fusion::{FusionError, GridGeometry, PipelineConfig};
use serde::{Deserialize, Serialize};

/// Settings of one dynamic experiment or tracking run (files `configs/<experiment>.ron`):
/// which tracker runs, one section per tracker, and the tracking grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    /// Which tracker runs (default `Hbof`; `Dogm` for the DS dynamic grid).
    pub tracker: TrackerKind,
    /// The HBOF's parameters.
    pub hbof: HbofParams,
    /// The DS-DOGM's parameters.
    pub dogm: DogmParams,
    /// Which cells are dynamic: the one labelling rule, for every tracker (moving mass ≥
    /// τ, Mahalanobis distance ≥ d, speed ≥ v_min; [`LabelRule`]).
    pub label: LabelRule,
    /// Beam-swept free space given to the sensor model.
    pub free_space: FreeSpaceParams,
    /// The tracking grid, written as the pipeline's grid is (resolution, size_x, size_y,
    /// center_x, center_y, follow_vehicle; default 0.1 m, 30 m × 30 m around (10, 0),
    /// fixed); fields left out of a written `grid` take the pipeline grid's defaults. A
    /// grid that follows the vehicle ([`GridParams::follow_vehicle`]) is centred each frame
    /// at the vehicle's estimated pose; the DS map and the tracker move together.
    pub grid: GridParams,
    /// Monte-Carlo runs per step case (dynamic_comparison; default 100).
    pub runs: usize,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        TrackingConfig {
            tracker: TrackerKind::default(),
            hbof: HbofParams::default(),
            dogm: DogmParams::default(),
            label: LabelRule::default(),
            free_space: FreeSpaceParams::default(),
            grid: GridParams {
                resolution: 0.1,
                size_x: 30.0,
                size_y: 30.0,
                center_x: 10.0,
                center_y: 0.0,
                follow_vehicle: false,
            },
            runs: 100,
        }
    }
}

/// The bundled tracker settings: (name, RON text), every `TrackingConfig(…)` of `configs/`
/// ([`crate::bundled::TRACKER_CONFIGS`]).
pub const BUNDLED_CONFIGS: &[(&str, &str)] = crate::bundled::TRACKER_CONFIGS;

impl TrackingConfig {
    /// Parses and validates RON text; `file` names the source in errors.
    pub fn from_str(text: &str, file: &str) -> Result<TrackingConfig, FusionError> {
        let c: TrackingConfig = dsgrid_fusion::rules::parse_ron(text, file)?;
        c.hbof.validate(file, "hbof")?;
        c.dogm.validate(file, "dogm")?;
        c.label.validate(file, "label")?;
        let r = dsgrid_fusion::rules::Rules { file };
        r.component(&c.grid, "grid")?;
        r.component(&c.free_space, "free_space")?;
        r.check(
            (1..=100_000).contains(&c.runs),
            "runs",
            "a count in 1..=100000",
            c.runs as f64,
        )?;
        Ok(c)
    }

    /// The bundled settings of an experiment.
    pub fn bundled(experiment: &str) -> Result<TrackingConfig, FusionError> {
        let text = crate::bundled::find(BUNDLED_CONFIGS, experiment).unwrap_or("");
        TrackingConfig::from_str(text, &format!("configs/{experiment}.ron"))
    }

    /// Pretty RON (written next to every result).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("a config always serialises")
    }

    /// The tracking grid (where it starts, when it follows the vehicle).
    pub fn geometry(&self) -> GridGeometry {
        self.grid.geometry()
    }

    /// The tracking grid, fixed or following the vehicle.
    pub fn tracking_grid(&self) -> super::track::TrackingGrid {
        super::track::TrackingGrid {
            geometry: self.geometry(),
            follow: self.grid.follow(),
        }
    }

    /// The tracker the config names, with its section's settings.
    pub fn spec(&self) -> TrackerSpec {
        match self.tracker {
            TrackerKind::Hbof => TrackerSpec::Hbof(self.hbof),
            TrackerKind::Dogm => TrackerSpec::Dogm(self.dogm),
        }
    }

    /// The pipeline with the free-space sweep switched on.
    pub fn pipeline(&self, base: &PipelineConfig) -> PipelineConfig {
        let mut c = *base;
        c.sensor_model.free_space = Some(self.free_space);
        c
    }
}

impl TrackingConfig {
    /// Reads and validates a tracker settings file.
    ///
    /// A config whose grid and particles would not fit the memory budget is refused here,
    /// naming the file and the fields.
    pub fn load(path: &std::path::Path) -> Result<TrackingConfig, crate::EvalError> {
        let text = dsgrid_io::read::input_text(path).map_err(dsgrid_fusion::FusionError::from)?;
        let file = path.display().to_string();
        let c = TrackingConfig::from_str(&text, &file)?;
        c.check_memory(&file)?;
        Ok(c)
    }

    /// Whether the tracker's grid and particles fit the memory budget; the refusal names
    /// `file` and the fields that set the size.
    pub fn check_memory(&self, file: &str) -> Result<(), crate::EvalError> {
        let particles = match self.tracker {
            TrackerKind::Hbof => "hbof.particles",
            TrackerKind::Dogm => "dogm.particles + dogm.newborn_particles",
        };
        crate::dynamic::check_budget(
            &self.geometry(),
            self.spec().particles(),
            &format!("{file}: its grid and {particles}"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dsgrid_io::syntax::{float_fields, with_float};

    /// Every float field of a tracker config — the HBOF's, the DS-DOGM's, the free space's,
    /// the grid's — refuses NaN and ±∞ with an error naming the file and the field.
    #[test]
    fn every_float_field_refuses_nan_and_infinities() {
        let text = TrackingConfig::default().to_ron();
        let floats = float_fields(&text);
        assert!(floats.len() >= 20, "{} floats in\n{text}", floats.len());
        let mut wrong = Vec::new();
        for f in &floats {
            for bad in ["NaN", "inf", "-inf"] {
                match TrackingConfig::from_str(&with_float(&text, f, bad), "t.ron") {
                    Ok(_) => wrong.push(format!("{}: {bad} accepted", f.field)),
                    Err(e) => {
                        let e = e.to_string();
                        if !(e.contains("t.ron") && e.contains(&f.field)) {
                            wrong.push(format!("{}: {bad} refused by {e}", f.field));
                        }
                    }
                }
            }
        }
        assert!(wrong.is_empty(), "{wrong:#?}");
    }

    /// A field path sets one field of a tracker config; a value of the wrong type or one
    /// the rules refuse is the config's own error, naming the field.
    #[test]
    fn a_field_path_sets_one_field_of_a_tracker_config() {
        use dsgrid_io::field_path::set;
        let text = TrackingConfig::default().to_ron();
        let t = set(&text, "hbof.particles", "1234").unwrap();
        let t = set(&t, "dogm.persistence", "0.9").unwrap();
        let c = TrackingConfig::from_str(&t, "t.ron").unwrap();
        let mut want = TrackingConfig::default();
        want.hbof.particles = 1234;
        want.dogm.persistence = 0.9;
        assert_eq!(c, want);
        let e = TrackingConfig::from_str(&set(&text, "hbof.particles", "1.5").unwrap(), "t.ron")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.ron") && e.contains("whole number"), "{e}");
        let e = TrackingConfig::from_str(&set(&text, "grid.resolution", "0").unwrap(), "t.ron")
            .unwrap_err()
            .to_string();
        assert!(e.contains("grid.resolution"), "{e}");
    }
}
