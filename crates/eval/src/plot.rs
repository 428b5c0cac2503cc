//! Thesis-style figures with plotters, each written as PNG and SVG.
//!
//! Text is drawn with a bundled font (Ubuntu Light, from `epaint_default_fonts`), so no
//! system font or graphics library is needed.

use std::path::Path;
use std::sync::Once;

use dsgrid_io::temp::TempFile;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::legend::{self, Entry, Mark};
use crate::EvalError;

/// One curve of a line chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Colour (RGB).
    pub color: (u8, u8, u8),
    /// Drawn dashed, so that a curve under it shows through (two methods that nearly agree).
    pub dashed: bool,
}

/// A line chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineChart {
    /// Title above the plot.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Horizontal reference lines (y, label), drawn dashed in grey.
    pub reference_lines: Vec<(f64, String)>,
    /// Logarithmic y axis (values ≤ 0 are left out).
    pub log_y: bool,
    /// Logarithmic x axis (values ≤ 0 are left out).
    pub log_x: bool,
    /// Every point drawn as a marker; a series of fewer than three points then gets no
    /// line (a line through two measured points would invent the values between them).
    pub markers: bool,
    /// Results that have no value on the y axis (a run that never converged): drawn as a
    /// labelled triangle in a band above the data (stacked where several share an x), each
    /// in the legend.
    pub off_scale: Vec<OffScale>,
    /// Shaded intervals (a confidence interval about a series), drawn under the curves.
    pub bands: Vec<Band>,
}

impl LineChart {
    /// Whether the point (x, y) can be drawn: finite, and positive on a log axis.
    fn drawable(&self, x: f64, y: f64) -> bool {
        x.is_finite() && y.is_finite() && (!self.log_y || y > 0.0) && (!self.log_x || x > 0.0)
    }
}

/// A shaded interval over x: (x, low, high) in drawing order, in a colour (drawn light).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// (x, low, high) points.
    pub points: Vec<(f64, f64, f64)>,
    /// Colour (RGB) of the series it belongs to.
    pub color: (u8, u8, u8),
}

/// A result off the chart's y scale at `x`: drawn at the top edge, labelled in the legend
/// (e.g. "never converged: 99 of 100 runs").
#[derive(Debug, Clone, PartialEq)]
pub struct OffScale {
    /// Where on the x axis.
    pub x: f64,
    /// What it stands for, with its count.
    pub label: String,
    /// Marker colour.
    pub color: (u8, u8, u8),
}

/// A heat map over a regular (x, y) grid: `values[row][col]`, row = y index from the bottom.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// x range covered by the columns.
    pub x_range: (f64, f64),
    /// y range covered by the rows.
    pub y_range: (f64, f64),
    /// Values, rows bottom to top.
    pub values: Vec<Vec<f64>>,
    /// Value mapped to the lowest and highest colour.
    pub value_range: (f64, f64),
    /// What the colour stands for, with its unit: the title of the colour bar drawn beside
    /// the map (empty: no colour bar).
    pub value_label: String,
}

/// Width of a heat map's colour bar column, px.
const COLOUR_BAR_PX: u32 = 92;

/// Colours used across figures, one per algorithm or variant.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (148, 103, 189),
    (255, 127, 14),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
];

const FONT: &str = "sans-serif";

/// Registers the bundled font for the figures' text (once).
pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            // The bundled font is valid TrueType; a failure would only drop text.
            let _ = plotters::style::register_font(FONT, style, epaint_default_fonts::UBUNTU_LIGHT);
        }
    });
}

/// A drawing error on `path`, in words: a backend's I/O failure (a full disk, a missing
/// folder) reads as the operating system's message, not as the backend's debug text
/// (`Drawing backend error: ImageError(IoError(Os { … message: "No space left on device" }))`).
pub(crate) fn err(path: &Path, e: impl std::fmt::Display) -> EvalError {
    let text = e.to_string();
    // The OS message inside the backend's debug text: `Os { … message: "…" }` or
    // `Custom { kind: …, error: "…" }`.
    let io = text.contains("IoError") || text.contains("Os {") || text.contains("Custom {");
    let os = text
        .split_once("message: \"")
        .or_else(|| text.split_once("error: \""))
        .filter(|_| io)
        .map(|(_, rest)| rest.split('"').next().unwrap_or(rest).to_string());
    let message = match os {
        Some(os) if os.contains("No space left") || os.contains("os error 28") => {
            format!("cannot write: the disk is full ({os}); free some space or write elsewhere with --out")
        }
        Some(os) => format!("cannot write: {os}"),
        None => text,
    };
    EvalError::Plot {
        path: path.display().to_string(),
        message,
    }
}

