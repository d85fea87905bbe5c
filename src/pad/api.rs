//! The routes: the page and its scripts, and the JSON API the page calls.
//!
//! | route | does |
//! |---|---|
//! | `GET /` `/pad.js` `/pad.css` `/vendor/*` | the embedded page |
//! | `GET /api/job` | the job's settings and its pattern, as the canvas shows it |
//! | `GET /api/mesh` | the cleaned object mesh (runs `mesh`, cached) |
//! | `POST /api/plan` | settings + drawing → run up to `map` or `check`, statuses and what to draw |
//! | `POST /api/import` | an SVG/JSON file's text → strokes for the canvas |
//! | `POST /api/save` | the pattern beside the job and the changed keys into it |
//! | `POST /api/simulate` | run up to `execute`: ink trace and metrics |
//!
//! Handlers parse with axum's extractors and turn every rejection into a
//! 4xx `{"error": ...}`; the work itself runs on the blocking pool.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::extract::rejection::JsonRejection;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::Deserialize;
use serde_json::{Value, json};

use robodraw::cache::{Cache, LockMode};
use robodraw::job::JobFile;
use robodraw::pipeline::RunOptions;
use robodraw::stages::PIPELINE;
use robodraw_mesh::MeshArtifact;

use super::edit::{self, PadPattern, Settings};
use super::{import, scene};

/// Largest request body: a drawing of 500 000 points as JSON is about
/// 20 MB; a page of handwriting is well under 1 MB.
pub const BODY_LIMIT: usize = 8 << 20;

/// How long a run waits for another process holding the cache lock.
const LOCK_TIMEOUT: Duration = Duration::from_secs(600);

/// Drafts older than this are removed when a new one is written.
const DRAFT_AGE: Duration = Duration::from_secs(600);

/// Where previews' pattern drafts go, inside the job's folder.
const DRAFT_DIR: &str = ".robodraw-pad";

/// What the server knows: where the job and the cache are.
pub struct Pad {
    job_path: PathBuf,
    job_dir: PathBuf,
    cache: PathBuf,
    stem: String,
    hosts: Vec<String>,
    /// One run at a time from this server (the cache lock orders it with
    /// other processes).
    runs: Mutex<()>,
    /// Plan requests received so far: a background check stops, between
    /// stages or inside `check` between blocks of its work, once a newer
    /// request has come ([`RunOptions::stop`]), so a slider's preview waits
    /// milliseconds for the lock, not for the rest of an older check.
    plans: AtomicU64,
}

/// A failure to send back: the status and the message, worded as the CLI.
struct ApiError(StatusCode, String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, Json(json!({ "error": self.1 }))).into_response()
    }
}

impl From<JsonRejection> for ApiError {
    fn from(r: JsonRejection) -> ApiError {
        ApiError(r.status(), format!("error: bad request: {}", r.body_text()))
    }
}

fn bad(message: impl Into<String>) -> ApiError {
    ApiError(StatusCode::UNPROCESSABLE_ENTITY, message.into())
}

fn environment(message: impl Into<String>) -> ApiError {
    ApiError(StatusCode::INTERNAL_SERVER_ERROR, message.into())
}

