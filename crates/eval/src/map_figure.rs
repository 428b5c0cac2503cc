//! A map image as a figure a reader can read without the code: the rendered cells (from
//! [`crate::render`]) on axes in world metres, a scale bar, and a legend of what each colour
//! means — the two colour bars (belief of empty m(F) on EMP cells, belief of occupied m(O)
//! on OCC cells, hues that share no colour), unknown cells, LiDAR points and the 1 m grid
//! lines. Several maps of the same window side by side share one legend.
//!
//! PNG only: an SVG would carry every pixel of the map as a rectangle.

use std::path::Path;

use plotters::coord::Shift;
use plotters::element::BitMapElement;
use plotters::prelude::*;

use dsgrid_io::temp::TempFile;

use crate::plot::err;
use crate::render::{empty_color, occupied_color, Image, View, POINT, UNKNOWN};
use crate::EvalError;

/// Pixels of the axes' label areas and margins around each map.
const LEFT: u32 = 56;
const BOTTOM: u32 = 42;
const TOP: u32 = 28;
const RIGHT: u32 = 14;
/// Width of the legend column, px.
const LEGEND: u32 = 230;

/// The world window an image made by [`crate::render::render`] covers, m: (x0, y0, edge).
pub fn extent(view: &View, resolution: f64) -> (f64, f64, f64) {
    let cells = (view.size_m / resolution).round().max(1.0);
    let edge = cells * resolution;
    (
        view.center_x - view.size_m / 2.0,
        view.center_y - view.size_m / 2.0,
        edge,
    )
}

/// The scale bar's length for a window `edge` metres wide: 1, 2 or 5 × 10ᵏ m, about a fifth
/// of the window.
pub fn scale_bar_m(edge: f64) -> f64 {
    let target = (edge / 5.0).max(1e-6);
    let k = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * k)
        .find(|&l| l <= target)
        .unwrap_or(k)
}

/// Writes `maps` (title, image), all of the window `view` on cells of `resolution` m, side
/// by side with one legend (and `extra` swatches: what else is drawn, its colour), as a PNG
/// (atomically).
pub fn write_maps(
    path: &Path,
    maps: &[(&str, &Image)],
    (view, resolution): (&View, f64),
    extra: &[(&str, (u8, u8, u8))],
) -> Result<(), EvalError> {
    crate::plot::register_font();
    let tmp = TempFile::new(path);
    {
        let root = BitMapBackend::new(tmp.path(), size(maps)).into_drawing_area();
        draw_maps(&root, maps, (view, resolution), extra).map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
    }
    tmp.commit().map_err(|e| err(path, e))
}

/// The figure's size for `maps`, px: a panel per map and the legend column.
fn size(maps: &[(&str, &Image)]) -> (u32, u32) {
    let (w, h) = maps
        .iter()
        .fold((0, 0), |a, (_, m)| (a.0.max(m.width), a.1.max(m.height)));
    let panel = (LEFT + w + RIGHT, TOP + h + BOTTOM);
    (panel.0 * maps.len() as u32 + LEGEND, panel.1.max(330))
}

/// The maps side by side and the legend on `root` (of [`size`]).
fn draw_maps<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    maps: &[(&str, &Image)],
    (view, resolution): (&View, f64),
    extra: &[(&str, (u8, u8, u8))],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (left, legend) = root.split_horizontally(size(maps).0 - LEGEND);
    for (area, (title, img)) in left.split_evenly((1, maps.len().max(1))).iter().zip(maps) {
        draw_map(area, title, img, view, resolution)?;
    }
    draw_legend(&legend, extra)
}

/// One map on metre axes with its scale bar.
fn draw_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    img: &Image,
    view: &View,
    resolution: f64,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let (x0, y0, edge) = extent(view, resolution);
    let mut chart = ChartBuilder::on(area)
        .margin_top(TOP)
        .margin_right(RIGHT)
        .x_label_area_size(BOTTOM)
        .y_label_area_size(LEFT)
        .build_cartesian_2d(x0..x0 + edge, y0..y0 + edge)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let bitmap = BitMapElement::with_ref((x0, y0 + edge), (img.width, img.height), &img.rgb)
        .ok_or("map image smaller than its size")?;
    chart.draw_series(std::iter::once(bitmap)).map_err(e)?;
    area.draw(&Text::new(
        title.to_string(),
        (LEFT as i32, 6),
        ("sans-serif", 15).into_font(),
    ))
    .map_err(e)?;
    // The scale bar, lower left, white on a dark band so it reads on any cell.
    let bar = scale_bar_m(edge);
    let (bx, by) = (x0 + 0.05 * edge, y0 + 0.06 * edge);
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [
                (bx - 0.02 * edge, by - 0.035 * edge),
                (bx + bar + 0.02 * edge, by + 0.075 * edge),
            ],
            RGBColor(0, 0, 0).mix(0.6).filled(),
        )))
        .map_err(e)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(bx, by), (bx + bar, by + 0.012 * edge)],
            WHITE.filled(),
        )))
        .map_err(e)?;
    chart
        .draw_series(std::iter::once(Text::new(
            format!("{} m", crate::output::sig(bar)),
            (bx, by + 0.06 * edge),
            ("sans-serif", 13).into_font().color(&WHITE),
        )))
        .map_err(e)?;
    Ok(())
}

