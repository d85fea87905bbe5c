//! Stages `spline`, `timing` and `transform` (thesis 3.4, 3.4.1, 5.2.1).

use nalgebra::Isometry3;
use serde_json::{Value, json};

use robodraw_chart::SurfaceStrokes;
use robodraw_mesh::MeshArtifact;
use robodraw_path::pose::{self, FrameWindow, MotiveOptions, Pose, QuaternionOrder};
use robodraw_path::{
    Curves, Parameterization, SplineConfig, StrokeOrder, TimedPath, TimingConfig, Trajectory,
};

use super::{artifact_json, at_file};
use crate::job::{self, JobFile, PoseValue};
use crate::pipeline::{
    Artifacts, ExportFile, ExportOptions, SourceSpec, StageCtx, StageError, StageOutput,
};

// ---- spline ----------------------------------------------------------------

pub fn spline_params(job: &JobFile) -> Value {
    let p = &job.job.path;
    json!({ "path": {
        "lift_mm": p.lift_mm,
        "order": p.order,
        "transition_spacing_mm": p.transition_spacing_mm,
        "parameterization": p.parameterization,
        "pen_axis_smoothing_mm": p.pen_axis_smoothing_mm,
        "max_key_turn_deg": p.max_key_turn_deg,
        "pen_length_mm": p.pen_length_mm,
    }})
}

pub fn spline_run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let mesh = ctx.input::<MeshArtifact>("mesh")?;
    let surface = ctx.input::<SurfaceStrokes>("map")?;
    let p = &ctx.job.job.path;
    let cfg = SplineConfig {
        lift: p.lift_mm * 1e-3,
        order: match p.order {
            job::StrokeOrder::Given => StrokeOrder::Given,
            job::StrokeOrder::Shortest => StrokeOrder::Shortest,
        },
        transition_spacing: p.transition_spacing_mm * 1e-3,
        parameterization: match p.parameterization {
            job::Parameterization::Chord => Parameterization::ChordLength,
            job::Parameterization::Centripetal => Parameterization::Centripetal,
        },
        max_key_turn: p.max_key_turn_deg.to_radians(),
        pen_axis_smoothing: p.pen_axis_smoothing_mm * 1e-3,
        pen_length: p.pen_length_mm * 1e-3,
    };
    // Refuse a plan that cannot fit the check's limit before building it:
    // on a huge pattern the spline, timing and transform would take minutes
    // and gigabytes of cache for a refusal. The bound reads the timing keys,
    // which are not in this stage's key: they decide only whether the stage
    // refuses, never its artifact's bytes, and a refusal is not cached (a
    // spline cached under feasible timing keys is refused by `timing`'s
    // exact duration instead).
    let floor = robodraw_path::budget::duration_floor(&surface, cfg.lift, &timing_config(ctx.job));
    robodraw_path::TooLong::check(floor, true)
        .map_err(|e| StageError::new(format!("spline: {e}")))?;
    let curves = robodraw_path::spline(&surface, &mesh.mesh, &cfg)
        .map_err(|e| StageError::new(format!("spline: {e}")))?;
    ctx.note(format!(
        "{} segments, {} spline pieces",
        curves.segments.len(),
        curves.pieces.len()
    ));
    Ok(StageOutput::new(curves))
}

pub fn spline_export(
    artifacts: &Artifacts,
    _job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    Ok(vec![artifact_json::<Curves>(artifacts, "spline")?])
}

// ---- timing ----------------------------------------------------------------

pub fn timing_params(job: &JobFile) -> Value {
    let p = &job.job.path;
    let f = &job.job.force;
    json!({
        "path": {
            "speed_mm_s": p.speed_mm_s,
            "travel_speed_mm_s": p.travel_speed_mm_s,
            "accel_mm_s2": p.accel_mm_s2,
            "angular_speed_deg_s": p.angular_speed_deg_s,
        },
        "force": { "target_n": f.target_n, "ramp_s": f.ramp_s },
    })
}

