//! The execute stage through the CLI: the rabbit drawn in each control
//! mode against the targets, every fault a clear message and a safe
//! stop, and the figures a user reads (`metrics.json`) with exactly the
//! documented keys.

mod common;

use std::process::Output;

use common::*;
use serde_json::Value;

fn code(out: &Output) -> i32 {
    out.status.code().unwrap_or(-1)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Runs the rabbit job with `extra` appended and returns (exit code, stderr).
fn run(sb: &Sandbox, extra: &str) -> (i32, String) {
    let job = sb.rabbit_job(extra);
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    (code(&out), stderr(&out))
}

/// Runs and exports the execute stage; returns `metrics.json`.
fn metrics(sb: &Sandbox, extra: &str) -> Value {
    let (c, err) = run(sb, extra);
    assert_eq!(c, 0, "{err}");
    let job = sb.path().join("job.toml");
    let out_dir = sb.path().join("out");
    let out = sb.export(&job, "execute", &out_dir, &[]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    for f in [
        "metrics.json",
        "ink.obj",
        "ink.svg",
        "ink.png",
        "joints.csv",
    ] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out_dir.join("joints.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in ["force_estimated_n", "tracking_z_mm", "abs_error_optical_mm"] {
        assert!(header.contains(&col), "joints.csv has no {col}: {header:?}");
    }
    for (i, l) in lines.enumerate() {
        assert_eq!(
            l.split(',').count(),
            header.len(),
            "joints.csv row {i}: {l}"
        );
    }
    serde_json::from_slice(&std::fs::read(out_dir.join("metrics.json")).unwrap()).unwrap()
}

fn num(m: &Value, path: &str) -> f64 {
    let mut v = m;
    for k in path.split('.') {
        v = &v[k];
    }
    v.as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number in {m}"))
}

#[test]
fn the_rabbit_in_hybrid_optical_meets_the_targets_with_exactly_the_documented_keys() {
    let sb = Sandbox::new();
    let m = metrics(&sb, "");
    let keys: Vec<&str> = m.as_object().unwrap().keys().map(String::as_str).collect();
    let mut want = vec![
        "mode",
        "duration_s",
        "sim_wall_s",
        "realtime_factor",
        "ink",
        "force",
        "tracking",
        "absolute_error_mm",
        "control_step_us",
        "faults",
    ];
    want.sort();
    let mut got = keys.clone();
    got.sort();
    assert_eq!(got, want);
    let sub = |k: &str| {
        let mut v: Vec<String> = m[k].as_object().unwrap().keys().cloned().collect();
        v.sort();
        v
    };
    assert_eq!(sub("ink"), ["coverage", "deviation_mm"]);
    assert_eq!(
        sub("force"),
        [
            "estimate_rms_error_n",
            "max_error_n",
            "max_n",
            "rms_error_n",
            "switch_peak_n",
            "target_n"
        ]
    );
    assert_eq!(
        sub("tracking"),
        ["orientation_rms_deg", "position_max_mm", "position_rms_mm"]
    );
    assert_eq!(sub("absolute_error_mm"), ["encoder", "optical"]);
    assert_eq!(sub("control_step_us"), ["mean", "p99"]);
    assert_eq!(m["mode"], "hybrid_optical");
    assert!(num(&m, "ink.deviation_mm.p95") <= 0.5, "{m}");
    assert!(num(&m, "ink.coverage") >= 0.99, "{m}");
    assert!(num(&m, "force.rms_error_n") <= 0.2, "{m}");
    assert!(num(&m, "force.max_n") <= 1.5 * 4.0, "{m}");
    assert!(num(&m, "absolute_error_mm.optical") <= 0.5, "{m}");
    let enc = num(&m, "absolute_error_mm.encoder");
    assert!(
        (1.5..=3.0).contains(&enc),
        "encoder error {enc} should be about 2 mm"
    );
    assert!(num(&m, "tracking.position_rms_mm") < 1.0, "{m}");
    assert!(m["faults"].as_array().unwrap().is_empty(), "{m}");
    assert!(num(&m, "realtime_factor") > 0.0);
}

/// `time-optimal: X s instead of Y s` from the check's note.
fn retimed_durations(stderr: &str) -> (f64, f64) {
    let line = stderr
        .lines()
        .find_map(|l| l.trim().strip_prefix("time-optimal: "))
        .unwrap_or_else(|| panic!("no time-optimal note in\n{stderr}"));
    let mut secs = line
        .split(" s")
        .filter_map(|w| w.rsplit(' ').next()?.parse::<f64>().ok());
    (secs.next().unwrap(), secs.next().unwrap())
}

#[test]
fn the_rabbit_drawn_time_optimally_is_30_percent_shorter_and_drawn_as_well() {
    let sb = Sandbox::new();
    let extra = "[timing]\nmethod = \"time_optimal\"\n";
    let (c, err) = run(&sb, extra);
    assert_eq!(c, 0, "{err}");
    let (fast, smooth) = retimed_durations(&err);
    // issue 13's target; measured 15.69 s against 22.67 s (2.4 s of both
    // are contact ramps at rest, and the travels are held by the 30°/s
    // angular cap both laws keep)
    assert!(fast <= 0.7 * smooth, "{fast} s against {smooth} s");
    let m = metrics(&sb, extra);
    assert!(num(&m, "duration_s") < smooth, "{m}");
    // the smooth law's own bounds (above): the fast touch-downs draw as well
    // since the observer filters its known torques (measured 0.14 N)
    assert!(num(&m, "ink.deviation_mm.p95") <= 0.5, "{m}");
    assert!(num(&m, "ink.coverage") >= 0.99, "{m}");
    assert!(num(&m, "force.max_n") <= 1.5 * 4.0, "{m}");
    assert!(num(&m, "force.rms_error_n") <= 0.2, "{m}");
    assert!(m["faults"].as_array().unwrap().is_empty(), "{m}");
}

/// `timing.smoothing_ms` sets the time-optimal law's jerk window: a wider
/// one is gentler and longer, by about the window for each of the rabbit's
/// nine motions between rests (measured 15.69 s at 30 ms, 16.95 s at
/// 100 ms).
#[test]
fn a_wider_smoothing_window_makes_the_time_optimal_plan_longer() {
    let duration = |ms: f64| {
        let sb = Sandbox::new();
        let job = sb.rabbit_job(&format!(
            "[timing]\nmethod = \"time_optimal\"\nsmoothing_ms = {ms}\n"
        ));
        let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "check"]);
        assert_eq!(code(&out), 0, "{}", stderr(&out));
        retimed_durations(&stderr(&out)).0
    };
    let (narrow, wide) = (duration(30.0), duration(100.0));
    assert!(
        wide > narrow + 9.0 * 0.07 * 0.5,
        "{wide} s at 100 ms against {narrow} s at 30 ms"
    );
}

