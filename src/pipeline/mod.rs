//! The stage DAG and its execution against the cache.
//!
//! A pipeline is a table of [`StageDef`]s in topological order. Running a
//! job walks the table: for each stage, compute its key from its
//! [`KeyComponents`] (see `cache::manifest` for which inputs go in and why),
//! serve it from the cache if a verified entry exists, else run it and store
//! the result. A stage's key includes the *digests of its inputs' bytes*, so
//! when an upstream stage reruns and produces the same bytes, everything
//! below it is a cache hit again (early cutoff).
//!
//! Stages are plain function pointers over a [`StageCtx`]: the ctx hands out
//! source file bytes and decoded input artifacts (decoded once per run and
//! shared), and collects the notes the stage prints.

mod explain;
mod key;

use std::any::Any;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;

pub use explain::{ParamChange, Reason};
pub use key::{canonical_json, job_id, stage_key};

use crate::cache::{
    Cache, CacheError, Digest, KeyComponents, LockMode, Lookup, MANIFEST_FORMAT, Manifest,
    OutputRecord, RunRecord, SourceRecord, StageRecord,
};
use crate::job::JobFile;

/// Bumped to disown every cache entry at once (the REAPI "salt" idea).
pub const CACHE_EPOCH: u32 = 1;

/// Whether a stage's output may come from the cache.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CachePolicy {
    /// Pure function of its key: cache it.
    Cached,
    /// Side effects (hardware, export): always run.
    Never,
}

/// A source file a stage reads, named by the job key that gives its path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SourceSpec {
    /// Job key, e.g. `object.mesh`.
    pub key: &'static str,
    /// The path as written in the job.
    pub path: String,
}

/// One stage of the pipeline.
pub struct StageDef {
    /// Stage name, as used on the command line.
    pub name: &'static str,
    /// Bumped whenever the stage's output for the same inputs changes.
    pub version: u32,
    /// Upstream stages whose artifacts it reads.
    pub inputs: &'static [&'static str],
    /// One line for `graph` and `--help`.
    pub summary: &'static str,
    /// Name of the artifact type it writes.
    pub artifact: &'static str,
    /// Canonical JSON of the job keys it reads, rooted at the job (so
    /// changes print as `placement.rotation_deg`).
    pub params: fn(&JobFile) -> serde_json::Value,
    /// Source files it reads.
    pub sources: fn(&JobFile) -> Vec<SourceSpec>,
    /// The stage itself.
    pub run: fn(&mut StageCtx<'_>) -> Result<StageOutput, StageError>,
    /// Cache policy.
    pub cache: CachePolicy,
    /// Files other tools open, made from the stage's artifact (and those of
    /// its inputs): `(file name, bytes)`. Every stage also exports its
    /// artifact as JSON.
    pub export: fn(&Artifacts, &JobFile, &ExportOptions) -> Result<Vec<ExportFile>, StageError>,
}

/// Choices of `robodraw export` that are not job keys (they change files
/// written for other tools, never an artifact).
#[derive(Clone, Debug, PartialEq)]
pub struct ExportOptions {
    /// Sample rate of sampled exports (trajectory CSV), Hz.
    pub rate_hz: f64,
}

impl Default for ExportOptions {
    /// 100 Hz, a rate plotting tools and spreadsheets handle comfortably.
    fn default() -> Self {
        ExportOptions { rate_hz: 100.0 }
    }
}

/// A file written by `robodraw export`.
pub struct ExportFile {
    /// File name inside the output folder (`folder/name` for a file in a
    /// subfolder, which the export creates).
    pub name: String,
    /// Contents.
    pub bytes: Vec<u8>,
}

impl ExportFile {
    /// A file from text.
    pub fn text(name: impl Into<String>, text: String) -> ExportFile {
        ExportFile {
            name: name.into(),
            bytes: text.into_bytes(),
        }
    }
}

/// A stage's failure, with the file or place it concerns in the message.
#[derive(Debug, Clone)]
pub struct StageError {
    /// What went wrong, naming the file and place.
    pub message: String,
    /// What to do.
    pub hint: Option<String>,
    /// What kind of failure.
    pub kind: ErrorKind,
}

