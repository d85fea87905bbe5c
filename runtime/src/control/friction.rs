//! The friction observer (2.44), in discrete time at T_s:
//!
//! `τ̂_f,k = −K_r B (θ̇_k − θ̂̇_k)`,
//! `θ̂̇_{k+1} = θ̂̇_k + T_s B⁻¹ (τ_m,k − τ_s,k − τ̂_f,k)`.
//!
//! It predicts the motor velocity from the motor equation
//! `B θ̈ = τ_m − τ_s − τ_f` without friction and reads the friction off the
//! difference to the measured velocity; adding τ̂_f to the command cancels
//! most of the joint friction (the controllers then assume none, 2.43).
//!
//! With the reduced model of 2.2.2 the motor velocity is the joint velocity
//! (stiff gears), and B is the effective motor inertia `(I + K_τ)⁻¹ B` the
//! torque loop leaves (2.42). The observer's error obeys
//! `ė = −K_r e + B⁻¹ τ_f`, so τ̂_f follows τ_f with bandwidth K_r.

use crate::model::Joints;

/// The friction observer's state.
#[derive(Clone, Copy, Debug)]
pub struct FrictionObserver {
    /// Effective motor inertia B (diagonal), kg m².
    inertia: Joints,
    /// Observer gain K_r (diagonal), 1/s.
    gain: Joints,
    /// θ̂̇, rad/s.
    velocity: Joints,
    period: f64,
}

impl FrictionObserver {
    /// An observer at rest. Joints whose `inertia` is zero get no friction
    /// estimate (there is no motor equation to observe).
    pub fn new(inertia: Joints, gain: Joints, period: f64) -> Self {
        Self {
            inertia,
            gain,
            velocity: Joints::zeros(),
            period,
        }
    }

    /// Starts from the measured velocity (no transient from a moving start).
    pub fn reset(&mut self, qd: &Joints) {
        self.velocity = *qd;
    }

    /// One period: `qd` the measured motor velocity, `tau_m` the torque
    /// commanded in the period that just ended, `tau_s` the torque sensors.
    /// Returns τ̂_f for the coming command (`τ_m = τ_d + τ̂_f`).
    #[inline]
    pub fn step(&mut self, qd: &Joints, tau_m: &Joints, tau_s: &Joints) -> Joints {
        let mut tau_f = Joints::zeros();
        for i in 0..qd.len() {
            let b = self.inertia[i];
            if b <= 0.0 {
                continue;
            }
            tau_f[i] = -self.gain[i] * b * (qd[i] - self.velocity[i]);
            self.velocity[i] += self.period / b * (tau_m[i] - tau_s[i] - tau_f[i]);
        }
        tau_f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1-DOF motor `B θ̈ = τ_m − τ_s − F` with constant friction F and
    /// constant sensor torque: the estimate converges to F.
    #[test]
    fn constant_friction_is_found() {
        let (b, f, ts, h) = (0.05, 0.3, 1.2, 125e-6);
        let mut obs =
            FrictionObserver::new(Joints::from_element(b), Joints::from_element(150.0), h);
        let (mut v, mut est) = (0.0, Joints::zeros());
        for _ in 0..16000 {
            let tau_m = Joints::from_element(2.0) + est; // compensated command
            est = obs.step(&Joints::from_element(v), &tau_m, &Joints::from_element(ts));
            v += h / b * (tau_m[0] - ts - f);
        }
        assert!((est[0] - f).abs() < 1e-6, "{}", est[0]);
    }
}