#[test]
fn motion_control_lets_the_force_vary_far_more_than_hybrid() {
    let hybrid = metrics(&Sandbox::new(), "[execute]\nmode = \"hybrid\"\n");
    let motion = metrics(&Sandbox::new(), "[execute]\nmode = \"motion\"\n");
    let (h, mo) = (
        num(&hybrid, "force.rms_error_n"),
        num(&motion, "force.rms_error_n"),
    );
    assert!(mo > 3.0 * h && mo > 0.5, "motion {mo} N vs hybrid {h} N");
    // the encoders alone leave the calibration error in the drawing
    assert!(num(&hybrid, "ink.deviation_mm.p95") > 1.0, "{hybrid}");
    assert!(num(&hybrid, "force.rms_error_n") <= 0.25, "{hybrid}");
}

#[test]
fn an_object_farther_than_measured_is_a_no_contact_fault_naming_time_and_pose() {
    let (c, err) = run(
        &Sandbox::new(),
        "[execute.sim]\nobject_error_mm = [10, 0, 0]\n",
    );
    assert_eq!(c, 1, "{err}");
    assert!(
        err.contains("no contact where the plan expects the surface"),
        "{err}"
    );
    assert!(err.contains("at t = ") && err.contains("pose"), "{err}");
}

#[test]
fn an_object_nearer_than_measured_is_an_early_contact_fault_with_both_depths() {
    let (c, err) = run(
        &Sandbox::new(),
        "[execute.sim]\nobject_error_mm = [-10, 0, 0]\n",
    );
    assert_eq!(c, 1, "{err}");
    assert!(err.contains("before the planned touch-down"), "{err}");
    assert!(
        err.contains("expected at depth") && err.contains("found at"),
        "{err}"
    );
}

