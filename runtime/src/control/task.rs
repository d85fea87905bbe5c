//! Operational-space computed torque (4.11)–(4.19), hybrid force/motion
//! control (4.29)–(4.44) and null-space control (4.45)–(4.47) in one law.
//!
//! Design: the task is the pen tip's 6-D acceleration `a` (linear first, as
//! in eq. 2.25). Motion control gives `v_c` (4.19); along the pen axis — the
//! contact frame's z, with `R_0^c = R_0^e` as in the thesis — the force loop
//! `v_F` (4.20) replaces the motion loop, blended by the contact mode `m`
//! (Fig 5.5's soft switching): `a = v_c + m z (v_F − zᵀ v_c,lin)` in the
//! linear rows (the selection matrices (4.30), (4.37) with `Y_f = z`).
//! Then, with the natural inertia `M_d = Λ = (J M⁻¹ Jᵀ)⁻¹` (4.42) and the
//! inertia-weighted pseudo-inverse `J_M⁺ = M⁻¹ Jᵀ Λ` (4.36):
//!
//! `τ_d = M J_M⁺ (a − J̇q̇) + n − m Jᵀ ĥ_c + M P v_n`
//!      `= Jᵀ Λ (a − J̇q̇) + n − m Jᵀ ĥ_c + M P v_n`.
//!
//! This is (4.44) with every term in its bracket read as an acceleration
//! (the thesis's `M_d⁻¹ … M_d` pair cancels to that), and the neglected
//! `Ṫ_{0,v}^c ẋ_c` term of (4.43) neglected here too (the contact frame
//! turns slowly while drawing). Because `J M⁻¹ (M P v_n) = J P v_n = 0`, the
//! null-space term (4.47) leaves the pen's acceleration untouched (tested).
//! The compensation `−Jᵀ ĥ_c` (4.41) is scaled by the mode so that the
//! observer's noise does not enter free motion, and applied to the
//! pen-axis component of ĥ_c only (the force-controlled subspace: the
//! thesis assumes a frictionless contact, 4.2.2, where that is all of it). In [`TaskLaw::Motion`] the
//! force loop and the compensation are off: pure (4.11)–(4.19).
//!
//! The position integral of (4.19) runs only in the motion-controlled
//! directions and is clamped (anti-windup); the force integral runs while
//! `m > 0` and restarts at every contact.

use nalgebra::{Matrix6, SMatrix, UnitQuaternion, Vector3, Vector6};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::Desired;
use super::orientation::orientation_error;
use crate::model::{Jacobian, JointMatrix, Joints};

/// Gains of the task-space laws.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TaskGains {
    /// K_P of (4.19), 1/s².
    pub kp: f64,
    /// K_D, 1/s.
    pub kd: f64,
    /// K_I, 1/s³.
    pub ki: f64,
    /// K_o (on the quaternion error, ≈ half the angle), 1/s².
    pub ko: f64,
    /// K_ω, 1/s.
    pub kw: f64,
    /// K_Pf of (4.20), m/s² per N.
    pub kpf: f64,
    /// K_If, m/s³ per N.
    pub kif: f64,
    /// K_Df, 1/s.
    pub kdf: f64,
    /// K_pn of (4.45), 1/s².
    pub kpn: f64,
    /// K_dn, 1/s.
    pub kdn: f64,
}

impl Default for TaskGains {
    /// Position: a triple pole at 40 rad/s; orientation: critically damped at
    /// 40 rad/s (K_o is doubled because e_o is about half the angle); force:
    /// a triple pole at 15 rad/s on a pen of 1 N/mm (the simulated cell's
    /// default), well below the observer's 150 rad/s; null space: a soft
    /// spring to the joint-range centres. The thesis's Table A.5 values are
    /// not in the text; these were chosen by the same pole-placement rule.
    fn default() -> Self {
        let (w, wf, k_pen) = (40.0_f64, 15.0_f64, 1000.0);
        TaskGains {
            kp: 3.0 * w * w,
            kd: 3.0 * w,
            ki: w * w * w,
            ko: 2.0 * w * w,
            kw: 2.0 * w,
            kpf: 3.0 * wf * wf / k_pen,
            kif: wf * wf * wf / k_pen,
            kdf: 3.0 * wf,
            kpn: 25.0,
            kdn: 10.0,
        }
    }
}

