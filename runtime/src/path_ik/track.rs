//! Tracking ψ pose by pose (module doc of [`super`]): towards the plan when
//! there is one, otherwise (or where the plan's ψ is not valid) greedily
//! down the cost of eq. C1.

use super::cost::ArmAngleCost;
use super::smooth::{Smoother, Smoothing};
use super::{Fork, PathIkConfig, PathIkError, PathIkReason, PathIkSolution, fill};
use crate::ik::{ArmPose, GlobalConfig, IkError, wrap};
use crate::model::{Joints, RobotModel};
use crate::spatial::Transform;
use crate::urdf::N_JOINTS;
use std::ops::Range;

/// Relative cost decrease needed for a greedy step to leave ψ.
const HYSTERESIS: f64 = 1e-4;

/// Where tracking starts and what it follows.
pub(super) struct Course<'a> {
    /// The configuration of the whole path.
    pub gc: GlobalConfig,
    /// ψ before the first pose (rad).
    pub psi0: f64,
    /// The robot's joints before the first pose, if known.
    pub start: Option<Joints>,
    /// The planned ψ per pose (continuous), if there is a plan.
    pub target: Option<&'a [f64]>,
    /// Half-width of the box filter that smooths the tracked ψ while it is
    /// tracked ([`super::smooth`]), in poses; 0 for none.
    pub smooth_half: usize,
}

/// Poses prepared ahead of the tracker per block (and computed while it
/// tracks the block before). Three blocks of prepared poses (640 bytes
/// each: the one tracked, the one before for the smoother, the one being
/// prepared) are 2 MB, reused block after block: a fresh process pays a
/// page fault for every page it first writes, and blocks of 8192 poses cost
/// the rabbit's re-plan 600 of its 3,300 faults (the instructions are the
/// same).
const BLOCK: usize = 1024;

/// Poses per parallel work item when preparing a block.
const GRAIN: usize = 256;

/// A prepared pose, or why the pose has none.
pub(super) type Prepared = Option<Result<ArmPose, IkError>>;

/// Solves every pose of `poses` along `course`. The poses are prepared
/// ([`ArmPose`], the costly part) a block ahead, in parallel by `fork`;
/// the tracking itself is sequential. A pose that repeats the one before
/// bit for bit (a pen at rest) reuses its preparation. With
/// `course.smooth_half`, the tracked ψ is smoothed and solved again as it
/// goes, with the same preparations.
pub(super) fn track(
    model: &RobotModel,
    poses: &[Transform],
    course: &Course<'_>,
    cost: &ArmAngleCost,
    cfg: &PathIkConfig,
    fork: &dyn Fork,
) -> Result<(PathIkSolution, Smoothing), PathIkError> {
    let gc = course.gc;
    let n = poses.len();
    let mut joints = Vec::with_capacity(n);
    let mut arm_angles = Vec::with_capacity(n);
    let mut psi = course.psi0;
    let mut prev = course.start;
    let prepare = |range: Range<usize>, out: &mut Vec<Prepared>| {
        out.clear();
        out.resize(range.len(), None);
        fill(
            fork,
            out,
            range.start,
            GRAIN,
            &|first, chunk: &mut [Prepared]| {
                for i in 0..chunk.len() {
                    let k = first + i;
                    let repeat = i > 0
                        && matches!(chunk[i - 1], Some(Ok(_)))
                        && same_bits(&poses[k - 1], &poses[k]);
                    chunk[i] = if repeat {
                        chunk[i - 1].clone()
                    } else {
                        Some(ArmPose::new_for_elbow(model, &poses[k], &cfg.ik, gc.elbow))
                    };
                }
            },
        );
    };
    let mut smoother = Smoother::new(course.smooth_half, n, gc, BLOCK);
    let tried = smoother.is_some();
    let (mut before, mut cur, mut next) = (Vec::new(), Vec::new(), Vec::new());
    prepare(0..n.min(BLOCK), &mut cur);
    let mut start = 0;
    while start < n {
        if fork.stopped() {
            return Err(PathIkError {
                index: start,
                reason: PathIkReason::Stopped,
            });
        }
        let end = (start + BLOCK).min(n);
        let mut tracked: Result<(), PathIkError> = Ok(());
        fork.join(
            &mut || prepare(end..(end + BLOCK).min(n), &mut next),
            &mut || {
                tracked = (|| {
                    for (i, arm) in cur.iter().enumerate() {
                        let index = start + i;
                        let fail = |reason: PathIkReason| PathIkError { index, reason };
                        let arm = match arm.as_ref().expect("every pose of a block is prepared") {
                            Ok(a) => a,
                            Err(e) => return Err(fail(e.clone().into())),
                        };
                        let towards = course.target.map(|t| t[index]);
                        let chosen = towards
                            .and_then(|t| follow(arm, gc, psi, t, prev.as_ref(), cfg))
                            .or_else(|| descend(arm, gc, cost, psi, prev.as_ref(), cfg));
                        let (next_psi, q) = match chosen {
                            Some(c) => c,
                            None => relocate(arm, gc, psi, prev.as_ref(), cfg).map_err(fail)?,
                        };
                        psi = next_psi;
                        prev = Some(q);
                        joints.push(q.into());
                        arm_angles.push(psi);
                    }
                    Ok(())
                })();
                // Smoothing trails by less than a block: the poses it
                // solves now are in this block or the one before.
                let prepared = |k: usize| {
                    if k >= start {
                        &cur[k - start]
                    } else {
                        &before[k + BLOCK - start]
                    }
                };
                if tracked.is_ok()
                    && let Some(s) = smoother.as_mut()
                    && s.feed(&arm_angles[start..end], prepared).is_err()
                {
                    smoother = None;
                }
            },
        );
        tracked?;
        std::mem::swap(&mut before, &mut cur);
        std::mem::swap(&mut cur, &mut next);
        start = end;
    }
    let smoothing = match smoother {
        Some(s) => s.finish(),
        None if tried => Smoothing::Missed,
        None => Smoothing::NotTried,
    };
    let solution = PathIkSolution {
        joints,
        arm_angles,
        config: gc,
    };
    Ok((solution, smoothing))
}

