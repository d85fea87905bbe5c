//! The generalised-momentum contact observer, eqs. (4.22)–(4.28).
//!
//! `r = K_c (M q̇ − ∫ (τ + Cᵀ q̇ − g + r) ds − p(0))` (4.23) obeys
//! `ṙ = K_c (τ_ext − r)` (4.25) because `Ṁ = C + Cᵀ` (4.24) for the
//! Christoffel C the model gives, so r is τ_ext through a first-order low
//! pass of bandwidth K_c. Discretised by forward Euler with the trapezoidal
//! rule for the known torques (as the ext_observer reference does, notes
//! robot.md §4); stable for K_c T_s < 2, i.e. K_c < 16 000 s⁻¹ at 8 kHz, far
//! above any useful gain (sensor noise grows with K_c).
//!
//! τ is the *link-side* joint torque the torque sensors measure, so the
//! motor friction (before the sensor) does not appear in r, and M is the
//! rigid-body mass matrix without the motor inertias (those act before the
//! sensor too).
//!
//! The contact force follows from (4.28), `f̂ = (J_vᵀ)⁺ r`, with moments set
//! to zero (4.27, a pen touches at a point). Model errors (a few percent of
//! the gravity torques) and sensor bias leave a slowly varying offset in r;
//! [`MomentumObserver::tare`] zeroes it while the pen is known to be free
//! (the executor tares right before every planned touch-down), as one does
//! with a real iiwa's external-torque estimate. The executor's q̇ comes
//! out of a state filter, so its observer filters ∫β alike
//! ([`MomentumObserver::filtered`]); without that, the filter's delay reads
//! the arm's jerk as a contact force.

use nalgebra::{Matrix3, Vector3};

use super::filter::{FilterGains, StateFilter};
use crate::model::{Jacobian, JointMatrix, Joints};
use crate::urdf::N_JOINTS;

/// Observer state.
#[derive(Clone, Copy, Debug)]
pub struct MomentumObserver {
    gain: Joints,
    period: f64,
    /// ∫ β ds, trapezoidal (β = τ + Cᵀq̇ − g).
    integral: Joints,
    /// ∫ r ds.
    feedback: Joints,
    p0: Joints,
    previous_beta: Joints,
    residual: Joints,
    offset: Joints,
    started: bool,
    /// The velocity filter, applied to ∫β as well (see [`Self::filtered`]).
    filter: Option<StateFilter<N_JOINTS>>,
}

impl MomentumObserver {
    /// An observer with diagonal gain K_c (1/s), for exact velocities.
    pub fn new(gain: Joints, period: f64) -> Self {
        Self {
            gain,
            period,
            integral: Joints::zeros(),
            feedback: Joints::zeros(),
            p0: Joints::zeros(),
            previous_beta: Joints::zeros(),
            residual: Joints::zeros(),
            offset: Joints::zeros(),
            started: false,
            filter: None,
        }
    }

    /// The observer for velocities that come out of the state filter
    /// `velocity` (5.1). The filter delays q̇, and with it the momentum
    /// `M q̇`, by about `b₁/b₀` (6.7 ms for the executor's 300 rad/s), while
    /// ∫β is not delayed: the residual of (4.23) then holds `−δ d(M q̈)/dt`,
    /// which at the joints' accelerations and the jerk of a time-optimal law
    /// is several newtons at the pen (measured on the rabbit's time-optimal
    /// plan: up to 7 N in free flight; filtered as below, 0.2 N, the cell's
    /// 2 % inertia error and the sensors' noise included). So ∫β is
    /// passed through the same filter: momentum and integral are delayed
    /// alike and `M H q̇ − H ∫β = H ∫τ_ext` (H the filter, M taken as slowly
    /// varying), i.e. r is τ_ext through H and the first-order low pass of
    /// (4.25): the contact is seen 2/ω later, the arm's motion is not seen.
    pub fn filtered(gain: Joints, period: f64, velocity: FilterGains) -> Self {
        Self {
            filter: Some(StateFilter::new(velocity, period, [0.0; N_JOINTS])),
            ..Self::new(gain, period)
        }
    }

    /// One period: the mass matrix and `Cᵀ q̇ − g` at the measured (q, q̇),
    /// and the measured joint torques τ. Returns r (before the tare offset).
    #[inline]
    pub fn step(
        &mut self,
        m: &JointMatrix,
        qd: &Joints,
        coriolis_t_qd_minus_g: &Joints,
        tau: &Joints,
    ) -> Joints {
        let p = m * qd;
        let beta = tau + coriolis_t_qd_minus_g;
        if !self.started {
            self.started = true;
            self.p0 = p;
            self.previous_beta = beta;
        }
        self.integral += (beta + self.previous_beta) * (0.5 * self.period);
        self.feedback += self.residual * self.period;
        self.previous_beta = beta;
        let known = match &mut self.filter {
            None => self.integral,
            Some(f) => {
                f.step(&self.integral.into());
                Joints::from(f.value())
            }
        };
        self.residual = (p - self.p0 - known - self.feedback).component_mul(&self.gain);
        self.residual
    }

    /// The residual r ≈ τ_ext (4.26), less the tare offset.
    #[inline]
    pub fn external_torque(&self) -> Joints {
        self.residual - self.offset
    }

    /// Takes the present residual as zero from now on.
    pub fn tare(&mut self) {
        self.offset = self.residual;
    }

