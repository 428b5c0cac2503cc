//! A column's returns from its shots: the unit's errors (range offsets, gains, noise,
//! detection) applied to what each beam and its footprint beyond an edge saw, or the plain
//! range noise without the error model; the intensity reading of each mode.

use super::job::{ScanJob, Shot};
use crate::lidar::MAX_LASERS;
use crate::scenario::Intensity;
use crate::sensor_errors::{echo_power, merge, Echo, Part};
use crate::world::Hit;

/// Range up to which the VLP-16's reflectivity is calibrated (independent of range), metres.
pub const CALIBRATED_RANGE_M: f32 = 50.0;

/// The calibrated reflectivity the sensor reports for `hit` at measured range `range`
/// (`Intensity::Reflectivity`): 100 · ρ · |cos θ| · min(1, (50 m / r)²), rounded, for a
/// diffuse surface; 100 · ρ up to 255 for a retroreflector (ρ > 1).
#[inline]
pub fn reflectivity_reading(hit: &Hit, range: f32) -> f32 {
    let rho = hit.reflectivity;
    if rho > 1.0 {
        return (100.0 * rho).round().min(255.0);
    }
    let falloff = (CALIBRATED_RANGE_M / range.max(1e-3)).powi(2).min(1.0);
    (100.0 * rho * hit.cos_incidence * falloff)
        .round()
        .clamp(0.0, 100.0)
}

impl ScanJob<'_> {
    /// The reading the sensor reports for `hit` at range `range`, by its intensity mode.
    #[inline]
    pub fn reading_at(&self, hit: &Hit, range: f32) -> f32 {
        match self.rig.params.intensity {
            Intensity::Reflectivity => reflectivity_reading(hit, range),
            Intensity::Constant(v) => v,
            Intensity::Incidence => 255.0 * hit.cos_incidence,
        }
    }

    /// The echo of a beam on `hit`.
    #[inline]
    pub fn echo_of(&self, hit: &Hit) -> Echo {
        Echo {
            range: hit.range,
            power: echo_power(
                hit.reflectivity,
                hit.cos_incidence,
                hit.range,
                self.gain_range,
            ),
            reading: self.reading_at(hit, hit.range),
        }
    }

    /// The returns of column `c` (within the chunk's buffers) from its shots and the
    /// footprint shares beyond its edges.
    pub fn resolve(
        &self,
        c: usize,
        step: usize,
        shots: &[Shot; MAX_LASERS],
        parts: &[[Part; 2]; MAX_LASERS],
        ranges: &mut [f32],
        intensity: &mut [f32],
    ) {
        let (p, lasers) = (self.rig.params, self.lasers);
        for laser in 0..lasers {
            let shot = &shots[laser];
            if shot.lost {
                continue;
            }
            let out = match self.model {
                Some((e, u)) => {
                    let own = shot.hit.map(|h| self.echo_of(&h));
                    let Some((r, power, reading, share)) =
                        merge(own, &parts[laser], e.mixing_length_m)
                    else {
                        continue;
                    };
                    if !e.detected(power, shot.detect) {
                        continue;
                    }
                    let cos = shot.hit.map_or(1.0, |h| h.cos_incidence);
                    let az = self.rays.azimuth(step, laser) as f32;
                    let measured = r
                        + u.range_offset(laser, az)
                        + e.noise_std(p.range_noise_std, r, cos) * shot.noise;
                    // The calibrated reading carries the laser's gain and noise; the
                    // idealised modes stay as they are (a constant stays constant).
                    let reading = match p.intensity {
                        Intensity::Reflectivity => (reading * u.gain(laser)
                            + e.intensity_noise * shot.glow)
                            .round()
                            .clamp(0.0, 255.0),
                        Intensity::Constant(v) => v,
                        Intensity::Incidence => reading / share,
                    };
                    (measured, reading)
                }
                None => {
                    let Some(hit) = shot.hit else { continue };
                    let measured = hit.range + shot.noise;
                    (measured, self.reading_at(&hit, measured))
                }
            };
            if out.0 >= p.min_range && out.0 <= p.max_range {
                ranges[c * lasers + laser] = out.0;
                intensity[c * lasers + laser] = out.1;
            }
        }
    }
}
