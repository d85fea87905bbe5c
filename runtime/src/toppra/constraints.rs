//! Constraint builders: the coefficients of eqs. (3)–(4) of Pham & Pham
//! (2018) from a joint path sampled on the grid.
//!
//! Joint velocity and acceleration work for any number of joints (the
//! tests use one); the torque and Cartesian builders need the iiwa model
//! and seven joints.

use super::{FirstOrder, Limit, SecondOrder};
use crate::model::{Joints, RobotModel};
use crate::urdf::N_JOINTS;
use nalgebra::Vector6;

/// Joint acceleration limits of the iiwa 14 R820, rad/s² (Drake's
/// `drake:acceleration`, measured; notes/robot.md §1.2). The URDF carries
/// no acceleration limits, hence this table.
pub const IIWA14_ACCELERATION_LIMITS: [f64; N_JOINTS] =
    [8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72];

/// A joint path sampled on the grid: `q`, `q' = dq/ds`, `q'' = d²q/ds²`,
/// `dof` values per grid point, row-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointPath {
    /// Joints per grid point.
    pub dof: usize,
    /// `q(s_i)`.
    pub q: Vec<f64>,
    /// `q'(s_i)`.
    pub dq: Vec<f64>,
    /// `q''(s_i)`.
    pub ddq: Vec<f64>,
}

impl JointPath {
    /// An empty path of `dof` joints with room for `points` grid points.
    pub fn with_capacity(dof: usize, points: usize) -> Self {
        JointPath {
            dof,
            q: Vec::with_capacity(dof * points),
            dq: Vec::with_capacity(dof * points),
            ddq: Vec::with_capacity(dof * points),
        }
    }

    /// Appends a grid point.
    pub fn push(&mut self, q: &[f64], dq: &[f64], ddq: &[f64]) {
        assert!(q.len() == self.dof && dq.len() == self.dof && ddq.len() == self.dof);
        self.q.extend_from_slice(q);
        self.dq.extend_from_slice(dq);
        self.ddq.extend_from_slice(ddq);
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.q.len().checked_div(self.dof).unwrap_or(0)
    }

    /// Whether the path has no grid points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `(q, q', q'')` of grid point `i` as robot joint vectors (`dof` = 7).
    pub fn joints(&self, i: usize) -> (Joints, Joints, Joints) {
        assert_eq!(self.dof, N_JOINTS, "the robot has {N_JOINTS} joints");
        let r = i * N_JOINTS..(i + 1) * N_JOINTS;
        (
            Joints::from_column_slice(&self.q[r.clone()]),
            Joints::from_column_slice(&self.dq[r.clone()]),
            Joints::from_column_slice(&self.ddq[r]),
        )
    }
}

/// `|q̇_j| = |q'_j| ṡ ≤ v_j`, i.e. `x ≤ (v_j / q'_j)²` (first order).
pub fn joint_velocity(path: &JointPath, limits: &[f64]) -> FirstOrder {
    assert_eq!(limits.len(), path.dof);
    let x_max = path
        .dq
        .iter()
        .enumerate()
        .map(|(k, &d)| {
            let v = limits[k % path.dof];
            if d == 0.0 {
                f64::INFINITY
            } else {
                (v / d) * (v / d)
            }
        })
        .collect();
    FirstOrder {
        limit: Limit::JointVelocity,
        dim: path.dof,
        x_max,
    }
}

/// `|q̈_j| ≤ a_j` with `q̈ = q' u + q'' x` (eq. 25): `a = q'`, `b = q''`.
pub fn joint_acceleration(path: &JointPath, limits: &[f64]) -> SecondOrder {
    assert_eq!(limits.len(), path.dof);
    SecondOrder {
        limit: Limit::JointAcceleration,
        dim: path.dof,
        a: path.dq.clone(),
        b: path.ddq.clone(),
        c: vec![0.0; path.dq.len()],
        lo: limits.iter().map(|a| -a).collect(),
        hi: limits.to_vec(),
    }
}

/// `|τ_j| ≤ τ_j,max` with the rigid-body dynamics (2.36) along the path,
/// `τ = M q' u + (M q'' + C(q, q') q') x + g − Jᵀw` (eq. 27), the
/// coefficients by RNEA calls as in toppra: `a = rnea(q, 0, q') − g`,
/// `b = rnea(q, q', q'') − g`, `c = g − J(q)ᵀ w`. (One RNEA sweep carrying
/// all three motions was tried: no faster than the three calls.) `wrench` is the wrench the
/// tool receives from the environment in the base frame, `[f; m]` (the
/// `check` stage's sign: `τ = rnea − Jᵀ w`), one per grid point or empty
/// (none). The motion's torque is linear in `(u, x)` only because `w` does
/// not depend on the speed.
pub fn joint_torque(
    model: &RobotModel,
    path: &JointPath,
    limits: &[f64; N_JOINTS],
    wrench: &[Vector6<f64>],
) -> SecondOrder {
    let n = path.len();
    assert!(
        wrench.is_empty() || wrench.len() == n,
        "one wrench per grid point"
    );
    let (mut a, mut b, mut c) = (
        vec![0.0; n * N_JOINTS],
        vec![0.0; n * N_JOINTS],
        vec![0.0; n * N_JOINTS],
    );
    let zero = Joints::zeros();
    for i in 0..n {
        let (q, dq, ddq) = path.joints(i);
        let g = model.gravity_torques(&q);
        let ai = model.rnea(&q, &zero, &dq) - g;
        let bi = model.rnea(&q, &dq, &ddq) - g;
        let ci = match wrench.get(i) {
            Some(w) => g - model.tool_jacobian(&q).tr_mul(w),
            None => g,
        };
        let r = i * N_JOINTS..(i + 1) * N_JOINTS;
        a[r.clone()].copy_from_slice(ai.as_slice());
        b[r.clone()].copy_from_slice(bi.as_slice());
        c[r].copy_from_slice(ci.as_slice());
    }
    SecondOrder {
        limit: Limit::JointTorque,
        dim: N_JOINTS,
        a,
        b,
        c,
        lo: limits.iter().map(|t| -t).collect(),
        hi: limits.to_vec(),
    }
}

/// `‖ṗ‖ = ‖p'(s)‖ ṡ ≤ v` for the tool tip, `p' = J_v(q) q'`:
/// `x ≤ v² / ‖p'‖²` (first order).
pub fn cartesian_speed(model: &RobotModel, path: &JointPath, v_max: f64) -> FirstOrder {
    let x_max = (0..path.len())
        .map(|i| {
            let (q, dq, _) = path.joints(i);
            let dp = model.tool_jacobian(&q).fixed_rows::<3>(0) * dq;
            let n2 = dp.norm_squared();
            if n2 == 0.0 {
                f64::INFINITY
            } else {
                v_max * v_max / n2
            }
        })
        .collect();
    FirstOrder {
        limit: Limit::CartesianSpeed,
        dim: 1,
        x_max,
    }
}
