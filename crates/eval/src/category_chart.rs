//! A chart of named cases — values that have no order or distance between them (the
//! experiments' scenes, a sweep's distinct conditions) — as grouped points with their
//! intervals, or as grouped bars of counts, never as lines between cases.
//!
//! Each category gets a slot on the x axis, labelled with its name; within a slot the series
//! sit side by side in a fixed order, each in its colour, with its legend entry in the column
//! beside the chart ([`crate::legend`]). A value that is missing (NaN) leaves its place empty.
//! Bars carry their value above them, so a count a claim rests on can be read off exactly.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::legend::{self, Entry, Mark};
use crate::plot::Figure;

const FONT: &str = "sans-serif";
/// The share of a slot the series of a category take together.
const GROUP: f64 = 0.8;

/// One series of a category chart: a value per category, in the categories' order.
#[derive(Debug, Clone, PartialEq)]
pub struct CategorySeries {
    /// Legend label.
    pub label: String,
    /// One value per category; NaN where the series has none.
    pub values: Vec<f64>,
    /// Per category the interval (low, high) about the value, drawn as a whisker; empty for
    /// none, NaN bounds where one category has none.
    pub intervals: Vec<(f64, f64)>,
    /// Colour (RGB).
    pub color: (u8, u8, u8),
}

/// A chart over named categories.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CategoryChart {
    /// Title above the plot.
    pub title: String,
    /// What the categories are (the x axis's label).
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The categories' names, left to right.
    pub categories: Vec<String>,
    /// The series.
    pub series: Vec<CategorySeries>,
    /// Bars from zero (counts) with their values written above; else points.
    pub bars: bool,
    /// Logarithmic y axis (values ≤ 0 are left out; not with bars).
    pub log_y: bool,
    /// Horizontal reference lines (y, label), dashed grey; one with an empty label stays out
    /// of the legend (the second of a ±margin pair).
    pub reference_lines: Vec<(f64, String)>,
}

impl CategoryChart {
    /// The x position of series `s` within category `c`'s slot.
    pub fn x(&self, c: usize, s: usize) -> f64 {
        let k = self.series.len().max(1) as f64;
        c as f64 - GROUP / 2.0 + GROUP / k * (s as f64 + 0.5)
    }

    fn drawable(&self, y: f64) -> bool {
        y.is_finite() && (!self.log_y || y > 0.0)
    }

    /// The y range: every value, interval bound and reference line, padded (from zero for bars).
    fn y_range(&self) -> (f64, f64) {
        let values = self.series.iter().flat_map(|s| {
            s.values
                .iter()
                .copied()
                .chain(s.intervals.iter().flat_map(|&(a, b)| [a, b]))
        });
        let refs = self.reference_lines.iter().map(|r| r.0);
        let (mut lo, mut hi) = values
            .chain(refs)
            .filter(|v| self.drawable(*v))
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
        if lo > hi {
            (lo, hi) = (if self.log_y { 0.1 } else { 0.0 }, 1.0);
        }
        if self.log_y {
            return (lo / 2.0, hi * 2.0);
        }
        let pad = ((hi - lo) * 0.08).max(1e-9);
        let lo = if self.bars && lo >= 0.0 {
            0.0
        } else {
            lo - pad
        };
        // Bars get room for the numbers above them.
        let top = if self.bars { 2.0 * pad } else { pad };
        (lo, hi + top)
    }

    fn legend_entries(&self) -> Vec<Entry> {
        let refs = self
            .reference_lines
            .iter()
            .filter(|r| !r.1.is_empty())
            .map(|(_, label)| Entry {
                mark: Mark::Line {
                    color: (110, 110, 110),
                    dashed: true,
                },
                label: label.clone(),
            });
        let series = self.series.iter().map(|s| Entry {
            mark: if self.bars {
                Mark::Square(s.color)
            } else {
                Mark::Point(s.color)
            },
            label: s.label.clone(),
        });
        refs.chain(series).collect()
    }
}

impl Figure for CategoryChart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let entries = self.legend_entries();
        let (plot, legend_area) = legend::split(area, &entries);
        if let Some(l) = &legend_area {
            legend::draw(l, &entries)?;
        }
        let (y0, y1) = self.y_range();
        let x_range = -0.5..(self.categories.len().max(1) as f64 - 0.5);
        let mut builder = ChartBuilder::on(&plot);
        builder
            .caption(&self.title, (FONT, 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64);
        macro_rules! body {
            ($ctx:expr) => {{
                let mut ctx = $ctx;
                let n = self.categories.len().max(1);
                ctx.configure_mesh()
                    .disable_x_mesh()
                    .x_labels(4 * n + 4)
                    .x_label_formatter(&|v: &f64| self.category_at(*v))
                    .y_label_formatter(&|v: &f64| {
                        crate::plot::tick(*v, (y1 - y0).abs(), self.log_y)
                    })
                    .x_desc(&self.x_label)
                    .y_desc(&self.y_label)
                    .label_style((FONT, 13))
                    .axis_desc_style((FONT, 14))
                    .light_line_style(RGBColor(235, 235, 235))
                    .draw()
                    .map_err(|e| e.to_string())?;
                self.marks(&mut ctx, (y0, y1))
            }};
        }
        if self.log_y {
            body!(builder
                .build_cartesian_2d(x_range, (y0..y1).log_scale())
                .map_err(|e| e.to_string())?)
        } else {
            body!(builder
                .build_cartesian_2d(x_range, y0..y1)
                .map_err(|e| e.to_string())?)
        }
    }
}

