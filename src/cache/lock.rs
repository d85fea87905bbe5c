//! The cache lock: `flock`-style advisory locks (std's `File::lock`), which
//! the kernel releases when a process dies, so a killed run never leaves a
//! stale lock behind. `lock.owner` says who holds it, for the message a
//! waiting run prints.

use std::fs::{File, OpenOptions};
use std::path::Path;
use std::time::{Duration, Instant};

use super::CacheError;

/// Shared (readers) or exclusive (a run that writes entries).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LockMode {
    /// Many readers at once.
    Shared,
    /// One writer, no readers.
    Exclusive,
}

/// A held lock; released on drop.
#[derive(Debug)]
pub struct CacheLock {
    _file: Option<File>,
}

pub(super) fn acquire(
    root: &Path,
    mode: LockMode,
    who: &str,
    timeout: Duration,
    on_wait: &mut dyn FnMut(&str),
) -> Result<CacheLock, CacheError> {
    let path = root.join("lock");
    let file = match open(&path, mode) {
        Some(f) => f,
        // Readers of a read-only or missing cache need no lock: nobody can
        // be writing to a cache that cannot be written.
        None if mode == LockMode::Shared => return Ok(CacheLock { _file: None }),
        None => {
            return Err(CacheError::NotWritable {
                path: root.to_path_buf(),
                source: std::io::Error::from(std::io::ErrorKind::PermissionDenied),
            });
        }
    };
    let start = Instant::now();
    let mut told = false;
    loop {
        let got = match mode {
            LockMode::Shared => file.try_lock_shared(),
            LockMode::Exclusive => file.try_lock(),
        };
        match got {
            Ok(()) => break,
            Err(std::fs::TryLockError::WouldBlock) => {}
            Err(std::fs::TryLockError::Error(e)) => return Err(CacheError::Io { path, source: e }),
        }
        let holder = holder(root);
        if start.elapsed() >= timeout {
            return Err(CacheError::LockTimeout {
                path,
                holder,
                seconds: timeout.as_secs_f64(),
            });
        }
        if !told {
            on_wait(&holder);
            told = true;
        }
        std::thread::sleep(Duration::from_millis(25));
    }
    if mode == LockMode::Exclusive {
        let _ = std::fs::write(
            root.join("lock.owner"),
            format!("pid {} ({who})", std::process::id()),
        );
    }
    Ok(CacheLock { _file: Some(file) })
}

fn open(path: &Path, mode: LockMode) -> Option<File> {
    let rw = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path);
    match (rw, mode) {
        (Ok(f), _) => Some(f),
        (Err(_), LockMode::Shared) => File::open(path).ok(),
        (Err(_), LockMode::Exclusive) => None,
    }
}

fn holder(root: &Path) -> String {
    std::fs::read_to_string(root.join("lock.owner"))
        .unwrap_or_else(|_| "another robodraw process".into())
}