/// The timing keys (mm, deg) as the library's config (SI).
fn timing_config(job: &JobFile) -> TimingConfig {
    let p = &job.job.path;
    let f = &job.job.force;
    TimingConfig {
        speed: p.speed_mm_s * 1e-3,
        travel_speed: p.travel_speed_mm_s * 1e-3,
        accel: p.accel_mm_s2 * 1e-3,
        angular_speed: p.angular_speed_deg_s.to_radians(),
        // The thesis's sign: the contact force acts along −z of the pen.
        force_target: -f.target_n,
        force_ramp: f.ramp_s,
    }
}

pub fn timing_run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let curves = ctx.input::<Curves>("spline")?;
    let cfg = timing_config(ctx.job);
    let timed = robodraw_path::timing(&curves, &cfg)
        .map_err(|e| StageError::new(format!("timing: {e}")))?;
    ctx.note(format!("duration {:.2} s", timed.timeline.duration()));
    Ok(StageOutput::new(timed))
}

pub fn timing_export(
    artifacts: &Artifacts,
    _job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    Ok(vec![artifact_json::<TimedPath>(artifacts, "timing")?])
}

// ---- transform -------------------------------------------------------------

pub fn transform_params(job: &JobFile) -> Value {
    // The file names are sources (their bytes are hashed), not parameters.
    let mut pose = serde_json::to_value(&job.job.pose).expect("pose serialises");
    for key in ["json", "motive"] {
        if let Some(obj) = pose.get_mut(key).and_then(Value::as_object_mut) {
            obj.remove("file");
        }
    }
    json!({ "pose": pose })
}

pub fn transform_sources(job: &JobFile) -> Vec<SourceSpec> {
    let pose = &job.job.pose;
    let mut out = Vec::new();
    if let Some(j) = &pose.json {
        out.push(SourceSpec {
            key: "pose.json.file",
            path: j.file.clone(),
        });
    }
    if let Some(m) = &pose.motive {
        out.push(SourceSpec {
            key: "pose.motive.file",
            path: m.file.clone(),
        });
    }
    out
}

/// The object pose used when the job gives none: the object frame 550 mm in
/// front of the base along +x, on the base's plane, axes parallel to the
/// base's. Within easy reach of the iiwa from above for objects up to ~0.3 m.
pub const DEFAULT_OBJECT_POSITION: [f64; 3] = [0.55, 0.0, 0.0];

fn pose_value(v: &PoseValue, source: &str) -> Result<(Isometry3<f64>, Option<String>), StageError> {
    let order = match v.order {
        job::QuaternionOrder::Wxyz => QuaternionOrder::Wxyz,
        job::QuaternionOrder::Xyzw => QuaternionOrder::Xyzw,
    };
    let (p, warning) = Pose::from_position_quaternion(
        v.position_mm.map(|c| c * 1e-3),
        v.quaternion,
        order,
        source,
    )
    .map_err(|e| StageError::new(e.to_string()))?;
    Ok((p.isometry(), warning))
}

/// T_0^j from the job (3.38): fixed, or T_0^m · T_m^r · T_r^j with a measured T_m^r.
fn object_pose(ctx: &mut StageCtx<'_>) -> Result<Isometry3<f64>, StageError> {
    let pose = &ctx.job.job.pose;
    if let Some(v) = &pose.fixed {
        let (iso, warning) = pose_value(v, "pose.fixed")?;
        ctx.note_opt(warning);
        return Ok(iso);
    }
    let measured = if let Some(v) = &pose.inline {
        let (iso, warning) = pose_value(v, "pose.inline")?;
        ctx.note_opt(warning);
        Some(iso)
    } else if pose.json.is_some() {
        let (path, bytes) = ctx.source("pose.json.file")?;
        let m = pose::parse_pose_json(bytes).map_err(|e| StageError::new(at_file(path, e)))?;
        let path = path.to_string();
        for w in &m.warnings {
            ctx.note(format!("{path}: {w}"));
        }
        Some(m.t_m_r.isometry())
    } else if let Some(motive) = &pose.motive {
        let opts = MotiveOptions {
            rigid_body: motive.rigid_body.clone(),
            window: match motive.window_s {
                Some([start, end]) => FrameWindow::Seconds { start, end },
                None => FrameWindow::All,
            },
            max_marker_error: motive.max_marker_error_mm * 1e-3,
        };
        let (path, bytes) = ctx.source("pose.motive.file")?;
        let m =
            pose::parse_motive_csv(bytes, &opts).map_err(|e| StageError::new(at_file(path, e)))?;
        let path = path.to_string();
        ctx.note(motive_summary(&path, &m));
        for w in &m.warnings {
            ctx.note(format!("{path}: {w}"));
        }
        Some(m.t_m_r.isometry())
    } else {
        None
    };
    let Some(t_m_r) = measured else {
        let [x, y, z] = DEFAULT_OBJECT_POSITION;
        ctx.note(format!("no [pose] in the job: the object is at the default pose, ({x}, {y}, {z}) m in the base frame"));
        return Ok(Isometry3::translation(x, y, z));
    };
    let t_r_j = match &pose.t_r_j {
        Some(v) => pose_value(v, "pose.t_r_j")?.0,
        None => pose::default_t_r_j(),
    };
    let t_0_m = match &pose.t_0_m {
        Some(v) => pose_value(v, "pose.t_0_m")?.0,
        None => pose::default_t_0_m(),
    };
    Ok(pose::object_in_base(&t_0_m, &t_m_r, &t_r_j))
}

