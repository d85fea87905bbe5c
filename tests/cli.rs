//! The command line's contract: exit codes, error locations, JSON lines,
//! plan reasons, export, graph.

mod common;

use common::*;

#[test]
fn a_typo_in_the_job_is_exit_2_with_line_column_and_nearest_key() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("[path]\nlift = 5\n");
    let line = 1 + std::fs::read_to_string(&job)
        .unwrap()
        .lines()
        .position(|l| l == "lift = 5")
        .unwrap();
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    assert_code(&out, 2);
    let err = stderr(&out);
    assert!(err.contains(&format!("job.toml:{line}:1")), "{err}");
    assert!(err.contains("unknown field `lift`"), "{err}");
    assert!(err.contains("did you mean `lift_mm`?"), "{err}");
    assert!(err.contains(&format!("{line} | lift = 5")), "{err}");
}

#[test]
fn a_missing_mesh_names_the_resolved_path() {
    let sb = Sandbox::new();
    let job = sb.write(
        "job.toml",
        "[object]\nmesh = \"nope/gone.obj\"\n[pattern]\nfile = \"p.svg\"\n",
    );
    let out = sb.robodraw(&["plan", job.to_str().unwrap()]);
    assert_code(&out, 2);
    let err = stderr(&out);
    assert!(err.contains("file not found: `nope/gone.obj`"), "{err}");
    assert!(
        err.contains(&sb.path().join("nope/gone.obj").display().to_string()),
        "{err}"
    );
    assert!(err.contains("job.toml:2:8"), "{err}");
}

#[test]
fn an_unknown_stage_is_a_usage_error() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "flattn"]);
    assert_code(&out, 2);
    assert!(
        stderr(&out).contains("no stage named `flattn`"),
        "{}",
        stderr(&out)
    );
    let out = sb.robodraw(&["frobnicate"]);
    assert_code(&out, 2);
}

#[test]
fn a_bad_mesh_file_fails_its_stage_with_exit_1_naming_file_and_line() {
    let sb = Sandbox::new();
    sb.write("broken.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
    let ex = repo().join("examples");
    let job = sb.write(
        "job.toml",
        &format!(
            "[object]\nmesh = \"broken.obj\"\n[pattern]\nfile = \"{}\"\n",
            ex.join("smiley.svg").display()
        ),
    );
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert_code(&out, 1);
    let err = stderr(&out);
    assert!(err.contains("broken.obj"), "{err}");
    assert!(err.contains("face 0") && err.contains("line 4"), "{err}");
    let statuses = stage_statuses(&out);
    assert_eq!(
        statuses.first(),
        Some(&("mesh".to_string(), "failed".to_string()))
    );
    let done = json_lines(&out).pop().unwrap();
    assert_eq!(done["ok"], false);
}

#[test]
fn json_lines_have_the_documented_fields() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json", "--until", "mesh"]);
    assert_code(&out, 0);
    let lines = json_lines(&out);
    let stage = &lines[0];
    assert_eq!(stage["type"], "stage");
    assert_eq!(stage["stage"], "mesh");
    assert_eq!(stage["status"], "ran");
    assert_eq!(stage["key"].as_str().unwrap().len(), 64);
    assert!(stage["seconds"].as_f64().unwrap() >= 0.0);
    assert_eq!(stage["reason"], "no cache entry");
    assert_eq!(lines.last().unwrap()["type"], "done");
    assert_eq!(lines.len(), 2, "--until mesh runs only mesh");
}

#[test]
fn export_writes_files_other_tools_open() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out_dir = sb.path().join("out");
    let out = sb.export(&job, "mesh", &out_dir, &[]);
    assert_code(&out, 0);
    let obj = std::fs::read_to_string(out_dir.join("mesh.obj")).unwrap();
    assert!(obj.lines().any(|l| l.starts_with("v ")) && obj.lines().any(|l| l.starts_with("f ")));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("mesh.json")).unwrap()).unwrap();
    assert!(json["mesh"]["faces"].as_array().unwrap().len() > 1000);
}

#[test]
fn graph_lists_every_stage_with_its_inputs() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out = sb.robodraw(&["graph", job.to_str().unwrap(), "--format", "json"]);
    assert_code(&out, 0);
    let g: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = g["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names[..2], ["mesh", "pattern"]);
    let dot = sb.robodraw(&["graph", job.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&dot.stdout).starts_with("digraph robodraw {"));
}

#[test]
fn status_exit_code_says_whether_the_job_is_up_to_date() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    assert_code(&sb.robodraw(&["status", job.to_str().unwrap()]), 1);
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let out = sb.robodraw(&["status", job.to_str().unwrap()]);
    assert_code(&out, 0);
    assert!(stderr(&out).contains("up to date"));
}

