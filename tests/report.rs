//! `report.html` through the CLI: `export --stage execute` of one job
//! writes a self-contained page with every figure; several jobs give each
//! its folder and one comparison page with the runs side by side.

mod common;

use common::*;
use robodraw_execute::report::figure_ids;

/// Every figure present with `runs` plots side by side, and nothing loaded
/// from elsewhere.
fn assert_report(html: &str, runs: usize) {
    assert!(html.starts_with("<!DOCTYPE html>"));
    for id in figure_ids() {
        let at = html
            .find(&format!("<figure id=\"{id}\">"))
            .unwrap_or_else(|| panic!("{id} missing"));
        let end = at + html[at..].find("</figure>").expect("closed");
        let fig = &html[at..end];
        assert_eq!(fig.matches("<svg").count(), runs, "{id}");
        assert!(fig.contains("<polyline"), "{id} has no line");
    }
    assert!(html.contains("<table id=\"metrics\">"));
    for bad in [
        "src=\"http",
        "href=\"http",
        "src='http",
        "<script",
        "@import",
        "url(",
    ] {
        assert!(!html.contains(bad), "not self-contained: {bad}");
    }
    assert!(!html.contains("<img") && !html.contains("<link"));
}

#[test]
fn the_execute_export_writes_a_self_contained_report_with_every_figure() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out_dir = sb.path().join("out");
    let out = sb.export(&job, "execute", &out_dir, &[]);
    assert_code(&out, 0);
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert_report(&html, 1);
    assert!(
        html.contains("<th>job</th>"),
        "the run is named after its job file"
    );
    assert!(html.contains("hybrid_optical"));
}

#[test]
fn several_jobs_export_into_their_folders_and_compare_side_by_side() {
    let sb = Sandbox::new();
    let base = std::fs::read_to_string(sb.rabbit_job("")).unwrap();
    let optical = sb.write("rabbit.toml", &base);
    let motion = sb.write(
        "rabbit_motion.toml",
        &format!("{base}\n[execute]\nmode = \"motion\"\n"),
    );
    let out_dir = sb.path().join("cmp");
    let out = sb.robodraw(&[
        "export",
        optical.to_str().unwrap(),
        motion.to_str().unwrap(),
        "--stage",
        "execute",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_code(&out, 0);
    for name in ["rabbit", "rabbit_motion"] {
        assert!(out_dir.join(name).join("metrics.json").is_file(), "{name}");
        assert!(out_dir.join(name).join("report.html").is_file(), "{name}");
    }
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert_report(&html, 2);
    assert!(html.contains("<th>rabbit</th><th>rabbit_motion</th>"));
    assert!(html.contains("repeat(2, 1fr)"));
}

#[test]
fn several_jobs_for_another_stage_are_a_usage_error() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out = sb.robodraw(&[
        "export",
        job.to_str().unwrap(),
        job.to_str().unwrap(),
        "--stage",
        "check",
        "--out",
        sb.path().join("o").to_str().unwrap(),
    ]);
    assert_code(&out, 2);
    assert!(stderr(&out).contains("--stage execute"), "{}", stderr(&out));
}
