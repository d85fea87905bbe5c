//! The engine's rules on a small fake pipeline: caching, reruns limited to
//! what a change reaches, early cutoff, explanations.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use serde_json::{Value, json};

use super::*;

fn params_a(job: &JobFile) -> Value {
    json!({"object": {"units": job.job.object.units}})
}
fn params_b(job: &JobFile) -> Value {
    json!({"placement": {"rotation_deg": job.job.placement.rotation_deg}})
}
fn params_none(_: &JobFile) -> Value {
    json!({})
}
fn sources_a(job: &JobFile) -> Vec<SourceSpec> {
    vec![SourceSpec {
        key: "object.mesh",
        path: job.job.object.mesh.clone(),
    }]
}
fn no_sources(_: &JobFile) -> Vec<SourceSpec> {
    Vec::new()
}
/// `a` outputs the file's length (so a units change reruns it, same bytes).
fn run_a(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let len = ctx.source("object.mesh")?.1.len() as u64;
    ctx.note("a ran");
    Ok(StageOutput::new(len))
}
fn run_b(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let a: Arc<u64> = ctx.input("a")?;
    Ok(StageOutput::new((*a, ctx.job.job.placement.rotation_deg)))
}
/// `c` gives way to a stop inside itself, as `check` does.
fn run_c(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    if ctx.stop()() {
        return Err(StageError::stopped("c"));
    }
    let b: Arc<(u64, f64)> = ctx.input("b")?;
    if b.1 > 1000.0 {
        return Err(StageError::new("rotation too large"));
    }
    Ok(StageOutput::new(b.0 as f64 + b.1))
}
fn no_export(
    _: &Artifacts,
    _: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    Ok(Vec::new())
}

const fn stage(
    name: &'static str,
    inputs: &'static [&'static str],
    params: fn(&JobFile) -> Value,
    sources: fn(&JobFile) -> Vec<SourceSpec>,
    run: fn(&mut StageCtx<'_>) -> Result<StageOutput, StageError>,
) -> StageDef {
    StageDef {
        name,
        version: 1,
        inputs,
        summary: "",
        artifact: "Test",
        params,
        sources,
        run,
        cache: CachePolicy::Cached,
        export: no_export,
    }
}

static FAKE: [StageDef; 3] = [
    stage("a", &[], params_a, sources_a, run_a),
    stage("b", &["a"], params_b, no_sources, run_b),
    stage("c", &["b"], params_none, no_sources, run_c),
];
static PIPE: Pipeline = Pipeline { stages: &FAKE };

struct World {
    dir: tempfile::TempDir,
}

impl World {
    fn new() -> World {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.obj"), b"v 0 0 0\n").unwrap();
        std::fs::write(dir.path().join("p.svg"), b"<svg/>").unwrap();
        World { dir }
    }
    fn job(&self, extra: &str) -> JobFile {
        let text = format!("[object]\nmesh = \"m.obj\"\n{extra}\n[pattern]\nfile = \"p.svg\"\n");
        let path = self.dir.path().join("job.toml");
        std::fs::write(&path, &text).unwrap();
        JobFile::load(&path).unwrap()
    }
    fn cache(&self) -> Cache {
        Cache::create(&self.dir.path().join("cache")).unwrap()
    }
    fn run(&self, job: &JobFile, force: &[String]) -> Vec<(&'static str, Status)> {
        let opts = RunOptions {
            until: None,
            force,
            lock_timeout: Duration::from_secs(5),
            observer: None,
            stop: None,
        };
        let out = PIPE.run(job, &self.cache(), &opts, &mut |_| {}).unwrap();
        out.reports.iter().map(|r| (r.stage, r.status)).collect()
    }
    /// A run whose stop says yes from its `question`-th asking on (0-based).
    fn run_stopped_at(&self, job: &JobFile, question: usize) -> RunOutcome {
        let asked = std::sync::atomic::AtomicUsize::new(0);
        let stop = || asked.fetch_add(1, std::sync::atomic::Ordering::SeqCst) >= question;
        let opts = RunOptions {
            stop: Some(&stop),
            lock_timeout: Duration::from_secs(5),
            ..RunOptions::default()
        };
        PIPE.run(job, &self.cache(), &opts, &mut |_| {}).unwrap()
    }
}

use Status::{Cached, Failed, Ran};

#[test]
fn second_run_is_all_cached() {
    let w = World::new();
    let job = w.job("");
    assert_eq!(w.run(&job, &[]), vec![("a", Ran), ("b", Ran), ("c", Ran)]);
    assert_eq!(
        w.run(&job, &[]),
        vec![("a", Cached), ("b", Cached), ("c", Cached)]
    );
}

#[test]
fn a_changed_key_reruns_only_its_stage_and_what_follows() {
    let w = World::new();
    w.run(&w.job(""), &[]);
    let rotated = w.job("[placement]\nrotation_deg = 30");
    assert_eq!(
        w.run(&rotated, &[]),
        vec![("a", Cached), ("b", Ran), ("c", Ran)]
    );
}

#[test]
fn an_upstream_rerun_with_identical_output_stops_there() {
    let w = World::new();
    w.run(&w.job(""), &[]);
    let cm = w.job("units = \"cm\"");
    assert_eq!(
        w.run(&cm, &[]),
        vec![("a", Ran), ("b", Cached), ("c", Cached)]
    );
}