#[test]
fn a_pose_behind_the_robot_base_is_refused_by_check_before_execution() {
    let sb = Sandbox::new();
    let job =
        sb.rabbit_job("[pose.fixed]\nposition_mm = [600, 0, -400]\nquaternion = [1, 0, 0, 0]\n");
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert_code(&out, 1);
    let err = stderr(&out);
    assert!(err.contains("stage `check` failed"), "{err}");
    assert!(
        err.contains("behind the robot's base") && err.contains("at t = 0.000 s"),
        "{err}"
    );
    let statuses = stage_statuses(&out);
    assert_eq!(
        statuses.last(),
        Some(&("check".to_string(), "failed".to_string())),
        "{statuses:?}"
    );
}

#[test]
fn an_unreachable_pose_names_the_time_and_why() {
    let sb = Sandbox::new();
    let job =
        sb.rabbit_job("[pose.fixed]\nposition_mm = [1800, 0, 100]\nquaternion = [1, 0, 0, 0]\n");
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    assert_code(&out, 1);
    let err = stderr(&out);
    assert!(
        err.contains("cannot follow the pen") && err.contains("too far"),
        "{err}"
    );
}

#[test]
fn export_of_the_trajectory_samples_at_the_chosen_rate() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out_dir = sb.path().join("out");
    let args = [
        "export",
        job.to_str().unwrap(),
        "--stage",
        "transform",
        "--out",
        out_dir.to_str().unwrap(),
        "--rate",
        "50",
    ];
    assert_code(&sb.robodraw(&args), 0);
    let csv = std::fs::read_to_string(out_dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("t,x,y,z,qw,qx,qy,qz,vx,vy,vz,mode,force_n")
    );
    let t: Vec<f64> = lines
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!((t[1] - t[0] - 0.02).abs() < 1e-9, "{:?}", &t[..3]);
    for f in ["path.svg", "path.png", "transform.json"] {
        assert!(out_dir.join(f).is_file(), "{f}");
    }
    let bad = sb.robodraw(&[
        "export",
        job.to_str().unwrap(),
        "--stage",
        "transform",
        "--out",
        "x",
        "--rate",
        "0",
    ]);
    assert_code(&bad, 2);
}

#[test]
fn a_job_can_name_its_own_urdf() {
    let sb = Sandbox::new();
    let urdf = robodraw_cmd(&sb.cache())
        .args(["robot", "urdf"])
        .output()
        .unwrap();
    assert_code(&urdf, 0);
    std::fs::write(sb.path().join("arm.urdf"), &urdf.stdout).unwrap();
    let job = sb.rabbit_job("[robot]\nurdf = \"arm.urdf\"\n");
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let broken = String::from_utf8(urdf.stdout)
        .unwrap()
        .replace("</robot>", "");
    std::fs::write(sb.path().join("arm.urdf"), broken).unwrap();
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    assert_code(&out, 1);
    assert!(stderr(&out).contains("arm.urdf: URDF"), "{}", stderr(&out));
}

/// Values no drawing needs (they would make a stage run out of memory or
/// never finish) are refused with the job file's line and column, exit 2,
/// before any stage runs. Each case: extra TOML, expected message text.
#[test]
fn impractical_values_are_refused_at_their_place_before_any_stage_runs() {
    let cases = [
        (
            "[path]\nspeed_mm_s = 1e-6\n",
            "`path.speed_mm_s` is 0.000001; it must be from 0.1 to 5000",
        ),
        ("[path]\naccel_mm_s2 = 1e-9\n", "`path.accel_mm_s2`"),
        ("[path]\nlift_mm = 1e6\n", "`path.lift_mm` is 1000000"),
        (
            "[path]\nmax_key_turn_deg = 0\n",
            "`path.max_key_turn_deg` is 0",
        ),
        (
            "[path]\ntransition_spacing_mm = 1e-9\n",
            "`path.transition_spacing_mm`",
        ),
        (
            "[path]\npen_axis_smoothing_mm = -1\n",
            "`path.pen_axis_smoothing_mm` is -1",
        ),
        ("[force]\nramp_s = 1e6\n", "`force.ramp_s` is 1000000"),
        (
            "[timing]\nsmoothing_ms = 0\n",
            "`timing.smoothing_ms` is 0; it must be from 5 to 1000",
        ),
        (
            "[segment]\nsearch_depth = 4000000000\n",
            "it must be from 1 to 12",
        ),
        (
            "[segment]\nmin_chart_faces = 100000\n",
            "below `min_chart_faces` (100000)",
        ),
        (
            "[pose]\nt_0_m = { position_mm = [0, 0, 0], quaternion = [1, 0, 0, 0] }\n",
            "pose.t_0_m is set but no measured pose",
        ),
        // Issue 9: an infinite value is not "less than 0"; say finite.
        (
            "[force]\ntarget_n = inf\n",
            "`force.target_n` must be a finite number, 0 or more; got inf",
        ),
        (
            "[pose.fixed]\nposition_mm = [800, nan, 150]\nquaternion = [1, 0, 0, 0]\n",
            "`pose.fixed.position_mm[1]` is NaN",
        ),
    ];
    for (extra, expected) in cases {
        let sb = Sandbox::new();
        let job = sb.rabbit_job(extra);
        let key_line = extra.lines().nth(1).unwrap();
        let line = 1 + std::fs::read_to_string(&job)
            .unwrap()
            .lines()
            .position(|l| l == key_line)
            .unwrap();
        let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
        assert_code(&out, 2);
        let err = stderr(&out);
        assert!(err.contains(expected), "{extra}: {err}");
        assert!(err.contains(&format!("job.toml:{line}:")), "{extra}: {err}");
        assert!(!sb.cache().join("blobs").exists(), "{extra}: a stage ran");
        // --json consumers get the reason too.
        let done = json_lines(&out).pop().expect("a done record");
        assert_eq!(
            (done["type"].as_str(), done["ok"].as_bool()),
            (Some("done"), Some(false))
        );
        assert_eq!(done["exit"], 2);
        assert!(done["error"].as_str().unwrap().contains(expected), "{done}");
    }
}

