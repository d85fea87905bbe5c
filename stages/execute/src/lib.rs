//! Stage `execute` (thesis chapters 4 and 5): the checked plan driven by
//! the controller runtime on the simulated cell, judged against the truth.
//!
//! Design:
//! - The stage builds the cell ([`robodraw_runtime::sim::SimCell`]) from the
//!   mesh at its *true* pose (the measured pose of `transform` plus the
//!   configured object error), and an [`Executor`] from the nominal model,
//!   the plan ([`PlanReference`]) and the first configuration of `check`.
//!   The home pose is that configuration with the pen 100 mm back along its
//!   axis (same arm angle), unless the job names one: the approach then is
//!   a short joint move that brings the pen down onto the first pose.
//! - The loop is read → step → write at 8 kHz; a [`Recorder`] takes the
//!   executor's record and the cell's truth each tick: the metrics
//!   accumulators, the ink trace, and the log at `log_rate_hz`.
//! - Determinism: every random draw is seeded; the artifact holds only
//!   what the simulation computes. The figures that depend on the machine
//!   (wall time, real-time factor, control-step time) are returned in
//!   [`Measured`], which the engine keeps beside the artifact and not in
//!   its hashed bytes.
//! - A fatal fault fails the stage with the time and the likely cause; the
//!   optical dropout fault is recorded and the drawing goes on.
//! - An [`Observer`] may watch the run as it goes (the engine's live view):
//!   it is handed the scene before the first tick, every log row as it is
//!   logged and every fault as it is raised. It only reads; its time is
//!   not counted in [`Measured`]; the artifact does not depend on it.
//! - [`telemetry`] turns the recording (or the rows as they come) into
//!   Foxglove messages: the file export and the live view share it.

mod metrics;
mod picture;
mod record;
mod reference;
pub mod report;
pub mod telemetry;

use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robodraw_check::JointPlan;
use robodraw_mesh::Mesh;
use robodraw_path::Trajectory;
use robodraw_runtime::control::executor::{
    Executor, ExecutorConfig, Fault, FaultKind, Phase, Supervision,
};
use robodraw_runtime::control::joint::JointGains;
use robodraw_runtime::control::task::TaskGains;
use robodraw_runtime::control::{ControlMode, Robot};
use robodraw_runtime::sim::surface::Surface;
use robodraw_runtime::sim::{IIWA_DRIVES, SimCell, SimConfig};
use robodraw_runtime::{ArmPose, GlobalConfig, IkConfig, Joints, RobotModel, Transform};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use metrics::{AbsoluteError, ForceMetrics, InkMetrics, Metrics, Spread, TrackingMetrics};
pub use picture::{ink_obj, ink_png, ink_svg, joints_csv};
pub use record::{LogRow, LoggedPose, Recorder};
pub use reference::PlanReference;

/// Bumped whenever the same inputs and settings would give different
/// artifact bytes.
///
/// 2: the log keeps the pen's true, desired and estimated poses, the
/// observer residual and the ink count (for the telemetry).
/// 2 also keeps the tracking and absolute pen errors (for the report).
/// 3: the home pose above the plan's start is solved by the IK of check
/// version 7 (its joints within a few ulp of version 2's).
/// 4: the simulated cell's and controllers' joint sines and cosines come
/// from `fastmath::sin_cos` (check version 8): the same bits on every
/// machine, the drawings within the goldens' tolerances but for the ink
/// traces at pen lift-off.
pub const VERSION: u32 = 6;

/// The job's `[execute]` section, in job units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ExecuteSettings {
    /// `motion`, `hybrid` or `hybrid_optical` (5.2.3, 5.2.4).
    pub mode: ControlMode,
    /// Operational-space, force and null-space gains (4.19), (4.20), (4.45).
    pub gains: TaskGains,
    /// Joint-space gains of the approach (4.10).
    pub joint_gains: JointGains,
    /// Momentum-observer gain K_c (4.23), 1/s.
    pub observer_gain: f64,
    /// Friction-observer gain K_r (2.44), 1/s.
    pub friction_gain: f64,
    /// Contact supervision and faults.
    pub supervision: Supervision,
    /// Home configuration, degrees; by default the first pose of the plan
    /// with the pen 100 mm back along its axis.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub home_deg: Option<[f64; 7]>,
    /// Rate of the joint log (`joints.csv`), Hz.
    pub log_rate_hz: f64,
    /// The simulated cell.
    pub sim: SimConfig,
}