#[test]
fn a_changed_source_file_reruns_its_reader() {
    let w = World::new();
    let job = w.job("");
    w.run(&job, &[]);
    std::fs::write(w.dir.path().join("m.obj"), b"v 0 0 0\nv 1 0 0\n").unwrap();
    assert_eq!(w.run(&job, &[]), vec![("a", Ran), ("b", Ran), ("c", Ran)]);
}

#[test]
fn force_reruns_a_cached_stage() {
    let w = World::new();
    let job = w.job("");
    w.run(&job, &[]);
    assert_eq!(
        w.run(&job, &["b".to_string()]),
        vec![("a", Cached), ("b", Ran), ("c", Cached)]
    );
}

#[test]
fn plan_explains_which_key_changed_and_what_follows() {
    let w = World::new();
    w.run(&w.job(""), &[]);
    let rotated = w.job("[placement]\nrotation_deg = 30");
    let plan = PIPE.plan(&rotated, &w.cache(), None).unwrap();
    let lines: Vec<String> = plan
        .iter()
        .map(|e| {
            format!(
                "{}: {}",
                e.stage,
                e.reason.as_ref().map_or("cached".into(), |r| r.to_string())
            )
        })
        .collect();
    assert_eq!(
        lines,
        vec![
            "a: cached".to_string(),
            "b: job key `placement.rotation_deg` changed from 0.0 to 30.0".to_string(),
            "c: input `b` will be rebuilt first".to_string(),
        ]
    );
}

#[test]
fn a_failed_stage_stops_the_run_and_is_not_cached() {
    let w = World::new();
    let bad = w.job("[placement]\nrotation_deg = 5000");
    assert_eq!(
        w.run(&bad, &[]),
        vec![("a", Ran), ("b", Ran), ("c", Failed)]
    );
    assert_eq!(
        w.run(&bad, &[]),
        vec![("a", Cached), ("b", Cached), ("c", Failed)]
    );
}

#[test]
fn until_runs_only_the_needed_stages() {
    let w = World::new();
    let opts = RunOptions {
        until: Some("b"),
        force: &[],
        lock_timeout: Duration::from_secs(5),
        observer: None,
        stop: None,
    };
    let out = PIPE
        .run(&w.job(""), &w.cache(), &opts, &mut |_| {})
        .unwrap();
    let names: Vec<&str> = out.reports.iter().map(|r| r.stage).collect();
    assert_eq!(names, vec!["a", "b"]);
    assert!(matches!(
        PIPE.selection(Some("zz")),
        Err(EngineError::UnknownStage(..))
    ));
}

#[test]
fn a_corrupt_blob_is_rebuilt() {
    let w = World::new();
    let job = w.job("");
    w.run(&job, &[]);
    corrupt_every_blob(&w.dir.path().join("cache"));
    let mut dropped = Vec::new();
    let opts = RunOptions {
        until: None,
        force: &[],
        lock_timeout: Duration::from_secs(5),
        observer: None,
        stop: None,
    };
    let out = PIPE
        .run(&job, &w.cache(), &opts, &mut |e| {
            if let Event::Dropped(s, _) = e {
                dropped.push(s)
            }
        })
        .unwrap();
    assert_eq!(dropped, vec!["a", "b", "c"]);
    assert!(out.reports.iter().all(|r| r.status == Ran));
    assert_eq!(
        w.run(&job, &[]),
        vec![("a", Cached), ("b", Cached), ("c", Cached)]
    );
}

fn corrupt_every_blob(cache: &Path) {
    for shard in std::fs::read_dir(cache.join("blobs")).unwrap() {
        for f in std::fs::read_dir(shard.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            let mut b = std::fs::read(&p).unwrap();
            b[0] ^= 0x40;
            std::fs::write(&p, b).unwrap();
        }
    }
}

#[test]
fn a_stopped_run_ends_before_the_next_stage_and_keeps_what_it_did() {
    let w = World::new();
    let job = w.job("");
    // Asked before a, b and c: stop at the third question, before c.
    let out = w.run_stopped_at(&job, 2);
    assert!(out.stopped);
    let done: Vec<_> = out.reports.iter().map(|r| (r.stage, r.status)).collect();
    assert_eq!(done, vec![("a", Ran), ("b", Ran)]);
    // What the stopped run stored is cached; only c is left to run.
    assert_eq!(
        w.run(&job, &[]),
        vec![("a", Cached), ("b", Cached), ("c", Ran)]
    );
}

#[test]
fn a_stage_stopped_inside_is_neither_cached_nor_recorded() {
    let w = World::new();
    let job = w.job("");
    // Asked before a, b and c, then by c itself: stop there.
    let out = w.run_stopped_at(&job, 3);
    assert!(out.stopped && out.ok());
    let done: Vec<_> = out.reports.iter().map(|r| (r.stage, r.status)).collect();
    assert_eq!(done, vec![("a", Ran), ("b", Ran)]);
    // The next run computes c as if it had never been asked for.
    let opts = RunOptions {
        lock_timeout: Duration::from_secs(5),
        ..RunOptions::default()
    };
    let out = PIPE.run(&job, &w.cache(), &opts, &mut |_| {}).unwrap();
    let c = &out.reports[2];
    assert_eq!((c.stage, c.status), ("c", Ran));
    assert_eq!(c.reason.as_ref().unwrap().to_string(), "no cache entry");
}
