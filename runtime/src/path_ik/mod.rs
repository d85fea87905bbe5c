//! IK along a path: one global configuration and a continuous arm angle for a
//! whole trajectory of pen-tip poses (what the engine's `check` stage runs).
//!
//! Design: the global configuration (GC) cannot change along a path without
//! passing through a singularity, so one GC is chosen for the whole path;
//! the arm angle ψ (2.1.2) is then chosen in two passes — a coarse *plan*
//! over the whole path, then *tracking* pose by pose.
//!
//! **Cost of a configuration** (C1). For the joints `q` of a pose at some ψ,
//!
//! ```text
//! c(q) = Σ_{i=1..7} r_i / d_i  +  k_s · Σ_{j ∈ {2, 6}} r_j · (1 / |sin q_j| − 1)        (C1)
//! ```
//!
//! with `r_i = q_i,max − q_i,min` the range and `d_i` the distance to the
//! nearer limit. The first sum is the joint-limit barrier (2 per joint at
//! mid-range, `r/d` near a limit). The second is the singularity barrier of
//! the two hinges ψ can move: at q6 = 0 axes 5 and 7 line up (q2 = 0: axes 1
//! and 3), the spherical wrist's (shoulder's) Jacobian has determinant
//! ±sin q6 (±sin q2), and with ψ prescribed the pivots q5, q7 (q1, q3) turn
//! at `1/|sin q_j|` times the angular velocity they have to produce — the
//! term is that amplification minus one (1.0 at 30°, 0.41 at 45°, 0.15 at
//! 60°). Why this form: near 0 it is `≈ k_s r_j / |q_j|`, so with `k_s = 1`
//! the singular angle repels exactly like a joint limit at the same angular
//! distance and the two barriers are on one scale; it is 0 with zero slope
//! at 90°, where the wrist is best conditioned, so it pulls nowhere there;
//! between 90° and the 120° limit it rises gently (0.15 `k_s r`), the same
//! way as the limit barrier. It is not a 15–20° dead zone because the
//! damage starts earlier: in the bunny job that motivated it (Stanford bunny
//! at (650, 0, 24) mm, a 30 mm smiley) the wrist was at q6 = 30°, not near
//! 0, when q5 and q7 turned at 1.16 and 1.30 rad/s in opposite directions
//! for a 19 mm/s pen. `k_s = 2` (the default) was measured on that job at
//! 20 object positions (x 550–700 mm, y ±150 mm) and the repository's three
//! jobs: the sum over the 23 plans of the peak speed of the ψ-dependent
//! joints (all but q4), in % of the limits, was 1360 with `k_s = 0`, 1117
//! with 1, 1020 with 2 and 992 with 3, the last at up to 1° less limit
//! margin; the closest |q6| rose from 17° to 33°.
//! The elbow (q4 = 0) is not in C1: q4 is fixed by the shoulder–wrist
//! distance (2.13), whatever ψ, and so is the shoulder singularity of ψ
//! itself (wrist centre on axis 1), which [`ArmPose::new`] refuses.
//!
//! **Plan** (C2). Stages are every `M`-th pose (and the last), the
//! arm angles of a stage are a 5° grid, and among the grid paths whose
//! steps a tracker can follow (ψ moves at most a quarter of `max_psi_step`
//! per pose, no joint jumps) dynamic programming finds the one minimising
//!
//! ```text
//! J = Δt Σ_s M_s c(q_s)  +  λ Σ_s Σ_i |q_{s,i} − q_{s−1,i}| / v_i                      (C2)
//! ```
//!
//! — the cost integrated over time (`M_s` poses of `Δt` per stage) plus `λ`
//! times the joint travel in seconds at the velocity limits `v_i`. The second
//! term is what keeps ψ still where moving it gains little (it counts the
//! joint motion ψ causes, amplified near a singularity exactly as the real
//! motion is), and it is why the plan is global rather than a local
//! look-ahead. Measured failures of the one-pose greedy rule with C1: in
//! the rabbit job the minimum of C1 over ψ moved from 1.10 to 0.30 rad
//! between t = 6.15 and 6.55 s while its value changed by 3 %, and the
//! tracker chased it at the full 2 rad/s (j7 at 70 % of its limit); where
//! the pen axis lies in the arm plane, q6(ψ) is extremal so `∂c/∂ψ = 0` and
//! no local rule knows which way to leave, even with the wrist singularity
//! straight ahead (the planar sweep of `tests/path_singularity.rs`); and a
//! feasible corridor opening beyond a blocked region is invisible to it. A
//! look-ahead scoring each candidate also 30–400 poses ahead changed the
//! peak speeds by −4…+4 points, no better than none. `λ = 2`: with `λ = 1`
//! the rabbit job's ψ still swung (j5 at 52 %, 46 % with 2); `λ = 5`
//! took 1–2° of limit margin for no lower peaks. Every GC feasible at the first
//! pose is planned in the same pass (one solve per elbow sign and grid
//! cell; the other GCs are its flips, 2.23).
//!
//! **Tracking**. At each pose ψ steps (by at most
//! `max_psi_step`) towards the plan; where the plan's ψ is not valid (a limit
//! between grid points or stages) or would be a joint jump, the greedy step
//! is taken instead: of `ψ, ψ ± δ/2, ψ ± δ` the valid, continuous one with
//! the lowest C1, staying put unless a move lowers it by a relative 1e-4
//! (hysteresis against chatter). When no candidate is valid (a limit sweeps
//! over ψ faster than δ), ψ moves to the nearest feasible angle
//! ([`ArmPose::feasible_arm_angles`]), `limit_inset` inside its interval; if
//! that needs a joint step over `max_joint_step`, or no ψ is feasible, the
//! path fails at that index with the joints that block it. So ψ never jumps.
//!
//! **Choice of the GC.** Without a start configuration, the GCs feasible at
//! the first pose are tried cheapest plan first, then those without a plan
//! (no grid path: an unreachable pose, or a corridor narrower than the grid),
//! tracked greedily from their best first-pose ψ (5° grid plus the feasible
//! intervals' midpoints) — these name the first pose that fails and why.
//! The first GC that carries through the whole path wins. With a start
//! configuration, its GC and ψ are kept and the plan starts there.

