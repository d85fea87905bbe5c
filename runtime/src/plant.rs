//! The simulated plant: the rigid (2.36) or reduced flexible-joint (2.42)
//! robot with joint friction, stepped at the control period.
//!
//! Design: the state is (q, q̇); torques are held constant over a period
//! (zero-order hold, as a real drive applies the command of one tick). The
//! integrator is the classical fourth-order Runge–Kutta method at the control
//! period (T_s = 125 µs by default, thesis 5.1), with the articulated-body
//! algorithm as the acceleration function: four ABA calls per step. RK4 is
//! not symplectic, but its local error O(T_s⁵) keeps the energy of the
//! unforced, frictionless arm constant to ~1e-10 over 10 s (tested), far
//! below anything a controller can notice, and unlike a symplectic Euler it
//! stays fourth-order accurate with the velocity-dependent friction and
//! Coriolis terms.
//!
//! Friction (viscous + Coulomb) acts at each joint:
//! `τ_f = −(F_v q̇ + F_c tanh(q̇ / v_s))`. The Coulomb step is smoothed over
//! `v_s` because an explicit integrator cannot resolve a true discontinuity;
//! keep `F_c / v_s` well below `2.7 m_ii / T_s` (about 20 N m s/rad for joint
//! 7 of the iiwa at 8 kHz) or the step goes unstable.