/// What kind of failure a [`StageError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The stage failed on its inputs.
    Failed,
    /// The command line asked for what the artifact cannot give (an export
    /// option out of range for it): a usage error, not a failed stage.
    Usage,
    /// The stage gave way to [`RunOptions::stop`] before its end: no
    /// verdict, nothing cached, the run ends as stopped.
    Stopped,
}

impl StageError {
    /// An error without a hint.
    pub fn new(message: impl Into<String>) -> StageError {
        StageError {
            message: message.into(),
            hint: None,
            kind: ErrorKind::Failed,
        }
    }

    /// A usage error: the command line asked for what the artifact cannot give.
    pub fn usage(message: impl Into<String>) -> StageError {
        StageError {
            kind: ErrorKind::Usage,
            ..StageError::new(message)
        }
    }

    /// The stage stopped when [`StageCtx::stop`] said so.
    pub fn stopped(stage: &str) -> StageError {
        StageError {
            kind: ErrorKind::Stopped,
            ..StageError::new(format!("stage `{stage}` was stopped before its end"))
        }
    }

    /// Adds a hint.
    pub fn with_hint(mut self, hint: impl Into<String>) -> StageError {
        self.hint = Some(hint.into());
        self
    }
}

impl std::fmt::Display for StageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)?;
        if let Some(h) = &self.hint {
            write!(f, "\n  hint: {h}")?;
        }
        Ok(())
    }
}

/// An artifact as bytes (what is hashed and stored) and as a value (so the
/// next stage in the same run does not decode it again).
pub struct StageOutput {
    bytes: Vec<u8>,
    value: Arc<dyn Any + Send + Sync>,
    measured: Option<Value>,
}

impl StageOutput {
    /// Encodes `artifact` with postcard.
    pub fn new<T: Serialize + Send + Sync + 'static>(artifact: T) -> StageOutput {
        let bytes =
            postcard::to_stdvec(&artifact).expect("artifacts are plain data and always encode");
        StageOutput {
            bytes,
            value: Arc::new(artifact),
            measured: None,
        }
    }

    /// Adds figures measured on this machine (kept in the manifest, beside
    /// the artifact, and out of its digest).
    pub fn with_measured(mut self, measured: Value) -> StageOutput {
        self.measured = Some(measured);
        self
    }
}

/// Artifacts available during a run, by stage name.
#[derive(Default)]
pub struct Artifacts {
    slots: RefCell<BTreeMap<&'static str, Slot>>,
}

struct Slot {
    digest: Digest,
    bytes: Arc<Vec<u8>>,
    value: Option<Arc<dyn Any + Send + Sync>>,
    measured: Option<Value>,
}

impl Artifacts {
    fn insert(
        &self,
        stage: &'static str,
        digest: Digest,
        bytes: Arc<Vec<u8>>,
        value: Option<Arc<dyn Any + Send + Sync>>,
        measured: Option<Value>,
    ) {
        self.slots.borrow_mut().insert(
            stage,
            Slot {
                digest,
                bytes,
                value,
                measured,
            },
        );
    }

    /// The figures a stage measured when it ran (see [`StageOutput::with_measured`]).
    pub fn measured(&self, stage: &str) -> Option<Value> {
        self.slots
            .borrow()
            .get(stage)
            .and_then(|s| s.measured.clone())
    }

    /// Digest of a stage's artifact, if it is available.
    pub fn digest(&self, stage: &str) -> Option<Digest> {
        self.slots.borrow().get(stage).map(|s| s.digest)
    }

    /// Raw bytes of a stage's artifact.
    pub fn bytes(&self, stage: &str) -> Option<Arc<Vec<u8>>> {
        self.slots.borrow().get(stage).map(|s| s.bytes.clone())
    }

