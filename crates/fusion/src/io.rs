//! Small file helpers: atomic writes (temporary name, then rename) and reads that name the
//! file in their errors.

use std::path::Path;

use crate::FusionError;

/// Writes `bytes` to `path` via a unique temporary name and a rename
/// ([`dsgrid_io::temp`]), so no half-written file appears.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FusionError> {
    dsgrid_io::temp::write_atomic(path, bytes).map_err(|cause| FusionError::Io {
        path: path.display().to_string(),
        cause,
    })
}

/// Reads a text file under the input cap ([`dsgrid_io::read::input_text`]): a regular
/// file, without a byte-order mark.
pub fn read_text(path: &Path) -> Result<String, FusionError> {
    dsgrid_io::read::input_text(path).map_err(FusionError::Read)
}
