//! Sensor models: one labelled scan → sparse (cell, mass) measurements (SPEC §3.2–3.3).
//!
//! The grid knows nothing about sensors; a [`SensorModel`] turns a scan into evidence per
//! cell (thesis "Sensor Model Base", App. D). Cells are independent. Per cell and scan the
//! model counts ground points n_G and obstacle points n_O and assigns
//!
//! | case | m(O) | m(F) | m(Ω) |
//! |---|---|---|---|
//! | no points | 0 | 0 | 1 |
//! | ground only | 0 | 1 − α_MD^n_G | α_MD^n_G |
//! | obstacle (n_O > 0) | 1 − α_FA^n_O | 0 | α_FA^n_O |
//!
//! with the false-alarm rate α_FA and the missed-detection rate α_MD = 1 − A_beam / A_cell
//! of the beam footprint on the ground (Eq. 2.12–2.13), either averaged over 2–30 m
//! (`Mean`, what the thesis ran) or per ground point (`PerPoint`: m(F) = 1 − Π α_MD,i).
//! The [`FaultTolerant`] variant ([`fault_tolerant`]) spreads each point over the cells
//! around it with a Gaussian of the pose uncertainty (Eq. 2.14), giving fractional counts.

pub mod fault_tolerant;

pub use fault_tolerant::{
    erf, FaultTolerant, FaultTolerantParams, COUNT_CUTOFF, MAX_RANGE, OFFSETS, RANGE_BAND,
    STRIPE_CELLS,
};

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::cell_mass::CellMass;
use crate::grid::GridGeometry;
use crate::ground::Label;
use crate::mass::Mass;

/// One scan after ground separation, in the world frame.
#[derive(Debug, Clone, Copy)]
pub struct ScanInput<'a> {
    /// Points in the world frame.
    pub points: &'a [Point3<f32>],
    /// One label per point.
    pub labels: &'a [Label],
    /// Laser origin in the world frame: one per point, or a single one for the whole scan.
    pub origins: &'a [Point3<f32>],
    /// World z of the ground level (for the sensor height in α_MD).
    pub ground_z: f32,
}

impl ScanInput<'_> {
    fn origin(&self, i: usize) -> &Point3<f32> {
        if self.origins.len() == self.points.len() {
            &self.origins[i]
        } else {
            &self.origins[0]
        }
    }
}

/// Turns one scan into evidence for the cells it saw.
pub trait SensorModel: Send + Sync {
    /// Writes the measurement of `scan` on `geometry` into `out` (cleared first), one
    /// entry per cell with evidence, ordered by cell index. Points outside the grid are
    /// ignored.
    fn measure(&self, scan: &ScanInput<'_>, geometry: &GridGeometry, out: &mut Vec<CellMass>);
}

/// How α_MD enters the free mass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum AlphaMdMode {
    /// One α_MD, the mean of Eq. 2.12 over ground distances `from`–`to` metres (thesis:
    /// 2–30 m).
    Mean {
        /// Nearest ground distance in metres.
        from: f64,
        /// Farthest ground distance in metres.
        to: f64,
    },
    /// Each ground point with the α_MD of its own range.
    PerPoint,
}

/// Parameters of the VLP-16 sensor model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vlp16Params {
    /// False-alarm rate α_FA in (0, 1) (default 0.15 [2.2.2]).
    pub alpha_fa: f64,
    /// α_MD mode (default `Mean(from: 2, to: 30)`).
    pub alpha_md: AlphaMdMode,
    /// Beam divergence δ in degrees (default 0.17, VLP-16 data sheet).
    pub beam_divergence_deg: f64,
    /// Free space swept by the beams (default off, as in the thesis). See
    /// [`FreeSpaceParams`].
    pub free_space: Option<FreeSpaceParams>,
}

