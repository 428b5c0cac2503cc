//! The swept free space of a scan: the cells its beams passed through before their first
//! return (see [`FreeSpaceParams`]).

use serde::{Deserialize, Serialize};

use super::scan::ScanInput;
use crate::cell_mass::CellMass;
use crate::error::FusionError;
use crate::grid::GridGeometry;
use crate::ground::Label;
use crate::mass::Mass;
use crate::rules::{Rules, Validate, MAX_SWEEP_M};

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
    /// Azimuth columns per revolution (default [`VLP16_COLUMNS`]).
    pub azimuth_bins: usize,
    /// Distance kept before the first obstacle return, metres (default 0.3).
    #[serde(alias = "margin")]
    pub margin_m: f64,
    /// Cells closer to the sensor than this are not swept, metres (default 1.0: the vehicle).
    #[serde(alias = "min_range")]
    pub min_range_m: f64,
    /// Cells farther than this are not swept, metres (default 40).
    #[serde(alias = "max_range")]
    pub max_range_m: f64,
}

impl Default for FreeSpaceParams {
    fn default() -> Self {
        FreeSpaceParams {
            mass: 0.5,
            azimuth_bins: VLP16_COLUMNS,
            margin_m: 0.3,
            min_range_m: 1.0,
            max_range_m: 40.0,
        }
    }
}

