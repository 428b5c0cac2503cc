//! A chart's legend, drawn in a column of its own beside the plot so that it never covers
//! data.
//!
//! A chart lists its entries ([`Entry`]: what each mark means), [`split`] cuts the column off
//! the right of its area (as wide as the longest label needs, at most [`MAX_SHARE`] of the
//! area, long labels wrapped to fit), and [`draw`] fills it: each entry's mark beside its
//! label, top to bottom.

use plotters::coord::Shift;
use plotters::prelude::*;

/// The most of a chart's width its legend may take; longer labels wrap.
pub const MAX_SHARE: f64 = 0.42;

const FONT: &str = "sans-serif";
const FONT_PX: u32 = 13;
/// Space before a label: the mark and a gap, px.
const MARK_PX: i32 = 30;
/// Space between entries and around the column, px.
const PAD_PX: i32 = 6;
/// Where the first entry starts: below the chart's title, px.
const TOP_PX: i32 = 44;

/// What a legend entry's mark looks like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mark {
    /// A line in a colour, dashed or solid.
    Line {
        /// RGB.
        color: (u8, u8, u8),
        /// Dashed (else solid).
        dashed: bool,
    },
    /// A filled circle (a point).
    Point((u8, u8, u8)),
    /// A filled triangle (a result off the scale).
    Triangle((u8, u8, u8)),
    /// A filled square (a bar).
    Square((u8, u8, u8)),
}

/// One legend entry: a mark and what it stands for.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The mark.
    pub mark: Mark,
    /// Its label.
    pub label: String,
}

fn style() -> TextStyle<'static> {
    (FONT, FONT_PX).into_font().color(&BLACK)
}

/// The width `text` takes on `area`, px (the font's own metrics; a backend that cannot say
/// gets 7 px a character).
fn width<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, text: &str) -> i32 {
    area.estimate_text_size(text, &style())
        .map(|(w, _)| w as i32)
        .unwrap_or(7 * text.chars().count() as i32)
}

