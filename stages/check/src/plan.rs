//! The joint-space plan and the limit checks (see the crate docs).

use rayon::prelude::*;
use robodraw_path::{MAX_DURATION_S, Sample, TooLong, Trajectory};
use robodraw_runtime::interval::Interval;
use robodraw_runtime::nalgebra::{Matrix3, UnitQuaternion, Vector3};
use robodraw_runtime::path_ik::{Fork, Smoothing, box_filter, solve_path_smoothed};
use robodraw_runtime::{
    ArmPose, GlobalConfig, IkConfig, Joints, N_JOINTS, PathIkConfig, PathIkReason, RobotModel,
    Transform, unwrap_angles,
};
use schemars::JsonSchema;

use crate::between::{Block, Piece, Span, TORQUE_BLOCK, prove_block};
use serde::{Deserialize, Serialize};

/// Settings of the check.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckConfig {
    /// Sampling period of the trajectory, s.
    pub period: f64,
    /// The desired force may not exceed this, N (`force.limit_n`).
    pub force_limit: f64,
    /// Fraction of the velocity and torque limits a plan may use (1 = all).
    pub limit_fraction: f64,
}

impl Default for CheckConfig {
    /// 5 ms sampling (see the crate docs), the thesis's 10 N limit, and the
    /// full KUKA limits (the controller adds its own margin).
    fn default() -> Self {
        CheckConfig {
            period: 5e-3,
            force_limit: 10.0,
            limit_fraction: 1.0,
        }
    }
}

/// Artifact of `check`: the trajectory in joint space, sampled, and how
/// close it comes to each limit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JointPlan {
    /// Sampling period, s; sample k is at `k · period` (the last one at the
    /// trajectory's end).
    pub period: f64,
    /// Duration of the trajectory, s.
    pub duration: f64,
    /// Joint angles per sample, rad.
    pub joints: Vec<[f64; N_JOINTS]>,
    /// Arm angle ψ per sample, rad.
    pub arm_angles: Vec<f64>,
    /// The global configuration, signs of (q2, q4, q6), e.g. `(+-+)`.
    pub config: String,
    /// Peak use of each limit.
    pub peaks: Peaks,
    /// The trajectory these joints follow when the check re-timed the one
    /// it was given (`timing.method = "time_optimal"`); `None`: the given
    /// one (the `transform` artifact).
    pub retimed: Option<Trajectory>,
}

impl JointPlan {
    /// The trajectory the plan follows: the re-timed one, or `given`.
    pub fn trajectory<'a>(&'a self, given: &'a Trajectory) -> &'a Trajectory {
        self.retimed.as_ref().unwrap_or(given)
    }
}

/// Largest values over the plan, per joint, with the limits they are held to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Peaks {
    /// Largest |q̇|, rad/s: a proven upper bound over the whole motion,
    /// between samples too ([`crate::between`]).
    pub velocity: [f64; N_JOINTS],
    /// Velocity limits, rad/s.
    pub velocity_limit: [f64; N_JOINTS],
    /// Largest |τ|, N m, at the samples. Between them the torques are
    /// proven within the limits by interval bounds, which are wider than
    /// the torques and not reported.
    pub torque: [f64; N_JOINTS],
    /// Torque limits, N m.
    pub torque_limit: [f64; N_JOINTS],
    /// Smallest distance to a position limit, rad: a proven lower bound,
    /// between samples too.
    pub position_margin: [f64; N_JOINTS],
    /// Largest desired contact force, N.
    pub force: f64,
}

