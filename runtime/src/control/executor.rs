//! A drawing run: the controllers of this module strung together, with
//! contact supervision, faults and a safe retract. Everything it knows comes
//! from [`Sensors`] and the nominal model.
//!
//! Phases (5.2.1: "to bring the pen into the drawing start pose … the joint
//! space computed torque controller … Then … the operational space or
//! hybrid controller"):
//! 1. **Approach**: a quintic in joint space from the measured start to the
//!    plan's first configuration, joint computed torque (4.10).
//! 2. **Settle**: hold there; tare the contact observer at the end.
//! 3. **Draw**: the plan in operational space; motion (4.19) or hybrid
//!    (4.44) by [`ControlMode`], null space (4.47) always. The observer is
//!    tared again shortly before every planned touch-down, while the pen is
//!    still free.
//! 4. **Hold** the last pose, then done. A fatal fault instead **retracts**
//!    the pen along its axis and holds, or — when the fault is in the
//!    controller itself (torque over a limit, non-finite values) — **stops**:
//!    gravity compensation and joint damping only.
//!
//! Optical tracking (5.2.3): a tracker sample is late (latency) and rare
//! (120 Hz). Feeding it to the position loop directly would put its delay in
//! the loop; instead its difference to the encoder pose *at the capture
//! time* (from a history of the encoder poses) goes through the state
//! filter (5.1) with Table A.3's gains, then through a second, slower one
//! (the fusion's crossover, 10 rad/s by default: the offset is a
//! calibration error and changes slowly, while the tracker's noise would
//! otherwise shake the arm), and the controlled pose is the encoder pose
//! plus that filtered offset. At low frequencies this is the
//! filtered measured pose the thesis controls; at high frequencies it is the
//! encoders' — the multi-sensor fusion the thesis's outlook proposes. The
//! orientation offset is filtered as a rotation vector (it is small). When
//! tracking is lost for longer than the timeout, the last offset is held
//! (the calibration error changes slowly along a path) and a fault is
//! recorded; the drawing goes on.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::filter::{FilterGains, StateFilter};
use super::friction::FrictionObserver;
use super::joint::{JointComputedTorque, JointGains, QuinticJointPath};
use super::observer::MomentumObserver;
use super::task::{TaskController, TaskGains, TaskInput, TaskLaw};
use super::{ControlMode, Desired, Reference, Sensors};
use crate::model::{JointMatrix, Joints, RobotModel};
use crate::urdf::N_JOINTS;

/// Limits and windows of the contact supervision.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Supervision {
    /// Contact is detected when the estimated press force exceeds this, N
    /// (the threshold r_t of 4.2.1, applied to r mapped by (4.28)).
    pub contact_threshold_n: f64,
    /// Contact must be detected this long after the force ramp ends, s.
    pub contact_window_s: f64,
    /// Largest allowed difference between the planned and the found contact
    /// depth along the pen axis, mm.
    pub contact_tolerance_mm: f64,
    /// The estimated press force may never exceed this, N.
    pub force_limit_n: f64,
    /// Optical tracking may drop out this long before it counts as lost, s.
    pub optical_timeout_s: f64,
    /// How far a retract lifts the pen, mm.
    pub retract_mm: f64,
    /// Duration of the retract, s.
    pub retract_s: f64,
}

impl Default for Supervision {
    fn default() -> Self {
        Self {
            contact_threshold_n: 1.5,
            contact_window_s: 0.5,
            contact_tolerance_mm: 5.0,
            force_limit_n: 10.0,
            optical_timeout_s: 0.1,
            retract_mm: 30.0,
            retract_s: 0.8,
        }
    }
}