impl Default for ExecuteSettings {
    fn default() -> Self {
        Self {
            mode: ControlMode::HybridOptical,
            gains: TaskGains::default(),
            joint_gains: JointGains::default(),
            observer_gain: 150.0,
            friction_gain: 100.0,
            supervision: Supervision::default(),
            home_deg: None,
            log_rate_hz: 100.0,
            sim: SimConfig::default(),
        }
    }
}

/// Artifact of `execute`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Execution {
    /// The control mode.
    pub mode: ControlMode,
    /// The deterministic figures.
    pub metrics: Metrics,
    /// Faults, in time order.
    pub faults: Vec<FaultRecord>,
    /// The ink trace, polylines in the object frame, m.
    pub ink: Vec<Vec<[f64; 3]>>,
    /// The planned pen-down path, polylines in the object frame, m.
    pub planned: Vec<Vec<[f64; 3]>>,
    /// The mean pen axis while drawing, object frame (unit; into the surface).
    pub pen_axis: [f64; 3],
    /// The joint log.
    pub log: Vec<LogRow>,
}

/// A fault as the metrics list it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FaultRecord {
    /// Run time, s.
    pub t_s: f64,
    /// `no_contact`, `early_contact`, `force_limit`, `torque_limit`,
    /// `non_finite`, `singular` or `optical_lost`.
    pub kind: String,
    /// What happened and what to do.
    pub message: String,
}

/// Figures measured on the machine, kept beside the artifact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// Wall time of the simulation loop, s.
    pub sim_wall_s: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor: f64,
    /// Mean time of one controller step, µs.
    pub control_step_mean_us: f64,
    /// 99th percentile, µs.
    pub control_step_p99_us: f64,
}

/// Why execution failed. Each names the time and the likely cause.
#[derive(Debug, thiserror::Error)]
pub enum ExecuteError {
    /// A setting out of range.
    #[error("execute.{key} must be {requirement}, got {value}")]
    BadConfig {
        /// The key below `execute`.
        key: &'static str,
        /// Value given.
        value: f64,
        /// What is allowed.
        requirement: &'static str,
    },
    /// The plan is empty.
    #[error("the joint plan is empty; rerun the check stage")]
    EmptyPlan,
    /// The home pose has no IK solution.
    #[error("no home pose 100 mm above the first pose of the plan ({0}); set execute.home_deg")]
    Home(String),
    /// The simulated cell could not be built.
    #[error("the simulated cell: {0}")]
    Cell(String),
    /// A fatal fault during the run.
    #[error("{}", .0.message)]
    Fault(FaultRecord),
    /// The run did not finish.
    #[error("the run did not finish within {limit_s:.0} s of simulated time (phase {phase})")]
    Timeout {
        /// The limit, s.
        limit_s: f64,
        /// Where it stood.
        phase: String,
    },
}

/// The inputs of the stage.
pub struct ExecuteInputs<'a> {
    /// The object mesh (object frame, m).
    pub mesh: &'a Mesh,
    /// The trajectory in the base frame (with the measured pose).
    pub trajectory: &'a Trajectory,
    /// The checked joint plan.
    pub plan: &'a JointPlan,
    /// The nominal robot model (tool, mount).
    pub model: &'a RobotModel,
    /// Desired press force while drawing, N.
    pub target_force_n: f64,
    /// Contact force limit, N.
    pub force_limit_n: f64,
}

/// What an [`Observer`] is told before the first tick.
pub struct RunStart<'a> {
    /// The control mode.
    pub mode: ControlMode,
    /// The planned pen-down path, polylines in the object frame, m.
    pub planned: &'a [Vec<Vector3<f64>>],
    /// `T_0^j` of the object as measured (the plan's).
    pub object_measured: Isometry3<f64>,
    /// `T_0^j` of the object as it truly is in the cell.
    pub object_true: Isometry3<f64>,
    /// The object mesh (object frame, m).
    pub mesh: &'a Mesh,
    /// The nominal robot model the controller uses.
    pub model: &'a RobotModel,
    /// Simulated seconds the run is expected to last: the approach and the
    /// plan (a run that settles or retracts ends a little later; one that
    /// faults, earlier). For progress bars.
    pub expected_s: f64,
}