/// Why a plan is refused. Times are seconds into the trajectory; joints are
/// numbered 1–7 as on the robot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// The trajectory is empty or not finite.
    #[error(
        "the trajectory is empty or has non-finite values at t = {t:.3} s; rerun the transform stage"
    )]
    BadTrajectory {
        /// Where.
        t: f64,
    },
    /// The plan is too long to check (and to run). The wording is
    /// [`robodraw_path::TooLong`]'s, which `timing` (and the bound before
    /// `spline`) give for the same plan.
    #[error("{}", TooLong { duration_s: *duration_s, at_least: false })]
    TooLong {
        /// Duration of the plan, s.
        duration_s: f64,
    },
    /// The pen would go through the robot's mounting plane.
    #[error(
        "the object is behind the robot's base: at t = {t:.3} s the pen tip is at ({:.0}, {:.0}, {:.0}) mm in the base frame, \
         {depth_mm:.0} mm past the plane of its base plate ({mount} mount; the robot works at z > 0); check the object pose (pose.fixed, or pose.t_0_m with the measured pose)",
        point_mm[0], point_mm[1], point_mm[2]
    )]
    BehindBase {
        /// Where.
        t: f64,
        /// The pen tip, mm.
        point_mm: [f64; 3],
        /// How far past the plane, mm.
        depth_mm: f64,
        /// `floor` or `ceiling`.
        mount: &'static str,
    },
    /// No joint-space solution.
    #[error(
        "at t = {t:.3} s the robot cannot follow the pen: {reason}; move the object (pose.*) or the pattern (placement.*)"
    )]
    Unreachable {
        /// Where.
        t: f64,
        /// The IK's reason (out of reach, singular, blocked by joint limits, a jump).
        reason: String,
    },
    /// A joint would move faster than its limit.
    #[error(
        "at t = {t:.3} s joint {joint} would turn at {value:.3} rad/s, over its limit of {limit:.3} rad/s; lower path.speed_mm_s, path.travel_speed_mm_s or path.angular_speed_deg_s"
    )]
    Velocity {
        /// Where.
        t: f64,
        /// 1-based joint.
        joint: usize,
        /// |q̇|, rad/s.
        value: f64,
        /// Limit, rad/s.
        limit: f64,
    },
    /// A joint would need more torque than its limit.
    #[error(
        "at t = {t:.3} s joint {joint} would need {value:.1} N m, over its limit of {limit:.1} N m; lower path.accel_mm_s2 or force.target_n"
    )]
    Torque {
        /// Where.
        t: f64,
        /// 1-based joint.
        joint: usize,
        /// |τ|, N m.
        value: f64,
        /// Limit, N m.
        limit: f64,
    },
    /// A torque the samples keep within its limit may cross it between
    /// them: its bound over the motion between two samples (module
    /// `between`) stays over the limit after every halving.
    #[error(
        "between t = {t0:.4} and {t1:.4} s joint {joint} may need up to {bound:.1} N m, over its limit of {limit:.1} N m \
         (proven from the motion between two samples, which keep it); lower path.accel_mm_s2 or force.target_n"
    )]
    TorqueBetween {
        /// Start of the interval where the bound crosses the limit, s.
        t0: f64,
        /// Its end, s.
        t1: f64,
        /// 1-based joint.
        joint: usize,
        /// The bound of |τ| there, N m.
        bound: f64,
        /// Limit, N m.
        limit: f64,
    },
    /// No time law along the checked joint path keeps the limits
    /// (`timing.method = "time_optimal"`).
    #[error(
        "at t = {t:.3} s of the smooth plan (segment {segment}) no time law keeps the limits: {reason}; \
         the path itself needs more than the robot has there: move the object (pose.*) or the pattern (placement.*), or lower force.target_n"
    )]
    NoTimeLaw {
        /// Where, in the smooth plan, s.
        t: f64,
        /// Index of the trajectory segment.
        segment: usize,
        /// The solver's reason (the limit and joint).
        reason: String,
    },
    /// The re-timed laws do not fit the trajectory: a bug.
    #[error("re-timing the plan failed: {reason}; please report this")]
    Retime {
        /// What did not fit.
        reason: String,
    },
    /// The caller stopped the check ([`check_with`]'s `stop`): no verdict.
    #[error("the check was stopped before its end")]
    Stopped,
    /// The desired force exceeds the job's limit.
    #[error(
        "at t = {t:.3} s the desired contact force is {value:.2} N, over force.limit_n = {limit:.2} N"
    )]
    Force {
        /// Where.
        t: f64,
        /// |f_d|, N.
        value: f64,
        /// Limit, N.
        limit: f64,
    },
}

/// Asked between blocks of the check's work; `true` ends it with
/// [`CheckError::Stopped`]. Once `true` it must stay `true`.
pub type Stop<'a> = &'a (dyn Fn() -> bool + Sync);

/// A [`Stop`] that never stops.
pub fn never() -> bool {
    false
}

/// Checks `traj` for `model` and returns the joint plan, or the first violation.
pub fn check(
    traj: &Trajectory,
    model: &RobotModel,
    cfg: &CheckConfig,
) -> Result<JointPlan, CheckError> {
    check_with(traj, model, cfg, &never)
}

