//! Engine benchmarks: a fully cached run (hash sources, look up and verify
//! every entry), a re-plan after changing only the rotation (map and what
//! follows up to `check` run, segment and flatten are cache hits), and the
//! `execute` stage of the rabbit job alone (the simulated drawing).
//!
//! `replan_job/*` is the same re-plan on the jobs issue 13's target names
//! (`jobs/rabbit.toml`, and the bunny of `tests/real_meshes.rs` with its
//! pose), in process: the figure to hold against `robodraw run`'s wall time
//! (`benches/replan.sh`), which adds a process start and cold memory.
//!
//! `ROBODRAW_EXTRA_MESHES=/path/to/meshes cargo bench --bench engine` adds
//! the Stanford bunny; without it only the project's rabbit is measured.

use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::{RunOptions, Status};
use robodraw::stages::PIPELINE;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A job on `mesh` with the smiley at `anchor_mm`, written into `dir`.
fn job(
    dir: &Path,
    name: &str,
    mesh: &Path,
    units: &str,
    anchor_mm: [f64; 3],
    rotation: f64,
) -> JobFile {
    let text = format!(
        "[object]\nmesh = \"{}\"\nunits = \"{units}\"\n[pattern]\nfile = \"{}\"\n[placement]\nanchor = {{ point_mm = [{}, {}, {}] }}\nsize_mm = 30\nrotation_deg = {rotation}\n",
        mesh.display(),
        repo().join("examples/smiley.svg").display(),
        anchor_mm[0],
        anchor_mm[1],
        anchor_mm[2],
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    JobFile::load(&path).unwrap()
}

fn run(job: &JobFile, cache: &Cache) -> Vec<Status> {
    run_with(job, cache, Some("check"), &[])
}

/// The plan, up to `until`, with `force`d stages rerun.
fn run_with(job: &JobFile, cache: &Cache, until: Option<&str>, force: &[String]) -> Vec<Status> {
    let opts = RunOptions {
        until,
        force,
        lock_timeout: Duration::from_secs(60),
        observer: None,
        stop: None,
    };
    let out = PIPELINE.run(job, cache, &opts, &mut |_| {}).unwrap();
    assert!(
        out.ok(),
        "{:?}",
        out.reports.iter().find_map(|r| r.error.as_ref())
    );
    out.reports.iter().map(|r| r.status).collect()
}

fn bench_mesh(c: &mut Criterion, name: &str, mesh: &Path, units: &str, anchor_mm: [f64; 3]) {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::create(&dir.path().join("cache")).unwrap();
    let warm = job(dir.path(), name, mesh, units, anchor_mm, 0.0);
    run(&warm, &cache);
    c.bench_function(&format!("cached_run/{name}"), |b| {
        b.iter(|| assert!(run(&warm, &cache).iter().all(|s| *s == Status::Cached)))
    });
    let mut k = 0u64;
    c.bench_function(&format!("replan_after_rotation/{name}"), |b| {
        b.iter(|| {
            k += 1;
            let rotated = job(dir.path(), name, mesh, units, anchor_mm, k as f64 * 1e-3);
            run(&rotated, &cache)
        })
    });
}

/// Re-plans from `map` on (rotation only) of a whole job file's text, in
/// which `{rotation}` stands for `placement.rotation_deg`.
fn bench_replan_job(c: &mut Criterion, name: &str, text: &str) {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::create(&dir.path().join("cache")).unwrap();
    let path = dir.path().join(format!("{name}.toml"));
    let write = |rotation: f64| {
        std::fs::write(&path, text.replace("{rotation}", &rotation.to_string())).unwrap();
        JobFile::load(&path).unwrap()
    };
    run(&write(0.0), &cache);
    let mut k = 0u64;
    c.bench_function(&format!("replan_job/{name}"), |b| {
        b.iter(|| {
            // A rotation never used before: map and what follows rerun.
            k += 1;
            run(&write(k as f64 * 1e-3), &cache)
        })
    });
}

/// The rabbit job's `execute` stage: the whole simulated drawing (approach,
/// 22.7 s of plan, hold) at 8 kHz, everything before it cached.
fn bench_execute(c: &mut Criterion) {
    let job = JobFile::load(&repo().join("jobs/rabbit.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::create(&dir.path().join("cache")).unwrap();
    run_with(&job, &cache, None, &[]);
    let force = ["execute".to_string()];
    let mut g = c.benchmark_group("execute");
    g.sample_size(10);
    g.bench_function("rabbit", |b| {
        b.iter(|| run_with(&job, &cache, None, &force))
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_execute(c);
    bench_mesh(
        c,
        "rabbit",
        &repo().join("examples/rabbit.obj"),
        "mm",
        [-5.0, 38.0, 40.0],
    );
    let rabbit = std::fs::read_to_string(repo().join("jobs/rabbit.toml"))
        .unwrap()
        .replace(
            "../examples",
            &repo().join("examples").display().to_string(),
        )
        .replace("size_mm = 40", "size_mm = 40\nrotation_deg = {rotation}");
    assert!(
        rabbit.contains("{rotation}"),
        "jobs/rabbit.toml has no `size_mm = 40` line to put the rotation after"
    );
    bench_replan_job(c, "rabbit", &rabbit);
    match std::env::var_os("ROBODRAW_EXTRA_MESHES") {
        Some(dir) => {
            let bunny = Path::new(&dir).join("stanford-bunny.obj");
            bench_mesh(c, "bunny", &bunny, "m", [-3.0, 75.0, 58.8]);
            // tests/real_meshes.rs's bunny case: the smiley at its back.
            let text = format!(
                "[object]\nmesh = \"{}\"\nunits = \"m\"\n[pattern]\nfile = \"{}\"\n\
                 [placement]\nanchor = {{ point_mm = [-25.3, 126.2, 11.5] }}\nsize_mm = 30\nrotation_deg = {{rotation}}\n\
                 [pose.fixed]\nposition_mm = [650, -150, 24]\nquaternion = [0.7071067811865476, 0.7071067811865476, 0, 0]\n",
                bunny.display(),
                repo().join("examples/smiley.svg").display(),
            );
            bench_replan_job(c, "bunny", &text);
        }
        None => eprintln!("skipped: bunny benchmarks: ROBODRAW_EXTRA_MESHES is unset"),
    }
}

criterion_group! {
    name = engine;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(4));
    targets = benches
}
criterion_main!(engine);
