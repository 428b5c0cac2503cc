//! The VLP-16 count model (METHOD.md §3.2, thesis Eq. 2.12–2.13): per cell and scan the ground
//! points n_G and obstacle points n_O, turned into a mass by the BPA table of the module
//! above, with α_MD from the beam footprint on the ground.

use serde::{Deserialize, Serialize};

use super::free_space::FreeSpaceParams;
use super::scan::{ScanInput, SensorModel};
use crate::cell_mass::CellMass;
use crate::error::FusionError;
use crate::grid::GridGeometry;
use crate::ground::Label;
use crate::mass::Mass;
use crate::rules::{Rules, Validate};

/// Range up to which σ(r) grows (the VLP-16's maximum range), metres; farther points use
/// σ(100 m).
pub const MAX_RANGE: f64 = 100.0;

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
    /// The BPA of one cell's counts (the table of METHOD.md §3.2); `mean_ln_alpha_md` is ln α_MD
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
pub(super) fn reduce(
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
pub(super) fn point_counts(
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

pub(super) fn mean_ln(params: &Vlp16Params, scan: &ScanInput<'_>, geometry: &GridGeometry) -> f64 {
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

/// The VLP-16 model of METHOD.md §3.2.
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
        super::free_space::add_free_space(self.params.free_space.as_ref(), scan, geometry, out);
    }
}

impl Validate for Vlp16Params {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let m = self;
        r.open01(m.alpha_fa, &format!("{field}.alpha_fa"))?;
        r.check(
            m.beam_divergence_deg > 0.0 && m.beam_divergence_deg < 10.0,
            &format!("{field}.beam_divergence_deg"),
            "an angle in (0, 10)°",
            m.beam_divergence_deg,
        )?;
        if let AlphaMdMode::Mean { from, to } = m.alpha_md {
            r.check(
                (0.0..=MAX_RANGE).contains(&from),
                &format!("{field}.alpha_md.from"),
                "a distance in [0, 100] m",
                from,
            )?;
            r.check(
                to > from && to <= MAX_RANGE,
                &format!("{field}.alpha_md.to"),
                &format!("a distance in (from = {from}, 100] m"),
                to,
            )?;
        }
        if let Some(fs) = &m.free_space {
            r.component(fs, &format!("{field}.free_space"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn alpha_md_at_hand_computed_points() {
        // a(l) = ½ l · 2 cos φ sin δ = h sin δ, b = l sin δ ⇒ A = π h l sin²δ.
        // h = 1.9 m, δ = 0.17°, sin δ = 2.967_06e-3, A_cell = 0.01 m².
        // l = 10 m: A = π·1.9·10·8.8035e-6 = 5.2547e-4 ⇒ α = 0.947453.
        let a10 = alpha_md(10.0, 1.9, 0.17, 0.01);
        assert!((a10 - 0.947453).abs() < 1e-5, "{a10}");
        // l = 50 m: A = 2.62735e-3 ⇒ α = 0.737265 (below the thesis's 85 %, see METHOD.md §3.2).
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
    fn mean_alpha_md_averages_the_footprint_rate_over_ground_distances() {
        // The mean over ground distances 2, 2.1, …, 30 m of α_MD at the beam range
        // √(d² + h²), summed here term by term.
        let (h, delta, area) = (1.9, 0.17, 0.01);
        let terms: Vec<f64> = (0..=280)
            .map(|k| {
                let d = 2.0 + 0.1 * f64::from(k);
                alpha_md((d * d + h * h).sqrt(), h, delta, area)
            })
            .collect();
        let reference = terms.iter().sum::<f64>() / terms.len() as f64;
        let mean = mean_alpha_md(2.0, 30.0, h, delta, area);
        assert!((mean - reference).abs() < 1e-12, "{mean} vs {reference}");
        // The rate falls with distance, so the mean lies between its ends.
        assert!(mean < terms[0] && mean > terms[280]);
        // Another span: 5–6 m in 10 steps.
        let five: f64 = (0..=10)
            .map(|k| {
                let d = 5.0 + 0.1 * f64::from(k);
                alpha_md((d * d + h * h).sqrt(), h, delta, area)
            })
            .sum::<f64>()
            / 11.0;
        assert!((mean_alpha_md(5.0, 6.0, h, delta, area) - five).abs() < 1e-12);
        // A single distance: that distance's rate.
        let one = alpha_md((16.0f64 + h * h).sqrt(), h, delta, area);
        assert!((mean_alpha_md(4.0, 4.0, h, delta, area) - one).abs() < 1e-12);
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

    /// The sensor's height is its origin above the scan's ground level, not above z = 0:
    /// with the ground at z = −1.5 and the laser at 0.4, α_MD is the 1.9 m one. Per point,
    /// a cell's ground points multiply their own α_MD (the counts add up per cell).
    #[test]
    fn alpha_md_uses_the_height_above_the_ground_and_multiplies_per_point() {
        let g = GridGeometry {
            origin_x: -10.0,
            origin_y: -10.0,
            resolution: 0.5,
            width: 40,
            height: 40,
        };
        let origin = [Point3::new(1.0f32, 2.0, 0.4)];
        // Two ground points in one cell at 5.3 and 5.45 m ground distance, one alone.
        let pts = [
            Point3::new(6.3f32, 2.1, -1.5),
            Point3::new(6.45, 2.2, -1.5),
            Point3::new(1.1, -4.9, -1.5),
        ];
        let labels = [Label::Ground; 3];
        let scan = ScanInput {
            points: &pts,
            labels: &labels,
            origins: &origin,
            ground_z: -1.5,
        };
        let area = 0.25;
        let mut out = Vec::new();
        Vlp16Model::default().measure(&scan, &g, &mut out);
        assert_eq!(out.len(), 2);
        let a = mean_alpha_md(2.0, 30.0, 1.9, 0.17, area);
        let pair = g.index_of(6.35, 2.15).unwrap() as u32;
        let m = out.iter().find(|c| c.index == pair).unwrap().mass;
        assert!((m.free - (1.0 - a * a)).abs() < 1e-9, "{m:?} vs α {a}");
        let per_point = Vlp16Model {
            params: Vlp16Params {
                alpha_md: AlphaMdMode::PerPoint,
                ..Vlp16Params::default()
            },
        };
        per_point.measure(&scan, &g, &mut out);
        let alpha = |p: &Point3<f32>| {
            let l = f64::from((p - origin[0]).norm());
            alpha_md(l, 1.9, 0.17, area)
        };
        let m = out.iter().find(|c| c.index == pair).unwrap().mass;
        let expected = 1.0 - alpha(&pts[0]) * alpha(&pts[1]);
        assert!((m.free - expected).abs() < 1e-6, "{m:?} vs {expected}");
        let lone = g.index_of(1.1, -4.9).unwrap() as u32;
        let m = out.iter().find(|c| c.index == lone).unwrap().mass;
        assert!((m.free - (1.0 - alpha(&pts[2]))).abs() < 1e-6, "{m:?}");
    }
}
