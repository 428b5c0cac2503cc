//! Outputs that appear complete or not at all.
//!
//! [`TempFile`] gives a target path a unique temporary sibling,
//! `<stem>.<pid>-<n>.tmp.<ext>` (the extension kept, so image encoders that pick the format
//! from it still work), registered process-wide until it is committed (renamed onto the
//! target) or dropped (removed). So:
//! - two runs, or two threads, writing into one folder never share a temporary file;
//! - a failing run leaves no temporary file behind (the drop removes it);
//! - on SIGINT/SIGTERM the program's handler calls [`remove_pending`] before it exits;
//! - after a SIGKILL, [`sweep_stale`] in the next run into that folder removes the
//!   temporary files of processes that no longer run.
//!
//! Committed targets are recorded too ([`take_written`]), so the program can write a
//! manifest of what a run produced.

use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

static COUNTER: AtomicU64 = AtomicU64::new(0);
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Set by [`remove_pending`]: the process is exiting and creates no more temporary files.
static CLOSING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
static WRITTEN: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn lock<T>(m: &'static Mutex<T>) -> std::sync::MutexGuard<'static, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The marker between a temporary file's process id and its extension.
const MARK: &str = ".tmp";

/// A temporary file for one target; see the module documentation.
#[derive(Debug)]
pub struct TempFile {
    tmp: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl TempFile {
    /// A fresh temporary name beside `target` (nothing is created yet).
    pub fn new(target: &Path) -> TempFile {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let stem = target
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut name = format!("{stem}.{}-{n}{MARK}", std::process::id());
        if let Some(ext) = target.extension() {
            name.push('.');
            name.push_str(&ext.to_string_lossy());
        }
        let tmp = target.with_file_name(name);
        lock(&PENDING).push(tmp.clone());
        TempFile {
            tmp,
            target: target.to_path_buf(),
            committed: false,
        }
    }

    /// The temporary path to write. Writers that can take an open file should use
    /// [`TempFile::create`] instead: a file opened by path after [`remove_pending`] ran
    /// would outlive the process.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Creates the temporary file and opens it for writing. It is created while no signal
    /// handler can be removing the pending files, and not at all once one has (an
    /// `Interrupted` error): whatever is written through the handle afterwards goes to a
    /// file that is either pending or already unlinked, so an interrupted run leaves none.
    pub fn create(&self) -> io::Result<std::fs::File> {
        let _pending = lock(&PENDING);
        if CLOSING.load(Ordering::SeqCst) {
            return Err(io::Error::new(
                io::ErrorKind::Interrupted,
                "the program is exiting",
            ));
        }
        std::fs::File::create(&self.tmp)
    }

    /// Renames the temporary file onto the target.
    pub fn commit(mut self) -> io::Result<()> {
        std::fs::rename(&self.tmp, &self.target)?;
        self.committed = true;
        lock(&WRITTEN).push(self.target.clone());
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
        lock(&PENDING).retain(|p| p != &self.tmp);
    }
}

/// A file that could not be written, with the path it was for.
#[derive(Debug)]
pub struct WriteError {
    /// The target path.
    pub path: PathBuf,
    /// The operating-system error.
    pub cause: io::Error,
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.cause)
    }
}

impl std::error::Error for WriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.cause)
    }
}

/// Writes `bytes` to `path` through a [`TempFile`]: the target appears complete or not at
/// all. The one atomic writer of dsgrid: every crate writes its files through it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let write = || -> io::Result<()> {
        let tmp = TempFile::new(path);
        io::Write::write_all(&mut tmp.create()?, bytes)?;
        tmp.commit()
    };
    write().map_err(|cause| WriteError {
        path: path.to_path_buf(),
        cause,
    })
}

/// Removes every temporary file of this process that is not committed yet, for a signal
/// handler just before the process exits, and makes every later [`TempFile::create`] fail
/// (or wait until the exit): the pending list stays locked. Returns how many existed.
/// Call it once, at the very end.
pub fn remove_pending() -> usize {
    let pending = lock(&PENDING);
    CLOSING.store(true, Ordering::SeqCst);
    let removed = pending
        .iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count();
    std::mem::forget(pending);
    removed
}

/// The targets committed since the last call, in order.
pub fn take_written() -> Vec<PathBuf> {
    std::mem::take(&mut *lock(&WRITTEN))
}

/// The process id in a temporary file name made by [`TempFile`]
/// (`<stem>.<pid>-<n>.tmp[.<ext>]`), if it is one.
pub fn owner_pid(file_name: &str) -> Option<u32> {
    let at = file_name.rfind(MARK)?;
    let ext = &file_name[at + MARK.len()..];
    if !(ext.is_empty() || (ext.starts_with('.') && !ext[1..].contains('.'))) {
        return None;
    }
    let (head, n) = file_name[..at].rsplit_once('-')?;
    let (_, pid) = head.rsplit_once('.')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (digits(n) && digits(pid))
        .then(|| pid.parse().ok())
        .flatten()
}

/// Whether process `pid` still runs (Linux `/proc`; elsewhere it is assumed to run, so
/// nothing is removed).
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// Removes, in `dir` and its subfolders, the temporary files left by processes that no
/// longer run (a SIGKILL or a power cut). Returns how many it removed.
pub fn sweep_stale(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let Ok(t) = e.file_type() else { continue };
        let path = e.path();
        if t.is_dir() {
            removed += sweep_stale(&path);
        } else if t.is_file() {
            let name = e.file_name().to_string_lossy().into_owned();
            if owner_pid(&name).is_some_and(|pid| !alive(pid))
                && std::fs::remove_file(&path).is_ok()
            {
                removed += 1;
            }
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_recognised() {
        let target = Path::new("/x/fig.png");
        let (a, b) = (TempFile::new(target), TempFile::new(target));
        assert_ne!(a.path(), b.path());
        let name = a.path().file_name().unwrap().to_str().unwrap();
        assert!(
            name.starts_with("fig.") && name.ends_with(".tmp.png"),
            "{name}"
        );
        assert_eq!(owner_pid(name), Some(std::process::id()));
        assert_eq!(owner_pid("fig.png"), None);
        assert_eq!(owner_pid("a.12-3.tmp"), Some(12));
        assert_eq!(owner_pid("a.12-x.tmp"), None);
        assert_eq!(owner_pid("a.12-3.tmp.png.bak"), None);
    }

    #[test]
    fn a_dropped_file_is_removed_a_committed_one_renamed_and_stale_ones_swept() {
        let dir = std::env::temp_dir().join(format!("dsgrid-io-temp-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let target = dir.join("out.csv");
        {
            let t = TempFile::new(&target);
            std::fs::write(t.path(), b"half").unwrap();
            assert!(t.path().exists());
        }
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "only sub/ is left: {left:?}");
        write_atomic(&target, b"a,b\n").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"a,b\n");
        assert!(take_written().contains(&target));
        // A file of a process that cannot exist (pid above the kernel's limit) is stale; one
        // of this process is not.
        let stale = dir.join("sub/f.4294967295-0.tmp.pcd");
        let mine = dir.join(format!("g.{}-0.tmp", std::process::id()));
        std::fs::write(&stale, b"x").unwrap();
        std::fs::write(&mine, b"x").unwrap();
        if Path::new("/proc").is_dir() {
            assert_eq!(sweep_stale(&dir), 1);
            assert!(!stale.exists() && mine.exists());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
