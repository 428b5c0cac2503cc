//! Statistics of a sensor's errors from its revolutions alone — what a real capture and a
//! simulated one are compared by (issue 26: simulated errors that look like a real VLP-16's).
//!
//! **The concept.** A standing sensor fires each laser at (nearly) the same azimuths every
//! revolution, so its returns form a *range image*: one row per laser, one column per azimuth
//! bin (the firing resolution), one layer per revolution. Whatever changes between layers is
//! the sensor's noise; whatever stays is the scene or the sensor's fixed errors; what is
//! missing in one layer but present in the others is a lost return. No scene model is needed,
//! so the same statistics come from a real capture and a simulated one through the same
//! reader:
//!
//! - *range spread*: per cell the standard deviation of its range over the revolutions, its
//!   median per range band (real VLP-16s: 6–7 mm under 4 m, 14–16 mm beyond);
//! - *missing returns*: of the cells that return in most revolutions (the scene is there),
//!   the share of (cell, revolution) without a return; of those misses, the share in runs of
//!   two or more neighbouring bins of one ring, and the share that also miss the revolution
//!   before (repeating);
//! - *intensity*: the spread of the lasers' median reflectivity (a unit's per-laser gains)
//!   and the noise along a ring (neighbouring bins' differences / √2);
//! - the shortest range returned.
//!
//! Only whole revolutions count (a capture's first and last are usually partial).

use dsgrid_formats::velodyne::Return;

/// Range bands the spread is reported in, metres: [0, 4) and [4, 25).
pub const BANDS_M: [(f32, f32); 2] = [(0.0, 4.0), (4.0, 25.0)];

/// The statistics of one capture.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorStats {
    /// Whole revolutions used.
    pub revolutions: usize,
    /// Azimuth bins per revolution (the firing resolution).
    pub bins: usize,
    /// Per band of [`BANDS_M`], the median over its cells of the range's standard deviation
    /// between revolutions, metres (`None` with no cell in the band).
    pub range_spread_m: [Option<f64>; 2],
    /// Of the cells present in most revolutions, the share of (cell, revolution) missing.
    pub missing_share: f64,
    /// Of those misses, the share in a run of ≥ 2 neighbouring bins of one ring.
    pub missing_in_runs: f64,
    /// Of those misses, the share that also miss the revolution before.
    pub missing_repeating: f64,
    /// Standard deviation of the lasers' median reflectivity.
    pub intensity_laser_spread: f64,
    /// Median over rings of the noise of the reflectivity along the ring: the standard
    /// deviation of neighbouring bins' differences / √2.
    pub intensity_ring_noise: f64,
    /// Shortest range returned, metres.
    pub min_range_m: f64,
}

/// A range image: per revolution, laser and bin, the return there (the first, if two fall
/// into one bin).
struct Image {
    lasers: usize,
    bins: usize,
    cells: Vec<Option<(f32, u8)>>,
}

impl Image {
    fn at(&self, rev: usize, laser: usize, bin: usize) -> Option<(f32, u8)> {
        self.cells[(rev * self.lasers + laser) * self.bins + bin]
    }
}

/// Azimuth bins per revolution: a full turn over the median azimuth step between
/// consecutive returns of laser 0 (the firing resolution), rounded.
fn bins_of(scan: &[Return]) -> Option<usize> {
    let az: Vec<f32> = scan
        .iter()
        .filter(|r| r.laser == 0)
        .map(|r| r.azimuth)
        .collect();
    let mut steps: Vec<f32> = az
        .windows(2)
        .map(|w| (w[0] - w[1]).rem_euclid(std::f32::consts::TAU))
        .filter(|&s| s > 0.0 && s < 0.05)
        .collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f32::total_cmp);
    Some((std::f32::consts::TAU / steps[steps.len() / 2]).round() as usize)
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

fn std_dev(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt()
}

