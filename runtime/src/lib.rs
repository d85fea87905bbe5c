//! Controller runtime foundation: the KUKA LBR iiwa 14 R820 robot model of
//! thesis chapter 2 — URDF description, kinematics, analytic arm-angle IK and
//! rigid / reduced flexible-joint dynamics.
//!
//! Design:
//! - [`urdf`] loads any serial chain of seven revolute joints and reduces it
//!   to a canonical form (every joint about its local z), so that the hot
//!   algorithms are specialised, fixed-size and allocation-free.
//! - [`model`] places that chain in the thesis base frame 0 (DH table 2.1),
//!   adds the pen tool and the mounting (gravity), and gives forward
//!   kinematics, Jacobians (2.25) and `J̇q̇`.
//! - [`dynamics`] has RNEA, CRBA, the Christoffel Coriolis matrix (2.37),
//!   g(q) (2.35), ABA and the reduced flexible-joint model (2.42).
//! - [`plant`] steps the rigid or flexible-joint arm with friction (RK4).
//! - [`ik`](mod@ik) is the analytic arm-angle IK (2.1.2) with feasible ψ intervals;
//!   [`path_ik`] tracks one configuration and a continuous ψ along a path.
//! - [`toppra`] is the time-optimal path parameterisation by reachability
//!   analysis (Pham & Pham 2018) over a joint path, with velocity,
//!   acceleration, torque and Cartesian speed constraints.
//! - [`bench`](mod@bench) times every algorithm (criterion benches, `robodraw robot bench`).
//!
//! Units are SI throughout; `T_a_b` maps frame-b coordinates to frame a;
//! quaternions are (w, x, y, z). The runtime knows nothing of jobs or files.

/// The linear-algebra crate of the public API (`Joints`, `Jacobian`, …).
pub use nalgebra;

pub mod bench;
pub mod control;
pub mod dynamics;
mod fastmath;
pub mod ik;
pub mod interval;
pub mod model;
pub mod path_ik;
pub mod plant;
pub mod sim;
pub mod spatial;
pub mod toppra;
pub mod urdf;

pub use dynamics::FlexibleJoints;
pub use ik::{
    ArmPose, ConfigError, FeasibleArmAngles, GlobalConfig, IkConfig, IkError, IkSolutions,
    arm_angle, ik, unwrap_angles,
};
pub use model::{DhParameters, Jacobian, JointMatrix, Joints, ModelError, Mount, RobotModel, Tool};
pub use path_ik::{PathIkConfig, PathIkError, PathIkReason, PathIkSolution, solve_path};
pub use plant::{Friction, Integrator, Plant, PlantConfig, PlantError, PlantState};
pub use spatial::{SpatialInertia, Transform};
pub use urdf::{IIWA14_URDF, JointLimits, N_JOINTS, UrdfError};
