//! The artifact cache: a two-level, content-addressed store.
//!
//! # Design
//!
//! ```text
//! cache/
//!   CACHEDIR.TAG                      marks the folder as a cache for backup tools
//!   lock, lock.owner                  one writer at a time; who holds it, for the wait message
//!   blobs/<d0d1>/<digest>             artifact bytes, named by their blake3 digest
//!   manifests/<stage>/<key>.json      a stage run's record: key components, output digest
//!   runs/<job-id>.json                the last run of each job file, for `plan`'s reasons
//!   tmp/                              files being written
//! ```
//!
//! An entry is valid only once its manifest exists, and the manifest is
//! written last: blob to `tmp/`, rename into `blobs/`, then manifest to
//! `tmp/`, rename into `manifests/`. Renames within one file system are
//! atomic, so a run killed at any instant (even by SIGKILL) leaves either a
//! complete entry or none; stray files in `tmp/` are ignored and removed by
//! the next run (once it holds the lock) and by `cache gc`. Every read verifies the blob's digest; a corrupt or missing
//! blob makes the entry a miss, is reported, and its manifest is dropped so
//! the stage is rebuilt.
//!
//! No `fsync`: a killed process loses nothing the kernel already has, and
//! after a power loss a torn blob or manifest fails its digest or its parse
//! on the next read and is rebuilt like any corrupt entry. Syncing would buy
//! only fewer rebuilds after a crash, at ~4 ms per file on this kind of disk
//! — most of a rotation-only re-plan.
//!
//! Concurrency: writers take an exclusive lock on `lock` for a whole run,
//! readers (`plan`, `status`) a shared one; a second `robodraw run` waits,
//! saying who holds the lock, up to a timeout. Two runs therefore never
//! interleave half-written entries, and identical outputs written twice are
//! harmless because blobs are content-addressed.

mod digest;
mod lock;
mod manifest;

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

pub use digest::Digest;
pub use lock::{CacheLock, LockMode};
pub use manifest::{
    KeyComponents, MANIFEST_FORMAT, Manifest, OutputRecord, RunRecord, SourceRecord, StageRecord,
};

/// Errors of the cache itself (not of a stage).
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    /// The cache folder cannot be created or written.
    #[error(
        "cache folder `{path}` is not writable ({source}); choose another with --cache DIR or fix its permissions"
    )]
    NotWritable {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// `--cache` names something that is not a folder.
    #[error("`{path}` is not a folder, so it cannot be the cache; pass a folder with --cache DIR")]
    NotAFolder {
        /// What was named.
        path: PathBuf,
    },
    /// A folder with other files in it and no CACHEDIR.TAG: writing the
    /// cache's folders into it would litter someone's data.
    #[error(
        "`{path}` is not a robodraw cache (no CACHEDIR.TAG) and holds other files (e.g. `{example}`); \
         pass a new or empty folder, or an existing cache, with --cache DIR"
    )]
    NotACache {
        /// The folder.
        path: PathBuf,
        /// One of the files in it.
        example: String,
    },
    /// Another run held the lock longer than the timeout.
    #[error(
        "timed out after {seconds:.0} s waiting for the cache lock on `{path}`, held by {holder}; wait for it to finish, or use another --cache DIR"
    )]
    LockTimeout {
        /// The lock file.
        path: PathBuf,
        /// Who holds it, as it wrote in `lock.owner`.
        holder: String,
        /// How long we waited.
        seconds: f64,
    },
    /// Any other I/O failure, with the file it concerned.
    #[error("cache I/O on `{path}`: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
}

/// What a cache folder may hold before it has its CACHEDIR.TAG.
const CACHE_NAMES: [&str; 7] = [
    "CACHEDIR.TAG",
    "blobs",
    "manifests",
    "runs",
    "tmp",
    "lock",
    "lock.owner",
];