/// Firing cycles per turn of a VLP-16 at 10 Hz, ⌈1 / (10 Hz · 55.296 µs)⌉ = 1809: the
/// sweep's default columns, one per firing cycle. (The simulator's `lidar::Firing` is the
/// source; a test in dsgrid-eval, which sees both crates, checks that they agree.)
pub const VLP16_COLUMNS: usize = 1809;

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
    let max_range = params.max_range_m as f32;
    let margin = params.margin_m as f32;
    let extent: Vec<f32> = obstacle
        .iter()
        .zip(&ground)
        .map(|(&ob, &gr)| if ob.is_finite() { ob - margin } else { gr }.min(max_range))
        .collect();
    let reach = extent.iter().copied().fold(0.0f32, f32::max);
    if reach <= params.min_range_m as f32 {
        return;
    }
    let res = geometry.resolution;
    let (ox, oy) = (f64::from(o.x), f64::from(o.y));
    let r = f64::from(reach);
    let Some((cols, rows)) = geometry.cell_span(ox - r, oy - r, ox + r, oy + r) else {
        return;
    };
    let min2 = (params.min_range_m * params.min_range_m) as f32;
    let free = Mass::free(params.mass);
    for iy in rows {
        let dy = (geometry.origin_y + (iy as f64 + 0.5) * res - oy) as f32;
        for ix in cols.clone() {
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

/// Adds the swept free space of `free_space` (if any: a sensor model's setting) to the
/// point measurement `out`: cells with obstacle evidence keep it, free masses combine by
/// Dempster's rule.
pub(super) fn add_free_space(
    free_space: Option<&FreeSpaceParams>,
    scan: &ScanInput<'_>,
    geometry: &GridGeometry,
    out: &mut Vec<CellMass>,
) {
    let Some(fs) = free_space else {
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

/// The free-space sweep's settings (the pipeline's and the tracker's, one rule).
impl Validate for FreeSpaceParams {
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError> {
        let fs = self;
        r.open01(fs.mass, &format!("{field}.mass"))?;
        r.check(
            (1..=100_000).contains(&fs.azimuth_bins),
            &format!("{field}.azimuth_bins"),
            "a count in 1..=100000",
            fs.azimuth_bins as f64,
        )?;
        r.check(
            fs.margin_m >= 0.0 && fs.margin_m <= 10.0,
            &format!("{field}.margin_m"),
            "a distance in [0, 10] m",
            fs.margin_m,
        )?;
        r.check(
            fs.min_range_m >= 0.0 && fs.min_range_m <= MAX_SWEEP_M,
            &format!("{field}.min_range_m"),
            "a distance in [0, 200] m",
            fs.min_range_m,
        )?;
        r.check(
            fs.max_range_m > fs.min_range_m && fs.max_range_m <= MAX_SWEEP_M,
            &format!("{field}.max_range_m"),
            &format!(
                "a distance in (min_range_m = {}, 200] m",
                dsgrid_io::num::readable(fs.min_range_m)
            ),
            fs.max_range_m,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor_model::Vlp16Params;
    use crate::sensor_model::{SensorModel, Vlp16Model};
    use nalgebra::Point3;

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
        // The negative x axis is +π (as std's atan2(+0, x < 0)), not −π.
        assert_eq!(fast_atan2(0.0, -1.0), std::f32::consts::PI);
    }

    #[test]
    fn the_sweep_is_the_cells_in_front_of_each_columns_first_return() {
        // A reference written plainly (std atan2 in f64, every cell of the grid) on a grid
        // with an offset origin and a sensor away from it: obstacles at 6–9 m in some
        // columns, ground returns out to 11 m in the others.
        // Second: the sensor just above the grid's x axis with rows far below it, and
        // a longer min_range.
        let setups = [
            (-7.3, 4.1, Point3::new(6.2f32, 16.7, 1.8), 1.0),
            (-12.2, -9.9, Point3::new(0.4f32, 1.3, 1.8), 1.5),
        ];
        for (origin_x, origin_y, o, min_range) in setups {
            let g = GridGeometry {
                origin_x,
                origin_y,
                resolution: 0.1,
                width: 300,
                height: 280,
            };
            let (mut points, mut labels) = (Vec::new(), Vec::new());
            for k in 0..3600 {
                // Between the 0.4° column edges, so both references bin every return alike.
                let a = ((k as f32 + 0.5) * 0.1).to_radians();
                let (r, label) = match k % 360 {
                    0..=59 => (6.0 + (k % 7) as f32 * 0.5, Label::Obstacle),
                    60..=89 => (4.0, Label::Dropped),
                    _ => (11.0 - (k % 5) as f32 * 0.3, Label::Ground),
                };
                points.push(Point3::new(o.x + r * a.cos(), o.y + r * a.sin(), 0.0));
                labels.push(label);
            }
            // A ground return exactly on the sensor's negative x axis (azimuth π: the last
            // column, not one past it).
            points.push(Point3::new(o.x - 6.0, o.y, 0.0));
            labels.push(Label::Ground);
            let origins = [o];
            let scan = ScanInput {
                points: &points,
                labels: &labels,
                origins: &origins,
                ground_z: 0.0,
            };
            let params = FreeSpaceParams {
                azimuth_bins: 900,
                margin_m: 0.3,
                min_range_m: min_range,
                max_range_m: 10.0,
                mass: 0.4,
            };
            let mut swept = Vec::new();
            sweep_free_space(&params, &scan, &g, &mut swept);
            // Reference.
            let bins = params.azimuth_bins;
            let bin = |dx: f64, dy: f64| {
                let a = dy.atan2(dx) + std::f64::consts::PI;
                ((a * bins as f64 / std::f64::consts::TAU) as usize).min(bins - 1)
            };
            let (ox, oy) = (f64::from(o.x), f64::from(o.y));
            let mut obstacle = vec![f64::INFINITY; bins];
            let mut ground = vec![0.0f64; bins];
            for (p, l) in points.iter().zip(&labels) {
                let (dx, dy) = (f64::from(p.x) - ox, f64::from(p.y) - oy);
                let b = bin(dx, dy);
                match l {
                    Label::Obstacle => obstacle[b] = obstacle[b].min(dx.hypot(dy)),
                    Label::Ground => ground[b] = ground[b].max(dx.hypot(dy)),
                    Label::Dropped => {}
                }
            }
            let mut expected = Vec::new();
            for iy in 0..g.height {
                for ix in 0..g.width {
                    let dx = g.origin_x + (ix as f64 + 0.5) * 0.1 - ox;
                    let dy = g.origin_y + (iy as f64 + 0.5) * 0.1 - oy;
                    let d = dx.hypot(dy);
                    let b = bin(dx, dy);
                    let reach = if obstacle[b].is_finite() {
                        obstacle[b] - 0.3
                    } else {
                        ground[b]
                    }
                    .min(10.0);
                    if d >= min_range && d < reach {
                        expected.push((iy * g.width + ix) as u32);
                    }
                }
            }
            let got: Vec<u32> = swept.iter().map(|c| c.index).collect();
            assert!(swept.iter().all(|c| c.mass == Mass::free(0.4)));
            assert!(got.windows(2).all(|w| w[0] < w[1]));
            // Cells on a column boundary or at a reach within float rounding may differ.
            let missing = expected
                .iter()
                .filter(|i| got.binary_search(i).is_err())
                .count();
            let extra = got
                .iter()
                .filter(|i| expected.binary_search(i).is_err())
                .count();
            assert!(expected.len() > 20_000, "{}", expected.len());
            assert!(
                missing + extra < expected.len() / 500,
                "{missing} missing, {extra} extra of {}",
                expected.len()
            );
        }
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
        // A cell holding ground points inside the sweep combines both free masses; the
        // wall cell keeps its obstacle mass unchanged.
        let without = Vlp16Model {
            params: Vlp16Params::default(),
        };
        let mut points_only = Vec::new();
        without.measure(&scan, &g, &mut points_only);
        let wall = g.index_of(5.0, 0.05).unwrap() as u32;
        let only = |i: u32| points_only.iter().find(|c| c.index == i).unwrap().mass;
        assert_eq!(at(5.0, 0.05).unwrap(), only(wall));
        let ground_cell = g.index_of(-9.95, 0.05).unwrap() as u32;
        let (x, y) = g.center_of(
            ground_cell as usize % g.width,
            ground_cell as usize / g.width,
        );
        let combined = only(ground_cell).dempster(&Mass::free(0.5)).mass;
        assert!(only(ground_cell).free > 0.0 && is_free(x, y));
        assert_eq!(at(x, y).unwrap(), combined);
    }
}
