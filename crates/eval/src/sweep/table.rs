//! A sweep's results from its item files: the tidy table, the table per point, a figure per
//! metric and axis, and a report. Built from the folder alone ([`merge`]), so a sweep run
//! whole and one run as shards and merged give the same files, bit for bit (the timing
//! columns aside, which measure the machine).
//!
//! - `results.csv`: a row per item — `item`, `point`, `seed`, the axes' values (as the
//!   sweep file gave them), every metric (its unit in its name), `item_s`.
//! - `summary.csv`: a row per point — the axes' values, then per metric its mean, standard
//!   deviation (n − 1), count of items with a value (a metric can be NaN: a tracker that
//!   never converged) and the 95 % confidence interval of the mean (Student's t).
//! - `figures/<metric>_vs_<axis>.{png,svg}`: the metric's mean against the axis, with its
//!   95 % interval as a band; with two or more axes a line per value of another axis (the
//!   first other axis), the rest pooled.

use std::collections::BTreeMap;
use std::path::Path;

use dsgrid_sim::export::csv_fields as fields;

use super::folder::{Folder, Manifest};
use super::item;
use crate::drive::tracking::track::Sample;
use crate::plot::{write_figure, Band, LineChart, Series, PALETTE};
use crate::EvalError;

/// Two-sided 95 % quantiles of Student's t for 1..=30 degrees of freedom (beyond: 1.96).
const T95: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// Most lines a figure draws (a second axis with more values is pooled instead).
const MAX_LINES: usize = 8;

/// Mean, standard deviation, count and 95 % interval of the finite values of `v`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// Mean (NaN when no value).
    pub mean: f64,
    /// Sample standard deviation (NaN below two values).
    pub std: f64,
    /// Values counted.
    pub n: usize,
    /// Half-width of the 95 % interval of the mean (NaN below two values).
    pub ci95: f64,
}

impl Stats {
    /// The statistics of the finite values among `values`.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Stats {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        let n = v.len();
        let mean = if n == 0 {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / n as f64
        };
        let std = if n < 2 {
            f64::NAN
        } else {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        };
        let t = T95.get(n.saturating_sub(2)).copied().unwrap_or(1.96);
        Stats {
            mean,
            std,
            n,
            ci95: t * std / (n as f64).sqrt(),
        }
    }
}

/// A sweep's `results.csv` read back (what the experiments that are sweeps draw from).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The file it was read from.
    pub source: String,
    /// The column names.
    pub header: Vec<String>,
    /// The rows, a field per column.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// The index of the column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The index of the column `name`, or an error naming the file and the column.
    pub fn require(&self, name: &str) -> Result<usize, EvalError> {
        self.column(name).ok_or_else(|| EvalError::Sweep {
            file: self.source.clone(),
            message: format!("expected a column {name}"),
        })
    }

    /// Row `row`'s value in column `col` as a number (NaN when it is not one).
    pub fn value(&self, row: usize, col: usize) -> f64 {
        self.rows
            .get(row)
            .and_then(|r| r.get(col))
            .map_or(f64::NAN, |v| number(v))
    }
}

/// A field as a number: NaN when it is not one (a metric that could not be measured).
fn number(field: &str) -> f64 {
    field.parse().unwrap_or(f64::NAN)
}

/// The file of a sweep's tracker samples ([`super::folder::SERIES_HEADER`]).
pub const SERIES: &str = "series.csv";

/// Most movers a sample row may name (a bound on what a damaged file can allocate).
const MAX_MOVERS: usize = 10_000;

