//! The errors of a real Velodyne unit, with their structure: what makes a simulated scan
//! look like a recorded one rather than geometry plus white noise.
//!
//! **The concept.** A real sensor's errors are mostly *fixed*: each laser of a unit measures a
//! little long or short (its range bias) and reads brighter or darker (its intensity gain);
//! the range error also varies slowly along the azimuth, the same way every revolution
//! (encoder and optics), and the encoder reports the azimuth with a smooth repeating error
//! and a small jitter per firing. What changes from revolution to revolution is the smaller
//! part — noise that grows with range and with the incidence angle (a grazing beam's
//! footprint spans a range of depths). Returns go missing where the echo is weak — dark,
//! far or grazing surfaces — and at depth edges the beam's footprint (its divergence) falls
//! on two surfaces: echoes closer than the pulse resolves merge into a *mixed point* between
//! the surfaces, others split the power and may both fall below the detection threshold.
//!
//! [`SensorErrors`] is the scenario's description (every part a documented parameter; its
//! default is the fit to the real VLP-16 captures that `dsgrid fit-errors` reproduces, see
//! the README); [`Unit`] is one unit's fixed errors drawn from its seed, built once per
//! sensor. The simulator applies them ray by ray ([`crate::simulator`]); a ray's random
//! draws come from its column's seeded stream, so frames stay bit-identical for any thread
//! count.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Cells of a unit's repeating azimuth patterns per revolution (0.088° each).
pub const PATTERN_CELLS: usize = 4096;

/// Incidence tangent beyond which the grazing-noise growth stops (84°).
const MAX_TAN_INCIDENCE: f32 = 10.0;

/// Random stream tag of a unit's fixed errors.
const STREAM_UNIT: u64 = 0x756e_6974;

/// The structured errors of one sensor. Every field defaults to the fit to real VLP-16
/// captures; `errors: None` on a sensor turns them all off (an ideal sensor with only its
/// `range_noise_std` white noise and `dropout`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorErrors {
    /// Seed of the unit's fixed errors — its "calibration": two sensors with the same seed
    /// (and index in the scenario) are the same unit whatever the scenario's seed (default 1).
    pub unit_seed: u64,
    /// Standard deviation over the lasers of their fixed range bias, metres (default 0.0088).
    pub laser_bias_m: f32,
    /// Standard deviation of the logarithm of the lasers' intensity gains (default 0.20: one
    /// laser in sixteen reads about 45 % brighter or darker than the median).
    pub laser_gain: f32,
    /// Growth of the white range noise with range, metres per metre: its standard deviation
    /// at range r is `range_noise_std + noise_per_m · r` (default 0.00125).
    pub noise_per_m: f32,
    /// Growth of the white range noise with the incidence angle θ: it is multiplied by
    /// √(1 + (k · tan θ)²) (default 0.4: × 1.8 at 75°, a floor's grazing beams).
    pub incidence_noise: f32,
    /// Standard deviation of the range error that varies along the azimuth and repeats every
    /// revolution, per laser, metres (default 0.0075).
    pub pattern_m: f32,
    /// Its correlation length along the azimuth, degrees: the σ of the Gaussian kernel that
    /// smooths it (default 1.0°: neighbours 0.2° apart correlate at 0.99).
    pub pattern_scale_deg: f32,
    /// Standard deviation of the encoder's repeating azimuth error, degrees (default 0.0136).
    pub azimuth_error_deg: f32,
    /// Its correlation length, degrees (default 10).
    pub azimuth_error_scale_deg: f32,
    /// Standard deviation of the azimuth jitter of each block of firings, degrees (default
    /// 0.004).
    pub azimuth_jitter_deg: f32,
    /// Weakest echo detected, as ρ · cos θ / (r / 1 m)² (ρ the surface reflectivity, θ the
    /// incidence, r the range): default 1e-5, a 100 m return from a 10 % target head-on (our
    /// reading of the datasheet's "up to 100 m"); asphalt (12 %) seen 1.9 m below at −5° is
    /// then detected (22 m), at −3° not (36 m).
    pub detection_power: f32,
    /// Range up to which the receiver's gain ramps, metres: an echo from nearer is detected
    /// as if from there (default 30).
    pub gain_range_m: f32,
    /// Spread of the detection threshold from shot to shot, as the standard deviation of its
    /// natural logarithm (default 0.3): near the threshold returns come and go.
    pub detection_spread: f32,
    /// Horizontal beam divergence, milliradians (default 3.0, the VLP-16 manual's).
    pub beam_divergence_mrad: f32,
    /// Horizontal width of the beam where it leaves the sensor, metres (default 0.0127, the
    /// VLP-16 manual's 12.7 mm).
    pub beam_aperture_m: f32,
    /// Echoes of one beam closer in range than this merge into one return at their
    /// power-weighted range — a mixed point (default 0.9 m, the fit: the VLP-16's
    /// ~ 6 ns pulse); farther apart, the strongest is reported.
    pub mixing_length_m: f32,
    /// Standard deviation of the intensity reading's noise, in reading units (default 3.9).
    pub intensity_noise: f32,
}

