//! Helpers for tests that drive the `robodraw` binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A folder with a job file (written by the test) and its own cache.
pub struct Sandbox {
    pub dir: tempfile::TempDir,
}

impl Sandbox {
    pub fn new() -> Sandbox {
        Sandbox {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    pub fn cache(&self) -> PathBuf {
        self.dir.path().join("cache")
    }

    /// Writes `job.toml`: the rabbit example (smiley on the flank, as
    /// `jobs/rabbit.toml`) with `extra` TOML appended; an `extra` with its
    /// own `[placement]` replaces the default one. Paths point into the
    /// repository's examples/.
    pub fn rabbit_job(&self, extra: &str) -> PathBuf {
        let ex = repo().join("examples");
        let placement = if extra.contains("[placement]") {
            ""
        } else {
            "[placement]\nanchor = { point_mm = [-5, 38, 40] }\nsize_mm = 40\nup = [0, 0, 1]\n"
        };
        let pose = if extra.contains("[pose") {
            ""
        } else {
            "[pose.fixed]\nposition_mm = [800, 0, 150]\nquaternion = [0.7071067811865476, 0, 0, 0.7071067811865476]\n"
        };
        let extra = format!("{placement}{pose}{extra}");
        let text = format!(
            "[object]\nmesh = \"{}\"\n\n[pattern]\nfile = \"{}\"\n\n{extra}\n",
            ex.join("rabbit.obj").display(),
            ex.join("smiley.svg").display()
        );
        self.write("job.toml", &text)
    }

    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    /// `robodraw export JOB --stage STAGE --out OUT [extra…]` in the sandbox's cache.
    pub fn export(&self, job: &Path, stage: &str, out: &Path, extra: &[&str]) -> Output {
        let mut args = vec![
            "export",
            job.to_str().unwrap(),
            "--stage",
            stage,
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        self.robodraw(&args)
    }

    /// `robodraw <args> --cache <sandbox cache>`.
    pub fn robodraw(&self, args: &[&str]) -> Output {
        robodraw_cmd(&self.cache()).args(args).output().unwrap()
    }
}

/// The binary, run in the sandbox's cache.
pub fn robodraw_cmd(cache: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_robodraw"));
    c.arg("--cache").arg(cache);
    c
}

/// The `type: stage` records of a `--json` run: `(stage, status)`.
pub fn stage_statuses(out: &Output) -> Vec<(String, String)> {
    json_lines(out)
        .into_iter()
        .filter(|v| v["type"] == "stage")
        .map(|v| {
            (
                v["stage"].as_str().unwrap().to_string(),
                v["status"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// Every stdout line parsed as JSON.
pub fn json_lines(out: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Asserts the exit code, showing stderr on failure.
pub fn assert_code(out: &Output, code: i32) {
    assert_eq!(
        out.status.code(),
        Some(code),
        "exit code; stderr:\n{}",
        stderr(out)
    );
}
