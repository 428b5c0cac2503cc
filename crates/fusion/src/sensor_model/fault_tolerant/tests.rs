//! Tests of the fault-tolerant model: the exact kernel against quadrature, the fast path
//! against the exact kernel, edges, determinism.

use super::spread::slot;
use super::table::{offset, AxisKernel};
use super::*;
use crate::ground::Label;
use crate::math::erf;
use crate::sensor_model::vlp16::{mean_ln, point_counts};
use crate::sensor_model::Counts;
use crate::sensor_model::{AlphaMdMode, ScanInput, SensorModel, Vlp16Params, MAX_RANGE};
use nalgebra::Point3;

fn grid() -> GridGeometry {
    GridGeometry {
        origin_x: -5.0,
        origin_y: -5.0,
        resolution: 0.1,
        width: 100,
        height: 100,
    }
}

/// A 1-D grid: one row of 50 cells of 0.1 m.
fn line() -> GridGeometry {
    GridGeometry {
        origin_x: 0.0,
        origin_y: -0.05,
        resolution: 0.1,
        width: 50,
        height: 1,
    }
}

#[test]
fn exact_kernel_conserves_the_point_count() {
    let g = grid();
    let ft = FaultTolerant::default();
    let mut k = Vec::new();
    ft.kernel(&g, 0.123, -0.456, 0.25, &mut k);
    let total: f64 = k.iter().map(|c| c.1).sum();
    assert!((total - 1.0).abs() < 1e-9, "{total}");
    // A disc of 3σ = 0.75 m radius: about π · 7.5² ≈ 177 cells, peak at the point's cell.
    assert!(k.len() >= 165 && k.len() <= 190, "{}", k.len());
    let peak = k.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert_eq!(peak.0 as usize, g.index_of(0.123, -0.456).unwrap());
    // Near the edge, the part past the grid is lost.
    ft.kernel(&g, -4.98, 0.0, 0.25, &mut k);
    let total: f64 = k.iter().map(|c| c.1).sum();
    assert!(total > 0.4 && total < 0.6, "{total}");
    // 1-D grid.
    let line = line();
    ft.kernel(&line, 2.5, 0.0, 0.25, &mut k);
    assert!((k.iter().map(|c| c.1).sum::<f64>() - 1.0).abs() < 1e-9);
    assert!((erf(0.5) - 0.520_499_877_8).abs() < 2e-7);
    assert!((erf(-0.5) + 0.520_499_877_8).abs() < 2e-7);
}

#[test]
fn bpa_is_the_dempster_combination_of_both_supports() {
    let ft = FaultTolerant::default();
    let ln_md = 0.9f64.ln();
    let counts = |o: f64, gr: f64| Counts {
        obstacle: o,
        ground: gr,
        ln_alpha_md: 0.0,
    };
    // n_O = 0.5, n_G = 2: o = 1 − 0.15^0.5, f = 1 − 0.81, K = o·f.
    let o = 1.0 - 0.15f64.sqrt();
    let f = 1.0 - 0.81;
    let k = o * f;
    let m = ft.bpa(&counts(0.5, 2.0), ln_md);
    assert!(
        (m.occupied - o * (1.0 - f) / (1.0 - k)).abs() < 1e-12,
        "{m:?}"
    );
    assert!((m.free - f * (1.0 - o) / (1.0 - k)).abs() < 1e-12, "{m:?}");
    assert!((m.unknown - (1.0 - o) * (1.0 - f) / (1.0 - k)).abs() < 1e-12);
    // Integer counts with both kinds are not case 4: the ground evidence stays.
    let m = ft.bpa(&counts(1.0, 5.0), ln_md);
    assert!(m.free > 0.0 && m.occupied < 0.85, "{m:?}");
    // One kind alone is the plain model's BPA.
    let m = ft.bpa(&counts(2.0, 0.0), ln_md);
    assert!((m.occupied - 0.9775).abs() < 1e-12 && m.free == 0.0);
    let m = ft.bpa(&counts(0.0, 3.0), ln_md);
    assert!((m.free - 0.271).abs() < 1e-12 && m.occupied == 0.0);
    // Below the cut-off: no measurement; one count above it is enough.
    let (below, above) = (0.9 * COUNT_CUTOFF, 1.1 * COUNT_CUTOFF);
    assert!(ft.bpa(&counts(below, below), ln_md).is_vacuous());
    assert!(!ft.bpa(&counts(0.0, above), ln_md).is_vacuous());
    assert!(!ft.bpa(&counts(above, 0.0), ln_md).is_vacuous());
    assert!(!ft.bpa(&counts(COUNT_CUTOFF, 0.0), ln_md).is_vacuous());
    assert!(!ft.bpa(&counts(0.0, COUNT_CUTOFF), ln_md).is_vacuous());
    // Saturated supports on both sides: defined, equal, no NaN.
    let m = ft.bpa(&counts(1e4, 1e4), ln_md);
    assert!(
        m.occupied.is_finite() && (m.occupied - m.free).abs() < 1e-6,
        "{m:?}"
    );
    // Per-point mode takes the accumulated ln α.
    let pp = FaultTolerant {
        params: FaultTolerantParams::default(),
        model: Vlp16Params {
            alpha_md: AlphaMdMode::PerPoint,
            ..Vlp16Params::default()
        },
    };
    let m = pp.bpa(
        &Counts {
            obstacle: 0.0,
            ground: 2.0,
            ln_alpha_md: 0.72f64.ln(),
        },
        0.0,
    );
    assert!((m.free - 0.28).abs() < 1e-12);
}