impl Default for SensorErrors {
    fn default() -> Self {
        SensorErrors {
            unit_seed: 1,
            laser_bias_m: 0.0088,
            laser_gain: 0.20,
            noise_per_m: 0.00125,
            incidence_noise: 0.4,
            pattern_m: 0.0075,
            pattern_scale_deg: 1.0,
            azimuth_error_deg: 0.0136,
            azimuth_error_scale_deg: 10.0,
            azimuth_jitter_deg: 0.004,
            detection_power: 1e-5,
            gain_range_m: 30.0,
            detection_spread: 0.3,
            beam_divergence_mrad: 3.0,
            beam_aperture_m: 0.0127,
            mixing_length_m: 0.9,
            intensity_noise: 3.9,
        }
    }
}

impl SensorErrors {
    /// The sensor's default errors (`Some(SensorErrors::default())`), for serde.
    pub fn fitted() -> Option<SensorErrors> {
        Some(SensorErrors::default())
    }

    /// Standard deviation of the white range noise at `range` and incidence `cos θ`, given
    /// the sensor's `base` noise (its `range_noise_std`).
    pub fn noise_std(&self, base: f32, range: f32, cos_incidence: f32) -> f32 {
        let c = cos_incidence.clamp(1e-3, 1.0);
        let tan = ((1.0 - c * c).sqrt() / c).min(MAX_TAN_INCIDENCE);
        (base + self.noise_per_m * range) * (1.0 + (self.incidence_noise * tan).powi(2)).sqrt()
    }

    /// Whether an echo of `power` (ρ cos θ / r²) is detected, for the shot's standard
    /// normal draw `z`.
    pub fn detected(&self, power: f32, z: f32) -> bool {
        if power <= 0.0 {
            return false;
        }
        // ln x ≥ 1 − 1/x decides most echoes without the logarithm.
        let ratio = power / self.detection_power;
        let need = -self.detection_spread * z;
        if 1.0 - 1.0 / ratio > need {
            return true;
        }
        ratio.ln() > need
    }

    /// Angular width of the beam's footprint at `range`, radians.
    pub fn footprint_rad(&self, range: f32) -> f32 {
        self.beam_divergence_mrad * 1e-3 + self.beam_aperture_m / range.max(0.1)
    }

    /// Whether the footprint model is on (a positive width).
    pub fn has_footprint(&self) -> bool {
        self.beam_divergence_mrad > 0.0 || self.beam_aperture_m > 0.0
    }
}

/// Power of an echo from a surface of reflectivity `rho` at incidence `cos θ` and range
/// `range`, as the detector compares it with its threshold: ρ cos θ / (r / 1 m)², ranges
/// under `gain_range_m` counted as that range (the receiver's gain ramps up over the first
/// metres, so a near echo is no easier to detect than one from there). A retroreflector
/// (ρ > 1) returns ρ whatever its incidence.
pub fn echo_power(rho: f32, cos_incidence: f32, range: f32, gain_range_m: f32) -> f32 {
    let r = range.max(gain_range_m).max(1e-3);
    let cos = if rho > 1.0 { 1.0 } else { cos_incidence };
    rho * cos / (r * r)
}

