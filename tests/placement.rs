//! Issue 11: a placement that always lands, and hints when it does not fit.
//!
//! - With no anchor and no size, every generated example mesh
//!   (`examples/rabbit.obj`, `examples/whiteboard.obj`, written by
//!   `robodraw_mesh::examples`) and every mesh in `ROBODRAW_EXTRA_MESHES`
//!   maps every example pattern and an unseen multi-stroke SVG.
//! - An anchor with a size that does not fit is refused naming the largest
//!   size that fits there and the nearest anchor where the size fits;
//!   `placement.fit = "shrink"` draws it smaller with a warning.

mod common;

use std::path::PathBuf;
use std::time::Duration;

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::RunOptions;
use robodraw::stages::PIPELINE;
use robodraw_chart::{FitRule, SurfaceStrokes};

/// A pattern no test was tuned on: five separate strokes (a star, a wave,
/// a circle, a spiral and a dot-like short dash), 70 × 45 mm.
const UNSEEN_SVG: &str = r#"<svg xmlns="http://www.w3.org/2000/svg" width="70mm" height="45mm" viewBox="0 0 70 45">
  <g fill="none" stroke="black" stroke-width="0.4">
    <path id="star" d="M 12 2 L 15 10 L 23 10 L 17 15 L 19 23 L 12 18 L 5 23 L 7 15 L 1 10 L 9 10 Z"/>
    <path id="wave" d="M 28 10 C 33 0 38 20 43 10 S 53 20 58 10 S 66 4 69 8"/>
    <circle id="ring" cx="14" cy="36" r="8"/>
    <path id="spiral" d="M 45 34 C 45 31 50 31 50 34 C 50 39 41 39 41 34 C 41 27 54 27 54 34 C 54 42 37 42 37 34"/>
    <path id="dash" d="M 62 40 L 64 41"/>
  </g>
</svg>
"#;

/// The meshes: the generated examples, then the real ones when present.
fn meshes() -> Vec<(PathBuf, &'static str)> {
    let ex = common::repo().join("examples");
    let mut out = vec![
        (ex.join("rabbit.obj"), "mm"),
        (ex.join("whiteboard.obj"), "mm"),
    ];
    match std::env::var_os("ROBODRAW_EXTRA_MESHES") {
        Some(d) => {
            let d = PathBuf::from(d);
            out.push((d.join("stanford-bunny.obj"), "m"));
            out.push((d.join("spot.obj"), "m"));
            out.push((d.join("fandisk.obj"), "cm"));
        }
        None => eprintln!(
            "skipped: every_mesh_maps_every_pattern_with_no_anchor_and_no_size on the real meshes: \
             ROBODRAW_EXTRA_MESHES is unset (the generated meshes still run)"
        ),
    }
    out
}

fn run_until_map(job: &std::path::Path, cache: &std::path::Path) -> SurfaceStrokes {
    let job = JobFile::load(job).unwrap_or_else(|d| panic!("{d}"));
    let cache = Cache::create(cache).unwrap();
    let opts = RunOptions {
        until: Some("map"),
        force: &[],
        lock_timeout: Duration::from_secs(60),
        observer: None,
        stop: None,
    };
    let out = PIPELINE.run(&job, &cache, &opts, &mut |_| {}).unwrap();
    if let Some(r) = out.reports.iter().find(|r| r.error.is_some()) {
        panic!("stage {} failed: {}", r.stage, r.error.as_ref().unwrap());
    }
    out.artifacts
        .get::<SurfaceStrokes>("map")
        .unwrap()
        .as_ref()
        .clone()
}

#[test]
fn every_mesh_maps_every_pattern_with_no_anchor_and_no_size() {
    let sb = common::Sandbox::new();
    let unseen = sb.write("unseen.svg", UNSEEN_SVG);
    let ex = common::repo().join("examples");
    let patterns = [
        ex.join("smiley.svg"),
        ex.join("text.svg"),
        ex.join("strokes.json"),
        unseen,
    ];
    for (mesh, units) in meshes() {
        for pattern in &patterns {
            let text = format!(
                "[object]\nmesh = \"{}\"\nunits = \"{units}\"\n[pattern]\nfile = \"{}\"\n",
                mesh.display(),
                pattern.display()
            );
            let job = sb.write("job.toml", &text);
            let name = format!(
                "{} × {}",
                mesh.file_name().unwrap().to_string_lossy(),
                pattern.file_name().unwrap().to_string_lossy()
            );
            let s = std::panic::catch_unwind(|| run_until_map(&job, &sb.cache()))
                .unwrap_or_else(|_| panic!("{name}: map failed (see above)"));
            assert_eq!(s.fit.rule, FitRule::Largest, "{name}");
            assert!(
                s.fit.of_gamma_fit > 0.0 && s.fit.of_gamma_fit <= 1.0 + 1e-12,
                "{name}: {:?}",
                s.fit
            );
            assert!(s.fit.margin > 0.0, "{name}: the margin is kept");
            let points: usize = s.strokes.iter().map(|st| st.points.len()).sum();
            assert!(points > 10, "{name}: {points} points");
            eprintln!(
                "{name}: chart {}, {:.1} mm wide, {:.2} of the γ fit, {} strokes",
                s.chart,
                s.fit.width * 1e3,
                s.fit.of_gamma_fit,
                s.strokes.len()
            );
        }
    }
}

