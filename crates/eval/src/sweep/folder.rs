//! A sweep's output folder: its manifest and one result file per item.
//!
//! The folder is shared by every process that works on the sweep — the local run, each
//! shard of an array job on a cluster's shared filesystem, a resumed run — so it is claimed
//! by content, not by process:
//! - `sweep-manifest.txt` holds the dsgrid version, the sweep's hash (of the resolved base
//!   files, the axes and their values, the seeds and the metrics: not of any path), the
//!   item count and the columns. The first process writes it; every later one reads it and
//!   refuses the folder when it describes another sweep (`--force` replaces that sweep).
//! - `items/<item>.csv` is one item's result (the manifest's hash, the header, one row),
//!   written under a temporary name and renamed when complete, so a file that is there is
//!   whole, and an interrupted sweep resumes by running the items whose file is missing.
//!
//!   With `series`, the file goes on with the item's tracker samples (a `# series` line,
//!   [`SERIES_HEADER`], a row per mover and frame), so they are there exactly when the
//!   row is.
//! - `slurm/` holds a scheduler's logs: the script `--emit slurm` prints makes it before
//!   any task runs, so it may be there before the manifest is, and `--force` keeps it.
//!
//! A folder that is neither empty (but for `slurm/`) nor a sweep's is never touched.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::{item, Sweep};
use crate::EvalError;

/// The manifest's file name.
pub const MANIFEST: &str = "sweep-manifest.txt";
/// The folder of the item files.
pub const ITEMS: &str = "items";
/// The largest item file read back (a long drive's samples of many movers fit).
const MAX_ITEM_BYTES: u64 = 1 << 26;
/// The folder of a scheduler's logs (module documentation).
pub const LOGS: &str = "slurm";

fn err(path: &Path, message: impl Into<String>) -> EvalError {
    EvalError::Sweep {
        file: path.display().to_string(),
        message: message.into(),
    }
}

/// 64-bit FNV-1a: a hash that is the same on every machine and build (the standard
/// library's is not promised to be).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// What a sweep folder's manifest says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Manifest {
    /// The dsgrid version that wrote it.
    pub version: String,
    /// The sweep's hash (hex).
    pub hash: String,
    /// Items (points × seeds).
    pub items: usize,
    /// The CSV header of an item row.
    pub header: String,
    /// Whether every item keeps its tracker samples ([`SERIES_HEADER`]).
    pub series: bool,
    /// Per axis column of the header: the sweep file's axis it belongs to (a linked
    /// field's is its axis's).
    pub dims: Vec<usize>,
}

/// The columns of a sweep's tracker samples: the item, the mover (its index in the
/// scenario), the frame time, the true and the estimated velocity, whether particles were
/// on the mover, their weighted RMS velocity spread and the estimate's covariance.
pub const SERIES_HEADER: &str = "item,mover,time_s,truth_vx_mps,truth_vy_mps,estimate_vx_mps,estimate_vy_mps,detected,spread_mps,cov_xx_m2ps2,cov_xy_m2ps2,cov_yy_m2ps2";

/// The line that starts an item file's samples.
const SERIES_MARK: &str = "# series";

/// Item `k`'s samples as [`SERIES_HEADER`] rows (numbers in their shortest exact form).
pub fn series_rows(k: usize, samples: &[Vec<crate::drive::tracking::track::Sample>]) -> String {
    let mut out = String::new();
    for (m, mover) in samples.iter().enumerate() {
        for s in mover {
            out.push_str(&format!(
                "{k},{m},{},{},{},{},{},{},{},{},{},{}\n",
                s.time,
                s.truth[0],
                s.truth[1],
                s.estimate[0],
                s.estimate[1],
                u8::from(s.detected),
                s.spread,
                s.covariance[0][0],
                s.covariance[0][1],
                s.covariance[1][1],
            ));
        }
    }
    out
}