/// Something drawable on any plotters backend.
pub trait Figure {
    /// Draws into `area`.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Writes a figure as `<stem>.png` (width × height px) and `<stem>.svg`, each under a
/// temporary name first.
pub fn write_figure(stem: &Path, size: (u32, u32), figure: &impl Figure) -> Result<(), EvalError> {
    register_font();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let tmp_png = TempFile::new(&png);
    {
        let root = BitMapBackend::new(tmp_png.path(), size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&png, e))?;
        figure.draw(&root).map_err(|e| err(&png, e))?;
        root.present().map_err(|e| err(&png, e))?;
    }
    // The SVG is drawn in memory and written through an open temporary file.
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&svg, e))?;
        figure.draw(&root).map_err(|e| err(&svg, e))?;
        root.present().map_err(|e| err(&svg, e))?;
    }
    tmp_png.commit().map_err(|e| err(&png, e))?;
    dsgrid_io::temp::write_atomic(&svg, text.as_bytes()).map_err(|e| err(&svg, e))
}

/// Figures laid out in a grid of panels.
pub struct Panels<'a, T> {
    /// The panels, row by row.
    pub items: &'a [T],
    /// Panels per row.
    pub columns: usize,
}

impl<T: Figure> Figure for Panels<'_, T> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let cols = self.columns.max(1);
        let rows = self.items.len().div_ceil(cols).max(1);
        for (a, item) in area.split_evenly((rows, cols)).iter().zip(self.items) {
            item.draw(a)?;
        }
        Ok(())
    }
}

/// Writes figures as panels of one image, `columns` per row, each panel `panel` px.
pub fn write_panels<T: Figure>(
    stem: &Path,
    items: &[T],
    columns: usize,
    panel: (u32, u32),
) -> Result<(), EvalError> {
    let cols = columns.max(1);
    let rows = items.len().div_ceil(cols).max(1);
    write_figure(
        stem,
        (panel.0 * cols as u32, panel.1 * rows as u32),
        &Panels {
            items,
            columns: cols,
        },
    )
}

/// How many off-scale results share the x that has most of them (stacked in the band).
fn off_scale_stack(chart: &LineChart) -> usize {
    chart
        .off_scale
        .iter()
        .map(|o| chart.off_scale.iter().filter(|p| p.x == o.x).count())
        .max()
        .unwrap_or(0)
}

/// The chart's ranges: the data's, padded so that no marker sits on the frame, with a band
/// above the data for the off-scale results; and the top of the data (where that band
/// starts).
fn bounds(chart: &LineChart) -> ((f64, f64), (f64, f64), f64) {
    let bands = chart
        .bands
        .iter()
        .flat_map(|b| b.points.iter().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]));
    let pts = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .chain(bands)
        .filter(|p| chart.drawable(p.0, p.1));
    let refs = chart
        .reference_lines
        .iter()
        .map(|r| r.0)
        .filter(|v| !chart.log_y || *v > 0.0);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    for o in chart
        .off_scale
        .iter()
        .filter(|o| o.x.is_finite() && (!chart.log_x || o.x > 0.0))
    {
        x0 = x0.min(o.x);
        x1 = x1.max(o.x);
    }
    for v in refs {
        y0 = y0.min(v);
        y1 = y1.max(v);
    }
    if x0 > x1 {
        (x0, x1) = (0.0, 1.0);
    }
    if y0 > y1 {
        (y0, y1) = (if chart.log_y { 1e-3 } else { 0.0 }, 1.0);
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    let edge_marks = chart.markers || !chart.off_scale.is_empty();
    if chart.log_x {
        (x0, x1) = (x0 / 1.2, x1 * 1.2);
    } else if edge_marks {
        // A marker at the end of the range stays whole.
        let pad = (x1 - x0) * 0.03;
        (x0, x1) = (x0 - pad, x1 + pad);
    }
    let stack = off_scale_stack(chart) as f64;
    let top;
    if chart.log_y {
        (y0, y1) = (y0 / 2.0, y1 * 2.0);
        top = y1;
        if stack > 0.0 {
            y1 = top * 1.5f64.powf(stack);
        }
    } else {
        let pad = ((y1 - y0) * 0.05).max(1e-9);
        let span = y1 - y0 + 2.0 * pad;
        (y0, y1) = (
            if y0 >= 0.0 {
                0.0f64.max(y0 - pad)
            } else {
                y0 - pad
            },
            y1 + pad,
        );
        top = y1;
        if stack > 0.0 {
            y1 = top + span * 0.08 * stack;
        }
    }
    ((x0, x1), (y0, y1), top)
}

