//! Stage `check`: the trajectory in joint space, refused if it breaks a limit.

use std::fmt::Write;

use serde_json::{Value, json};

use robodraw_check::{CheckConfig, CheckError, JointPlan, OptimalConfig};
use robodraw_path::Trajectory;
use robodraw_runtime::{Mount, RobotModel, Tool};

use super::artifact_json;
use crate::job::{self, JobFile};
use crate::pipeline::{
    Artifacts, ExportFile, ExportOptions, SourceSpec, StageCtx, StageError, StageOutput,
};

/// The robot keys; a URDF's path is a source (its bytes are hashed), not a
/// parameter.
pub fn params(job: &JobFile) -> Value {
    let mut robot = serde_json::to_value(&job.job.robot).expect("robot section serialises");
    if let Some(o) = robot.as_object_mut() {
        o.remove("urdf");
    }
    let mut params = json!({ "robot": robot, "force": { "limit_n": job.job.force.limit_n } });
    // The time-optimal law's keys join the key only when it is chosen, so
    // "smooth" jobs keep their cache entries.
    if job.job.timing.method == job::TimingMethod::TimeOptimal {
        let p = &job.job.path;
        params["timing"] = json!({
            "method": "time_optimal",
            "smoothing_ms": job.job.timing.smoothing_ms,
        });
        params["path"] = json!({
            "speed_mm_s": p.speed_mm_s,
            "travel_speed_mm_s": p.travel_speed_mm_s,
            "angular_speed_deg_s": p.angular_speed_deg_s,
        });
    }
    params
}

/// The time-optimal law's settings from the job (mm, deg → SI).
fn optimal_config(job: &JobFile) -> OptimalConfig {
    let p = &job.job.path;
    OptimalConfig {
        speed: p.speed_mm_s * 1e-3,
        travel_speed: p.travel_speed_mm_s * 1e-3,
        angular_speed: p.angular_speed_deg_s.to_radians(),
        jerk_window: job.job.timing.smoothing_ms * 1e-3,
        ..OptimalConfig::default()
    }
}

pub fn sources(job: &JobFile) -> Vec<SourceSpec> {
    job.job
        .robot
        .urdf
        .iter()
        .map(|p| SourceSpec {
            key: "robot.urdf",
            path: p.clone(),
        })
        .collect()
}

/// The robot model the job names (the built-in iiwa 14, or `robot.urdf`)
/// with the job's pen and mounting.
pub fn robot_model(ctx: &StageCtx<'_>) -> Result<RobotModel, StageError> {
    let urdf = match &ctx.job.job.robot.urdf {
        None => None,
        Some(_) => Some(ctx.source("robot.urdf")?),
    };
    robot_model_from(ctx.job, urdf)
}

/// [`robot_model`] from the URDF's path and bytes (when the job names one).
pub fn robot_model_from(
    job: &JobFile,
    urdf: Option<(&str, &[u8])>,
) -> Result<RobotModel, StageError> {
    let r = &job.job.robot;
    let base = match urdf {
        None => RobotModel::iiwa14(),
        Some((path, bytes)) => {
            let text = std::str::from_utf8(bytes)
                .map_err(|e| StageError::new(format!("{path}: not UTF-8 text ({e})")))?;
            RobotModel::from_urdf(text).map_err(|e| StageError::new(format!("{path}: {e}")))?
        }
    };
    let tool = Tool {
        length: r.tool_length_mm * 1e-3,
        ..Tool::default()
    };
    let mount = match r.mount {
        job::Mount::Floor => Mount::Floor,
        job::Mount::Ceiling => Mount::Ceiling,
    };
    base.with_tool(tool)
        .and_then(|m| m.with_mount(mount))
        .map_err(|e| StageError::new(format!("robot model: {e}")))
}