/// The statistics of the whole revolutions among `scans` (the first and last are left out)
/// of a sensor with `lasers` lasers; `None` with fewer than three whole revolutions.
pub fn measure(scans: &[Vec<Return>], lasers: usize) -> Option<SensorStats> {
    let whole = scans.get(1..scans.len().saturating_sub(1))?;
    if whole.len() < 3 {
        return None;
    }
    let bins = bins_of(&whole[0])?;
    let mut image = Image {
        lasers,
        bins,
        cells: vec![None; whole.len() * lasers * bins],
    };
    let mut min_range = f64::INFINITY;
    for (rev, scan) in whole.iter().enumerate() {
        for r in scan {
            let laser = usize::from(r.laser);
            if laser >= lasers {
                continue;
            }
            let turn = r.azimuth.rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU;
            let bin = ((turn * bins as f32) as usize).min(bins - 1);
            let cell = &mut image.cells[(rev * lasers + laser) * bins + bin];
            cell.get_or_insert((r.distance, r.reflectivity));
            min_range = min_range.min(f64::from(r.distance));
        }
    }
    let revs = whole.len();
    // Range spread, per cell present in at least three revolutions.
    let mut spreads: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut present = vec![false; lasers * bins];
    for laser in 0..lasers {
        for bin in 0..bins {
            let r: Vec<f64> = (0..revs)
                .filter_map(|k| image.at(k, laser, bin).map(|c| f64::from(c.0)))
                .collect();
            present[laser * bins + bin] = 2 * r.len() > revs;
            if r.len() < 3 {
                continue;
            }
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            if let Some(b) = BANDS_M
                .iter()
                .position(|&(lo, hi)| mean >= f64::from(lo) && mean < f64::from(hi))
            {
                spreads[b].push(std_dev(&r));
            }
        }
    }
    let [near, far] = spreads;
    // Misses among the cells present in most revolutions.
    let (mut cells, mut misses, mut in_runs, mut repeating) = (0usize, 0usize, 0usize, 0usize);
    for k in 0..revs {
        for laser in 0..lasers {
            for bin in 0..bins {
                if !present[laser * bins + bin] {
                    continue;
                }
                cells += 1;
                if image.at(k, laser, bin).is_some() {
                    continue;
                }
                misses += 1;
                let neighbour_missing =
                    |b: usize| present[laser * bins + b] && image.at(k, laser, b).is_none();
                let (left, right) = ((bin + bins - 1) % bins, (bin + 1) % bins);
                if neighbour_missing(left) || neighbour_missing(right) {
                    in_runs += 1;
                }
                if k > 0 && image.at(k - 1, laser, bin).is_none() {
                    repeating += 1;
                }
            }
        }
    }
    let share = |n: usize, of: usize| n as f64 / of.max(1) as f64;
    // Intensity: per laser its median; along each ring of each revolution the noise.
    let mut laser_medians = Vec::new();
    let mut ring_noise = Vec::new();
    for laser in 0..lasers {
        let all: Vec<f64> = (0..revs)
            .flat_map(|k| (0..bins).map(move |b| (k, b)))
            .filter_map(|(k, b)| image.at(k, laser, b).map(|c| f64::from(c.1)))
            .collect();
        if let Some(m) = median(all) {
            laser_medians.push(m);
        }
        for k in 0..revs {
            let diffs: Vec<f64> = (0..bins)
                .filter_map(|b| {
                    let (a, c) = (image.at(k, laser, b)?, image.at(k, laser, (b + 1) % bins)?);
                    Some((f64::from(a.1) - f64::from(c.1)) / std::f64::consts::SQRT_2)
                })
                .collect();
            if diffs.len() >= 10 {
                ring_noise.push(std_dev(&diffs));
            }
        }
    }
    Some(SensorStats {
        revolutions: revs,
        bins,
        range_spread_m: [median(near), median(far)],
        missing_share: share(misses, cells),
        missing_in_runs: share(in_runs, misses),
        missing_repeating: share(repeating, misses),
        intensity_laser_spread: if laser_medians.len() > 1 {
            std_dev(&laser_medians)
        } else {
            0.0
        },
        intensity_ring_noise: median(ring_noise).unwrap_or(0.0),
        min_range_m: min_range,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seven revolutions (five whole) of 16 lasers × 900 bins, turning clockwise: lasers
    /// 0–7 at 2 m with a ±5 mm alternation between revolutions, lasers 8–15 at 20 m with
    /// ±15 mm; laser l's reflectivity 50 + l, 2 more every third bin; laser 3 misses bins
    /// 100–102 in revolution 2 (a run), laser 5 bin 400 in revolutions 1 and 2 (repeating).
    fn revolutions() -> Vec<Vec<Return>> {
        (0..7)
            .map(|k| {
                let mut scan = Vec::new();
                for b in (0..900).rev() {
                    for laser in 0..16u8 {
                        let whole = k - 1;
                        let lost = (laser == 3 && whole == 2 && (100..103).contains(&b))
                            || (laser == 5 && (whole == 1 || whole == 2) && b == 400);
                        if lost {
                            continue;
                        }
                        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                        let (base, noise) = if laser < 8 {
                            (2.0, 0.005)
                        } else {
                            (20.0, 0.015)
                        };
                        let wiggle = if b % 3 == 0 { 2 } else { 0 };
                        scan.push(Return {
                            point: [0.0; 3],
                            time_us: 0.0,
                            laser,
                            reflectivity: 50 + laser + wiggle,
                            azimuth: (b as f32 + 0.5) / 900.0 * std::f32::consts::TAU,
                            distance: base + sign * noise,
                        });
                    }
                }
                scan
            })
            .collect()
    }

    #[test]
    fn a_range_image_gives_the_spread_the_misses_and_the_gains() {
        let s = measure(&revolutions(), 16).unwrap();
        assert_eq!((s.revolutions, s.bins), (5, 900));
        // Revolutions 1–5 alternate −a, +a, −a, +a, −a: mean −a/5, sample variance
        // (3 · (4a/5)² + 2 · (6a/5)²) / 4 = 1.2 a².
        let f = 1.2f64.sqrt();
        assert!(
            (s.range_spread_m[0].unwrap() - 0.005 * f).abs() < 1e-6,
            "{s:?}"
        );
        assert!(
            (s.range_spread_m[1].unwrap() - 0.015 * f).abs() < 1e-6,
            "{s:?}"
        );
        let cells = (16 * 900 * 5) as f64;
        assert!((s.missing_share - 5.0 / cells).abs() < 1e-12, "{s:?}");
        assert!((s.missing_in_runs - 3.0 / 5.0).abs() < 1e-12, "{s:?}");
        assert!((s.missing_repeating - 1.0 / 5.0).abs() < 1e-12, "{s:?}");
        // Medians 50 … 65: the standard deviation of 16 consecutive integers.
        let spread = ((16.0 * 16.0 - 1.0) / 12.0 * 16.0 / 15.0f64).sqrt();
        assert!((s.intensity_laser_spread - spread).abs() < 1e-9, "{s:?}");
        // 2, 0, 0, 2, …: neighbours differ by −2, 0, +2 in turn; / √2 → std √(4/3).
        assert!(
            (s.intensity_ring_noise - (4.0f64 / 3.0).sqrt()).abs() < 0.01,
            "{s:?}"
        );
        assert!((s.min_range_m - 1.995).abs() < 1e-6);
        // Too few whole revolutions: nothing to say.
        assert_eq!(measure(&revolutions()[..4], 16), None);
    }
}