/// Reads a sweep's `series.csv`: per item, per mover, its samples frame by frame (an item
/// without samples has none). The error names the file and the line.
pub fn read_series(path: &Path, items: usize) -> Result<Vec<Vec<Vec<Sample>>>, EvalError> {
    let text = read_text(path)?;
    // `line` is 1-based: the header is line 1.
    let bad = |line: usize, message: String| EvalError::Sweep {
        file: format!("{}:{line}", path.display()),
        message,
    };
    let mut lines = text.lines();
    if lines.next() != Some(super::folder::SERIES_HEADER) {
        return Err(bad(
            1,
            format!("expected the columns {}", super::folder::SERIES_HEADER),
        ));
    }
    let mut out: Vec<Vec<Vec<Sample>>> = vec![Vec::new(); items];
    // Every field is a number (no quoting): a row is split where it stands, no table built.
    for (l, row) in lines.enumerate() {
        let mut v = [f64::NAN; 12];
        let mut n = 0;
        for field in row.split(',') {
            if n < v.len() {
                v[n] = number(field);
            }
            n += 1;
        }
        let index = |x: f64| (x >= 0.0 && x.fract() == 0.0).then_some(x as usize);
        let (Some(k), Some(m), 12) = (index(v[0]), index(v[1]), n) else {
            return Err(bad(
                l + 2,
                "expected 12 fields, the first two an item and a mover index".into(),
            ));
        };
        if k >= items || m >= MAX_MOVERS {
            return Err(bad(
                l + 2,
                format!("expected an item below {items} and a mover below {MAX_MOVERS}"),
            ));
        }
        let movers = &mut out[k];
        if movers.len() <= m {
            movers.resize(m + 1, Vec::new());
        }
        movers[m].push(Sample {
            time: v[2],
            truth: [v[3], v[4]],
            estimate: [v[5], v[6]],
            detected: v[7] != 0.0,
            spread: v[8],
            covariance: [[v[9], v[10]], [v[10], v[11]]],
        });
    }
    Ok(out)
}

/// A sweep file's text (under the cap on the tables dsgrid reads back); the error names it.
fn read_text(path: &Path) -> Result<String, EvalError> {
    dsgrid_io::read::text(path, 1 << 26).map_err(|e| EvalError::Sweep {
        file: path.display().to_string(),
        message: format!("cannot read: {e}"),
    })
}

/// Reads a sweep table (`results.csv` or `summary.csv`).
pub fn read(path: &Path) -> Result<Table, EvalError> {
    let text = read_text(path)?;
    let mut lines = text.lines().map(fields);
    Ok(Table {
        source: path.display().to_string(),
        header: lines.next().unwrap_or_default(),
        rows: lines.collect(),
    })
}

/// The columns of an item row: the axes (between `seed` and the first metric) and the
/// metrics (with `item_s`), by position.
struct Columns {
    names: Vec<String>,
    axes: std::ops::Range<usize>,
    metrics: std::ops::Range<usize>,
}

impl Columns {
    fn of(header: &str) -> Columns {
        let names = fields(header);
        let first_metric = names
            .iter()
            .skip(3)
            .position(|n| item::find(n).is_some() || n == item::ITEM_SECONDS)
            .map_or(names.len(), |p| p + 3);
        Columns {
            axes: 3..first_metric,
            metrics: first_metric..names.len(),
            names,
        }
    }
}

