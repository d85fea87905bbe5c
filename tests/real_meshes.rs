//! The whole pipeline on the real meshes in `ROBODRAW_EXTRA_MESHES` (the
//! Stanford bunny, spot, fandisk): every stage runs through `check`, no
//! chart has a flipped triangle, and the chart holding the pattern flattens
//! with an area-weighted mean σ1/σ2 ≤ 1.05 (issue 3's quality bar).

mod common;

use std::f64::consts::FRAC_1_SQRT_2;
use std::path::PathBuf;

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::RunOptions;
use robodraw::stages::PIPELINE;
use robodraw_chart::{Atlas, Charts, FlattenMethod, MethodDistortion, SurfaceStrokes};

/// One real mesh and where the smiley goes on it.
struct Case {
    file: &'static str,
    units: &'static str,
    /// Anchor in the object frame, mm: a flank or flat face.
    anchor: [f64; 3],
    /// Pattern width, mm.
    size: f64,
    /// Object pose in the base frame (position mm, quaternion wxyz), chosen
    /// so the drawn face looks up at the pen about 550–650 mm in front.
    position: [f64; 3],
    quaternion: [f64; 4],
}

const MESHES: [Case; 3] = [
    // The bunny's back (its +y) turned up by Rx(90°).
    Case {
        file: "stanford-bunny.obj",
        units: "m",
        anchor: [-25.3, 126.2, 11.5],
        size: 30.0,
        position: [650.0, -150.0, 24.0],
        quaternion: [FRAC_1_SQRT_2, FRAC_1_SQRT_2, 0.0, 0.0],
    },
    // spot's +x flank turned up by Ry(−90°).
    Case {
        file: "spot.obj",
        units: "m",
        anchor: [385.9, -118.0, 208.0],
        size: 100.0,
        position: [758.0, 118.0, -236.0],
        quaternion: [FRAC_1_SQRT_2, 0.0, -FRAC_1_SQRT_2, 0.0],
    },
    Case {
        file: "fandisk.obj",
        units: "cm",
        anchor: [31.4, 154.5, 0.0],
        size: 12.0,
        position: [518.6, -154.5, 50.0],
        quaternion: [1.0, 0.0, 0.0, 0.0],
    },
];

fn extra_meshes(test: &str) -> Option<PathBuf> {
    match std::env::var_os("ROBODRAW_EXTRA_MESHES") {
        Some(d) => Some(PathBuf::from(d)),
        None => {
            eprintln!("skipped: {test}: ROBODRAW_EXTRA_MESHES is unset");
            None
        }
    }
}

