//! `run`, `plan` and `status`.

use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::json;

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::{Event, RunOptions, Status};
use robodraw::stages::PIPELINE;

use super::Failure;
use super::output::{Output, round6};

/// `robodraw run`.
pub fn run(
    job: &JobFile,
    cache_dir: &Path,
    until: Option<&str>,
    force: &[String],
    json: bool,
    lock_timeout: Duration,
) -> Result<u8, Failure> {
    let start = Instant::now();
    let cache = Cache::create(cache_dir)?;
    let mut out = Output::new(json);
    out.human(&format!(
        "robodraw run {} (cache {})",
        job.display,
        cache_dir.display()
    ));
    let opts = RunOptions {
        until,
        force,
        lock_timeout,
    };
    let outcome = {
        let out = &mut out;
        PIPELINE.run(job, &cache, &opts, &mut |event| on_event(out, event))?
    };
    out.finish();
    let ok = outcome.ok();
    let ran = outcome
        .reports
        .iter()
        .filter(|r| r.status == Status::Ran)
        .count();
    let cached = outcome
        .reports
        .iter()
        .filter(|r| r.status == Status::Cached)
        .count();
    let seconds = start.elapsed().as_secs_f64();
    if ok {
        out.human(&format!(
            "done in {seconds:.3} s ({ran} ran, {cached} cached)"
        ));
    }
    out.done(ok, seconds);
    Ok(if ok { 0 } else { 1 })
}

fn on_event(out: &mut Output, event: Event<'_>) {
    match event {
        Event::Waiting(holder) => out.lock_wait(holder),
        Event::Started(stage) => out.start(stage),
        Event::Dropped(stage, problem) => out.dropped(stage, problem),
        Event::Finished(r) => {
            out.finish();
            let why = r.reason.as_ref().map(|r| r.to_string());
            let tail = match (r.status, &why) {
                (Status::Ran, Some(w)) => format!("  because {w}"),
                _ => String::new(),
            };
            out.human(&format!(
                "  {:<10} {:<6} {:>8.3} s{tail}",
                r.stage,
                r.status.as_str(),
                r.seconds
            ));
            // Notes (repair report, warnings) when the stage ran; a cached
            // stage's notes are in its manifest and in `export`.
            if r.status != Status::Cached {
                for note in &r.notes {
                    out.human(&format!("  {:<10} {note}", ""));
                }
            }
            if let Some(e) = &r.error {
                out.human(&format!("error: stage `{}` failed: {e}", r.stage));
            }
            let mut rec = json!({
                "type": "stage",
                "stage": r.stage,
                "status": r.status.as_str(),
                "key": r.key.to_hex(),
                "seconds": round6(r.seconds),
            });
            if let Some(w) = why {
                rec["reason"] = json!(w);
            }
            if let Some(e) = &r.error {
                rec["error"] = json!(robodraw::diag::printable(&e.to_string()));
            }
            out.record(rec);
        }
    }
}

/// `robodraw plan`.
pub fn plan(
    job: &JobFile,
    cache_dir: &Path,
    until: Option<&str>,
    json: bool,
) -> Result<u8, Failure> {
    let cache = Cache::open_read(cache_dir);
    let out = Output::new(json);
    let entries = PIPELINE.plan(job, &cache, until)?;
    for e in &entries {
        let key = e.key.map(|k| k.to_hex());
        match &e.reason {
            None => out.human(&format!("  {:<10} cached", e.stage)),
            Some(r) => out.human(&format!("  {:<10} will run because {r}", e.stage)),
        }
        out.record(json!({
            "type": "plan",
            "stage": e.stage,
            "status": if e.reason.is_none() { "cached" } else { "will_run" },
            "key": key,
            "reason": e.reason.as_ref().map(|r| r.to_string()),
        }));
    }
    Ok(0)
}

/// `robodraw status`: exit 0 when every stage is cached, 1 otherwise.
pub fn status(job: &JobFile, cache_dir: &Path, json: bool) -> Result<u8, Failure> {
    let cache = Cache::open_read(cache_dir);
    let out = Output::new(json);
    let entries = PIPELINE.plan(job, &cache, None)?;
    let stale: Vec<&str> = entries
        .iter()
        .filter(|e| e.reason.is_some())
        .map(|e| e.stage)
        .collect();
    let line = if stale.is_empty() {
        format!(
            "{}: up to date ({} stages cached)",
            job.display,
            entries.len()
        )
    } else {
        format!(
            "{}: {} of {} stages out of date: {}",
            job.display,
            stale.len(),
            entries.len(),
            stale.join(", ")
        )
    };
    out.human(&line);
    out.record(json!({"type": "status", "up_to_date": stale.is_empty(), "stale": stale}));
    Ok(if stale.is_empty() { 0 } else { 1 })
}