/// A plan, save or simulate request: the tab's whole state.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Edit {
    settings: Settings,
    /// The drawing; `None` keeps the job's own pattern file.
    pattern: Option<PadPattern>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanRequest {
    settings: Settings,
    /// The drawing; `None` keeps the job's own pattern file.
    pattern: Option<PadPattern>,
    /// `map` (the preview) or `check` (what follows it).
    until: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SaveRequest {
    settings: Settings,
    /// The drawing; `None` keeps the job's own pattern file.
    pattern: Option<PadPattern>,
    /// File name for the drawing, beside the job; default `<job>-pad.svg`.
    pattern_file: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ImportRequest {
    /// File name (for the format and messages).
    name: String,
    /// The file's text.
    text: String,
}

impl Pad {
    /// A server for `job` (loaded from `job_path`) using the cache `cache`.
    pub fn new(job: &JobFile, job_path: &Path, cache: &Path, addr: SocketAddr) -> Pad {
        let stem = job_path
            .file_stem()
            .and_then(|s| s.to_str())
            .filter(|s| {
                s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_'))
            })
            .unwrap_or("job")
            .to_string();
        let port = addr.port();
        Pad {
            job_path: job_path.to_path_buf(),
            job_dir: job.dir.clone(),
            cache: cache.to_path_buf(),
            stem,
            hosts: vec![
                format!("127.0.0.1:{port}"),
                format!("localhost:{port}"),
                format!("[::1]:{port}"),
                addr.to_string(),
            ],
            runs: Mutex::new(()),
            plans: AtomicU64::new(0),
        }
    }

    fn load(&self) -> Result<JobFile, ApiError> {
        JobFile::load(&self.job_path).map_err(|d| bad(d.to_string().trim_end()))
    }

    /// The job as the tab sees it: the file's current text with the tab's
    /// edits, the drawing in a content-named draft.
    fn edited(
        &self,
        settings: &Settings,
        pattern: Option<&PadPattern>,
    ) -> Result<JobFile, ApiError> {
        let job = self.load()?;
        let draft = match pattern {
            Some(p) => Some(self.write_draft(p)?),
            None => None,
        };
        let text = edit::edit_job(&job.text, &job.job, settings, draft.as_deref())
            .map_err(|m| bad(format!("error: {}: {m}", job.display)))?;
        JobFile::parse(job.display.clone(), job.dir.clone(), text.into())
            .map_err(|d| bad(d.to_string().trim_end()))
    }

    fn write_draft(&self, p: &PadPattern) -> Result<String, ApiError> {
        p.validate()
            .map_err(|m| bad(format!("error: the drawing: {m}")))?;
        let svg = edit::pattern_svg(p);
        let name = format!(
            "{}.svg",
            &robodraw::cache::Digest::of(svg.as_bytes()).to_hex()[..16]
        );
        let dir = self.job_dir.join(DRAFT_DIR);
        let path = dir.join(&name);
        if !path.is_file() {
            let io = |e: std::io::Error| {
                environment(format!(
                    "error: cannot write the draft {}: {e}",
                    path.display()
                ))
            };
            std::fs::create_dir_all(&dir).map_err(io)?;
            remove_old_drafts(&dir);
            edit::write_atomic(&path, svg.as_bytes()).map_err(io)?;
        }
        Ok(format!("{DRAFT_DIR}/{name}"))
    }

    /// Runs `job` up to `until`. `plan`: the number of this plan request
    /// (see [`Pad::plans`]), which stops when a newer one comes; `None`
    /// (a preview, simulate) runs to the end. A stopped run answers
    /// `"stopped": true`.
    fn run(&self, job: &JobFile, until: &str, plan: Option<u64>) -> Result<Value, ApiError> {
        let _one = self.runs.lock().unwrap_or_else(|p| p.into_inner());
        let cache = Cache::create(&self.cache).map_err(|e| environment(format!("error: {e}")))?;
        let superseded = |n: u64| move || self.plans.load(Ordering::SeqCst) != n;
        let stop = plan.map(superseded);
        let opts = RunOptions {
            until: Some(until),
            lock_timeout: LOCK_TIMEOUT,
            stop: stop.as_ref().map(|f| f as &(dyn Fn() -> bool + Sync)),
            ..RunOptions::default()
        };
        let out = PIPELINE
            .run(job, &cache, &opts, &mut |_| {})
            .map_err(|e| environment(format!("error: {e}")))?;
        Ok(scene::outcome(&out))
    }

    fn job_info(&self) -> Result<Value, ApiError> {
        let job = self.load()?;
        let file = &job.job.pattern.file;
        let pattern = std::fs::read(job.resolve(file))
            .map_err(|e| {
                format!(
                    "error: cannot read `{file}` (from `pattern.file` in {}): {e}",
                    job.display
                )
            })
            .and_then(|bytes| import::import(&job, file, &bytes));
        let (pattern, pattern_error) = match pattern {
            Ok(p) => (Some(p), None),
            Err(m) => (None, Some(m)),
        };
        Ok(json!({
            "job": job.display,
            "settings": Settings::of(&job.job),
            "pattern_file": file,
            "pattern": pattern,
            "pattern_error": pattern_error,
            "save_as": format!("{}-pad.svg", self.stem),
        }))
    }

    fn mesh(&self) -> Result<Value, ApiError> {
        let job = self.load()?;
        let _one = self.runs.lock().unwrap_or_else(|p| p.into_inner());
        let cache = Cache::create(&self.cache).map_err(|e| environment(format!("error: {e}")))?;
        let opts = RunOptions {
            until: Some("mesh"),
            lock_timeout: LOCK_TIMEOUT,
            ..RunOptions::default()
        };
        let out = PIPELINE
            .run(&job, &cache, &opts, &mut |_| {})
            .map_err(|e| environment(format!("error: {e}")))?;
        if let Some(r) = out.reports.iter().find(|r| r.error.is_some()) {
            let e = r.error.as_ref().expect("found by it");
            return Err(bad(scene::failure(r.stage, e)));
        }
        let m = out
            .artifacts
            .get::<MeshArtifact>("mesh")
            .map_err(|e| environment(format!("error: {e}")))?;
        Ok(scene::mesh(&m))
    }

    /// Writes the drawing beside the job and the changed keys into it,
    /// under the cache lock (two tabs saving at once take turns) and each
    /// file atomically; the job is checked before it is written.
    fn save(&self, req: &SaveRequest) -> Result<Value, ApiError> {
        let cache = Cache::create(&self.cache).map_err(|e| environment(format!("error: {e}")))?;
        let _lock = cache
            .lock(
                LockMode::Exclusive,
                "robodraw pad save",
                LOCK_TIMEOUT,
                &mut |_| {},
            )
            .map_err(|e| environment(format!("error: {e}")))?;
        let job = self.load()?;
        let pattern_file = match &req.pattern {
            None => None,
            Some(p) => {
                p.validate()
                    .map_err(|m| bad(format!("error: the drawing: {m}")))?;
                let default = format!("{}-pad.svg", self.stem);
                let name = req.pattern_file.clone().unwrap_or(default);
                let path = edit::pattern_name(&self.job_dir, &name).map_err(bad)?;
                edit::write_atomic(&path, edit::pattern_svg(p).as_bytes()).map_err(|e| {
                    environment(format!("error: cannot write {}: {e}", path.display()))
                })?;
                Some(name)
            }
        };
        let text = edit::edit_job(&job.text, &job.job, &req.settings, pattern_file.as_deref())
            .map_err(|m| bad(format!("error: {}: {m}", job.display)))?;
        let checked = JobFile::parse(job.display.clone(), job.dir.clone(), text.clone().into())
            .map_err(|d| bad(d.to_string().trim_end()))?;
        edit::write_atomic(&self.job_path, text.as_bytes())
            .map_err(|e| environment(format!("error: cannot write {}: {e}", job.display)))?;
        Ok(json!({
            "job": job.display,
            "pattern_file": checked.job.pattern.file,
            "changed": text != *job.text,
        }))
    }
}

fn remove_old_drafts(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age > DRAFT_AGE);
        if old {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The router over `pad`.
pub fn router(pad: Arc<Pad>) -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { page("text/html; charset=utf-8", INDEX) }),
        )
        .route(
            "/pad.js",
            get(|| async { page("text/javascript; charset=utf-8", PAD_JS) }),
        )
        .route(
            "/pad.css",
            get(|| async { page("text/css; charset=utf-8", PAD_CSS) }),
        )
        .route(
            "/vendor/three.module.min.js",
            get(|| async { vendor(THREE) }),
        )
        .route("/vendor/OrbitControls.js", get(|| async { vendor(ORBIT) }))
        .route(
            "/vendor/three-LICENSE",
            get(|| async { page("text/plain; charset=utf-8", THREE_LICENSE) }),
        )
        .route("/api/job", get(job_info))
        .route("/api/mesh", get(mesh))
        .route("/api/plan", post(plan))
        .route("/api/import", post(import_pattern))
        .route("/api/save", post(save))
        .route("/api/simulate", post(simulate))
        .fallback(|| async { ApiError(StatusCode::NOT_FOUND, "error: no such page".into()) })
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .layer(middleware::from_fn_with_state(pad.clone(), loopback_host))
        .with_state(pad)
}

