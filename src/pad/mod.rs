//! `robodraw pad`: a page to draw the pattern, place it on the object in
//! 3D, and see the re-plan live (issue 12).
//!
//! Design:
//! - **One process, one page.** An axum server on a current-thread tokio
//!   runtime serves the page and its scripts from the binary (`web/`,
//!   three.js vendored from npm with its licence) and a small JSON API.
//!   Planning is blocking work and goes to tokio's blocking pool; runs are
//!   serialised by a mutex and, like `robodraw run`, take the cache lock.
//! - **Stateless requests.** Every request carries the tab's whole state
//!   (settings and, when drawn, the pattern), and the job file is read
//!   again from disk each time, so two tabs never share hidden server
//!   state; the last "Save" wins, key by key, and the file is never torn.
//! - **Same cache as `run`.** A plan request becomes a job by
//!   [`edit::edit_job`] (the job file's text with the changed keys) and is
//!   run in-process by [`robodraw::stages::PIPELINE`], up to `map` for the
//!   preview and up to `check` behind it; "Save" writes that same text and
//!   the same pattern bytes, so `robodraw run` of the saved job is cached.
//! - **Loopback only, the job's folder only.** The server binds 127.0.0.1
//!   (a non-loopback `--bind` is refused, exit 2) and answers only requests
//!   whose `Host` is that address (a page elsewhere cannot reach it by DNS
//!   rebinding). It reads the files the job names (as `run` does) and
//!   writes only in the job's folder: the saved pattern, the job file, and
//!   content-named drafts in `.robodraw-pad/`. Names from the page are
//!   plain file names ([`edit::pattern_name`]); bodies are size-limited;
//!   malformed requests get a 4xx with a JSON `{"error": ...}`.

mod api;
mod edit;
mod import;
mod scene;

use std::net::{IpAddr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;

use crate::cli::Failure;

/// How `robodraw pad` was started.
pub struct PadOptions {
    /// The job file, as given.
    pub job: PathBuf,
    /// The cache folder (as for `run`).
    pub cache: PathBuf,
    /// Address to bind; must be a loopback address.
    pub bind: IpAddr,
    /// Port; 0 lets the system choose a free one.
    pub port: u16,
}

/// Starts the server and serves until the process is stopped.
pub fn serve(opts: PadOptions) -> Result<u8, Failure> {
    if !opts.bind.is_loopback() {
        return Err(Failure::usage(format!(
            "error: refusing to bind {}: the pad serves this machine only (it can write the job's folder)\n  \
             hint: leave --bind out (127.0.0.1), or give ::1",
            opts.bind
        )));
    }
    // Read the job once up front, so a bad job fails here, worded as `run` does.
    let job = robodraw::job::JobFile::load(&opts.job)?;
    let listener = TcpListener::bind(SocketAddr::new(opts.bind, opts.port)).map_err(|e| {
        Failure::environment(format!(
            "error: cannot listen on {}:{}: {e}\n  hint: give another --port, or 0 for any free one",
            opts.bind, opts.port
        ))
    })?;
    let addr = listener
        .local_addr()
        .map_err(|e| Failure::environment(format!("error: {e}")))?;
    let pad = Arc::new(api::Pad::new(&job, &opts.job, &opts.cache, addr));
    let url = match addr.ip() {
        IpAddr::V6(ip) => format!("http://[{ip}]:{}/", addr.port()),
        IpAddr::V4(ip) => format!("http://{ip}:{}/", addr.port()),
    };
    println!("robodraw pad: {url}  (job {}; Ctrl-C stops)", job.display);
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .build()
        .map_err(|e| Failure::environment(format!("error: cannot start the server: {e}")))?;
    runtime
        .block_on(async move {
            listener.set_nonblocking(true)?;
            let listener = tokio::net::TcpListener::from_std(listener)?;
            axum::serve(listener, api::router(pad)).await
        })
        .map_err(|e| Failure::environment(format!("error: the server stopped: {e}")))?;
    Ok(0)
}
