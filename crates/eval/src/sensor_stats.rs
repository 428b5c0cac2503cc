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
//! - the shortest range returned;
//! - *surface residuals*: where the 16 bins around a cell of a ring (8 either side) lie on a
//!   smooth surface (their mean ranges within 3 cm of the quadratic fitted through them),
//!   a cell's range less that quadratic at the cell. The share of its variance that
//!   repeats every revolution (the variance of its mean over the revolutions, less the
//!   white part that averaging leaves) and the correlation of neighbouring cells' means
//!   tell a sensor's fixed errors from its noise;
//! - *per-laser bias*: on vertical surfaces (a bin where four or more lasers' mean
//!   horizontal distances agree within 3 cm), each laser's horizontal distance less the
//!   bin's median; the standard deviation over the lasers of their median, and the spread
//!   of what is left along the azimuth (the fixed errors that vary along a ring: the
//!   scene cancels between lasers on a vertical surface);
//! - *depth edges*: along a ring, a step of more than 0.5 m between two flat sides (two
//!   neighbours within 5 cm each); the share of edges with a *mixed point* — a return
//!   between the sides, more than 15 cm from both;
//!   of the isolated misses (both neighbours present), the shares at a depth edge and next
//!   to a dark return (reflectivity under 10);
//! - *azimuth*: laser 0's azimuth against its firing time, per revolution, after a linear
//!   fit: the residual's standard deviation and its jitter (neighbouring firings'
//!   differences / √2).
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
    /// Cells on smooth surfaces the residuals are taken over.
    pub surface_cells: usize,
    /// 95th percentile of the surface residual's magnitude, metres.
    pub residual_p95_m: f64,
    /// Share of the surface residual's variance that repeats every revolution.
    pub residual_repeating: f64,
    /// Correlation of neighbouring cells' mean residuals along a ring.
    pub residual_neighbours: f64,
    /// Standard deviation over the lasers of their median horizontal-distance residual on
    /// vertical surfaces, metres (`None` with too few such bins).
    pub laser_bias_m: Option<f64>,
    /// The spread along the azimuth of that residual less its laser's median (1.4826 ×
    /// the median absolute deviation), metres: the fixed errors that vary along a ring,
    /// and the white noise averaged over the revolutions.
    pub vertical_residual_m: Option<f64>,
    /// Depth edges (> 0.5 m) along the rings, all revolutions.
    pub edges: usize,
    /// Their share with a mixed point.
    pub edges_mixed: f64,
    /// Of the isolated misses, the share at a depth edge.
    pub misses_at_edges: f64,
    /// Of the isolated misses, the share next to a dark return.
    pub misses_by_dark: f64,
    /// Laser 0's azimuth residual after a linear fit against time, degrees.
    pub azimuth_residual_deg: f64,
    /// Its jitter: neighbouring firings' residual differences / √2, degrees.
    pub azimuth_jitter_deg: f64,
}

/// A range image: per revolution, laser and bin, the return there (the first, if two fall
/// into one bin): its range, reflectivity and horizontal distance.
struct Image {
    lasers: usize,
    bins: usize,
    cells: Vec<Option<(f32, u8, f32)>>,
}

impl Image {
    fn at(&self, rev: usize, laser: usize, bin: usize) -> Option<(f32, u8, f32)> {
        self.cells[(rev * self.lasers + laser) * self.bins + bin]
    }
}

