//! `robodraw export`: run what is needed, then write the stage's artifact
//! in formats other tools open.

use std::path::Path;
use std::time::Duration;

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::{Event, ExportOptions, RunOptions, Status};
use robodraw::stages::PIPELINE;

use super::Failure;
use super::output::Output;

/// Exports `stage` of `job` into `out`.
pub fn export(
    job: &JobFile,
    cache_dir: &Path,
    stage: &str,
    out: &Path,
    options: &ExportOptions,
) -> Result<u8, Failure> {
    let def = PIPELINE.stage(stage)?;
    let cache = Cache::create(cache_dir)?;
    let printer = Output::new(false);
    let opts = RunOptions {
        until: Some(stage),
        force: &[],
        lock_timeout: Duration::from_secs(600),
        observer: None,
    };
    // The same warnings `run` prints: a repaired entry must not go unsaid.
    let outcome = PIPELINE.run(job, &cache, &opts, &mut |event| match event {
        Event::Waiting(holder) => printer.lock_wait(holder),
        Event::Dropped(stage, problem) => printer.dropped(stage, problem),
        Event::Started(_) | Event::Finished(_) => {}
    })?;
    if let Some(failed) = outcome.reports.iter().find(|r| r.status == Status::Failed) {
        let why = failed
            .error
            .as_ref()
            .map(|e| e.to_string())
            .unwrap_or_default();
        return Err(Failure::failed(format!(
            "error: stage `{}` failed: {why}",
            failed.stage
        )));
    }
    let files = (def.export)(&outcome.artifacts, job, options).map_err(|e| {
        if e.usage {
            Failure::usage(format!("error: {e}"))
        } else {
            Failure::failed(format!("error: exporting `{stage}`: {e}"))
        }
    })?;
    std::fs::create_dir_all(out).map_err(|e| {
        Failure::environment(format!("error: cannot create `{}`: {e}", out.display()))
    })?;
    for f in &files {
        let path = out.join(&f.name);
        std::fs::write(&path, &f.bytes).map_err(|e| {
            Failure::environment(format!("error: cannot write `{}`: {e}", path.display()))
        })?;
        printer.human(&format!("  wrote {}", path.display()));
    }
    Ok(0)
}