#[test]
fn sigma_grows_with_range_by_the_heading_error() {
    let p = FaultTolerantParams {
        sigma: 0.1,
        heading_sigma_deg: 0.5,
        ..Default::default()
    };
    let t = 40.0 * 0.5f64.to_radians();
    assert!((p.sigma_at(40.0) - (0.01 + t * t).sqrt()).abs() < 1e-12);
    assert_eq!(p.sigma_at(0.0), 0.1);
    assert_eq!(p.sigma_at(500.0), p.sigma_at(MAX_RANGE));
    assert_eq!(FaultTolerantParams::default().sigma_at(80.0), 0.1);
}

/// The reference: exact kernels, counts summed per cell, the same BPA.
fn reference(ft: &FaultTolerant, scan: &ScanInput<'_>, g: &GridGeometry) -> Vec<CellMass> {
    let mut acc = std::collections::BTreeMap::<u32, Counts>::new();
    let mut k = Vec::new();
    for (i, p) in scan.points.iter().enumerate() {
        let Some(unit) = point_counts(&ft.model, scan, i, 1.0, g.cell_area()) else {
            continue;
        };
        let o = scan.origin(i);
        let r = f64::from((p.x - o.x).hypot(p.y - o.y));
        let sigma = if ft.params.heading_sigma_deg > 0.0 {
            ft.params
                .sigma_at(((r / RANGE_BAND).floor() + 0.5) * RANGE_BAND)
        } else {
            ft.params.sigma
        };
        ft.kernel(g, f64::from(p.x), f64::from(p.y), sigma, &mut k);
        for &(cell, w) in &k {
            let c = acc.entry(cell).or_default();
            c.obstacle += unit.obstacle * w;
            c.ground += unit.ground * w;
            c.ln_alpha_md += unit.ln_alpha_md * w;
        }
    }
    let mean = mean_ln(&ft.model, scan, g);
    acc.into_iter()
        .map(|(index, c)| CellMass {
            index,
            mass: ft.bpa(&c, mean),
        })
        .filter(|c| !c.mass.is_vacuous())
        .collect()
}

fn scene() -> (Vec<Point3<f32>>, Vec<Label>) {
    // Ground in a fan, a wall at x = 3 m, points just outside the grid's edges, one
    // far outside, one dropped.
    let mut points = Vec::new();
    let mut labels = Vec::new();
    for k in 0..400 {
        let a = k as f32 * 0.0157;
        let r = 1.0 + (k % 37) as f32 * 0.11;
        points.push(Point3::new(r * a.cos(), r * a.sin(), 0.0));
        labels.push(Label::Ground);
    }
    for k in 0..60 {
        points.push(Point3::new(
            3.0,
            -1.0 + 0.033 * k as f32,
            0.4 + (k % 5) as f32 * 0.3,
        ));
        labels.push(Label::Obstacle);
    }
    // A dense ground patch (as near a ring): many points per cell, free evidence.
    for k in 0..900 {
        points.push(Point3::new(
            -2.0 + (k % 30) as f32 * 0.02,
            -3.0 + (k / 30) as f32 * 0.02,
            0.0,
        ));
        labels.push(Label::Ground);
    }
    for p in [
        (-5.1f32, 0.0f32),
        (4.95, 4.95),
        (0.0, -5.05),
        (40.0, 0.0),
        (f32::NAN, 0.0),
        (0.0, f32::INFINITY),
        (-3.0e38, 1.0),
    ] {
        points.push(Point3::new(p.0, p.1, 0.5));
        labels.push(Label::Obstacle);
    }
    points.push(Point3::new(1.0, 1.0, 3.0));
    labels.push(Label::Dropped);
    (points, labels)
}