    /// The contact force at the tool point, base frame (4.28): `f̂ =
    /// (J_v J_vᵀ)⁻¹ J_v r` with J_v the translational rows of the tool
    /// Jacobian. `None` at a translational singularity.
    #[inline]
    pub fn contact_force(&self, jacobian: &Jacobian) -> Option<Vector3<f64>> {
        let jv = jacobian.fixed_rows::<3>(0);
        let jjt: Matrix3<f64> = jv * jv.transpose();
        let inv = jjt.try_inverse()?;
        Some(inv * (jv * self.external_torque()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;
    use crate::plant::{Plant, PlantConfig};
    use crate::urdf::N_JOINTS;

    /// The tests' arm, its configuration and the 8 kHz period.
    const Q0: [f64; N_JOINTS] = [0.1, 0.6, -0.2, -1.3, 0.3, 0.8, 0.0];
    const H: f64 = 125e-6;

    /// The iiwa model and a plant of it at rest at `Q0`.
    fn arm() -> (RobotModel, Joints, Plant) {
        let model = RobotModel::iiwa14();
        let q0 = Joints::from(Q0);
        let plant = Plant::new(model.clone(), PlantConfig::default(), q0, Joints::zeros()).unwrap();
        (model, q0, plant)
    }

    /// A pushed arm: a constant force at the pen tip while gravity is held;
    /// the residual converges to Jᵀ f and the force estimate to f.
    #[test]
    fn residual_converges_to_the_external_torque_of_a_push() {
        let (model, q0, mut plant) = arm();
        let mut obs = MomentumObserver::new(Joints::from_element(200.0), H);
        let f = Vector3::new(1.5, -2.0, 3.0);
        for _ in 0..4000 {
            let s = *plant.state();
            let j = model.tool_jacobian(&s.q);
            let tau_ext = j.fixed_rows::<3>(0).transpose() * f;
            // a damped joint PD around q0 with gravity (inertia-scaled, so the
            // light wrist stays within the explicit step): the arm gives a little
            let m = model.mass_matrix(&s.q);
            let tau = model.gravity_torques(&s.q) - m * ((s.q - q0) * 400.0 + s.qd * 40.0);
            let c = model.coriolis_matrix(&s.q, &s.qd);
            let known = c.tr_mul(&s.qd) - model.gravity_torques(&s.q);
            obs.step(&m, &s.qd, &known, &tau);
            plant.step(&tau, &tau_ext);
        }
        let s = *plant.state();
        let j = model.tool_jacobian(&s.q);
        let want = j.fixed_rows::<3>(0).transpose() * f;
        let r = obs.external_torque();
        assert!((r - want).norm() < 1e-3 * want.norm(), "{r} vs {want}");
        let fh = obs.contact_force(&j).unwrap();
        assert!((fh - f).norm() < 1e-2, "{fh} vs {f}");
    }

    /// A free arm swung at the accelerations and jerk of a time-optimal
    /// law, its velocity from the executor's state filter: the plain
    /// observer reads the filter's delay as a force of newtons at the pen,
    /// the filtered one (which delays ∫β alike) stays near zero.
    #[test]
    fn filtering_the_known_torques_like_the_velocity_hides_the_motion() {
        let (model, q0, mut plant) = arm();
        let gains = Joints::from_element(150.0);
        let filter = FilterGains::critical(300.0);
        let mut plain = MomentumObserver::new(gains, H);
        let mut filtered = MomentumObserver::filtered(gains, H, filter);
        let mut velocity = StateFilter::<N_JOINTS>::new(filter, H, q0.into());
        let mut previous_mass: Option<JointMatrix> = None;
        let (mut worst_plain, mut worst_filtered): (f64, f64) = (0.0, 0.0);
        // joints 2, 4 and 6 swing ±0.1 rad at 1.5 Hz: q̈ up to 8.9 rad/s²,
        // jerk up to 84 rad/s³
        let w = 3.0 * std::f64::consts::PI;
        let amplitude = Joints::from([0.0, 0.1, 0.0, 0.1, 0.0, 0.1, 0.0]);
        for k in 0..16_000 {
            let t = k as f64 * H;
            let s = *plant.state();
            velocity.step(&s.q.into());
            let qd = Joints::from(velocity.derivative());
            let m = model.mass_matrix(&s.q);
            let n = model.rnea(&s.q, &qd, &Joints::zeros());
            let m_dot = previous_mass.map_or(JointMatrix::zeros(), |p| (m - p) / H);
            previous_mass = Some(m);
            // computed torque on the true state: the arm follows closely
            let (qd_d, qdd_d) = (
                amplitude * (w * (w * t).cos()),
                amplitude * (-w * w * (w * t).sin()),
            );
            let q_d = q0 + amplitude * (w * t).sin();
            let a = qdd_d + (q_d - s.q) * 400.0 + (qd_d - s.qd) * 40.0;
            let tau = model.rnea(&s.q, &s.qd, &a);
            let known = m_dot * qd - n;
            plain.step(&m, &qd, &known, &tau);
            filtered.step(&m, &qd, &known, &tau);
            plant.step(&tau, &Joints::zeros());
            if t > 0.2 {
                let j = model.tool_jacobian(&s.q);
                let f = |o: &MomentumObserver| o.contact_force(&j).unwrap().norm();
                worst_plain = worst_plain.max(f(&plain));
                worst_filtered = worst_filtered.max(f(&filtered));
            }
        }
        // measured: 2.6 N and 0.06 N
        assert!(
            worst_plain > 2.0,
            "the plain observer's error: {worst_plain} N"
        );
        assert!(
            worst_filtered < 0.1 * worst_plain,
            "{worst_filtered} N against {worst_plain} N"
        );
    }
}