/// Free space between the sensor and its returns — an extension beyond the thesis, whose
/// model has free evidence only in the cells where ground points land (16 thin rings per
/// sensor; most of the ground in view stays unknown). The beams of one azimuth column pass
/// through the obstacle band (the sensor sits below its top) all the way to their first
/// obstacle return, or to the farthest ground return if the column hit no obstacle, so every
/// cell whose centre lies in that column closer than that distance (less a margin) is free.
/// Cells holding points keep the BPA of their counts; ground-only cells combine both free
/// masses. The dynamic tracker needs this dense free space: without it a particle with a
/// wrong velocity lands in an unmeasured cell and is never refuted, and K_App (which needs
/// prior free mass) fires only on the rings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FreeSpaceParams {
    /// m(F) given to a swept cell per scan, in (0, 1) (default 0.5).
    pub mass: f64,
    /// Azimuth columns per revolution (default 1800, the VLP-16's at 10 Hz).
    pub azimuth_bins: usize,
    /// Distance kept before the first obstacle return, metres (default 0.3).
    pub margin: f64,
    /// Cells closer to the sensor than this are not swept, metres (default 1.0: the vehicle).
    pub min_range: f64,
    /// Cells farther than this are not swept, metres (default 40).
    pub max_range: f64,
}

impl Default for FreeSpaceParams {
    fn default() -> Self {
        FreeSpaceParams {
            mass: 0.5,
            azimuth_bins: 1800,
            margin: 0.3,
            min_range: 1.0,
            max_range: 40.0,
        }
    }
}