/// Everything the executor is configured with.
#[derive(Clone, Debug, PartialEq)]
pub struct ExecutorConfig {
    /// Motion, hybrid or hybrid with optical tracking.
    pub mode: ControlMode,
    /// Approach controller (4.10).
    pub joint_gains: JointGains,
    /// Task-space controller.
    pub task_gains: TaskGains,
    /// Momentum observer gain K_c, 1/s.
    pub observer_gain: f64,
    /// Friction observer gain K_r, 1/s.
    pub friction_gain: f64,
    /// Nominal effective motor inertias (2.42), kg m².
    pub armature: Joints,
    /// Filter of the encoder angles that gives q̇.
    pub velocity_filter: FilterGains,
    /// Filters of the optical offset (Table A.3).
    pub optical_position_filter: FilterGains,
    /// Crossover of the encoder/optical fusion, rad/s.
    pub optical_crossover: f64,
    /// Orientation filter.
    pub optical_orientation_filter: FilterGains,
    /// Supervision limits.
    pub supervision: Supervision,
    /// Motion mode: how far the pen is pushed past the planned surface at
    /// mode 1 (the nominal pen's compression for the target force), m.
    pub press_depth_m: f64,
    /// Approach speed and acceleration caps per joint, rad/s, rad/s².
    pub approach_velocity: Joints,
    /// Approach acceleration caps.
    pub approach_acceleration: Joints,
    /// Settling time after the approach and after the plan, s.
    pub settle_s: f64,
    /// Motor torque limits, N m.
    pub torque_limit: Joints,
    /// The observer is tared this long before each planned touch-down, s.
    pub tare_lead_s: f64,
}

impl ExecutorConfig {
    /// Defaults for `model` in `mode`.
    pub fn new(model: &RobotModel, mode: ControlMode) -> Self {
        let limits = model.limits();
        Self {
            mode,
            joint_gains: JointGains::default(),
            task_gains: TaskGains::default(),
            observer_gain: 150.0,
            friction_gain: 100.0,
            armature: Joints::zeros(),
            velocity_filter: FilterGains::critical(300.0),
            optical_position_filter: FilterGains::POSITION,
            optical_crossover: 10.0,
            optical_orientation_filter: FilterGains::ORIENTATION,
            supervision: Supervision::default(),
            press_depth_m: 0.0,
            approach_velocity: Joints::from_fn(|i, _| 0.25 * limits.velocity[i]),
            approach_acceleration: Joints::from_element(1.0),
            settle_s: 0.3,
            torque_limit: Joints::from_fn(|i, _| limits.effort[i]),
            tare_lead_s: 0.05,
        }
    }
}

/// What went wrong, where. Times are robot-clock seconds since the start of
/// the run; `plan_t` is the time in the plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// No contact where the plan expects one.
    NoContact {
        /// How far past the planned surface the pen went, m.
        past_m: f64,
    },
    /// Contact before the plan expects one.
    EarlyContact {
        /// How far before the planned touch-down (along the pen axis), m.
        before_m: f64,
    },
    /// The estimated press force went over the limit.
    ForceLimit {
        /// The force, N.
        force_n: f64,
    },
    /// A commanded torque over its limit.
    TorqueLimit {
        /// 1-based joint.
        joint: usize,
        /// |τ|, N m.
        value: f64,
    },
    /// A sensor value or a command was not finite.
    NonFinite,
    /// The task law met a kinematic singularity.
    Singular,
    /// Optical tracking lost; the encoders (with the last offset) carry on.
    OpticalLost,
}

impl FaultKind {
    /// Faults that end the drawing.
    pub fn is_fatal(&self) -> bool {
        !matches!(self, FaultKind::OpticalLost)
    }
}

/// A fault as it happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// Run time, s.
    pub t: f64,
    /// Plan time, s (negative before the plan starts).
    pub plan_t: f64,
    /// What.
    pub kind: FaultKind,
}

/// Phase of the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Joint-space approach.
    Approach,
    /// Holding before the plan.
    Settle,
    /// Following the plan.
    Draw,
    /// Holding after the plan.
    Hold,
    /// Lifting the pen after a fault.
    Retract,
    /// Stopped after a fault: gravity and damping only.
    Stopped,
    /// Finished.
    Done,
}

