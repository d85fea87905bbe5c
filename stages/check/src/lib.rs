//! Stage `check`: is the planned trajectory something the robot can do?
//!
//! The trajectory (pen tip pose in the base frame, from `transform`) is
//! sampled at a fixed period and turned into joint space by the analytic
//! arm-angle IK along the path (thesis 2.1.2, `robodraw_runtime::solve_path`:
//! one global configuration, ψ tracked continuously). Then every sample is
//! checked, in this order, and the first violation refuses the plan, naming
//! its time and joint:
//!
//! 1. the pen stays on the robot's side of its mounting plane (a floor robot
//!    works above its base plate; a pose that puts the object behind it is
//!    a pose error, not an IK curiosity);
//! 2. every pose is reachable within the joint position limits without a
//!    jump in joint space;
//! 3. joint velocities (central differences of the IK solution) are within
//!    the KUKA limits, at the samples and, proven by bounds on the pieces,
//!    between them (module `between`: the quintic a joint trajectory
//!    controller runs between two samples' q, q̇, q̈ stays within the
//!    velocity limits and the joint range);
//! 4. joint torques — inverse dynamics (RNEA) of the sampled motion minus
//!    the contact force mapped by Jᵀ (4.21) — are within the limits, at the
//!    samples and, proven by interval bounds of the dynamics over boxes of
//!    the pieces' states, between them (`between`, with
//!    [`robodraw_runtime::interval`]);
//! 5. the desired contact force never exceeds the job's force limit.
//!
//! So the joint limits (range, velocity, torque) of a passed check hold
//! for the motion between the samples too, as a joint trajectory
//! controller runs it. The 5 ms period is where the IK is solved (and what
//! the hand-off gives the controller); the pieces between samples are
//! bounded, not sampled more densely. The mounting plane and the force
//! limit are judged at the samples (the pen moves at most 0.3 mm between
//! two, at the travel speed cap, and the desired force is monotone between
//! them).
//!
//! With `timing.method = "time_optimal"`, [`check_time_optimal`] checks the
//! plan, re-times it by TOPP-RA along the joint path it found, and checks
//! the re-timed plan the same way (module `optimal`); the plan then
//! carries that trajectory ([`JointPlan::retimed`]).

pub mod between;
pub mod handoff;
mod optimal;
mod plan;

pub use optimal::{FRACTIONS, OptimalConfig, check_time_optimal, check_time_optimal_with};
pub use plan::{CheckConfig, CheckError, JointPlan, Peaks, Stop, check, check_with, never};

/// Bumped whenever the check's output for the same inputs changes.
/// 3: the arm-angle plan's grid is solved with an `atan2` within a few ulp
/// of the standard library's (the same plans on every job the tests run
/// and on the 10,000-stroke bench, bit for bit; a plan could differ only
/// where two grid paths cost the same to the last bits).
/// 4: the plan carries the re-timed trajectory (`retimed`, `None` unless
/// `timing.method = "time_optimal"`).
/// 5: velocities and position margins are proven between samples
/// (`between`): the peaks are the pieces' bounds, and a plan whose pieces
/// break a limit the samples keep is refused.
/// 6: torques are proven between samples (`between::prove_torques`): a
/// plan whose motion between two samples needs more than a limit is
/// refused.
/// 7: every angle of the arm-angle IK comes from `fastmath` (the solve's
/// `atan2`, and the reference plane's sines and cosines without any): the
/// joints within a few ulp of version 6's.
/// 8: every joint sine and cosine (the kinematics, the RNEA, the IK's
/// `sin ψ`) comes from `fastmath::sin_cos` instead of libm's: joints and
/// torques within a few ulp of version 7's, the same bits on every machine.
/// 9: the time-optimal law has no Cartesian acceleration bound near the
/// surface (the 3 mm touch zone) and a 30 ms smoothing window instead of
/// 50 ms (since then `timing.smoothing_ms`): time-optimal plans are
/// shorter; smooth ones are the same.
pub const VERSION: u32 = 9;