#[test]
fn a_folder_named_as_the_mesh_is_called_a_folder() {
    let sb = Sandbox::new();
    std::fs::create_dir(sb.path().join("part.obj")).unwrap();
    let job = sb.write(
        "job.toml",
        "[object]\nmesh = \"part.obj\"\n[pattern]\nfile = \"p.svg\"\n",
    );
    let out = sb.robodraw(&["plan", job.to_str().unwrap()]);
    assert_code(&out, 2);
    let err = stderr(&out);
    assert!(err.contains("`part.obj` is a folder, not a file"), "{err}");
    assert!(err.contains("job.toml:2:8"), "{err}");
}

#[test]
fn an_object_too_big_for_the_arm_suggests_its_units_are_wrong() {
    let sb = Sandbox::new();
    // The rabbit is ~120 mm across; read as metres it is 120 m.
    let job = sb.rabbit_job("");
    let text = std::fs::read_to_string(&job)
        .unwrap()
        .replace("[pattern]", "units = \"m\"\n\n[pattern]");
    std::fs::write(&job, text).unwrap();
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "mesh"]);
    assert_code(&out, 0);
    let err = stderr(&out);
    assert!(
        err.contains("m across with object.units = \"m\"")
            && err.contains("set object.units = \"mm\""),
        "{err}"
    );
}

#[test]
fn a_spacing_that_turns_circles_into_triangles_is_warned_about() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let text = std::fs::read_to_string(&job).unwrap().replacen(
        "smiley.svg\"\n",
        "smiley.svg\"\nspacing_mm = 20\n",
        1,
    );
    std::fs::write(&job, text).unwrap();
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "pattern"]);
    assert_code(&out, 0);
    let err = stderr(&out);
    assert!(
        err.contains("closed strokes (e.g. ellipse#left-eye") && err.contains("lose their shape"),
        "{err}"
    );
}

#[test]
fn a_nan_in_a_pose_points_at_the_value_not_the_table() {
    let sb = Sandbox::new();
    let job =
        sb.rabbit_job("[pose.fixed]\nposition_mm = [800, nan, 150]\nquaternion = [1, 0, 0, 0]\n");
    let line = 1 + std::fs::read_to_string(&job)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("position_mm"))
        .unwrap();
    let out = sb.robodraw(&["plan", job.to_str().unwrap()]);
    assert_code(&out, 2);
    let err = stderr(&out);
    assert!(err.contains(&format!("job.toml:{line}:21")), "{err}");
    assert!(err.contains("   ^^^\n"), "the caret marks `nan`: {err}");
}

/// Issue 9: a 5 MB value was echoed three or four times in full.
#[test]
fn a_huge_value_in_the_job_is_cut_in_the_message() {
    let huge = "m".repeat(5_000_000);
    let ex = repo().join("examples");
    let (mesh, svg) = (ex.join("rabbit.obj"), ex.join("smiley.svg"));
    for object in [
        format!("mesh = \"{}\"\nunits = \"{huge}\"", mesh.display()),
        format!("mesh = \"{huge}\""),
    ] {
        let sb = Sandbox::new();
        let text = format!(
            "[object]\n{object}\n[pattern]\nfile = \"{}\"\n",
            svg.display()
        );
        let job = sb.write("job.toml", &text);
        let out = sb.robodraw(&["plan", job.to_str().unwrap(), "--json"]);
        assert_code(&out, 2);
        let err = stderr(&out);
        assert!(err.len() < 8_000, "{} bytes of stderr", err.len());
        assert!(err.contains("characters cut]"), "{err}");
        assert!(
            out.stdout.len() < 8_000,
            "{} bytes of stdout",
            out.stdout.len()
        );
    }
}