fn assert_matches(fast: &[CellMass], slow: &[CellMass], sigma: f64) {
    assert!(fast.windows(2).all(|w| w[0].index < w[1].index));
    // The tabulated offsets move a point by δ ≤ res/128 = 0.8 mm, which changes a
    // cell's weight by up to about δ/σ of the peak (masses agree to ~5e-4/σ) and may
    // move a cell at the disc's edge in or out, which changes the normalisation of the
    // point's ~π(3σ/res)² cells by about 1 % of the peak, (res/σ)²/(2π) · 1 %.
    let tol = 5e-4 / sigma + 0.01 * (0.1 / sigma).powi(2);
    assert!(fast.iter().all(|c| !c.mass.is_vacuous()));
    let big: Vec<_> = slow
        .iter()
        .filter(|c| c.mass.occupied + c.mass.free > 0.05)
        .collect();
    assert!(big.len() > 50, "{}", big.len());
    // Ground-only cells with real free evidence are among them.
    let free_only = big
        .iter()
        .filter(|c| c.mass.occupied == 0.0 && c.mass.free > 0.1)
        .count();
    assert!(free_only > 10, "{free_only}");
    for c in big {
        let f = fast
            .iter()
            .find(|x| x.index == c.index)
            .unwrap_or_else(|| panic!("cell {} missing", c.index));
        assert!(
            (f.mass.occupied - c.mass.occupied).abs() < tol
                && (f.mass.free - c.mass.free).abs() < tol,
            "cell {}: {:?} vs {:?}",
            c.index,
            f.mass,
            c.mass
        );
    }
    assert!((fast.len() as f64 - slow.len() as f64).abs() < 0.05 * slow.len() as f64);
}

#[test]
fn fast_path_matches_the_exact_kernels() {
    let g = grid();
    let (points, labels) = scene();
    let origins = [Point3::new(0.0f32, 0.0, 1.9)];
    let scan = ScanInput {
        points: &points,
        labels: &labels,
        origins: &origins,
        ground_z: 0.0,
    };
    for (sigma, heading, alpha_md) in [
        (
            0.2,
            0.0,
            AlphaMdMode::Mean {
                from: 2.0,
                to: 30.0,
            },
        ),
        (0.1, 0.0, AlphaMdMode::PerPoint),
        (
            0.1,
            2.0,
            AlphaMdMode::Mean {
                from: 2.0,
                to: 30.0,
            },
        ),
    ] {
        let ft = FaultTolerant {
            model: Vlp16Params {
                alpha_md,
                ..Default::default()
            },
            params: FaultTolerantParams {
                sigma,
                heading_sigma_deg: heading,
                radius_sigmas: 3.0,
            },
        };
        let mut fast = Vec::new();
        ft.measure(&scan, &g, &mut fast);
        assert_matches(&fast, &reference(&ft, &scan, &g), sigma);
    }
}

#[test]
fn stripes_give_the_same_measurement() {
    // A grid wide enough that STRIPE_CELLS rows split the bounding box.
    let g = GridGeometry {
        origin_x: -3000.0,
        origin_y: -5.0,
        resolution: 0.1,
        width: 60_000,
        height: 100,
    };
    let (mut points, mut labels) = scene();
    points.push(Point3::new(2990.0, 2.0, 0.5));
    labels.push(Label::Obstacle);
    points.push(Point3::new(-2990.0, -2.0, 0.5));
    labels.push(Label::Obstacle);
    let origins = [Point3::new(0.0f32, 0.0, 1.9)];
    let scan = ScanInput {
        points: &points,
        labels: &labels,
        origins: &origins,
        ground_z: 0.0,
    };
    const { assert!(STRIPE_CELLS / 60_000 < 100) };
    let ft = FaultTolerant {
        params: FaultTolerantParams {
            sigma: 0.15,
            ..Default::default()
        },
        model: Vlp16Params::default(),
    };
    let mut fast = Vec::new();
    ft.measure(&scan, &g, &mut fast);
    assert_matches(&fast, &reference(&ft, &scan, &g), 0.15);
}