/// Watches a run as it goes; every method only reads.
pub trait Observer {
    /// Before the first tick.
    fn started(&mut self, start: &RunStart<'_>);
    /// A log row, with the ink trace so far (object frame, m).
    fn logged(&mut self, row: &LogRow, ink: &[Vec<Vector3<f64>>]);
    /// A fault, when it is raised.
    fn fault(&mut self, fault: &FaultRecord);
}

/// Runs the plan on the simulated cell.
pub fn execute(
    inputs: &ExecuteInputs<'_>,
    settings: &ExecuteSettings,
) -> Result<(Execution, Measured), ExecuteError> {
    execute_observed(inputs, settings, None)
}

/// [`execute`] with an observer watching the run.
pub fn execute_observed(
    inputs: &ExecuteInputs<'_>,
    settings: &ExecuteSettings,
    mut observer: Option<&mut dyn Observer>,
) -> Result<(Execution, Measured), ExecuteError> {
    validate_settings(settings)?;
    let first = inputs.plan.joints.first().ok_or(ExecuteError::EmptyPlan)?;
    let q_start = Joints::from(*first);
    let q_home = match settings.home_deg {
        Some(h) => Joints::from(h.map(f64::to_radians)),
        None => home_above(inputs.model, &q_start)?,
    };
    let t_0_j = inputs.trajectory.t_0_j.isometry();
    let t_true = true_object_pose(&t_0_j, &settings.sim);
    let surface = Surface::new(triangles(inputs.mesh, &t_true));
    let mut cell = SimCell::new(inputs.model, &settings.sim, surface, q_home, q_start)
        .map_err(|e| ExecuteError::Cell(e.to_string()))?;
    let config = executor_config(inputs, settings);
    let reference = PlanReference::new(inputs.trajectory);
    let period = cell.period();
    let mut exec = Executor::new(
        inputs.model.clone(),
        config,
        reference,
        period,
        q_home,
        q_start,
    );
    let (planned, pen_axis) = planned_path(inputs.trajectory, &t_0_j);
    let expected_s = exec.approach_duration() + inputs.trajectory.duration();
    let mut rec = Recorder::new(
        settings,
        inputs.target_force_n,
        period,
        t_true.inverse(),
        expected_s,
    );
    let limit_s = expected_s + 30.0;
    if let Some(o) = observer.as_deref_mut() {
        o.started(&RunStart {
            mode: settings.mode,
            planned: &planned,
            object_measured: t_0_j,
            object_true: t_true,
            mesh: inputs.mesh,
            model: inputs.model,
            expected_s,
        });
    }
    let mut timing = StepTiming::default();
    let mut observed = ObserverTime::default();
    let wall = Instant::now();
    while exec.phase() != Phase::Done {
        let s = cell.read();
        if s.time > limit_s {
            return Err(ExecuteError::Timeout {
                limit_s,
                phase: format!("{:?}", exec.phase()),
            });
        }
        let t0 = Instant::now();
        let (tau, step) = exec.step(&s);
        timing.add(t0.elapsed().as_secs_f64());
        cell.write(&tau);
        let logged = rec.record(&s, &step, &cell.truth());
        if let Some(o) = observer.as_deref_mut() {
            let t0 = Instant::now();
            if let Some(row) = rec.last_row().filter(|_| logged) {
                o.logged(row, rec.ink_so_far());
            }
            for f in &exec.faults()[observed.faults..] {
                o.fault(&describe(f, exec.plan_start()));
            }
            observed.faults = exec.faults().len();
            observed.seconds += t0.elapsed().as_secs_f64();
        }
    }
    let sim_wall_s = (wall.elapsed().as_secs_f64() - observed.seconds).max(0.0);
    let duration_s = cell.truth().time;
    let faults: Vec<FaultRecord> = exec
        .faults()
        .iter()
        .map(|f| describe(f, exec.plan_start()))
        .collect();
    let (metrics, ink, log) = rec.finish(duration_s, &planned);
    let measured = Measured {
        sim_wall_s,
        realtime_factor: duration_s / sim_wall_s.max(1e-9),
        control_step_mean_us: timing.mean_us(),
        control_step_p99_us: timing.p99_us(),
    };
    if let Some(f) = exec.faults().iter().find(|f| f.kind.is_fatal()) {
        return Err(ExecuteError::Fault(describe(f, exec.plan_start())));
    }
    let to_arr = |l: &Vec<Vector3<f64>>| l.iter().map(|p| [p.x, p.y, p.z]).collect();
    Ok((
        Execution {
            mode: settings.mode,
            metrics,
            faults,
            ink: ink.iter().map(to_arr).collect(),
            planned: planned.iter().map(to_arr).collect(),
            pen_axis: [pen_axis.x, pen_axis.y, pen_axis.z],
            log,
        },
        measured,
    ))
}

/// `Ok` when `ok`, else the key's range error.
fn require(
    ok: bool,
    key: &'static str,
    value: f64,
    requirement: &'static str,
) -> Result<(), ExecuteError> {
    if ok {
        Ok(())
    } else {
        Err(ExecuteError::BadConfig {
            key,
            value,
            requirement,
        })
    }
}

fn positive(key: &'static str, v: f64) -> Result<(), ExecuteError> {
    require(v.is_finite() && v > 0.0, key, v, "finite and > 0")
}

fn non_negative(key: &'static str, v: f64) -> Result<(), ExecuteError> {
    require(v.is_finite() && v >= 0.0, key, v, "finite and ≥ 0")
}

/// Every setting in range (the job model checks types; this, values).
/// Public so the engine can check a job before planning and point at the
/// offending key's line (the error's `key` is the path below `execute`).
pub fn validate_settings(s: &ExecuteSettings) -> Result<(), ExecuteError> {
    positive("observer_gain", s.observer_gain)?;
    require(
        s.observer_gain * 125e-6 < 2.0,
        "observer_gain",
        s.observer_gain,
        "below 16000 (the discrete observer is unstable above)",
    )?;
    non_negative("friction_gain", s.friction_gain)?;
    positive("log_rate_hz", s.log_rate_hz)?;
    require(
        s.log_rate_hz <= 8000.0,
        "log_rate_hz",
        s.log_rate_hz,
        "at most the control rate, 8000",
    )?;
    validate_sim(&s.sim)?;
    let v = &s.supervision;
    positive("supervision.contact_threshold_n", v.contact_threshold_n)?;
    positive("supervision.contact_window_s", v.contact_window_s)?;
    positive("supervision.contact_tolerance_mm", v.contact_tolerance_mm)?;
    positive("supervision.force_limit_n", v.force_limit_n)?;
    positive("supervision.optical_timeout_s", v.optical_timeout_s)?;
    positive("supervision.retract_mm", v.retract_mm)?;
    positive("supervision.retract_s", v.retract_s)
}

fn validate_sim(s: &SimConfig) -> Result<(), ExecuteError> {
    let p = &s.pen;
    positive("sim.pen.stiffness_n_mm", p.stiffness_n_mm)?;
    non_negative("sim.pen.preload_n", p.preload_n)?;
    positive("sim.pen.travel_mm", p.travel_mm)?;
    positive("sim.pen.surface_stiffness_n_mm", p.surface_stiffness_n_mm)?;
    non_negative("sim.pen.friction", p.friction)?;
    non_negative("sim.calibration_error_mm", s.calibration_error_mm)?;
    require(
        s.calibration_error_mm <= 50.0,
        "sim.calibration_error_mm",
        s.calibration_error_mm,
        "at most 50",
    )?;
    non_negative("sim.inertia_error", s.inertia_error)?;
    require(
        s.inertia_error <= 0.3,
        "sim.inertia_error",
        s.inertia_error,
        "at most 0.3",
    )?;
    for v in s.object_error_mm.iter().chain(&s.object_error_deg) {
        require(v.is_finite(), "sim.object_error_mm/deg", *v, "finite")?;
    }
    let o = &s.optical;
    non_negative("sim.optical.rate_hz", o.rate_hz)?;
    non_negative("sim.optical.latency_ms", o.latency_ms)?;
    require(
        o.latency_ms <= 200.0,
        "sim.optical.latency_ms",
        o.latency_ms,
        "at most 200 (the executor keeps 250 ms of history)",
    )?;
    non_negative("sim.optical.noise_mm", o.noise_mm)?;
    non_negative("sim.optical.noise_deg", o.noise_deg)?;
    non_negative("sim.optical.dropout_rate_hz", o.dropout_rate_hz)?;
    non_negative("sim.optical.dropout_s", o.dropout_s)?;
    let j = &s.sensors;
    non_negative(
        "sim.sensors.encoder_resolution_rad",
        j.encoder_resolution_rad,
    )?;
    non_negative("sim.sensors.torque_noise_nm", j.torque_noise_nm)?;
    non_negative("sim.sensors.torque_bias_nm", j.torque_bias_nm)
}

fn executor_config(inputs: &ExecuteInputs<'_>, s: &ExecuteSettings) -> ExecutorConfig {
    let mut c = ExecutorConfig::new(inputs.model, s.mode);
    c.joint_gains = s.joint_gains;
    c.task_gains = s.gains;
    c.observer_gain = s.observer_gain;
    c.friction_gain = s.friction_gain;
    c.armature = IIWA_DRIVES.armature();
    c.supervision = Supervision {
        force_limit_n: s.supervision.force_limit_n.min(inputs.force_limit_n),
        ..s.supervision
    };
    c.press_depth_m = s.sim.pen.depth_for(inputs.target_force_n);
    c
}

/// The plan's first configuration with the pen `0.1 m` back along its axis,
/// at the same arm angle and global configuration.
fn home_above(model: &RobotModel, q_start: &Joints) -> Result<Joints, ExecuteError> {
    let pose = model.tool_pose(q_start);
    let axis = pose.rotation.column(2).into_owned();
    let up = Transform::new(pose.rotation, pose.translation - axis * 0.1);
    let gc = GlobalConfig::of(q_start)
        .ok_or_else(|| ExecuteError::Home("the first pose is singular".into()))?;
    let psi = robodraw_runtime::arm_angle(model, q_start);
    let arm = ArmPose::new(model, &up, &IkConfig::default())
        .map_err(|e| ExecuteError::Home(e.to_string()))?;
    arm.solve_checked(psi, gc)
        .map_err(|e| ExecuteError::Home(e.to_string()))
}

/// `T_0^j` of the true object: the measured one moved by the configured
/// error (translation and rotation vector, base frame, about the object's
/// measured origin).
pub fn true_object_pose(t_0_j: &Isometry3<f64>, sim: &SimConfig) -> Isometry3<f64> {
    let [x, y, z] = sim.object_error_mm.map(|v| v * 1e-3);
    let [a, b, c] = sim.object_error_deg.map(f64::to_radians);
    let rot = UnitQuaternion::from_scaled_axis(Vector3::new(a, b, c));
    let origin = t_0_j.translation.vector;
    Isometry3::from_parts(
        Translation3::from(origin + Vector3::new(x, y, z)),
        rot * t_0_j.rotation,
    )
}

fn triangles(mesh: &Mesh, t: &Isometry3<f64>) -> Vec<[Vector3<f64>; 3]> {
    let v: Vec<Vector3<f64>> = mesh
        .positions
        .iter()
        .map(|p| t * nalgebra::Point3::new(p[0], p[1], p[2]))
        .map(|p| p.coords)
        .collect();
    mesh.faces
        .iter()
        .map(|f| f.map(|i| v[i as usize]))
        .collect()
}

/// The pen-down path of the plan (each drawing segment's mode-1 part),
/// sampled at ≤ 0.1 mm, in the object frame by the measured pose.
fn planned_path(
    traj: &Trajectory,
    t_0_j: &Isometry3<f64>,
) -> (Vec<Vec<Vector3<f64>>>, Vector3<f64>) {
    let inv = t_0_j.inverse();
    let mut out = Vec::new();
    let mut axis = Vector3::zeros();
    let mut sampler = traj.sampler();
    for seg in traj.segments.iter().filter(|s| s.kind.is_draw()) {
        let dt = 1e-4 / traj.report.max_draw_speed.max(1e-3);
        let n = (((seg.t_end - seg.t_start) / dt).ceil() as usize).clamp(2, 2_000_000);
        let mut line = Vec::new();
        for i in 0..=n {
            let t = seg.t_start + (seg.t_end - seg.t_start) * i as f64 / n as f64;
            let s = sampler.sample(t);
            if s.mode >= 1.0 {
                let p = inv * nalgebra::Point3::from(s.position);
                line.push(p.coords);
                let [w, x, y, z] = s.orientation;
                let q = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z));
                axis += inv.rotation * (q * Vector3::z());
            }
        }
        if !line.is_empty() {
            out.push(line);
        }
    }
    (
        out,
        axis.try_normalize(1e-12).unwrap_or_else(|| -Vector3::z()),
    )
}

