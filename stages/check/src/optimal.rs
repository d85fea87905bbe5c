//! `timing.method = "time_optimal"` (issue 13): the checked plan re-timed
//! in joint space by TOPP-RA, made C2, and checked again.
//!
//! Flow (one place per concern):
//! 1. `timing` gives the path a feasible C2 law ("smooth"), `transform`
//!    puts it in the base frame and [`check`] solves the arm-angle IK along
//!    it: that joint path `q(s)` is what the robot will follow, whatever the
//!    speed.
//! 2. Every motion between rests ([`robodraw_path::motions`]) is
//!    re-parameterised on a grid of its own check samples, thinned to
//!    [`OptimalConfig::grid_step`] of path parameter: `q'` and `q''` by
//!    differences, and the limits of [`robodraw_runtime::toppra`] — joint
//!    velocity, the iiwa's acceleration table, joint torques with the
//!    planned contact force's `Jᵀf` while drawing, the tip speed
//!    (`path.speed_mm_s` pen down, `path.travel_speed_mm_s` otherwise) and
//!    the tool's angular speed (`path.angular_speed_deg_s`). The tip's
//!    acceleration is bounded by the joints' alone: `path.accel_mm_s2` is
//!    the smooth law's (see [`OptimalConfig`] for why a touch-down needs no
//!    slow zone). The grid is graded towards the rests. The rests, and the
//!    contact ramps in them, stay as `timing` placed them.
//! 3. The law is smoothed to continuous acceleration with bounded jerk
//!    ([`TimeLaw::smoothed`]); its first-order caps were eroded by the
//!    window's length of path first, so the smoothed speeds keep them.
//! 4. [`robodraw_path::retime`] writes the laws into the trajectory, and
//!    [`check`] judges it from scratch, at its own 5 ms samples. The solve
//!    uses a fraction of the velocity, acceleration and torque limits
//!    ([`FRACTIONS`]) because the collocation law and the smoothing may
//!    exceed a limit by a little between grid points, and the re-check
//!    solves its own arm angles; if the re-check refuses the plan for a
//!    velocity or torque, the next, smaller fraction is tried. A plan that
//!    still breaks a limit at the smallest is refused with the re-check's
//!    error (time and joint).

use rayon::prelude::*;
use robodraw_path::{Motion, MotionLaw, Trajectory, motions, retime};
use robodraw_runtime::nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector6};
use robodraw_runtime::toppra::{
    self, FirstOrder, IIWA14_ACCELERATION_LIMITS, JointPath, Limit, Problem, TimeLaw,
};
use robodraw_runtime::{Joints, N_JOINTS, RobotModel};

use crate::plan::{CheckConfig, CheckError, JointPlan, Stop, check_with, never};

/// Settings of the time-optimal law, SI units.
///
/// No Cartesian acceleration bound: the pen meets and leaves the surface at
/// the joints' accelerations. Until 2026-12-25 the last and first 3 mm of
/// every travel were held to `path.accel_mm_s2` (a "touch zone", 1.1 s of
/// the rabbit plan), because a fast touch-down made the simulated run's
/// contact-force estimate run away. The cause was the observer's velocity
/// delay, not the touch ([`MomentumObserver::filtered`] says how); since
/// that fix the rabbit and whiteboard jobs are drawn without the zone with
/// a smaller force error than with it.
///
/// [`MomentumObserver::filtered`]:
///     robodraw_runtime::control::observer::MomentumObserver::filtered
#[derive(Clone, Debug, PartialEq)]
pub struct OptimalConfig {
    /// Tip speed cap while drawing, m/s (`path.speed_mm_s`).
    pub speed: f64,
    /// Tip speed cap elsewhere, m/s (`path.travel_speed_mm_s`).
    pub travel_speed: f64,
    /// The tool's angular speed cap, rad/s (`path.angular_speed_deg_s`).
    pub angular_speed: f64,
    /// Joint acceleration limits, rad/s².
    pub acceleration: [f64; N_JOINTS],
    /// Smallest step of path parameter between grid points, m.
    pub grid_step: f64,
    /// The averaging window that makes the law C2, s
    /// (`timing.smoothing_ms`): the jerk is at most `2 max|s̈| / window`.
    pub jerk_window: f64,
}

