//! Argument values that clap's own parsers would answer unclearly.

use std::path::PathBuf;

/// A path argument: any non-empty path (clap's own parser answers an empty one with "a
/// value is required … but none was supplied", which reads as if nothing had been typed).
pub fn path_arg(s: &str) -> std::result::Result<PathBuf, String> {
    if s.is_empty() {
        Err("an empty path: give a file or folder name (e.g. --out out/run, or scenarios/urban_static.ron)".into())
    } else {
        Ok(PathBuf::from(s))
    }
}
