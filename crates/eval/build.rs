//! Finds what dsgrid bundles in its folders, so that nothing is listed by hand:
//!
//! - `bundled.rs`: every file of `scenarios/`, `configs/` (pipeline and tracker configs, told
//!   apart by their first item) and `sweeps/`, as `(file stem, text)` by name, compiled in
//!   with `include_str!`;
//! - `experiments.rs` and `tracking_experiments.rs`: a `mod` line for every file of
//!   `src/experiments/` and `src/experiments/tracking/` (an experiment is one file there; it
//!   declares itself with `inventory::submit!`).
//!
//! Adding a file to one of these folders reruns this script.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The `.ext` files of `dir`, sorted by name, skipping `skip`.
fn files(dir: &Path, ext: &str, skip: &[&str]) -> Vec<PathBuf> {
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .filter(|p| !skip.iter().any(|s| p.file_name().is_some_and(|n| n == *s)))
        .collect();
    v.sort();
    for p in &v {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    v
}

fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().into_owned()
}

/// The first item of a RON file: the name before its first `(` outside comments.
fn first_item(p: &Path) -> String {
    let text = std::fs::read_to_string(p).unwrap();
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with("//"))
        .map(|l| l.split('(').next().unwrap_or("").trim().to_string())
        .unwrap_or_default()
}

fn list(out: &mut String, doc: &str, name: &str, files: &[PathBuf]) {
    writeln!(out, "/// {doc}").unwrap();
    writeln!(out, "pub const {name}: &[(&str, &str)] = &[").unwrap();
    for f in files {
        writeln!(
            out,
            "    ({:?}, include_str!({:?})),",
            stem(f),
            f.display().to_string()
        )
        .unwrap();
    }
    writeln!(out, "];").unwrap();
}

fn mods(dir: &Path, skip: &[&str], vis: &str) -> String {
    let mut out = String::new();
    for f in files(dir, "rs", skip) {
        writeln!(
            out,
            "#[path = {:?}]\n{vis}mod {};",
            f.display().to_string(),
            stem(&f)
        )
        .unwrap();
    }
    // A folder of experiments is a module too.
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.join("mod.rs").is_file() {
            println!("cargo:rerun-if-changed={}", p.display());
            writeln!(
                out,
                "#[path = {:?}]\npub mod {};",
                p.join("mod.rs").display().to_string(),
                stem(&p)
            )
            .unwrap();
        }
    }
    out
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let root = manifest.join("../..").canonicalize().unwrap();
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").unwrap());

    let configs = files(&root.join("configs"), "ron", &[]);
    let of = |item: &str| -> Vec<PathBuf> {
        configs
            .iter()
            .filter(|p| first_item(p) == item)
            .cloned()
            .collect()
    };
    let (trackers, pipelines) = (of("TrackingConfig"), of("PipelineConfig"));
    for c in &configs {
        assert!(
            trackers.contains(c) || pipelines.contains(c),
            "{}: a bundled config is a TrackingConfig(…) or a PipelineConfig(…)",
            c.display()
        );
    }
    let mut bundled = String::new();
    list(
        &mut bundled,
        "Every scenario of `scenarios/`: (file stem, RON text), by name.",
        "SCENARIOS",
        &files(&root.join("scenarios"), "ron", &[]),
    );
    list(
        &mut bundled,
        "Every tracker config of `configs/` (`TrackingConfig(…)`): (file stem, RON text), by name.",
        "TRACKER_CONFIGS",
        &trackers,
    );
    list(
        &mut bundled,
        "Every pipeline config of `configs/` (`PipelineConfig(…)`): (file stem, RON text), by name.",
        "PIPELINE_CONFIGS",
        &pipelines,
    );
    list(
        &mut bundled,
        "Every sweep of `sweeps/`: (file stem, RON text), by name.",
        "SWEEPS",
        &files(&root.join("sweeps"), "ron", &[]),
    );
    std::fs::write(out_dir.join("bundled.rs"), bundled).unwrap();

    let experiments = manifest.join("src/experiments");
    std::fs::write(
        out_dir.join("experiments.rs"),
        mods(&experiments, &["mod.rs"], "pub "),
    )
    .unwrap();
    std::fs::write(
        out_dir.join("tracking_experiments.rs"),
        mods(&experiments.join("tracking"), &["mod.rs"], ""),
    )
    .unwrap();
}