/// [`check`], asking `stop` between blocks of work (a few milliseconds
/// apart: every 4,096 samples of the sampling and the smoothing, every 512
/// of the limit checks, between the path IK's blocks). A check that is not
/// stopped answers exactly as [`check`]: the parallel chunks are judged in
/// order, and a violation is reported only when every chunk before it was
/// checked to its end.
pub fn check_with(
    traj: &Trajectory,
    model: &RobotModel,
    cfg: &CheckConfig,
    stop: Stop<'_>,
) -> Result<JointPlan, CheckError> {
    // Each sample is turned into what the check needs of it (its tool
    // pose and desired force) where it is sampled: the samples themselves
    // (208 bytes each, a gigabyte on a long plan) are never stored.
    let (times, poses, forces) = sample(traj, cfg.period)?;
    if stop() {
        return Err(CheckError::Stopped);
    }
    check_mount_side(model, &times, &poses)?;
    check_force(&times, &forces, cfg.force_limit)?;
    let ik = PathIkConfig {
        // ψ may move at up to 2 rad/s, and a joint "jumps" only beyond
        // three times its velocity limit: real speed violations are then
        // reported by the velocity check, with their joint and value.
        max_psi_step: 2.0 * cfg.period,
        max_joint_step: 3.0
            * model
                .limits()
                .velocity
                .iter()
                .copied()
                .fold(f64::MAX, f64::min)
            * cfg.period,
        ..PathIkConfig::default()
    };
    // The widest window is smoothed while ψ is tracked (with the tracker's
    // pose preparations); the narrower ones, where it misses, afterwards.
    let half = half_width(PSI_WINDOWS[0], cfg.period);
    let (solution, smoothing) =
        solve_path_smoothed(model, &poses, None, &ik, half, &Rayon { stop }).map_err(
            |e| match e.reason {
                PathIkReason::Stopped => CheckError::Stopped,
                reason => CheckError::Unreachable {
                    t: times[e.index],
                    reason: reason.to_string(),
                },
            },
        )?;
    let config = solution.config;
    let (joints, arm_angles) = match smoothing {
        Smoothing::Done(s) => (s.joints, s.arm_angles.into_iter().map(wrap_pi).collect()),
        other => {
            let first = usize::from(matches!(other, Smoothing::Missed));
            let halves: Vec<usize> = PSI_WINDOWS[first..]
                .iter()
                .map(|&w| half_width(w, cfg.period))
                .collect();
            smooth_arm_angle(
                model,
                &poses,
                &solution.arm_angles,
                config,
                &halves,
                &ik.ik,
                stop,
            )?
            .unwrap_or((solution.joints, solution.arm_angles))
        }
    };
    let mut peaks = Peaks {
        velocity: [0.0; N_JOINTS],
        velocity_limit: model.limits().velocity,
        torque: [0.0; N_JOINTS],
        torque_limit: model.limits().effort,
        position_margin: position_margins(model, &joints),
        force: forces.iter().map(|f| f.abs()).fold(0.0, f64::max),
    };
    // Velocities, accelerations and torques are independent per sample:
    // computed and judged in parallel chunks, each up to its first
    // violation; the first chunk with one has the plan's first violation,
    // and the peaks (maxima) are those of a sequential pass for any
    // thread count.
    let n = joints.len();
    let chunks: Vec<Result<Peaks, CheckError>> = (0..n.div_ceil(LIMIT_CHUNK))
        .into_par_iter()
        .map(|c| {
            if stop() {
                return Err(CheckError::Stopped);
            }
            let mut local = peaks.clone();
            let first = c * LIMIT_CHUNK;
            let mut before = (first > 0).then(|| derivatives(&joints, &times, first - 1));
            // the spans judged a block at a time (`start` is the block's
            // first span, span `k` running from sample k − 1 to k), in time
            // order with the samples
            let (mut block, mut start) = (Block::default(), first.max(1));
            let last = ((c + 1) * LIMIT_CHUNK).min(n);
            let spans =
                |ends: std::ops::Range<usize>| spans_between(&joints, &times, &forces, ends);
            for k in first..last {
                let (qd, qdd) = derivatives(&joints, &times, k);
                if let Some((qd0, qdd0)) = before {
                    let ends = [
                        (&joints[k - 1].into(), &qd0, &qdd0),
                        (&joints[k].into(), &qd, &qdd),
                    ];
                    block.add(&span(
                        [times[k - 1], times[k]],
                        ends,
                        [forces[k - 1], forces[k]],
                    ));
                }
                before = Some((qd, qdd));
                // τ = M q̈ + C q̇ + g − Jᵀ h_c (2.36, 4.21), h_c the desired
                // force along the pen axis (negative while pressing), taken
                // off the last link inside the RNEA
                let tau = model.rnea_pressing(&joints[k].into(), &qd, &qdd, forces[k]);
                let sample = check_velocity(model, cfg, times[k], &qd, &mut local)
                    .and_then(|()| check_torque(model, cfg, times[k], &tau, &mut local));
                if let Err(e) = sample {
                    // a violation between the block's earlier samples comes first
                    for span in spans(start..k + 1) {
                        check_between(model, cfg, &span, &mut local)?;
                    }
                    return Err(e);
                }
                if block.spans() == TORQUE_BLOCK {
                    check_block(model, cfg, &block, || spans(start..k + 1), &mut local)?;
                    (block, start) = (Block::default(), k + 1);
                }
            }
            check_block(model, cfg, &block, || spans(start..last), &mut local)?;
            Ok(local)
        })
        .collect();
    for chunk in chunks {
        let local = chunk?;
        for j in 0..N_JOINTS {
            peaks.velocity[j] = peaks.velocity[j].max(local.velocity[j]);
            peaks.torque[j] = peaks.torque[j].max(local.torque[j]);
            peaks.position_margin[j] = peaks.position_margin[j].min(local.position_margin[j]);
        }
    }
    Ok(JointPlan {
        period: cfg.period,
        duration: traj.duration(),
        joints,
        arm_angles,
        config: config.to_string(),
        peaks,
        retimed: None,
    })
}

/// [`Fork`] by `rayon::join`: the path IK's parallel parts on rayon's pool,
/// stopped by the check's [`Stop`].
struct Rayon<'a> {
    stop: Stop<'a>,
}

impl Fork for Rayon<'_> {
    fn join(&self, a: &mut (dyn FnMut() + Send), b: &mut (dyn FnMut() + Send)) {
        rayon::join(a, b);
    }

    fn stopped(&self) -> bool {
        (self.stop)()
    }
}