/// Builds `results.csv`, `summary.csv`, the figures and `report.md` in the sweep folder
/// `dir` from its items; refuses a folder with items missing or of another manifest.
pub fn merge(dir: &Path) -> Result<Manifest, EvalError> {
    let manifest = Manifest::read(dir)?;
    let folder = Folder {
        dir: dir.to_path_buf(),
        manifest: manifest.clone(),
    };
    let items = folder.items()?;
    let rows: Vec<String> = items.iter().map(|i| i.row.clone()).collect();
    let cols = Columns::of(&manifest.header);
    let table: Vec<Vec<String>> = rows.iter().map(|r| fields(r)).collect();
    if let Some((k, r)) = table
        .iter()
        .enumerate()
        .find(|(_, r)| r.len() != cols.names.len())
    {
        return Err(EvalError::Sweep {
            file: folder.item_path(k).display().to_string(),
            message: format!("{} fields, the header has {}", r.len(), cols.names.len()),
        });
    }
    let mut results = manifest.header.clone();
    for r in &rows {
        results.push('\n');
        results.push_str(r);
    }
    results.push('\n');
    dsgrid_io::temp::write_atomic(&dir.join("results.csv"), results.as_bytes())?;
    if manifest.series {
        let mut series = format!("{}\n", super::folder::SERIES_HEADER);
        for i in &items {
            series.push_str(&i.series);
        }
        dsgrid_io::temp::write_atomic(&dir.join(SERIES), series.as_bytes())?;
    }
    // Rows per point, in point order.
    let mut points: BTreeMap<usize, Vec<&Vec<String>>> = BTreeMap::new();
    for r in &table {
        points.entry(r[1].parse().unwrap_or(0)).or_default().push(r);
    }
    let mut head: Vec<String> = vec!["point".into()];
    head.extend(
        cols.axes
            .clone()
            .map(|c| super::folder::csv_field(&cols.names[c])),
    );
    for c in cols.metrics.clone() {
        let m = &cols.names[c];
        head.extend(["mean", "std", "n", "ci95_lo", "ci95_hi"].map(|s| format!("{m}_{s}")));
    }
    let mut summary = head.join(",");
    for (p, rs) in &points {
        let mut line: Vec<String> = vec![p.to_string()];
        line.extend(
            cols.axes
                .clone()
                .map(|c| super::folder::csv_field(&rs[0][c])),
        );
        for c in cols.metrics.clone() {
            let s = Stats::of(rs.iter().map(|r| number(&r[c])));
            let g = |v: f64| crate::output::significant(v, 12);
            line.extend([
                g(s.mean),
                g(s.std),
                s.n.to_string(),
                g(s.mean - s.ci95),
                g(s.mean + s.ci95),
            ]);
        }
        summary.push('\n');
        summary.push_str(&line.join(","));
    }
    summary.push('\n');
    dsgrid_io::temp::write_atomic(&dir.join("summary.csv"), summary.as_bytes())?;
    let figures = figures(dir, &cols, &manifest.dims, &table)?;
    let mut report = format!(
        "# Sweep ({} items, manifest {}, dsgrid {})\n\nTables: `results.csv` (a row per item), `summary.csv` (mean, std, n and 95 % interval per point).\n\n",
        manifest.items, manifest.hash, manifest.version
    );
    for f in figures {
        report.push_str(&format!("![{f}](figures/{f}.png)\n\n"));
    }
    dsgrid_io::temp::write_atomic(&dir.join("report.md"), report.as_bytes())?;
    Ok(manifest)
}

