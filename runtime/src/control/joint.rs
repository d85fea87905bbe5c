//! Joint-space computed torque control with integral action (4.6)–(4.10),
//! and the C2 joint trajectory of the approach (5.2.1: "a twice continuously
//! differentiable trajectory of the 7-DOF robot joint angles … from the
//! current robot configuration to the initial pose of the drawing").

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::model::{JointMatrix, Joints};

/// Gains of (4.8): K_p, K_d, K_i (diagonal, the same for every joint).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct JointGains {
    /// K_p, 1/s².
    pub kp: f64,
    /// K_d, 1/s.
    pub kd: f64,
    /// K_i, 1/s³.
    pub ki: f64,
}

impl Default for JointGains {
    /// Error dynamics (4.9) with a triple pole at 20 rad/s:
    /// `(s + ω)³ = s³ + 3ω s² + 3ω² s + ω³`.
    fn default() -> Self {
        let w: f64 = 20.0;
        JointGains {
            kp: 3.0 * w * w,
            kd: 3.0 * w,
            ki: w * w * w,
        }
    }
}

/// The desired joint state at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTarget {
    /// q_d, rad.
    pub q: Joints,
    /// q̇_d, rad/s.
    pub qd: Joints,
    /// q̈_d, rad/s².
    pub qdd: Joints,
}

/// The computed torque law (4.10) with its integrator.
#[derive(Clone, Copy, Debug)]
pub struct JointComputedTorque {
    gains: JointGains,
    period: f64,
    integral: Joints,
}

impl JointComputedTorque {
    /// A controller with a zero integral.
    pub fn new(gains: JointGains, period: f64) -> Self {
        Self {
            gains,
            period,
            integral: Joints::zeros(),
        }
    }

    /// `τ_d = M (q̈_d + K_d q̃̇ + K_p q̃ + K_i ∫ q̃) + n` (4.10), with `n = C q̇ + g`.
    #[inline]
    pub fn step(
        &mut self,
        target: &JointTarget,
        q: &Joints,
        qd: &Joints,
        m: &JointMatrix,
        n: &Joints,
    ) -> Joints {
        let e = target.q - q;
        let ed = target.qd - qd;
        self.integral += e * self.period;
        let g = &self.gains;
        let v = target.qdd + ed * g.kd + e * g.kp + self.integral * g.ki;
        m * v + n
    }
}

/// A rest-to-rest quintic in joint space: `q(t) = q₀ + Δq s(t/T)` with
/// `s(x) = 10x³ − 15x⁴ + 6x⁵` (zero velocity and acceleration at both ends).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuinticJointPath {
    start: Joints,
    delta: Joints,
    duration: f64,
}

impl QuinticJointPath {
    /// From `start` to `end`, as fast as `max_velocity` and `max_acceleration`
    /// (rad/s, rad/s², per joint) allow, but at least `min_duration` s. The
    /// quintic's peak speed is 15/8 Δq/T and its peak acceleration
    /// 10/√3 Δq/T².
    pub fn new(
        start: Joints,
        end: Joints,
        max_velocity: &Joints,
        max_acceleration: &Joints,
        min_duration: f64,
    ) -> Self {
        let delta = end - start;
        let mut t = min_duration;
        for i in 0..delta.len() {
            let d = delta[i].abs();
            t = t.max(15.0 / 8.0 * d / max_velocity[i]);
            t = t.max((10.0 / 3f64.sqrt() * d / max_acceleration[i]).sqrt());
        }
        Self {
            start,
            delta,
            duration: t,
        }
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The target at `t` (held at the end after the duration).
    pub fn at(&self, t: f64) -> JointTarget {
        let big_t = self.duration;
        let x = (t / big_t).clamp(0.0, 1.0);
        let s = x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
        let sd = 30.0 * x * x * (1.0 - x) * (1.0 - x) / big_t;
        let sdd = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (big_t * big_t);
        JointTarget {
            q: self.start + self.delta * s,
            qd: self.delta * sd,
            qdd: self.delta * sdd,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frozen-joint case where the law is known: one joint with unit
    /// inertia, no n. The error obeys (4.9) exactly; from an initial error
    /// e₀ with q_d constant, `e(t)` is the solution of the cubic with the
    /// triple pole: `e₀ (1 + ωt − ω²t²) e^{−ωt}` for (s+ω)³ with ∫e(0) = 0 and
    /// ė(0) = 0.
    #[test]
    fn one_joint_error_decays_as_the_triple_pole() {
        let h = 1e-5;
        let gains = JointGains::default();
        let w = 20.0;
        let mut c = JointComputedTorque::new(gains, h);
        let (mut q, mut qd) = (0.0, 0.0);
        let target = JointTarget {
            q: Joints::from_element(0.01),
            qd: Joints::zeros(),
            qdd: Joints::zeros(),
        };
        let m = JointMatrix::identity();
        for k in 1..=20000 {
            let tau = c.step(
                &target,
                &Joints::from_element(q),
                &Joints::from_element(qd),
                &m,
                &Joints::zeros(),
            );
            qd += tau[0] * h;
            q += qd * h;
            let t = k as f64 * h;
            let e = 0.01 * (1.0 + w * t - w * w * t * t) * (-w * t).exp();
            assert!(
                ((0.01 - q) - e).abs() < 2e-5,
                "t = {t}: {} vs {e}",
                0.01 - q
            );
        }
    }

    #[test]
    fn quintic_is_rest_to_rest_and_within_limits() {
        let a = Joints::from([0.0, 0.5, 0.0, -1.0, 0.0, 1.0, 0.0]);
        let b = Joints::from([0.4, 0.2, -0.3, -1.5, 0.2, 0.5, 1.0]);
        let vmax = Joints::from_element(0.5);
        let amax = Joints::from_element(1.0);
        let p = QuinticJointPath::new(a, b, &vmax, &amax, 0.5);
        assert_eq!(p.at(0.0).q, a);
        assert!((p.at(p.duration()).q - b).norm() < 1e-15);
        assert!(p.at(0.0).qd.norm() == 0.0 && p.at(p.duration()).qdd.norm() < 1e-12);
        for k in 0..=1000 {
            let s = p.at(p.duration() * k as f64 / 1000.0);
            for i in 0..7 {
                assert!(s.qd[i].abs() <= vmax[i] * (1.0 + 1e-9));
                assert!(s.qdd[i].abs() <= amax[i] * (1.0 + 1e-9));
            }
        }
    }
}
