//! The whole pipeline on the real meshes in `ROBODRAW_EXTRA_MESHES` (the
//! Stanford bunny, spot, fandisk): every stage runs through `check`, no
//! chart has a flipped triangle, and the chart holding the pattern flattens
//! with an area-weighted mean σ1/σ2 ≤ 1.05 (issue 3's quality bar).

mod common;

use std::f64::consts::FRAC_1_SQRT_2;
use std::path::PathBuf;
use std::time::Duration;

use robodraw::cache::Cache;
use robodraw::job::JobFile;
use robodraw::pipeline::RunOptions;
use robodraw::stages::PIPELINE;
use robodraw_chart::{Atlas, Charts, SurfaceStrokes};

/// `(file, units, anchor in mm in the object frame, pattern width in mm,
/// object pose in the base frame: position mm, quaternion wxyz)`: anchors on
/// a flank or a flat face of each object, posed so that face looks up at
/// the pen about 550 mm in front of the robot.
const MESHES: [(&str, &str, [f64; 3], f64, [f64; 3], [f64; 4]); 3] = [
    // The bunny's back (its +y) turned up by Rx(90°).
    (
        "stanford-bunny.obj",
        "m",
        [-25.3, 126.2, 11.5],
        30.0,
        [650.0, -150.0, 24.0],
        [FRAC_1_SQRT_2, FRAC_1_SQRT_2, 0.0, 0.0],
    ),
    // spot's +x flank turned up by Ry(−90°).
    (
        "spot.obj",
        "m",
        [385.9, -118.0, 208.0],
        100.0,
        [758.0, 118.0, -236.0],
        [FRAC_1_SQRT_2, 0.0, -FRAC_1_SQRT_2, 0.0],
    ),
    (
        "fandisk.obj",
        "cm",
        [31.4, 154.5, 0.0],
        12.0,
        [518.6, -154.5, 50.0],
        [1.0, 0.0, 0.0, 0.0],
    ),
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
    for (file, units, [x, y, z], size, [px, py, pz], [qw, qx, qy, qz]) in MESHES {
        let sb = common::Sandbox::new();
        let text = format!(
            "[object]\nmesh = \"{}\"\nunits = \"{units}\"\n[pattern]\nfile = \"{}\"\n[placement]\nanchor = {{ point_mm = [{x}, {y}, {z}] }}\nsize_mm = {size}\n[pose.fixed]\nposition_mm = [{px}, {py}, {pz}]\nquaternion = [{qw}, {qx}, {qy}, {qz}]\n",
            dir.join(file).display(),
            common::repo().join("examples/smiley.svg").display()
        );
        let job = JobFile::load(&sb.write("job.toml", &text)).unwrap_or_else(|d| panic!("{d}"));
        let cache = Cache::create(&sb.cache()).unwrap();
        let opts = RunOptions {
            until: None,
            force: &[],
            lock_timeout: Duration::from_secs(60),
        };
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
        assert!(
            anchor_chart.metrics.qc_mean <= 1.05,
            "{file}: area-weighted mean σ1/σ2 of the anchor chart is {:.4}",
            anchor_chart.metrics.qc_mean
        );
        let plan = out
            .artifacts
            .get::<robodraw_check::JointPlan>("check")
            .unwrap();
        assert!(!plan.joints.is_empty(), "{file}: a joint plan");
        let points: usize = surface.strokes.iter().map(|s| s.points.len()).sum();
        assert!(points > 100, "{file}: {points} points mapped");
        eprintln!(
            "{file}: {} charts, anchor chart {} faces, σ1/σ2 {:.4}, {points} points",
            atlas.charts.len(),
            anchor_chart.faces.len(),
            anchor_chart.metrics.qc_mean
        );
    }
}