mod cost;
mod plan;
mod smooth;
mod track;

pub use smooth::{SmoothedPath, Smoothing, box_filter};

use crate::ik::{
    ArmPose, ConfigError, FeasibleArmAngles, GlobalConfig, IkConfig, IkError, arm_angle,
};
use crate::model::{Joints, RobotModel};
use crate::spatial::Transform;
use crate::urdf::N_JOINTS;
use cost::ArmAngleCost;
use plan::{Plan, PlanWeights, Stages};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};
use track::Course;

/// Settings of [`solve_path`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PathIkConfig {
    /// Tolerances of the single-pose IK.
    pub ik: IkConfig,
    /// Largest change of ψ between consecutive poses while tracking (rad).
    pub max_psi_step: f64,
    /// Largest change of any joint between consecutive poses; more is a jump (rad).
    pub max_joint_step: f64,
    /// How far inside a feasible ψ interval to go when ψ must be moved (rad).
    pub limit_inset: f64,
    /// Weight `k_s` of the singularity barrier against the limit barrier
    /// (module doc, eq. C1): 1 makes q2 = 0 and q6 = 0 repel like a joint
    /// limit at the same angular distance; 0 scores joint limits only.
    pub singularity_weight: f64,
    /// Weight `λ` of joint travel against the cost integral in the plan
    /// (module doc, eq. C2): one second of travel at the velocity limits,
    /// summed over the joints, is worth `λ` units of cost held for 1 s.
    pub travel_weight: f64,
    /// Time between consecutive poses `Δt` (s); it only weighs the cost
    /// integral against joint travel in the plan (eq. C2).
    pub pose_period: f64,
}

impl Default for PathIkConfig {
    /// δψ 1 mrad, joint step 0.05 rad, inset 10 mrad: at the 1–10 ms pose
    /// spacing of a timed path that is a voluntary ψ̇ ≤ 0.1–1 rad/s and a
    /// jump threshold of 5–50 rad/s, far above the iiwa's 1.3–2.4 rad/s
    /// limits. A caller that knows the spacing Δt should set
    /// `max_psi_step = ψ̇_max Δt`, `max_joint_step` from the velocity limits
    /// and `pose_period = Δt` (the default, 5 ms, is the `check` stage's).
    /// `k_s = 2`, `λ = 2`: see the module doc.
    fn default() -> Self {
        Self {
            ik: IkConfig::default(),
            max_psi_step: 1e-3,
            max_joint_step: 0.05,
            limit_inset: 1e-2,
            singularity_weight: 2.0,
            travel_weight: 2.0,
            pose_period: 5e-3,
        }
    }
}