/// Which law the task controller applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskLaw {
    /// Operational-space motion control only (4.11)–(4.19).
    Motion,
    /// Hybrid force/motion control (4.44).
    Hybrid,
}

/// What the task controller needs at one tick, all from sensors and the
/// nominal model.
#[derive(Clone, Copy, Debug)]
pub struct TaskInput<'a> {
    /// Encoder angles, rad.
    pub q: &'a Joints,
    /// Filtered joint velocities, rad/s.
    pub qd: &'a Joints,
    /// The controlled pen position (encoder FK, or fused with the optical), m.
    pub position: Vector3<f64>,
    /// The controlled orientation.
    pub orientation: UnitQuaternion<f64>,
    /// Mass matrix (with the motor inertias, 2.42).
    pub m: &'a JointMatrix,
    /// `n = C q̇ + g` (4.7).
    pub n: &'a Joints,
    /// Tool Jacobian (2.25).
    pub jacobian: &'a Jacobian,
    /// `J̇ q̇`.
    pub jdot_qdot: &'a Vector6<f64>,
    /// Estimated contact force on the pen, base frame (4.28), N.
    pub contact_force: Vector3<f64>,
}

/// The task controller's state (integrators).
#[derive(Clone, Copy, Debug)]
pub struct TaskController {
    gains: TaskGains,
    period: f64,
    centre: Joints,
    position_integral: Vector3<f64>,
    force_integral: f64,
    /// Largest |K_I ∫p̃| allowed, m/s².
    integral_limit: f64,
}

/// Why the task law has no answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskError {
    /// `J M⁻¹ Jᵀ` or `J Jᵀ` is singular: a kinematic singularity.
    Singular,
}

impl TaskController {
    /// A controller pulling the null space towards `centre` (4.45 uses the
    /// joint-range centres: zero for the iiwa).
    pub fn new(gains: TaskGains, period: f64, centre: Joints) -> Self {
        Self {
            gains,
            period,
            centre,
            position_integral: Vector3::zeros(),
            force_integral: 0.0,
            integral_limit: 2.0,
        }
    }

    /// Clears both integrators.
    pub fn reset(&mut self) {
        self.position_integral = Vector3::zeros();
        self.force_integral = 0.0;
    }

    /// The torque τ_d for `desired` (mode and press force from the plan).
    pub fn step(
        &mut self,
        law: TaskLaw,
        desired: &Desired,
        x: &TaskInput<'_>,
    ) -> Result<Joints, TaskError> {
        let g = self.gains;
        let j = x.jacobian;
        let v = j * x.qd;
        let lin_v = v.fixed_rows::<3>(0).into_owned();
        let ang_v = v.fixed_rows::<3>(3).into_owned();
        let axis = x.orientation * Vector3::z();
        let w = match law {
            TaskLaw::Motion => 0.0,
            TaskLaw::Hybrid => desired.mode.clamp(0.0, 1.0),
        };
        let e_p = desired.position - x.position;
        // (4.19), the integral only where motion is controlled
        let along = axis * (w * axis.dot(&e_p));
        self.position_integral += (e_p - along) * self.period;
        let limit = self.integral_limit / g.ki.max(1e-12);
        if self.position_integral.norm() > limit {
            self.position_integral *= limit / self.position_integral.norm();
        }
        let a_lin = desired.acceleration
            + (desired.velocity - lin_v) * g.kd
            + e_p * g.kp
            + self.position_integral * g.ki;
        let e_o = orientation_error(&desired.orientation, &x.orientation);
        let a_ang =
            desired.angular_acceleration + (desired.angular_velocity - ang_v) * g.kw + e_o * g.ko;
        // (4.20) along the pen axis: press force F = −f_c · z_e
        let press = -x.contact_force.dot(&axis);
        let mut a_lin = a_lin;
        if w > 0.0 {
            let err = desired.press_force - press;
            // integrate only at full force control: during a ramp the motion
            // loop still holds part of the axis, and an integral charged
            // against it would overshoot when the ramp ends
            if w >= 1.0 {
                self.force_integral += err * self.period;
            }
            let v_f = g.kpf * err + g.kif * self.force_integral - g.kdf * axis.dot(&lin_v);
            a_lin += axis * (w * (v_f - axis.dot(&a_lin)));
        } else {
            self.force_integral = 0.0;
        }
        let mut a = Vector6::zeros();
        a.fixed_rows_mut::<3>(0).copy_from(&a_lin);
        a.fixed_rows_mut::<3>(3).copy_from(&a_ang);
        let tau_task =
            dynamically_consistent(x.m, j, &(a - x.jdot_qdot)).ok_or(TaskError::Singular)?;
        let tau_null = self.null_space(x).ok_or(TaskError::Singular)?;
        let mut tau = tau_task + x.n + tau_null;
        if w > 0.0 {
            // only the force-controlled component (Y_f): compensating the
            // tangential friction with the observer's lagging estimate acts
            // as a delayed negative damping and shakes the arm (seen at
            // ~40 Hz in simulation); the motion loop rejects friction instead
            let normal = axis * axis.dot(&x.contact_force);
            tau -= j.fixed_rows::<3>(0).transpose() * (normal * w);
        }
        Ok(tau)
    }

