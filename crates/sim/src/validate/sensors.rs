//! Each sensor's rules: its mount, rotation rate (one for all sensors), noise, ranges,
//! dropout, intensity and error model.

use super::checker::{num, Checker};
use crate::scenario::{Intensity, Scenario};
use crate::sensor_errors::SensorErrors;

/// Every sensor's rules; whether all passed.
pub(super) fn sensors(c: &mut Checker, s: &Scenario) -> bool {
    let mut sensors_ok = true;
    if s.sensors.is_empty() {
        c.fail("sensors", "expected at least one sensor");
    }
    for (i, l) in s.sensors.iter().enumerate() {
        let p = format!("sensors[{i}]");
        let mut ok = c.point(&format!("{p}.position"), l.position);
        if ok && l.position[2] <= 0.0 {
            c.fail(
                format!("{p}.position.z"),
                format!(
                    "a sensor must be above the ground: expected z > 0 m in base_link, found {}",
                    l.position[2]
                ),
            );
            ok = false;
        }
        for (field, v) in [("roll", l.roll), ("pitch", l.pitch), ("yaw", l.yaw)] {
            ok &= c.finite(&format!("{p}.{field}"), v, 360.0);
        }
        let rate_ok = c.range(
            &format!("{p}.rotation_hz"),
            l.rotation_hz,
            5.0,
            20.0,
            "a rotation rate in [5, 20] Hz (VLP-16)",
        );
        ok &= rate_ok;
        // Compared with the first sensor's only when both passed their own rule.
        let first = s.sensors[0].rotation_hz;
        let first_ok = (5.0..=20.0).contains(&first);
        if i > 0 && rate_ok && first_ok && l.rotation_hz != first {
            c.fail(
                format!("{p}.rotation_hz"),
                format!(
                    "all sensors share one rotation rate (a frame is one revolution): expected {}, found {}",
                    s.sensors[0].rotation_hz, l.rotation_hz
                ),
            );
        }
        ok &= c.range(
            &format!("{p}.range_noise_std"),
            l.range_noise_std,
            0.0,
            1.0,
            "a noise in [0, 1] m",
        );
        let min_ok = c.range(
            &format!("{p}.min_range"),
            l.min_range,
            0.0,
            100.0,
            "a range in [0, 100] m",
        );
        ok &= min_ok;
        let hi = crate::lidar::MAX_RANGE_M;
        let lo = if min_ok { l.min_range } else { 0.0 };
        if !(l.max_range.is_finite() && l.max_range > lo && l.max_range <= hi) {
            let bound = if min_ok {
                format!("min_range = {}", num(lo))
            } else {
                "0".into()
            };
            c.fail(
                format!("{p}.max_range"),
                format!(
                    "expected a range in ({bound}, {hi}] m, found {}",
                    num(l.max_range)
                ),
            );
            ok = false;
        }
        ok &= c.range(
            &format!("{p}.dropout"),
            l.dropout,
            0.0,
            0.999_999,
            "a probability in [0, 1)",
        );
        if let Intensity::Constant(v) = l.intensity {
            ok &= c.range(
                &format!("{p}.intensity.0"),
                v,
                0.0,
                255.0,
                "an intensity in [0, 255]",
            );
        }
        if let Some(e) = &l.errors {
            ok &= sensor_errors(c, &format!("{p}.errors"), e);
        }
        sensors_ok &= ok;
    }
    sensors_ok
}

/// The fields of a sensor's error model: each finite and within the bounds that keep a
/// simulated unit a plausible sensor.
fn sensor_errors(c: &mut Checker, p: &str, e: &SensorErrors) -> bool {
    let mut ok = true;
    for (name, v, lo, hi, what) in error_rules(e) {
        ok &= c.range(&format!("{p}.{name}"), v, lo, hi, what);
    }
    ok
}

/// Each field of an error model with its bounds and the rule's words.
fn error_rules(e: &SensorErrors) -> [(&'static str, f32, f32, f32, &'static str); 16] {
    [
        (
            "laser_bias_m",
            e.laser_bias_m,
            0.0,
            1.0,
            "a bias spread in [0, 1] m",
        ),
        (
            "laser_gain",
            e.laser_gain,
            0.0,
            2.0,
            "a log-gain spread in [0, 2]",
        ),
        (
            "noise_per_m",
            e.noise_per_m,
            0.0,
            0.1,
            "a noise growth in [0, 0.1] m per m",
        ),
        (
            "incidence_noise",
            e.incidence_noise,
            0.0,
            10.0,
            "a factor in [0, 10]",
        ),
        (
            "pattern_m",
            e.pattern_m,
            0.0,
            1.0,
            "a pattern spread in [0, 1] m",
        ),
        (
            "pattern_scale_deg",
            e.pattern_scale_deg,
            0.01,
            90.0,
            "a correlation length in [0.01, 90]°",
        ),
        (
            "azimuth_error_deg",
            e.azimuth_error_deg,
            0.0,
            5.0,
            "an azimuth error in [0, 5]°",
        ),
        (
            "azimuth_error_scale_deg",
            e.azimuth_error_scale_deg,
            0.01,
            90.0,
            "a correlation length in [0.01, 90]°",
        ),
        (
            "azimuth_jitter_deg",
            e.azimuth_jitter_deg,
            0.0,
            1.0,
            "a jitter in [0, 1]°",
        ),
        (
            "detection_power",
            e.detection_power,
            0.0,
            1.0,
            "an echo power in [0, 1]",
        ),
        (
            "gain_range_m",
            e.gain_range_m,
            0.0,
            100.0,
            "a range in [0, 100] m",
        ),
        (
            "detection_spread",
            e.detection_spread,
            0.0,
            5.0,
            "a log-spread in [0, 5]",
        ),
        (
            "beam_divergence_mrad",
            e.beam_divergence_mrad,
            0.0,
            50.0,
            "a divergence in [0, 50] mrad",
        ),
        (
            "beam_aperture_m",
            e.beam_aperture_m,
            0.0,
            0.2,
            "an aperture in [0, 0.2] m",
        ),
        (
            "mixing_length_m",
            e.mixing_length_m,
            0.0,
            20.0,
            "a length in [0, 20] m",
        ),
        (
            "intensity_noise",
            e.intensity_noise,
            0.0,
            100.0,
            "a noise in [0, 100] reading units",
        ),
    ]
}
