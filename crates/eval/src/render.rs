//! Top-down map images in the thesis's colours (METHOD.md §5, thesis §4.2): LiDAR points
//! green, belief of empty orange → yellow, belief of occupied blue → red → turquoise →
//! magenta (the thesis ends it in yellow too, the top of the empty scale: here the two scales
//! share no colour), unknown dark grey, light-grey grid lines every metre. PNG per frame,
//! animated GIF per run.

use std::path::Path;

use dsgrid_fusion::{CellState, EvidentialGrid};
use nalgebra::Point3;
use plotters::prelude::*;

use dsgrid_io::temp::TempFile;

use crate::plot::err;
use crate::EvalError;

/// The window of the map to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// World x of the window centre.
    pub center_x: f64,
    /// World y of the window centre.
    pub center_y: f64,
    /// Edge length of the square window in metres.
    pub size_m: f64,
    /// Pixels per cell.
    pub scale: u32,
}

/// An RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGB bytes, rows top to bottom.
    pub rgb: Vec<u8>,
}

impl Image {
    fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            rgb: vec![0; (width * height * 3) as usize],
        }
    }

    fn put(&mut self, x: u32, y: u32, c: (u8, u8, u8)) {
        if x < self.width && y < self.height {
            let i = ((y * self.width + x) * 3) as usize;
            self.rgb[i..i + 3].copy_from_slice(&[c.0, c.1, c.2]);
        }
    }

    /// An image of one colour.
    pub fn filled(width: u32, height: u32, c: (u8, u8, u8)) -> Image {
        let mut img = Image::new(width, height);
        for px in img.rgb.chunks_exact_mut(3) {
            px.copy_from_slice(&[c.0, c.1, c.2]);
        }
        img
    }

    /// Colour of a pixel.
    pub fn get(&self, x: u32, y: u32) -> (u8, u8, u8) {
        let i = ((y * self.width + x) * 3) as usize;
        (self.rgb[i], self.rgb[i + 1], self.rgb[i + 2])
    }
}

/// Two images side by side, `a` left, 8 white pixels between, the shorter padded white
/// below.
pub fn side_by_side(a: &Image, b: &Image) -> Image {
    let gap = 8;
    let mut out = Image::new(a.width + gap + b.width, a.height.max(b.height));
    out.rgb.fill(255);
    for (img, x0) in [(a, 0), (b, a.width + gap)] {
        for y in 0..img.height {
            for x in 0..img.width {
                out.put(x0 + x, y, img.get(x, y));
            }
        }
    }
    out
}