/// The legend's entries of a line chart, in drawing order: reference lines, labelled
/// series, off-scale results.
fn legend_entries(chart: &LineChart) -> Vec<Entry> {
    let grey = (110, 110, 110);
    let refs = chart.reference_lines.iter().map(|(_, label)| Entry {
        mark: Mark::Line {
            color: grey,
            dashed: true,
        },
        label: label.clone(),
    });
    let series = chart
        .series
        .iter()
        .filter(|s| !s.label.is_empty())
        .map(|s| Entry {
            mark: if chart.markers && s.points.len() < 3 {
                Mark::Point(s.color)
            } else {
                Mark::Line {
                    color: s.color,
                    dashed: s.dashed,
                }
            },
            label: s.label.clone(),
        });
    let off = chart.off_scale.iter().map(|o| Entry {
        mark: Mark::Triangle(o.color),
        label: o.label.clone(),
    });
    // A single unlabelled curve has no entry: no legend.
    refs.chain(series).chain(off).collect()
}

impl Figure for LineChart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_line_chart(area, self)
    }
}

/// Everything of a line chart inside its mesh: reference lines, bands, series and the
/// off-scale band, on linear or logarithmic axes alike.
fn draw_contents<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    ctx: &mut ChartContext<'a, DB, CT>,
    chart: &LineChart,
    ((x0, x1), (_, y1), top): ((f64, f64), (f64, f64), f64),
) -> Result<(), String> {
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    for (v, _) in &chart.reference_lines {
        let style = ShapeStyle::from(&RGBColor(110, 110, 110)).stroke_width(1);
        ctx.draw_series(DashedLineSeries::new(vec![(x0, *v), (x1, *v)], 6, 4, style))
            .map_err(s)?;
    }
    for band in &chart.bands {
        let (r, g, b) = band.color;
        let pts: Vec<(f64, f64, f64)> = band
            .points
            .iter()
            .copied()
            .filter(|p| p.2.is_finite() && chart.drawable(p.0, p.1))
            .collect();
        let outline: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (p.0, p.2))
            .chain(pts.iter().rev().map(|p| (p.0, p.1)))
            .collect();
        if pts.len() >= 2 {
            ctx.draw_series(std::iter::once(Polygon::new(
                outline,
                RGBColor(r, g, b).mix(0.18).filled(),
            )))
            .map_err(s)?;
        }
    }
    for series in &chart.series {
        let (r, g, b) = series.color;
        let color = RGBColor(r, g, b);
        let pts: Vec<(f64, f64)> = series
            .points
            .iter()
            .copied()
            .filter(|p| chart.drawable(p.0, p.1))
            .collect();
        let line = !chart.markers || pts.len() >= 3;
        let markers = if chart.markers {
            pts.clone()
        } else {
            Vec::new()
        };
        let stroke = color.stroke_width(2);
        match (line, series.dashed) {
            (false, _) => {}
            (true, false) => {
                ctx.draw_series(LineSeries::new(pts, stroke)).map_err(s)?;
            }
            (true, true) => {
                ctx.draw_series(DashedLineSeries::new(pts, 7, 5, stroke))
                    .map_err(s)?;
            }
        }
        ctx.draw_series(
            markers
                .into_iter()
                .map(|p| Circle::new(p, 4, color.filled())),
        )
        .map_err(s)?;
    }
    if chart.off_scale.is_empty() {
        return Ok(());
    }
    // Off-scale results: a band above the data, under a grey line; results at the same x
    // stack upwards from it.
    let rule = ShapeStyle::from(&RGBColor(150, 150, 150)).stroke_width(1);
    ctx.draw_series(std::iter::once(PathElement::new(
        vec![(x0, top), (x1, top)],
        rule,
    )))
    .map_err(s)?;
    let stack = off_scale_stack(chart) as f64;
    for (k, o) in chart.off_scale.iter().enumerate() {
        let (r, g, b) = o.color;
        let below = chart.off_scale[..k].iter().filter(|p| p.x == o.x).count() as f64;
        // Evenly in the band: the middle of its share of it.
        let share = (below + 0.5) / stack;
        let y = if chart.log_y {
            top * (y1 / top).powf(share)
        } else {
            top + (y1 - top) * share
        };
        ctx.draw_series(std::iter::once(TriangleMarker::new(
            (o.x, y),
            7,
            RGBColor(r, g, b).filled(),
        )))
        .map_err(s)?;
    }
    Ok(())
}

