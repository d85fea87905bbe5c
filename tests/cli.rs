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
    let out = sb.robodraw(&[
        "export",
        job.to_str().unwrap(),
        "--stage",
        "mesh",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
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