/// What the executor did at one tick (for logs and metrics).
#[derive(Clone, Copy, Debug)]
pub struct StepRecord {
    /// Phase of the tick.
    pub phase: Phase,
    /// Plan time (negative before the plan).
    pub plan_t: f64,
    /// Commanded motor torque, N m.
    pub tau: Joints,
    /// The desired state (in the Draw phase; the held pose otherwise).
    pub desired: Desired,
    /// The pen position the controller used, m.
    pub position: Vector3<f64>,
    /// The encoder-only pen position, m.
    pub position_encoder: Vector3<f64>,
    /// The encoder pose corrected by the optical offset, m (whether or not
    /// the mode controls with it).
    pub position_optical: Vector3<f64>,
    /// Orientation error of the controlled pose, rad (angle).
    pub orientation_error: f64,
    /// Estimated press force, N.
    pub press_force: f64,
    /// Momentum-observer residual norm, N m.
    pub residual: f64,
}

struct OpticalFusion {
    history_p: Vec<Vector3<f64>>,
    history_q: Vec<UnitQuaternion<f64>>,
    head: usize,
    filled: usize,
    position: StateFilter<3>,
    rotation: StateFilter<3>,
    slow_p: StateFilter<3>,
    slow_r: StateFilter<3>,
    offset_p: [f64; 3],
    offset_r: [f64; 3],
    seen: bool,
    last_sample: f64,
    lost: bool,
}

impl OpticalFusion {
    fn new(config: &ExecutorConfig, period: f64) -> Self {
        let n = (0.25 / period).ceil() as usize;
        Self {
            history_p: vec![Vector3::zeros(); n],
            history_q: vec![UnitQuaternion::identity(); n],
            head: 0,
            filled: 0,
            position: StateFilter::new(config.optical_position_filter, period, [0.0; 3]),
            rotation: StateFilter::new(config.optical_orientation_filter, period, [0.0; 3]),
            slow_p: StateFilter::new(
                FilterGains::critical(config.optical_crossover),
                period,
                [0.0; 3],
            ),
            slow_r: StateFilter::new(
                FilterGains::critical(config.optical_crossover),
                period,
                [0.0; 3],
            ),
            offset_p: [0.0; 3],
            offset_r: [0.0; 3],
            seen: false,
            last_sample: 0.0,
            lost: false,
        }
    }

    /// Records this tick's encoder pose, takes a sample if one came, steps
    /// the filters; returns the corrected pose.
    fn step(
        &mut self,
        sensors: &Sensors,
        period: f64,
        p_fk: &Vector3<f64>,
        q_fk: &UnitQuaternion<f64>,
    ) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let n = self.history_p.len();
        self.head = (self.head + 1) % n;
        self.history_p[self.head] = *p_fk;
        self.history_q[self.head] = *q_fk;
        self.filled = (self.filled + 1).min(n);
        if let Some(s) = &sensors.optical {
            let lag = ((sensors.time - s.captured_at) / period).round();
            if lag >= 0.0 && (lag as usize) < self.filled {
                let i = (self.head + n - lag as usize) % n;
                let ep = s.position - self.history_p[i];
                let er = (s.orientation * self.history_q[i].inverse()).scaled_axis();
                self.offset_p = [ep.x, ep.y, ep.z];
                self.offset_r = [er.x, er.y, er.z];
                if !self.seen {
                    self.position.reset(self.offset_p);
                    self.rotation.reset(self.offset_r);
                    self.slow_p.reset(self.offset_p);
                    self.slow_r.reset(self.offset_r);
                    self.seen = true;
                }
                self.last_sample = sensors.time;
                self.lost = false;
            }
        }
        if self.seen && !self.lost {
            self.position.step(&self.offset_p);
            self.rotation.step(&self.offset_r);
            self.slow_p.step(&self.position.value());
            self.slow_r.step(&self.rotation.value());
        }
        let e = self.slow_p.value();
        let r = self.slow_r.value();
        let p = p_fk + Vector3::new(e[0], e[1], e[2]);
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(r[0], r[1], r[2])) * q_fk;
        (p, q)
    }
}

