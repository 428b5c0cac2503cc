//! Small file helpers: atomic writes (temporary name, then rename) and reads that name the
//! file in their errors.

use std::path::{Path, PathBuf};

use crate::FusionError;

/// Writes `bytes` to `path` via `path.tmp` and a rename, so no half-written file appears.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FusionError> {
    let io = |cause| FusionError::Io {
        path: path.display().to_string(),
        cause,
    };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Reads a text file.
pub fn read_text(path: &Path) -> Result<String, FusionError> {
    std::fs::read_to_string(path).map_err(|cause| FusionError::Io {
        path: path.display().to_string(),
        cause,
    })
}