/// Whether two poses are the same bits (not only equal: `-0.0` and `0.0`
/// can give different angles).
pub(super) fn same_bits(a: &Transform, b: &Transform) -> bool {
    a.rotation
        .iter()
        .chain(a.translation.iter())
        .zip(b.rotation.iter().chain(b.translation.iter()))
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The largest joint step from `prev` to `q`: (1-based joint, step).
fn largest_step(prev: &Joints, q: &Joints) -> (usize, f64) {
    (0..N_JOINTS)
        .map(|i| (i + 1, (q[i] - prev[i]).abs()))
        .fold((1, 0.0), |a, b| if b.1 > a.1 { b } else { a })
}

fn continuous(prev: Option<&Joints>, q: &Joints, cfg: &PathIkConfig) -> bool {
    prev.is_none_or(|p| largest_step(p, q).1 <= cfg.max_joint_step)
}

/// One step of at most δ from ψ towards the planned `target`, if its
/// solution is valid and continuous.
fn follow(
    arm: &ArmPose,
    gc: GlobalConfig,
    psi: f64,
    target: f64,
    prev: Option<&Joints>,
    cfg: &PathIkConfig,
) -> Option<(f64, Joints)> {
    let d = cfg.max_psi_step;
    let c = wrap(psi + wrap(target - psi).clamp(-d, d));
    let q = arm.solve_checked(c, gc).ok()?;
    continuous(prev, &q, cfg).then_some((c, q))
}

/// The best of `ψ, ψ ± δ/2, ψ ± δ` that is valid and continuous with
/// `prev`, staying at ψ unless a move lowers the cost clearly (hysteresis,
/// so ψ does not chatter by ±δ/2 around the optimum, which would be
/// joint-velocity noise). `None` if no candidate is valid.
fn descend(
    arm: &ArmPose,
    gc: GlobalConfig,
    cost: &ArmAngleCost,
    psi: f64,
    prev: Option<&Joints>,
    cfg: &PathIkConfig,
) -> Option<(f64, Joints)> {
    let d = cfg.max_psi_step;
    let mut stay: Option<(f64, f64, Joints)> = None;
    let mut moved: Option<(f64, f64, Joints)> = None;
    for (n, c) in [psi, psi - 0.5 * d, psi + 0.5 * d, psi - d, psi + d]
        .into_iter()
        .enumerate()
    {
        let c = wrap(c);
        let Ok(q) = arm.solve_checked(c, gc) else {
            continue;
        };
        if !continuous(prev, &q, cfg) {
            continue;
        }
        let k = cost.of(&q);
        if n == 0 {
            stay = Some((k, c, q));
        } else if moved.as_ref().is_none_or(|b| k < b.0) {
            moved = Some((k, c, q));
        }
    }
    let best = match (stay, moved) {
        (Some(s), Some(m)) if m.0 < s.0 * (1.0 - HYSTERESIS) => m,
        (Some(s), _) => s,
        (None, m) => m?,
    };
    Some((best.1, best.2))
}

/// No candidate near ψ is valid (a limit sweeps over ψ faster than δ): move
/// to the nearest feasible ψ, `limit_inset` inside its interval, unless that
/// is a jump in joint space.
fn relocate(
    arm: &ArmPose,
    gc: GlobalConfig,
    psi: f64,
    prev: Option<&Joints>,
    cfg: &PathIkConfig,
) -> Result<(f64, Joints), PathIkReason> {
    let f = arm.feasible_arm_angles(gc);
    let blocked = || PathIkReason::Blocked {
        config: gc,
        joints: f.blocking_joints.clone(),
    };
    let p = f.nearest(psi, cfg.limit_inset).ok_or_else(blocked)?;
    let q = arm.solve_checked(p, gc).map_err(|_| blocked())?;
    if let Some(pq) = prev {
        let (joint, step) = largest_step(pq, &q);
        if step > cfg.max_joint_step {
            return Err(PathIkReason::Jump {
                config: gc,
                joint,
                step,
                max: cfg.max_joint_step,
            });
        }
    }
    Ok((p, q))
}