#[test]
fn every_real_mesh_runs_through_check_without_folds_and_with_a_conformal_anchor_chart() {
    let Some(dir) = extra_meshes(
        "every_real_mesh_runs_through_check_without_folds_and_with_a_conformal_anchor_chart",
    ) else {
        return;
    };
    for case in MESHES {
        let Case {
            file, units, size, ..
        } = case;
        let ([x, y, z], [px, py, pz], [qw, qx, qy, qz]) =
            (case.anchor, case.position, case.quaternion);
        let sb = common::Sandbox::new();
        let text = format!(
            "[object]\nmesh = \"{}\"\nunits = \"{units}\"\n[pattern]\nfile = \"{}\"\n[placement]\nanchor = {{ point_mm = [{x}, {y}, {z}] }}\nsize_mm = {size}\n[pose.fixed]\nposition_mm = [{px}, {py}, {pz}]\nquaternion = [{qw}, {qx}, {qy}, {qz}]\n",
            dir.join(file).display(),
            common::repo().join("examples/smiley.svg").display()
        );
        let job = JobFile::load(&sb.write("job.toml", &text)).unwrap_or_else(|d| panic!("{d}"));
        let cache = Cache::create(&sb.cache()).unwrap();
        let opts = RunOptions::default();
        let out = PIPELINE.run(&job, &cache, &opts, &mut |_| {}).unwrap();
        if let Some(r) = out.reports.iter().find(|r| r.error.is_some()) {
            panic!(
                "{file}: stage {} failed: {}",
                r.stage,
                r.error.as_ref().unwrap()
            );
        }
        let charts = out.artifacts.get::<Charts>("segment").unwrap();
        let atlas = out.artifacts.get::<Atlas>("flatten").unwrap();
        let surface = out.artifacts.get::<SurfaceStrokes>("map").unwrap();
        let flipped: u32 = atlas.charts.iter().map(|c| c.metrics.flipped).sum();
        assert_eq!(flipped, 0, "{file}: flipped triangles in the atlas");
        let anchor_chart = &atlas.charts[surface.chart as usize];
        assert_eq!(
            Some(anchor_chart.source_chart),
            charts.anchor_chart,
            "{file}: the pattern is on the anchor's chart"
        );
        // Issue 3's bar is on the conformal map; the chart draws with ARAP's
        // (the default), which trades some of it for lengths.
        let lscm = match anchor_chart.method {
            FlattenMethod::Lscm => &anchor_chart.metrics,
            FlattenMethod::Arap => &anchor_chart.alternative.as_ref().unwrap().metrics,
        };
        assert!(
            lscm.qc_mean <= 1.05,
            "{file}: area-weighted mean σ1/σ2 of the anchor chart's LSCM is {:.4}",
            lscm.qc_mean
        );
        assert_eq!(
            anchor_chart.method,
            FlattenMethod::Arap,
            "{file}: {:?}",
            anchor_chart.arap
        );
        let plan = out
            .artifacts
            .get::<robodraw_check::JointPlan>("check")
            .unwrap();
        assert!(!plan.joints.is_empty(), "{file}: a joint plan");
        let points: usize = surface.strokes.iter().map(|s| s.points.len()).sum();
        assert!(points > 100, "{file}: {points} points mapped");
        // the simulated cell draws it (hybrid with optical tracking, the
        // default): the ink lands on the plan with the force held
        let exec = out
            .artifacts
            .get::<robodraw_execute::Execution>("execute")
            .unwrap();
        let m = &exec.metrics;
        assert!(
            m.ink.coverage >= 0.99,
            "{file}: ink coverage {}",
            m.ink.coverage
        );
        assert!(
            m.ink.deviation_mm.p95 <= 0.5,
            "{file}: ink p95 {} mm",
            m.ink.deviation_mm.p95
        );
        assert!(
            m.force.rms_error_n <= 0.3,
            "{file}: force RMS error {} N",
            m.force.rms_error_n
        );
        eprintln!(
            "{file}: {} charts, anchor chart {} faces, σ1/σ2 {:.4}, {points} points; drawn with ink p95 {:.2} mm, coverage {:.3}, force RMS error {:.2} N, peak {:.2} N",
            atlas.charts.len(),
            anchor_chart.faces.len(),
            anchor_chart.metrics.qc_mean,
            m.ink.deviation_mm.p95,
            m.ink.coverage,
            m.force.rms_error_n,
            m.force.max_n
        );
    }
}

/// The pattern through `map` on one real mesh with `placement` (TOML keys of
/// `[placement]`), or the stage's error.
fn map_on(
    dir: &std::path::Path,
    case: &Case,
    pattern: &str,
    placement: &str,
) -> Result<SurfaceStrokes, String> {
    let sb = common::Sandbox::new();
    let text = format!(
        "[object]\nmesh = \"{}\"\nunits = \"{}\"\n[pattern]\nfile = \"{}\"\n[placement]\n{placement}\n",
        dir.join(case.file).display(),
        case.units,
        common::repo().join("examples").join(pattern).display()
    );
    let job = JobFile::load(&sb.write("job.toml", &text)).unwrap_or_else(|d| panic!("{d}"));
    let cache = Cache::create(&sb.cache()).unwrap();
    let opts = RunOptions {
        until: Some("map"),
        ..RunOptions::default()
    };
    let out = PIPELINE.run(&job, &cache, &opts, &mut |_| {}).unwrap();
    if let Some(r) = out.reports.iter().find(|r| r.error.is_some()) {
        return Err(format!("{}: {}", r.stage, r.error.as_ref().unwrap()));
    }
    Ok((*out.artifacts.get::<SurfaceStrokes>("map").unwrap()).clone())
}