#[test]
fn the_measurement_is_bit_identical_for_any_thread_count() {
    // The kernel runs in the calling thread; whatever pool calls it, the measurement is
    // the same. Per-point α_MD (the third channel) and a heading error (several
    // kernels) included.
    let g = grid();
    let (points, labels) = scene();
    let origins = [Point3::new(0.0f32, 0.0, 1.9)];
    let scan = ScanInput {
        points: &points,
        labels: &labels,
        origins: &origins,
        ground_z: 0.0,
    };
    let ft = FaultTolerant {
        params: FaultTolerantParams {
            sigma: 0.2,
            heading_sigma_deg: 0.5,
            ..Default::default()
        },
        model: Vlp16Params {
            alpha_md: AlphaMdMode::PerPoint,
            ..Default::default()
        },
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut out = Vec::new();
        pool.install(|| ft.measure(&scan, &g, &mut out));
        out
    };
    let one = run(1);
    assert!(one.len() > 500, "{}", one.len());
    assert!(one.windows(2).all(|w| w[0].index < w[1].index));
    for threads in [2, 5] {
        assert_eq!(run(threads), one, "{threads} threads");
    }
    assert_matches(&one, &reference(&ft, &scan, &g), 0.2);
}

#[test]
fn one_dimensional_grid_takes_the_whole_kernel_on_its_row() {
    let line = line();
    let points = [Point3::new(2.55f32, 0.3, 0.5)];
    let labels = [Label::Obstacle];
    let origins = [Point3::new(0.0f32, 0.0, 1.9)];
    let scan = ScanInput {
        points: &points,
        labels: &labels,
        origins: &origins,
        ground_z: 0.0,
    };
    let ft = FaultTolerant {
        params: FaultTolerantParams {
            sigma: 0.25,
            ..Default::default()
        },
        model: Vlp16Params::default(),
    };
    let mut out = Vec::new();
    ft.measure(&scan, &line, &mut out);
    // m(O) = 1 − 0.15^w per cell; recover w and check it sums to the point's weight in
    // the cells at or above the cut-off.
    let total: f64 = out
        .iter()
        .map(|c| (1.0 - c.mass.occupied).ln() / 0.15f64.ln())
        .sum();
    let mut k = Vec::new();
    ft.kernel(&line, 2.55, 0.3, 0.25, &mut k);
    let expected: f64 = k.iter().map(|c| c.1).filter(|&w| w >= COUNT_CUTOFF).sum();
    assert!((total - expected).abs() < 1e-3, "{total} {expected}");
    assert_eq!(out.len(), k.iter().filter(|c| c.1 >= COUNT_CUTOFF).count());
    let peak = out
        .iter()
        .max_by(|a, b| a.mass.occupied.total_cmp(&b.mass.occupied))
        .unwrap();
    assert_eq!(peak.index, 25);
    assert!(out.iter().all(|c| c.mass.free == 0.0));
}

#[test]
fn disc_column_ranges_are_the_cells_whose_centres_lie_within_the_chord() {
    let k = AxisKernel::new(0.2, 0.6, 0.1);
    let h = k.half as f64;
    for q in [0, 1, 17, 31, 32, 63] {
        let c = offset(q) - 0.5 + h;
        // Chords of every size, and ones that put a bound exactly on a cell centre.
        let mut chords: Vec<f64> = (0..70).map(|i| f64::from(i) * 0.1).collect();
        chords.extend([c - c.floor(), c - c.floor() + 1.0, c.ceil() - c + 2.0]);
        for ch in chords {
            let (lo, hi) = k.within(q, ch);
            // Cell j's centre lies |j − c| cells from the point.
            let inside: Vec<usize> = (0..k.width())
                .filter(|&j| (j as f64 - c).abs() <= ch)
                .collect();
            let expected = match (inside.first(), inside.last()) {
                (Some(&a), Some(&b)) => (a, b + 1),
                _ => (lo.min(hi), hi),
            };
            assert_eq!((lo, hi), expected, "q {q} chord {ch}");
            assert!(hi <= k.width() && lo <= hi);
        }
    }
    // The 1-D kernel's row takes every cell.
    assert_eq!(AxisKernel::unit().within(5, f64::INFINITY), (0, 1));
}

