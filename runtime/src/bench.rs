//! Timing of the model's algorithms, shared by the criterion benches and
//! `robodraw robot bench`.
//!
//! Design: a fixed set of [`Workload`]s, each one call of one algorithm, run
//! on deterministic pseudo-random states (an LCG, so the library needs no
//! random-number crate and every run measures the same inputs). [`measure`]
//! reports the best of many short timed rounds in ns per call (the
//! Pinocchio reference numbers of notes/robot.md §3 are best-of-5 over 1000
//! random states; many short rounds make the minimum robust on a shared
//! 2-core machine, where a long round is almost always preempted).

use crate::ik::{ArmPose, GlobalConfig, IkConfig, arm_angle};
use crate::model::{Joints, RobotModel};
use crate::spatial::Transform;
use serde::Serialize;
use std::hint::black_box;
use std::time::Instant;

/// One benchmark input.
#[derive(Clone, Debug)]
pub struct BenchState {
    /// Joint positions, within limits.
    pub q: Joints,
    /// Joint velocities.
    pub qd: Joints,
    /// Joint accelerations.
    pub qdd: Joints,
    /// Joint torques (RNEA of q, q̇, q̈).
    pub tau: Joints,
    /// Pen-tip pose at q.
    pub pose: Transform,
    /// Arm angle at q.
    pub psi: f64,
    /// Global configuration at q.
    pub config: GlobalConfig,
}

/// One timed algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Workload {
    /// Pen-tip pose (all link frames).
    Fk,
    /// All joint Jacobians (world joint axes).
    Jacobian,
    /// Inverse dynamics.
    Rnea,
    /// Mass matrix.
    Crba,
    /// Coriolis matrix.
    Coriolis,
    /// Gravity torques.
    Gravity,
    /// Forward dynamics (articulated body).
    Aba,
    /// Analytic arm-angle IK, one global configuration.
    Ik,
}

impl Workload {
    /// Every workload, in report order.
    pub const ALL: [Workload; 8] = [
        Workload::Fk,
        Workload::Jacobian,
        Workload::Rnea,
        Workload::Crba,
        Workload::Coriolis,
        Workload::Gravity,
        Workload::Aba,
        Workload::Ik,
    ];

    /// Short name.
    pub fn name(&self) -> &'static str {
        match self {
            Workload::Fk => "fk",
            Workload::Jacobian => "jacobian",
            Workload::Rnea => "rnea",
            Workload::Crba => "crba",
            Workload::Coriolis => "coriolis",
            Workload::Gravity => "gravity",
            Workload::Aba => "aba",
            Workload::Ik => "ik",
        }
    }

    /// Pinocchio 4.1 on this machine class, same model (ns) (issue 5; KIT's
    /// IK claim of < 10 µs for the IK row, the target being 2 µs).
    pub fn reference_ns(&self) -> f64 {
        match self {
            Workload::Fk => 240.0,
            Workload::Jacobian => 300.0,
            Workload::Rnea => 830.0,
            Workload::Crba => 440.0,
            Workload::Coriolis => 1890.0,
            Workload::Gravity => 510.0,
            Workload::Aba => 1970.0,
            Workload::Ik => 2000.0,
        }
    }

    /// Runs the workload once; returns a number that depends on the result
    /// (so the optimiser cannot drop the call).
    pub fn run(&self, model: &RobotModel, s: &BenchState) -> f64 {
        match self {
            Workload::Fk => model.tool_pose(&s.q).translation.x,
            Workload::Jacobian => model.joint_jacobians(&s.q)[(0, 6)],
            Workload::Rnea => model.rnea(&s.q, &s.qd, &s.qdd)[0],
            Workload::Crba => model.mass_matrix(&s.q)[(0, 0)],
            Workload::Coriolis => model.coriolis_matrix(&s.q, &s.qd)[(0, 1)],
            Workload::Gravity => model.gravity_torques(&s.q)[1],
            Workload::Aba => model.aba(&s.q, &s.qd, &s.tau, &Joints::zeros())[0],
            Workload::Ik => match ArmPose::new(model, &s.pose, &IkConfig::default()) {
                Ok(p) => p.solve(s.psi, s.config)[0],
                Err(_) => 0.0,
            },
        }
    }
}

/// A measured workload.
#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    /// Workload name.
    pub name: &'static str,
    /// Best-round time per call (ns).
    pub ns_per_call: f64,
    /// The reference time (Pinocchio 4.1 or the IK target) (ns).
    pub reference_ns: f64,
}

/// How long to measure.
#[derive(Clone, Copy, Debug)]
pub struct BenchConfig {
    /// Calls per timed round.
    pub calls_per_round: usize,
    /// Rounds; the best is reported.
    pub rounds: usize,
    /// Distinct random states cycled through.
    pub states: usize,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            calls_per_round: 4_000,
            rounds: 200,
            states: 1000,
        }
    }
}