/// atan2 to within 2e-5 rad (a minimax polynomial on [0, 1] plus octant folding): the free
/// space sweep evaluates it once per cell in range.
fn fast_atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (mn, mx) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if mx == 0.0 {
        return 0.0;
    }
    let a = mn / mx;
    let s = a * a;
    let mut r = a
        * (0.999_977_26
            + s * (-0.332_623_47
                + s * (0.193_543_46
                    + s * (-0.116_432_87 + s * (0.052_653_32 + s * -0.011_721_2)))));
    if ay > ax {
        r = std::f32::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = std::f32::consts::PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// Appends the free space swept by `scan` (see [`FreeSpaceParams`]) as `(cell, m(F))`
/// pairs into `out`, ordered by cell.
pub fn sweep_free_space(
    params: &FreeSpaceParams,
    scan: &ScanInput<'_>,
    geometry: &GridGeometry,
    out: &mut Vec<CellMass>,
) {
    out.clear();
    let Some(o) = scan.origins.first() else {
        return;
    };
    let bins = params.azimuth_bins.max(1);
    let per_rad = bins as f32 / std::f32::consts::TAU;
    let bin = |dx: f32, dy: f32| -> usize {
        let a = fast_atan2(dy, dx) + std::f32::consts::PI;
        ((a * per_rad) as usize).min(bins - 1)
    };
    let mut obstacle = vec![f32::INFINITY; bins];
    let mut ground = vec![0.0f32; bins];
    for (p, l) in scan.points.iter().zip(scan.labels) {
        let (dx, dy) = (p.x - o.x, p.y - o.y);
        let r = (dx * dx + dy * dy).sqrt();
        match l {
            Label::Obstacle => {
                let b = bin(dx, dy);
                obstacle[b] = obstacle[b].min(r);
            }
            Label::Ground => {
                let b = bin(dx, dy);
                ground[b] = ground[b].max(r);
            }
            Label::Dropped => {}
        }
    }
    let max_range = params.max_range as f32;
    let margin = params.margin as f32;
    let extent: Vec<f32> = obstacle
        .iter()
        .zip(&ground)
        .map(|(&ob, &gr)| if ob.is_finite() { ob - margin } else { gr }.min(max_range))
        .collect();
    let reach = extent.iter().copied().fold(0.0f32, f32::max);
    if reach <= params.min_range as f32 {
        return;
    }
    let res = geometry.resolution;
    let (ox, oy) = (f64::from(o.x), f64::from(o.y));
    let r = f64::from(reach);
    let ix0 = ((ox - r - geometry.origin_x) / res).floor().max(0.0) as usize;
    let iy0 = ((oy - r - geometry.origin_y) / res).floor().max(0.0) as usize;
    let ix1 = (((ox + r - geometry.origin_x) / res).ceil().max(0.0) as usize).min(geometry.width);
    let iy1 = (((oy + r - geometry.origin_y) / res).ceil().max(0.0) as usize).min(geometry.height);
    let min2 = (params.min_range * params.min_range) as f32;
    let free = Mass::free(params.mass);
    for iy in iy0..iy1 {
        let dy = (geometry.origin_y + (iy as f64 + 0.5) * res - oy) as f32;
        for ix in ix0..ix1 {
            let dx = (geometry.origin_x + (ix as f64 + 0.5) * res - ox) as f32;
            let d2 = dx * dx + dy * dy;
            if d2 < min2 || d2 >= reach * reach {
                continue;
            }
            let e = extent[bin(dx, dy)];
            if d2 < e * e && e > 0.0 {
                out.push(CellMass {
                    index: (iy * geometry.width + ix) as u32,
                    mass: free,
                });
            }
        }
    }
}

impl Default for Vlp16Params {
    fn default() -> Self {
        Vlp16Params {
            alpha_fa: 0.15,
            alpha_md: AlphaMdMode::Mean {
                from: 2.0,
                to: 30.0,
            },
            beam_divergence_deg: 0.17,
            free_space: None,
        }
    }
}

/// Missed-detection rate α_MD = 1 − A_beam(l) / A_cell (Eq. 2.12–2.13) for a beam of range
/// `l` from a laser `h` above the ground, clamped to [0, 1].
///
/// A_beam = π a b with a = ½ l (sin(φ + δ) − sin(φ − δ)), b = l sin δ, φ = arccos(h / l).
pub fn alpha_md(l: f64, h: f64, delta_deg: f64, cell_area: f64) -> f64 {
    let delta = delta_deg.to_radians();
    let phi = (h / l).clamp(-1.0, 1.0).acos();
    let a = 0.5 * l * ((phi + delta).sin() - (phi - delta).sin());
    let b = l * delta.sin();
    (1.0 - std::f64::consts::PI * a * b / cell_area).clamp(0.0, 1.0)
}

/// Mean of [`alpha_md`] over ground distances `from`–`to` (0.1 m steps).
pub fn mean_alpha_md(from: f64, to: f64, h: f64, delta_deg: f64, cell_area: f64) -> f64 {
    let n = ((to - from) / 0.1).round().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let d = from + (to - from) * k as f64 / n as f64;
            alpha_md((d * d + h * h).sqrt(), h, delta_deg, cell_area)
        })
        .sum::<f64>()
        / (n + 1) as f64
}

/// Fractional evidence counts of one cell.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counts {
    /// Ground points n_G.
    pub ground: f64,
    /// Obstacle points n_O.
    pub obstacle: f64,
    /// Σ n_G,i · ln α_MD,i over the ground points (per-point mode).
    pub ln_alpha_md: f64,
}

impl Vlp16Params {
    /// The BPA of one cell's counts (the table of SPEC §3.2); `mean_ln_alpha_md` is ln α_MD
    /// in `Mean` mode.
    pub fn bpa(&self, c: &Counts, mean_ln_alpha_md: f64) -> Mass {
        if c.obstacle > 0.0 {
            Mass::occupied(1.0 - self.alpha_fa.powf(c.obstacle))
        } else if c.ground > 0.0 {
            let ln_alpha = match self.alpha_md {
                AlphaMdMode::Mean { .. } => c.ground * mean_ln_alpha_md,
                AlphaMdMode::PerPoint => c.ln_alpha_md,
            };
            Mass::free(1.0 - ln_alpha.exp())
        } else {
            Mass::VACUOUS
        }
    }
}

