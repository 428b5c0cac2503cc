//! Where the real captures recorded by others are, for the experiments and tests that read
//! them.

use std::path::PathBuf;

/// The folder of real captures recorded by others (`DSGRID_REAL_DATA`, or `shared/real`
/// beside the repository), if present.
pub fn shared_captures() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("DSGRID_REAL_DATA") {
        return Some(PathBuf::from(d)).filter(|d| d.is_dir());
    }
    [
        PathBuf::from("../shared/real"),
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/real"),
    ]
    .into_iter()
    .find(|d| d.is_dir())
}

/// What an experiment that reads the real captures says where they are absent: why it was
/// skipped, where the captures come from, and how to run it.
pub fn absent_notice(experiment: &str) -> String {
    format!(
        "Skipped: the folder of real captures is absent (looked for DSGRID_REAL_DATA, then \
         ../shared/real beside the repository). The captures are public recordings by others, \
         not dsgrid's: Velodyne pcaps from Kitware/VeloView (Testing/Data), MRPT/mrpt \
         (modules/mrpt_data/tests) and jerry73204/rust-lidar-utils (test_files), and ROS 2 \
         bags from tier4/nebula (decoder_ground_truth), kept under their names in that \
         folder with a README of their sources and licenses. Put them there, or point \
         DSGRID_REAL_DATA at a folder holding them, and run `dsgrid reproduce --only \
         {experiment}`."
    )
}