#[test]
fn a_job_file_that_is_not_utf8_names_the_line_and_byte() {
    let sb = Sandbox::new();
    let path = sb.path().join("job.toml");
    std::fs::write(&path, b"[object]\nmesh = \"a.obj\"\nunits = \"m\xe9\"\n").unwrap();
    let out = sb.robodraw(&["plan", path.to_str().unwrap()]);
    assert_code(&out, 2);
    let err = stderr(&out);
    assert!(
        err.contains("not UTF-8: line 3, byte offset 34 (0xe9)"),
        "{err}"
    );
    assert!(err.contains("job.toml:3:11"), "{err}");
    assert!(!err.contains("check the path"), "{err}");
}

#[cfg(unix)]
#[test]
fn a_device_or_fifo_as_the_mesh_is_not_a_regular_file() {
    let sb = Sandbox::new();
    let fifo = sb.path().join("pipe.obj");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    let mut meshes = vec!["/dev/zero".to_string()];
    if made.is_ok_and(|s| s.success()) {
        meshes.push("pipe.obj".into());
    } else {
        eprintln!("mkfifo unavailable: only /dev/zero is tried");
    }
    for mesh in meshes {
        let job = sb.write(
            "job.toml",
            &format!("[object]\nmesh = \"{mesh}\"\n[pattern]\nfile = \"p.svg\"\n"),
        );
        let out = sb.robodraw(&["plan", job.to_str().unwrap()]);
        assert_code(&out, 2);
        let err = stderr(&out);
        assert!(
            err.contains(&format!("`{mesh}` is not a regular file")),
            "{err}"
        );
        assert!(err.contains("job.toml:2:8"), "{err}");
    }
    let out = sb.robodraw(&["plan", "/dev/zero"]);
    assert_code(&out, 2);
    assert!(
        stderr(&out).contains("not a regular file"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_too_high_export_rate_is_a_usage_error_worded_once() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out_dir = sb.path().join("out");
    let out = sb.export(&job, "transform", &out_dir, &["--rate", "1e9"]);
    assert_code(&out, 2);
    let err = stderr(&out);
    assert!(err.starts_with("error: --rate must be at most "), "{err}");
    assert!(err.contains("got 1000000000"), "{err}");
    assert_eq!(err.matches("export").count(), 0, "{err}");
    assert!(!out_dir.exists(), "nothing written");
}

#[test]
fn an_export_folder_that_cannot_be_made_is_an_environment_error() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let blocker = sb.write("out", "a file where the folder should go");
    let out = sb.robodraw(&[
        "export",
        job.to_str().unwrap(),
        "--stage",
        "pattern",
        "--out",
        blocker.join("sub").to_str().unwrap(),
    ]);
    assert_code(&out, 3);
    assert!(stderr(&out).contains("cannot create"), "{}", stderr(&out));
}

#[test]
fn a_plan_too_long_for_the_check_is_refused_before_it_is_splined() {
    // 400 tiny strokes with the longest contact ramps: at least 400 · 2 · 60 s
    // = 13.3 h of ramps alone, over the check's 12 h.
    let sb = Sandbox::new();
    let mut svg = String::from(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"20mm\" height=\"20mm\" viewBox=\"0 0 20 20\">\n",
    );
    for i in 0..400 {
        let (x, y) = ((i % 20) as f64 + 0.25, (i / 20) as f64 + 0.5);
        svg.push_str(&format!("<path d=\"M{x} {y}h0.5\" stroke=\"black\"/>\n"));
    }
    svg.push_str("</svg>\n");
    let pattern = sb.write("grid.svg", &svg);
    let job = sb.rabbit_job("[force]\nramp_s = 60\n");
    let text = std::fs::read_to_string(&job).unwrap().replace(
        &common::repo()
            .join("examples/smiley.svg")
            .display()
            .to_string(),
        pattern.to_str().unwrap(),
    );
    std::fs::write(&job, text).unwrap();
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert_code(&out, 1);
    let err = stderr(&out);
    assert!(err.contains("stage `spline` failed"), "{err}");
    assert!(
        err.contains("the plan lasts at least ")
            && err.contains("longer than the 12 h robodraw checks"),
        "{err}"
    );
    let statuses = stage_statuses(&out);
    assert_eq!(
        statuses.last(),
        Some(&("spline".to_string(), "failed".to_string())),
        "{statuses:?}"
    );
}
