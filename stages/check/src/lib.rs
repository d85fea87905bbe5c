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
//!    the contact force mapped by Jᵀ (4.21) — are within the limits;
//! 5. the desired contact force never exceeds the job's force limit.
//!
//! What stays sampled, and why 5 ms: the torques (a function of the
//! dynamics, not a polynomial; see `between`). Between samples they change
//! with q̈ and the state; at Δt = 5 ms the iiwa's accelerations change by at
//! most |q⃛|·Δt, a few rad/s² on the jerk-bounded laws, and the runtime's own
//! guards watch the torques at 8 kHz.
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
pub const VERSION: u32 = 5;
