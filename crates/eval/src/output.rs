//! Experiment output: self-describing folders with the resolved inputs, CSV tables whose
//! column names carry units, and figures; plus what the report needs to list them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use dsgrid_io::temp::write_atomic;
use dsgrid_sim::export::{create_dir, csv_field};

use crate::EvalError;

/// Progress callback: (stage label, done, total).
pub type Progress<'a> = &'a (dyn Fn(&str, u64, u64) + Sync);

/// A progress callback that reports nothing.
pub fn quiet(_: &str, _: u64, _: u64) {}

/// A figure the report shows.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureEntry {
    /// PNG path relative to the report folder.
    pub png: String,
    /// Thesis figure it reproduces, e.g. "Fig. 4.3" (or "—" for new ones).
    pub thesis: String,
    /// One line: what to look for.
    pub caption: String,
}

pub use crate::verdict::Verdict;

/// One claim of the thesis checked against this run's numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// The claim in a few words.
    pub claim: String,
    /// The thesis figure or section it rests on.
    pub figure: String,
    /// What dsgrid measured, in numbers from this run.
    pub measured: String,
    /// Whether the numbers bear the claim out.
    pub verdict: Verdict,
}

/// What one experiment contributes to the report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExperimentReport {
    /// Experiment id (folder name).
    pub id: String,
    /// Human title.
    pub title: String,
    /// Figures in display order.
    pub figures: Vec<FigureEntry>,
    /// Headline numbers: (quantity with unit, value).
    pub headline: Vec<(String, String)>,
    /// Notes worth reading next to the numbers.
    pub notes: Vec<String>,
    /// The thesis's claims this experiment checks.
    pub claims: Vec<Claim>,
}

/// An experiment's output folder.
#[derive(Debug, Clone)]
pub struct OutDir {
    /// The report root.
    pub root: PathBuf,
    /// The experiment id (sub-folder).
    pub id: String,
}

impl OutDir {
    /// Creates `root/id`.
    pub fn new(root: &Path, id: &str) -> Result<OutDir, EvalError> {
        create_dir(&root.join(id))?;
        Ok(OutDir {
            root: root.to_path_buf(),
            id: id.to_string(),
        })
    }

    /// Path of a file in the experiment folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.root.join(&self.id).join(name)
    }

    /// Path of a figure stem (no extension).
    pub fn stem(&self, name: &str) -> PathBuf {
        self.path(name)
    }

    /// A figure entry for the report, relative to the root.
    pub fn figure(&self, name: &str, thesis: &str, caption: &str) -> FigureEntry {
        FigureEntry {
            png: format!("{}/{name}.png", self.id),
            thesis: thesis.to_string(),
            caption: caption.to_string(),
        }
    }

    /// Writes a text file atomically.
    pub fn write(&self, name: &str, text: &str) -> Result<(), EvalError> {
        Ok(write_atomic(&self.path(name), text.as_bytes())?)
    }

    /// Writes a CSV table: `header` column names (with units), rows of cells.
    pub fn csv(&self, name: &str, header: &[&str], rows: &[Vec<String>]) -> Result<(), EvalError> {
        let mut text = header
            .iter()
            .map(|h| csv_field(h))
            .collect::<Vec<_>>()
            .join(",");
        text.push('\n');
        for r in rows {
            let _ = writeln!(
                text,
                "{}",
                r.iter().map(|c| csv_field(c)).collect::<Vec<_>>().join(",")
            );
        }
        self.write(name, &text)
    }
}

/// Formats a float for CSV with `digits` decimals.
pub fn f(v: f64, digits: usize) -> String {
    format!("{v:.digits$}")
}