/// Collects point contributions `(cell, counts)` and reduces them per cell into masses.
fn reduce(
    params: &Vlp16Params,
    contributions: &mut [(u32, Counts)],
    mean_ln_alpha_md: f64,
    out: &mut Vec<CellMass>,
) {
    contributions.sort_unstable_by_key(|c| c.0);
    out.clear();
    let mut i = 0;
    while i < contributions.len() {
        let cell = contributions[i].0;
        let mut acc = Counts::default();
        while i < contributions.len() && contributions[i].0 == cell {
            let c = &contributions[i].1;
            acc.ground += c.ground;
            acc.obstacle += c.obstacle;
            acc.ln_alpha_md += c.ln_alpha_md;
            i += 1;
        }
        let mass = params.bpa(&acc, mean_ln_alpha_md);
        if !mass.is_vacuous() {
            out.push(CellMass { index: cell, mass });
        }
    }
}

/// Sensor height above the ground of a scan (from its first origin); `None` for a scan
/// without origins, which has no points either.
fn scan_height(scan: &ScanInput<'_>) -> Option<f64> {
    scan.origins
        .first()
        .map(|o| f64::from(o.z - scan.ground_z).max(0.01))
}

/// Contribution of point `i` with weight `w`.
fn point_counts(
    params: &Vlp16Params,
    scan: &ScanInput<'_>,
    i: usize,
    w: f64,
    cell_area: f64,
) -> Option<Counts> {
    match scan.labels[i] {
        Label::Obstacle => Some(Counts {
            obstacle: w,
            ..Counts::default()
        }),
        Label::Ground => {
            let ln_alpha_md = if matches!(params.alpha_md, AlphaMdMode::PerPoint) {
                let o = scan.origin(i);
                let l = f64::from((scan.points[i] - o).norm());
                let h = f64::from(o.z - scan.ground_z).max(0.01);
                w * alpha_md(l, h, params.beam_divergence_deg, cell_area)
                    .max(1e-12)
                    .ln()
            } else {
                0.0
            };
            Some(Counts {
                ground: w,
                ln_alpha_md,
                ..Counts::default()
            })
        }
        Label::Dropped => None,
    }
}

fn mean_ln(params: &Vlp16Params, scan: &ScanInput<'_>, geometry: &GridGeometry) -> f64 {
    match params.alpha_md {
        AlphaMdMode::Mean { from, to } => {
            let Some(h) = scan_height(scan) else {
                return 0.0; // no origin, no points: α_MD is never used
            };
            let a = mean_alpha_md(
                from,
                to,
                h,
                params.beam_divergence_deg,
                geometry.cell_area(),
            );
            a.max(1e-12).ln()
        }
        AlphaMdMode::PerPoint => 0.0,
    }
}

/// The VLP-16 model of SPEC §3.2.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vlp16Model {
    /// Parameters.
    pub params: Vlp16Params,
}

impl SensorModel for Vlp16Model {
    fn measure(&self, scan: &ScanInput<'_>, geometry: &GridGeometry, out: &mut Vec<CellMass>) {
        let area = geometry.cell_area();
        let mut contributions: Vec<(u32, Counts)> = Vec::with_capacity(scan.points.len());
        for (i, p) in scan.points.iter().enumerate() {
            let Some(cell) = geometry.index_of(f64::from(p.x), f64::from(p.y)) else {
                continue;
            };
            if let Some(c) = point_counts(&self.params, scan, i, 1.0, area) {
                contributions.push((cell as u32, c));
            }
        }
        reduce(
            &self.params,
            &mut contributions,
            mean_ln(&self.params, scan, geometry),
            out,
        );
        add_free_space(&self.params, scan, geometry, out);
    }
}