/// Issue 11's target for length-true flattening, on the shared meshes'
/// placements — the anchored ones above and the default one (no anchor, no
/// size: the γ fit on the largest chart, clipped where the box fit leaves
/// the chart) — with the smiley and the text pattern: wherever a stroke
/// comes out more than 5 % off its drawn length under LSCM, ARAP's error
/// is at most half of it. Angles: on every placement the worst corner-angle
/// error under ARAP is within 5°, or — where even the conformal map, which
/// is the best there is for angles, bends a corner by more — no worse than
/// LSCM's (spot's default placement, a smiley as large as the chart, 557 mm:
/// 8.5° LSCM, 7.4° ARAP at one corner where a stroke crosses a fold of the
/// coarse mesh). The 99th percentile over every corner is within 5° on
/// every placement (issue 11). Prints the table the README quotes.
#[test]
fn arap_halves_the_length_error_where_lscm_exceeds_5_percent() {
    let Some(dir) = extra_meshes("arap_halves_the_length_error_where_lscm_exceeds_5_percent")
    else {
        return;
    };
    let mut angles = Vec::new();
    let mut judged = 0;
    for case in &MESHES {
        let [x, y, z] = case.anchor;
        let anchored = format!(
            "anchor = {{ point_mm = [{x}, {y}, {z}] }}\nsize_mm = {}",
            case.size
        );
        for (name, placement) in [("anchored", anchored.as_str()), ("default", "clip = true")] {
            for pattern in ["smiley.svg", "text.svg"] {
                let surface = match map_on(&dir, case, pattern, placement) {
                    Ok(s) => s,
                    Err(e) => {
                        eprintln!("{} {name} {pattern}: not mapped: {e}", case.file);
                        continue;
                    }
                };
                assert_eq!(surface.method, FlattenMethod::Arap);
                let pct = |d: Option<MethodDistortion>| d.map(|d| d.length_error_pct);
                let (mut worst_l, mut worst_a) = (0.0f64, 0.0f64);
                for (i, d) in surface.distortion.iter().enumerate() {
                    let (Some(l), Some(a)) = (d.lscm, d.arap) else {
                        continue;
                    };
                    angles.push(a.max_corner_angle_error_deg);
                    worst_l = worst_l.max(l.length_error_pct.abs());
                    worst_a = worst_a.max(a.length_error_pct.abs());
                    if l.length_error_pct.abs() > 5.0 {
                        judged += 1;
                        assert!(
                            a.length_error_pct.abs() <= 0.5 * l.length_error_pct.abs(),
                            "{} {name} {pattern} stroke {i}: LSCM {:?} %, ARAP {:?} %",
                            case.file,
                            pct(d.lscm),
                            pct(d.arap)
                        );
                    }
                }
                let corner =
                    |pick: fn(&robodraw_chart::StrokeDistortion) -> Option<MethodDistortion>| {
                        surface
                            .distortion
                            .iter()
                            .filter_map(pick)
                            .map(|d| d.max_corner_angle_error_deg)
                            .fold(0.0, f64::max)
                    };
                let (corner_l, corner_a) = (corner(|d| d.lscm), corner(|d| d.arap));
                // Issue 11: the p99 over every corner of all strokes.
                let p99 = surface.corner_angle_error_p99;
                let deg = |d: Option<f64>| d.map_or("—".into(), |d| format!("{d:.2}°"));
                eprintln!(
                    "{} {name} {pattern}: {} strokes, worst |length error| LSCM {worst_l:.1} %, ARAP {worst_a:.1} %; worst corner LSCM {corner_l:.1}°, ARAP {corner_a:.1}°; corner p99 over every corner LSCM {}, ARAP {}",
                    case.file,
                    surface.distortion.len(),
                    deg(p99.lscm),
                    deg(p99.arap),
                );
                // The chart's own method (ARAP) always has one; LSCM may not
                // fit where ARAP does.
                let p99_a = p99.arap.expect("the chart's own method has a p99");
                // Issue 11's angle target, over every corner: ≤ 5°. (Before
                // map kept pattern.spacing_mm on the surface, spot's smiley,
                // drawn 2–10× its page size, had its points 2–10 mm apart
                // and its p99 at 5.1°; now 0.5–1.1°.)
                assert!(
                    p99_a <= 5.0,
                    "{} {name} {pattern}: corner p99 under ARAP {p99_a:.2}° > 5°",
                    case.file
                );
                assert!(
                    p99_a <= corner_a + 1e-12 && p99.lscm.is_none_or(|p| p <= corner_l + 1e-12),
                    "{} {name} {pattern}: a percentile above the worst corner: {p99:?}",
                    case.file
                );
                assert!(
                    corner_a <= corner_l.max(5.0),
                    "{} {name} {pattern}: worst corner ARAP {corner_a:.2}°, LSCM {corner_l:.2}°",
                    case.file
                );
            }
        }
    }
    angles.sort_by(f64::total_cmp);
    assert!(!angles.is_empty(), "some placement mapped");
    let p99 = angles[((angles.len() as f64 * 0.99).ceil() as usize).min(angles.len()) - 1];
    eprintln!(
        "{} strokes over 5 % under LSCM; ARAP worst corner-angle error p99 {p99:.2}° over {} strokes",
        judged,
        angles.len()
    );
}