fn draw_line_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &LineChart,
) -> Result<(), String> {
    let ranges = bounds(chart);
    let ((x0, x1), (y0, y1), _) = ranges;
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let entries = legend_entries(chart);
    let (plot_area, legend_area) = legend::split(area, &entries);
    if let Some(legend_area) = &legend_area {
        legend::draw(legend_area, &entries)?;
    }
    let mut builder = ChartBuilder::on(&plot_area);
    builder
        .caption(&chart.title, (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64);
    macro_rules! body {
        ($ctx:expr) => {{
            let mut ctx = $ctx;
            let y_span = (y1 - y0).abs();
            let x_span = (x1 - x0).abs();
            ctx.configure_mesh()
                .x_desc(&chart.x_label)
                .y_desc(&chart.y_label)
                .x_label_formatter(&|v: &f64| tick(*v, x_span, chart.log_x))
                .y_label_formatter(&|v: &f64| {
                    // No tick in the off-scale band: it has no values.
                    if *v > ranges.2 * (1.0 + 1e-9) && !chart.off_scale.is_empty() {
                        String::new()
                    } else {
                        tick(*v, y_span, chart.log_y)
                    }
                })
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 14))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(s)?;
            draw_contents(&mut ctx, chart, ranges)?;
        }};
    }
    match (chart.log_x, chart.log_y) {
        (false, false) => body!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(s)?),
        (false, true) => body!(builder
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(s)?),
        (true, false) => body!(builder
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(s)?),
        (true, true) => body!(builder
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(s)?),
    }
    Ok(())
}

/// Tick label: integers for wide linear ranges, significant digits otherwise.
/// Tick label: on a log axis only the 1-2-3-5 values are labelled (the minor ticks stay
/// unlabelled so labels never overlap); on a linear axis one more decimal than the span
/// needs.
pub(crate) fn tick(v: f64, span: f64, log: bool) -> String {
    if log {
        if v <= 0.0 {
            return String::new();
        }
        let mantissa = v / 10f64.powf(v.log10().floor());
        if [1.0, 2.0, 5.0, 10.0]
            .iter()
            .any(|m| (mantissa - m).abs() < 1e-6)
        {
            if v >= 1.0 {
                format!("{v:.0}")
            } else {
                format!("{v}")
            }
        } else {
            String::new()
        }
    } else {
        let decimals = if span > 0.0 {
            (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
        } else {
            3
        };
        let text = format!("{v:.decimals$}");
        // A zero off by rounding reads as zero, not "-0.0".
        match text.strip_prefix('-') {
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
            _ => text,
        }
    }
}

impl Figure for HeatMap {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_heat_map(area, self)
    }
}