/// A file-name part for an axis path.
fn file_part(path: &str) -> String {
    path.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// `DIR/figures`, created.
fn figures_dir(dir: &Path) -> Result<std::path::PathBuf, EvalError> {
    let folder = dir.join("figures");
    std::fs::create_dir_all(&folder).map_err(|cause| {
        EvalError::Output(dsgrid_sim::OutputError::Io {
            path: folder.display().to_string(),
            cause,
        })
    })?;
    Ok(folder)
}

/// A figure per metric and axis of two values or more (module documentation; `dims`: the sweep file's axis of
/// each axis column); returns their stems. A linked axis (several fields) is drawn once,
/// against its values' order, its fields named in the label.
fn figures(
    dir: &Path,
    cols: &Columns,
    dims: &[usize],
    table: &[Vec<String>],
) -> Result<Vec<String>, EvalError> {
    let folder = figures_dir(dir)?;
    // Per sweep-file axis: its columns (the lead first).
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (c, &d) in cols.axes.clone().zip(dims) {
        match groups
            .iter_mut()
            .find(|g| dims[g[0] - cols.axes.start] == d)
        {
            Some(g) => g.push(c),
            None => groups.push(vec![c]),
        }
    }
    // A row's value on an axis: its fields' values together.
    let key = |r: &Vec<String>, g: &[usize]| -> String {
        g.iter()
            .map(|&c| r[c].as_str())
            .collect::<Vec<_>>()
            .join(" / ")
    };
    let distinct = |g: &[usize]| -> Vec<String> {
        let mut seen: Vec<String> = Vec::new();
        for r in table {
            let k = key(r, g);
            if !seen.contains(&k) {
                seen.push(k);
            }
        }
        seen
    };
    let title = |g: &[usize]| -> String {
        match g {
            [c] => cols.names[*c].clone(),
            _ => format!("{} (with {} linked fields)", cols.names[g[0]], g.len() - 1),
        }
    };
    let mut stems = Vec::new();
    // An axis with one value has nothing to draw along it.
    for a in groups.iter().filter(|g| distinct(g).len() > 1) {
        let xs = distinct(a);
        let numeric: Option<Vec<f64>> = match a[..] {
            [_] => xs.iter().map(|x| x.parse::<f64>().ok()).collect(),
            _ => None,
        };
        let x_of = |v: &str| -> f64 {
            match &numeric {
                Some(n) => n[xs.iter().position(|x| x == v).unwrap_or(0)],
                None => xs.iter().position(|x| x == v).unwrap_or(0) as f64,
            }
        };
        let other = groups
            .iter()
            .find(|&b| b != a && distinct(b).len() <= MAX_LINES);
        let lines: Vec<Option<String>> = match other {
            Some(b) => distinct(b).into_iter().map(Some).collect(),
            None => vec![None],
        };
        for m in cols.metrics.clone() {
            let name = &cols.names[m];
            let mut chart = LineChart {
                title: format!("{name} against {}", title(a)),
                x_label: if numeric.is_some() {
                    title(a)
                } else {
                    format!("{} (values in order: {})", title(a), xs.join(", "))
                },
                y_label: name.clone(),
                markers: true,
                ..Default::default()
            };
            for (k, line) in lines.iter().enumerate() {
                let color = PALETTE[k % PALETTE.len()];
                let mut points = Vec::new();
                let mut band = Vec::new();
                for x in &xs {
                    let s = Stats::of(
                        table
                            .iter()
                            .filter(|r| &key(r, a) == x)
                            .filter(|r| {
                                line.as_ref()
                                    .is_none_or(|l| other.is_some_and(|b| &key(r, b) == l))
                            })
                            .map(|r| number(&r[m])),
                    );
                    points.push((x_of(x), s.mean));
                    band.push((x_of(x), s.mean - s.ci95, s.mean + s.ci95));
                }
                chart.series.push(Series {
                    label: match (line, other) {
                        (Some(l), Some(b)) => format!("{} = {l}", title(b)),
                        _ => String::new(),
                    },
                    points,
                    color,
                    dashed: false,
                });
                chart.bands.push(Band {
                    points: band,
                    color,
                });
            }
            let a = a[0];
            let stem = format!("{name}_vs_{}", file_part(&cols.names[a]));
            write_figure(&folder.join(&stem), (720, 480), &chart)?;
            stems.push(stem);
        }
    }
    Ok(stems)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_use_the_finite_values_and_students_t() {
        let s = Stats::of([1.0, 2.0, 3.0, f64::NAN]);
        assert_eq!((s.mean, s.n), (2.0, 3));
        assert!((s.std - 1.0).abs() < 1e-12);
        assert!((s.ci95 - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        let one = Stats::of([5.0]);
        assert_eq!((one.mean, one.n), (5.0, 1));
        assert!(one.std.is_nan() && one.ci95.is_nan());
        assert!(Stats::of([f64::NAN]).mean.is_nan());
        let many = Stats::of((0..100).map(f64::from));
        assert!((many.ci95 - 1.96 * many.std / 10.0).abs() < 1e-12);
    }

    #[test]
    fn fields_read_quoted_csv() {
        assert_eq!(
            fields("1,\"a,b\",\"say \"\"x\"\"\",3"),
            ["1", "a,b", "say \"x\"", "3"]
        );
        let c = Columns::of("item,point,seed,hbof.particles,movers[0].speed,cycle_ms,item_s");
        assert_eq!((c.axes, c.metrics), (3..5, 5..7));
    }
}