fn motive_summary(path: &str, m: &pose::MeasuredPose) -> String {
    let spread = m.spread.map_or(String::new(), |s| {
        format!(
            ", spread {:.3} mm / {:.3}° at most",
            s.position_max_mm, s.angle_max_deg
        )
    });
    format!(
        "{path}: T_m^r averaged over {} frames{spread}",
        m.frames_used
    )
}

pub fn transform_run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let timed = ctx.input::<TimedPath>("timing")?;
    let t_0_j = object_pose(ctx)?;
    let traj = robodraw_path::transform(&timed, &t_0_j);
    let t = t_0_j.translation.vector;
    ctx.note(format!(
        "object at ({:.1}, {:.1}, {:.1}) mm in the base frame",
        t.x * 1e3,
        t.y * 1e3,
        t.z * 1e3
    ));
    Ok(StageOutput::new(traj))
}

pub fn transform_export(
    artifacts: &Artifacts,
    job: &JobFile,
    opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    let traj = artifacts.get::<Trajectory>("transform")?;
    csv_rate_fits(&traj, opts.rate_hz)?;
    let timed = artifacts.get::<TimedPath>("timing")?;
    let mesh = artifacts.get::<MeshArtifact>("mesh")?;
    let err = |e: robodraw_path::PathError| StageError::new(format!("export: {e}"));
    // Looking along the pen; the picture's up is the pattern's up on the
    // object when the job names one, else the object's +z.
    let view = robodraw_path::export::View {
        up: job.job.placement.up.unwrap_or([0.0, 0.0, 1.0]),
        ..robodraw_path::export::View::facing(&*timed)
    };
    Ok(vec![
        ExportFile::text(
            "trajectory.csv",
            robodraw_path::export::csv(&traj, opts.rate_hz).map_err(err)?,
        ),
        ExportFile::text(
            "path.svg",
            robodraw_path::export::path_svg(&*timed, &mesh.mesh, &view).map_err(err)?,
        ),
        ExportFile {
            name: "path.png".into(),
            bytes: robodraw_path::export::path_png(&*timed, &mesh.mesh, &view).map_err(err)?,
        },
        artifact_json::<Trajectory>(artifacts, "transform")?,
    ])
}

/// `--rate` is a command-line option, so a rate too high for this
/// trajectory is a usage error worded like `--rate 0` (the library's own
/// check names a job key and is kept as its guard).
fn csv_rate_fits(traj: &Trajectory, rate_hz: f64) -> Result<(), StageError> {
    let max_rows = robodraw_path::export::MAX_CSV_ROWS as f64;
    let duration = traj.duration();
    if (duration * rate_hz).floor() <= max_rows {
        return Ok(());
    }
    Err(StageError::usage(format!(
        "--rate must be at most {:.0} Hz for this {duration:.3} s trajectory (the CSV holds at \
         most {max_rows:.0} rows), got {rate_hz}",
        (max_rows / duration).floor()
    )))
}