/// Deterministic random states within the joint limits (|q̇|, |q̈| ≤ 1).
pub fn sample_states(model: &RobotModel, n: usize) -> Vec<BenchState> {
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let lim = *model.limits();
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        // continuous joints (infinite limits) are sampled over one turn
        let q = Joints::from_fn(|i, _| {
            let lo = lim.lower[i].max(-std::f64::consts::PI);
            let hi = lim.upper[i].min(std::f64::consts::PI);
            lo + (hi - lo) * next()
        });
        let Some(config) = GlobalConfig::of(&q) else {
            continue;
        };
        let qd = Joints::from_fn(|_, _| 2.0 * next() - 1.0);
        let qdd = Joints::from_fn(|_, _| 2.0 * next() - 1.0);
        out.push(BenchState {
            tau: model.rnea(&q, &qd, &qdd),
            pose: model.tool_pose(&q),
            psi: arm_angle(model, &q),
            config,
            q,
            qd,
            qdd,
        });
    }
    out
}

/// Times every workload; best of `rounds`, ns per call.
pub fn measure(model: &RobotModel, cfg: &BenchConfig) -> Vec<BenchResult> {
    let states = sample_states(model, cfg.states.max(1));
    // One untimed pass over every workload first: the first one timed
    // otherwise pays for the CPU clocking up and for cold caches.
    for w in Workload::ALL {
        let acc: f64 = states.iter().map(|s| w.run(model, black_box(s))).sum();
        black_box(acc);
    }
    Workload::ALL
        .iter()
        .map(|w| {
            let mut best = f64::INFINITY;
            for _ in 0..cfg.rounds.max(1) {
                let start = Instant::now();
                let mut acc = 0.0;
                for k in 0..cfg.calls_per_round {
                    acc += w.run(model, black_box(&states[k % states.len()]));
                }
                black_box(acc);
                let ns = start.elapsed().as_nanos() as f64 / cfg.calls_per_round.max(1) as f64;
                best = best.min(ns);
            }
            BenchResult {
                name: w.name(),
                ns_per_call: best,
                reference_ns: w.reference_ns(),
            }
        })
        .collect()
}

/// The TOPP-RA benchmark's path (`benches/toppra.rs`, the peer script
/// `benches/peers/toppra.sh`): a smooth synthetic travel of all seven joints
/// between two drawing-like configurations, with a weave on every joint so
/// that `q''` is not zero; `s ∈ [0, 1]`. Returns `(q, q', q'')` at `s`;
/// every `q` is within the iiwa's position limits.
pub fn toppra_path_at(s: f64) -> ([f64; 7], [f64; 7], [f64; 7]) {
    use std::f64::consts::TAU;
    const QA: [f64; 7] = [-0.6, 0.5, 0.3, -1.4, -0.4, 0.9, 0.2];
    const QB: [f64; 7] = [0.7, 0.9, -0.4, -0.8, 0.5, 1.3, -0.6];
    const WEAVE: [f64; 7] = [0.1, 0.08, 0.15, 0.1, 0.2, 0.2, 0.3];
    const CYCLES: [f64; 7] = [1.0, 2.0, 1.0, 2.0, 3.0, 2.0, 3.0];
    let (mut q, mut dq, mut ddq) = ([0.0; 7], [0.0; 7], [0.0; 7]);
    for j in 0..7 {
        let w = TAU * CYCLES[j];
        q[j] = QA[j] + (QB[j] - QA[j]) * s + WEAVE[j] * (w * s).sin();
        dq[j] = (QB[j] - QA[j]) + WEAVE[j] * w * (w * s).cos();
        ddq[j] = -WEAVE[j] * w * w * (w * s).sin();
    }
    (q, dq, ddq)
}

/// [`toppra_path_at`] on `points` uniform grid points of `[0, 1]`: the grid
/// and the sampled path.
pub fn toppra_path(points: usize) -> (Vec<f64>, crate::toppra::JointPath) {
    assert!(points >= 2);
    let grid: Vec<f64> = (0..points)
        .map(|i| i as f64 / (points - 1) as f64)
        .collect();
    let mut path = crate::toppra::JointPath::with_capacity(7, points);
    for &s in &grid {
        let (q, dq, ddq) = toppra_path_at(s);
        path.push(&q, &dq, &ddq);
    }
    (grid, path)
}

/// The TOPP-RA benchmark's problem: [`toppra_path`] on `points` grid points
/// with the iiwa's joint velocity limits, the acceleration limits of
/// robot.md §1.2 and the torque limits scaled by `torque_scale` (1: the
/// KUKA limits, which this path does not reach; 0.25: the shoulder's
/// binds), at rest at both ends. This is the whole parameterisation's
/// input work: the torque coefficients are 2 RNEA calls and g(q) a point.
pub fn toppra_problem(
    model: &RobotModel,
    path: &crate::toppra::JointPath,
    grid: &[f64],
    torque_scale: f64,
) -> crate::toppra::Problem {
    use crate::toppra::{
        IIWA14_ACCELERATION_LIMITS, Problem, joint_acceleration, joint_torque, joint_velocity,
    };
    let torque = model.limits().effort.map(|t| t * torque_scale);
    Problem::at_rest(grid.to_vec())
        .with_first_order(joint_velocity(path, &model.limits().velocity))
        .with_second_order(joint_acceleration(path, &IIWA14_ACCELERATION_LIMITS))
        .with_second_order(joint_torque(model, path, &torque, &[]))
}