/// The bunny job with the thesis pen (`path.pen_length_mm = 150`) and the
/// smiley at `anchor` (object frame, mm).
fn bunny_with_the_thesis_pen(
    sb: &common::Sandbox,
    meshes: &std::path::Path,
    anchor: [f64; 3],
) -> PathBuf {
    let smiley = common::repo().join("examples/smiley.svg");
    sb.write(
        "bunny.toml",
        &format!(
            "[object]\nmesh = {:?}\nunits = \"m\"\n[pattern]\nfile = {:?}\n\
             [placement]\nanchor = {{ point_mm = {anchor:?} }}\nsize_mm = 30\n\
             [path]\npen_length_mm = 150\n\
             [pose.fixed]\nposition_mm = [650, -150, 24]\n\
             quaternion = [0.7071067811865476, 0.7071067811865476, 0, 0]\n",
            meshes.join("stanford-bunny.obj"),
            smiley,
        ),
    )
}

/// Issue 13 item 2 on a real mesh: with the whole 150 mm pen checked, the
/// smiley lower on the bunny's back is planned, and at the place the other
/// tests use — where the pen, standing on the surface normal while the face
/// circle is drawn, goes through an ear — the stroke is refused by name
/// with the pen's depth in the mesh, instead of a plan that breaks the pen.
#[test]
fn the_thesis_pen_clears_the_bunny_or_the_stroke_it_would_hit_is_named() {
    let Some(meshes) =
        extra_meshes("the_thesis_pen_clears_the_bunny_or_the_stroke_it_would_hit_is_named")
    else {
        return;
    };
    let sb = common::Sandbox::new();
    let clear = bunny_with_the_thesis_pen(&sb, &meshes, [-0.50, 116.95, 40.03]);
    let out = sb.robodraw(&[
        "run",
        clear.to_str().unwrap(),
        "--until",
        "spline",
        "--json",
    ]);
    common::assert_code(&out, 0);
    let hit = bunny_with_the_thesis_pen(&sb, &meshes, [-25.3, 126.2, 11.5]);
    let out = sb.robodraw(&["run", hit.to_str().unwrap(), "--until", "spline", "--json"]);
    common::assert_code(&out, 1);
    let err = common::stderr(&out);
    assert!(
        err.contains("stage `spline` failed")
            && err.contains("while stroke 0 is drawn the pen's body")
            && err.contains("comes within -")
            && err.contains("path.pen_length_mm"),
        "{err}"
    );
}