/// The run's controller state.
pub struct Executor<P: Reference> {
    model: RobotModel,
    config: ExecutorConfig,
    reference: P,
    period: f64,
    phase: Phase,
    phase_start: f64,
    plan_start: f64,
    approach: QuinticJointPath,
    q_start: Joints,
    joint: JointComputedTorque,
    task: TaskController,
    observer: MomentumObserver,
    friction: FrictionObserver,
    velocity: StateFilter<N_JOINTS>,
    optical: OpticalFusion,
    last_tau: Joints,
    last_mass: Option<JointMatrix>,
    hold_pose: Desired,
    retract_from: Desired,
    supervisor: ContactState,
    faults: Vec<Fault>,
}

/// Supervision memory between ticks.
#[derive(Clone, Copy, Debug, Default)]
struct ContactState {
    /// Plan time when the desired mode last fell back to 0.
    last_release: f64,
    /// Plan time when the mode last reached 1.
    full_since: Option<f64>,
    /// Contact found early: the pen may not go deeper along its axis than this.
    clamp: Option<f64>,
    /// Was the mode above zero at the last tick.
    in_contact_phase: bool,
    /// The touch-down whose tare is done.
    tared_for: f64,
    /// Ticks the estimated force has been over the contact threshold (or,
    /// while touching, under half of it).
    above: u32,
    /// Contact as the supervision sees it (with hysteresis).
    touch: bool,
    /// Contact was seen in the present contact phase.
    seen: bool,
    /// Plan time of the last tare.
    last_tare: f64,
    /// The press estimate, low-passed for the decisions.
    press_lp: f64,
}

impl ContactState {
    /// Contact with hysteresis: it begins when the (low-passed) estimate has
    /// been over `threshold` for 20 ms and ends when it has been under half
    /// of it for 20 ms, so that noise near the threshold does not toggle it.
    fn touching(&mut self, press: f64, threshold: f64, period: f64) -> bool {
        let switching = if self.touch {
            press < 0.5 * threshold
        } else {
            press > threshold
        };
        self.above = if switching { self.above + 1 } else { 0 };
        if self.above as f64 * period >= 20e-3 {
            self.touch = !self.touch;
            self.above = 0;
        }
        self.touch
    }
}