use crate::dynamics::FlexibleJoints;
use crate::model::{Joints, RobotModel};
use crate::urdf::N_JOINTS;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Joint friction `τ_f = −(F_v q̇ + F_c tanh(q̇ / v_s))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Friction {
    /// Viscous coefficients F_v (N m s/rad).
    pub viscous: [f64; N_JOINTS],
    /// Coulomb levels F_c (N m).
    pub coulomb: [f64; N_JOINTS],
    /// Velocity over which the Coulomb step is smoothed, v_s (rad/s).
    pub smoothing_velocity: f64,
}

impl Friction {
    /// No friction.
    pub const NONE: Friction = Friction {
        viscous: [0.0; N_JOINTS],
        coulomb: [0.0; N_JOINTS],
        smoothing_velocity: 0.01,
    };

    /// The identified iiwa 14 friction of Stürz, Affolter & Smith (IFAC 2017)
    /// as transcribed in notes/robot.md §1.3 D, smoothed over 0.01 rad/s.
    pub fn sturz_2017() -> Friction {
        Friction {
            viscous: [
                0.24150, 0.37328, 0.11025, 0.10000, 0.10000, 0.12484, 0.10000,
            ],
            coulomb: [
                0.31909, 0.18130, 0.07302, 0.17671, 0.03463, 0.13391, 0.08710,
            ],
            smoothing_velocity: 0.01,
        }
    }

    /// Friction torque acting on the joints at velocity `qd`.
    pub fn torque(&self, qd: &Joints) -> Joints {
        Joints::from_fn(|i, _| {
            -(self.viscous[i] * qd[i] + self.coulomb[i] * (qd[i] / self.smoothing_velocity).tanh())
        })
    }
}

impl Default for Friction {
    fn default() -> Self {
        Self::NONE
    }
}

/// How a step evaluates the accelerations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub enum Integrator {
    /// Classical RK4 with the articulated-body algorithm at every stage.
    #[default]
    Rk4,
    /// RK4 whose four stages share the mass matrix of the step's start (one
    /// CRBA and one Cholesky factor per step; each stage is an RNEA bias and
    /// a triangular solve): about half the cost. M changes by
    /// `∂M/∂q · q̇ · T_s` within a step (~1e-4 relative at 1 rad/s), so the
    /// stages' accelerations are off by that fraction of the *change* of q̈
    /// within the step; under feedback the two integrators agree to a few
    /// µrad (2.3e-6 rad over 2 s of a 0.6 rad/s motion, tested): one count
    /// of the simulated encoders, far below the model errors the cell adds
    /// on purpose.
    Rk4FrozenInertia,
}

/// How the plant is simulated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PlantConfig {
    /// Integration step = control period T_s (s).
    pub period: f64,
    /// Motor inertias and torque gain of the reduced model (2.42).
    pub flexible: FlexibleJoints,
    /// Joint friction.
    pub friction: Friction,
    /// The acceleration evaluation of a step.
    #[serde(default)]
    pub integrator: Integrator,
}

impl Default for PlantConfig {
    /// 125 µs, rigid, frictionless.
    fn default() -> Self {
        Self {
            period: 125e-6,
            flexible: FlexibleJoints::RIGID,
            friction: Friction::NONE,
            integrator: Integrator::Rk4,
        }
    }
}

/// Joint positions and velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// q (rad).
    pub q: Joints,
    /// q̇ (rad/s).
    pub qd: Joints,
}

/// Why a plant cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlantError {
    /// Bad step or friction parameters.
    #[error("plant configuration: {0}")]
    Config(String),
    /// The initial state is not finite.
    #[error("initial state has a non-finite value at joint {joint}")]
    State {
        /// 1-based joint.
        joint: usize,
    },
}

/// The simulated robot: steps (q, q̇) one control period at a time.
#[derive(Clone, Debug)]
pub struct Plant {
    model: RobotModel,
    config: PlantConfig,
    armature: Joints,
    state: PlantState,
    time: f64,
}

impl Plant {
    /// A plant at rest or moving, at time 0.
    pub fn new(
        model: RobotModel,
        config: PlantConfig,
        q0: Joints,
        qd0: Joints,
    ) -> Result<Self, PlantError> {
        if !(config.period.is_finite() && config.period > 0.0) {
            return Err(PlantError::Config(format!(
                "period {} s must be positive",
                config.period
            )));
        }
        if config.friction.smoothing_velocity.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            return Err(PlantError::Config(
                "friction smoothing velocity must be positive".into(),
            ));
        }
        let f = &config.flexible;
        for i in 0..N_JOINTS {
            if !(f.motor_inertia[i] >= 0.0 && f.torque_gain[i] > -1.0) {
                return Err(PlantError::Config(format!(
                    "joint {}: motor inertia must be ≥ 0 and K_τ > −1",
                    i + 1
                )));
            }
            if !(q0[i].is_finite() && qd0[i].is_finite()) {
                return Err(PlantError::State { joint: i + 1 });
            }
        }
        Ok(Self {
            armature: config.flexible.armature(),
            model,
            config,
            state: PlantState { q: q0, qd: qd0 },
            time: 0.0,
        })
    }

    /// The robot model simulated.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }
    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }
    /// Current state.
    pub fn state(&self) -> &PlantState {
        &self.state
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Joint accelerations for joint torques `tau` (motor side, after the
    /// torque loop) and external joint torques `tau_ext` (2.36), friction added.
    pub fn acceleration(&self, q: &Joints, qd: &Joints, tau: &Joints, tau_ext: &Joints) -> Joints {
        let total = tau + tau_ext + self.config.friction.torque(qd);
        self.model.aba(q, qd, &total, &self.armature)
    }

    /// Advances one period with `tau` and `tau_ext` held constant (RK4).
    pub fn step(&mut self, tau: &Joints, tau_ext: &Joints) {
        self.state = match self.config.integrator {
            Integrator::Rk4 => self.rk4(|q, qd| self.acceleration(q, qd, tau, tau_ext)),
            Integrator::Rk4FrozenInertia => {
                let mut m = self.model.mass_matrix(&self.state.q);
                for i in 0..N_JOINTS {
                    m[(i, i)] += self.armature[i];
                }
                let chol = m.cholesky().expect("the mass matrix is positive definite");
                self.rk4(|q, qd| {
                    let bias = self.model.rnea(q, qd, &Joints::zeros());
                    chol.solve(&(tau + tau_ext + self.config.friction.torque(qd) - bias))
                })
            }
        };
        self.time += self.config.period;
    }

    /// One classical RK4 step of (q, q̇) with the accelerations `accel`.
    fn rk4(&self, accel: impl Fn(&Joints, &Joints) -> Joints) -> PlantState {
        let h = self.config.period;
        let PlantState { q, qd } = self.state;
        let k1v = qd;
        let k1a = accel(&q, &qd);
        let q2 = q + k1v * (0.5 * h);
        let v2 = qd + k1a * (0.5 * h);
        let k2a = accel(&q2, &v2);
        let q3 = q + v2 * (0.5 * h);
        let v3 = qd + k2a * (0.5 * h);
        let k3a = accel(&q3, &v3);
        let q4 = q + v3 * h;
        let v4 = qd + k3a * h;
        let k4a = accel(&q4, &v4);
        PlantState {
            q: q + (k1v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0),
            qd: qd + (k1a + k2a * 2.0 + k3a * 2.0 + k4a) * (h / 6.0),
        }
    }

    /// Total mechanical energy `T + V` of the current state (J).
    pub fn energy(&self) -> f64 {
        let s = &self.state;
        self.model.kinetic_energy(&s.q, &s.qd, &self.armature) + self.model.potential_energy(&s.q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_opposes_motion() {
        let f = Friction::sturz_2017();
        let qd = Joints::from([1.0, -1.0, 0.5, -0.5, 0.2, -0.2, 0.1]);
        let t = f.torque(&qd);
        for i in 0..N_JOINTS {
            assert!(t[i] * qd[i] < 0.0);
        }
    }

    #[test]
    fn holding_gravity_keeps_the_arm_still() {
        let m = RobotModel::iiwa14();
        let q = Joints::from([0.2, 0.8, -0.3, -1.2, 0.4, 0.9, 0.1]);
        let g = m.gravity_torques(&q);
        let mut p = Plant::new(m, PlantConfig::default(), q, Joints::zeros()).unwrap();
        for _ in 0..800 {
            p.step(&g, &Joints::zeros());
        }
        assert!((p.state().q - q).norm() < 1e-12);
        assert!((p.time() - 0.1).abs() < 1e-12);
    }

    /// A drawing-like motion (a joint PD tracking a sinusoid at 0.6 rad/s)
    /// with friction and motor inertias: the frozen-inertia RK4 stays within
    /// 1e-5 rad of the full one over 2 s (measured: 2.3e-6 rad, about one
    /// count of the simulated encoders).
    #[test]
    fn frozen_inertia_rk4_agrees_with_full_rk4() {
        let m = RobotModel::iiwa14();
        let q0 = Joints::from([0.2, 0.8, -0.3, -1.2, 0.4, 0.9, 0.1]);
        let cfg = |integrator| PlantConfig {
            flexible: crate::sim::IIWA_DRIVES,
            friction: Friction::sturz_2017(),
            integrator,
            ..PlantConfig::default()
        };
        let mut a = Plant::new(m.clone(), cfg(Integrator::Rk4), q0, Joints::zeros()).unwrap();
        let mut b = Plant::new(
            m.clone(),
            cfg(Integrator::Rk4FrozenInertia),
            q0,
            Joints::zeros(),
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..16000 {
            let t = k as f64 * 125e-6;
            let target = q0 + Joints::from_element(0.3 * (2.0 * t).sin());
            // each plant under its own feedback: an open-loop arm would
            // amplify any difference
            for p in [&mut a, &mut b] {
                let s = *p.state();
                let tau = m.gravity_torques(&s.q)
                    + m.mass_matrix(&s.q) * ((target - s.q) * 400.0 - s.qd * 40.0);
                p.step(&tau, &Joints::zeros());
            }
            worst = worst.max((a.state().q - b.state().q).amax());
        }
        assert!(worst < 1e-5, "{worst}");
    }

    #[test]
    fn bad_period_is_rejected() {
        let c = PlantConfig {
            period: 0.0,
            ..PlantConfig::default()
        };
        let e = Plant::new(RobotModel::iiwa14(), c, Joints::zeros(), Joints::zeros());
        assert!(matches!(e, Err(PlantError::Config(_))));
    }
}
