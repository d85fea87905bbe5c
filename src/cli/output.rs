//! Where things are printed: human lines on stderr, JSON lines on stdout,
//! and a live spinner (for `execute`, a progress bar) only when stderr is a
//! terminal and the output is not `--json`.

use std::cell::RefCell;
use std::io::{IsTerminal, Write};
use std::rc::Rc;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use serde_json::{Value, json};

use robodraw_execute::{FaultRecord, LogRow, Observer, RunStart};

/// The spinner of the running stage, shared with [`Progress`], which turns
/// it into a bar when the simulation starts.
type Slot = Rc<RefCell<Option<ProgressBar>>>;

/// Printer for one command.
pub struct Output {
    json: bool,
    spinner: Slot,
}

impl Output {
    /// `json`: machine output on stdout.
    pub fn new(json: bool) -> Output {
        Output {
            json,
            spinner: Slot::default(),
        }
    }

    /// A human line on stderr (kept clear of the spinner), long values cut.
    pub fn human(&self, line: &str) {
        let line = robodraw::diag::printable(line);
        match &*self.spinner.borrow() {
            Some(s) => s.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
    }

    /// The observer that shows the execute stage's progress in this
    /// printer's spinner.
    pub fn progress(&self) -> Progress {
        Progress {
            slot: self.spinner.clone(),
            wall: Instant::now(),
            shown: None,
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

    /// Shows "running <stage>…" while a stage computes, on a terminal only
    /// and never with `--json`.
    pub fn start(&mut self, stage: &str) {
        self.finish();
        if !self.json && std::io::stderr().is_terminal() {
            let s = ProgressBar::new_spinner();
            s.set_style(
                ProgressStyle::with_template("  {spinner} {msg} {elapsed}")
                    .expect("valid template"),
            );
            s.set_message(format!("{stage:<10} running"));
            s.enable_steady_tick(Duration::from_millis(100));
            *self.spinner.borrow_mut() = Some(s);
        }
    }

    /// Removes the spinner.
    pub fn finish(&mut self) {
        if let Some(s) = self.spinner.borrow_mut().take() {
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

/// The execute stage's progress: simulated seconds of the expected total
/// and the real-time factor, in the stage's spinner (so only where the
/// spinner is: a terminal, not `--json`).
pub struct Progress {
    slot: Slot,
    wall: Instant,
    /// Tenths of a simulated second the message last showed: it is written
    /// only when that figure changes (10 Hz), not for every 100 Hz log row.
    shown: Option<i64>,
}

impl Progress {
    /// The bar, if one is shown.
    fn bar(&self) -> Option<ProgressBar> {
        self.slot.borrow().clone()
    }
}

impl Observer for Progress {
    fn started(&mut self, start: &RunStart<'_>) {
        self.wall = Instant::now();
        self.shown = None;
        let Some(bar) = self.bar() else { return };
        bar.set_style(
            ProgressStyle::with_template("  execute    [{wide_bar}] {msg}, eta {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        // Milliseconds of simulated time: a smooth bar without floats.
        bar.set_length((start.expected_s * 1e3).round().max(1.0) as u64);
        bar.set_position(0);
    }

    fn logged(&mut self, row: &LogRow, _ink: &[Vec<Vector3<f64>>]) {
        let Some(bar) = self.bar() else { return };
        let length = bar.length().unwrap_or(1);
        bar.set_position(((row.t * 1e3).round().max(0.0) as u64).min(length));
        let tenths = (row.t * 10.0).round() as i64;
        if self.shown == Some(tenths) {
            return;
        }
        self.shown = Some(tenths);
        let wall = self.wall.elapsed().as_secs_f64();
        bar.set_message(format!(
            "{:.1} of {:.1} s simulated, {:.1}× real time",
            row.t,
            length as f64 / 1e3,
            if wall > 0.0 { row.t / wall } else { 0.0 }
        ));
    }

    /// Faults are reported with the stage's notes when it ends.
    fn fault(&mut self, _fault: &FaultRecord) {}
}

/// Seconds rounded to the microsecond, for JSON.
pub fn round6(s: f64) -> f64 {
    (s * 1e6).round() / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;
    use robodraw_mesh::Mesh;
    use robodraw_runtime::control::ControlMode;
    use robodraw_runtime::model::RobotModel;

    fn run_start<'a>(mesh: &'a Mesh, model: &'a RobotModel, expected_s: f64) -> RunStart<'a> {
        RunStart {
            mode: ControlMode::HybridOptical,
            planned: &[],
            object_measured: nalgebra::Isometry3::identity(),
            object_true: nalgebra::Isometry3::identity(),
            mesh,
            model,
            expected_s,
        }
    }

    fn row(t: f64) -> LogRow {
        LogRow {
            t,
            ..LogRow::default()
        }
    }

    #[test]
    fn the_bar_counts_simulated_milliseconds_of_the_expected_run() {
        let (mesh, model) = (Mesh::default(), RobotModel::iiwa14());
        // A terminal's spinner, hidden so the test prints nothing.
        let out = Output::new(false);
        *out.spinner.borrow_mut() = Some(ProgressBar::hidden());
        let mut p = out.progress();
        p.started(&run_start(&mesh, &model, 2.5));
        let bar = p.bar().unwrap();
        assert_eq!(bar.length(), Some(2500));
        p.logged(&row(0.75), &[]);
        assert_eq!(bar.position(), 750);
        assert!(
            bar.message().contains("0.8 of 2.5 s simulated"),
            "{}",
            bar.message()
        );
        // A run that goes on past the expected end (settling) stays at 100 %.
        p.logged(&row(3.0), &[]);
        assert_eq!(bar.position(), 2500);
    }

    #[test]
    fn without_a_spinner_there_is_no_bar() {
        let (mesh, model) = (Mesh::default(), RobotModel::iiwa14());
        // Not a terminal, or --json: `start` makes no spinner.
        let mut out = Output::new(true);
        out.start("execute");
        let mut p = out.progress();
        p.started(&run_start(&mesh, &model, 1.0));
        p.logged(&row(0.5), &[]);
        assert!(p.bar().is_none());
    }
}