impl Default for OptimalConfig {
    /// 1 mm grid steps (2 mm gave the same rabbit plan within 0.02 s once
    /// the grid is graded towards the rests; the collocation error stays
    /// within the first [`FRACTIONS`] margin on every job tried), a 30 ms
    /// window (the law's `s̈` steps become 30 ms ramps; each motion between
    /// rests is longer by about the window: the rabbit's plan is 16.06 s
    /// with 50 ms, 15.91 s with 40 ms and 15.69 s with 30 ms, and the
    /// simulated run draws all three with a force RMS error of 0.14 N and
    /// ink p95 0.34 mm; 2026-12-25), the iiwa's acceleration table, the
    /// `[path]` defaults.
    fn default() -> Self {
        OptimalConfig {
            speed: 0.02,
            travel_speed: 0.06,
            angular_speed: 30f64.to_radians(),
            acceleration: IIWA14_ACCELERATION_LIMITS,
            grid_step: 1e-3,
            jerk_window: 0.03,
        }
    }
}

/// Fractions of the joint limits the solve uses, in the order tried.
pub const FRACTIONS: [f64; 3] = [0.95, 0.85, 0.7];

/// Checks `traj`, re-times it time-optimally along the checked joint path
/// and checks the result (see the module documentation). The plan's
/// [`JointPlan::retimed`] holds the re-timed trajectory.
pub fn check_time_optimal(
    traj: &Trajectory,
    model: &RobotModel,
    cfg: &CheckConfig,
    opt: &OptimalConfig,
) -> Result<JointPlan, CheckError> {
    check_time_optimal_with(traj, model, cfg, opt, &never)
}

/// [`check_time_optimal`], asking `stop` as [`check_with`] does (the
/// re-timing itself, a few milliseconds per motion, is not interrupted).
pub fn check_time_optimal_with(
    traj: &Trajectory,
    model: &RobotModel,
    cfg: &CheckConfig,
    opt: &OptimalConfig,
    stop: Stop<'_>,
) -> Result<JointPlan, CheckError> {
    let smooth = check_with(traj, model, cfg, stop)?;
    let mut last = None;
    for &fraction in &FRACTIONS {
        let retimed = retime_plan(traj, &smooth, model, cfg, opt, fraction)?;
        match check_with(&retimed, model, cfg, stop) {
            Ok(mut plan) => {
                plan.retimed = Some(retimed);
                return Ok(plan);
            }
            Err(
                e @ (CheckError::Velocity { .. }
                | CheckError::Torque { .. }
                | CheckError::TorqueBetween { .. }),
            ) => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.expect("at least one fraction is tried"))
}

/// The trajectory with every motion re-timed on `plan`'s joint path, the
/// joint limits scaled by `fraction`.
fn retime_plan(
    traj: &Trajectory,
    plan: &JointPlan,
    model: &RobotModel,
    cfg: &CheckConfig,
    opt: &OptimalConfig,
    fraction: f64,
) -> Result<Trajectory, CheckError> {
    let solve = Solve {
        traj,
        plan,
        model,
        opt,
        limits: Scaled::new(model, cfg, opt, fraction),
    };
    let laws = motions(traj)
        .par_iter()
        .map(|m| solve.motion_law(m))
        .collect::<Result<Vec<_>, _>>()?;
    retime(traj, &laws).map_err(|e| CheckError::Retime {
        reason: e.to_string(),
    })
}

/// The joint limits the solve uses.
struct Scaled {
    velocity: [f64; N_JOINTS],
    acceleration: [f64; N_JOINTS],
    torque: [f64; N_JOINTS],
}

impl Scaled {
    fn new(model: &RobotModel, cfg: &CheckConfig, opt: &OptimalConfig, fraction: f64) -> Self {
        let f = fraction * cfg.limit_fraction;
        let l = model.limits();
        Scaled {
            velocity: l.velocity.map(|v| v * f),
            acceleration: opt.acceleration.map(|a| a * fraction),
            torque: l.effort.map(|t| t * f),
        }
    }
}

/// The grid of one motion: check sample indices, thinned.
struct Grid {
    samples: Vec<usize>,
    s: Vec<f64>,
}

fn grid(traj: &Trajectory, plan: &JointPlan, m: &Motion, step: f64) -> Grid {
    let n = plan.joints.len();
    let k0 = ((m.t[0] / plan.period).floor() as usize).min(n - 1);
    let k1 = ((m.t[1] / plan.period).ceil() as usize).min(n - 1);
    let tl = &traj.timeline;
    let at = |k: usize| m.s_at(tl, (k as f64 * plan.period).min(plan.duration));
    let mut g = Grid {
        samples: vec![k0],
        s: vec![m.s[0]],
    };
    // Graded towards the rests: the law's first and last intervals start
    // and end at rest with one constant s̈, which costs `√(2Δ/s̈)` each, so
    // the steps shrink geometrically (ratio 1.25) to `step / 20` there; the
    // smooth law's samples are dense near its rests.
    let spacing = |s: f64| (0.25 * (s - m.s[0]).min(m.s[1] - s)).clamp(step / 20.0, step);
    for k in k0 + 1..k1 {
        let s = at(k);
        let h = spacing(s);
        if s - g.s[g.s.len() - 1] >= h && m.s[1] - s >= h {
            g.samples.push(k);
            g.s.push(s);
        }
    }
    g.samples.push(k1);
    g.s.push(m.s[1]);
    g
}

/// One solve: the trajectory, its checked plan, the robot and the limits.
struct Solve<'a> {
    traj: &'a Trajectory,
    plan: &'a JointPlan,
    model: &'a RobotModel,
    opt: &'a OptimalConfig,
    limits: Scaled,
}