fn draw_heat_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    map: &HeatMap,
) -> Result<(), String> {
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (w, _) = area.dim_in_pixel();
    let area = if map.value_label.is_empty() || w <= 2 * COLOUR_BAR_PX {
        area.clone()
    } else {
        let (plot, bar) = area.split_horizontally(w - COLOUR_BAR_PX);
        draw_colour_bar(&bar, map)?;
        plot
    };
    let (x0, x1) = map.x_range;
    let (y0, y1) = map.y_range;
    let mut ctx = ChartBuilder::on(&area)
        .caption(&map.title, (FONT, 16))
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(s)?;
    ctx.configure_mesh()
        .disable_mesh()
        .x_desc(&map.x_label)
        .y_desc(&map.y_label)
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(s)?;
    let rows = map.values.len().max(1);
    let (lo, hi) = map.value_range;
    let span = (hi - lo).max(1e-12);
    for (r, row) in map.values.iter().enumerate() {
        let cols = row.len().max(1);
        let dy = (y1 - y0) / rows as f64;
        let dx = (x1 - x0) / cols as f64;
        ctx.draw_series(row.iter().enumerate().map(|(c, v)| {
            let t = ((v - lo) / span).clamp(0.0, 1.0);
            let color = ViridisRGB::get_color(t);
            let a = (x0 + c as f64 * dx, y0 + r as f64 * dy);
            let b = (a.0 + dx, a.1 + dy);
            Rectangle::new([a, b], color.filled())
        }))
        .map_err(s)?;
    }
    Ok(())
}

/// A heat map's colour bar: the ramp from its lowest value (bottom) to its highest (top),
/// the two ends and the middle labelled, under the map's `value_label`.
fn draw_colour_bar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, Shift>,
    map: &HeatMap,
) -> Result<(), String> {
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (_, h) = bar.dim_in_pixel();
    let (top, bottom) = (44i32, h as i32 - 48);
    if bottom <= top {
        return Ok(());
    }
    let style = (FONT, 12).into_font().color(&BLACK);
    bar.draw(&Text::new(
        map.value_label.clone(),
        (4, top - 18),
        style.clone(),
    ))
    .map_err(s)?;
    let x = (8, 26);
    let steps = (bottom - top).max(1);
    for k in 0..steps {
        let t = 1.0 - f64::from(k) / f64::from(steps - 1).max(1.0);
        bar.draw(&Rectangle::new(
            [(x.0, top + k), (x.1, top + k + 1)],
            ViridisRGB::get_color(t).filled(),
        ))
        .map_err(s)?;
    }
    let (lo, hi) = map.value_range;
    for (t, v) in [(0.0, lo), (0.5, 0.5 * (lo + hi)), (1.0, hi)] {
        let y = bottom - (t * f64::from(bottom - top)) as i32;
        bar.draw(&PathElement::new(vec![(x.1, y), (x.1 + 4, y)], BLACK))
            .map_err(s)?;
        bar.draw(&Text::new(
            crate::output::sig(v),
            (x.1 + 7, y - 6),
            style.clone(),
        ))
        .map_err(s)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_carry_the_digits_their_span_needs_and_zero_reads_as_zero() {
        assert_eq!(tick(-2.2e-17, 1.6, false), "0.0");
        assert_eq!(tick(0.25, 1.6, false), "0.2");
        assert_eq!(tick(-0.4, 1.6, false), "-0.4");
        assert_eq!(tick(1234.0, 5000.0, false), "1234");
        assert_eq!(tick(20.0, 100.0, true), "20");
        assert_eq!(tick(30.0, 100.0, true), "");
    }

    #[test]
    fn a_full_disk_reads_as_the_os_message() {
        let debug = r#"Drawing backend error: ImageError(IoError(Os { code: 28, kind: StorageFull, message: "No space left on device" }))"#;
        let e = err(Path::new("out/a.png"), debug).to_string();
        assert!(
            e.contains("out/a.png")
                && e.contains("cannot write: the disk is full (No space left on device)"),
            "{e}"
        );
        assert!(!e.contains("ImageError"), "{e}");
        // The form the issue met: an I/O error wrapped by the image encoder.
        let debug = r#"Drawing backend error: ImageError(IoError(Custom { kind: Other, error: "No space left on device (os error 28)" }))"#;
        let e = err(Path::new("out/b.png"), debug).to_string();
        assert!(
            e.starts_with("out/b.png: ")
                && e.contains("the disk is full (No space left on device (os error 28))"),
            "{e}"
        );
        assert!(!e.contains("Custom"), "{e}");
        let debug = r#"Drawing backend error: ImageError(IoError(Os { code: 13, kind: PermissionDenied, message: "Permission denied" }))"#;
        let e = err(Path::new("c.png"), debug).to_string();
        assert!(e.contains("cannot write: Permission denied"), "{e}");
        let e = err(Path::new("a.png"), "no frames").to_string();
        assert!(e.contains("no frames"), "{e}");
    }
}
