//! `robodraw cache verify|gc|clean`.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::Duration;

use robodraw::cache::{Cache, Digest, LockMode, Lookup};

use super::Failure;

const LOCK_WAIT: Duration = Duration::from_secs(600);

fn open(dir: &Path) -> Result<(Cache, robodraw::cache::CacheLock), Failure> {
    if !dir.join("CACHEDIR.TAG").is_file() {
        return Err(Failure::environment(format!(
            "error: `{}` is not a robodraw cache (no CACHEDIR.TAG); pass the folder with --cache DIR",
            dir.display()
        )));
    }
    let cache = Cache::create(dir)?;
    let lock = cache.lock(LockMode::Exclusive, "robodraw cache", LOCK_WAIT, &mut |h| {
        eprintln!("  waiting for the cache lock, held by {h}")
    })?;
    Ok((cache, lock))
}

/// Re-hashes every entry; drops and reports corrupt ones. Exit 1 if any.
pub fn verify(dir: &Path) -> Result<u8, Failure> {
    let (cache, _lock) = open(dir)?;
    let (mut good, mut bad) = (0usize, 0usize);
    for (path, entry) in cache.entries() {
        match entry {
            Err(why) => {
                bad += 1;
                eprintln!("  corrupt manifest {} ({why}); removed", path.display());
                let _ = std::fs::remove_file(&path);
            }
            Ok(m) => match cache.lookup(&m.stage, &m.key, true)? {
                Lookup::Hit(..) => good += 1,
                Lookup::Dropped(problem) => {
                    bad += 1;
                    eprintln!(
                        "  {} {}: {problem}; entry removed, the next run rebuilds it",
                        m.stage,
                        m.key.short()
                    );
                }
                Lookup::Miss => {}
            },
        }
    }
    eprintln!("verified {good} entries, {bad} corrupt");
    Ok(if bad == 0 { 0 } else { 1 })
}

/// Keeps what the last run of each still-existing job uses; removes the
/// rest, unreferenced blobs and stray temporary files. While a run record
/// cannot be read it may use any entry, so then every entry is kept.
pub fn gc(dir: &Path) -> Result<u8, Failure> {
    let (cache, _lock) = open(dir)?;
    let live_keys = live_keys(&cache);
    let (mut kept, mut removed) = (0usize, 0usize);
    let mut live_blobs: BTreeSet<Digest> = BTreeSet::new();
    for (path, entry) in cache.entries() {
        match entry {
            Ok(m)
                if live_keys
                    .as_ref()
                    .is_none_or(|k| k.contains(&(m.stage.clone(), m.key))) =>
            {
                kept += 1;
                live_blobs.insert(m.output.digest);
            }
            // Unused, or a manifest that cannot be parsed (never served).
            _ => {
                removed += 1;
                let _ = std::fs::remove_file(&path);
            }
        }
    }
    let mut freed = 0u64;
    for (path, digest) in cache.blobs() {
        if digest.is_none_or(|d| !live_blobs.contains(&d)) {
            freed += std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let _ = std::fs::remove_file(&path);
        }
    }
    freed += cache.remove_stray_temporaries();
    eprintln!(
        "kept {kept} entries, removed {removed}, freed {:.1} MB",
        freed as f64 / 1e6
    );
    Ok(0)
}

/// The (stage, key) pairs the last runs of existing jobs use, dropping the
/// records of jobs that are gone; `None` (with a warning per record) when
/// a record cannot be read, since nothing is then provably unused.
fn live_keys(cache: &Cache) -> Option<BTreeSet<(String, Digest)>> {
    let mut live = BTreeSet::new();
    let mut unreadable = false;
    for (path, run) in cache.runs() {
        match run {
            Err(why) => {
                unreadable = true;
                eprintln!(
                    "  warning: run record {} cannot be read ({why}); it may use any entry, so \
                     every entry is kept (delete the record, or rerun its job, then gc again)",
                    path.display()
                );
            }
            Ok(run) if !Path::new(&run.job).is_file() => {
                let _ = std::fs::remove_file(&path);
            }
            Ok(run) => live.extend(run.stages.iter().map(|(s, r)| (s.clone(), r.key))),
        }
    }
    (!unreadable).then_some(live)
}

/// Removes every entry (the folder and its CACHEDIR.TAG stay).
pub fn clean(dir: &Path) -> Result<u8, Failure> {
    let (cache, _lock) = open(dir)?;
    for sub in ["blobs", "manifests", "runs", "tmp"] {
        let path = cache.root().join(sub);
        std::fs::remove_dir_all(&path)
            .or_else(|e| {
                if e.kind() == std::io::ErrorKind::NotFound {
                    Ok(())
                } else {
                    Err(e)
                }
            })
            .map_err(|e| {
                Failure::failed(format!("error: cannot remove `{}`: {e}", path.display()))
            })?;
    }
    Cache::create(dir)?;
    eprintln!("cache `{}` is empty", dir.display());
    Ok(0)
}