/// Joint-space solution of a path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PathIkSolution {
    /// Joint angles per pose (rad).
    pub joints: Vec<[f64; N_JOINTS]>,
    /// Arm angle per pose (rad).
    pub arm_angles: Vec<f64>,
    /// The global configuration of the whole path.
    pub config: GlobalConfig,
}

/// Why a path has no joint-space solution.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum PathIkReason {
    /// The pose itself is out of reach or singular.
    #[error(transparent)]
    Unreachable(#[from] IkError),
    /// Every arm angle is blocked for the configuration.
    #[error("configuration {config}: every arm angle is blocked by joint(s) {joints:?}")]
    Blocked {
        /// The configuration tracked.
        config: GlobalConfig,
        /// 1-based joints whose limits (or singularity, for 2 and 6) block ψ.
        joints: Vec<usize>,
    },
    /// Staying feasible needs a jump in joint space.
    #[error(
        "configuration {config}: joint {joint} would jump by {step:.4} rad between consecutive poses (more than {max:.4}); near a singularity or a limit"
    )]
    Jump {
        /// The configuration tracked.
        config: GlobalConfig,
        /// 1-based joint.
        joint: usize,
        /// The step (rad).
        step: f64,
        /// The allowed step (rad).
        max: f64,
    },
    /// The start configuration is singular or outside the limits.
    #[error("start configuration: {0}")]
    Start(ConfigError),
    /// The caller stopped the solve ([`Fork::stopped`]); `index` is where.
    #[error("stopped by the caller")]
    Stopped,
}

/// A path IK failure at pose `index`.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[error("pose {index}: {reason}")]
pub struct PathIkError {
    /// 0-based index of the first pose that fails.
    pub index: usize,
    /// Why.
    pub reason: PathIkReason,
}

/// Runs two closures, possibly at the same time: how [`solve_path_with`]
/// uses more than one thread without the runtime depending on a thread
/// pool (the `check` stage passes `rayon::join`). Results never depend on
/// whether or how the two run in parallel.
pub trait Fork: Sync {
    /// Runs `a` and `b` and returns when both are done.
    fn join(&self, a: &mut (dyn FnMut() + Send), b: &mut (dyn FnMut() + Send));

    /// Asked between blocks of work (every 512 plan stages, every 8,192
    /// tracked poses): `true` ends the solve there with
    /// [`PathIkReason::Stopped`], so a caller that no longer wants the
    /// answer (the pad, when a newer edit comes) gets its threads back
    /// within milliseconds. Once `true` it must stay `true`. Never by default.
    fn stopped(&self) -> bool {
        false
    }
}

/// [`Fork`] on the calling thread: `a`, then `b`.
pub struct Sequential;

impl Fork for Sequential {
    fn join(&self, a: &mut (dyn FnMut() + Send), b: &mut (dyn FnMut() + Send)) {
        a();
        b();
    }
}

/// Calls `f(first, chunk)` on chunks of at most `grain` items of `out`
/// (`first`: the index of the chunk's first item, counting from `offset`),
/// split in halves by `fork`.
pub(crate) fn fill<T: Send>(
    fork: &dyn Fork,
    out: &mut [T],
    offset: usize,
    grain: usize,
    f: &(dyn Fn(usize, &mut [T]) + Sync),
) {
    if out.len() <= grain.max(1) {
        if !out.is_empty() {
            f(offset, out);
        }
        return;
    }
    let mid = out.len() / 2;
    let (l, r) = out.split_at_mut(mid);
    fork.join(&mut || fill(fork, l, offset, grain, f), &mut || {
        fill(fork, r, offset + mid, grain, f)
    });
}

/// Solves a whole path of pen-tip poses `T_0_e` (see the module doc).
/// `start`: the robot's configuration before the first pose, if known.
/// On the calling thread; [`solve_path_with`] gives the same result on more.
pub fn solve_path(
    model: &RobotModel,
    poses: &[Transform],
    start: Option<&Joints>,
    cfg: &PathIkConfig,
) -> Result<PathIkSolution, PathIkError> {
    solve_path_with(model, poses, start, cfg, &Sequential)
}