const INDEX: &str = include_str!("web/index.html");
const PAD_JS: &str = include_str!("web/pad.js");
const PAD_CSS: &str = include_str!("web/pad.css");
const THREE: &str = include_str!("web/vendor/three.module.min.js");
const ORBIT: &str = include_str!("web/vendor/OrbitControls.js");
const THREE_LICENSE: &str = include_str!("web/vendor/three-LICENSE");

fn page(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

fn vendor(body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/javascript; charset=utf-8"),
            (header::CACHE_CONTROL, "max-age=86400"),
        ],
        body,
    )
        .into_response()
}

/// Refuses requests whose `Host` is not this server's loopback address:
/// a page on another site that rebinds its name to 127.0.0.1 sends its own
/// host name, and gets a 403.
async fn loopback_host(State(pad): State<Arc<Pad>>, req: Request, next: Next) -> Response {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    if pad.hosts.iter().any(|h| h == host) {
        next.run(req).await
    } else {
        ApiError(
            StatusCode::FORBIDDEN,
            format!(
                "error: refused a request for host `{}`: the pad answers only {}",
                robodraw::diag::printable(host),
                pad.hosts[0]
            ),
        )
        .into_response()
    }
}

/// Runs `work` on the blocking pool.
async fn blocking<T: Send + 'static>(
    work: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(work)
        .await
        .map_err(|e| environment(format!("error: internal: the request's work failed: {e}")))?
}