/// `root` is missing, empty, a cache, or holds only a cache's own names.
fn check_is_cache_or_new(root: &Path) -> Result<(), CacheError> {
    let Ok(meta) = fs::metadata(root) else {
        return Ok(()); // created below, or reported as not writable there
    };
    if !meta.is_dir() {
        return Err(CacheError::NotAFolder {
            path: root.to_path_buf(),
        });
    }
    if root.join("CACHEDIR.TAG").is_file() {
        return Ok(());
    }
    let foreign = fs::read_dir(root).ok().and_then(|dir| {
        dir.flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .find(|name| !CACHE_NAMES.contains(&name.as_str()))
    });
    match foreign {
        Some(example) => Err(CacheError::NotACache {
            path: root.to_path_buf(),
            example,
        }),
        None => Ok(()),
    }
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> CacheError + '_ {
    move |source| CacheError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Why a stored entry could not be used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EntryProblem {
    /// The manifest is not valid JSON of the current format.
    BadManifest(String),
    /// The blob the manifest names is missing.
    MissingBlob(Digest),
    /// The blob's bytes do not hash to its name.
    CorruptBlob {
        /// The digest the manifest expects.
        expected: Digest,
        /// The digest of the bytes found.
        actual: Digest,
    },
}

impl std::fmt::Display for EntryProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EntryProblem::BadManifest(why) => write!(f, "unreadable manifest ({why})"),
            EntryProblem::MissingBlob(d) => write!(f, "blob {} is missing", d.short()),
            EntryProblem::CorruptBlob { expected, actual } => {
                write!(
                    f,
                    "blob {} is corrupt (its bytes hash to {})",
                    expected.short(),
                    actual.short()
                )
            }
        }
    }
}

/// What looking up a stage key found.
pub enum Lookup {
    /// A valid entry: its manifest and verified bytes.
    Hit(Box<Manifest>, Vec<u8>),
    /// No entry for this key.
    Miss,
    /// An entry that could not be used; it has been dropped.
    Dropped(EntryProblem),
}

/// An opened cache folder.
#[derive(Debug, Clone)]
pub struct Cache {
    root: PathBuf,
}

const CACHEDIR_TAG: &str = "Signature: 8a477f597d28d172789f06886806bc55\n\
# This file is a cache directory tag created by robodraw.\n\
# For information about cache directory tags see https://bford.info/cachedir/\n";

impl Cache {
    /// Opens (creating if needed) the cache at `root` for writing.
    pub fn create(root: &Path) -> Result<Cache, CacheError> {
        check_is_cache_or_new(root)?;
        let not_writable = |source| CacheError::NotWritable {
            path: root.to_path_buf(),
            source,
        };
        for sub in ["blobs", "manifests", "runs", "tmp"] {
            fs::create_dir_all(root.join(sub)).map_err(not_writable)?;
        }
        let tag = root.join("CACHEDIR.TAG");
        if !tag.exists() {
            fs::write(&tag, CACHEDIR_TAG).map_err(not_writable)?;
        }
        // A folder can exist and be listable but read-only: find out now,
        // with a clear message, rather than halfway through a stage.
        let probe = root
            .join("tmp")
            .join(format!("probe-{}", std::process::id()));
        fs::write(&probe, b"").map_err(not_writable)?;
        let _ = fs::remove_file(&probe);
        Ok(Cache {
            root: root.to_path_buf(),
        })
    }

    /// Opens an existing cache for reading only (it may not exist yet).
    pub fn open_read(root: &Path) -> Cache {
        Cache {
            root: root.to_path_buf(),
        }
    }

    /// The cache folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Removes what is left in `tmp/` by writers that were killed (SIGINT,
    /// SIGKILL, power loss); returns the bytes freed. Call it only while
    /// holding the exclusive lock: every writer holds it while writing, so
    /// then no file in `tmp/` belongs to a live writer.
    pub fn remove_stray_temporaries(&self) -> u64 {
        let Ok(tmp) = fs::read_dir(self.root.join("tmp")) else {
            return 0;
        };
        let mut freed = 0;
        for f in tmp.flatten() {
            let len = f.metadata().map(|m| m.len()).unwrap_or(0);
            if fs::remove_file(f.path()).is_ok() {
                freed += len;
            }
        }
        freed
    }

