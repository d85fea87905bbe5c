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
        let opts = RunOptions {
            until: None,
            force: &[],
            lock_timeout: Duration::from_secs(60),
            observer: None,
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