async fn job_info(State(pad): State<Arc<Pad>>) -> Result<Json<Value>, ApiError> {
    blocking(move || pad.job_info()).await.map(Json)
}

async fn mesh(State(pad): State<Arc<Pad>>) -> Result<Json<Value>, ApiError> {
    blocking(move || pad.mesh()).await.map(Json)
}

async fn plan(
    State(pad): State<Arc<Pad>>,
    body: Result<Json<PlanRequest>, JsonRejection>,
) -> Result<Json<Value>, ApiError> {
    let Json(req) = body?;
    if !matches!(req.until.as_str(), "map" | "check") {
        return Err(bad(format!(
            "error: `until` must be \"map\" or \"check\", got {:?}",
            robodraw::diag::printable(&req.until)
        )));
    }
    let number = pad.plans.fetch_add(1, Ordering::SeqCst) + 1;
    blocking(move || {
        let job = match pad.edited(&req.settings, req.pattern.as_ref()) {
            Ok(job) => job,
            // A job the edits make invalid is shown like a failed run.
            Err(ApiError(status, m)) if status == StatusCode::UNPROCESSABLE_ENTITY => {
                return Ok(json!({ "ok": false, "stages": [], "error": m }));
            }
            Err(e) => return Err(e),
        };
        // Only the background check gives way: a preview always finishes.
        let stoppable = (req.until == "check").then_some(number);
        pad.run(&job, &req.until, stoppable)
    })
    .await
    .map(Json)
}

async fn simulate(
    State(pad): State<Arc<Pad>>,
    body: Result<Json<Edit>, JsonRejection>,
) -> Result<Json<Value>, ApiError> {
    let Json(req) = body?;
    blocking(move || {
        let job = pad.edited(&req.settings, req.pattern.as_ref())?;
        pad.run(&job, "execute", None)
    })
    .await
    .map(Json)
}

async fn import_pattern(
    State(pad): State<Arc<Pad>>,
    body: Result<Json<ImportRequest>, JsonRejection>,
) -> Result<Json<Value>, ApiError> {
    let Json(req) = body?;
    blocking(move || {
        let job = pad.load()?;
        let p = import::import(&job, &req.name, req.text.as_bytes()).map_err(bad)?;
        Ok(json!(p))
    })
    .await
    .map(Json)
}

async fn save(
    State(pad): State<Arc<Pad>>,
    body: Result<Json<SaveRequest>, JsonRejection>,
) -> Result<Json<Value>, ApiError> {
    let Json(req) = body?;
    blocking(move || pad.save(&req)).await.map(Json)
}