    /// Takes the cache lock, waiting up to `timeout`; `on_wait` is called
    /// once with the holder's description if we have to wait.
    pub fn lock(
        &self,
        mode: LockMode,
        who: &str,
        timeout: std::time::Duration,
        on_wait: &mut dyn FnMut(&str),
    ) -> Result<CacheLock, CacheError> {
        lock::acquire(&self.root, mode, who, timeout, on_wait)
    }

    fn blob_path(&self, d: &Digest) -> PathBuf {
        let hex = d.to_hex();
        self.root.join("blobs").join(&hex[..2]).join(hex)
    }

    fn manifest_path(&self, stage: &str, key: &Digest) -> PathBuf {
        self.root
            .join("manifests")
            .join(stage)
            .join(format!("{}.json", key.to_hex()))
    }

    fn run_path(&self, job_id: &Digest) -> PathBuf {
        self.root
            .join("runs")
            .join(format!("{}.json", job_id.to_hex()))
    }

    /// True if a manifest exists for `(stage, key)` (not verified).
    pub fn has_entry(&self, stage: &str, key: &Digest) -> bool {
        self.manifest_path(stage, key).is_file()
    }

    /// Reads a manifest without touching its blob.
    pub fn read_manifest(&self, stage: &str, key: &Digest) -> Option<Manifest> {
        let text = fs::read(self.manifest_path(stage, key)).ok()?;
        serde_json::from_slice(&text).ok()
    }