/// [`solve_path`], with the work that does not depend on the order (the
/// plan's grid solutions, the tracker's pose preparation) spread by `fork`.
/// The same result, bit for bit, for any `fork`.
pub fn solve_path_with(
    model: &RobotModel,
    poses: &[Transform],
    start: Option<&Joints>,
    cfg: &PathIkConfig,
    fork: &dyn Fork,
) -> Result<PathIkSolution, PathIkError> {
    solve_path_smoothed(model, poses, start, cfg, 0, fork).map(|(solution, _)| solution)
}

/// [`solve_path_with`], and the tracked ψ smoothed by three passes of
/// [`box_filter`] of half-width `smooth_half` poses with every pose solved
/// again at it, block by block while ψ is tracked, with the poses the
/// tracker has prepared: the same bits as smoothing the solution's arm
/// angles afterwards. [`Smoothing`] says whether that was done, missed (a
/// pose has no valid solution at its smoothed ψ) or not tried
/// (`smooth_half` 0, or a window too wide for the tracker's blocks).
pub fn solve_path_smoothed(
    model: &RobotModel,
    poses: &[Transform],
    start: Option<&Joints>,
    cfg: &PathIkConfig,
    smooth_half: usize,
    fork: &dyn Fork,
) -> Result<(PathIkSolution, Smoothing), PathIkError> {
    if poses.is_empty() {
        let solution = PathIkSolution {
            joints: Vec::new(),
            arm_angles: Vec::new(),
            config: GlobalConfig::ALL[0],
        };
        return Ok((solution, Smoothing::NotTried));
    }
    let cost = ArmAngleCost::new(model.limits(), cfg.singularity_weight);
    let path = Path {
        model,
        poses,
        cfg,
        stages: Stages::new(model, poses, cfg, fork),
        smooth_half,
        weights: PlanWeights {
            cost,
            inverse_velocity: model.limits().velocity.map(|v| {
                if v > 0.0 && v.is_finite() {
                    1.0 / v
                } else {
                    0.0
                }
            }),
            travel_weight: cfg.travel_weight,
            period: cfg.pose_period,
            max_joint_step: cfg.max_joint_step,
        },
    };
    match start {
        Some(q0) => path.solve_from(q0, fork),
        None => path.solve_free(fork),
    }
}

/// A path's solution and its smoothing, or where it fails.
type Solved = Result<(PathIkSolution, Smoothing), PathIkError>;

/// One call of [`solve_path`]: the path and what every configuration shares.
struct Path<'a> {
    model: &'a RobotModel,
    poses: &'a [Transform],
    cfg: &'a PathIkConfig,
    stages: Stages,
    smooth_half: usize,
    weights: PlanWeights,
}

