//! Same inputs, same artifact bytes, whatever the thread count: the rabbit
//! job run with 1 and with 4 rayon threads (with either time law) stores the same blobs (the cache
//! is content-addressed, so equal file names are equal bytes).

mod common;

use common::*;

fn blob_names(cache: &std::path::Path) -> Vec<String> {
    let mut names = Vec::new();
    for shard in std::fs::read_dir(cache.join("blobs")).unwrap().flatten() {
        for f in std::fs::read_dir(shard.path()).unwrap().flatten() {
            names.push(f.file_name().to_string_lossy().into_owned());
        }
    }
    names.sort();
    names
}

#[test]
fn artifacts_are_identical_for_one_and_four_threads() {
    same_blobs_for_one_and_four_threads("");
}

/// The time-optimal law solves its motions in parallel.
#[test]
fn time_optimal_artifacts_are_identical_for_one_and_four_threads() {
    same_blobs_for_one_and_four_threads("[timing]\nmethod = \"time_optimal\"\n");
}

fn same_blobs_for_one_and_four_threads(extra: &str) {
    let sb = Sandbox::new();
    let job = sb.rabbit_job(extra);
    let mut caches = Vec::new();
    for threads in ["1", "4"] {
        let cache = sb.path().join(format!("cache-{threads}"));
        let out = robodraw_cmd(&cache)
            .env("RAYON_NUM_THREADS", threads)
            .args(["run", job.to_str().unwrap()])
            .output()
            .unwrap();
        assert_code(&out, 0);
        caches.push(blob_names(&cache));
    }
    assert!(caches[0].len() >= 9, "{:?}", caches[0]);
    assert_eq!(caches[0], caches[1]);
}
