//! Where things are printed: human lines on stderr, JSON lines on stdout,
//! and a live spinner only when stderr is a terminal.

use std::io::{IsTerminal, Write};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};

/// Printer for one command.
pub struct Output {
    json: bool,
    spinner: Option<ProgressBar>,
}

impl Output {
    /// `json`: machine output on stdout.
    pub fn new(json: bool) -> Output {
        Output {
            json,
            spinner: None,
        }
    }

    /// A human line on stderr (kept clear of the spinner), long values cut.
    pub fn human(&self, line: &str) {
        let line = robodraw::diag::printable(line);
        match &self.spinner {
            Some(s) => s.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
    }

    /// The cache lock is held by another process (`run` and `export`).
    pub fn lock_wait(&self, holder: &str) {
        self.human(&format!("  waiting for the cache lock, held by {holder}"));
    }

    /// A cache entry was unusable and is rebuilt; said by every command
    /// that runs stages, so a repair never goes unsaid.
    pub fn dropped(&self, stage: &str, problem: &impl std::fmt::Display) {
        self.human(&format!(
            "  warning: cache entry of `{stage}` was unusable ({problem}); dropped, rebuilding"
        ));
    }

    /// A JSON line on stdout (only in --json mode).
    pub fn record(&self, value: Value) {
        if self.json {
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{value}");
            let _ = out.flush();
        }
    }

    /// Shows "running <stage>…" while a stage computes, on a terminal only.
    pub fn start(&mut self, stage: &str) {
        self.finish();
        if std::io::stderr().is_terminal() {
            let s = ProgressBar::new_spinner();
            s.set_style(
                ProgressStyle::with_template("  {spinner} {msg} {elapsed}")
                    .expect("valid template"),
            );
            s.set_message(format!("{stage:<10} running"));
            s.enable_steady_tick(Duration::from_millis(100));
            self.spinner = Some(s);
        }
    }

    /// Removes the spinner.
    pub fn finish(&mut self) {
        if let Some(s) = self.spinner.take() {
            s.finish_and_clear();
        }
    }

    /// The final `done` record.
    pub fn done(&self, ok: bool, seconds: f64) {
        self.record(json!({"type": "done", "ok": ok, "seconds": round6(seconds)}));
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        self.finish();
    }
}

/// Seconds rounded to the microsecond, for JSON.
pub fn round6(s: f64) -> f64 {
    (s * 1e6).round() / 1e6
}