impl Path<'_> {
    /// From a known start configuration: its GC, a plan from its ψ.
    fn solve_from(&self, q0: &Joints, fork: &dyn Fork) -> Solved {
        let at0 = |reason| PathIkError { index: 0, reason };
        let gc = GlobalConfig::of(q0).ok_or_else(|| {
            at0(PathIkReason::Start(ConfigError::Singular {
                joint: [2, 4, 6]
                    .into_iter()
                    .find(|&j| q0[j - 1] == 0.0)
                    .unwrap_or(2),
                angle: 0.0,
            }))
        })?;
        check_start(self.model, q0, self.cfg).map_err(at0)?;
        let psi0 = arm_angle(self.model, q0);
        let start = Some((psi0, q0));
        let plan = plan::plan(
            &self.stages,
            self.poses.len(),
            &[gc],
            start,
            &self.weights,
            fork,
        )
        .map_err(|plan::Stopped| at0(PathIkReason::Stopped))?
        .pop()
        .flatten();
        self.track(gc, psi0, Some(*q0), plan.as_ref(), fork)
    }

    /// Without a start: every GC feasible at the first pose, cheapest plan
    /// first, then those without a plan (module doc).
    fn solve_free(&self, fork: &dyn Fork) -> Solved {
        let at0 = |reason| PathIkError { index: 0, reason };
        let arm =
            ArmPose::new(self.model, &self.poses[0], &self.cfg.ik).map_err(|e| at0(e.into()))?;
        let starts = start_candidates(&arm, &self.weights.cost).map_err(at0)?;
        let gcs: Vec<GlobalConfig> = starts.iter().map(|s| s.gc).collect();
        let plans = plan::plan(
            &self.stages,
            self.poses.len(),
            &gcs,
            None,
            &self.weights,
            fork,
        )
        .map_err(|plan::Stopped| at0(PathIkReason::Stopped))?;
        let mut ranked: Vec<(Start, Option<Plan>)> = starts.into_iter().zip(plans).collect();
        let key = |p: &Option<Plan>| p.as_ref().map_or(f64::INFINITY, |p| p.cost);
        ranked.sort_by(|a, b| {
            key(&a.1)
                .total_cmp(&key(&b.1))
                .then(a.0.cost.total_cmp(&b.0.cost))
                .then(a.0.gc.cmp(&b.0.gc))
        });
        let mut worst: Option<PathIkError> = None;
        for (s, plan) in &ranked {
            let psi0 = plan.as_ref().map_or(s.psi, |p| p.psi[0]);
            match self.track(s.gc, psi0, None, plan.as_ref(), fork) {
                Ok(sol) => return Ok(sol),
                Err(e) if e.reason == PathIkReason::Stopped => return Err(e),
                Err(e) if worst.as_ref().is_none_or(|w| e.index > w.index) => worst = Some(e),
                Err(_) => {}
            }
        }
        Err(worst.expect("at least one configuration was tried"))
    }

    fn track(
        &self,
        gc: GlobalConfig,
        psi0: f64,
        start: Option<Joints>,
        plan: Option<&Plan>,
        fork: &dyn Fork,
    ) -> Solved {
        let course = Course {
            gc,
            psi0,
            start,
            target: plan.map(|p| p.psi.as_slice()),
            smooth_half: self.smooth_half,
        };
        track::track(
            self.model,
            self.poses,
            &course,
            &self.weights.cost,
            self.cfg,
            fork,
        )
    }
}

/// A configuration feasible at the first pose and its best first arm angle.
struct Start {
    gc: GlobalConfig,
    /// `c(q)` there.
    cost: f64,
    /// ψ (rad).
    psi: f64,
}

/// The configurations feasible at the first pose, with their best start;
/// `Blocked` (with the joints) if there is none.
fn start_candidates(arm: &ArmPose, cost: &ArmAngleCost) -> Result<Vec<Start>, PathIkReason> {
    let mut starts = Vec::new();
    let mut blocking: Vec<usize> = Vec::new();
    for gc in GlobalConfig::ALL {
        let f = arm.feasible_arm_angles(gc);
        if f.intervals.is_empty() {
            blocking.extend(&f.blocking_joints);
            continue;
        }
        if let Some((c, psi)) = best_psi(arm, gc, &f, cost) {
            starts.push(Start { gc, cost: c, psi });
        }
    }
    if starts.is_empty() {
        blocking.sort_unstable();
        blocking.dedup();
        return Err(PathIkReason::Blocked {
            config: GlobalConfig::ALL[0],
            joints: blocking,
        });
    }
    Ok(starts)
}

/// Lowest-cost ψ of a configuration on a 5° grid plus the interval midpoints.
fn best_psi(
    arm: &ArmPose,
    gc: GlobalConfig,
    f: &FeasibleArmAngles,
    cost: &ArmAngleCost,
) -> Option<(f64, f64)> {
    let grid = (0..72).map(|k| -PI + TAU * f64::from(k) / 72.0);
    let mids = f.intervals.iter().map(|(a, b)| 0.5 * (a + b));
    grid.chain(mids)
        .filter(|&psi| f.contains(psi))
        .filter_map(|psi| {
            let q = arm.solve_checked(psi, gc).ok()?;
            Some((cost.of(&q), psi))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

fn check_start(model: &RobotModel, q0: &Joints, cfg: &PathIkConfig) -> Result<(), PathIkReason> {
    let lim = model.limits();
    for j in [2usize, 4, 6] {
        if q0[j - 1].abs() < cfg.ik.singularity_tolerance {
            return Err(PathIkReason::Start(ConfigError::Singular {
                joint: j,
                angle: q0[j - 1],
            }));
        }
    }
    for i in 0..N_JOINTS {
        if q0[i] < lim.lower[i] || q0[i] > lim.upper[i] {
            return Err(PathIkReason::Start(ConfigError::Limit {
                joint: i + 1,
                angle: q0[i],
                lower: lim.lower[i],
                upper: lim.upper[i],
            }));
        }
    }
    Ok(())
}
