//! Golden artifacts: every stage of every job in `jobs/` is compared with
//! `tests/golden/<stage>/<job>.json`.
//!
//! What is compared: the artifact as JSON, *summarised*: arrays longer than
//! 48 elements become `{len, head, tail, min, max, mean}` over their numbers,
//! so a golden file stays small (a mesh has tens of thousands of faces)
//! while any change in count, order, range or bulk shows.
//!
//! Tolerance: numbers are equal when |a − b| ≤ 1e-7 · max(1, |a|, |b|).
//! Artifacts are deterministic on one machine to the bit; the tolerance only
//! absorbs floating-point differences between CPUs (FMA, SIMD paths in the
//! sparse solver) — it is far below anything a user could see (1e-7 m is
//! 0.1 µm). Counts, strings and booleans compare exactly.
//!
//! `ROBODRAW_BLESS=1 cargo test --test golden` rewrites the files.

mod common;

use std::path::Path;

use serde_json::{Map, Value, json};

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::{RunOptions, Status};
use robodraw::stages::PIPELINE;

const LONG: usize = 48;
const REL: f64 = 1e-7;

#[test]
fn every_stage_of_every_example_job_matches_its_golden_artifact() {
    let bless = std::env::var_os("ROBODRAW_BLESS").is_some_and(|v| v == "1");
    let mut jobs: Vec<_> = std::fs::read_dir(common::repo().join("jobs"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    jobs.sort();
    assert!(!jobs.is_empty());
    // One thread per job: a job's stages are mostly sequential (the
    // simulated `execute` entirely), so the jobs side by side keep both of
    // CI's cores busy. Artifacts are the same bytes for any thread count,
    // and the failures are reported in the jobs' order.
    let failures: Vec<String> = std::thread::scope(|scope| {
        let runs: Vec<_> = jobs
            .iter()
            .map(|path| scope.spawn(move || compare_job(path, bless)))
            .collect();
        runs.into_iter()
            .flat_map(|run| run.join().expect("a job's comparison panicked"))
            .collect()
    });
    assert!(
        failures.is_empty(),
        "golden artifacts differ (bless with ROBODRAW_BLESS=1 if intended):\n  {}",
        failures.join("\n  ")
    );
}

/// Runs the job at `path` in a fresh cache and compares (or, with `bless`,
/// writes) every stage's golden artifact; the differences found.
fn compare_job(path: &Path, bless: bool) -> Vec<String> {
    let mut failures = Vec::new();
    let name = path.file_stem().unwrap().to_str().unwrap().to_string();
    let job = JobFile::load(path).unwrap_or_else(|d| panic!("{d}"));
    let cache_dir = tempfile::tempdir().unwrap();
    let cache = Cache::create(cache_dir.path()).unwrap();
    let opts = RunOptions::default();
    let outcome = PIPELINE.run(&job, &cache, &opts, &mut |_| {}).unwrap();
    for report in &outcome.reports {
        assert_eq!(
            report.status,
            Status::Ran,
            "{name}/{}: {:?}",
            report.stage,
            report.error
        );
        let def = PIPELINE.stage(report.stage).unwrap();
        let files = (def.export)(&outcome.artifacts, &job, &Default::default()).unwrap();
        let artifact = files
            .iter()
            .find(|f| f.name == format!("{}.json", report.stage))
            .expect("artifact JSON");
        let value: Value = serde_json::from_slice(&artifact.bytes).unwrap();
        let summary = summarise(&value);
        let golden = common::repo()
            .join("tests/golden")
            .join(report.stage)
            .join(format!("{name}.json"));
        if bless {
            write(&golden, &summary);
            continue;
        }
        match std::fs::read(&golden) {
            Err(_) => failures.push(format!("{}: missing (bless to create)", golden.display())),
            Ok(bytes) => {
                let expected: Value = serde_json::from_slice(&bytes).unwrap();
                let mut diffs = Vec::new();
                compare("", &expected, &summary, &mut diffs);
                if !diffs.is_empty() {
                    diffs.truncate(10);
                    failures.push(format!(
                        "{}:\n    {}",
                        golden.display(),
                        diffs.join("\n    ")
                    ));
                }
            }
        }
    }
    failures
}

fn write(path: &Path, v: &Value) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap() + "\n").unwrap();
}

/// The JSON with long arrays replaced by a fingerprint.
fn summarise(v: &Value) -> Value {
    match v {
        Value::Array(items) if items.len() > LONG => {
            let mut nums = Vec::new();
            for item in items {
                numbers(item, &mut nums);
            }
            let (min, max) = nums
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                    (lo.min(x), hi.max(x))
                });
            let mean = if nums.is_empty() {
                0.0
            } else {
                nums.iter().sum::<f64>() / nums.len() as f64
            };
            json!({
                "len": items.len(),
                "head": items[..4].iter().map(summarise).collect::<Vec<_>>(),
                "tail": items[items.len() - 4..].iter().map(summarise).collect::<Vec<_>>(),
                "numbers": nums.len(),
                "min": if nums.is_empty() { Value::Null } else { json!(min) },
                "max": if nums.is_empty() { Value::Null } else { json!(max) },
                "mean": mean,
            })
        }
        Value::Array(items) => Value::Array(items.iter().map(summarise).collect()),
        Value::Object(m) => Value::Object(
            m.iter()
                .map(|(k, v)| (k.clone(), summarise(v)))
                .collect::<Map<_, _>>(),
        ),
        other => other.clone(),
    }
}

fn numbers(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Number(n) => out.push(n.as_f64().unwrap_or(0.0)),
        Value::Array(a) => a.iter().for_each(|x| numbers(x, out)),
        Value::Object(m) => m.values().for_each(|x| numbers(x, out)),
        _ => {}
    }
}

fn compare(path: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if (x - y).abs() > REL * 1f64.max(x.abs()).max(y.abs()) {
                out.push(format!("{path}: expected {x}, got {y}"));
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                compare(&format!("{path}[{i}]"), p, q, out);
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            for k in x.keys().chain(y.keys().filter(|k| !x.contains_key(*k))) {
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => compare(&format!("{path}.{k}"), p, q, out),
                    (p, q) => out.push(format!("{path}.{k}: expected {p:?}, got {q:?}")),
                }
            }
        }
        (x, y) if x == y => {}
        (x, y) => out.push(format!("{path}: expected {x}, got {y}")),
    }
}
