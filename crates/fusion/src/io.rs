//! Small file helpers: reads that name the file in their errors (writes go through
//! [`dsgrid_io::temp::write_atomic`]).

use std::path::Path;

use crate::FusionError;

/// Reads a text file under the input cap ([`dsgrid_io::read::input_text`]): a regular
/// file, without a byte-order mark.
pub fn read_text(path: &Path) -> Result<String, FusionError> {
    dsgrid_io::read::input_text(path).map_err(FusionError::Read)
}
