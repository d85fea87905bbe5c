//! `run`, `plan` and `status`.

use std::cell::RefCell;
use std::path::Path;
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use serde_json::json;

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::live::{LiveOptions, LiveView};
use robodraw::pipeline::{Event, RunOptions, RunOutcome, Status};
use robodraw::stages::PIPELINE;
use robodraw_execute::{FaultRecord, LogRow, Observer, RunStart};

use super::Failure;
use super::output::{Output, Progress, round6};

/// The options of `robodraw run`.
pub struct RunArgs<'a> {
    /// Stop after this stage.
    pub until: Option<&'a str>,
    /// Stages to recompute.
    pub force: &'a [String],
    /// JSON lines on stdout.
    pub json: bool,
    /// How long to wait for the cache lock.
    pub lock_timeout: Duration,
    /// The live view, if asked for (already validated).
    pub live: Option<LiveOptions>,
}

/// `robodraw run`.
pub fn run(job: &JobFile, cache_dir: &Path, args: &RunArgs<'_>) -> Result<u8, Failure> {
    let start = Instant::now();
    let cache = Cache::create(cache_dir)?;
    let mut out = Output::new(args.json);
    out.human(&format!(
        "robodraw run {} (cache {})",
        job.display,
        cache_dir.display()
    ));
    let watchers = RefCell::new(Watchers {
        progress: out.progress(),
        live: args.live.as_ref().map(start_live).transpose()?,
    });
    let opts = RunOptions {
        until: args.until,
        force: args.force,
        lock_timeout: args.lock_timeout,
        observer: Some(&watchers),
        stop: None,
    };
    let outcome = {
        let out = &mut out;
        PIPELINE.run(job, &cache, &opts, &mut |event| on_event(out, event))?
    };
    out.finish();
    if let (Some(view), Some(o)) = (watchers.into_inner().live, &args.live) {
        finish_live(view, o, job, &outcome)?;
    }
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

/// Lag behind the live view's pace that is more than scheduling noise, s.
const LAG_WORTH_SAYING_S: f64 = 0.1;

/// Everything that watches the execute stage run: the progress bar and,
/// with `--live`, the live view.
struct Watchers {
    progress: Progress,
    live: Option<LiveView>,
}

impl Observer for Watchers {
    fn started(&mut self, start: &RunStart<'_>) {
        self.progress.started(start);
        if let Some(l) = &mut self.live {
            l.started(start);
        }
    }

    fn logged(&mut self, row: &LogRow, ink: &[Vec<Vector3<f64>>]) {
        self.progress.logged(row, ink);
        if let Some(l) = &mut self.live {
            l.logged(row, ink);
        }
    }

    fn fault(&mut self, fault: &FaultRecord) {
        self.progress.fault(fault);
        if let Some(l) = &mut self.live {
            l.fault(fault);
        }
    }
}

/// Starts the live view's server and says where to point Foxglove.
fn start_live(o: &LiveOptions) -> Result<LiveView, Failure> {
    let view = LiveView::start(o).map_err(|e| Failure::environment(format!("error: {e}")))?;
    eprintln!(
        "live view: open {} in Foxglove (Open connection → Foxglove WebSocket); paced at {}× real time",
        view.url(o.addr),
        o.speed
    );
    Ok(view)
}

/// After the run: replays a cached execute, then serves until the last
/// client has gone.
fn finish_live(
    mut view: LiveView,
    o: &LiveOptions,
    job: &JobFile,
    outcome: &RunOutcome,
) -> Result<(), Failure> {
    let execute = outcome.reports.iter().find(|r| r.stage == "execute");
    match execute.map(|r| r.status) {
        Some(Status::Cached) => {
            eprintln!(
                "live view: execute is cached; replaying the recorded run at {}× real time",
                o.speed
            );
            let messages = robodraw::stages::telemetry_messages(&outcome.artifacts, job)
                .map_err(|e| Failure::failed(format!("error: live view: {e}")))?;
            view.replay(&messages);
        }
        Some(_) => {}
        None => eprintln!("live view: the run stopped before execute; nothing to show"),
    }
    let lag = view.worst_lag().as_secs_f64();
    if lag > LAG_WORTH_SAYING_S {
        eprintln!(
            "live view: fell behind {}× real time by up to {lag:.2} s (the simulation or the client is slower than that; try a lower --live-speed)",
            o.speed
        );
    } else {
        eprintln!(
            "live view: kept {}× real time (largest lag {:.0} ms)",
            o.speed,
            lag * 1e3
        );
    }
    if view.clients() > 0 {
        eprintln!("live view: the run is over; serving until the Foxglove client disconnects");
        while view.clients() > 0 {
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    view.stop();
    Ok(())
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