/// `label` in lines of at most `max_px`, broken at spaces (a word longer than a line is
/// kept whole).
fn wrap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
    max_px: i32,
) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in label.split_whitespace() {
        let candidate = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if !line.is_empty() && width(area, &candidate) > max_px {
            lines.push(std::mem::replace(&mut line, word.to_string()));
        } else {
            line = candidate;
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// Cuts the legend's column off the right of `area` for `entries`: (the plot's area, the
/// legend's). No entries: the whole area and an empty legend.
pub fn split<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> (DrawingArea<DB, Shift>, Option<DrawingArea<DB, Shift>>) {
    if entries.is_empty() {
        return (area.clone(), None);
    }
    let (w, _) = area.dim_in_pixel();
    let longest = entries
        .iter()
        .map(|e| width(area, &e.label))
        .max()
        .unwrap_or(0);
    let column = (longest + MARK_PX + 2 * PAD_PX).min((f64::from(w) * MAX_SHARE) as i32);
    let (plot, legend) = area.split_horizontally(w as i32 - column.max(0));
    (plot, Some(legend))
}

/// Draws `entries` into `legend` (from [`split`]), top to bottom.
pub fn draw<DB: DrawingBackend>(
    legend: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Result<(), String> {
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (w, h) = legend.dim_in_pixel();
    let text_px = w as i32 - MARK_PX - PAD_PX;
    let line_px = FONT_PX as i32 + 3;
    let mut y = TOP_PX;
    for entry in entries {
        let lines = wrap(legend, &entry.label, text_px);
        if y + line_px > h as i32 {
            break;
        }
        let mid = (PAD_PX + 2, y + line_px / 2);
        let color = |(r, g, b): (u8, u8, u8)| RGBColor(r, g, b);
        match entry.mark {
            Mark::Line { color: c, dashed } => {
                let stroke = color(c).stroke_width(2);
                if dashed {
                    for k in 0..3 {
                        let x = mid.0 + 7 * k;
                        legend
                            .draw(&PathElement::new(vec![(x, mid.1), (x + 4, mid.1)], stroke))
                            .map_err(s)?;
                    }
                } else {
                    legend
                        .draw(&PathElement::new(
                            vec![(mid.0, mid.1), (mid.0 + 18, mid.1)],
                            stroke,
                        ))
                        .map_err(s)?;
                }
            }
            Mark::Point(c) => legend
                .draw(&Circle::new((mid.0 + 9, mid.1), 4, color(c).filled()))
                .map_err(s)?,
            Mark::Triangle(c) => legend
                .draw(&TriangleMarker::new(
                    (mid.0 + 9, mid.1),
                    6,
                    color(c).filled(),
                ))
                .map_err(s)?,
            Mark::Square(c) => legend
                .draw(&Rectangle::new(
                    [(mid.0 + 3, mid.1 - 6), (mid.0 + 15, mid.1 + 6)],
                    color(c).filled(),
                ))
                .map_err(s)?,
        }
        for line in &lines {
            legend
                .draw(&Text::new(line.clone(), (MARK_PX, y + 2), style()))
                .map_err(s)?;
            y += line_px;
        }
        y += PAD_PX;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(labels: &[&str]) -> Vec<Entry> {
        labels
            .iter()
            .map(|l| Entry {
                mark: Mark::Point((200, 0, 0)),
                label: (*l).into(),
            })
            .collect()
    }

    #[test]
    fn the_column_fits_the_longest_label_and_at_most_its_share() {
        crate::plot::register_font();
        let mut buf = vec![255u8; 600 * 300 * 3];
        let area = BitMapBackend::with_buffer(&mut buf, (600, 300)).into_drawing_area();
        let (plot, legend) = split(&area, &entries(&["a", "median"]));
        let legend = legend.expect("a legend");
        let (lw, _) = legend.dim_in_pixel();
        assert_eq!(plot.dim_in_pixel().0 + lw, 600);
        assert!(lw as i32 >= width(&area, "median") + MARK_PX, "{lw}");
        assert!(lw < 150, "{lw}");
        let long = "reshape, 4.5 m object: never converged in 90 of 100 runs, and more words";
        let (_, legend) = split(&area, &entries(&[long]));
        let lw = legend.expect("a legend").dim_in_pixel().0;
        assert_eq!(lw, (600.0 * MAX_SHARE) as u32);
        let (plot, none) = split(&area, &[]);
        assert!(none.is_none());
        assert_eq!(plot.dim_in_pixel(), (600, 300));
    }

    #[test]
    fn long_labels_wrap_at_spaces_within_the_width() {
        crate::plot::register_font();
        let mut buf = vec![255u8; 400 * 200 * 3];
        let area = BitMapBackend::with_buffer(&mut buf, (400, 200)).into_drawing_area();
        let label = "lose, 4.5 m object: never converged in 53 of 100 runs";
        let lines = wrap(&area, label, 120);
        assert!(lines.len() >= 3, "{lines:?}");
        assert_eq!(lines.join(" "), label);
        assert!(lines.iter().all(|l| width(&area, l) <= 120), "{lines:?}");
        assert_eq!(wrap(&area, "short", 120), vec!["short".to_string()]);
    }

    #[test]
    fn the_legend_draws_inside_its_column_only() {
        crate::plot::register_font();
        let (w, h) = (500u32, 200u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let all = [
                Entry {
                    mark: Mark::Line {
                        color: (0, 0, 200),
                        dashed: true,
                    },
                    label: "DS per point".into(),
                },
                Entry {
                    mark: Mark::Triangle((200, 0, 0)),
                    label: "never converged in 3 of 100 runs".into(),
                },
            ];
            let (_, legend) = split(&area, &all);
            draw(&legend.unwrap(), &all).unwrap();
        }
        let x_min = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| buf[((y * w + x) * 3) as usize] != 255)
            .map(|(x, _)| x)
            .min()
            .expect("something drawn");
        assert!(x_min >= w / 2, "{x_min}");
    }
}