/// The joints and arm angles of the smoothed ψ(t).
type Smoothed = (Vec<[f64; N_JOINTS]>, Vec<f64>);

/// Smoothing windows tried for ψ(t), s, widest first (see [`smooth_arm_angle`]).
const PSI_WINDOWS: [f64; 4] = [0.8, 0.4, 0.2, 0.1];

/// The half-width in samples of a box filter `window` seconds wide.
fn half_width(window: f64, period: f64) -> usize {
    ((window / period) / 2.0).round() as usize
}

/// The path IK tracks ψ greedily, in steps of up to `max_psi_step` towards
/// the middle of the joint ranges; each step is a kink in q(t), i.e. a spike
/// in q̈ (hundreds of rad/s² at 5 ms). The executed motion must be C2 like
/// the Cartesian one, so ψ(t) is smoothed — three passes of a centred box
/// filter, ≈ a Gaussian — and every pose is solved again at the smoothed ψ
/// in the same configuration. The widest of the windows (`halves`: their
/// half-widths in samples) whose solution stays within the joint limits
/// wins; `None` if none does (the raw solution is kept and the
/// velocity/torque checks judge it). The widest of [`PSI_WINDOWS`] is
/// smoothed while ψ is tracked ([`solve_path_smoothed`]); this is for the
/// narrower ones, where it misses. [`CheckError::Stopped`] when `stop` says
/// so between chunks.
fn smooth_arm_angle(
    model: &RobotModel,
    poses: &[Transform],
    psi: &[f64],
    gc: GlobalConfig,
    halves: &[usize],
    ik: &IkConfig,
    stop: Stop<'_>,
) -> Result<Option<Smoothed>, CheckError> {
    /// Why a pose has no solution at the smoothed ψ.
    enum Miss {
        /// The pose cannot be prepared at all: no window helps.
        Pose,
        /// Not at this ψ: a narrower window may do.
        Psi,
        /// Not asked to the end.
        Stopped,
    }
    let unwrapped = unwrap_angles(psi);
    for &half in halves {
        let smooth = box_filter(&box_filter(&box_filter(&unwrapped, half), half), half);
        // Each pose is prepared where it is solved rather than all of them
        // kept for every window: an `ArmPose` is 632 bytes, gigabytes over the
        // millions of samples of a long plan, while preparing one costs
        // less than reading it back from memory. Usually the widest window
        // succeeds and every pose is prepared once, as before. Parallel in
        // index order: the same joints for any thread count.
        //
        // A pen at rest (the contact ramps, a third of a pen-plotter plan)
        // repeats its pose bit for bit, and a pose prepares to the same
        // `ArmPose`: each chunk reuses the last one while the pose repeats.
        // Solved in place, as in `sample`: no per-chunk vectors to join.
        let mut joints = vec![[0.0; N_JOINTS]; poses.len()];
        let misses: Vec<Miss> = joints
            .par_chunks_mut(CHUNK)
            .zip(poses.par_chunks(CHUNK).zip(smooth.par_chunks(CHUNK)))
            .filter_map(|(out, (poses, smooth))| {
                if stop() {
                    return Some(Miss::Stopped);
                }
                let mut last: Option<(&Transform, ArmPose)> = None;
                for ((q, pose), &p) in out.iter_mut().zip(poses).zip(smooth) {
                    let arm = match &mut last {
                        Some((prev, arm)) if same_bits(prev, pose) => arm,
                        _ => match ArmPose::new_for_elbow(model, pose, ik, gc.elbow) {
                            Ok(arm) => &last.insert((pose, arm)).1,
                            Err(_) => return Some(Miss::Pose),
                        },
                    };
                    match arm.solve_checked(p, gc) {
                        Ok(solved) => *q = solved.into(),
                        Err(_) => return Some(Miss::Psi),
                    }
                }
                None
            })
            .collect();
        // The same answer whichever chunks ran first: a pose that cannot be
        // prepared ends the search, a ψ that misses tries the next window.
        if misses.iter().any(|m| matches!(m, Miss::Stopped)) {
            return Err(CheckError::Stopped);
        }
        let joints = if misses.iter().any(|m| matches!(m, Miss::Pose)) {
            Err(Miss::Pose)
        } else if misses.is_empty() {
            Ok(joints)
        } else {
            Err(Miss::Psi)
        };
        match joints {
            Ok(joints) => {
                return Ok(Some((joints, smooth.iter().map(|&p| wrap_pi(p)).collect())));
            }
            Err(Miss::Pose) => return Ok(None),
            Err(_) => {}
        }
    }
    Ok(None)
}

/// Samples per parallel work item: large enough that scheduling costs
/// nothing, small enough that both cores stay busy to the end.
const CHUNK: usize = 4096;

/// Samples per parallel work item of the limit checks: each costs about a
/// microsecond (RNEA, the Jacobian while pressing), so a smaller item than
/// [`CHUNK`] still costs nothing to schedule and keeps both cores busy on a
/// plan of a few thousand samples (with 4096 the bench's 4,189 samples ran
/// on one core).
const LIMIT_CHUNK: usize = 512;

