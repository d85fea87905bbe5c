use super::*;

fn manifest(stage: &str, key: Digest, bytes: &[u8]) -> Manifest {
    Manifest {
        format: MANIFEST_FORMAT,
        stage: stage.into(),
        key,
        components: KeyComponents {
            version: 1,
            params: serde_json::json!({}),
            inputs: Default::default(),
            sources: Default::default(),
        },
        output: OutputRecord {
            digest: Digest::of(bytes),
            bytes: bytes.len() as u64,
            artifact: "Test".into(),
        },
        seconds: 0.0,
        notes: vec![],
        measured: None,
        robodraw: "test".into(),
    }
}

#[test]
fn store_then_lookup_verifies_and_returns_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::create(dir.path()).unwrap();
    assert!(dir.path().join("CACHEDIR.TAG").is_file());
    let key = Digest::of(b"key");
    cache
        .store(&manifest("mesh", key, b"hello"), b"hello")
        .unwrap();
    match cache.lookup("mesh", &key, true).unwrap() {
        Lookup::Hit(m, bytes) => {
            assert_eq!(bytes, b"hello");
            assert_eq!(m.stage, "mesh");
        }
        _ => panic!("expected a hit"),
    }
    assert!(matches!(
        cache.lookup("mesh", &Digest::of(b"other"), true).unwrap(),
        Lookup::Miss
    ));
    // Nothing is left in tmp/ after a store.
    assert_eq!(
        std::fs::read_dir(dir.path().join("tmp")).unwrap().count(),
        0
    );
}

#[test]
fn a_flipped_byte_is_detected_and_the_entry_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::create(dir.path()).unwrap();
    let key = Digest::of(b"key");
    let m = manifest("mesh", key, b"hello");
    cache.store(&m, b"hello").unwrap();
    let blob = cache.blob_path(&m.output.digest);
    let mut bytes = std::fs::read(&blob).unwrap();
    bytes[0] ^= 1;
    std::fs::write(&blob, bytes).unwrap();
    match cache.lookup("mesh", &key, true).unwrap() {
        Lookup::Dropped(EntryProblem::CorruptBlob { expected, .. }) => {
            assert_eq!(expected, m.output.digest)
        }
        _ => panic!("expected a dropped corrupt entry"),
    }
    assert!(
        !cache.has_entry("mesh", &key),
        "the corrupt entry's manifest is removed"
    );
}

#[test]
fn a_manifest_without_its_blob_is_a_dropped_entry() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::create(dir.path()).unwrap();
    let key = Digest::of(b"key");
    let m = manifest("mesh", key, b"hello");
    cache.store(&m, b"hello").unwrap();
    std::fs::remove_file(cache.blob_path(&m.output.digest)).unwrap();
    assert!(matches!(
        cache.lookup("mesh", &key, false).unwrap(),
        Lookup::Dropped(EntryProblem::MissingBlob(_))
    ));
}

#[cfg(unix)]
#[test]
fn a_read_only_cache_folder_is_a_clear_error() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let ro = dir.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    // root ignores permissions; the check only means something for others.
    if std::fs::write(ro.join("x"), b"").is_ok() {
        eprintln!("skipped: a_read_only_cache_folder_is_a_clear_error: running as root");
        return;
    }
    let err = Cache::create(&ro).unwrap_err().to_string();
    assert!(err.contains("is not writable"), "{err}");
    assert!(err.contains("--cache DIR"), "{err}");
}

#[test]
fn exclusive_lock_waits_and_times_out_naming_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::create(dir.path()).unwrap();
    let t = std::time::Duration::from_millis(100);
    let _held = cache
        .lock(LockMode::Exclusive, "first run", t, &mut |_| {})
        .unwrap();
    let mut waited_for = String::new();
    let err = cache
        .lock(LockMode::Exclusive, "second run", t, &mut |h| {
            waited_for = h.to_string()
        })
        .unwrap_err();
    assert!(waited_for.contains("first run"), "{waited_for}");
    assert!(err.to_string().contains("first run"), "{err}");
}
