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