/// The Gaussian written out, sharing nothing with the model (no erf, no tables): the
/// density integrated over each cell clipped to the point's ±r box by a 48 × 48
/// midpoint rule, kept for the cells whose centres lie within r, renormalised over them,
/// then the cells inside the grid.
fn gaussian_by_quadrature(
    g: &GridGeometry,
    x: f64,
    y: f64,
    sigma: f64,
    radius: f64,
) -> std::collections::BTreeMap<u32, f64> {
    const N: usize = 48;
    let res = g.resolution;
    let (lo_x, hi_x) = (
        ((x - radius - g.origin_x) / res).floor() as i64 - 1,
        ((x + radius - g.origin_x) / res).ceil() as i64 + 1,
    );
    let (lo_y, hi_y) = (
        ((y - radius - g.origin_y) / res).floor() as i64 - 1,
        ((y + radius - g.origin_y) / res).ceil() as i64 + 1,
    );
    let mut cells = Vec::new();
    for iy in lo_y..=hi_y {
        for ix in lo_x..=hi_x {
            let (x0, y0) = (g.origin_x + ix as f64 * res, g.origin_y + iy as f64 * res);
            let (cx, cy) = (x0 + 0.5 * res - x, y0 + 0.5 * res - y);
            if cx * cx + cy * cy > radius * radius {
                continue;
            }
            // The cell clipped to the box [x − r, x + r] × [y − r, y + r].
            let (ax, bx) = (x0.max(x - radius), (x0 + res).min(x + radius));
            let (ay, by) = (y0.max(y - radius), (y0 + res).min(y + radius));
            if ax >= bx || ay >= by {
                continue;
            }
            let (hx, hy) = ((bx - ax) / N as f64, (by - ay) / N as f64);
            let mut sum = 0.0;
            for j in 0..N {
                let dy = ay + (j as f64 + 0.5) * hy - y;
                for i in 0..N {
                    let dx = ax + (i as f64 + 0.5) * hx - x;
                    sum += (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp();
                }
            }
            cells.push((ix, iy, sum * hx * hy));
        }
    }
    let total: f64 = cells.iter().map(|c| c.2).sum();
    let (w, h) = (g.width as i64, g.height as i64);
    cells
        .into_iter()
        .filter(|&(ix, iy, _)| (0..w).contains(&ix) && (0..h).contains(&iy))
        .map(|(ix, iy, v)| ((iy * w + ix) as u32, v / total))
        .collect()
}

/// The exact kernel against the Gaussian by quadrature: inside the grid, on and just
/// inside each edge, just outside each edge with the disc reaching in, and far enough
/// outside that it does not; and on a 1-D grid, where the point's y does not matter.
#[test]
fn exact_kernel_is_the_truncated_gaussian() {
    let ft = FaultTolerant::default();
    let mut k = Vec::new();
    // A fine grid and a coarse one (cells wider than a metre).
    for (res, sigma) in [(0.1, 0.1), (0.1, 0.25), (2.0, 1.5)] {
        let (width, height) = (60, 50);
        let g = GridGeometry {
            origin_x: -2.3,
            origin_y: 1.7,
            resolution: res,
            width,
            height,
        };
        let (w, h) = (width as f64 * res, height as f64 * res);
        let r = 3.0 * sigma;
        let near = [0.3 * res, -r + 0.7 * res, -r - 2.0 * res, -r + 0.2 * res];
        let (mx, my) = (-2.3 + 0.4123 * w, 1.7 + 0.4571 * h);
        let mut points = vec![(mx, my)];
        for d in near {
            points.extend([
                (-2.3 + d, my),
                (-2.3 + w - d, my),
                (mx, 1.7 + d),
                (mx, 1.7 + h - d),
            ]);
        }
        // Points that are not finite or absurdly far give nothing.
        for (x, y) in [
            (f64::NAN, my),
            (mx, f64::NAN),
            (f64::INFINITY, my),
            (mx, -3e38),
        ] {
            ft.kernel(&g, x, y, sigma, &mut k);
            assert!(k.is_empty(), "({x}, {y})");
        }
        for (x, y) in points {
            ft.kernel(&g, x, y, sigma, &mut k);
            let reference = gaussian_by_quadrature(&g, x, y, sigma, r);
            let cells: Vec<u32> = k.iter().map(|c| c.0).collect();
            let expected: Vec<u32> = reference.keys().copied().collect();
            assert_eq!(cells, expected, "σ {sigma} at ({x}, {y})");
            for &(cell, wt) in &k {
                let r = reference[&cell];
                assert!(wt > 0.0, "cell {cell}");
                assert!(
                    // The midpoint rule's error, (h/σ)²/24 ≈ 2e-5 relative, and
                    // erf's 1.5e-7.
                    (wt - r).abs() < 1e-4 * r + 1e-6,
                    "σ {sigma} at ({x}, {y}) cell {cell}: {wt} vs {r}"
                );
            }
        }
    }
    // A 1-D grid takes the whole 1-D Gaussian on its row, wherever the point's y is.
    let line = line();
    for y in [0.0, 10.0, -7.5] {
        ft.kernel(&line, 2.5, y, 0.25, &mut k);
        assert!(
            (k.iter().map(|c| c.1).sum::<f64>() - 1.0).abs() < 1e-9,
            "y {y}"
        );
        assert_eq!(k.len(), 16, "y {y}"); // [1.75, 3.25] m over 0.1 m cells
    }
}

/// The fast path's counts against the exact kernel for points placed on the centres of
/// their sub-cell slots (where tabulation moves them by nothing): each cell's count,
/// recovered from m(O) = 1 − α_FA^n, equals the kernel's weight to f32 precision.
#[test]
fn fast_path_counts_are_the_exact_kernel_at_slot_centres() {
    let res = 0.125;
    let g = GridGeometry {
        origin_x: -4.0,
        origin_y: -4.0,
        resolution: res,
        width: 64,
        height: 64,
    };
    // (cell, slot) per axis; discs of 3σ = 0.6 m (4.8 cells) at σ(0); points inside,
    // in the first column, near the last, and just outside each edge.
    let at = |i: i64, q: usize| -4.0 + (i as f64 + (q as f64 + 0.5) / 64.0) * res;
    let placed = [
        (10, 0, 10, 63),
        (40, 17, 12, 5),
        (20, 40, 45, 31),
        (50, 63, 50, 0),
        (0, 3, 30, 48),
        (62, 20, 20, 20),
        (30, 22, 65, 9),
        (65, 5, 40, 40),
        (30, 22, -2, 9),
        (-3, 10, 55, 50),
    ];
    let points: Vec<Point3<f32>> = placed
        .iter()
        .map(|&(ix, qx, iy, qy)| Point3::new(at(ix, qx) as f32, at(iy, qy) as f32, 0.5))
        .collect();
    assert!(
        points
            .iter()
            .zip(&placed)
            .all(|(p, &(ix, qx, iy, qy))| f64::from(p.x) == at(ix, qx)
                && f64::from(p.y) == at(iy, qy))
    );
    let labels = vec![Label::Obstacle; points.len()];
    // One scan origin; then each point with its own origin, off in x and y, at ranges
    // from 3 m to past the 100 m where σ(r) stops growing (with a heading error).
    let one = vec![Point3::new(0.0f32, 0.0, 1.9)];
    let ranges = [
        3.1f32, 17.3, 30.2, 45.6, 60.4, 77.7, 99.6, 104.2, 150.3, 8.8,
    ];
    let own: Vec<Point3<f32>> = points
        .iter()
        .zip(ranges)
        .enumerate()
        .map(|(i, (p, r))| {
            let a = 0.7 + i as f32;
            Point3::new(p.x - r * a.cos(), p.y - r * a.sin(), 1.9)
        })
        .collect();
    for (origins, heading) in [(&one, 0.0), (&own, 0.0), (&own, 0.5)] {
        let ft = FaultTolerant {
            params: FaultTolerantParams {
                sigma: 0.2,
                heading_sigma_deg: heading,
                ..Default::default()
            },
            model: Vlp16Params::default(),
        };
        let scan = ScanInput {
            points: &points,
            labels: &labels,
            origins,
            ground_z: 0.0,
        };
        let mut fast = Vec::new();
        ft.measure(&scan, &g, &mut fast);
        let mut exact = std::collections::BTreeMap::<u32, f64>::new();
        let mut k = Vec::new();
        for (i, p) in points.iter().enumerate() {
            let o = scan.origin(i);
            let r = f64::from((p.x - o.x).hypot(p.y - o.y));
            // σ at the centre of the point's range band.
            let sigma = ft
                .params
                .sigma_at(((r / RANGE_BAND).floor() + 0.5) * RANGE_BAND);
            ft.kernel(&g, f64::from(p.x), f64::from(p.y), sigma, &mut k);
            for &(cell, w) in &k {
                *exact.entry(cell).or_default() += w;
            }
        }
        exact.retain(|_, w| *w >= COUNT_CUTOFF);
        let cells: Vec<u32> = fast.iter().map(|c| c.index).collect();
        assert_eq!(
            cells,
            exact.keys().copied().collect::<Vec<_>>(),
            "heading {heading}"
        );
        for c in &fast {
            let n = (-c.mass.occupied).ln_1p() / 0.15f64.ln();
            let e = exact[&c.index];
            assert!(
                (n - e).abs() < 1e-6 * e.max(0.01),
                "heading {heading}, cell {}: {n} vs {e}",
                c.index
            );
        }
    }
}

/// More of the fast path against the exact kernel at slot centres: a 1-D grid (the
/// row's own normalisation), ground points in per-point mode (the ln α_MD channel),
/// and a large scan after a small one on the same thread (the reused accumulators
/// must grow).
#[test]
fn fast_path_rows_per_point_alpha_and_growing_accumulators() {
    let res = 0.125;
    let at = |i: i64, q: usize| -4.0 + (i as f64 + (q as f64 + 0.5) / 64.0) * res;
    let square = GridGeometry {
        origin_x: -4.0,
        origin_y: -4.0,
        resolution: res,
        width: 64,
        height: 64,
    };
    let line = GridGeometry {
        height: 1,
        ..square
    };
    let model = |alpha_md| FaultTolerant {
        params: FaultTolerantParams {
            sigma: 0.2,
            ..Default::default()
        },
        model: Vlp16Params {
            alpha_md,
            ..Vlp16Params::default()
        },
    };
    let origins = [Point3::new(0.3f32, -0.2, 1.9)];
    // (grid, points, label, model); the small scan first.
    let spread = |n: i64| -> Vec<Point3<f32>> {
        (0..n)
            .map(|k| {
                let (ix, iy) = (3 + 11 * k % 60, 5 + 17 * k % 58);
                Point3::new(
                    at(ix, (7 * k as usize) % 64) as f32,
                    at(iy, (13 * k as usize) % 64) as f32,
                    0.0,
                )
            })
            .collect()
    };
    // A lone point late in its cell on both axes: its disc reaches the kernel's
    // last-but-one column and row, which the bounding box must keep.
    let one = vec![Point3::new(at(30, 60) as f32, at(30, 60) as f32, 0.0)];
    // A lone point in the first cell: the box is its kernel's, clipped at 0.
    let corner = vec![Point3::new(at(0, 40) as f32, at(0, 40) as f32, 0.0)];
    let mean = model(AlphaMdMode::Mean {
        from: 2.0,
        to: 30.0,
    });
    let cases = [
        (square, one, Label::Obstacle, mean),
        (square, corner, Label::Obstacle, mean),
        (square, spread(12), Label::Obstacle, mean),
        (
            square,
            spread(12),
            Label::Ground,
            model(AlphaMdMode::PerPoint),
        ),
        (line, spread(5), Label::Obstacle, mean),
    ];
    for (n, (g, points, label, ft)) in cases.iter().enumerate() {
        let labels = vec![*label; points.len()];
        let scan = ScanInput {
            points,
            labels: &labels,
            origins: &origins,
            ground_z: 0.0,
        };
        let mut fast = Vec::new();
        ft.measure(&scan, g, &mut fast);
        // Per cell: the obstacle count, or Σ w·ln α_MD of the ground points.
        let mut exact = std::collections::BTreeMap::<u32, (f64, f64)>::new();
        let mut k = Vec::new();
        for (i, p) in points.iter().enumerate() {
            let unit = point_counts(&ft.model, &scan, i, 1.0, g.cell_area()).unwrap();
            ft.kernel(g, f64::from(p.x), f64::from(p.y), 0.2, &mut k);
            for &(cell, w) in &k {
                let e = exact.entry(cell).or_default();
                e.0 += w * (unit.obstacle + unit.ground);
                e.1 += w * unit.ln_alpha_md;
            }
        }
        exact.retain(|_, e| e.0 >= COUNT_CUTOFF);
        let cells: Vec<u32> = fast.iter().map(|c| c.index).collect();
        assert_eq!(cells, exact.keys().copied().collect::<Vec<_>>(), "case {n}");
        for c in &fast {
            let (count, ln_md) = exact[&c.index];
            let (got, want) = if *label == Label::Obstacle {
                ((-c.mass.occupied).ln_1p() / 0.15f64.ln(), count)
            } else {
                ((-c.mass.free).ln_1p(), ln_md)
            };
            assert!(
                (got - want).abs() < 1e-6 * want.abs().max(0.01),
                "case {n}, cell {}: {got} vs {want}",
                c.index
            );
        }
    }
}

/// A point a hair left of a cell boundary: f − ⌊f⌋ rounds to 1.0 in f64 for f in
/// [−2⁻⁵⁴, 0), so its slot would be 64 without `slot`'s clamp (and index past the
/// kernel table). It is the last slot of cell −1, and counts as the exact kernel says.
#[test]
fn a_point_just_left_of_a_cell_boundary_takes_the_last_slot() {
    assert_eq!(slot(-1e-29), (-1, OFFSETS - 1));
    assert_eq!(slot(-0.0), (0, 0));
    let g = GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.125,
        width: 40,
        height: 40,
    };
    let ft = FaultTolerant {
        params: FaultTolerantParams {
            sigma: 0.2,
            ..Default::default()
        },
        model: Vlp16Params::default(),
    };
    // y at a slot centre (exact in binary), x a hair left of the grid's origin.
    let y = (16.0 + 31.5 / OFFSETS as f64) * 0.125;
    let points = [Point3::new(-1e-30f32, y as f32, 0.5)];
    let scan = ScanInput {
        points: &points,
        labels: &[Label::Obstacle],
        origins: &[Point3::new(2.0f32, 2.0, 1.9)],
        ground_z: 0.0,
    };
    let mut fast = Vec::new();
    ft.measure(&scan, &g, &mut fast);
    // The fast path places the point at its slot's centre: cell −1, slot 63.
    let centre = (-1.0 + (OFFSETS as f64 - 0.5) / OFFSETS as f64) * g.resolution;
    let mut k = Vec::new();
    ft.kernel(&g, centre, y, 0.2, &mut k);
    k.retain(|&(_, w)| w >= COUNT_CUTOFF);
    assert!(!k.is_empty());
    assert_eq!(
        fast.iter().map(|c| c.index).collect::<Vec<_>>(),
        k.iter().map(|c| c.0).collect::<Vec<_>>()
    );
    for (c, (_, w)) in fast.iter().zip(&k) {
        let n = (-c.mass.occupied).ln_1p() / 0.15f64.ln();
        assert!(
            (n - w).abs() < 1e-6 * w.max(0.01),
            "cell {}: {n} vs {w}",
            c.index
        );
    }
}