/// Neighbouring bins of a ring farther apart than this are a depth edge, metres.
const EDGE_M: f32 = 0.5;
/// A mixed point lies more than this from both surfaces, metres.
const MIXED_M: f32 = 0.15;
/// Neighbours of one surface beside an edge: within this in range, metres.
const FLAT_M: f32 = 0.05;
/// A return darker than this is dark.
const DARK: u8 = 10;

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
            let h = r.point[0].hypot(r.point[1]);
            cell.get_or_insert((r.distance, r.reflectivity, h));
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
    let (laser_medians, ring_noise) = intensity(&image, revs);
    let surface = surface(&image, revs);
    let bias = laser_bias(&image, revs);
    let edges = edges(&image, revs);
    let (azimuth_residual_deg, azimuth_jitter_deg) = azimuth(whole);
    Some(SensorStats {
        surface_cells: surface.cells,
        residual_p95_m: surface.p95,
        residual_repeating: surface.repeating,
        residual_neighbours: surface.neighbours,
        laser_bias_m: bias.0,
        vertical_residual_m: bias.1,
        edges: edges.edges,
        edges_mixed: edges.mixed,
        misses_at_edges: edges.misses_at_edges,
        misses_by_dark: edges.misses_by_dark,
        azimuth_residual_deg,
        azimuth_jitter_deg,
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

/// Per laser the median intensity; per ring of each revolution the intensity noise
/// between neighbouring bins (rings with at least ten pairs).
fn intensity(image: &Image, revs: usize) -> (Vec<f64>, Vec<f64>) {
    let (lasers, bins) = (image.lasers, image.bins);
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
    (laser_medians, ring_noise)
}

/// Per cell (laser, bin), its mean range over the revolutions it is present in (at least
/// three), or NaN.
fn means(image: &Image, revs: usize, field: fn(&(f32, u8, f32)) -> f32) -> Vec<f32> {
    let (lasers, bins) = (image.lasers, image.bins);
    let mut out = vec![f32::NAN; lasers * bins];
    for laser in 0..lasers {
        for bin in 0..bins {
            let v: Vec<f32> = (0..revs)
                .filter_map(|k| image.at(k, laser, bin).map(|c| field(&c)))
                .collect();
            if v.len() >= 3 {
                out[laser * bins + bin] = v.iter().sum::<f32>() / v.len() as f32;
            }
        }
    }
    out
}

/// The surface residuals' statistics.
struct Surface {
    cells: usize,
    p95: f64,
    repeating: f64,
    neighbours: f64,
}

/// Half-width of the window a surface is fitted over along a ring, bins.
const WINDOW: isize = 8;
/// A smooth surface: every neighbour's mean within this of the fitted quadratic, metres.
const SMOOTH_M: f64 = 0.03;

/// The quadratic through the points `(d, y)` of the window (the centre left out), least
/// squares: its value at the centre and the largest deviation of a point from it.
fn quadratic(ys: &[(f64, f64)]) -> (f64, f64) {
    let (mut s0, mut s1, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut y0, mut y1, mut y2) = (0.0, 0.0, 0.0);
    for &(x, y) in ys {
        s0 += 1.0;
        s1 += x;
        s2 += x * x;
        s3 += x * x * x;
        s4 += x * x * x * x;
        y0 += y;
        y1 += x * y;
        y2 += x * x * y;
    }
    let m = nalgebra::Matrix3::new(s0, s1, s2, s1, s2, s3, s2, s3, s4);
    let Some(c) = m.lu().solve(&nalgebra::Vector3::new(y0, y1, y2)) else {
        return (f64::NAN, f64::INFINITY);
    };
    let worst = ys
        .iter()
        .map(|&(x, y)| (y - (c[0] + c[1] * x + c[2] * x * x)).abs())
        .fold(0.0, f64::max);
    (c[0], worst)
}

fn surface(image: &Image, revs: usize) -> Surface {
    let (lasers, bins) = (image.lasers, image.bins);
    let m = means(image, revs, |c| c.0);
    let mut all = Vec::new();
    let mut mean_res = vec![f64::NAN; lasers * bins];
    let (mut mean_sq, mut within, mut cells) = (0.0f64, 0.0f64, 0usize);
    let mut window = Vec::with_capacity(2 * WINDOW as usize);
    for laser in 0..lasers {
        let row = &m[laser * bins..(laser + 1) * bins];
        for bin in 0..bins {
            let at = |d: isize| row[(bin as isize + d).rem_euclid(bins as isize) as usize];
            if at(0).is_nan() {
                continue;
            }
            window.clear();
            window.extend(
                (-WINDOW..=WINDOW)
                    .filter(|&d| d != 0)
                    .map(|d| (d as f64, f64::from(at(d)))),
            );
            if window.iter().any(|w| w.1.is_nan()) {
                continue;
            }
            let (line, worst) = quadratic(&window);
            // (A NaN fit is not smooth either.)
            let smooth = worst < SMOOTH_M && (f64::from(at(0)) - line).abs() <= 2.0 * SMOOTH_M;
            if !smooth {
                continue;
            }
            let r: Vec<f64> = (0..revs)
                .filter_map(|k| image.at(k, laser, bin).map(|x| f64::from(x.0) - line))
                .collect();
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            mean_res[laser * bins + bin] = mean;
            mean_sq += mean * mean;
            within += std_dev(&r).powi(2) / r.len() as f64;
            cells += 1;
            all.extend(r);
        }
    }
    if cells < 10 {
        return Surface {
            cells,
            p95: 0.0,
            repeating: 0.0,
            neighbours: 0.0,
        };
    }
    let total = all.iter().map(|x| x * x).sum::<f64>() / all.len() as f64;
    let repeating = ((mean_sq - within) / cells as f64 / total).clamp(0.0, 1.0);
    let mut abs: Vec<f64> = all.iter().map(|x| x.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let p95 = abs[(abs.len() * 95 / 100).min(abs.len() - 1)];
    let pairs: Vec<(f64, f64)> = (0..lasers)
        .flat_map(|l| (0..bins).map(move |b| (l, b)))
        .filter_map(|(l, b)| {
            let (x, y) = (mean_res[l * bins + b], mean_res[l * bins + (b + 1) % bins]);
            (!x.is_nan() && !y.is_nan()).then_some((x, y))
        })
        .collect();
    Surface {
        cells,
        p95,
        repeating,
        neighbours: correlation(&pairs),
    }
}

/// Pearson correlation of `pairs` (0 with fewer than three).
fn correlation(pairs: &[(f64, f64)]) -> f64 {
    if pairs.len() < 3 {
        return 0.0;
    }
    let n = pairs.len() as f64;
    let (mx, my) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for &(x, y) in pairs {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    if sxx == 0.0 || syy == 0.0 {
        return 0.0;
    }
    sxy / (sxx * syy).sqrt()
}

/// The per-laser bias on vertical surfaces, and the spread along the azimuth of what is
/// left after it (robust: 1.4826 × the median absolute deviation), metres.
fn laser_bias(image: &Image, revs: usize) -> (Option<f64>, Option<f64>) {
    let (lasers, bins) = (image.lasers, image.bins);
    let h = means(image, revs, |c| c.2);
    let mut per_laser: Vec<Vec<f64>> = vec![Vec::new(); lasers];
    for bin in 0..bins {
        let present: Vec<(usize, f32)> = (0..lasers)
            .map(|l| (l, h[l * bins + bin]))
            .filter(|p| !p.1.is_nan())
            .collect();
        let mut v: Vec<f32> = present.iter().map(|p| p.1).collect();
        if v.len() < 4 {
            continue;
        }
        v.sort_by(f32::total_cmp);
        let mid = v[v.len() / 2];
        let wall: Vec<&(usize, f32)> = present
            .iter()
            .filter(|p| (p.1 - mid).abs() < 0.03)
            .collect();
        if wall.len() < 4 {
            continue;
        }
        for &&(l, d) in &wall {
            per_laser[l].push(f64::from(d - mid));
        }
    }
    let kept: Vec<Vec<f64>> = per_laser.into_iter().filter(|v| v.len() >= 20).collect();
    let medians: Vec<f64> = kept.iter().cloned().filter_map(median).collect();
    if medians.len() < 4 {
        return (None, None);
    }
    let deviations: Vec<f64> = kept
        .iter()
        .zip(&medians)
        .flat_map(|(v, m)| v.iter().map(move |x| (x - m).abs()))
        .collect();
    (
        Some(std_dev(&medians)),
        median(deviations).map(|m| 1.4826 * m),
    )
}

/// The depth edges' statistics.
struct Edges {
    edges: usize,
    mixed: f64,
    misses_at_edges: f64,
    misses_by_dark: f64,
}

fn edges(image: &Image, revs: usize) -> Edges {
    let (lasers, bins) = (image.lasers, image.bins);
    let (mut clean, mut mixed, mut isolated, mut at_edges, mut by_dark) = (0, 0, 0, 0, 0);
    let flat = |a: Option<(f32, u8, f32)>, b: Option<(f32, u8, f32)>| match (a, b) {
        (Some(a), Some(b)) => (a.0 - b.0).abs() < FLAT_M,
        _ => false,
    };
    for k in 0..revs {
        for laser in 0..lasers {
            let at = |b: usize| image.at(k, laser, b % bins);
            for b in 2..bins - 2 {
                let (l2, l, c, r, r2) = (at(b - 2), at(b - 1), at(b), at(b + 1), at(b + 2));
                // A step between b and b + 1, flat on both sides.
                if let (Some(x), Some(y)) = (c, r) {
                    if flat(l, c) && flat(r, r2) && (x.0 - y.0).abs() > EDGE_M {
                        clean += 1;
                    }
                }
                let (Some(lv), Some(rv)) = (l, r) else {
                    continue;
                };
                let (lo, hi) = (lv.0.min(rv.0), lv.0.max(rv.0));
                match c {
                    // A point between two flat sides of a step.
                    Some(cv) => {
                        if flat(l2, l)
                            && flat(r, r2)
                            && hi - lo > EDGE_M
                            && cv.0 > lo + MIXED_M
                            && cv.0 < hi - MIXED_M
                        {
                            mixed += 1;
                        }
                    }
                    None => {
                        isolated += 1;
                        if hi - lo > EDGE_M {
                            at_edges += 1;
                        }
                        if lv.1 < DARK || rv.1 < DARK {
                            by_dark += 1;
                        }
                    }
                }
            }
        }
    }
    let share = |n: usize, of: usize| n as f64 / of.max(1) as f64;
    Edges {
        edges: clean + mixed,
        mixed: share(mixed, clean + mixed),
        misses_at_edges: share(at_edges, isolated),
        misses_by_dark: share(by_dark, isolated),
    }
}

/// Laser 0's azimuth against its firing time, per revolution after a linear fit: the
/// residual's standard deviation and jitter, degrees (medians over the revolutions).
fn azimuth(whole: &[Vec<Return>]) -> (f64, f64) {
    let mut residual = Vec::new();
    let mut jitter = Vec::new();
    for scan in whole {
        let mut fired: Vec<(f64, f64)> = scan
            .iter()
            .filter(|r| r.laser == 0)
            .map(|r| (r.time_us, f64::from(r.azimuth)))
            .collect();
        fired.sort_by(|a, b| a.0.total_cmp(&b.0));
        fired.dedup_by(|a, b| a.0 == b.0);
        if fired.len() < 100 {
            continue;
        }
        // Unwrap the turn.
        let mut prev = fired[0].1;
        let mut turns = 0.0;
        for f in &mut fired {
            let d = f.1 - prev;
            if d > std::f64::consts::PI {
                turns -= std::f64::consts::TAU;
            } else if d < -std::f64::consts::PI {
                turns += std::f64::consts::TAU;
            }
            prev = f.1;
            f.1 += turns;
        }
        let n = fired.len() as f64;
        let (mt, ma) = (
            fired.iter().map(|f| f.0).sum::<f64>() / n,
            fired.iter().map(|f| f.1).sum::<f64>() / n,
        );
        let (mut stt, mut sta) = (0.0, 0.0);
        for f in &fired {
            stt += (f.0 - mt).powi(2);
            sta += (f.0 - mt) * (f.1 - ma);
        }
        let slope = sta / stt;
        let res: Vec<f64> = fired
            .iter()
            .map(|f| (f.1 - ma - slope * (f.0 - mt)).to_degrees())
            .collect();
        residual.push(std_dev(&res));
        let steps: Vec<f64> = res
            .windows(2)
            .map(|w| (w[1] - w[0]) / std::f64::consts::SQRT_2)
            .collect();
        jitter.push(std_dev(&steps));
    }
    (
        median(residual).unwrap_or(0.0),
        median(jitter).unwrap_or(0.0),
    )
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
