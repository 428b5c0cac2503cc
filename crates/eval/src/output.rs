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
    /// The effects the verdict was decided on, each named (one per part of a claim of
    /// parts; empty where a verdict rests on no effect): `claims.csv` lists them.
    pub effects: Vec<(String, crate::verdict::Effect)>,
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
    /// Why nothing was measured and how to get what it needs, where it was skipped (the
    /// real captures absent).
    pub skipped: Option<String>,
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

/// A number for a sentence: at most 4 significant digits, no trailing zeros ("0.05" for the
/// f32 0.05 that reads 0.05000000074505806 as f64, "1235" for 1234.5678).
pub fn sig(v: f64) -> String {
    significant(v, 4)
}

/// `v` with at most `digits` significant digits, no trailing zeros; a table's statistics
/// take 12, which drops the float noise of a mean (0.9249999999999999 is 0.925) and keeps
/// what a measurement carries.
pub fn significant(v: f64, digits: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let p = digits.max(1) - 1;
    let rounded: f64 = format!("{v:.p$e}").parse().unwrap_or(v);
    format!("{rounded}")
}

/// Formats a float for CSV with `digits` decimals.
pub fn f(v: f64, digits: usize) -> String {
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four significant digits at most, trailing zeros and float noise gone.
    #[test]
    fn numbers_in_sentences_carry_four_significant_digits() {
        assert_eq!(sig(f64::from(0.05f32)), "0.05");
        assert_eq!(sig(0.9000000000000001), "0.9");
        assert_eq!(sig(1234.5678), "1235");
        assert_eq!(sig(30000.0), "30000");
        assert_eq!(sig(-0.012345), "-0.01235");
        assert_eq!(sig(0.0), "0");
        assert_eq!(sig(f64::NAN), "NaN");
        assert_eq!(significant(0.9249999999999999, 12), "0.925");
        assert_eq!(significant(1.0045499999999998, 12), "1.00455");
        assert_eq!(significant(0.09574271077563384, 12), "0.0957427107756");
    }
}