impl<P: Reference> Executor<P> {
    /// A run from the measured configuration `q0` to the plan's first
    /// configuration `q_start`, then along `reference`.
    pub fn new(
        model: RobotModel,
        config: ExecutorConfig,
        reference: P,
        period: f64,
        q0: Joints,
        q_start: Joints,
    ) -> Self {
        let approach = QuinticJointPath::new(
            q0,
            q_start,
            &config.approach_velocity,
            &config.approach_acceleration,
            1.0,
        );
        let centre =
            Joints::from_fn(|i, _| 0.5 * (model.limits().lower[i] + model.limits().upper[i]));
        let hold_pose = pose_of(&model, &q_start);
        Self {
            joint: JointComputedTorque::new(config.joint_gains, period),
            task: TaskController::new(config.task_gains, period, centre),
            observer: MomentumObserver::filtered(
                Joints::from_element(config.observer_gain),
                period,
                config.velocity_filter,
            ),
            friction: FrictionObserver::new(
                config.armature,
                Joints::from_element(config.friction_gain),
                period,
            ),
            velocity: StateFilter::new(config.velocity_filter, period, q0.into()),
            optical: OpticalFusion::new(&config, period),
            faults: Vec::with_capacity(64),
            model,
            reference,
            period,
            phase: Phase::Approach,
            phase_start: 0.0,
            plan_start: f64::INFINITY,
            approach,
            q_start,
            last_tau: Joints::zeros(),
            last_mass: None,
            hold_pose,
            retract_from: hold_pose,
            supervisor: ContactState {
                last_release: f64::NEG_INFINITY,
                tared_for: f64::NEG_INFINITY,
                last_tare: 0.0,
                ..ContactState::default()
            },
            config,
        }
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }
    /// Faults so far.
    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }
    /// Duration of the approach, s.
    pub fn approach_duration(&self) -> f64 {
        self.approach.duration()
    }
    /// Run time at which the plan started (infinite before).
    pub fn plan_start(&self) -> f64 {
        self.plan_start
    }
    /// The plan.
    pub fn reference(&self) -> &P {
        &self.reference
    }

    /// One control tick: the motor torques to command, and what was done.
    pub fn step(&mut self, s: &Sensors) -> (Joints, StepRecord) {
        let t = s.time;
        if !(s.q.iter().all(|v| v.is_finite()) && s.tau.iter().all(|v| v.is_finite())) {
            self.fault(t, FaultKind::NonFinite);
            return (
                Joints::zeros(),
                self.record(
                    s,
                    Joints::zeros(),
                    &Vector3::zeros(),
                    &Vector3::zeros(),
                    &Vector3::zeros(),
                    0.0,
                    0.0,
                ),
            );
        }
        self.velocity.step(&s.q.into());
        let qd = Joints::from(self.velocity.derivative());
        let q = s.q;
        let model = &self.model;
        let (pose, jacobian) = model.tool_pose_jacobian(&q);
        let p_fk = pose.translation;
        let q_fk =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(pose.rotation));
        let (p_opt, q_opt) = self.optical.step(s, self.period, &p_fk, &q_fk);
        let m_rigid = model.mass_matrix(&q);
        // n = C q̇ + g by one RNEA, and Cᵀq̇ = Ṁq̇ − Cq̇ (4.24) with Ṁ from
        // the mass matrices of consecutive ticks: the observer's one term
        // that needs C itself, for a third of the Coriolis matrix's cost;
        // Ṁ's first-order error at 8 kHz is far below the sensors' noise
        let n = model.rnea(&q, &qd, &Joints::zeros());
        let m_dot = match &self.last_mass {
            Some(prev) => (m_rigid - prev) / self.period,
            None => JointMatrix::zeros(),
        };
        self.last_mass = Some(m_rigid);
        // β − τ = Cᵀq̇ − g = Ṁq̇ − (Cq̇ + g) = Ṁq̇ − n: no separate g needed
        self.observer.step(&m_rigid, &qd, &(m_dot * qd - n), &s.tau);
        let jd = model.tool_jdot_qdot(&q, &qd);
        let force = self
            .observer
            .contact_force(&jacobian)
            .unwrap_or_else(Vector3::zeros);
        let tau_f = self.friction.step(&qd, &self.last_tau, &s.tau);
        let mut m = m_rigid;
        for i in 0..N_JOINTS {
            m[(i, i)] += self.config.armature[i];
        }
        let optical_control = self.config.mode == ControlMode::HybridOptical;
        let (p_ctrl, q_ctrl) = if optical_control {
            (p_opt, q_opt)
        } else {
            (p_fk, q_fk)
        };
        let axis = q_ctrl * Vector3::z();
        let press = -force.dot(&axis);
        self.watch_optical(t);
        let tau_d = match self.phase {
            Phase::Approach => {
                let target = self.approach.at(t - self.phase_start);
                let tau = self.joint.step(&target, &q, &qd, &m, &n);
                if t - self.phase_start >= self.approach.duration() {
                    self.phase = Phase::Settle;
                    self.phase_start = t;
                    self.task.reset();
                }
                tau
            }
            Phase::Settle | Phase::Draw | Phase::Hold | Phase::Retract => {
                let desired = self.desired_now(t, &p_ctrl, press);
                self.hold_pose = desired;
                let law = if self.config.mode == ControlMode::Motion || self.phase != Phase::Draw {
                    TaskLaw::Motion
                } else {
                    TaskLaw::Hybrid
                };
                let input = TaskInput {
                    q: &q,
                    qd: &qd,
                    position: p_ctrl,
                    orientation: q_ctrl,
                    m: &m,
                    n: &n,
                    jacobian: &jacobian,
                    jdot_qdot: &jd,
                    contact_force: force,
                };
                match self.task.step(law, &desired, &input) {
                    Ok(tau) => tau,
                    Err(_) => {
                        self.fault(t, FaultKind::Singular);
                        self.stop(t);
                        n - qd * 5.0
                    }
                }
            }
            Phase::Stopped | Phase::Done => {
                if self.phase == Phase::Stopped && t - self.phase_start > 0.3 {
                    self.phase = Phase::Done;
                }
                let damping = Joints::from_fn(|i, _| 10.0 * m[(i, i)]);
                n - qd.component_mul(&damping)
            }
        };
        let mut tau = tau_d + tau_f;
        if self.phase != Phase::Stopped && self.phase != Phase::Done {
            self.check_torque(t, &tau);
        }
        if self.phase == Phase::Stopped || self.phase == Phase::Done {
            tau = tau.zip_map(&self.config.torque_limit, |v, l| v.clamp(-l, l));
        }
        if !tau.iter().all(|v| v.is_finite()) {
            self.fault(t, FaultKind::NonFinite);
            self.stop(t);
            tau = Joints::zeros();
        }
        self.last_tau = tau;
        let e_o = q_ctrl.angle_to(&self.hold_pose.orientation);
        let rec = self.record(s, tau, &p_ctrl, &p_fk, &p_opt, press, e_o);
        (tau, rec)
    }

    #[allow(clippy::too_many_arguments)]
    fn record(
        &self,
        s: &Sensors,
        tau: Joints,
        p: &Vector3<f64>,
        p_fk: &Vector3<f64>,
        p_opt: &Vector3<f64>,
        press: f64,
        e_o: f64,
    ) -> StepRecord {
        StepRecord {
            phase: self.phase,
            plan_t: s.time - self.plan_start,
            tau,
            desired: self.hold_pose,
            position: *p,
            position_encoder: *p_fk,
            position_optical: *p_opt,
            orientation_error: e_o,
            press_force: press,
            residual: self.observer.external_torque().norm(),
        }
    }

    /// The desired state in the task-space phases, with the supervision
    /// applied in Draw.
    fn desired_now(&mut self, t: f64, p: &Vector3<f64>, press: f64) -> Desired {
        match self.phase {
            // in operational space at the plan's first pose, so that the
            // optical correction (a step of the calibration error) settles
            // before the plan starts; then the observer is tared
            Phase::Settle => {
                let d = at_rest(self.reference.sample(0.0));
                if t - self.phase_start >= self.config.settle_s {
                    self.observer.tare();
                    self.phase = Phase::Draw;
                    self.phase_start = t;
                    self.plan_start = t;
                }
                d
            }
            Phase::Draw => {
                let plan_t = t - self.plan_start;
                let mut d = self.reference.sample(plan_t.min(self.reference.duration()));
                self.supervise(t, plan_t, &mut d, p, press);
                if plan_t >= self.reference.duration() && self.phase == Phase::Draw {
                    self.phase = Phase::Hold;
                    self.phase_start = t;
                }
                d
            }
            Phase::Hold => {
                if t - self.phase_start >= self.config.settle_s {
                    self.phase = Phase::Done;
                }
                at_rest(self.hold_pose)
            }
            Phase::Retract => {
                let r = self.config.supervision;
                let x = ((t - self.phase_start) / r.retract_s).clamp(0.0, 1.0);
                if t - self.phase_start >= r.retract_s + self.config.settle_s {
                    self.phase = Phase::Done;
                }
                let mut d = self.retract_from;
                let axis = d.orientation * Vector3::z();
                d.position -=
                    axis * (r.retract_mm * 1e-3 * x * x * x * (10.0 + x * (-15.0 + 6.0 * x)));
                d
            }
            _ => self.hold_pose,
        }
    }

    /// Contact supervision in the Draw phase (see the module docs); may
    /// change `d` (early-contact clamp, motion-mode press depth) or start a
    /// retract.
    fn supervise(&mut self, t: f64, plan_t: f64, d: &mut Desired, p: &Vector3<f64>, press: f64) {
        let sup = self.config.supervision;
        let axis = d.orientation * Vector3::z();
        // contact is a force over the threshold, low-passed at 100 rad/s and
        // held for 20 ms, so that the observer's noise (model errors times the
        // arm's accelerations) and a dynamic transient do not count as one
        let lp = &mut self.supervisor.press_lp;
        *lp += (press - *lp) * (self.period / 0.01);
        let press = *lp;
        let contact = self
            .supervisor
            .touching(press, sup.contact_threshold_n, self.period);
        if press > sup.force_limit_n {
            self.fault(t, FaultKind::ForceLimit { force_n: press });
            return self.retract(t, p);
        }
        let cs = &mut self.supervisor;
        if d.mode > 0.0 {
            cs.clamp = None;
            if !cs.in_contact_phase {
                cs.in_contact_phase = true;
                cs.full_since = None;
                cs.seen = false;
            }
            cs.seen |= contact;
            if d.mode >= 1.0 && cs.full_since.is_none() {
                cs.full_since = Some(plan_t);
            }
            // the ramp after a stroke lets the force go on purpose
            let releasing = cs.full_since.is_some() && d.mode < 1.0;
            let past = (p - d.position).dot(&axis);
            let waited = !cs.seen
                && cs
                    .full_since
                    .is_some_and(|t0| plan_t - t0 > sup.contact_window_s);
            if !contact && !releasing && (past > sup.contact_tolerance_mm * 1e-3 || waited) {
                self.fault(
                    t,
                    FaultKind::NoContact {
                        past_m: past.max(0.0),
                    },
                );
                return self.retract(t, p);
            }
        } else {
            if cs.in_contact_phase {
                cs.in_contact_phase = false;
                cs.last_release = plan_t;
            }
            self.before_touchdown(t, plan_t, d, p, contact);
        }
        if self.config.mode == ControlMode::Motion {
            d.position += axis * (d.mode * self.config.press_depth_m);
        }
    }

    /// Mode 0: tare ahead of the next touch-down; an unexpected contact is
    /// either clamped (within the tolerance) or a fault.
    fn before_touchdown(
        &mut self,
        t: f64,
        plan_t: f64,
        d: &mut Desired,
        p: &Vector3<f64>,
        contact: bool,
    ) {
        let sup = self.config.supervision;
        let axis = d.orientation * Vector3::z();
        let Some((t_td, p_td)) = self.reference.next_touchdown(plan_t) else {
            return;
        };
        let cs = &mut self.supervisor;
        // the residual's offset (gravity-model error) drifts with the
        // configuration: tare in free flight every 0.5 s once the pen is off
        // the surface, and right before each touch-down
        let released = plan_t - cs.last_release > 0.3;
        let free = cs.clamp.is_none() && !contact && cs.above == 0;
        let lead = t_td - plan_t <= self.config.tare_lead_s && cs.tared_for != t_td;
        if free && (lead || (released && plan_t - cs.last_tare > 0.5)) {
            if lead {
                cs.tared_for = t_td;
            }
            cs.last_tare = plan_t;
            self.observer.tare();
        }
        if contact && released && cs.last_tare > cs.last_release {
            let before = (p_td - p).dot(&axis);
            if before > sup.contact_tolerance_mm * 1e-3 {
                self.fault(t, FaultKind::EarlyContact { before_m: before });
                return self.retract(t, p);
            }
            if cs.clamp.is_none() {
                cs.clamp = Some(p.dot(&axis));
            }
        }
        if let Some(limit) = cs.clamp {
            let depth = d.position.dot(&axis) - limit;
            if depth > 0.0 {
                d.position -= axis * depth;
            }
        }
    }

    fn retract(&mut self, t: f64, p: &Vector3<f64>) {
        let mut pose = self.hold_pose;
        pose.position = *p;
        self.retract_from = at_rest(pose);
        self.phase = Phase::Retract;
        self.phase_start = t;
        self.task.reset();
    }

    fn stop(&mut self, t: f64) {
        self.phase = Phase::Stopped;
        self.phase_start = t;
    }

    fn check_torque(&mut self, t: f64, tau: &Joints) {
        for i in 0..N_JOINTS {
            if tau[i].abs() > self.config.torque_limit[i] {
                self.fault(
                    t,
                    FaultKind::TorqueLimit {
                        joint: i + 1,
                        value: tau[i].abs(),
                    },
                );
                self.stop(t);
                return;
            }
        }
    }

    fn watch_optical(&mut self, t: f64) {
        let o = &mut self.optical;
        let timeout = self.config.supervision.optical_timeout_s;
        if self.config.mode == ControlMode::HybridOptical
            && o.seen
            && !o.lost
            && t - o.last_sample > timeout
        {
            o.lost = true;
            self.fault(t, FaultKind::OpticalLost);
        }
    }

    fn fault(&mut self, t: f64, kind: FaultKind) {
        if self.faults.len() < self.faults.capacity() {
            self.faults.push(Fault {
                t,
                plan_t: t - self.plan_start,
                kind,
            });
        }
    }

    /// The start configuration (the plan's first).
    pub fn q_start(&self) -> &Joints {
        &self.q_start
    }
}