/// One item file read back: its row and, with `series`, its sample rows.
#[derive(Debug, Clone, PartialEq)]
pub struct ItemFile {
    /// The result row.
    pub row: String,
    /// The sample rows, each ending in a line break ([`SERIES_HEADER`]).
    pub series: String,
}

impl Manifest {
    /// The manifest of `sweep` with this build's version.
    pub fn of(sweep: &Sweep) -> Manifest {
        let mut text = String::new();
        for (k, base) in sweep.base.iter().enumerate() {
            text.push_str(&format!("base {k}\n{base}\n"));
        }
        for ((t, path, values), dim) in sweep.axes.iter().zip(&sweep.dims) {
            text.push_str(&format!(
                "axis {dim} {}.{path}: {}\n",
                t.prefix(),
                values.join(" | ")
            ));
        }
        text.push_str(&format!(
            "combine {:?}\nseeds {}\none at a time {}\nperturb mounts {:?}\nseries {}\nmetrics {}\n",
            sweep.file.combine,
            sweep.file.seeds,
            sweep.file.one_at_a_time,
            sweep.file.perturb_mounts,
            sweep.file.series,
            sweep
                .metrics
                .iter()
                .map(|m| m.name)
                .collect::<Vec<_>>()
                .join(",")
        ));
        let version = env!("CARGO_PKG_VERSION").to_string();
        Manifest {
            hash: format!("{:016x}", fnv1a(format!("{version}\n{text}").as_bytes())),
            version,
            items: sweep.items(),
            header: header(sweep),
            series: sweep.file.series,
            dims: sweep.dims.clone(),
        }
    }

    fn to_text(&self) -> String {
        format!(
            "# dsgrid sweep manifest\nversion: {}\nhash: {}\nitems: {}\ncolumns: {}\nseries: {}\naxes: {}\n",
            self.version,
            self.hash,
            self.items,
            self.header,
            self.series,
            self.dims
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(",")
        )
    }

    fn parse(text: &str, path: &Path) -> Result<Manifest, EvalError> {
        let field = |name: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(&format!("{name}: ")))
                .map(str::to_string)
                .ok_or_else(|| err(path, format!("not a sweep manifest: no {name:?} line")))
        };
        let items = field("items")?;
        let series = field("series")?;
        let axes = field("axes")?;
        let dims = axes
            .split(',')
            .filter(|d| !d.is_empty())
            .map(str::parse)
            .collect::<Result<Vec<usize>, _>>()
            .map_err(|_| err(path, format!("axes: expected axis indices, found {axes:?}")))?;
        Ok(Manifest {
            dims,
            series: match series.as_str() {
                "true" => true,
                "false" => false,
                _ => {
                    return Err(err(
                        path,
                        format!("series: expected true or false, found {series:?}"),
                    ))
                }
            },
            version: field("version")?,
            hash: field("hash")?,
            items: items
                .parse()
                .ok()
                .filter(|&n: &usize| n >= 1)
                .ok_or_else(|| {
                    err(
                        path,
                        format!(
                            "items: expected a count ≥ 1 (every sweep has an item per point and seed), found {items:?}"
                        ),
                    )
                })?,
            header: field("columns")?,
        })
    }

    /// Reads the manifest of the sweep folder `dir`.
    pub fn read(dir: &Path) -> Result<Manifest, EvalError> {
        let path = dir.join(MANIFEST);
        let text = dsgrid_io::read::text(&path, 1 << 20).map_err(|e| {
            err(
                dir,
                format!("not a sweep folder: cannot read its {MANIFEST} ({e})"),
            )
        })?;
        Manifest::parse(&text, &path)
    }
}

/// An item row's CSV header: `item,point,seed`, the axes' paths, the metrics, `item_s`.
pub fn header(sweep: &Sweep) -> String {
    let mut cols = vec!["item".to_string(), "point".into(), "seed".into()];
    cols.extend(sweep.names.iter().map(|n| csv_field(n)));
    cols.extend(sweep.metrics.iter().map(|m| m.name.to_string()));
    cols.push(item::ITEM_SECONDS.into());
    cols.join(",")
}