impl CategoryChart {
    /// The name of the category at x (an integer), else nothing.
    fn category_at(&self, v: f64) -> String {
        let i = v.round();
        if (v - i).abs() > 1e-6 || i < 0.0 {
            return String::new();
        }
        self.categories.get(i as usize).cloned().unwrap_or_default()
    }

    /// The reference lines, whiskers, bars or points and the bars' numbers.
    fn marks<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
        &self,
        ctx: &mut ChartContext<'a, DB, CT>,
        (y0, y1): (f64, f64),
    ) -> Result<(), String> {
        let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let n = self.categories.len().max(1);
        let grey = RGBColor(110, 110, 110);
        for (v, _) in &self.reference_lines {
            ctx.draw_series(DashedLineSeries::new(
                vec![(-0.5, *v), (n as f64 - 0.5, *v)],
                6,
                4,
                ShapeStyle::from(&grey).stroke_width(1),
            ))
            .map_err(s)?;
        }
        let half = GROUP / self.series.len().max(1) as f64 * 0.4;
        let base = if self.log_y { y0 } else { 0.0f64.max(y0) };
        for (k, series) in self.series.iter().enumerate() {
            let (r, g, b) = series.color;
            let color = RGBColor(r, g, b);
            for (c, &v) in series.values.iter().enumerate().take(n) {
                let x = self.x(c, k);
                if let Some(&(lo, hi)) = series.intervals.get(c) {
                    if self.drawable(lo) && self.drawable(hi) {
                        let whisker = color.stroke_width(2);
                        ctx.draw_series([
                            PathElement::new(vec![(x, lo), (x, hi)], whisker),
                            PathElement::new(
                                vec![(x - half / 2.0, lo), (x + half / 2.0, lo)],
                                whisker,
                            ),
                            PathElement::new(
                                vec![(x - half / 2.0, hi), (x + half / 2.0, hi)],
                                whisker,
                            ),
                        ])
                        .map_err(s)?;
                    }
                }
                if !self.drawable(v) {
                    continue;
                }
                if self.bars {
                    ctx.draw_series(std::iter::once(Rectangle::new(
                        [(x - half, base), (x + half, v)],
                        color.filled(),
                    )))
                    .map_err(s)?;
                    let label = crate::output::sig(v);
                    let lift = (y1 - y0) * 0.015;
                    ctx.draw_series(std::iter::once(Text::new(
                        label,
                        (x - half, v + lift),
                        (FONT, 12).into_font().color(&BLACK),
                    )))
                    .map_err(s)?;
                } else {
                    ctx.draw_series(std::iter::once(Circle::new((x, v), 5, color.filled())))
                        .map_err(s)?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(bars: bool) -> CategoryChart {
        CategoryChart {
            title: "t".into(),
            x_label: "case".into(),
            y_label: "runs".into(),
            categories: vec!["a".into(), "b".into(), "c".into()],
            series: vec![
                CategorySeries {
                    label: "one".into(),
                    values: vec![1.0, f64::NAN, 3.0],
                    intervals: vec![(0.5, 1.5), (f64::NAN, f64::NAN), (2.0, 4.0)],
                    color: (200, 0, 0),
                },
                CategorySeries {
                    label: "two".into(),
                    values: vec![2.0, 5.0, 0.0],
                    intervals: Vec::new(),
                    color: (0, 0, 200),
                },
            ],
            bars,
            ..Default::default()
        }
    }

    #[test]
    fn series_sit_side_by_side_within_their_category() {
        let c = chart(false);
        assert!((c.x(1, 0) - 0.8).abs() < 1e-12 && (c.x(1, 1) - 1.2).abs() < 1e-12);
        assert!(c.x(0, 1) < c.x(1, 0));
        assert_eq!(c.category_at(2.0), "c");
        assert_eq!(c.category_at(1.5), "");
        assert_eq!(c.category_at(3.0), "");
    }

    #[test]
    fn the_range_holds_every_value_and_interval_and_bars_start_at_zero() {
        let (lo, hi) = chart(false).y_range();
        // Points: padded below the lowest value (0), so it is not on the frame.
        assert!(lo < 0.0 && hi > 5.0, "{lo} {hi}");
        let (lo, hi) = chart(true).y_range();
        assert_eq!(lo, 0.0);
        assert!(hi > 5.0, "{hi}");
    }

    #[test]
    fn each_drawn_value_is_where_its_category_is() {
        crate::plot::register_font();
        let (w, h) = (700u32, 300u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        let c = chart(true);
        {
            let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            c.draw(&area).unwrap();
        }
        // The blue bars: the tallest (5 runs) over the middle category.
        let blue: Vec<(u32, u32)> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let p = ((y * w + x) * 3) as usize;
                buf[p] < 30 && buf[p + 1] < 30 && buf[p + 2] > 170
            })
            .collect();
        let top = blue.iter().map(|p| p.1).min().unwrap();
        let xs: Vec<u32> = blue.iter().filter(|p| p.1 == top).map(|p| p.0).collect();
        let mid = xs.iter().sum::<u32>() / xs.len() as u32;
        assert!(mid > w / 3 && mid < w * 62 / 100, "{mid}");
    }
}