/// Points at and past the reach of their kernel beyond the grid's right edge (the
/// kernel's first cell the first past the grid) give no cell: the bounding box of the
/// points that reach the grid is never empty, and these do not reach it.
#[test]
fn points_just_out_of_reach_past_the_right_edge_give_no_cell() {
    let g = GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.125,
        width: 64,
        height: 64,
    };
    let ft = FaultTolerant {
        params: FaultTolerantParams {
            sigma: 0.2,
            ..Default::default()
        },
        model: Vlp16Params::default(),
    };
    let (kernels, _) = ft.prepare(
        &ScanInput {
            points: &[Point3::new(4.0f32, 4.0, 0.5)],
            labels: &[Label::Obstacle],
            origins: &[Point3::new(4.0f32, 0.0, 1.9)],
            ground_z: 0.0,
        },
        &g,
    );
    let half = kernels[0].half as f64;
    assert!(half >= 2.0, "{half}");
    // Exactly on the reach (f = width + half), and beyond it but short of width·half.
    for cells in [64.0 + half, 64.0 + half + 3.5, 64.0 * half - 1.0] {
        let x = (cells * g.resolution) as f32;
        assert_eq!(f64::from(x), cells * g.resolution);
        let points = [Point3::new(x, 4.0, 0.5)];
        let scan = ScanInput {
            points: &points,
            labels: &[Label::Obstacle],
            origins: &[Point3::new(4.0f32, 4.0, 1.9)],
            ground_z: 0.0,
        };
        let mut out = Vec::new();
        ft.measure(&scan, &g, &mut out);
        assert!(
            out.is_empty(),
            "{cells} cells: {:?}",
            &out[..out.len().min(3)]
        );
    }
}