    /// A stage's artifact, decoded (once) as `T`.
    pub fn get<T: DeserializeOwned + Send + Sync + 'static>(
        &self,
        stage: &str,
    ) -> Result<Arc<T>, StageError> {
        let mut slots = self.slots.borrow_mut();
        let slot = slots.get_mut(stage).ok_or_else(|| {
            StageError::new(format!(
                "internal: the artifact of stage `{stage}` is not available"
            ))
        })?;
        if let Some(t) = slot.value.clone().and_then(|v| v.downcast::<T>().ok()) {
            return Ok(t);
        }
        let t: Arc<T> = Arc::new(postcard::from_bytes(&slot.bytes).map_err(|e| {
            StageError::new(format!(
                "the cached artifact of `{stage}` does not decode ({e})"
            ))
            .with_hint("run `robodraw cache verify`, or `robodraw run --force` the stage")
        })?);
        slot.value = Some(t.clone());
        Ok(t)
    }
}

/// Source files read for a stage: job key → (path as written, bytes).
type Sources = BTreeMap<&'static str, (String, Arc<Vec<u8>>)>;

/// What a running stage sees.
pub struct StageCtx<'a> {
    /// The job.
    pub job: &'a JobFile,
    sources: &'a Sources,
    artifacts: &'a Artifacts,
    notes: Vec<String>,
    observer: Option<&'a RefCell<dyn robodraw_execute::Observer>>,
    stop: Option<&'a (dyn Fn() -> bool + Sync)>,
}

impl<'a> StageCtx<'a> {
    /// The observer of the run, if one watches (the live view).
    pub fn observer(&self) -> Option<&'a RefCell<dyn robodraw_execute::Observer>> {
        self.observer
    }

    /// [`RunOptions::stop`], for a long stage to ask between blocks of its
    /// work; it then ends with [`StageError::stopped`]. Never, if the run
    /// has none.
    pub fn stop(&self) -> &'a (dyn Fn() -> bool + Sync) {
        self.stop.unwrap_or(&robodraw_check::never)
    }
}

impl StageCtx<'_> {
    /// The bytes of a source file and its path as the job names it.
    pub fn source(&self, key: &str) -> Result<(&str, &[u8]), StageError> {
        self.sources
            .get(key)
            .map(|(p, b)| (p.as_str(), b.as_slice()))
            .ok_or_else(|| StageError::new(format!("internal: source `{key}` was not declared")))
    }

    /// An upstream artifact.
    pub fn input<T: DeserializeOwned + Send + Sync + 'static>(
        &self,
        stage: &str,
    ) -> Result<Arc<T>, StageError> {
        self.artifacts.get(stage)
    }

    /// A message for the user (printed when the stage runs, kept in the
    /// manifest).
    pub fn note(&mut self, line: impl Into<String>) {
        self.notes.push(line.into());
    }

    /// [`StageCtx::note`] when there is something to say.
    pub fn note_opt(&mut self, line: Option<String>) {
        if let Some(l) = line {
            self.notes.push(l);
        }
    }
}

/// The outcome of one stage in a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Served from the cache.
    Cached,
    /// Computed now.
    Ran,
    /// Failed.
    Failed,
}

impl Status {
    /// `cached`, `ran` or `failed`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Cached => "cached",
            Status::Ran => "ran",
            Status::Failed => "failed",
        }
    }
}

/// One stage's result.
#[derive(Clone, Debug)]
pub struct StageReport {
    /// Stage name.
    pub stage: &'static str,
    /// Outcome.
    pub status: Status,
    /// Its key.
    pub key: Digest,
    /// Wall time spent on it in this run, s.
    pub seconds: f64,
    /// Why it ran.
    pub reason: Option<Reason>,
    /// Notes it printed.
    pub notes: Vec<String>,
    /// The failure.
    pub error: Option<StageError>,
}

