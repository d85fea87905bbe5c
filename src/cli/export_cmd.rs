//! `robodraw export`: run what is needed, then write the stage's artifact
//! in formats other tools open. Several jobs (stage `execute` only) are
//! the same drawing in several modes: each job's files go into a folder
//! named after it, and `report.html` beside them compares the runs side by
//! side.

use std::path::Path;
use std::time::Duration;

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::{
    ErrorKind, Event, ExportFile, ExportOptions, RunOptions, RunOutcome, Status,
};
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
    let printer = Output::new(false);
    let outcome = run_until(job, cache_dir, stage, &printer)?;
    let files = export_files(&outcome, job, stage, options)?;
    write_files(&files, out, &printer)?;
    Ok(0)
}

/// Exports `execute` of each of `jobs` into `out/<job name>/`, and the
/// comparison `out/report.html`.
pub fn export_compare(
    jobs: &[JobFile],
    cache_dir: &Path,
    stage: &str,
    out: &Path,
    options: &ExportOptions,
) -> Result<u8, Failure> {
    if stage != "execute" {
        return Err(Failure::usage(format!(
            "error: several jobs can only be exported together for `--stage execute` (a comparison report), not `{stage}`; export one job at a time"
        )));
    }
    let names: Vec<String> = jobs.iter().map(robodraw::stages::job_name).collect();
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(Failure::usage(format!(
                "error: two jobs are named `{n}` (`{}` and `{}`); their folders under `{}` would collide: rename one",
                jobs[names.iter().position(|m| m == n).expect("found")].display,
                jobs[i].display,
                out.display()
            )));
        }
    }
    let printer = Output::new(false);
    let mut outcomes = Vec::new();
    for (job, name) in jobs.iter().zip(&names) {
        let outcome = run_until(job, cache_dir, stage, &printer)?;
        let files = export_files(&outcome, job, stage, options)?;
        write_files(&files, &out.join(name), &printer)?;
        outcomes.push(outcome);
    }
    let runs: Vec<_> = names
        .iter()
        .cloned()
        .zip(outcomes.iter().map(|o| &o.artifacts))
        .collect();
    let report = robodraw::stages::report_html(&runs)
        .map_err(|e| Failure::failed(format!("error: the comparison report: {e}")))?;
    write_files(&[report], out, &printer)?;
    Ok(0)
}

/// Runs `job` up to `stage`; a failed stage is exit 1.
fn run_until(
    job: &JobFile,
    cache_dir: &Path,
    stage: &str,
    printer: &Output,
) -> Result<RunOutcome, Failure> {
    PIPELINE.stage(stage)?;
    let cache = Cache::create(cache_dir)?;
    let opts = RunOptions {
        until: Some(stage),
        force: &[],
        lock_timeout: Duration::from_secs(600),
        observer: None,
        stop: None,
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
    Ok(outcome)
}

fn export_files(
    outcome: &RunOutcome,
    job: &JobFile,
    stage: &str,
    options: &ExportOptions,
) -> Result<Vec<ExportFile>, Failure> {
    let def = PIPELINE.stage(stage)?;
    (def.export)(&outcome.artifacts, job, options).map_err(|e| {
        if e.kind == ErrorKind::Usage {
            Failure::usage(format!("error: {e}"))
        } else {
            Failure::failed(format!("error: exporting `{stage}`: {e}"))
        }
    })
}

fn write_files(files: &[ExportFile], out: &Path, printer: &Output) -> Result<(), Failure> {
    std::fs::create_dir_all(out).map_err(|e| {
        Failure::environment(format!("error: cannot create `{}`: {e}", out.display()))
    })?;
    for f in files {
        let path = out.join(&f.name);
        // a file may sit in a folder of its own (a ROS 2 bag is a folder)
        if let Some(dir) = path.parent().filter(|d| *d != out) {
            std::fs::create_dir_all(dir).map_err(|e| {
                Failure::environment(format!("error: cannot create `{}`: {e}", dir.display()))
            })?;
        }
        std::fs::write(&path, &f.bytes).map_err(|e| {
            Failure::environment(format!("error: cannot write `{}`: {e}", path.display()))
        })?;
        printer.human(&format!("  wrote {}", path.display()));
    }
    Ok(())
}