/// `d` with every rate zeroed and the mode off.
fn at_rest(d: Desired) -> Desired {
    still(d.position, d.orientation)
}

/// The pen held at a pose, free.
fn still(position: Vector3<f64>, orientation: UnitQuaternion<f64>) -> Desired {
    Desired {
        position,
        orientation,
        velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
        acceleration: Vector3::zeros(),
        angular_acceleration: Vector3::zeros(),
        mode: 0.0,
        press_force: 0.0,
    }
}

fn pose_of(model: &RobotModel, q: &Joints) -> Desired {
    let pose = model.tool_pose(q);
    let r = Rotation3::from_matrix_unchecked(pose.rotation);
    still(pose.translation, UnitQuaternion::from_rotation_matrix(&r))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Holds one pose: no contact, no touch-down.
    struct Still(Desired);

    impl Reference for Still {
        fn duration(&self) -> f64 {
            1.0
        }
        fn sample(&mut self, _: f64) -> Desired {
            self.0
        }
        fn next_touchdown(&self, _: f64) -> Option<(f64, Vector3<f64>)> {
            None
        }
    }

    fn executor() -> (Executor<Still>, Joints) {
        let model = RobotModel::iiwa14();
        let q = Joints::from([0.1, 0.6, -0.1, -1.2, 0.2, 0.9, 0.0]);
        let still = Still(pose_of(&model, &q));
        let cfg = ExecutorConfig::new(&model, ControlMode::Hybrid);
        (Executor::new(model, cfg, still, 125e-6, q, q), q)
    }

    #[test]
    fn a_non_finite_sensor_value_stops_the_robot_with_zero_torque() {
        let (mut ex, q) = executor();
        let g = RobotModel::iiwa14().gravity_torques(&q);
        let mut s = Sensors {
            time: 0.0,
            q,
            tau: g,
            optical: None,
        };
        let (tau, _) = ex.step(&s);
        assert!(tau.iter().all(|v| v.is_finite()));
        s.time = 125e-6;
        s.q[3] = f64::NAN;
        let (tau, _) = ex.step(&s);
        assert_eq!(tau, Joints::zeros());
        assert_eq!(ex.faults()[0].kind, FaultKind::NonFinite);
        assert!(ex.faults()[0].kind.is_fatal());
    }

    /// At rest at the start pose with gravity read by the torque sensors,
    /// the first command is gravity compensation (the approach has zero
    /// error and zero desired acceleration).
    #[test]
    fn the_first_command_at_rest_is_gravity() {
        let (mut ex, q) = executor();
        let g = RobotModel::iiwa14().gravity_torques(&q);
        let s = Sensors {
            time: 0.0,
            q,
            tau: g,
            optical: None,
        };
        let (tau, rec) = ex.step(&s);
        assert_eq!(rec.phase, Phase::Approach);
        assert!((tau - g).norm() < 1e-9, "{tau} vs {g}");
    }
}