/// A fault in words: when, what, the likely cause and what to do.
fn describe(f: &Fault, plan_start: f64) -> FaultRecord {
    let at = if f.t >= plan_start {
        format!("at t = {:.3} s (plan t = {:.3} s)", f.t, f.plan_t)
    } else {
        format!("at t = {:.3} s (before the plan)", f.t)
    };
    let (kind, message) = match f.kind {
        FaultKind::NoContact { past_m } => (
            "no_contact",
            format!(
                "{at}: no contact where the plan expects the surface (the pen went {:.1} mm past it); the pen was retracted and the run stopped; the object is likely farther than its measured pose: check pose.* and the object's markers",
                past_m * 1e3
            ),
        ),
        FaultKind::EarlyContact { before_m } => (
            "early_contact",
            format!(
                "{at}: contact {:.1} mm before the planned touch-down (expected at depth 0.0 mm along the pen axis, found at {:.1} mm before it); the pen was retracted and the run stopped; the object is likely nearer than its measured pose: check pose.*",
                before_m * 1e3,
                before_m * 1e3
            ),
        ),
        FaultKind::ForceLimit { force_n } => (
            "force_limit",
            format!(
                "{at}: the estimated contact force {force_n:.1} N exceeded the limit (force.limit_n / execute.supervision.force_limit_n); the pen was retracted and the run stopped"
            ),
        ),
        FaultKind::TorqueLimit { joint, value } => (
            "torque_limit",
            format!(
                "{at}: joint {joint} was commanded {value:.1} N m, over its limit; the robot was stopped (gravity and damping only); lower the gains in execute.gains or the plan's accelerations"
            ),
        ),
        FaultKind::NonFinite => (
            "non_finite",
            format!("{at}: a sensor value or a command was not finite; the robot was stopped"),
        ),
        FaultKind::Singular => (
            "singular",
            format!(
                "{at}: the arm reached a kinematic singularity; the robot was stopped; move the object (pose.*)"
            ),
        ),
        FaultKind::OpticalLost => (
            "optical_lost",
            format!(
                "{at}: optical tracking of the pen was lost for longer than execute.supervision.optical_timeout_s; the encoders carried on with the last optical correction"
            ),
        ),
    };
    FaultRecord {
        t_s: f.t,
        kind: kind.into(),
        message,
    }
}

/// The time spent in the observer (kept out of the measured wall time) and
/// how many faults it has been told of.
#[derive(Default)]
struct ObserverTime {
    seconds: f64,
    faults: usize,
}

/// Control-step durations: mean, and a histogram of 0.05 µs bins for the p99.
#[derive(Default)]
struct StepTiming {
    n: u64,
    sum: f64,
    bins: Vec<u64>,
}

impl StepTiming {
    const BIN: f64 = 0.05e-6;
    fn add(&mut self, s: f64) {
        if self.bins.is_empty() {
            self.bins = vec![0; 4000];
        }
        self.n += 1;
        self.sum += s;
        let b = ((s / Self::BIN) as usize).min(self.bins.len() - 1);
        self.bins[b] += 1;
    }
    fn mean_us(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.sum / self.n as f64 * 1e6
        }
    }
    fn p99_us(&self) -> f64 {
        let want = (self.n as f64 * 0.99).ceil() as u64;
        let mut acc = 0;
        for (i, c) in self.bins.iter().enumerate() {
            acc += c;
            if acc >= want {
                return (i as f64 + 1.0) * Self::BIN * 1e6;
            }
        }
        0.0
    }
}