/// `s` as one CSV field (quoted where it holds a comma, a quote or a line break).
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// How a process takes the folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Claim {
    /// Continue the sweep already there (its finished items are kept).
    pub resume: bool,
    /// Replace another sweep (or an earlier run of this one) that is there.
    pub force: bool,
}

/// A claimed sweep folder.
#[derive(Debug, Clone)]
pub struct Folder {
    /// The folder.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
}

/// Claims `dir` for `sweep` (module documentation) and returns it with the items whose
/// files are already there.
pub fn claim(
    dir: &Path,
    sweep: &Sweep,
    how: Claim,
) -> Result<(Folder, BTreeSet<usize>), EvalError> {
    if let Ok(meta) = std::fs::metadata(dir) {
        if !meta.is_dir() {
            return Err(err(dir, "not a folder; give --out a folder, new or empty"));
        }
    }
    let io = |e: std::io::Error| err(dir, format!("cannot use the folder: {e}"));
    std::fs::create_dir_all(dir).map_err(io)?;
    let want = Manifest::of(sweep);
    let manifest_path = dir.join(MANIFEST);
    let listed: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| !(p.is_dir() && p.file_name() == Some(LOGS.as_ref())))
        .collect();
    if !listed.is_empty() {
        if !manifest_path.is_file() {
            return Err(err(
                dir,
                format!("the folder is not empty and holds no {MANIFEST}, so it is not a sweep's folder; choose a new or empty folder with --out"),
            ));
        }
        let there = Manifest::read(dir)?;
        let same = there.hash == want.hash;
        if how.force && !(same && how.resume) {
            for e in &listed {
                let r = if e.is_dir() && !e.is_symlink() {
                    std::fs::remove_dir_all(e)
                } else {
                    std::fs::remove_file(e)
                };
                r.map_err(|c| err(e, format!("cannot remove the earlier sweep's file: {c}")))?;
            }
        } else if !same {
            return Err(err(
                dir,
                format!(
                    "holds another sweep (manifest {} of dsgrid {}, this one is {} of dsgrid {}): its items cannot be mixed with this sweep's; pass --force to replace it, or choose another --out",
                    there.hash, there.version, want.hash, want.version
                ),
            ));
        }
    }
    if !manifest_path.is_file() {
        dsgrid_io::temp::write_atomic(&manifest_path, want.to_text().as_bytes())?;
    }
    // Two processes starting at once both write the same manifest; one of another sweep
    // written in between is caught here.
    let there = Manifest::read(dir)?;
    if there.hash != want.hash {
        return Err(err(
            dir,
            "another sweep claimed the folder at the same time",
        ));
    }
    let items = dir.join(ITEMS);
    std::fs::create_dir_all(&items).map_err(io)?;
    let done = finished(&items, want.items);
    if !done.is_empty() && !how.resume {
        return Err(err(
            dir,
            format!(
                "holds {} of this sweep's {} items: pass --resume to run the rest, or --force to start again",
                done.len(),
                want.items
            ),
        ));
    }
    Ok((
        Folder {
            dir: dir.to_path_buf(),
            manifest: want,
        },
        done,
    ))
}

/// The item indices (below `items`) whose files are in `folder`.
fn finished(folder: &Path, items: usize) -> BTreeSet<usize> {
    std::fs::read_dir(folder)
        .into_iter()
        .flatten()
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let k: usize = name.strip_suffix(".csv")?.parse().ok()?;
            (k < items).then_some(k)
        })
        .collect()
}

impl Folder {
    /// The file of item `k`.
    pub fn item_path(&self, k: usize) -> PathBuf {
        let width = self
            .manifest
            .items
            .saturating_sub(1)
            .to_string()
            .len()
            .max(1);
        self.dir.join(ITEMS).join(format!("{k:0width$}.csv"))
    }