/// One unit's fixed errors, drawn from its seed.
#[derive(Debug, Clone)]
pub struct Unit {
    bias: Vec<f32>,
    gain: Vec<f32>,
    /// Per laser, [`PATTERN_CELLS`] samples of its repeating range error over a revolution.
    pattern: Vec<f32>,
    /// [`PATTERN_CELLS`] samples of the encoder's repeating azimuth error, radians.
    encoder: Vec<f32>,
}

impl Unit {
    /// The fixed errors of sensor `index` (its place in the scenario) with `lasers` lasers.
    pub fn draw(errors: &SensorErrors, index: usize, lasers: usize) -> Unit {
        let seed = dsgrid_io::seed::stream(errors.unit_seed, &[STREAM_UNIT, index as u64]);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut normal = || -> f32 { StandardNormal.sample(&mut rng) };
        let bias = (0..lasers)
            .map(|_| errors.laser_bias_m * normal())
            .collect();
        let gain = (0..lasers)
            .map(|_| (errors.laser_gain * normal()).exp())
            .collect();
        let mut pattern = Vec::with_capacity(lasers * PATTERN_CELLS);
        for _ in 0..lasers {
            let white: Vec<f32> = (0..PATTERN_CELLS).map(|_| normal()).collect();
            pattern.extend(smooth(&white, errors.pattern_scale_deg, errors.pattern_m));
        }
        let white: Vec<f32> = (0..PATTERN_CELLS).map(|_| normal()).collect();
        let encoder = smooth(
            &white,
            errors.azimuth_error_scale_deg,
            errors.azimuth_error_deg.to_radians(),
        );
        Unit {
            bias,
            gain,
            pattern,
            encoder,
        }
    }

    /// The fixed range error of `laser` at `azimuth` (radians): its bias and its
    /// repeating pattern, metres.
    pub fn range_offset(&self, laser: usize, azimuth: f32) -> f32 {
        let cells = &self.pattern[laser * PATTERN_CELLS..(laser + 1) * PATTERN_CELLS];
        self.bias[laser] + sample(cells, azimuth)
    }

    /// The encoder's repeating error at `azimuth`, radians.
    pub fn encoder_error(&self, azimuth: f32) -> f32 {
        sample(&self.encoder, azimuth)
    }

    /// The intensity gain of `laser`.
    pub fn gain(&self, laser: usize) -> f32 {
        self.gain[laser]
    }
}

/// `white` (a revolution of independent standard normal samples) smoothed circularly by a
/// Gaussian kernel of σ `scale_deg` and scaled to standard deviation `std`.
fn smooth(white: &[f32], scale_deg: f32, std: f32) -> Vec<f32> {
    let n = white.len();
    if std == 0.0 {
        return vec![0.0; n];
    }
    let sigma = scale_deg / 360.0 * n as f32;
    let reach = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-reach..=reach)
        .map(|k| (-0.5 * (k as f32 / sigma.max(1e-3)).powi(2)).exp())
        .collect();
    // The revolution with `reach` samples of wrap-around either side: each output is a
    // plain dot product over a contiguous window (no index arithmetic per tap).
    let wrapped: Vec<f32> = (-reach..n as isize + reach)
        .map(|i| white[i.rem_euclid(n as isize) as usize])
        .collect();
    let smoothed: Vec<f32> = wrapped
        .windows(kernel.len())
        .map(|window| kernel.iter().zip(window).map(|(w, x)| w * x).sum())
        .collect();
    let mean = smoothed.iter().sum::<f32>() / n as f32;
    let var = smoothed.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / n as f32;
    let scale = std / var.sqrt().max(1e-12);
    smoothed.iter().map(|v| (v - mean) * scale).collect()
}