    /// (4.45)–(4.47): `M P v_n`, `P = I − J⁺ J`, `J⁺ = Jᵀ (J Jᵀ)⁻¹` (4.16).
    fn null_space(&self, x: &TaskInput<'_>) -> Option<Joints> {
        let g = self.gains;
        let v_n = -(x.qd * g.kdn) - (x.q - self.centre) * g.kpn;
        let j = x.jacobian;
        let jjt: Matrix6<f64> = j * j.transpose();
        let y = jjt.cholesky()?.solve(&(j * v_n));
        let p_v = v_n - j.transpose() * y;
        Some(x.m * p_v)
    }
}

/// `Jᵀ Λ b` with `Λ = (J M⁻¹ Jᵀ)⁻¹`, i.e. `M J_M⁺ b` (4.36), (4.42).
#[inline]
pub fn dynamically_consistent(m: &JointMatrix, j: &Jacobian, b: &Vector6<f64>) -> Option<Joints> {
    let chol = m.cholesky()?;
    let minv_jt: SMatrix<f64, 7, 6> = chol.solve(&j.transpose());
    let lambda_inv: Matrix6<f64> = j * minv_jt;
    let f = lambda_inv.cholesky()?.solve(b);
    Some(j.transpose() * f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;

    fn input<'a>(
        model: &RobotModel,
        q: &'a Joints,
        qd: &'a Joints,
        m: &'a JointMatrix,
        n: &'a Joints,
        j: &'a Jacobian,
        jd: &'a Vector6<f64>,
    ) -> TaskInput<'a> {
        let pose = model.tool_pose(q);
        TaskInput {
            q,
            qd,
            position: pose.translation,
            orientation: UnitQuaternion::from_matrix(&pose.rotation),
            m,
            n,
            jacobian: j,
            jdot_qdot: jd,
            contact_force: Vector3::zeros(),
        }
    }

    /// With the exact model the closed loop is `ẍ = v_c` (4.18): the tip's
    /// acceleration from the forward dynamics equals the commanded one.
    #[test]
    fn tip_acceleration_equals_the_command() {
        let model = RobotModel::iiwa14();
        let q = Joints::from([0.2, 0.7, -0.1, -1.2, 0.3, 0.9, 0.2]);
        let qd = Joints::from([0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.0]);
        let (m, n) = (model.mass_matrix(&q), model.rnea(&q, &qd, &Joints::zeros()));
        let (j, jd) = (model.tool_jacobian(&q), model.tool_jdot_qdot(&q, &qd));
        let x = input(&model, &q, &qd, &m, &n, &j, &jd);
        let mut c = TaskController::new(TaskGains::default(), 125e-6, q);
        let v = j * qd;
        let desired = Desired {
            position: x.position,
            orientation: x.orientation,
            velocity: v.fixed_rows::<3>(0).into_owned(),
            angular_velocity: v.fixed_rows::<3>(3).into_owned(),
            acceleration: Vector3::new(0.3, -0.2, 0.1),
            angular_acceleration: Vector3::new(0.0, 0.5, -0.4),
            mode: 0.0,
            press_force: 0.0,
        };
        c.gains = TaskGains {
            kpn: 0.0,
            kdn: 0.0,
            ..TaskGains::default()
        };
        let tau = c.step(TaskLaw::Motion, &desired, &x).unwrap();
        let qdd = model.forward_dynamics_cholesky(&q, &qd, &tau, &Joints::zeros());
        let acc = j * qdd + jd;
        let want = Vector6::new(0.3, -0.2, 0.1, 0.0, 0.5, -0.4);
        assert!((acc - want).norm() < 1e-8, "{acc} vs {want}");
    }

    /// The null-space torque moves the joints but not the pen: zero tip
    /// acceleration from `M P v_n` alone.
    #[test]
    fn null_space_motion_leaves_the_pen_pose_unchanged() {
        let model = RobotModel::iiwa14();
        let q = Joints::from([0.4, 0.8, 0.6, -1.0, -0.5, 1.1, 0.3]);
        let qd = Joints::from([0.2, 0.1, -0.3, 0.2, 0.4, -0.1, 0.3]);
        let (m, n) = (model.mass_matrix(&q), Joints::zeros());
        let (j, jd) = (model.tool_jacobian(&q), Vector6::zeros());
        let x = input(&model, &q, &qd, &m, &n, &j, &jd);
        let c = TaskController::new(TaskGains::default(), 125e-6, Joints::zeros());
        let tau_n = c.null_space(&x).unwrap();
        assert!(tau_n.norm() > 1.0, "the null-space law does act: {tau_n}");
        let qdd = m.cholesky().unwrap().solve(&tau_n);
        assert!((j * qdd).norm() < 1e-10 * qdd.norm(), "{}", j * qdd);
    }

    /// In force-controlled contact the commanded tip acceleration along the
    /// pen axis is the force loop's `v_F`, and the tangential rows keep the
    /// motion command.
    #[test]
    fn hybrid_replaces_the_axis_row_by_the_force_loop() {
        let model = RobotModel::iiwa14();
        let q = Joints::from([0.0, 0.9, 0.0, -1.1, 0.0, 1.0, 0.0]);
        let qd = Joints::zeros();
        let (m, n) = (model.mass_matrix(&q), model.gravity_torques(&q));
        let (j, jd) = (model.tool_jacobian(&q), Vector6::zeros());
        let mut x = input(&model, &q, &qd, &m, &n, &j, &jd);
        let axis = x.orientation * Vector3::z();
        x.contact_force = -axis * 3.0; // pressing with 3 N
        let gains = TaskGains {
            kpn: 0.0,
            kdn: 0.0,
            ..TaskGains::default()
        };
        let mut c = TaskController::new(gains, 125e-6, q);
        let desired = Desired {
            position: x.position + axis * 0.002,
            orientation: x.orientation,
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
            mode: 1.0,
            press_force: 4.0,
        };
        let tau = c.step(TaskLaw::Hybrid, &desired, &x).unwrap();
        // the plant sees the real contact force too: Jᵀ f cancels the compensation
        let tau_total = tau + j.fixed_rows::<3>(0).transpose() * x.contact_force;
        let qdd = model.forward_dynamics_cholesky(&q, &qd, &tau_total, &Joints::zeros());
        let acc = j * qdd;
        let v_f = gains.kpf * 1.0 + gains.kif * 1.0 * 125e-6;
        let along = acc.fixed_rows::<3>(0).dot(&axis);
        assert!((along - v_f).abs() < 1e-8, "{along} vs {v_f}");
        assert!(acc.fixed_rows::<3>(3).norm() < 1e-8);
        let tangential = acc.fixed_rows::<3>(0) - axis * along;
        assert!(tangential.norm() < 1e-8, "{tangential}");
    }
}