/// Something the user may want to see while a run goes on.
pub enum Event<'a> {
    /// Waiting for the cache lock held by someone else.
    Waiting(&'a str),
    /// A stage starts computing.
    Started(&'static str),
    /// A cached entry was unusable and is being rebuilt.
    Dropped(&'static str, &'a crate::cache::EntryProblem),
    /// A stage finished.
    Finished(&'a StageReport),
}

/// How to run.
pub struct RunOptions<'a> {
    /// Stop after this stage.
    pub until: Option<&'a str>,
    /// Stages to recompute even if cached.
    pub force: &'a [String],
    /// How long to wait for another run's lock.
    pub lock_timeout: Duration,
    /// Watches the execute stage as it runs (the live view), if any.
    pub observer: Option<&'a RefCell<dyn robodraw_execute::Observer>>,
    /// Asked before each stage, and by a long stage (`check`) between
    /// blocks of its work ([`StageCtx::stop`]): `true` ends the run there,
    /// with the stages done so far ([`RunOutcome::stopped`]); a stage that
    /// stops is neither cached nor recorded, so nothing half-written is
    /// left. The pad stops a background plan when a newer edit arrives, so
    /// the preview waits a few milliseconds, not for the rest of the plan.
    /// Once `true` it must stay `true`.
    pub stop: Option<&'a (dyn Fn() -> bool + Sync)>,
}

impl Default for RunOptions<'_> {
    /// Every stage, nothing forced, a minute's wait for a lock, no observer,
    /// never stopped.
    fn default() -> Self {
        RunOptions {
            until: None,
            force: &[],
            lock_timeout: Duration::from_secs(60),
            observer: None,
            stop: None,
        }
    }
}

/// The outcome of a run.
pub struct RunOutcome {
    /// Per stage, in order.
    pub reports: Vec<StageReport>,
    /// The artifacts of every stage that completed.
    pub artifacts: Artifacts,
    /// The run was stopped ([`RunOptions::stop`]) before its last stage.
    pub stopped: bool,
}

impl RunOutcome {
    /// True if no stage failed.
    pub fn ok(&self) -> bool {
        self.reports.iter().all(|r| r.status != Status::Failed)
    }
}

/// Failures of the engine itself (as opposed to a stage).
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The cache failed.
    #[error(transparent)]
    Cache(#[from] CacheError),
    /// A source file could not be read.
    #[error("cannot read `{path}` (from `{key}` in {job}): {source}")]
    Source {
        /// The job key naming it.
        key: &'static str,
        /// Path as written.
        path: String,
        /// The job file.
        job: String,
        /// Why.
        source: std::io::Error,
    },
    /// `--until` / `--force` named no stage.
    #[error("no stage named `{0}`; stages are: {1}")]
    UnknownStage(String, String),
}

/// A pipeline: stages in topological order.
pub struct Pipeline {
    /// The stages.
    pub stages: &'static [StageDef],
}