fn lerp(a: (u8, u8, u8), b: (u8, u8, u8), t: f64) -> (u8, u8, u8) {
    let m = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * t).round() as u8;
    (m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

/// The colours of a map in words, for captions: what [`empty_color`], [`occupied_color`],
/// [`UNKNOWN`] and [`POINT`] draw (tested against them).
pub const COLOURS: &str = "belief of empty orange → yellow, belief of occupied blue → red → turquoise → magenta, unknown dark grey, LiDAR points green, grid lines every metre";

/// Colour of unknown cells.
pub const UNKNOWN: (u8, u8, u8) = (64, 64, 64);
/// Colour of LiDAR points.
pub const POINT: (u8, u8, u8) = (0, 200, 0);
const GRID_LINE: (u8, u8, u8) = (200, 200, 200);

/// Belief of empty m(F) ∈ [0, 1] as orange → yellow.
pub fn empty_color(m: f64) -> (u8, u8, u8) {
    lerp((255, 140, 0), (255, 255, 0), m.clamp(0.0, 1.0))
}

/// Belief of occupied m(O) ∈ [0, 1] as blue → red → turquoise → magenta.
pub fn occupied_color(m: f64) -> (u8, u8, u8) {
    let stops = [(0, 0, 255), (255, 0, 0), (64, 224, 208), (255, 0, 255)];
    let t = m.clamp(0.0, 1.0) * 3.0;
    let k = (t.floor() as usize).min(2);
    lerp(stops[k], stops[k + 1], t - k as f64)
}

/// Renders the grid around `view` with `points` (world frame) on top.
pub fn render(grid: &EvidentialGrid, points: &[Point3<f32>], view: &View) -> Image {
    let g = grid.geometry();
    let cells = (view.size_m / g.resolution).round().max(1.0) as u32;
    let size = cells * view.scale;
    let mut img = Image::new(size, size);
    let x0 = view.center_x - view.size_m / 2.0;
    let y0 = view.center_y - view.size_m / 2.0;
    for cy in 0..cells {
        for cx in 0..cells {
            let x = x0 + (f64::from(cx) + 0.5) * g.resolution;
            let y = y0 + (f64::from(cy) + 0.5) * g.resolution;
            let color = match g.index_of(x, y) {
                None => UNKNOWN,
                Some(i) => {
                    let m = grid.mass_at(i);
                    match m.state() {
                        CellState::Occupied => occupied_color(m.occupied),
                        CellState::Empty => empty_color(m.free),
                        CellState::Unknown => UNKNOWN,
                    }
                }
            };
            for dy in 0..view.scale {
                for dx in 0..view.scale {
                    img.put(
                        cx * view.scale + dx,
                        size - 1 - (cy * view.scale + dy),
                        color,
                    );
                }
            }
        }
    }
    // 1 m grid lines.
    let px_per_m = f64::from(view.scale) / g.resolution;
    let first = |o: f64| o.ceil();
    let mut gx = first(x0);
    while gx < x0 + view.size_m {
        let px = ((gx - x0) * px_per_m).round() as u32;
        for py in 0..size {
            img.put(px, py, GRID_LINE);
        }
        gx += 1.0;
    }
    let mut gy = first(y0);
    while gy < y0 + view.size_m {
        let py = size.saturating_sub(1 + ((gy - y0) * px_per_m).round() as u32);
        for px in 0..size {
            img.put(px, py, GRID_LINE);
        }
        gy += 1.0;
    }
    for p in points {
        let px = (f64::from(p.x) - x0) * px_per_m;
        let py = (f64::from(p.y) - y0) * px_per_m;
        if px >= 0.0 && py >= 0.0 && px < f64::from(size) && py < f64::from(size) {
            img.put(px as u32, size - 1 - py as u32, POINT);
        }
    }
    img
}

/// Colour of velocity arrows (thesis: green arrows).
pub const ARROW: (u8, u8, u8) = (0, 110, 0);

/// Draws a line from world `a` to world `b` onto an image made by [`render`] with `view`
/// on a grid of cell edge `resolution`, three pixels wide, with an arrow head at `b` when
/// `head` is set.
pub fn draw_arrow(
    img: &mut Image,
    view: &View,
    resolution: f64,
    a: (f64, f64),
    b: (f64, f64),
    color: (u8, u8, u8),
    head: bool,
) {
    let px_per_m = f64::from(view.scale) / resolution;
    let x0 = view.center_x - view.size_m / 2.0;
    let y0 = view.center_y - view.size_m / 2.0;
    let height = f64::from(img.height);
    let to_px = |p: (f64, f64)| ((p.0 - x0) * px_per_m, height - 1.0 - (p.1 - y0) * px_per_m);
    let mut line = |p: (f64, f64), q: (f64, f64)| {
        let steps = ((q.0 - p.0).abs().max((q.1 - p.1).abs()).ceil() as usize).max(1);
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let (x, y) = (p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t);
            // Three pixels wide.
            for (ox, oy) in [(0.0, 0.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
                let (px, py) = (x + ox, y + oy);
                if px >= 0.0 && py >= 0.0 {
                    img.put(px.round() as u32, py.round() as u32, color);
                }
            }
        }
    };
    let (pa, pb) = (to_px(a), to_px(b));
    line(pa, pb);
    let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
    let len = (dx * dx + dy * dy).sqrt();
    if head && len > 2.0 {
        let (ux, uy) = (dx / len, dy / len);
        let h = (len * 0.3).clamp(2.0, 8.0);
        for s in [-1.0, 1.0] {
            let tip = (
                pb.0 - h * (ux * 0.866 - s * uy * 0.5),
                pb.1 - h * (uy * 0.866 + s * ux * 0.5),
            );
            line(pb, tip);
        }
    }
}

/// Writes an image as PNG (atomically).
pub fn write_png(path: &Path, img: &Image) -> Result<(), EvalError> {
    let tmp = TempFile::new(path);
    {
        let mut backend = BitMapBackend::new(tmp.path(), (img.width, img.height));
        backend
            .blit_bitmap((0, 0), (img.width, img.height), &img.rgb)
            .map_err(|e| err(path, e))?;
        backend.present().map_err(|e| err(path, e))?;
    }
    tmp.commit().map_err(|e| err(path, e))
}

/// Writes images of equal size as an animated GIF, `delay_ms` per frame (atomically).
pub fn write_gif(path: &Path, frames: &[Image], delay_ms: u32) -> Result<(), EvalError> {
    let Some(first) = frames.first() else {
        return Err(err(path, "no frames"));
    };
    let tmp = TempFile::new(path);
    {
        let mut backend = BitMapBackend::gif(tmp.path(), (first.width, first.height), delay_ms)
            .map_err(|e| err(path, e))?;
        for img in frames {
            backend
                .blit_bitmap((0, 0), (img.width, img.height), &img.rgb)
                .map_err(|e| err(path, e))?;
            backend.present().map_err(|e| err(path, e))?;
        }
    }
    tmp.commit().map_err(|e| err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_colours_in_words_are_the_colours_drawn() {
        let named = |c: (u8, u8, u8)| match c {
            (255, 140, 0) => "orange",
            (255, 255, 0) => "yellow",
            (0, 0, 255) => "blue",
            (255, 0, 0) => "red",
            (64, 224, 208) => "turquoise",
            (255, 0, 255) => "magenta",
            (64, 64, 64) => "dark grey",
            (0, 200, 0) => "green",
            _ => "?",
        };
        let empty = format!("{} → {}", named(empty_color(0.0)), named(empty_color(1.0)));
        let occupied: Vec<&str> = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]
            .iter()
            .map(|m| named(occupied_color(*m)))
            .collect();
        for part in [
            format!("belief of empty {empty}"),
            format!("belief of occupied {}", occupied.join(" → ")),
            format!("unknown {}", named(UNKNOWN)),
            format!("LiDAR points {}", named(POINT)),
        ] {
            assert!(COLOURS.contains(&part), "{part} not in {COLOURS}");
        }
        // The two scales share no colour.
        assert_ne!(empty_color(1.0), occupied_color(1.0));
    }
    use dsgrid_fusion::{CellMass, GridGeometry, Mass};

    /// No belief of empty looks like any belief of occupied: every pair of the two scales
    /// (and unknown against both) lies at least 100 apart in RGB.
    #[test]
    fn the_empty_and_occupied_scales_share_no_colour() {
        let d = |a: (u8, u8, u8), b: (u8, u8, u8)| {
            let c = |x: u8, y: u8| (f64::from(x) - f64::from(y)).powi(2);
            (c(a.0, b.0) + c(a.1, b.1) + c(a.2, b.2)).sqrt()
        };
        let scale = |f: fn(f64) -> (u8, u8, u8)| (0..=256).map(move |k| f(k as f64 / 256.0));
        let nearest = scale(empty_color)
            .flat_map(|e| scale(occupied_color).map(move |o| d(e, o)))
            .fold(f64::INFINITY, f64::min);
        assert!(nearest >= 100.0, "{nearest}");
        for c in scale(empty_color).chain(scale(occupied_color)) {
            assert!(d(c, UNKNOWN) >= 100.0, "{c:?}");
        }
    }

    #[test]
    fn colours_follow_the_states() {
        let g = GridGeometry::centered(0.0, 0.0, 4.0, 4.0, 0.1);
        let mut grid = EvidentialGrid::new(g, 0.98);
        let occ = g.index_of(0.55, 0.55).unwrap() as u32;
        let free = g.index_of(-1.05, -1.05).unwrap() as u32;
        grid.fuse(&[
            CellMass {
                index: occ.min(free),
                mass: if occ < free {
                    Mass::occupied(0.9)
                } else {
                    Mass::free(0.9)
                },
            },
            CellMass {
                index: occ.max(free),
                mass: if occ < free {
                    Mass::free(0.9)
                } else {
                    Mass::occupied(0.9)
                },
            },
        ]);
        let view = View {
            center_x: 0.0,
            center_y: 0.0,
            size_m: 4.0,
            scale: 1,
        };
        let img = render(&grid, &[Point3::new(1.55, -1.55, 0.0)], &view);
        assert_eq!((img.width, img.height), (40, 40));
        // Cell (0.5..0.6, 0.5..0.6) → column 25, row from the top 40 − 1 − 25 = 14.
        assert_eq!(
            img.get(25, 14),
            occupied_color(grid.mass_at(occ as usize).occupied)
        );
        assert_eq!(
            img.get(9, 40 - 1 - 9),
            empty_color(grid.mass_at(free as usize).free)
        );
        assert_ne!(occupied_color(0.9), empty_color(0.9));
        assert_eq!(img.get(5, 3), UNKNOWN);
        assert_eq!(img.get(35, 40 - 1 - 4), POINT);
        assert_eq!(img.get(20, 7), GRID_LINE); // x = 0 m line
    }
}