impl Solve<'_> {
    /// The time-optimal, smoothed law of one motion; a motion too short for a
    /// grid of three points keeps its law.
    fn motion_law(&self, m: &Motion) -> Result<MotionLaw, CheckError> {
        let Solve {
            traj, plan, opt, ..
        } = *self;
        let mut g = grid(traj, plan, m, opt.grid_step);
        if g.s.len() < 4 {
            g = grid(traj, plan, m, 0.0);
        }
        if g.s.len() < 4 || g.s.windows(2).any(|w| w[1] <= w[0]) {
            return Ok(MotionLaw::of(m, &traj.timeline));
        }
        let path = joint_path(plan, &g);
        let problem = self.problem(m, &g, &path);
        let law = toppra::parameterize(&problem).map_err(|e| no_time_law(plan, m, &g, &e))?;
        Ok(smoothed(&law, opt.jerk_window))
    }

    /// The TOPP-RA problem of one motion (see the module documentation).
    fn problem(&self, m: &Motion, g: &Grid, path: &JointPath) -> Problem {
        let Solve {
            traj,
            plan,
            model,
            opt,
            ref limits,
        } = *self;
        let tl = &traj.timeline;
        let rates: Vec<_> = g.s.iter().map(|&s| m.rates(tl, s)).collect();
        let v = if m.draw { opt.speed } else { opt.travel_speed };
        let cap = |limit, per_s: &dyn Fn(usize) -> f64, max: f64| FirstOrder {
            limit,
            dim: 1,
            x_max: (0..g.s.len())
                .map(|i| {
                    let r = per_s(i);
                    if r > 0.0 {
                        (max / r).powi(2)
                    } else {
                        f64::INFINITY
                    }
                })
                .collect(),
        };
        // The caps hold at the grid points, and `x` is linear in `s` between
        // them, so each point's cap must hold on both its intervals. There,
        // half a step `δ` from the nearer end, `‖p'‖` grows by at most
        // `δ |t·p''| + δ² ‖p''‖² / (2‖p'‖)` (`t` the unit tangent: curvature
        // alone barely changes the speed of a chord-length parameter), and the
        // angular rate by its change to the neighbour.
        let near = |i: usize| i.saturating_sub(1)..(i + 2).min(g.s.len());
        let tip_bound = |i: usize| {
            near(i)
                .map(|j| {
                    let (r, d) = (&rates[j], 0.5 * (g.s[j] - g.s[i]).abs());
                    let along = dot(r.dp, r.ddp).abs() / r.speed.max(1e-300);
                    r.speed + d * along + d * d * dot(r.ddp, r.ddp) / (2.0 * r.speed.max(1e-300))
                })
                .fold(0.0, f64::max)
        };
        let turn_bound = |i: usize| {
            let a = rates[i].angular;
            near(i)
                .map(|j| rates[j].angular + (rates[j].angular - a).abs())
                .fold(0.0, f64::max)
        };
        let tip = cap(Limit::CartesianSpeed, &tip_bound, v);
        let turn = cap(Limit::AngularSpeed, &turn_bound, opt.angular_speed);
        // The window covers at most `T · max ṡ` of path; ṡ ≤ v / min ‖p'‖.
        let slowest = rates.iter().map(|r| r.speed).fold(f64::INFINITY, f64::min);
        let reach = if slowest > 0.0 {
            opt.jerk_window * v / slowest
        } else {
            f64::INFINITY
        };
        let wrench = if m.draw {
            wrenches(traj, plan, g)
        } else {
            Vec::new()
        };
        Problem::at_rest(g.s.clone())
            .with_first_order(erode(
                toppra::joint_velocity(path, &limits.velocity),
                &g.s,
                reach,
            ))
            .with_first_order(erode(tip, &g.s, reach))
            .with_first_order(erode(turn, &g.s, reach))
            .with_second_order(toppra::joint_acceleration(path, &limits.acceleration))
            .with_second_order(toppra::joint_torque(model, path, &limits.torque, &wrench))
    }
}