impl Pipeline {
    /// The stage named `name`.
    pub fn stage(&self, name: &str) -> Result<&'static StageDef, EngineError> {
        self.stages.iter().find(|s| s.name == name).ok_or_else(|| {
            let names: Vec<&str> = self.stages.iter().map(|s| s.name).collect();
            EngineError::UnknownStage(name.to_string(), names.join(", "))
        })
    }

    /// Stages needed for `until` (it and its ancestors), in order; all if None.
    pub fn selection(&self, until: Option<&str>) -> Result<Vec<&'static StageDef>, EngineError> {
        let Some(target) = until else {
            return Ok(self.stages.iter().collect());
        };
        let mut needed = vec![self.stage(target)?.name];
        for s in self.stages.iter().rev() {
            if needed.contains(&s.name) {
                needed.extend(s.inputs.iter().copied());
            }
        }
        Ok(self
            .stages
            .iter()
            .filter(|s| needed.contains(&s.name))
            .collect())
    }

    /// Runs `job` against `cache`, reporting progress through `on_event`.
    pub fn run(
        &self,
        job: &JobFile,
        cache: &Cache,
        opts: &RunOptions<'_>,
        on_event: &mut dyn FnMut(Event<'_>),
    ) -> Result<RunOutcome, EngineError> {
        for f in opts.force {
            self.stage(f)?;
        }
        let selection = self.selection(opts.until)?;
        let who = format!("robodraw run {}", job.display);
        let _lock = cache.lock(LockMode::Exclusive, &who, opts.lock_timeout, &mut |h| {
            on_event(Event::Waiting(h))
        })?;
        cache.remove_stray_temporaries();
        let job_id = job_id(job);
        let previous = cache.read_run(&job_id).unwrap_or_default();
        let mut record = RunRecord {
            job: job_path_for_record(job),
            stages: previous.stages.clone(),
        };
        let artifacts = Artifacts::default();
        let mut reports = Vec::new();
        let mut stopped = false;
        for stage in selection {
            if opts.stop.is_some_and(|stop| stop()) {
                stopped = true;
                break;
            }
            let (report, components) = self.run_stage(
                stage,
                job,
                cache,
                &artifacts,
                previous.stages.get(stage.name),
                opts,
                on_event,
            )?;
            if report.error.as_ref().map(|e| e.kind) == Some(ErrorKind::Stopped) {
                stopped = true;
                break;
            }
            let failed = report.status == Status::Failed;
            on_event(Event::Finished(&report));
            record.stages.insert(
                stage.name.to_string(),
                StageRecord {
                    key: report.key,
                    components,
                    failed,
                },
            );
            reports.push(report);
            if failed {
                break;
            }
        }
        cache.write_run(&job_id, &record)?;
        Ok(RunOutcome {
            reports,
            artifacts,
            stopped,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn run_stage(
        &self,
        stage: &'static StageDef,
        job: &JobFile,
        cache: &Cache,
        artifacts: &Artifacts,
        previous: Option<&StageRecord>,
        opts: &RunOptions<'_>,
        on_event: &mut dyn FnMut(Event<'_>),
    ) -> Result<(StageReport, KeyComponents), EngineError> {
        let forced = opts.force.iter().any(|f| f == stage.name);
        let start = Instant::now();
        let sources = read_sources(stage, job)?;
        let components = components(stage, job, &sources, artifacts);
        let key = stage_key(stage.name, &components);
        let mut reason = None;
        if forced {
            reason = Some(Reason::Forced);
        } else if stage.cache == CachePolicy::Never {
            reason = Some(Reason::NotCacheable);
        } else {
            match cache.lookup(stage.name, &key, true)? {
                Lookup::Hit(manifest, bytes) => {
                    artifacts.insert(
                        stage.name,
                        manifest.output.digest,
                        Arc::new(bytes),
                        None,
                        manifest.measured.clone(),
                    );
                    let report = StageReport {
                        stage: stage.name,
                        status: Status::Cached,
                        key,
                        seconds: start.elapsed().as_secs_f64(),
                        reason: None,
                        notes: manifest.notes.clone(),
                        error: None,
                    };
                    return Ok((report, components));
                }
                Lookup::Dropped(problem) => {
                    on_event(Event::Dropped(stage.name, &problem));
                    reason = Some(Reason::EntryDropped(problem.to_string()));
                }
                Lookup::Miss => {}
            }
        }
        let reason = reason.unwrap_or_else(|| explain::why(previous, &components));
        on_event(Event::Started(stage.name));
        let mut ctx = StageCtx {
            job,
            sources: &sources,
            artifacts,
            notes: Vec::new(),
            observer: opts.observer,
            stop: opts.stop,
        };
        let result = (stage.run)(&mut ctx);
        let notes = std::mem::take(&mut ctx.notes);
        let seconds = start.elapsed().as_secs_f64();
        let output = match result {
            Ok(o) => o,
            Err(e) => {
                let report = StageReport {
                    stage: stage.name,
                    status: Status::Failed,
                    key,
                    seconds,
                    reason: Some(reason),
                    notes,
                    error: Some(e),
                };
                return Ok((report, components));
            }
        };
        let digest = Digest::of(&output.bytes);
        if stage.cache == CachePolicy::Cached {
            let manifest = Manifest {
                format: MANIFEST_FORMAT,
                stage: stage.name.to_string(),
                key,
                components: components.clone(),
                output: OutputRecord {
                    digest,
                    bytes: output.bytes.len() as u64,
                    artifact: format!("{} (postcard)", stage.artifact),
                },
                seconds,
                notes: notes.clone(),
                robodraw: env!("CARGO_PKG_VERSION").to_string(),
                measured: output.measured.clone(),
            };
            cache.store(&manifest, &output.bytes)?;
        }
        artifacts.insert(
            stage.name,
            digest,
            Arc::new(output.bytes),
            Some(output.value),
            output.measured,
        );
        let report = StageReport {
            stage: stage.name,
            status: Status::Ran,
            key,
            seconds,
            reason: Some(reason),
            notes,
            error: None,
        };
        Ok((report, components))
    }

    /// What `run` would do, without running anything or taking the write lock.
    pub fn plan(
        &self,
        job: &JobFile,
        cache: &Cache,
        until: Option<&str>,
    ) -> Result<Vec<PlanEntry>, EngineError> {
        let selection = self.selection(until)?;
        let previous = cache.read_run(&job_id(job)).unwrap_or_default();
        let artifacts = Artifacts::default();
        let mut will_run: Vec<&str> = Vec::new();
        let mut out = Vec::new();
        for stage in selection {
            if let Some(up) = stage.inputs.iter().find(|i| will_run.contains(i)) {
                out.push(PlanEntry {
                    stage: stage.name,
                    key: None,
                    reason: Some(Reason::UpstreamRuns(up.to_string())),
                });
                will_run.push(stage.name);
                continue;
            }
            let sources = read_sources(stage, job)?;
            let components = components(stage, job, &sources, &artifacts);
            let key = stage_key(stage.name, &components);
            let reason = if stage.cache == CachePolicy::Never {
                Some(Reason::NotCacheable)
            } else {
                match cache.read_manifest(stage.name, &key) {
                    Some(m) => {
                        artifacts.insert(
                            stage.name,
                            m.output.digest,
                            Arc::new(Vec::new()),
                            None,
                            None,
                        );
                        None
                    }
                    None => Some(explain::why(previous.stages.get(stage.name), &components)),
                }
            };
            if reason.is_some() {
                will_run.push(stage.name);
            }
            out.push(PlanEntry {
                stage: stage.name,
                key: Some(key),
                reason,
            });
        }
        Ok(out)
    }
}

/// One line of `plan`.
#[derive(Clone, Debug)]
pub struct PlanEntry {
    /// Stage name.
    pub stage: &'static str,
    /// Its key, when it can be known before upstream stages run.
    pub key: Option<Digest>,
    /// `None`: cached; else why it will run.
    pub reason: Option<Reason>,
}

fn read_sources(stage: &StageDef, job: &JobFile) -> Result<Sources, EngineError> {
    let mut out = BTreeMap::new();
    for spec in (stage.sources)(job) {
        let bytes =
            std::fs::read(job.resolve(&spec.path)).map_err(|source| EngineError::Source {
                key: spec.key,
                path: spec.path.clone(),
                job: job.display.clone(),
                source,
            })?;
        out.insert(spec.key, (spec.path, Arc::new(bytes)));
    }
    Ok(out)
}

fn components(
    stage: &StageDef,
    job: &JobFile,
    sources: &Sources,
    artifacts: &Artifacts,
) -> KeyComponents {
    KeyComponents {
        version: stage.version,
        params: key::canonical((stage.params)(job)),
        inputs: stage
            .inputs
            .iter()
            .map(|i| {
                (
                    i.to_string(),
                    artifacts
                        .digest(i)
                        .expect("inputs run before their consumers"),
                )
            })
            .collect(),
        sources: sources
            .iter()
            .map(|(k, (path, bytes))| {
                (
                    k.to_string(),
                    SourceRecord {
                        path: path.clone(),
                        digest: Digest::of(bytes),
                    },
                )
            })
            .collect(),
    }
}

fn job_path_for_record(job: &JobFile) -> String {
    std::path::absolute(&job.display)
        .map(|p| p.display().to_string())
        .unwrap_or_else(|_| job.display.clone())
}

#[cfg(test)]
mod tests;