/// The rabbit job with `placement` (anchor on the flank).
fn rabbit_with(sb: &common::Sandbox, placement: &str) -> PathBuf {
    sb.rabbit_job(&format!(
        "[placement]\nanchor = {{ point_mm = [-5, 38, 40] }}\nup = [0, 0, 1]\n{placement}"
    ))
}

#[test]
fn a_size_that_does_not_fit_at_the_anchor_names_the_largest_and_the_nearest_anchor() {
    let sb = common::Sandbox::new();
    let job = rabbit_with(&sb, "size_mm = 200\n");
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "map"]);
    common::assert_code(&out, 1);
    let err = common::stderr(&out);
    assert!(
        err.contains("at placement.size_mm = 200.0 pattern stroke"),
        "{err}"
    );
    assert!(
        err.contains("the largest size that fits at this anchor (with the 2 % margin) is placement.size_mm = "),
        "{err}"
    );
    // The size named fits: a job with it runs.
    let largest: f64 = err
        .split("is placement.size_mm = ")
        .nth(1)
        .and_then(|s| s.split(|c: char| !(c.is_ascii_digit() || c == '.')).next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no size in {err}"));
    assert!(largest > 10.0 && largest < 200.0, "{largest}");
    let ok = rabbit_with(&sb, &format!("size_mm = {largest}\n"));
    let out = sb.robodraw(&["run", ok.to_str().unwrap(), "--until", "map"]);
    common::assert_code(&out, 0);
    // 200 mm is larger than the rabbit's any chart: no anchor fits it.
    assert!(err.contains("it fits nowhere on this chart"), "{err}");
    // A size that fits elsewhere on the chart gets the nearest anchor, and
    // that anchor works. The chart is the one segment cut around this
    // anchor for this size's footprint rung; a job at the hinted anchor has
    // its chart cut around that one instead, so map confirms the hint by
    // cutting it so (issue 11: unconfirmed, the hints at 110–125 mm here
    // failed). At 105 and 115 mm the hint holds; at 125 mm no anchor near
    // this one does, and the message says so instead of naming one.
    let at = "[-28.725, 29.237, 59.244]";
    let job_at = |anchor: &str, size: f64| {
        sb.rabbit_job(&format!(
            "[placement]\nanchor = {{ point_mm = {anchor} }}\nup = [0, 0, 1]\nsize_mm = {size}\n"
        ))
    };
    let mut largest = 0.0;
    for (size, hinted) in [(105.0, true), (115.0, true), (125.0, false)] {
        let out = sb.robodraw(&["run", job_at(at, size).to_str().unwrap(), "--until", "map"]);
        common::assert_code(&out, 1);
        let err = common::stderr(&out);
        assert!(
            err.contains(&format!("at placement.size_mm = {size:.1} pattern stroke")),
            "{err}"
        );
        largest = err
            .split("is placement.size_mm = ")
            .nth(1)
            .and_then(|s| s.split(|c: char| !(c.is_ascii_digit() || c == '.')).next())
            .and_then(|s| s.trim_end_matches('.').parse().ok())
            .unwrap_or_else(|| panic!("no largest size in {err}"));
        assert!(largest > 10.0 && largest < size, "{largest}");
        assert!(err.contains("placement.fit = \"shrink\""), "{err}");
        let anchor = err
            .split("it fits with the anchor at point_mm = ")
            .nth(1)
            .and_then(|s| s.split(']').next());
        assert_eq!(anchor.is_some(), hinted, "{size} mm: {err}");
        match anchor {
            Some(anchor) => {
                assert!(err.contains("mm away)"), "{err}");
                let moved = job_at(&format!("{anchor}]"), size);
                let out = sb.robodraw(&["run", moved.to_str().unwrap(), "--until", "map"]);
                common::assert_code(&out, 0);
            }
            None => assert!(
                err.contains("it fits near this anchor only on this chart, not on the chart segment cuts around the nearest such anchor"),
                "{err}"
            ),
        }
    }
    // The largest size named fits at the first anchor.
    let out = sb.robodraw(&[
        "run",
        job_at(at, largest).to_str().unwrap(),
        "--until",
        "map",
    ]);
    common::assert_code(&out, 0);
}

#[test]
fn fit_shrink_draws_the_largest_that_fits_with_a_warning() {
    let sb = common::Sandbox::new();
    let job = rabbit_with(&sb, "size_mm = 200\nfit = \"shrink\"\n");
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "map"]);
    common::assert_code(&out, 0);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        common::stderr(&out)
    );
    assert!(
        text.contains("warning: placement.size_mm = 200.0 does not fit; shrunk to "),
        "{text}"
    );
    // Without an anchor, a size that fits nowhere is refused with the
    // largest that fits anywhere, or shrunk to it.
    let job = sb.rabbit_job("[placement]\nsize_mm = 500\n");
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "map"]);
    common::assert_code(&out, 1);
    let err = common::stderr(&out);
    assert!(
        err.contains(
            "placement.size_mm = 500.0 fits on no chart: the largest size that fits anywhere"
        ),
        "{err}"
    );
    let job = sb.rabbit_job("[placement]\nsize_mm = 500\nfit = \"shrink\"\n");
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "map"]);
    common::assert_code(&out, 0);
    // A bad fit or margin is a job error (exit 2) naming the key.
    let job = sb.rabbit_job("[placement]\nfit = \"squeeze\"\n");
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    common::assert_code(&out, 2);
    let job = sb.rabbit_job("[placement]\nmargin = 0.7\n");
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    common::assert_code(&out, 2);
    assert!(
        common::stderr(&out).contains("margin must be in [0, 0.5)"),
        "{}",
        common::stderr(&out)
    );
}
