//! The controller runtime of thesis chapter 4: every law is its own type
//! with a `step` at the control period T_s = 125 µs, and the [`Robot`] trait
//! is the one seam between the controllers and whatever robot they drive
//! (the simulated cell of [`crate::sim`], or a real-robot adapter).
//!
//! Design:
//! - **Sensors only.** A controller sees what [`Robot::read`] gives — encoder
//!   angles, joint-torque sensors, optical samples of the pen — never the
//!   true state. Velocities come from a state filter on the encoders
//!   (5.1), as the thesis computes them "numerically with a filter".
//! - **Nominal model.** Every model term (M, C, g, J, J̇q̇) is evaluated on
//!   the nominal [`RobotModel`](crate::RobotModel); the robot it drives may differ (the
//!   simulator's true robot does, by calibration and inertial errors).
//! - **No allocation in a step.** All state is fixed-size and built in the
//!   constructors; histories (the optical latency buffer) are allocated once.
//! - **Pieces.** [`friction`] (2.44), [`observer`] (4.23)–(4.28),
//!   [`filter`] (5.1)–(5.3), [`joint`] (4.10), [`task`] (4.11)–(4.19),
//!   (4.29)–(4.47), and [`executor`] which strings them into a drawing run:
//!   approach in joint space, the plan in operational space, contact
//!   supervision, faults and a safe retract.
//!
//! Sign convention for forces: the thesis writes the contact force on the
//! end-effector along the tool z axis, so pressing gives f_c < 0 (f_d = −4 N
//! on the rabbit). The runtime uses the *press force* `F = −f_c · z_e ≥ 0`
//! throughout, which keeps the force loop's signs readable.

pub mod executor;
pub mod filter;
pub mod friction;
pub mod joint;
pub mod observer;
pub mod orientation;
pub mod task;

use nalgebra::{UnitQuaternion, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::model::Joints;

/// One optical measurement of the pen tip pose (base frame), as a tracker
/// delivers it: late, with the time it was captured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpticalSample {
    /// When the cameras captured it, s (robot clock).
    pub captured_at: f64,
    /// Pen tip position, m.
    pub position: Vector3<f64>,
    /// Tool orientation.
    pub orientation: UnitQuaternion<f64>,
}

/// What a robot's sensors report at one control tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensors {
    /// Robot clock, s.
    pub time: f64,
    /// Encoder joint angles, rad.
    pub q: Joints,
    /// Joint-torque sensor readings (link side), N m.
    pub tau: Joints,
    /// A new optical sample, if one arrived since the last tick.
    pub optical: Option<OpticalSample>,
}

/// The seam between controllers and a robot: read the sensors, command
/// motor torques, one control period at a time.
pub trait Robot {
    /// Control period T_s, s.
    fn period(&self) -> f64;
    /// The sensors at the current tick.
    fn read(&mut self) -> Sensors;
    /// Commands the motor torques for the coming period and advances to the
    /// next tick.
    fn write(&mut self, tau: &Joints);
}

/// How the drawing is controlled (thesis 5.2.3, 5.2.4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ControlMode {
    /// Pure operational-space motion control (4.11)–(4.19): the thesis's
    /// comparison; the pen is pushed into the planned surface by the depth
    /// that gives the target force on the nominal pen.
    Motion,
    /// Hybrid force/motion control (4.44) on encoder positions.
    Hybrid,
    /// Hybrid control with the optically measured pen pose as the controlled
    /// position (5.2.3), fused with the encoders (see [`executor`]).
    #[default]
    HybridOptical,
}

impl ControlMode {
    /// The name used in job files and metrics.
    pub fn as_str(self) -> &'static str {
        match self {
            ControlMode::Motion => "motion",
            ControlMode::Hybrid => "hybrid",
            ControlMode::HybridOptical => "hybrid_optical",
        }
    }
}

/// The desired pen state at one instant, in the base frame (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Desired {
    /// Pen tip position, m.
    pub position: Vector3<f64>,
    /// Tool orientation (z = pen axis, into the surface).
    pub orientation: UnitQuaternion<f64>,
    /// Linear velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Linear acceleration, m/s².
    pub acceleration: Vector3<f64>,
    /// Angular acceleration, rad/s².
    pub angular_acceleration: Vector3<f64>,
    /// Contact mode 0 … 1 (Fig 5.5).
    pub mode: f64,
    /// Desired press force, N (≥ 0; the thesis's −f_d).
    pub press_force: f64,
}

/// The plan the executor follows: the desired state at any time, and where
/// the pen is next meant to touch the surface (for contact supervision).
pub trait Reference {
    /// Duration of the plan, s.
    fn duration(&self) -> f64;
    /// The desired state at plan time `t` (increasing between calls).
    fn sample(&mut self, t: f64) -> Desired;
    /// The next planned touch-down at or after `t`: its time and pen tip
    /// position (the start of the next contact ramp).
    fn next_touchdown(&self, t: f64) -> Option<(f64, Vector3<f64>)>;
}