/// Whether two poses are the same bits (not only equal: `-0.0` and `0.0`
/// can give different angles).
fn same_bits(a: &Transform, b: &Transform) -> bool {
    let bits = |t: &Transform| {
        let mut v = [0u64; 12];
        for (k, x) in t.rotation.iter().chain(t.translation.iter()).enumerate() {
            v[k] = x.to_bits();
        }
        v
    };
    bits(a) == bits(b)
}

fn wrap_pi(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The sample times, tool poses and desired forces.
type Sampled = (Vec<f64>, Vec<Transform>, Vec<f64>);

/// Samples at `k · period` and at the end: the times, the tool poses and
/// the desired forces.
fn sample(traj: &Trajectory, period: f64) -> Result<Sampled, CheckError> {
    let duration = traj.duration();
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(CheckError::BadTrajectory { t: 0.0 });
    }
    if duration > MAX_DURATION_S {
        return Err(CheckError::TooLong {
            duration_s: duration,
        });
    }
    let n = (duration / period).floor() as usize;
    let mut times: Vec<f64> = (0..=n).map(|k| k as f64 * period).collect();
    if duration - times[n] > 1e-9 {
        times.push(duration);
    }
    // Chunks in parallel, each with its own cursor (whose first call finds
    // its piece by the index): every sample is the piece's polynomial at
    // its time, the same for any chunking or thread count. A sample with a
    // non-finite value is marked by a NaN force. Written into vectors of
    // the final length: collecting millions of samples would grow them by
    // doubling, copying half a gigabyte of poses on a long plan.
    let mut poses = vec![Transform::default(); times.len()];
    let mut forces = vec![0.0_f64; times.len()];
    poses
        .par_chunks_mut(CHUNK)
        .zip(forces.par_chunks_mut(CHUNK))
        .zip(times.par_chunks(CHUNK))
        .for_each(|((poses, forces), ts)| {
            let mut sampler = traj.sampler();
            for ((pose, force), &t) in poses.iter_mut().zip(forces).zip(ts) {
                let s = sampler.sample(t);
                *force = if finite(&s) { s.force } else { f64::NAN };
                *pose = tool_pose(&s);
            }
        });
    if let Some(k) = forces.iter().position(|f| f.is_nan()) {
        return Err(CheckError::BadTrajectory { t: times[k] });
    }
    Ok((times, poses, forces))
}

fn finite(s: &Sample) -> bool {
    s.position
        .iter()
        .chain(&s.orientation)
        .all(|v| v.is_finite())
        && s.force.is_finite()
}

fn tool_pose(s: &Sample) -> Transform {
    Transform::new(rotation(s), Vector3::from(s.position))
}

fn rotation(s: &Sample) -> Matrix3<f64> {
    let [w, x, y, z] = s.orientation;
    UnitQuaternion::from_quaternion(robodraw_runtime::nalgebra::Quaternion::new(w, x, y, z))
        .to_rotation_matrix()
        .into_inner()
}

/// The robot works on the +z side of its base plate, whatever its mounting:
/// a floor robot above it, a ceiling robot (base frame upside down, g along
/// +z, eq. 2.34) below the ceiling — +z in both cases.
fn check_mount_side(
    model: &RobotModel,
    times: &[f64],
    poses: &[Transform],
) -> Result<(), CheckError> {
    let mount = if model.gravity().z <= 0.0 {
        "floor"
    } else {
        "ceiling"
    };
    for (k, pose) in poses.iter().enumerate() {
        let p = pose.translation;
        if p.z < 0.0 {
            return Err(CheckError::BehindBase {
                t: times[k],
                point_mm: [p.x, p.y, p.z].map(|c| c * 1e3),
                depth_mm: -p.z * 1e3,
                mount,
            });
        }
    }
    Ok(())
}

fn check_force(times: &[f64], forces: &[f64], limit: f64) -> Result<(), CheckError> {
    match forces.iter().position(|f| f.abs() > limit + 1e-9) {
        Some(k) => Err(CheckError::Force {
            t: times[k],
            value: forces[k].abs(),
            limit,
        }),
        None => Ok(()),
    }
}

/// q̇ and q̈ of sample `k` by central differences on the (non-uniform at
/// the end) grid; one-sided at the ends, where the trajectory is at rest
/// anyway (q̈ = 0 there).
fn derivatives(joints: &[[f64; N_JOINTS]], t: &[f64], k: usize) -> (Joints, Joints) {
    let n = joints.len();
    let q = |i: usize| Joints::from(joints[i]);
    if n < 2 {
        return (Joints::zeros(), Joints::zeros());
    }
    let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
    let qd = (q(b) - q(a)) / (t[b] - t[a]);
    let qdd = if k >= 1 && k + 1 < n {
        let (h0, h1) = (t[k] - t[k - 1], t[k + 1] - t[k]);
        ((q(k + 1) - q(k)) / h1 - (q(k) - q(k - 1)) / h0) * (2.0 / (h0 + h1))
    } else {
        Joints::zeros()
    };
    (qd, qdd)
}