#[test]
fn a_small_pose_error_within_the_tolerance_is_drawn_through() {
    let sb = Sandbox::new();
    let m = metrics(&sb, "[execute.sim]\nobject_error_mm = [-2, 0, 0]\n");
    assert!(num(&m, "force.max_n") <= 10.0, "{m}");
    assert!(num(&m, "ink.coverage") >= 0.9, "{m}");
}

#[test]
fn a_force_over_the_limit_retracts_and_stops() {
    let (c, err) = run(
        &Sandbox::new(),
        "[execute.supervision]\nforce_limit_n = 2.5\n",
    );
    assert_eq!(c, 1, "{err}");
    assert!(
        err.contains("exceeded the limit") && err.contains("retracted"),
        "{err}"
    );
}

#[test]
fn lost_optical_tracking_falls_back_to_the_encoders_and_finishes() {
    let sb = Sandbox::new();
    let m = metrics(
        &sb,
        "[execute.sim.optical]\ndropout_rate_hz = 1.0\ndropout_s = 0.4\n",
    );
    let faults = m["faults"].as_array().unwrap();
    assert!(!faults.is_empty(), "{m}");
    assert!(faults.iter().all(|f| f["kind"] == "optical_lost"), "{m}");
    assert!(faults[0]["message"].as_str().unwrap().contains("encoders"));
    assert!(num(&m, "ink.coverage") >= 0.99, "{m}");
}

#[test]
fn a_command_over_the_torque_limits_stops_the_robot_naming_the_joint() {
    let (c, err) = run(&Sandbox::new(), "[execute.joint_gains]\nkp = 1e9\n");
    assert_eq!(c, 1, "{err}");
    assert!(
        err.contains("joint") && err.contains("over its limit") && err.contains("stopped"),
        "{err}"
    );
}

#[test]
fn execute_is_a_stage_like_the_others() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let j = job.to_str().unwrap();
    let out = sb.robodraw(&["run", j, "--until", "check", "--json"]);
    assert_eq!(code(&out), 0);
    assert!(stage_statuses(&out).iter().all(|(s, _)| s != "execute"));
    assert_eq!(code(&sb.robodraw(&["run", j])), 0);
    std::fs::write(
        &job,
        std::fs::read_to_string(&job).unwrap() + "[execute]\nmode = \"hybrid\"\n",
    )
    .unwrap();
    let plan = sb.robodraw(&["plan", j]);
    let text = String::from_utf8_lossy(&plan.stdout).into_owned() + &stderr(&plan);
    assert!(text.contains("job key `execute.mode` changed"), "{text}");
    let statuses = stage_statuses(&sb.robodraw(&["run", j, "--json"]));
    for (s, st) in statuses {
        assert_eq!(st, if s == "execute" { "ran" } else { "cached" }, "{s}");
    }
}

#[test]
fn bad_execute_settings_name_the_key() {
    let (c, err) = run(&Sandbox::new(), "[execute.sim.pen]\nstiffness_n_mm = -1\n");
    assert_ne!(c, 0);
    assert!(err.contains("execute.sim.pen.stiffness_n_mm"), "{err}");
    let (c, err) = run(&Sandbox::new(), "[execute]\nmode = \"hybird\"\n");
    assert_eq!(c, 2, "{err}");
    assert!(err.contains("hybrid"), "{err}");
}
