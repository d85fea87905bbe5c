//! `robodraw robot …`: JSON on stdout, usage errors as exit 2.

mod common;

use common::*;

fn robodraw(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_robodraw"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn fk_then_ik_round_trips_through_the_cli() {
    let fk = robodraw(&["robot", "fk", "--q", "0.1,0.5,-0.2,-1.0,0.3,1.1,0.2"]);
    assert_code(&fk, 0);
    let v: serde_json::Value = serde_json::from_slice(&fk.stdout).unwrap();
    let tool = &v["tool"];
    let p: Vec<f64> = tool["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let q: Vec<f64> = tool["quaternion_wxyz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let pose = format!(
        "{},{},{},{},{},{},{}",
        p[0], p[1], p[2], q[0], q[1], q[2], q[3]
    );
    let ik = robodraw(&["robot", "ik", "--pose", &pose]);
    assert_code(&ik, 0);
    let v: serde_json::Value = serde_json::from_slice(&ik.stdout).unwrap();
    assert!(
        v["configurations"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["error"].is_null()),
        "{v}"
    );
}

#[test]
fn dynamics_and_urdf_print_json() {
    let d = robodraw(&[
        "robot",
        "dynamics",
        "--q",
        "0,0.5,0,-1,0,1,0",
        "--qd",
        "0,0,0,0,0,0,0",
        "--qdd",
        "0,0,0,0,0,0,0",
    ]);
    assert_code(&d, 0);
    let v: serde_json::Value = serde_json::from_slice(&d.stdout).unwrap();
    assert_eq!(v["mass_matrix"].as_array().unwrap().len(), 7, "{v}");
    let u = robodraw(&["robot", "urdf"]);
    assert_code(&u, 0);
    assert!(String::from_utf8_lossy(&u.stdout).contains("<robot"));
}

#[test]
fn a_malformed_joint_vector_is_a_usage_error() {
    let out = robodraw(&["robot", "fk", "--q", "1,2,three"]);
    assert_code(&out, 2);
    assert!(stderr(&out).contains("error"), "{}", stderr(&out));
}