    /// Looks up `(stage, key)`, verifying the blob. With `drop_bad`, an
    /// unusable entry is removed so the stage is rebuilt and stored again.
    pub fn lookup(&self, stage: &str, key: &Digest, drop_bad: bool) -> Result<Lookup, CacheError> {
        let path = self.manifest_path(stage, key);
        let text = match fs::read(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Lookup::Miss),
            Err(e) => return Err(io_err(&path)(e)),
        };
        let problem = match serde_json::from_slice::<Manifest>(&text) {
            Err(e) => EntryProblem::BadManifest(e.to_string()),
            Ok(m) if m.format != manifest::MANIFEST_FORMAT || m.key != *key => {
                EntryProblem::BadManifest("format or key mismatch".into())
            }
            Ok(m) => match self.read_blob(&m.output.digest)? {
                Ok(bytes) => return Ok(Lookup::Hit(Box::new(m), bytes)),
                Err(p) => p,
            },
        };
        if drop_bad {
            let _ = fs::remove_file(&path);
        }
        Ok(Lookup::Dropped(problem))
    }

    /// Reads and verifies a blob.
    pub fn read_blob(&self, d: &Digest) -> Result<Result<Vec<u8>, EntryProblem>, CacheError> {
        let path = self.blob_path(d);
        let bytes = match fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Ok(Err(EntryProblem::MissingBlob(*d)));
            }
            Err(e) => return Err(io_err(&path)(e)),
        };
        let actual = Digest::of(&bytes);
        if actual != *d {
            // Nothing may use these bytes again; the next store rewrites them.
            let _ = fs::remove_file(&path);
            return Ok(Err(EntryProblem::CorruptBlob {
                expected: *d,
                actual,
            }));
        }
        Ok(Ok(bytes))
    }

    /// Stores an entry: the blob, then (last) the manifest.
    pub fn store(&self, manifest: &Manifest, bytes: &[u8]) -> Result<(), CacheError> {
        let blob = self.blob_path(&manifest.output.digest);
        // Content-addressed: a blob already there with the right bytes needs
        // no rewrite (identical outputs of two stages, or of two runs).
        let present = fs::read(&blob)
            .map(|b| Digest::of(&b) == manifest.output.digest)
            .unwrap_or(false);
        if !present {
            self.write_atomic(&blob, bytes)?;
        }
        let json = serde_json::to_vec_pretty(manifest).expect("manifests serialise");
        self.write_atomic(&self.manifest_path(&manifest.stage, &manifest.key), &json)
    }

    /// Removes the entry `(stage, key)` if present.
    pub fn remove_entry(&self, stage: &str, key: &Digest) {
        let _ = fs::remove_file(self.manifest_path(stage, key));
    }

    /// The last run record of a job, if any.
    pub fn read_run(&self, job_id: &Digest) -> Option<RunRecord> {
        serde_json::from_slice(&fs::read(self.run_path(job_id)).ok()?).ok()
    }

    /// Replaces the run record of a job.
    pub fn write_run(&self, job_id: &Digest, record: &RunRecord) -> Result<(), CacheError> {
        let json = serde_json::to_vec_pretty(record).expect("run records serialise");
        self.write_atomic(&self.run_path(job_id), &json)
    }

    /// Writes `bytes` to `dest` through a temporary file in `tmp/` and a rename.
    fn write_atomic(&self, dest: &Path, bytes: &[u8]) -> Result<(), CacheError> {
        let dir = dest.parent().expect("cache paths have a parent");
        fs::create_dir_all(dir).map_err(io_err(dir))?;
        let tmp = self.root.join("tmp").join(temp_name(dest));
        let mut f = fs::File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(bytes).map_err(io_err(&tmp))?;
        drop(f);
        fs::rename(&tmp, dest).map_err(|e| {
            let _ = fs::remove_file(&tmp);
            io_err(dest)(e)
        })
    }

    /// Every manifest in the cache, with the problem if it is unusable.
    pub fn entries(&self) -> Vec<(PathBuf, Result<Manifest, String>)> {
        let mut out = Vec::new();
        let Ok(stages) = fs::read_dir(self.root.join("manifests")) else {
            return out;
        };
        let mut stage_dirs: Vec<PathBuf> = stages.flatten().map(|e| e.path()).collect();
        stage_dirs.sort();
        for dir in stage_dirs {
            let Ok(files) = fs::read_dir(&dir) else {
                continue;
            };
            let mut files: Vec<PathBuf> = files.flatten().map(|e| e.path()).collect();
            files.sort();
            for path in files {
                let parsed = fs::read(&path).map_err(|e| e.to_string()).and_then(|t| {
                    serde_json::from_slice::<Manifest>(&t).map_err(|e| e.to_string())
                });
                out.push((path, parsed));
            }
        }
        out
    }

    /// Every run record, or why it cannot be read (callers that delete by
    /// what records reference must not treat an unreadable one as empty).
    pub fn runs(&self) -> Vec<(PathBuf, Result<RunRecord, String>)> {
        let Ok(dir) = fs::read_dir(self.root.join("runs")) else {
            return Vec::new();
        };
        let mut out: Vec<(PathBuf, Result<RunRecord, String>)> = dir
            .flatten()
            .map(|e| {
                let rec = fs::read(e.path())
                    .map_err(|e| e.to_string())
                    .and_then(|t| serde_json::from_slice(&t).map_err(|e| e.to_string()));
                (e.path(), rec)
            })
            .collect();
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }

    /// All blob digests present.
    pub fn blobs(&self) -> Vec<(PathBuf, Option<Digest>)> {
        let mut out = Vec::new();
        let Ok(shards) = fs::read_dir(self.root.join("blobs")) else {
            return out;
        };
        for shard in shards.flatten() {
            let Ok(files) = fs::read_dir(shard.path()) else {
                continue;
            };
            for f in files.flatten() {
                let d = f.file_name().to_str().and_then(Digest::from_hex);
                out.push((f.path(), d));
            }
        }
        out.sort();
        out
    }
}

fn temp_name(dest: &Path) -> String {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let leaf = dest.file_name().and_then(|s| s.to_str()).unwrap_or("entry");
    format!(
        "{}.{}.{}.tmp",
        leaf,
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

#[cfg(test)]
mod tests;
