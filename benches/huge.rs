//! Huge patterns (issue 9, part 2): a pen-plotter drawing of many tiny
//! strokes, planned from scratch on the rabbit.
//!
//! - `huge/plan_10k`: 10,000 strokes (a 100 × 100 grid of short lines and
//!   small circles) through `check`; target ≤ 10 s.
//! - `huge/answer_200k`: 200,000 strokes (the 7.9 MB file); the plan
//!   lasts far longer than `check` allows, so the answer is a refusal;
//!   target ≤ 15 s and ≤ 300 MB of cache.
//!
//! Every iteration starts from an empty cache (nothing is cached between
//! runs). The first run of each case prints its per-stage times, the cache
//! size and the answer, which are the figures in the README.
//!
//! `cargo bench --bench huge` (both), `cargo bench --bench huge -- plan_10k`.

use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::{RunOptions, RunOutcome};
use robodraw::stages::PIPELINE;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// An SVG of `n` tiny strokes on a square grid `pitch` mm apart: short
/// horizontal lines and, every third cell, a small circle (both kinds the
/// plotter files of the issue are made of).
fn grid_svg(n: usize, pitch: f64) -> String {
    let side = (n as f64).sqrt().ceil() as usize;
    let size = side as f64 * pitch;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{size}mm\" height=\"{size}mm\" viewBox=\"0 0 {size} {size}\">\n<g fill=\"none\" stroke=\"black\" stroke-width=\"0.1\">\n"
    );
    for i in 0..n {
        let (x, y) = (
            (i % side) as f64 * pitch + 0.25 * pitch,
            (i / side) as f64 * pitch + 0.5 * pitch,
        );
        if i % 3 == 2 {
            let r = 0.25 * pitch;
            writeln!(
                s,
                "<circle cx=\"{:.3}\" cy=\"{y:.3}\" r=\"{r:.3}\"/>",
                x + r
            )
            .unwrap();
        } else {
            writeln!(s, "<path d=\"M{x:.3} {y:.3}h{:.3}\"/>", 0.5 * pitch).unwrap();
        }
    }
    s.push_str("</g>\n</svg>\n");
    s
}

/// The rabbit job (jobs/rabbit.toml: the smiley's place on the flank) with
/// the grid as its pattern, written into `dir`.
fn job(dir: &Path, name: &str, n: usize) -> JobFile {
    let svg = dir.join(format!("{name}.svg"));
    std::fs::write(&svg, grid_svg(n, 1.0)).unwrap();
    let text = format!(
        "[object]\nmesh = \"{}\"\nunits = \"mm\"\n[pattern]\nfile = \"{}\"\nspacing_mm = 1.0\n\
         [placement]\nanchor = {{ point_mm = [-5, 38, 40] }}\nsize_mm = 40\nup = [0, 0, 1]\n\
         [path]\nlift_mm = 10\nspeed_mm_s = 20\ntravel_speed_mm_s = 60\n[force]\ntarget_n = 4\n\
         [pose.fixed]\nposition_mm = [800, 0, 150]\nquaternion = [0.7071067811865476, 0, 0, 0.7071067811865476]\n",
        repo().join("examples/rabbit.obj").display(),
        svg.display(),
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    JobFile::load(&path).unwrap()
}

fn run(job: &JobFile, cache: &Cache) -> RunOutcome {
    let opts = RunOptions {
        // What is timed: the plan through `check`, not `execute` (which would
        // simulate the whole 7.7 h drawing).
        until: Some("check"),
        force: &[],
        lock_timeout: Duration::from_secs(60),
        observer: None,
        stop: None,
    };
    PIPELINE.run(job, cache, &opts, &mut |_| {}).unwrap()
}

fn dir_bytes(p: &Path) -> u64 {
    std::fs::read_dir(p)
        .map(|rd| {
            rd.flatten()
                .map(|e| match e.metadata() {
                    Ok(m) if m.is_dir() => dir_bytes(&e.path()),
                    Ok(m) => m.len(),
                    Err(_) => 0,
                })
                .sum()
        })
        .unwrap_or(0)
}

/// One planning run from an empty cache; prints the figures when `report`.
fn plan_once(dir: &Path, job: &JobFile, report: bool, expect_ok: bool) -> Duration {
    let cache_dir = dir.join("cache");
    let _ = std::fs::remove_dir_all(&cache_dir);
    let cache = Cache::create(&cache_dir).unwrap();
    let start = Instant::now();
    let out = run(job, &cache);
    let elapsed = start.elapsed();
    let error = out.reports.iter().find_map(|r| r.error.as_ref());
    if report {
        let stages: Vec<String> = out
            .reports
            .iter()
            .map(|r| format!("{} {:.2} s", r.stage, r.seconds))
            .collect();
        eprintln!(
            "\n{:.2} s, cache {:.1} MB: {}\n  answer: {}",
            elapsed.as_secs_f64(),
            dir_bytes(&cache_dir) as f64 / 1e6,
            stages.join(", "),
            error.map_or("planned".to_string(), |e| e.message.clone()),
        );
    }
    assert_eq!(error.is_none(), expect_ok, "{error:?}");
    elapsed
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("huge");
    // One plan per sample (a plan takes seconds), the fewest samples
    // criterion takes.
    g.sample_size(10).sampling_mode(SamplingMode::Flat);
    for (name, n, expect_ok) in [("plan_10k", 10_000, true), ("answer_200k", 200_000, false)] {
        let dir = tempfile::tempdir().unwrap();
        let job = job(dir.path(), name, n);
        let mut first = true;
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                (0..iters)
                    .map(|_| plan_once(dir.path(), &job, std::mem::take(&mut first), expect_ok))
                    .sum()
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = huge;
    config = Criterion::default().warm_up_time(Duration::from_millis(1)).measurement_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(huge);