/// `cells` (one revolution) at `azimuth` radians, linearly interpolated.
fn sample(cells: &[f32], azimuth: f32) -> f32 {
    let n = cells.len();
    let x = azimuth.rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU * n as f32;
    let i = (x.floor() as usize).min(n - 1);
    let t = x - i as f32;
    cells[i] * (1.0 - t) + cells[(i + 1) % n] * t
}

/// What a beam's centre hit, as an echo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Echo {
    /// True range, metres.
    pub range: f32,
    /// Its power ([`echo_power`]) were the whole beam on this surface.
    pub power: f32,
    /// The intensity reading the sensor would report for it.
    pub reading: f32,
}

/// The share `fraction` of a beam's footprint that falls beyond a depth edge, on `echo`
/// (`None`: on nothing within range).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Part {
    /// Share of the footprint, 0–1/2.
    pub fraction: f32,
    /// What that share hits.
    pub echo: Option<Echo>,
}

/// The one return a beam reports (strongest-return mode): its centre's echo `own` with the
/// footprint shares `parts` beyond depth edges taken out of it. The strongest echo is
/// reported, merged with every other echo closer than `mixing_length_m` into one at their
/// power-weighted range (a mixed point); the result is `(range, power, reading, share)` —
/// the reading the shares' readings summed, `share` the footprint's share they cover —
/// `None` with no echo at all.
pub fn merge(
    own: Option<Echo>,
    parts: &[Part],
    mixing_length_m: f32,
) -> Option<(f32, f32, f32, f32)> {
    let own_share = 1.0 - parts.iter().map(|p| p.fraction).sum::<f32>();
    let mut echoes = [(0.0f32, 0.0f32, 0.0f32, 0.0f32); 3];
    let mut n = 0;
    for (share, echo) in
        std::iter::once((own_share, own)).chain(parts.iter().map(|p| (p.fraction, p.echo)))
    {
        if let Some(e) = echo {
            if share > 0.0 && n < echoes.len() {
                echoes[n] = (share * e.power, e.range, share * e.reading, share);
                n += 1;
            }
        }
    }
    let echoes = &echoes[..n];
    let strongest = echoes.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0))?;
    let (mut power, mut moment, mut reading, mut covered) = (0.0, 0.0, 0.0, 0.0);
    for &(p, r, i, s) in echoes {
        if (r - strongest.1).abs() < mixing_length_m {
            power += p;
            moment += p * r;
            reading += i;
            covered += s;
        }
    }
    // Echoes without power (a black surface) keep the strongest's range.
    let range = if power > 0.0 {
        moment / power
    } else {
        strongest.1
    };
    Some((range, power, reading, covered))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(v: &[f32]) -> (f32, f32) {
        let n = v.len() as f32;
        let mean = v.iter().sum::<f32>() / n;
        (
            mean,
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / n).sqrt(),
        )
    }

    #[test]
    fn a_units_pattern_has_the_configured_spread_and_correlation_and_repeats() {
        let e = SensorErrors {
            pattern_m: 0.01,
            pattern_scale_deg: 0.3,
            laser_bias_m: 0.005,
            laser_gain: 0.12,
            azimuth_error_deg: 0.038,
            ..SensorErrors::default()
        };
        let unit = Unit::draw(&e, 0, 16);
        let again = Unit::draw(&e, 0, 16);
        let other = Unit::draw(&e, 1, 16);
        assert_eq!(unit.bias, again.bias);
        assert_eq!(unit.pattern, again.pattern);
        assert_ne!(unit.bias, other.bias);
        let cells = &unit.pattern[..PATTERN_CELLS];
        let (mean, std) = stats(cells);
        assert!(
            mean.abs() < 1e-6 && (std - e.pattern_m).abs() < 1e-6,
            "{mean} {std}"
        );
        // Gaussian-smoothed white noise correlates at exp(−Δ²/(4σ²)) at lag Δ: 0.2° apart
        // with σ = 0.3°, exp(−1/9) = 0.895.
        let lag = (0.2 / 360.0 * PATTERN_CELLS as f32).round() as usize;
        let d = lag as f32 * 360.0 / PATTERN_CELLS as f32;
        let rho = (0..PATTERN_CELLS)
            .map(|i| cells[i] * cells[(i + lag) % PATTERN_CELLS])
            .sum::<f32>()
            / PATTERN_CELLS as f32
            / (std * std);
        let expected = (-(d * d) / (4.0 * 0.3 * 0.3)).exp();
        assert!((rho - expected).abs() < 0.05, "{rho} vs {expected}");
        // The offset is the bias plus the pattern, interpolated between cells.
        let az = 1.0f32;
        let x = az / std::f32::consts::TAU * PATTERN_CELLS as f32;
        let (i, t) = (x.floor() as usize, x.fract());
        let want = unit.bias[0] + cells[i] * (1.0 - t) + cells[i + 1] * t;
        assert!((unit.range_offset(0, az) - want).abs() < 1e-7);
        // Each laser has its own pattern.
        let third = &unit.pattern[3 * PATTERN_CELLS..4 * PATTERN_CELLS];
        let want = unit.bias[3] + third[i] * (1.0 - t) + third[i + 1] * t;
        assert!((unit.range_offset(3, az) - want).abs() < 1e-7);
        assert_eq!(
            unit.range_offset(0, az + std::f32::consts::TAU),
            unit.range_offset(0, az)
        );
        // The encoder error has its standard deviation in radians.
        let (_, enc) = stats(&unit.encoder);
        assert!((enc - 0.038f32.to_radians()).abs() < 1e-7);
        // Biases and gains spread as configured (16 draws: loosely).
        let (_, b) = stats(&unit.bias);
        assert!(b > 0.002 && b < 0.009, "{b}");
        assert!(unit.gain.iter().all(|&g| g > 0.5 && g < 2.0));
        assert!(unit.gain.iter().any(|&g| (g - 1.0).abs() > 0.02));
    }

    #[test]
    fn noise_grows_with_range_and_incidence_and_weak_echoes_are_lost() {
        let e = SensorErrors {
            noise_per_m: 0.0008,
            incidence_noise: 0.4,
            detection_power: 1e-5,
            detection_spread: 0.3,
            gain_range_m: 30.0,
            beam_divergence_mrad: 3.0,
            beam_aperture_m: 0.0127,
            ..SensorErrors::default()
        };
        assert!((e.noise_std(0.006, 0.0, 1.0) - 0.006).abs() < 1e-9);
        assert!((e.noise_std(0.006, 10.0, 1.0) - 0.014).abs() < 1e-7);
        // 75°: tan 3.73, √(1 + 1.49²) = 1.80.
        let grazing = e.noise_std(0.006, 0.0, 75f32.to_radians().cos());
        assert!((grazing / 0.006 - 1.795).abs() < 0.01, "{grazing}");
        // Capped at tan θ = 10.
        assert_eq!(
            e.noise_std(0.006, 0.0, 1e-6),
            e.noise_std(0.006, 0.0, 0.0995)
        );
        // Head-on, a 10 % target is detected to 100 m (at the median shot).
        assert!(e.detected(echo_power(0.1, 1.0, 99.0, 1.0), 0.0));
        assert!(!e.detected(echo_power(0.1, 1.0, 101.0, 1.0), 0.0));
        // A lucky shot reaches a little farther, an unlucky one not as far.
        assert!(e.detected(echo_power(0.1, 1.0, 101.0, 1.0), 1.0));
        assert!(!e.detected(echo_power(0.1, 1.0, 99.0, 1.0), -1.0));
        // Asphalt 1.9 m below: the −5° ring's ground returns, the −3° ring's do not; nearer
        // than the gain's 30 m an echo counts as from 30 m: a 0.5 % surface head-on at 2 m is
        // lost (5e-3 / 900), a 10 % one kept.
        assert!(!e.detected(echo_power(0.005, 1.0, 2.0, e.gain_range_m), 0.0));
        assert!(e.detected(echo_power(0.1, 1.0, 2.0, e.gain_range_m), 0.0));
        let ground = |deg: f32| {
            let s = deg.to_radians().sin();
            echo_power(0.12, s, 1.9 / s, e.gain_range_m)
        };
        assert!(e.detected(ground(5.0), 0.0) && !e.detected(ground(3.0), 0.0));
        assert!(!e.detected(0.0, 10.0));
        // Retroreflectors ignore incidence; the near field saturates at 1 m.
        assert_eq!(echo_power(2.0, 0.1, 2.0, 1.0), 0.5);
        // A white diffuse surface (ρ = 1) still depends on its incidence.
        assert_eq!(echo_power(1.0, 0.5, 2.0, 1.0), 0.125);
        assert_eq!(echo_power(0.5, 0.5, 0.5, 1.0), 0.25);
        // The footprint: 3 mrad plus the 12.7 mm aperture.
        assert!((e.footprint_rad(12.7) - 0.004).abs() < 1e-7);
    }

    #[test]
    fn zero_spreads_give_no_fixed_errors() {
        let e = SensorErrors {
            laser_bias_m: 0.0,
            laser_gain: 0.0,
            pattern_m: 0.0,
            azimuth_error_deg: 0.0,
            ..SensorErrors::default()
        };
        let unit = Unit::draw(&e, 0, 16);
        assert!((0..16).all(|l| unit.range_offset(l, 0.3) == 0.0 && unit.gain(l) == 1.0));
        assert_eq!(unit.encoder_error(2.0), 0.0);
    }
    #[test]
    fn a_split_footprint_merges_near_echoes_and_reports_the_stronger_of_far_ones() {
        let near = Echo {
            range: 5.0,
            power: 0.02,
            reading: 40.0,
        };
        let close = Echo {
            range: 5.8,
            power: 0.01,
            reading: 60.0,
        };
        let far = Echo {
            range: 9.0,
            power: 0.01,
            reading: 60.0,
        };
        // Whole beam on one surface: that surface.
        assert_eq!(merge(Some(near), &[], 1.5), Some((5.0, 0.02, 40.0, 1.0)));
        // 3/8 on a surface 0.8 m behind: one mixed point, 5/8·0.02 and 3/8·0.01 weighting.
        let (p_own, p_other) = (0.625 * 0.02, 0.375 * 0.01);
        let (r, p, i, share) = merge(
            Some(near),
            &[Part {
                fraction: 0.375,
                echo: Some(close),
            }],
            1.5,
        )
        .unwrap();
        assert!(
            (r - (p_own * 5.0 + p_other * 5.8) / (p_own + p_other)).abs() < 1e-5,
            "{r}"
        );
        assert!((p - (p_own + p_other)).abs() < 1e-9);
        assert!((i - (0.625 * 40.0 + 0.375 * 60.0)).abs() < 1e-4);
        assert_eq!(share, 1.0);
        // 4 m behind: two echoes, the stronger (own) one reported with its share only.
        let (r, p, _, share) = merge(
            Some(near),
            &[Part {
                fraction: 0.375,
                echo: Some(far),
            }],
            1.5,
        )
        .unwrap();
        assert_eq!(r, 5.0);
        assert!((p - p_own).abs() < 1e-9);
        assert_eq!(share, 0.625);
        // A beam whose centre missed returns from the share on the surface beside.
        let (r, p, _, _) = merge(
            None,
            &[Part {
                fraction: 0.125,
                echo: Some(far),
            }],
            1.5,
        )
        .unwrap();
        assert_eq!(r, 9.0);
        assert!((p - 0.125 * 0.01).abs() < 1e-9);
        // Both sides beyond edges, onto nothing: the centre's share is what is left.
        let nothing = Part {
            fraction: 0.375,
            echo: None,
        };
        let (_, p, _, _) = merge(Some(near), &[nothing, nothing], 1.5).unwrap();
        assert!((p - 0.25 * 0.02).abs() < 1e-9);
        assert_eq!(merge(None, &[nothing], 1.5), None);
        // A black surface (no power) keeps its range: no 0 / 0.
        let black = Echo { power: 0.0, ..near };
        assert_eq!(merge(Some(black), &[], 1.5).unwrap().0, 5.0);
    }
}
