//! IK along a path: one global configuration and a continuous arm angle for a
//! whole trajectory of pen-tip poses (what the engine's `check` stage runs).
//!
//! Design: the global configuration cannot change along a path without
//! passing through a singularity, so one GC is chosen for the whole path,
//! and ψ is tracked pose by pose:
//! - At each pose, candidates `ψ, ψ ± δ/2, ψ ± δ` (δ = `max_psi_step`) are
//!   solved analytically; the valid one (limits, hinge singularities, and a
//!   joint step no larger than `max_joint_step` from the previous pose) with
//!   the lowest limit-barrier cost `Σ_i range_i / distance_to_limit_i` wins;
//!   ψ stays put unless a move lowers the cost by a relative 1e-4
//!   (hysteresis, so ψ does not chatter around the optimum). So ψ drifts at
//!   most δ per pose towards the middle of the joint ranges and never jumps.
//! - When no candidate is valid (a limit sweeps over ψ faster than δ), the
//!   feasible ψ set of the pose is computed ([`ArmPose::feasible_arm_angles`])
//!   and ψ moves to the nearest feasible angle, `limit_inset` inside its
//!   interval; if that needs a joint step over `max_joint_step`, or no ψ is
//!   feasible, the path fails at that index with the joints that block it.
//! - Without a start configuration, every GC that is feasible at the first
//!   pose is tried, best first (lowest cost at its best ψ on a 5° grid plus the
//!   interval midpoints); the first that carries through the whole path wins.
//!   With one, its GC and ψ are kept.
//!
//! This is greedy: it looks no further than one pose ahead, so a path whose
//! only feasible ψ corridor opens on the far side of a blocked region is
//! reported as blocked (with index and joints) rather than solved.

use crate::ik::{
    ArmPose, ConfigError, FeasibleArmAngles, GlobalConfig, IkConfig, IkError, arm_angle, wrap,
};
use crate::model::{Joints, RobotModel};
use crate::spatial::Transform;
use crate::urdf::{JointLimits, N_JOINTS};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Relative cost decrease needed to move ψ away from its previous value.
const HYSTERESIS: f64 = 1e-4;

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
}