/// Smallest distance of the samples to a position limit (the pieces between
/// them lower it, [`check_between`]).
fn position_margins(model: &RobotModel, joints: &[[f64; N_JOINTS]]) -> [f64; N_JOINTS] {
    let l = model.limits();
    std::array::from_fn(|j| {
        joints
            .iter()
            .map(|q| (q[j] - l.lower[j]).min(l.upper[j] - q[j]))
            .fold(f64::MAX, f64::min)
    })
}

/// The joint motion between two samples (their times, `(q, q̇, q̈)` and
/// desired forces) as the pieces [`crate::between`] bounds.
fn span(times: [f64; 2], ends: [(&Joints, &Joints, &Joints); 2], forces: [f64; 2]) -> Span {
    let h = times[1] - times[0];
    Span {
        t0: times[0],
        pieces: std::array::from_fn(|j| {
            let state = |(q, qd, qdd): (&Joints, &Joints, &Joints)| [q[j], qd[j], qdd[j]];
            Piece {
                start: state(ends[0]),
                end: state(ends[1]),
                h,
            }
        }),
        force: Interval::new(forces[0], forces[1]),
    }
}

/// The spans ending at the samples `ends` (span `k` runs from sample
/// `k − 1` to `k`), rebuilt as the limit pass built them: for the rare
/// torque block whose box alone crosses a limit.
fn spans_between(
    joints: &[[f64; N_JOINTS]],
    times: &[f64],
    forces: &[f64],
    ends: std::ops::Range<usize>,
) -> Vec<Span> {
    ends.map(|k| {
        let (qd0, qdd0) = derivatives(joints, times, k - 1);
        let (qd, qdd) = derivatives(joints, times, k);
        let ends = [
            (&joints[k - 1].into(), &qd0, &qdd0),
            (&joints[k].into(), &qd, &qdd),
        ];
        span([times[k - 1], times[k]], ends, [forces[k - 1], forces[k]])
    })
    .collect()
}

/// The joint motion of a block of spans (`spans` rebuilds them), judged
/// by [`crate::between`]'s bounds: velocity against its limit, position
/// against the joint range, torques proven within theirs. The block's hulls
/// settle nearly every block at once; where they do not, its spans are
/// judged one by one ([`check_between`]). The position margins are the
/// pieces' proven ones.
fn check_block(
    model: &RobotModel,
    cfg: &CheckConfig,
    block: &Block,
    spans: impl Fn() -> Vec<Span>,
    peaks: &mut Peaks,
) -> Result<(), CheckError> {
    let l = model.limits();
    let within = |j: usize| {
        let (low, high) = block.position(j);
        block.speed(j) <= l.velocity[j] * cfg.limit_fraction
            && low >= l.lower[j]
            && high <= l.upper[j]
    };
    if block.spans() == 0 {
        return Ok(());
    }
    if (0..N_JOINTS).all(within) {
        for j in 0..N_JOINTS {
            let (low, high) = block.position(j);
            peaks.velocity[j] = peaks.velocity[j].max(block.speed(j));
            let margin = (l.upper[j] - high).min(low - l.lower[j]);
            peaks.position_margin[j] = peaks.position_margin[j].min(margin);
        }
        return check_torque_between(model, cfg, block, spans);
    }
    let rebuilt = spans();
    for span in &rebuilt {
        check_between(model, cfg, span, peaks)?;
    }
    check_torque_between(model, cfg, block, || rebuilt)
}

/// The joint motion of `span`, judged piece by piece by
/// [`crate::between`]'s bounds (see [`check_block`]).
fn check_between(
    model: &RobotModel,
    cfg: &CheckConfig,
    span: &Span,
    peaks: &mut Peaks,
) -> Result<(), CheckError> {
    let l = model.limits();
    let h = span.h();
    for (j, piece) in span.pieces.iter().enumerate() {
        let limit = l.velocity[j] * cfg.limit_fraction;
        // the hull alone settles most pieces
        let hull = Block::of_piece(piece);
        let ((low, high), speed) = (hull.position(0), hull.speed(0));
        if speed <= limit && low >= l.lower[j] && high <= l.upper[j] {
            peaks.velocity[j] = peaks.velocity[j].max(speed);
            let margin = (l.upper[j] - high).min(low - l.lower[j]);
            peaks.position_margin[j] = peaks.position_margin[j].min(margin);
            continue;
        }
        let speed = piece.max_speed(limit);
        peaks.velocity[j] = peaks.velocity[j].max(speed.value);
        if speed.value > limit {
            return Err(CheckError::Velocity {
                t: span.t0 + speed.at * h,
                joint: j + 1,
                value: speed.value,
                limit,
            });
        }
        let (below, above) = piece.position_extremes(l.lower[j], l.upper[j]);
        let margin = (l.upper[j] - above.value).min(-below.value - l.lower[j]);
        peaks.position_margin[j] = peaks.position_margin[j].min(margin);
        if margin < 0.0 {
            let (at, value) = if above.value > l.upper[j] {
                (above.at, above.value)
            } else {
                (below.at, -below.value)
            };
            return Err(CheckError::Unreachable {
                t: span.t0 + at * h,
                reason: format!(
                    "joint {} would pass its range [{:.3}, {:.3}] rad between samples, reaching {value:.3} rad",
                    j + 1,
                    l.lower[j],
                    l.upper[j]
                ),
            });
        }
    }
    Ok(())
}

