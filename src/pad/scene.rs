//! What the page draws, made from a run's artifacts: the object mesh, the
//! pattern mapped onto it with `map`'s distortion figures, the planned pen
//! path (drawing and lifts apart), `check`'s verdict, and `execute`'s ink
//! trace and metrics. Everything is in the object frame in millimetres
//! (the unit of `placement.anchor.point_mm`), rounded to 1 µm so the
//! JSON stays small; stage statuses and failures are worded as
//! `robodraw run` words them.

use serde_json::{Value, json};

use robodraw::pipeline::{RunOutcome, StageReport, Status};
use robodraw_chart::SurfaceStrokes;
use robodraw_execute::Execution;
use robodraw_mesh::MeshArtifact;
use robodraw_path::TimedPath;

/// Pen path samples per second of plan time (the page draws polylines; 50
/// per second follows the curves of a 20 mm/s stroke to 0.4 mm).
const PATH_RATE_HZ: f64 = 50.0;

/// The mesh as flat arrays for a WebGL buffer: positions (mm) and faces.
pub fn mesh(m: &MeshArtifact) -> Value {
    let positions: Vec<f64> = m.mesh.positions.iter().flat_map(|p| p.map(mm)).collect();
    let faces: Vec<u32> = m.mesh.faces.iter().flatten().copied().collect();
    json!({ "positions_mm": positions, "faces": faces })
}

/// The page's view of a run: per stage status, then what each artifact
/// that is there shows.
pub fn outcome(out: &RunOutcome) -> Value {
    let stages: Vec<Value> = out.reports.iter().map(stage).collect();
    let error = out
        .reports
        .iter()
        .find_map(|r| r.error.as_ref().map(|e| failure(r.stage, e)));
    let mut v = json!({ "ok": out.ok(), "stages": stages, "error": error, "stopped": out.stopped });
    let a = &out.artifacts;
    if let Ok(m) = a.get::<SurfaceStrokes>("map") {
        v["map"] = mapped(&m);
    }
    if let Ok(t) = a.get::<TimedPath>("timing") {
        v["path"] = pen_path(&t);
    }
    if let Some(r) = out.reports.iter().find(|r| r.stage == "check") {
        v["check"] = verdict(r);
    }
    if let Ok(e) = a.get::<Execution>("execute") {
        v["execute"] = execution(&e);
    }
    v
}

/// A failure as `robodraw run` prints it.
pub fn failure(stage: &str, e: &robodraw::pipeline::StageError) -> String {
    robodraw::diag::printable(&format!("error: stage `{stage}` failed: {e}"))
}

fn stage(r: &StageReport) -> Value {
    json!({
        "stage": r.stage,
        "status": r.status.as_str(),
        "key": r.key.to_hex(),
        "seconds": r.seconds,
        "reason": r.reason.as_ref().map(|x| x.to_string()),
        "notes": r.notes,
        "error": r.error.as_ref().map(|e| failure(r.stage, e)),
    })
}

fn mapped(m: &SurfaceStrokes) -> Value {
    let strokes: Vec<Value> = m
        .strokes
        .iter()
        .map(|s| {
            json!({
                "pattern_stroke": s.pattern_stroke,
                "points_mm": s.points.iter().map(|p| p.position.map(mm)).collect::<Vec<_>>(),
                "length_error_pct": round3((s.length_ratio - 1.0) * 100.0),
                "max_corner_angle_error_deg": round3(s.max_corner_angle_error_deg),
            })
        })
        .collect();
    json!({ "chart": m.chart, "strokes": strokes })
}

/// The timed pen path sampled per segment: drawing segments in `draw`,
/// everything with the pen up (approach, transitions, retreat) in `lift`.
fn pen_path(t: &TimedPath) -> Value {
    let mut draw = Vec::new();
    let mut lift = Vec::new();
    let mut sampler = t.timeline.sampler();
    for seg in &t.segments {
        let n = (((seg.t_end - seg.t_start) * PATH_RATE_HZ).ceil() as usize).clamp(1, 100_000);
        let line: Vec<[f64; 3]> = (0..=n)
            .map(|i| {
                let time = seg.t_start + (seg.t_end - seg.t_start) * i as f64 / n as f64;
                sampler.sample(time).position.map(mm)
            })
            .collect();
        if seg.kind.is_draw() {
            draw.push(line);
        } else {
            lift.push(line);
        }
    }
    json!({ "draw_mm": draw, "lift_mm": lift, "duration_s": t.timeline.duration() })
}

/// `check`'s verdict: feasible with its note, or the refusal as the CLI
/// words it (the message names the time and the joint).
fn verdict(r: &StageReport) -> Value {
    match r.status {
        Status::Failed => json!({
            "feasible": false,
            "message": r.error.as_ref().map(|e| failure(r.stage, e)),
        }),
        _ => json!({ "feasible": true, "message": r.notes.join("; ") }),
    }
}

fn execution(e: &Execution) -> Value {
    let ink: Vec<Vec<[f64; 3]>> = e
        .ink
        .iter()
        .map(|l| l.iter().map(|p| p.map(mm)).collect())
        .collect();
    json!({
        "mode": e.mode,
        "metrics": e.metrics,
        "faults": e.faults,
        "ink_mm": ink,
    })
}

/// Metres to millimetres, rounded to 1 µm.
fn mm(v: f64) -> f64 {
    (v * 1e6).round() / 1e3
}

fn round3(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}
