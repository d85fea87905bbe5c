//! Stage `execute`: the checked plan driven by the controller runtime on
//! the simulated cell (thesis chapters 4 and 5).

use serde_json::{Value, json};

use robodraw_check::JointPlan;
use robodraw_execute::telemetry::{self, Message, ObjectPoses};
use robodraw_execute::{ExecuteInputs, Execution, Measured};
use robodraw_mesh::MeshArtifact;
use robodraw_path::Trajectory;

use super::artifact_json;
use super::check::{robot_model, robot_model_from};
use crate::job::JobFile;
use crate::pipeline::{
    Artifacts, ExportFile, ExportOptions, SourceSpec, StageCtx, StageError, StageOutput,
};

/// `[execute]` and the force keys it reads (the robot keys come in through
/// the check artifact and are read again for the model).
pub fn params(job: &JobFile) -> Value {
    let mut robot = serde_json::to_value(&job.job.robot).expect("robot section serialises");
    if let Some(o) = robot.as_object_mut() {
        o.remove("urdf");
    }
    json!({
        "execute": job.job.execute,
        "force": { "target_n": job.job.force.target_n, "limit_n": job.job.force.limit_n },
        "robot": robot,
    })
}

pub fn sources(job: &JobFile) -> Vec<SourceSpec> {
    super::check::sources(job)
}

pub fn run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let mesh = ctx.input::<MeshArtifact>("mesh")?;
    let traj = ctx.input::<Trajectory>("transform")?;
    let plan = ctx.input::<JointPlan>("check")?;
    let model = robot_model(ctx)?;
    let job = &ctx.job.job;
    let inputs = ExecuteInputs {
        mesh: &mesh.mesh,
        // the re-timed trajectory when `check` made the law time-optimal
        trajectory: plan.trajectory(&traj),
        plan: &plan,
        model: &model,
        target_force_n: job.force.target_n,
        force_limit_n: job.force.limit_n,
    };
    let mut observer = ctx.observer().map(|o| o.borrow_mut());
    let watching = observer
        .as_deref_mut()
        .map(|o| o as &mut dyn robodraw_execute::Observer);
    let (exec, measured) = robodraw_execute::execute_observed(&inputs, &job.execute, watching)
        .map_err(|e| StageError::new(format!("execute: {e}")))?;
    drop(observer);
    let m = &exec.metrics;
    ctx.note(format!(
        "{}: ink p95 {:.2} mm (coverage {:.1} %), force RMS error {:.2} N, peak {:.2} N (target {:.1} N), absolute error {:.2} mm (encoders {:.2} mm)",
        exec.mode.as_str(),
        m.ink.deviation_mm.p95,
        m.ink.coverage * 100.0,
        m.force.rms_error_n,
        m.force.max_n,
        m.force.target_n,
        if exec.mode == robodraw_runtime::control::ControlMode::HybridOptical {
            m.absolute_error_mm.optical
        } else {
            m.absolute_error_mm.encoder
        },
        m.absolute_error_mm.encoder,
    ));
    ctx.note(format!(
        "simulated {:.1} s in {:.2} s ({:.0}× real time), control step {:.2} µs mean, {:.2} µs p99",
        m.duration_s,
        measured.sim_wall_s,
        measured.realtime_factor,
        measured.control_step_mean_us,
        measured.control_step_p99_us
    ));
    for f in &exec.faults {
        ctx.note(format!("fault: {}", f.message));
    }
    let measured = serde_json::to_value(measured).expect("measured figures serialise");
    Ok(StageOutput::new(exec).with_measured(measured))
}

/// `metrics.json` exactly as documented: the deterministic figures with the
/// measured ones beside them.
pub fn metrics_json(e: &Execution, measured: &Measured) -> Value {
    let m = &e.metrics;
    json!({
        "mode": e.mode.as_str(),
        "duration_s": m.duration_s,
        "sim_wall_s": measured.sim_wall_s,
        "realtime_factor": measured.realtime_factor,
        "ink": m.ink,
        "force": m.force,
        "tracking": m.tracking,
        "absolute_error_mm": m.absolute_error_mm,
        "control_step_us": { "mean": measured.control_step_mean_us, "p99": measured.control_step_p99_us },
        "faults": e.faults.iter().map(|f| json!({ "t_s": f.t_s, "kind": f.kind, "message": f.message })).collect::<Vec<_>>(),
    })
}