pub fn run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let traj = ctx.input::<Trajectory>("transform")?;
    let model = robot_model(ctx)?;
    let cfg = CheckConfig {
        force_limit: ctx.job.job.force.limit_n,
        ..CheckConfig::default()
    };
    let stop = ctx.stop();
    let plan = match ctx.job.job.timing.method {
        job::TimingMethod::Smooth => robodraw_check::check_with(&traj, &model, &cfg, stop),
        job::TimingMethod::TimeOptimal => {
            let opt = optimal_config(ctx.job);
            robodraw_check::check_time_optimal_with(&traj, &model, &cfg, &opt, stop)
        }
    }
    .map_err(|e| match e {
        CheckError::Stopped => StageError::stopped("check"),
        e => StageError::new(format!("check: the plan is refused: {e}")),
    })?;
    if let Some(r) = &plan.retimed {
        ctx.note(format!(
            "time-optimal: {:.2} s instead of {:.2} s ({:+.0} %), drawing {:.2} s, travel {:.2} s",
            r.duration(),
            traj.duration(),
            100.0 * (r.duration() / traj.duration() - 1.0),
            r.report.draw_time,
            r.report.travel_time
        ));
    }
    let p = &plan.peaks;
    let use_of = |v: &[f64; 7], l: &[f64; 7]| {
        (0..7)
            .map(|j| (v[j] / l[j], j + 1))
            .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
    };
    let (vel, vj) = use_of(&p.velocity, &p.velocity_limit);
    let (tau, tj) = use_of(&p.torque, &p.torque_limit);
    let margin = p.position_margin.iter().copied().fold(f64::MAX, f64::min);
    ctx.note(format!(
        "feasible in configuration {}: {} samples; peak joint speed {:.0} % of its limit (joint {vj}), peak torque {:.0} % (joint {tj}), closest joint limit {:.1}°",
        plan.config,
        plan.joints.len(),
        vel * 100.0,
        tau * 100.0,
        margin.to_degrees()
    ));
    Ok(StageOutput::new(plan))
}

pub fn export(
    artifacts: &Artifacts,
    _job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    let plan = artifacts.get::<JointPlan>("check")?;
    let mut csv = String::from("t_s,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,q7_rad,psi_rad\n");
    for (k, (q, psi)) in plan.joints.iter().zip(&plan.arm_angles).enumerate() {
        let t = (k as f64 * plan.period).min(plan.duration);
        let _ = write!(csv, "{t:.6}");
        for v in q {
            let _ = write!(csv, ",{v:.9}");
        }
        let _ = writeln!(csv, ",{psi:.9}");
    }
    let traj = artifacts.get::<Trajectory>("transform")?;
    let mut files = vec![
        ExportFile::text("joints.csv", csv),
        artifact_json::<JointPlan>(artifacts, "check")?,
    ];
    files.extend(handoff_files(&plan, plan.trajectory(&traj))?);
    Ok(files)
}

/// The hand-off to a real controller: `trajectory.csv` and the ROS 2 bag
/// folder `trajectory_bag/` (see `robodraw_check::handoff`).
fn handoff_files(plan: &JointPlan, traj: &Trajectory) -> Result<Vec<ExportFile>, StageError> {
    use robodraw_check::handoff;
    let fail = |e: handoff::HandoffError| StageError::new(format!("the ROS 2 hand-off: {e}"));
    let w = handoff::waypoints(plan, &handoff::HandoffConfig::default()).map_err(fail)?;
    let bag = handoff::ros2_bag(&handoff::joint_trajectory(&w), &handoff::pen_path(traj, &w))
        .map_err(fail)?;
    Ok(vec![
        ExportFile::text("trajectory.csv", handoff::waypoints_csv(&w)),
        ExportFile::text(
            format!("trajectory_bag/{}", handoff::METADATA_FILE),
            bag.metadata_yaml,
        ),
        ExportFile {
            name: format!("trajectory_bag/{}", handoff::BAG_FILE),
            bytes: bag.mcap,
        },
    ])
}
