//! `robodraw pad`'s server: loopback only, no path out of the job's folder,
//! body limits, malformed requests answered 4xx with a message, two tabs
//! saving at once, and the saved job cached for `robodraw run`.

mod common;
mod pad_support;

use std::process::Command;

use serde_json::{Value, json};

use common::Sandbox;
use pad_support::{Pad, request};

/// A sandbox with the rabbit job and a running pad on it.
fn pad() -> (Sandbox, Pad) {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let pad = Pad::start(&job, &sb.cache());
    (sb, pad)
}

fn settings(pad: &Pad) -> Value {
    let (status, job) = pad.json("GET", "/api/job", &Value::Null);
    assert_eq!(status, 200, "{job}");
    job["settings"].clone()
}

fn drawing() -> Value {
    json!({
        "page_mm": [100.0, 100.0],
        "strokes": [
            { "points": [[20.0, 50.0], [50.0, 40.0], [80.0, 50.0]], "pressure": [0.2, 0.6, 0.9] },
            { "points": [[50.0, 70.0]], "pressure": [0.5] }
        ]
    })
}

#[test]
fn a_non_loopback_bind_is_refused_with_exit_2() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    for addr in ["0.0.0.0", "192.0.2.1", "::"] {
        let out = Command::new(env!("CARGO_BIN_EXE_robodraw"))
            .args(["pad", "--port", "0", "--bind", addr])
            .arg(&job)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{addr}: {err}");
        assert!(err.contains(&format!("refusing to bind {addr}")), "{err}");
    }
}

#[test]
fn the_page_and_its_scripts_are_served_and_nothing_else() {
    let (_sb, pad) = pad();
    let (status, page) = pad.request("GET", "/", None);
    assert_eq!(status, 200);
    assert!(String::from_utf8_lossy(&page).contains("<canvas id=\"draw\""));
    let (status, three) = pad.request("GET", "/vendor/three.module.min.js", None);
    assert_eq!(status, 200);
    assert!(three.len() > 500_000, "three.js is embedded whole");
    for path in [
        "/../../../../etc/passwd",
        "/vendor/../../Cargo.toml",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/job.toml",
        "/vendor/three-LICENSE/../../job.toml",
    ] {
        let (status, body) = pad.request("GET", path, None);
        assert_eq!(status, 404, "{path}: {}", String::from_utf8_lossy(&body));
    }
}

#[test]
fn saving_a_pattern_outside_the_job_folder_is_refused() {
    let (sb, pad) = pad();
    let s = settings(&pad);
    let outside = sb.path().parent().unwrap().join("escaped-by-pad.svg");
    for name in [
        "../escaped-by-pad.svg",
        outside.to_str().unwrap(),
        "sub/dir.svg",
        "..\\x.svg",
        "job.toml",
    ] {
        let req = json!({ "settings": s, "pattern": drawing(), "pattern_file": name });
        let (status, body) = pad.json("POST", "/api/save", &req);
        assert_eq!(status, 422, "{name}: {body}");
        assert!(
            body["error"]
                .as_str()
                .unwrap()
                .contains("refused pattern file name"),
            "{body}"
        );
    }
    assert!(!outside.exists());
    let job = std::fs::read_to_string(sb.path().join("job.toml")).unwrap();
    assert!(!job.contains("escaped"), "the job is unchanged: {job}");
}

#[test]
fn an_oversized_body_gets_413_with_a_message() {
    let (_sb, pad) = pad();
    let big = format!(
        "{{\"name\": \"x.svg\", \"text\": \"{}\"}}",
        "a".repeat(9 << 20)
    );
    let (status, body) = pad.request("POST", "/api/import", Some(big.as_bytes()));
    assert_eq!(status, 413, "{}", String::from_utf8_lossy(&body));
    let v: Value = serde_json::from_slice(&body).unwrap();
    assert!(v["error"].as_str().unwrap().contains("length limit"), "{v}");
}

#[test]
fn malformed_requests_get_a_4xx_that_says_what_is_wrong() {
    let (_sb, pad) = pad();
    let s = settings(&pad);
    let cases: Vec<(&[u8], u16, &str)> = vec![
        (b"{not json", 400, "bad request"),
        (b"{\"until\": \"map\"}", 422, "missing field `settings`"),
        (b"[1, 2]", 422, "bad request"),
    ];
    for (body, want, says) in cases {
        let (status, out) = pad.request("POST", "/api/plan", Some(body));
        let text = String::from_utf8_lossy(&out);
        assert_eq!(status, want, "{text}");
        let v: Value = serde_json::from_slice(&out).unwrap();
        assert!(v["error"].as_str().unwrap().contains(says), "{text}");
    }
    let (status, v) = pad.json(
        "POST",
        "/api/plan",
        &json!({ "settings": s, "pattern": null, "until": "execute" }),
    );
    assert_eq!(status, 422);
    assert!(
        v["error"].as_str().unwrap().contains("`until` must be"),
        "{v}"
    );
    let mut bad = drawing();
    bad["strokes"][0]["pressure"] = json!([0.5]);
    let (status, v) = pad.json(
        "POST",
        "/api/save",
        &json!({ "settings": s, "pattern": bad }),
    );
    assert_eq!(status, 422);
    assert!(
        v["error"]
            .as_str()
            .unwrap()
            .contains("stroke 0 has 3 points but 1 pressure values"),
        "{v}"
    );
    // Without a JSON content type (what a cross-site form can send).
    let (status, _) = request(
        &pad.addr,
        "POST",
        "/api/save",
        &[("Content-Type", "text/plain")],
        None,
    );
    assert_eq!(status, 415);
}