/// Adds the swept free space of `params.free_space` (if any) to the point measurement
/// `out`: cells with obstacle evidence keep it, free masses combine by Dempster's rule.
fn add_free_space(
    params: &Vlp16Params,
    scan: &ScanInput<'_>,
    geometry: &GridGeometry,
    out: &mut Vec<CellMass>,
) {
    let Some(fs) = &params.free_space else {
        return;
    };
    let mut free = Vec::new();
    sweep_free_space(fs, scan, geometry, &mut free);
    let points = std::mem::take(out);
    crate::cell_mass::merge_by_cell(
        &points,
        &free,
        |p, f| {
            if p.occupied == 0.0 {
                p.dempster(&f).mass
            } else {
                p
            }
        },
        out,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_matches_std() {
        let mut worst = 0.0f32;
        for k in 0..10_000 {
            let a = k as f32 * 0.000_628_3;
            for r in [0.01f32, 1.0, 37.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                for (yy, xx) in [(y, x), (-y, x), (y, -x), (-y, -x)] {
                    // Compared modulo 2π: ±0 on the negative x axis may give ±π.
                    let d = (fast_atan2(yy, xx) - yy.atan2(xx)).abs();
                    worst = worst.max(d.min((d - std::f32::consts::TAU).abs()));
                }
            }
        }
        assert!(worst < 2e-5, "{worst}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
    }

    #[test]
    fn free_space_is_swept_up_to_the_first_obstacle_and_not_behind_it() {
        // Sensor at (0, 0, 1.9); ground points every 0.5° out to 10 m; a wall at x = 5 m
        // covering azimuths within ±10°.
        let g = GridGeometry {
            origin_x: -15.0,
            origin_y: -15.0,
            resolution: 0.1,
            width: 300,
            height: 300,
        };
        let mut points = Vec::new();
        let mut labels = Vec::new();
        for k in 0..720 {
            let a = (k as f32 * 0.5).to_radians();
            if a.cos() > 0.0 && a.tan().abs() < 10f32.to_radians().tan() {
                points.push(Point3::new(5.0, 5.0 * a.tan(), 0.5));
                labels.push(Label::Obstacle);
            } else {
                points.push(Point3::new(10.0 * a.cos(), 10.0 * a.sin(), 0.0));
                labels.push(Label::Ground);
            }
        }
        let origins = [Point3::new(0.0f32, 0.0, 1.9)];
        let scan = ScanInput {
            points: &points,
            labels: &labels,
            origins: &origins,
            ground_z: 0.0,
        };
        let params = FreeSpaceParams {
            azimuth_bins: 720,
            ..Default::default()
        };
        let mut free = Vec::new();
        sweep_free_space(&params, &scan, &g, &mut free);
        let is_free = |x: f64, y: f64| {
            let i = g.index_of(x, y).unwrap() as u32;
            free.binary_search_by_key(&i, |c| c.index).is_ok()
        };
        assert!(
            is_free(3.0, 0.05) && is_free(4.55, 0.05),
            "in front of the wall"
        );
        assert!(
            !is_free(4.85, 0.05) && !is_free(5.05, 0.05) && !is_free(7.0, 0.05),
            "wall and behind it"
        );
        assert!(
            is_free(-7.0, 0.05) && is_free(0.05, 9.5),
            "open ground up to the returns"
        );
        assert!(
            !is_free(0.0, 10.5) && !is_free(0.35, 0.05),
            "beyond the returns, inside min_range"
        );
        assert!(free.windows(2).all(|w| w[0].index < w[1].index));
        // In the model: the wall cell keeps its obstacle mass, open cells become free.
        let model = Vlp16Model {
            params: Vlp16Params {
                free_space: Some(params),
                ..Default::default()
            },
        };
        let mut out = Vec::new();
        model.measure(&scan, &g, &mut out);
        let at = |x: f64, y: f64| {
            let i = g.index_of(x, y).unwrap() as u32;
            out.iter().find(|c| c.index == i).map(|c| c.mass)
        };
        assert!(at(5.0, 0.05).unwrap().occupied > 0.8);
        assert!((at(3.0, 0.05).unwrap().free - 0.5).abs() < 1e-12);
        assert!(out.windows(2).all(|w| w[0].index < w[1].index));
    }

    #[test]
    fn alpha_md_at_hand_computed_points() {
        // a(l) = ½ l · 2 cos φ sin δ = h sin δ, b = l sin δ ⇒ A = π h l sin²δ.
        // h = 1.9 m, δ = 0.17°, sin δ = 2.967_06e-3, A_cell = 0.01 m².
        // l = 10 m: A = π·1.9·10·8.8035e-6 = 5.2547e-4 ⇒ α = 0.947453.
        let a10 = alpha_md(10.0, 1.9, 0.17, 0.01);
        assert!((a10 - 0.947453).abs() < 1e-5, "{a10}");
        // l = 50 m: A = 2.62735e-3 ⇒ α = 0.737265 (below the thesis's 85 %, see SPEC).
        let a50 = alpha_md(50.0, 1.9, 0.17, 0.01);
        assert!((a50 - 0.737265).abs() < 1e-5, "{a50}");
        // Straight down (l = h, φ = 0) the footprint is the circle of radius h sin δ.
        let s = 0.17f64.to_radians().sin();
        assert!(
            (alpha_md(1.9, 1.9, 0.17, 0.01)
                - (1.0 - std::f64::consts::PI * 1.9 * 1.9 * s * s / 0.01))
                .abs()
                < 1e-12
        );
        let mean = mean_alpha_md(2.0, 30.0, 1.9, 0.17, 0.01);
        assert!(mean > alpha_md(30.0, 1.9, 0.17, 0.01) && mean < alpha_md(2.0, 1.9, 0.17, 0.01));
    }

    #[test]
    fn bpa_table_for_given_counts() {
        let p = Vlp16Params::default();
        let ln_a = 0.9f64.ln();
        let bpa = |g: f64, o: f64| {
            p.bpa(
                &Counts {
                    ground: g,
                    obstacle: o,
                    ln_alpha_md: 0.0,
                },
                ln_a,
            )
        };
        assert_eq!(bpa(0.0, 0.0), Mass::VACUOUS);
        // Ground only, 3 points: m(F) = 1 − 0.9³ = 0.271.
        let m = bpa(3.0, 0.0);
        assert!((m.free - 0.271).abs() < 1e-12 && m.occupied == 0.0);
        // Obstacle, 2 points: m(O) = 1 − 0.15² = 0.9775.
        let m = bpa(0.0, 2.0);
        assert!((m.occupied - 0.9775).abs() < 1e-12 && m.free == 0.0);
        // Both: conservative, counts as obstacle (case 4).
        assert_eq!(bpa(5.0, 1.0), Mass::occupied(0.85));
        // Per-point mode multiplies the points' own α.
        let pp = Vlp16Params {
            alpha_md: AlphaMdMode::PerPoint,
            ..p
        };
        let ln = 0.9f64.ln() + 0.8f64.ln();
        let m = pp.bpa(
            &Counts {
                ground: 2.0,
                obstacle: 0.0,
                ln_alpha_md: ln,
            },
            0.0,
        );
        assert!((m.free - (1.0 - 0.72)).abs() < 1e-12);
    }

    #[test]
    fn model_counts_points_per_cell() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 1.0,
            width: 4,
            height: 4,
        };
        let pts = [
            Point3::new(0.5f32, 0.5, 0.0),
            Point3::new(0.6, 0.4, 0.0),
            Point3::new(2.5, 2.5, 0.5),
            Point3::new(9.0, 9.0, 0.0), // outside
        ];
        let labels = [Label::Ground, Label::Ground, Label::Obstacle, Label::Ground];
        let origin = [Point3::new(0.0f32, 0.0, 1.9)];
        let scan = ScanInput {
            points: &pts,
            labels: &labels,
            origins: &origin,
            ground_z: 0.0,
        };
        let mut out = Vec::new();
        let model = Vlp16Model::default();
        model.measure(&scan, &g, &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].index, 0);
        let a = mean_alpha_md(2.0, 30.0, 1.9, 0.17, 1.0);
        assert!((out[0].mass.free - (1.0 - a * a)).abs() < 1e-9);
        assert_eq!(out[1].index, 2 * 4 + 2);
        assert!((out[1].mass.occupied - 0.85).abs() < 1e-12);
    }
}