/// The torques of `block` (whose spans `spans` rebuilds), proven within
/// the limits by [`prove_block`] (the samples themselves are
/// [`check_torque`]'s).
fn check_torque_between(
    model: &RobotModel,
    cfg: &CheckConfig,
    block: &Block,
    spans: impl FnOnce() -> Vec<Span>,
) -> Result<(), CheckError> {
    let limit = model.limits().effort.map(|e| e * cfg.limit_fraction);
    prove_block(model, block, &limit, spans).map_err(|over| CheckError::TorqueBetween {
        t0: over.t0,
        t1: over.t1,
        joint: over.joint + 1,
        bound: over.bound,
        limit: limit[over.joint],
    })
}

fn check_velocity(
    model: &RobotModel,
    cfg: &CheckConfig,
    t: f64,
    qd: &Joints,
    peaks: &mut Peaks,
) -> Result<(), CheckError> {
    for j in 0..N_JOINTS {
        let (v, limit) = (qd[j].abs(), model.limits().velocity[j] * cfg.limit_fraction);
        peaks.velocity[j] = peaks.velocity[j].max(v);
        if v > limit {
            return Err(CheckError::Velocity {
                t,
                joint: j + 1,
                value: v,
                limit,
            });
        }
    }
    Ok(())
}

fn check_torque(
    model: &RobotModel,
    cfg: &CheckConfig,
    t: f64,
    tau: &Joints,
    peaks: &mut Peaks,
) -> Result<(), CheckError> {
    for j in 0..N_JOINTS {
        let (v, limit) = (tau[j].abs(), model.limits().effort[j] * cfg.limit_fraction);
        peaks.torque[j] = peaks.torque[j].max(v);
        if v > limit {
            return Err(CheckError::Torque {
                t,
                joint: j + 1,
                value: v,
                limit,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use robodraw_runtime::nalgebra::Vector6;

    #[test]
    fn pressing_changes_the_torques_by_the_transposed_jacobian() {
        let model = RobotModel::iiwa14();
        let q = Joints::from_column_slice(&[0.1, 0.6, 0.0, -1.2, 0.0, 1.0, 0.0]);
        let z = Joints::zeros();
        let free = model.rnea_pressing(&q, &z, &z, 0.0);
        assert_eq!(free, model.rnea(&q, &z, &z));
        let pressed = model.rnea_pressing(&q, &z, &z, -10.0);
        // The surface pushes the pen back along its axis with 10 N.
        let f = model.tool_pose(&q).rotation.column(2) * -10.0;
        let h = Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0);
        let expected = free - model.tool_jacobian(&q).transpose() * h;
        assert!((pressed - expected).norm() < 1e-9);
        assert!(
            (pressed - free).norm() > 1.0,
            "the contact force matters: {}",
            (pressed - free).norm()
        );
    }

    fn empty_peaks(model: &RobotModel) -> Peaks {
        Peaks {
            velocity: [0.0; N_JOINTS],
            velocity_limit: model.limits().velocity,
            torque: [0.0; N_JOINTS],
            torque_limit: model.limits().effort,
            position_margin: [f64::MAX; N_JOINTS],
            force: 0.0,
        }
    }

    #[test]
    fn a_block_is_judged_as_its_spans_one_by_one() {
        let (model, cfg) = (RobotModel::iiwa14(), CheckConfig::default());
        // every joint swinging at its own pace, sampled every 5 ms
        let state = |t: f64| {
            let q = Joints::from_fn(|j, _| 0.3 * (t * (1.0 + 0.3 * j as f64)).sin());
            let qd = Joints::from_fn(|j, _| {
                let w = 1.0 + 0.3 * j as f64;
                0.3 * w * (t * w).cos()
            });
            let qdd = Joints::from_fn(|j, _| {
                let w = 1.0 + 0.3 * j as f64;
                -0.3 * w * w * (t * w).sin()
            });
            (q, qd, qdd)
        };
        let mut spans: Vec<Span> = (0..TORQUE_BLOCK)
            .map(|k| {
                let t = [k as f64 * 0.005, (k + 1) as f64 * 0.005];
                let (a, b) = (state(t[0]), state(t[1]));
                span(t, [(&a.0, &a.1, &a.2), (&b.0, &b.1, &b.2)], [-4.0, -4.0])
            })
            .collect();
        let mut whole = empty_peaks(&model);
        check_block(
            &model,
            &cfg,
            &Block::of(&spans),
            || spans.clone(),
            &mut whole,
        )
        .unwrap();
        let mut one_by_one = empty_peaks(&model);
        for span in &spans {
            check_between(&model, &cfg, span, &mut one_by_one).unwrap();
        }
        assert_eq!(whole, one_by_one);
        assert!(whole.velocity.iter().all(|&v| v > 0.2), "{whole:?}");
        // joint 1 at rest in the middle, 5 mrad in 5 ms: over its speed
        // limit between those two samples only, and refused there
        let (z, mut q1) = (Joints::zeros(), Joints::zeros());
        q1[0] = 0.005;
        spans[100] = span([0.5, 0.505], [(&z, &z, &z), (&q1, &z, &z)], [-4.0, -4.0]);
        let mut peaks = empty_peaks(&model);
        match check_block(
            &model,
            &cfg,
            &Block::of(&spans),
            || spans.clone(),
            &mut peaks,
        ) {
            Err(CheckError::Velocity { t, joint: 1, .. }) => {
                assert!((0.5..0.505).contains(&t), "at {t}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_speed_reached_only_between_two_samples_is_refused_there() {
        // joint 1 at rest at both samples, 5 mrad apart in 5 ms: the
        // quintic between them peaks at 15/8 · 1 rad/s in the middle, over
        // the 1.48 rad/s limit that both samples keep
        let (model, cfg) = (RobotModel::iiwa14(), CheckConfig::default());
        let (q0, mut q1) = (Joints::zeros(), Joints::zeros());
        q1[0] = 0.005;
        let z = Joints::zeros();
        let mut peaks = empty_peaks(&model);
        let span = span([1.0, 1.005], [(&q0, &z, &z), (&q1, &z, &z)], [0.0, 0.0]);
        let e = check_between(&model, &cfg, &span, &mut peaks);
        match e {
            Err(CheckError::Velocity {
                t, joint: 1, value, ..
            }) => {
                assert!((1.0..1.005).contains(&t), "at {t}");
                assert!((1.875..1.9).contains(&value), "{value}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_torque_reached_only_between_two_samples_is_refused_there() {
        // Joint 2 (carrying the whole arm, stretched out horizontally) at
        // rest at both samples, 40 mrad apart in 20 ms: the quintic between
        // them accelerates at up to 10/√3 · 0.04 / 0.02² ≈ 577 rad/s² in the
        // first and last quarters. The samples have q̈ = 0 and only gravity's
        // torque; between them the inertia's needs more than any limit.
        let (model, cfg) = (RobotModel::iiwa14(), CheckConfig::default());
        let mut q0 = Joints::zeros();
        q0[1] = std::f64::consts::FRAC_PI_2;
        let mut q1 = q0;
        q1[1] += 0.04;
        let z = Joints::zeros();
        let limit = model.limits().effort.map(|e| e * cfg.limit_fraction);
        let at_rest = |q: &Joints| model.rnea(q, &z, &z);
        for q in [&q0, &q1] {
            assert!(at_rest(q).iter().zip(&limit).all(|(t, l)| t.abs() < *l));
        }
        let fast = span([2.0, 2.02], [(&q0, &z, &z), (&q1, &z, &z)], [0.0, 0.0]);
        match check_torque_between(&model, &cfg, &Block::of(&[fast]), || vec![fast]) {
            Err(CheckError::TorqueBetween {
                t0,
                t1,
                joint: 2,
                bound,
                limit,
            }) => {
                assert!(2.0 <= t0 && t0 < t1 && t1 <= 2.02, "{t0}..{t1}");
                assert!(bound > limit, "{bound} vs {limit}");
            }
            other => panic!("{other:?}"),
        }
        // the same motion in 2 s (q̈ ≈ 0.06 rad/s²) is proven
        let slow = span([2.0, 4.0], [(&q0, &z, &z), (&q1, &z, &z)], [0.0, 0.0]);
        check_torque_between(&model, &cfg, &Block::of(&[slow]), || vec![slow]).unwrap();
    }

    #[test]
    fn the_proven_peaks_cover_the_velocities_sampled_five_times_denser() {
        let (traj, model) = (
            robodraw_path::fixtures::plane_trajectory(),
            RobotModel::iiwa14(),
        );
        let coarse = check(&traj, &model, &CheckConfig::default()).unwrap();
        let period = 1e-3;
        let dense = check(
            &traj,
            &model,
            &CheckConfig {
                period,
                ..CheckConfig::default()
            },
        )
        .unwrap();
        let q = &dense.joints;
        for j in 0..N_JOINTS {
            let sampled = (1..q.len() - 1)
                .map(|k| ((q[k + 1][j] - q[k - 1][j]) / (2.0 * period)).abs())
                .fold(0.0, f64::max);
            let bound = coarse.peaks.velocity[j];
            // the 1 ms differences are within O(Δt²) of the motion itself
            assert!(
                sampled <= bound + 1e-4,
                "joint {}: {sampled} at 1 ms over the bound {bound}",
                j + 1
            );
            assert!(
                bound <= 1.05 * sampled + 1e-3,
                "joint {}: a loose bound {bound} for {sampled}",
                j + 1
            );
        }
    }

    #[test]
    fn unwrap_removes_two_pi_jumps() {
        let u = unwrap_angles(&[3.1, -3.1, -3.0]);
        assert!((u[1] - (2.0 * std::f64::consts::PI - 3.1)).abs() < 1e-12);
        assert!(u.windows(2).all(|w| (w[1] - w[0]).abs() < 0.2));
    }
}