/// The telemetry of the recorded run (`telemetry.mcap`, the live replay):
/// the execution with the mesh, the object's measured and true poses and
/// the robot model the job names (its URDF read again, if it names one).
pub fn telemetry_messages(
    artifacts: &Artifacts,
    job: &JobFile,
) -> Result<Vec<Message>, StageError> {
    let e = artifacts.get::<Execution>("execute")?;
    let mesh = artifacts.get::<MeshArtifact>("mesh")?;
    let traj = artifacts.get::<Trajectory>("transform")?;
    let urdf = match &job.job.robot.urdf {
        None => None,
        Some(path) => {
            let bytes = std::fs::read(job.resolve(path))
                .map_err(|err| StageError::new(format!("{path}: cannot read the URDF: {err}")))?;
            Some((path.clone(), bytes))
        }
    };
    let model = robot_model_from(job, urdf.as_ref().map(|(p, b)| (p.as_str(), b.as_slice())))?;
    let measured = traj.t_0_j.isometry();
    let poses = ObjectPoses {
        measured,
        truth: robodraw_execute::true_object_pose(&measured, &job.job.execute.sim),
    };
    Ok(telemetry::messages(&e, &mesh.mesh, &model, poses))
}

pub fn export(
    artifacts: &Artifacts,
    job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    let e = artifacts.get::<Execution>("execute")?;
    let measured = measured(artifacts).unwrap_or_default();
    let metrics = serde_json::to_string_pretty(&metrics_json(&e, &measured))
        .map_err(|err| StageError::new(format!("cannot write JSON: {err}")))?;
    let png =
        robodraw_execute::ink_png(&e).map_err(|err| StageError::new(format!("ink.png: {err}")))?;
    let mcap = crate::telemetry::mcap_bytes(&telemetry_messages(artifacts, job)?)
        .map_err(|err| StageError::new(format!("telemetry.mcap: {err}")))?;
    let report = report_html(&[(job_name(job), artifacts)])?;
    Ok(vec![
        ExportFile::text("metrics.json", metrics + "\n"),
        ExportFile::text("ink.obj", robodraw_execute::ink_obj(&e)),
        ExportFile::text("ink.svg", robodraw_execute::ink_svg(&e)),
        ExportFile {
            name: "ink.png".into(),
            bytes: png,
        },
        ExportFile::text("joints.csv", robodraw_execute::joints_csv(&e)),
        ExportFile {
            name: "telemetry.mcap".into(),
            bytes: mcap,
        },
        report,
        artifact_json::<Execution>(artifacts, "execute")?,
    ])
}

/// The machine's figures of the run, when the cache kept them.
fn measured(artifacts: &Artifacts) -> Option<Measured> {
    artifacts
        .measured("execute")
        .and_then(|v| serde_json::from_value(v).ok())
}

/// A job's name in the report: its file stem.
pub fn job_name(job: &JobFile) -> String {
    std::path::Path::new(&job.display)
        .file_stem()
        .map_or_else(|| "job".into(), |s| s.to_string_lossy().into_owned())
}

/// `report.html` of one or more runs of `execute` (named, with their
/// artifacts), side by side in the given order.
pub fn report_html(runs: &[(String, &Artifacts)]) -> Result<ExportFile, StageError> {
    use robodraw_execute::report::{ReportRun, report_html};
    let loaded = runs
        .iter()
        .map(|(name, a)| Ok((name, a.get::<Execution>("execute")?, measured(a))))
        .collect::<Result<Vec<_>, StageError>>()?;
    let runs: Vec<ReportRun<'_>> = loaded
        .iter()
        .map(|(name, e, m)| ReportRun {
            name,
            execution: e,
            measured: *m,
        })
        .collect();
    let html = report_html(&runs).map_err(|e| StageError::new(format!("report.html: {e}")))?;
    Ok(ExportFile::text("report.html", html))
}