#[test]
fn a_request_for_another_host_is_refused() {
    let (_sb, pad) = pad();
    let (status, body) = request(
        &pad.addr,
        "GET",
        "/api/job",
        &[("Host", "evil.example:80")],
        None,
    );
    assert_eq!(status, 403);
    assert!(
        String::from_utf8_lossy(&body).contains("refused a request for host `evil.example:80`")
    );
}

#[test]
fn a_setting_the_job_refuses_is_shown_as_the_cli_words_it() {
    let (_sb, pad) = pad();
    let mut s = settings(&pad);
    s["size_mm"] = json!(-3.0);
    let (status, v) = pad.json(
        "POST",
        "/api/plan",
        &json!({ "settings": s, "pattern": null, "until": "map" }),
    );
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["ok"], false);
    let e = v["error"].as_str().unwrap();
    assert!(
        e.starts_with("error: ") && e.contains("size_mm") && e.contains("job.toml"),
        "{e}"
    );
}

#[test]
fn saved_job_runs_cached_up_to_map_with_the_keys_the_pad_showed() {
    let (sb, pad) = pad();
    let mut s = settings(&pad);
    s["size_mm"] = json!(33);
    s["anchor_mm"] = json!([-5.0, 38.0, 42.0]);
    let edit = json!({ "settings": s, "pattern": drawing() });
    let mut req = edit.clone();
    req["until"] = json!("map");
    let (status, preview) = pad.json("POST", "/api/plan", &req);
    assert_eq!(status, 200, "{preview}");
    assert_eq!(preview["ok"], true, "{preview}");
    let strokes = preview["map"]["strokes"].as_array().unwrap();
    assert_eq!(strokes.len(), 2);
    assert!(strokes[0]["length_error_pct"].is_number());
    let (status, saved) = pad.json("POST", "/api/save", &edit);
    assert_eq!(status, 200, "{saved}");
    assert_eq!(saved["pattern_file"], "job-pad.svg");
    let svg = std::fs::read_to_string(sb.path().join("job-pad.svg")).unwrap();
    assert!(svg.contains(r#"d="M 20 50 L 50 40 L 80 50""#), "{svg}");
    assert!(
        svg.contains(r#"data-robodraw-pressure="0.2 0.6 0.9""#),
        "{svg}"
    );
    let job = std::fs::read_to_string(sb.path().join("job.toml")).unwrap();
    assert!(job.contains("size_mm = 33"), "{job}");
    assert!(
        job.contains("anchor = { point_mm = [-5, 38, 42] }"),
        "{job}"
    );
    assert!(job.contains("file = \"job-pad.svg\""), "{job}");

    let out = Command::new(env!("CARGO_BIN_EXE_robodraw"))
        .arg("--cache")
        .arg(sb.cache())
        .args(["run", "--until", "map", "--json"])
        .arg(sb.path().join("job.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stages: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|v| v["type"] == "stage")
        .collect();
    assert_eq!(stages.len(), 5);
    for (run, shown) in stages.iter().zip(preview["stages"].as_array().unwrap()) {
        assert_eq!(run["status"], "cached", "{run}");
        assert_eq!(run["stage"], shown["stage"]);
        assert_eq!(run["key"], shown["key"], "the key the pad showed");
    }
    // The saved pattern reads back into the canvas with its pressure.
    let (_, info) = pad.json("GET", "/api/job", &Value::Null);
    assert_eq!(
        info["pattern"]["strokes"][0]["pressure"],
        json!([0.2, 0.6, 0.9])
    );
}

#[test]
fn two_tabs_saving_at_once_leave_a_whole_job() {
    let (sb, pad) = pad();
    let s = settings(&pad);
    let addr = pad.addr.clone();
    let tabs: Vec<_> = (0..6)
        .map(|i| {
            let mut s = s.clone();
            s["size_mm"] = json!(30 + i);
            let body = json!({ "settings": s, "pattern": drawing() }).to_string();
            let addr = addr.clone();
            std::thread::spawn(move || {
                request(&addr, "POST", "/api/save", &[], Some(body.as_bytes()))
            })
        })
        .collect();
    for t in tabs {
        let (status, body) = t.join().unwrap();
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    }
    let text = std::fs::read_to_string(sb.path().join("job.toml")).unwrap();
    let job: toml::Value = toml::from_str(&text).unwrap();
    let size = job["placement"]["size_mm"].as_integer().unwrap();
    assert!((30..36).contains(&size), "{text}");
    assert_eq!(text.matches("size_mm").count(), 1, "{text}");
    let stray: Vec<_> = std::fs::read_dir(sb.path())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}

#[test]
fn importing_a_pattern_reads_it_as_robodraw_does() {
    let (_sb, pad) = pad();
    let smiley = std::fs::read_to_string(common::repo().join("examples/smiley.svg")).unwrap();
    let (status, p) = pad.json(
        "POST",
        "/api/import",
        &json!({ "name": "smiley.svg", "text": smiley }),
    );
    assert_eq!(status, 200, "{p}");
    assert_eq!(p["page_mm"], json!([60.0, 60.0]));
    assert_eq!(p["strokes"].as_array().unwrap().len(), 4);
    let (status, v) = pad.json(
        "POST",
        "/api/import",
        &json!({ "name": "broken.svg", "text": "<svg><text>hi</text></svg>" }),
    );
    assert_eq!(status, 422);
    assert!(
        v["error"]
            .as_str()
            .unwrap()
            .starts_with("error: broken.svg:"),
        "{v}"
    );
}