/// `q`, `q'`, `q''` on the grid: three-point differences on the uneven
/// grid; at the ends `q'` one-sided and `q''` the neighbour's.
fn joint_path(plan: &JointPlan, g: &Grid) -> JointPath {
    let q = |i: usize| Joints::from_row_slice(&plan.joints[g.samples[i]]);
    let n = g.s.len();
    let mut path = JointPath::with_capacity(N_JOINTS, n);
    let second = |i: usize| {
        let (h0, h1) = (g.s[i] - g.s[i - 1], g.s[i + 1] - g.s[i]);
        ((q(i + 1) - q(i)) / h1 - (q(i) - q(i - 1)) / h0) * (2.0 / (h0 + h1))
    };
    for i in 0..n {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let dq = (q(b) - q(a)) / (g.s[b] - g.s[a]);
        let ddq = second(i.clamp(1, n - 2));
        path.push(q(i).as_slice(), dq.as_slice(), ddq.as_slice());
    }
    path
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The planned contact wrench `[f; 0]` at the grid's samples, `f` along
/// the tool axis (the check's sign).
fn wrenches(traj: &Trajectory, plan: &JointPlan, g: &Grid) -> Vec<Vector6<f64>> {
    let mut sampler = traj.sampler();
    g.samples
        .iter()
        .map(|&k| {
            let t = (k as f64 * plan.period).min(plan.duration);
            let s = sampler.sample(t);
            let [w, x, y, z] = s.orientation;
            let r: Matrix3<f64> = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
                .to_rotation_matrix()
                .into_inner();
            let f = r.column(2) * s.force;
            Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
        })
        .collect()
}

/// Every cap replaced by the smallest within `reach` of path on either side.
fn erode(mut c: FirstOrder, s: &[f64], reach: f64) -> FirstOrder {
    if reach <= 0.0 {
        return c;
    }
    let (n, dim) = (s.len(), c.dim);
    let src = c.x_max.clone();
    let (mut lo, mut hi) = (0, 0);
    for i in 0..n {
        while s[i] - s[lo] > reach {
            lo += 1;
        }
        while hi + 1 < n && s[hi + 1] - s[i] <= reach {
            hi += 1;
        }
        for j in 0..dim {
            c.x_max[i * dim + j] = (lo..=hi)
                .map(|k| src[k * dim + j])
                .fold(f64::INFINITY, f64::min);
        }
    }
    c
}

/// The law as the motion's pieces.
fn smoothed(law: &TimeLaw, window: f64) -> MotionLaw {
    let pieces = law
        .smoothed(window)
        .pieces
        .iter()
        .map(|p| (p.duration, [p.s[0], p.s[1], p.s[2], p.s[3], 0.0]))
        .collect();
    MotionLaw { pieces }
}

/// The solver's refusal at the time of the smooth plan where it happens.
fn no_time_law(plan: &JointPlan, m: &Motion, g: &Grid, e: &toppra::ToppraError) -> CheckError {
    let index = match e {
        toppra::ToppraError::Infeasible { index, .. }
        | toppra::ToppraError::Stalled { index, .. }
        | toppra::ToppraError::Unbounded { index, .. } => *index,
        _ => 0,
    };
    let k = g.samples[index.min(g.samples.len() - 1)];
    CheckError::NoTimeLaw {
        t: (k as f64 * plan.period).min(plan.duration),
        segment: m.segment,
        reason: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::check;
    use robodraw_path::TimingConfig;
    use robodraw_path::fixtures::plane_trajectory as plane;

    fn speed(v: [f64; 3]) -> f64 {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }

    #[test]
    fn the_plan_is_shorter_checked_and_rests_at_every_contact_switch() {
        let (traj, model) = (plane(), RobotModel::iiwa14());
        let cfg = CheckConfig::default();
        let opt = OptimalConfig::default();
        let plan = check_time_optimal(&traj, &model, &cfg, &opt).unwrap();
        let fast = plan.retimed.as_ref().expect("re-timed");
        // mostly drawing at its capped speed: a fifth less time at most
        assert!(
            fast.duration() < 0.85 * traj.duration(),
            "{} s against {} s",
            fast.duration(),
            traj.duration()
        );
        assert_eq!(plan.duration, fast.duration());
        // the contact ramps: at rest, the same mode profile as the smooth law's
        let ramp = TimingConfig::default().force_ramp;
        for (a, b) in traj.segments.iter().zip(&fast.segments) {
            assert_eq!(a.kind, b.kind);
            if !a.kind.is_draw() {
                continue;
            }
            for x in [0.0, 0.2, 0.4, 0.5] {
                for (ta, tb) in [(a.t_start + x, b.t_start + x), (a.t_end - x, b.t_end - x)] {
                    let (sa, sb) = (traj.sample(ta), fast.sample(tb));
                    assert!((sa.mode - sb.mode).abs() < 1e-9, "mode at {tb} s");
                    if x < ramp {
                        assert!(speed(sb.velocity) < 1e-9, "moving at {tb} s during a ramp");
                    }
                }
            }
        }
        // pen down the tip keeps `speed_mm_s`, dense samples
        let mut sampler = fast.sampler();
        let mut top: f64 = 0.0;
        for seg in fast.segments.iter().filter(|s| s.kind.is_draw()) {
            let n = ((seg.t_end - seg.t_start) / 1e-3) as usize;
            for k in 0..=n {
                let s = sampler.sample(seg.t_start + k as f64 * 1e-3);
                top = top.max(speed(s.velocity));
            }
        }
        assert!(top <= opt.speed * (1.0 + 1e-6), "pen-down speed {top} m/s");
        assert!(
            top >= 0.99 * opt.speed,
            "the pen never reaches its speed: {top} m/s"
        );
    }

    #[test]
    fn the_limits_hold_at_1_ms_and_the_joints_are_c2() {
        let (traj, model) = (plane(), RobotModel::iiwa14());
        let opt = OptimalConfig::default();
        let plan = check_time_optimal(&traj, &model, &CheckConfig::default(), &opt).unwrap();
        let fast = plan.retimed.unwrap();
        let dense = CheckConfig {
            period: 1e-3,
            ..CheckConfig::default()
        };
        let p = check(&fast, &model, &dense).expect("within the limits at 1 ms samples");
        // q̈ by second differences at 1 ms; a C2 motion changes it by at
        // most |q⃛|·Δt per sample. The law's jerk is ≤ 2 max|s̈| / T, which
        // with the iiwa's accelerations (≤ 15.7 rad/s²) is ≈ 630 rad/s³:
        // 0.63 rad/s² per ms; a jump in q̈ (C1 only) would show as one step
        // of its full size (the law's s̈ steps reach several rad/s²).
        let q: Vec<Joints> = p.joints.iter().map(|j| Joints::from_row_slice(j)).collect();
        let dt = dense.period;
        let qdd: Vec<Joints> = (1..q.len() - 1)
            .map(|k| (q[k + 1] - 2.0 * q[k] + q[k - 1]) / (dt * dt))
            .collect();
        let step = qdd
            .windows(2)
            .map(|w| (w[1] - w[0]).amax())
            .fold(0.0, f64::max);
        let bound = 2.0 * 15.72 / opt.jerk_window * dt;
        assert!(
            step <= bound,
            "q̈ changes by {step} rad/s² in 1 ms (bound {bound})"
        );
    }

    #[test]
    fn a_torque_that_gravity_alone_breaks_is_refused_with_time_and_joint() {
        let (traj, model) = (plane(), RobotModel::iiwa14());
        let cfg = CheckConfig {
            limit_fraction: 0.05,
            ..CheckConfig::default()
        };
        let err = check_time_optimal(&traj, &model, &cfg, &OptimalConfig::default()).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, CheckError::Torque { joint: 2, .. }), "{text}");
        assert!(text.starts_with("at t = 0.000 s joint 2"), "{text}");
    }
}