impl Default for PathIkConfig {
    /// δψ 1 mrad, joint step 0.05 rad, inset 10 mrad: at the 1–10 ms pose
    /// spacing of a timed path that is a voluntary ψ̇ ≤ 0.1–1 rad/s and a
    /// jump threshold of 5–50 rad/s, far above the iiwa's 1.3–2.4 rad/s
    /// limits. A caller that knows the spacing Δt should set
    /// `max_psi_step = ψ̇_max Δt` and `max_joint_step` from the velocity limits.
    fn default() -> Self {
        Self {
            ik: IkConfig::default(),
            max_psi_step: 1e-3,
            max_joint_step: 0.05,
            limit_inset: 1e-2,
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

/// Solves a whole path of pen-tip poses `T_0_e` (see the module doc).
/// `start`: the robot's configuration before the first pose, if known.
pub fn solve_path(
    model: &RobotModel,
    poses: &[Transform],
    start: Option<&Joints>,
    cfg: &PathIkConfig,
) -> Result<PathIkSolution, PathIkError> {
    let Some(first) = poses.first() else {
        return Ok(PathIkSolution {
            joints: Vec::new(),
            arm_angles: Vec::new(),
            config: GlobalConfig::ALL[0],
        });
    };
    let at = |index: usize| move |reason: PathIkReason| PathIkError { index, reason };
    if let Some(q0) = start {
        let gc = GlobalConfig::of(q0).ok_or(PathIkError {
            index: 0,
            reason: PathIkReason::Start(ConfigError::Singular {
                joint: [2, 4, 6]
                    .into_iter()
                    .find(|&j| q0[j - 1] == 0.0)
                    .unwrap_or(2),
                angle: 0.0,
            }),
        })?;
        check_start(model, q0, cfg).map_err(at(0))?;
        return track(model, poses, gc, arm_angle(model, q0), Some(*q0), cfg);
    }
    let arm = ArmPose::new(model, first, &cfg.ik).map_err(|e| at(0)(e.into()))?;
    let mut starts: Vec<(f64, GlobalConfig, f64)> = Vec::new();
    let mut blocking: Vec<usize> = Vec::new();
    for gc in GlobalConfig::ALL {
        let f = arm.feasible_arm_angles(gc);
        if f.intervals.is_empty() {
            blocking.extend(&f.blocking_joints);
            continue;
        }
        if let Some((cost, psi)) = best_psi(&arm, gc, &f, model.limits()) {
            starts.push((cost, gc, psi));
        }
    }
    if starts.is_empty() {
        blocking.sort_unstable();
        blocking.dedup();
        return Err(PathIkError {
            index: 0,
            reason: PathIkReason::Blocked {
                config: GlobalConfig::ALL[0],
                joints: blocking,
            },
        });
    }
    starts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut worst: Option<PathIkError> = None;
    for (_, gc, psi) in starts {
        match track(model, poses, gc, psi, None, cfg) {
            Ok(sol) => return Ok(sol),
            Err(e) => {
                if worst.as_ref().is_none_or(|w| e.index > w.index) {
                    worst = Some(e);
                }
            }
        }
    }
    Err(worst.expect("at least one configuration was tried"))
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

/// Limit-barrier cost: Σ range_i / distance_to_nearest_limit_i.
fn cost(q: &Joints, lim: &JointLimits) -> f64 {
    (0..N_JOINTS)
        .map(|i| {
            let (lo, hi) = (lim.lower[i], lim.upper[i]);
            if !(lo.is_finite() && hi.is_finite()) {
                return 0.0;
            }
            let d = (q[i] - lo).min(hi - q[i]).max(1e-12);
            (hi - lo) / d
        })
        .sum()
}

/// Lowest-cost ψ of a configuration on a 5° grid plus the interval midpoints.
fn best_psi(
    arm: &ArmPose,
    gc: GlobalConfig,
    f: &FeasibleArmAngles,
    lim: &JointLimits,
) -> Option<(f64, f64)> {
    let grid = (0..72).map(|k| -PI + TAU * f64::from(k) / 72.0);
    let mids = f.intervals.iter().map(|(a, b)| 0.5 * (a + b));
    grid.chain(mids)
        .filter(|&psi| f.contains(psi))
        .filter_map(|psi| {
            let q = arm.solve_checked(psi, gc).ok()?;
            Some((cost(&q, lim), psi))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// The largest joint step from `prev` to `q`: (1-based joint, step).
fn largest_step(prev: &Joints, q: &Joints) -> (usize, f64) {
    (0..N_JOINTS)
        .map(|i| (i + 1, (q[i] - prev[i]).abs()))
        .fold((1, 0.0), |a, b| if b.1 > a.1 { b } else { a })
}

fn track(
    model: &RobotModel,
    poses: &[Transform],
    gc: GlobalConfig,
    psi0: f64,
    start: Option<Joints>,
    cfg: &PathIkConfig,
) -> Result<PathIkSolution, PathIkError> {
    let lim = model.limits();
    let mut joints = Vec::with_capacity(poses.len());
    let mut arm_angles = Vec::with_capacity(poses.len());
    let mut psi = psi0;
    let mut prev = start;
    let d = cfg.max_psi_step;
    for (index, pose) in poses.iter().enumerate() {
        let fail = |reason: PathIkReason| PathIkError { index, reason };
        let arm = ArmPose::new(model, pose, &cfg.ik).map_err(|e| fail(e.into()))?;
        let continuous =
            |q: &Joints| prev.is_none_or(|p| largest_step(&p, q).1 <= cfg.max_joint_step);
        let mut stay: Option<(f64, f64, Joints)> = None;
        let mut moved: Option<(f64, f64, Joints)> = None;
        for (n, c) in [psi, psi - 0.5 * d, psi + 0.5 * d, psi - d, psi + d]
            .into_iter()
            .enumerate()
        {
            let Ok(q) = arm.solve_checked(wrap(c), gc) else {
                continue;
            };
            if !continuous(&q) {
                continue;
            }
            let k = cost(&q, lim);
            if n == 0 {
                stay = Some((k, wrap(c), q));
            } else if moved.as_ref().is_none_or(|b| k < b.0) {
                moved = Some((k, wrap(c), q));
            }
        }
        // hysteresis: leave ψ only for a clear gain, so ψ does not chatter by
        // ±δ/2 around the optimum (that would be joint-velocity noise)
        let best = match (stay, moved) {
            (Some(s), Some(m)) if m.0 < s.0 * (1.0 - HYSTERESIS) => Some(m),
            (Some(s), _) => Some(s),
            (None, m) => m,
        };
        let (next_psi, q) = match best {
            Some((_, p, q)) => (p, q),
            None => {
                let f = arm.feasible_arm_angles(gc);
                let blocked = || {
                    fail(PathIkReason::Blocked {
                        config: gc,
                        joints: f.blocking_joints.clone(),
                    })
                };
                let p = f.nearest(psi, cfg.limit_inset).ok_or_else(blocked)?;
                let q = arm.solve_checked(p, gc).map_err(|_| blocked())?;
                if let Some(pq) = &prev {
                    let (joint, step) = largest_step(pq, &q);
                    if step > cfg.max_joint_step {
                        return Err(fail(PathIkReason::Jump {
                            config: gc,
                            joint,
                            step,
                            max: cfg.max_joint_step,
                        }));
                    }
                }
                (p, q)
            }
        };
        psi = next_psi;
        prev = Some(q);
        joints.push(q.into());
        arm_angles.push(psi);
    }
    Ok(PathIkSolution {
        joints,
        arm_angles,
        config: gc,
    })
}
