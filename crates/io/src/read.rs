//! Input files read with a size cap: never a hang on a FIFO, never an unbounded allocation.

use std::fmt;
use std::io::Read;
use std::path::Path;

/// Why an input file could not be read.
#[derive(Debug)]
pub enum ReadError {
    /// The path names no regular file (a directory, FIFO, socket or device).
    NotRegular {
        /// The file.
        path: String,
        /// What it is instead.
        kind: &'static str,
    },
    /// The file is larger than the cap.
    TooLarge {
        /// The file.
        path: String,
        /// Its size, bytes (at least `cap + 1` when the size grew while reading).
        size: u64,
        /// The cap, bytes.
        cap: u64,
    },
    /// The text is not UTF-8.
    NotUtf8 {
        /// The file.
        path: String,
        /// Byte offset of the first invalid byte.
        offset: usize,
    },
    /// An I/O error.
    Io {
        /// The file.
        path: String,
        /// The cause.
        cause: std::io::Error,
    },
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::NotRegular { path, kind } => {
                write!(f, "{path}: expected a regular file, found {kind}")
            }
            ReadError::TooLarge { path, size, cap } => write!(
                f,
                "{path}: the file is {} (at least), over the input cap of {} (raise it with --max-input)",
                crate::num::bytes(*size),
                crate::num::bytes(*cap)
            ),
            ReadError::NotUtf8 { path, offset } => write!(
                f,
                "{path}: not a text file (invalid UTF-8 at byte {offset})"
            ),
            ReadError::Io { path, cause } => write!(f, "{path}: cannot read: {cause}"),
        }
    }
}

impl std::error::Error for ReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ReadError::Io { cause, .. } => Some(cause),
            _ => None,
        }
    }
}

/// What a non-regular file is, in words.
fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_socket() {
            return "a socket";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
    }
    "not a regular file"
}

/// The metadata of the regular file at `path` — checked before a file that is read as a
/// stream (no size cap: its reader holds a bounded part) is opened, so that a FIFO, which
/// would block, is never opened.
pub fn regular(path: &Path) -> Result<std::fs::Metadata, ReadError> {
    let meta = std::fs::metadata(path).map_err(|cause| ReadError::Io {
        path: path.display().to_string(),
        cause,
    })?;
    if !meta.is_file() {
        return Err(ReadError::NotRegular {
            path: path.display().to_string(),
            kind: kind_of(&meta),
        });
    }
    Ok(meta)
}

/// The bytes of the regular file at `path`, at most `cap` of them.
///
/// The type is checked before the file is opened (so a FIFO is never opened, which would
/// block), the size before reading, and the read itself stops after `cap + 1` bytes, so a
/// file that grows meanwhile cannot make it allocate more.
pub fn bytes(path: &Path, cap: u64) -> Result<Vec<u8>, ReadError> {
    let name = || path.display().to_string();
    let io = |cause| ReadError::Io {
        path: name(),
        cause,
    };
    let meta = regular(path)?;
    if meta.len() > cap {
        return Err(ReadError::TooLarge {
            path: name(),
            size: meta.len(),
            cap,
        });
    }
    let file = std::fs::File::open(path).map_err(io)?;
    let mut out = Vec::with_capacity(meta.len() as usize);
    file.take(cap + 1).read_to_end(&mut out).map_err(io)?;
    if out.len() as u64 > cap {
        return Err(ReadError::TooLarge {
            path: name(),
            size: out.len() as u64,
            cap,
        });
    }
    Ok(out)
}

/// `text` without a leading UTF-8 byte-order mark (the one BOM rule of every parser).
pub fn without_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// UTF-8 text of `bytes` without a leading byte-order mark.
pub fn text_of(bytes: Vec<u8>, path: &str) -> Result<String, ReadError> {
    let mut text = String::from_utf8(bytes).map_err(|e| ReadError::NotUtf8 {
        path: path.to_string(),
        offset: e.utf8_error().valid_up_to(),
    })?;
    let bom = text.len() - without_bom(&text).len();
    text.drain(..bom);
    Ok(text)
}

/// The UTF-8 text of the regular file at `path` (at most `cap` bytes), without a leading
/// byte-order mark.
pub fn text(path: &Path, cap: u64) -> Result<String, ReadError> {
    text_of(bytes(path, cap)?, &path.display().to_string())
}

/// [`bytes`] under this process's input cap ([`crate::budget::Budget::input`]).
pub fn input_bytes(path: &Path) -> Result<Vec<u8>, ReadError> {
    bytes(path, crate::budget::get().input)
}

/// [`text`] under this process's input cap ([`crate::budget::Budget::input`]).
pub fn input_text(path: &Path) -> Result<String, ReadError> {
    text(path, crate::budget::get().input)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("dsgrid-io-{}-{name}", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn caps_types_and_bom() {
        let p = temp("bom", "\u{feff}Scenario()".as_bytes());
        assert_eq!(text(&p, 100).unwrap(), "Scenario()");
        let e = text(&p, 5).unwrap_err().to_string();
        assert!(e.contains("over the input cap of 5 B"), "{e}");
        let q = temp("bin", &[b'a', 0xff, 0xfe]);
        let e = text(&q, 100).unwrap_err().to_string();
        assert!(e.contains("invalid UTF-8 at byte 1"), "{e}");
        let e = text(&std::env::temp_dir(), 100).unwrap_err().to_string();
        assert!(e.contains("found a directory"), "{e}");
        #[cfg(unix)]
        {
            let e = text(Path::new("/dev/zero"), 100).unwrap_err().to_string();
            assert!(
                e.contains("/dev/zero: expected a regular file, found a device"),
                "{e}"
            );
        }
        let e = text(Path::new("/nonexistent/x.ron"), 100)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/nonexistent/x.ron: cannot read"), "{e}");
        let _ = std::fs::remove_file(p);
        let _ = std::fs::remove_file(q);
    }
}
