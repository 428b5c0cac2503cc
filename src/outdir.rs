//! The output folder of a command: claimed before any work, recorded when complete.
//!
//! A folder is *a dsgrid output folder* when it holds [`MANIFEST`], which every finished
//! `simulate`, `run` and `reproduce` writes (the command and the files it wrote) and which
//! a started one writes first as "in progress". So:
//! - a new or empty folder is used as it is;
//! - a folder that holds an earlier dsgrid run is refused, naming it, unless `--force`,
//!   which empties it first (everything in it was written by dsgrid);
//! - a non-empty folder without a manifest (not dsgrid's) is refused even with `--force`,
//!   so a mistyped `--out ~` never deletes anything;
//! - temporary files left there by a killed run are removed ([`dsgrid_io::temp::sweep_stale`]).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// The manifest's file name.
pub const MANIFEST: &str = "dsgrid-manifest.txt";

/// A claimed output folder.
pub struct Claimed {
    dir: PathBuf,
}

/// Claims `dir` for this run (module documentation).
pub fn claim(dir: &Path, force: bool) -> Result<Claimed> {
    if let Ok(meta) = std::fs::metadata(dir) {
        if !meta.is_dir() {
            let what = if meta.is_file() {
                "a file"
            } else {
                "a device or other non-folder"
            };
            bail!(
                "{}: not a folder (it is {what}); give --out a folder, new or empty",
                dir.display()
            );
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    dsgrid_io::temp::sweep_stale(dir);
    let manifest = dir.join(MANIFEST);
    let entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    if !entries.is_empty() {
        if !manifest.is_file() {
            bail!(
                "{}: the folder is not empty and holds no {MANIFEST}, so it is not a dsgrid output folder (or was written by a dsgrid from before output manifests: remove it yourself); choose a new or empty folder with --out",
                dir.display()
            );
        }
        if !force {
            let first = dsgrid_io::read::text(&manifest, 1 << 20)
                .ok()
                .and_then(|t| t.lines().next().map(str::to_string))
                .unwrap_or_default();
            bail!(
                "{}: holds an earlier run ({}); pass --force to replace it, or choose another --out",
                dir.display(),
                first.trim_start_matches("# ")
            );
        }
        for e in entries {
            let r = if e.is_dir() && !e.is_symlink() {
                std::fs::remove_dir_all(&e)
            } else {
                std::fs::remove_file(&e)
            };
            r.with_context(|| format!("{}: cannot remove the earlier run's file", e.display()))?;
        }
    }
    dsgrid_io::temp::take_written();
    dsgrid_io::temp::write_atomic(&manifest, b"# dsgrid run in progress (or interrupted)\n")
        .with_context(|| format!("{}: cannot write", manifest.display()))?;
    Ok(Claimed {
        dir: dir.to_path_buf(),
    })
}

impl Claimed {
    /// Writes the manifest: `command` and every file this run wrote, relative to the folder.
    pub fn finish(self, command: &str) -> Result<()> {
        let manifest = self.dir.join(MANIFEST);
        let mut files: Vec<String> = dsgrid_io::temp::take_written()
            .iter()
            .filter(|p| **p != manifest)
            .map(|p| p.strip_prefix(&self.dir).unwrap_or(p).display().to_string())
            .collect();
        files.sort();
        let text = format!(
            "# dsgrid {} {command}: {} files\n{}\n",
            env!("CARGO_PKG_VERSION"),
            files.len(),
            files.join("\n")
        );
        dsgrid_io::temp::write_atomic(&manifest, text.as_bytes())
            .with_context(|| format!("{}: cannot write", manifest.display()))
    }
}