/// The legend: two colour bars and three swatches.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    extra: &[(&str, (u8, u8, u8))],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let font = ("sans-serif", 13).into_font();
    let rgb = |c: (u8, u8, u8)| RGBColor(c.0, c.1, c.2);
    let mut y = TOP as i32;
    for (label, ramp) in [
        (
            "EMP cell: belief of empty m(F)",
            empty_color as fn(f64) -> (u8, u8, u8),
        ),
        ("OCC cell: belief of occupied m(O)", occupied_color),
    ] {
        area.draw(&Text::new(label, (8, y), font.clone()))
            .map_err(e)?;
        y += 18;
        let (x0, width, height) = (8, 200, 14);
        for k in 0..width {
            let c = rgb(ramp(f64::from(k) / f64::from(width - 1)));
            area.draw(&Rectangle::new(
                [(x0 + k, y), (x0 + k + 1, y + height)],
                c.filled(),
            ))
            .map_err(e)?;
        }
        area.draw(&Rectangle::new([(x0, y), (x0 + width, y + height)], BLACK))
            .map_err(e)?;
        y += height + 4;
        for (t, x) in [
            ("0", x0),
            ("0.5", x0 + width / 2 - 8),
            ("1", x0 + width - 8),
        ] {
            area.draw(&Text::new(t, (x, y), font.clone())).map_err(e)?;
        }
        y += 30;
    }
    let swatches = [
        ("unknown cell", rgb(UNKNOWN)),
        ("LiDAR point", rgb(POINT)),
        ("1 m grid line", RGBColor(200, 200, 200)),
    ];
    for (label, color) in swatches
        .into_iter()
        .chain(extra.iter().map(|&(l, c)| (l, rgb(c))))
    {
        area.draw(&Rectangle::new([(8, y), (26, y + 14)], color.filled()))
            .map_err(e)?;
        area.draw(&Rectangle::new([(8, y), (26, y + 14)], BLACK))
            .map_err(e)?;
        area.draw(&Text::new(label, (34, y), font.clone()))
            .map_err(e)?;
        y += 24;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scale bar is 1, 2 or 5 × 10ᵏ m and at most a fifth of the window.
    #[test]
    fn the_scale_bar_is_a_round_fifth() {
        assert_eq!(scale_bar_m(8.0), 1.0);
        assert_eq!(scale_bar_m(60.0), 10.0);
        assert_eq!(scale_bar_m(40.0), 5.0);
        assert_eq!(scale_bar_m(12.0), 2.0);
        assert!((scale_bar_m(3.0) - 0.5).abs() < 1e-12);
    }

    /// The map is drawn pixel for pixel inside each panel's axes, white around, the
    /// legend's colour bar beside.
    #[test]
    fn the_map_pixels_land_inside_the_axes() {
        crate::plot::register_font();
        let view = View {
            center_x: 5.0,
            center_y: -2.0,
            size_m: 8.0,
            scale: 2,
        };
        let mut img = Image::filled(160, 160, (10, 20, 30));
        img.rgb[..3].copy_from_slice(&[250, 0, 250]);
        let maps = [("a", &img), ("b", &img)];
        let (w, h) = size(&maps);
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            draw_maps(&root, &maps, (&view, 0.1), &[]).unwrap();
            root.present().unwrap();
        }
        let px = |x: u32, y: u32| {
            let i = ((y * w + x) * 3) as usize;
            (buf[i], buf[i + 1], buf[i + 2])
        };
        // Each panel's plotting area starts LEFT px in and TOP px down.
        let panel = LEFT + 160 + RIGHT;
        for x0 in [LEFT, panel + LEFT] {
            assert_eq!(px(x0, TOP), (250, 0, 250));
            assert_eq!(px(x0 + 100, TOP + 20), (10, 20, 30));
            assert_eq!(px(x0 + 159, TOP + 60), (10, 20, 30));
        }
        assert_eq!(px(2, 2), (255, 255, 255));
        // The legend's empty colour bar starts orange (its second column, inside the frame).
        assert_eq!(px(2 * panel + 9, TOP + 25), empty_color(1.0 / 199.0));
    }

    /// The file has the size of its panels and legend.
    #[test]
    fn a_map_file_has_the_size_of_its_panels_and_legend() {
        let view = View {
            center_x: 5.0,
            center_y: -2.0,
            size_m: 8.0,
            scale: 2,
        };
        let img = Image::filled(160, 160, (10, 20, 30));
        let path = std::env::temp_dir().join(format!("dsgrid-map-{}.png", std::process::id()));
        write_maps(
            &path,
            &[("a", &img), ("b", &img)],
            (&view, 0.1),
            &[("arrow", (0, 1, 0))],
        )
        .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let be =
            |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        assert_eq!((be(16), be(20)), (2 * (LEFT + 160 + RIGHT) + LEGEND, 330));
        std::fs::remove_file(&path).ok();
        assert_eq!(extent(&view, 0.1), (1.0, -6.0, 8.0));
    }
}
