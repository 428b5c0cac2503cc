//! What dsgrid bundles, found in its folders by the build (`build.rs`): every scenario of
//! `scenarios/`, every config of `configs/` (tracker and pipeline configs apart) and every
//! sweep of `sweeps/`, compiled into the program so that `dsgrid reproduce` runs from
//! anywhere. A file added to one of those folders is bundled; there is no list to keep.

include!(concat!(env!("OUT_DIR"), "/bundled.rs"));

/// The text of the entry `name` of `list`.
pub fn find(list: &'static [(&'static str, &'static str)], name: &str) -> Option<&'static str> {
    list.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The names of `list`, comma-separated (for messages).
pub fn names(list: &[(&str, &str)]) -> String {
    list.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every bundled file is found (the folders' files, no more, no fewer) and reads as
    /// what it is.
    #[test]
    fn every_bundled_file_is_found_and_reads() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for (dir, lists) in [
            ("scenarios", vec![SCENARIOS]),
            ("configs", vec![TRACKER_CONFIGS, PIPELINE_CONFIGS]),
            ("sweeps", vec![SWEEPS]),
        ] {
            let mut on_disk: Vec<String> = std::fs::read_dir(root.join(dir))
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|e| e == "ron"))
                .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
                .collect();
            on_disk.sort();
            let mut bundled: Vec<String> = lists
                .iter()
                .flat_map(|l| l.iter().map(|(n, _)| n.to_string()))
                .collect();
            bundled.sort();
            assert_eq!(bundled, on_disk, "{dir}/");
        }
        for (name, _) in SCENARIOS {
            let s = crate::scenarios::bundled(name).unwrap();
            let s = s.unwrap_or_else(|e| panic!("scenarios/{name}.ron: {e}"));
            assert_eq!(&s.name, name);
        }
        for (name, text) in TRACKER_CONFIGS {
            crate::drive::tracking::TrackingConfig::from_str(text, name)
                .unwrap_or_else(|e| panic!("configs/{name}.ron: {e}"));
        }
        for (name, text) in PIPELINE_CONFIGS {
            dsgrid_fusion::PipelineConfig::from_str(text, name)
                .unwrap_or_else(|e| panic!("configs/{name}.ron: {e}"));
        }
        for (name, text) in SWEEPS {
            crate::sweep::SweepFile::parse(text, name)
                .unwrap_or_else(|e| panic!("sweeps/{name}.ron: {e}"));
        }
        assert!(SCENARIOS.len() >= 10 && TRACKER_CONFIGS.len() >= 5 && SWEEPS.len() >= 7);
        assert_eq!(find(SWEEPS, "calibration"), Some(SWEEPS[0].1));
        assert_eq!(find(SWEEPS, "none"), None);
        assert!(names(SCENARIOS).starts_with("calibration, crossing"));
    }
}