    /// Writes item `k`'s row (its fields, already CSV) and, with `series`, its sample
    /// rows ([`series_rows`]) atomically.
    pub fn write_item(&self, k: usize, row: &str, series: Option<&str>) -> Result<(), EvalError> {
        let mut text = format!(
            "# dsgrid sweep item, manifest {}\n{}\n{row}\n",
            self.manifest.hash, self.manifest.header
        );
        if let Some(rows) = series {
            text.push_str(&format!("{SERIES_MARK}\n{SERIES_HEADER}\n{rows}"));
        }
        dsgrid_io::temp::write_atomic(&self.item_path(k), text.as_bytes())?;
        Ok(())
    }

    /// Every item's row, in item order ([`Folder::items`]).
    pub fn rows(&self) -> Result<Vec<String>, EvalError> {
        Ok(self.items()?.into_iter().map(|i| i.row).collect())
    }

    /// Every item file, in item order, each checked: there once, of this manifest, with
    /// its header, its own index and, with `series`, its samples; the error names what is
    /// missing or foreign.
    pub fn items(&self) -> Result<Vec<ItemFile>, EvalError> {
        let n = self.manifest.items;
        let done = finished(&self.dir.join(ITEMS), usize::MAX);
        if let Some(extra) = done.iter().find(|&&k| k >= n) {
            return Err(err(
                &self.dir,
                format!(
                    "holds item {extra} where its manifest counts {n} items (0 to {}): the manifest was edited or the items are another sweep's; run the sweep again with --force",
                    n - 1
                ),
            ));
        }
        if done.len() < n {
            let missing: Vec<String> = (0..n)
                .filter(|k| !done.contains(k))
                .take(10)
                .map(|k| k.to_string())
                .collect();
            return Err(err(
                &self.dir,
                format!(
                    "{} of {n} items are missing (first: {}); run the sweep again with --resume (or the shards that wrote them), then merge",
                    n - done.len(),
                    missing.join(", ")
                ),
            ));
        }
        (0..n)
            .map(|k| {
                let path = self.item_path(k);
                let text = dsgrid_io::read::text(&path, MAX_ITEM_BYTES)
                    .map_err(|e| err(&path, format!("cannot read: {e}")))?;
                let mut lines = text.lines();
                let first = lines.next().unwrap_or("");
                if first != format!("# dsgrid sweep item, manifest {}", self.manifest.hash) {
                    return Err(err(
                        &path,
                        format!(
                            "an item of another sweep ({first:?}, this folder's manifest is {})",
                            self.manifest.hash
                        ),
                    ));
                }
                if lines.next() != Some(self.manifest.header.as_str()) {
                    return Err(err(&path, "its columns are not the manifest's"));
                }
                let row = lines.next().unwrap_or("");
                if row.split(',').next() != Some(k.to_string().as_str()) {
                    return Err(err(&path, format!("expected the row of item {k}")));
                }
                let mut series = String::new();
                match (lines.next(), self.manifest.series) {
                    (None, false) => {}
                    (Some(SERIES_MARK), true) if lines.next() == Some(SERIES_HEADER) => {
                        let prefix = format!("{k},");
                        for line in lines {
                            if !line.starts_with(&prefix) {
                                return Err(err(
                                    &path,
                                    format!("expected sample rows of item {k}, found {line:?}"),
                                ));
                            }
                            series.push_str(line);
                            series.push('\n');
                        }
                    }
                    (_, true) => {
                        return Err(err(
                            &path,
                            format!("expected its samples ({SERIES_MARK}, then {SERIES_HEADER})"),
                        ))
                    }
                    (Some(extra), false) => {
                        return Err(err(
                            &path,
                            format!("expected one row, found more: {extra:?}"),
                        ))
                    }
                }
                Ok(ItemFile {
                    row: row.to_string(),
                    series,
                })
            })
            .collect()
    }
}
