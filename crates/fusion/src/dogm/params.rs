//! The DS-DOGM's parameters, their defaults and their range rules.

use serde::{Deserialize, Serialize};

use crate::error::FusionError;
use crate::rules::{Rules, Validate};

/// Parameters of the DS-DOGM (defaults: Nuss et al. / TheCodez's demo, converted to metres
/// at 0.2 m per cell).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DogmParams {
    /// Persistent particles ν after each resampling (default 300,000).
    pub particles: usize,
    /// Birth particles ν_B spread over the cells each cycle (default 30,000).
    pub newborn_particles: usize,
    /// Persistence probability p_S: a particle's weight is multiplied by it each cycle
    /// (default 0.99).
    pub persistence: f64,
    /// Birth probability p_B: the prior share of the unpredicted occupied mass that is
    /// new-born (default 0.02).
    pub birth_probability: f64,
    /// Standard deviation of the position noise per axis and cycle, m (default 0.02).
    #[serde(alias = "position_noise")]
    pub position_noise_m: f64,
    /// Standard deviation of the velocity noise per axis and cycle, m/s (default 0.2).
    #[serde(alias = "velocity_noise")]
    pub velocity_noise_mps: f64,
    /// Standard deviation of a new-born particle's velocity per axis, m/s (default 6.0).
    #[serde(alias = "newborn_velocity_std")]
    pub newborn_velocity_std_mps: f64,
    /// Largest speed per axis of the particles placed on the first measurement, m/s
    /// (default 6.0).
    #[serde(alias = "initial_velocity_max")]
    pub initial_velocity_max_mps: f64,
    /// Free-mass discount α₀ per second: the free mass is multiplied by α₀^dt each cycle
    /// (default 0.01).
    pub free_discount: f64,
    /// Keep static occupied mass per cell as grid state beside the particles, which then
    /// carry only moving mass, with births only where an occupied measurement conflicts
    /// with predicted free space (default true; false: the paper's filter, every occupied
    /// mass on particles, births wherever the prediction does not explain it; module
    /// documentation).
    pub static_layer: bool,
    /// Static-mass discount β₀ per second of the static layer: a cell's static mass is
    /// multiplied by β₀^dt each cycle before the measurement (default 0.5).
    pub static_discount: f64,
    /// Cycles a cell that entered the moving grid is *young* for from its first
    /// measurement since, without the static layer (default 10; 0: never, as Nuss et al.
    /// and TheCodez's code; module documentation). In that first cycle the particles predicted into it carry no weight;
    /// while young, the part of its occupied mass the prediction does not explain is all
    /// new-born (p_B = 1) instead of raising the weights of the few particles that reached
    /// it.
    pub young_cycles: u32,
    /// Seed of every random draw (default 0).
    pub seed: u64,
}

impl Default for DogmParams {
    fn default() -> Self {
        DogmParams {
            particles: 300_000,
            newborn_particles: 30_000,
            persistence: 0.99,
            birth_probability: 0.02,
            position_noise_m: 0.02,
            velocity_noise_mps: 0.2,
            newborn_velocity_std_mps: 6.0,
            initial_velocity_max_mps: 6.0,
            free_discount: 0.01,
            static_layer: true,
            static_discount: 0.5,
            young_cycles: 10,
            seed: 0,
        }
    }
}

impl DogmParams {
    /// Checks every range rule ([`Validate`]); the error names `prefix.field` in `file`.
    pub fn validate(&self, file: &str, prefix: &str) -> Result<(), FusionError> {
        Rules { file }.component(self, prefix)
    }
}

impl Validate for DogmParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let f = |name: &str| format!("{field}.{name}");
        let count = |v: usize, name: &str| {
            r.check(
                (1..=100_000_000).contains(&v),
                &f(name),
                "a count in 1..=10⁸",
                v as f64,
            )
        };
        count(self.particles, "particles")?;
        count(self.newborn_particles, "newborn_particles")?;
        r.check(
            self.persistence > 0.0 && self.persistence <= 1.0,
            &f("persistence"),
            "a probability in (0, 1]",
            self.persistence,
        )?;
        r.open01(self.birth_probability, &f("birth_probability"))?;
        for (v, name, what) in [
            (
                self.position_noise_m,
                "position_noise_m",
                "a distance in [0, 10] m",
            ),
            (
                self.velocity_noise_mps,
                "velocity_noise_mps",
                "a speed in [0, 100] m/s",
            ),
            (
                self.newborn_velocity_std_mps,
                "newborn_velocity_std_mps",
                "a speed in [0, 100] m/s",
            ),
            (
                self.initial_velocity_max_mps,
                "initial_velocity_max_mps",
                "a speed in [0, 100] m/s",
            ),
        ] {
            let limit = if name == "position_noise_m" {
                10.0
            } else {
                100.0
            };
            r.check((0.0..=limit).contains(&v), &f(name), what, v)?;
        }
        r.check(
            self.free_discount > 0.0 && self.free_discount <= 1.0,
            &f("free_discount"),
            "a factor per second in (0, 1]",
            self.free_discount,
        )?;
        r.check(
            self.static_discount > 0.0 && self.static_discount <= 1.0,
            &f("static_discount"),
            "a factor per second in (0, 1]",
            self.static_discount,
        )?;
        r.check(
            self.young_cycles <= 1_000,
            &f("young_cycles"),
            "a number of cycles in 0..=1000",
            f64::from(self.young_cycles),
        )
    }
}
