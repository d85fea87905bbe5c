//! The cost of one configuration on a path (module doc of [`super`], eq. C1):
//! the joint-limit barrier plus the singularity barrier of the two hinges
//! the arm angle can move.

use crate::model::Joints;
use crate::urdf::{JointLimits, N_JOINTS};
use std::f64::consts::TAU;

/// The ψ-dependent hinges (0-based): q2 (shoulder) and q6 (wrist). q4 is
/// not among them: it is fixed by the shoulder–wrist distance (2.13).
const HINGES: [usize; 2] = [1, 5];

/// `c(q)` for one model (eq. C1).
#[derive(Clone, Copy, Debug)]
pub(super) struct ArmAngleCost {
    lower: [f64; N_JOINTS],
    upper: [f64; N_JOINTS],
    /// `r_i`, 0 for a joint without finite limits (it has no limit barrier).
    range: [f64; N_JOINTS],
    /// `k_s r_j` for q2 and q6.
    singular_weight: [f64; 2],
}

impl ArmAngleCost {
    /// The cost for `limits` with singularity weight `k_s`.
    pub(super) fn new(limits: &JointLimits, singularity_weight: f64) -> Self {
        let range: [f64; N_JOINTS] = std::array::from_fn(|i| {
            let r = limits.upper[i] - limits.lower[i];
            if r.is_finite() { r } else { 0.0 }
        });
        // a hinge without finite limits is still singular at 0: weigh it as
        // if its range were a full turn
        let singular_weight = HINGES.map(|i| {
            let r = if range[i] > 0.0 {
                range[i].min(TAU)
            } else {
                TAU
            };
            singularity_weight * r
        });
        Self {
            lower: limits.lower,
            upper: limits.upper,
            range,
            singular_weight,
        }
    }

    /// `c(q)`, for a checked solution (within the limits, hinges off 0).
    #[inline]
    pub(super) fn of(&self, q: &Joints) -> f64 {
        self.of_with_sines(q, Self::hinge_sines(q))
    }

    /// `c(q)` given `|sin q2|` and `|sin q6|` (the same for all four
    /// shoulder/wrist flips of a solution, so a caller scoring all of them
    /// computes the sines once).
    #[inline]
    pub(super) fn of_with_sines(&self, q: &Joints, hinge_sines: [f64; 2]) -> f64 {
        let mut c = 0.0;
        for i in 0..N_JOINTS {
            if self.range[i] > 0.0 {
                let d = (q[i] - self.lower[i]).min(self.upper[i] - q[i]).max(1e-12);
                c += self.range[i] / d;
            }
        }
        for (s, w) in hinge_sines.into_iter().zip(self.singular_weight) {
            c += w * (1.0 / s.max(1e-12) - 1.0);
        }
        c
    }

    /// `|sin q2|` and `|sin q6|`.
    #[inline]
    pub(super) fn hinge_sines(q: &Joints) -> [f64; 2] {
        HINGES.map(|i| crate::fastmath::sin_cos(q[i]).0.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;
    use std::f64::consts::FRAC_PI_2;

    fn cost(k: f64) -> ArmAngleCost {
        ArmAngleCost::new(RobotModel::iiwa14().limits(), k)
    }

    #[test]
    fn singular_angle_repels_like_a_limit_at_the_same_distance() {
        // q6 at ε from 0 with k_s = 1 costs as much as q6 at ε from its limit,
        // up to O(ε) (1/sin ε ≈ 1/ε) and the constant −1
        let c = cost(1.0);
        let eps = 1e-3;
        let base = Joints::from([0.0, FRAC_PI_2, 0.0, FRAC_PI_2, 0.0, FRAC_PI_2, 0.0]);
        let mut near_zero = base;
        near_zero[5] = eps;
        let mut near_limit = base;
        near_limit[5] = RobotModel::iiwa14().limits().upper[5] - eps;
        let at_zero = c.of(&near_zero) - c.of(&base);
        let at_limit = c.of(&near_limit) - c.of(&base);
        assert!(
            (at_zero / at_limit - 1.0).abs() < 0.01,
            "{at_zero} vs {at_limit}"
        );
    }

    #[test]
    fn singularity_term_vanishes_with_zero_slope_at_right_angles() {
        let c = cost(1.0);
        let limits_only = cost(0.0);
        let q = |q6: f64| Joints::from([0.3, FRAC_PI_2, -0.2, 1.0, 0.1, q6, 0.4]);
        let term = |q6: f64| c.of(&q(q6)) - limits_only.of(&q(q6));
        // q2 = 90° contributes nothing; q6 = 90° contributes nothing
        assert!(term(FRAC_PI_2).abs() < 1e-12);
        let h = 1e-4;
        assert!(((term(FRAC_PI_2 + h) - term(FRAC_PI_2 - h)) / (2.0 * h)).abs() < 1e-6);
        // at 30° the pivots turn twice as fast as the angular velocity: the
        // term is k_s r (2 − 1)
        let l = *RobotModel::iiwa14().limits();
        let r6 = l.upper[5] - l.lower[5];
        assert!(
            (term(FRAC_PI_2 / 3.0) - r6).abs() < 1e-3,
            "{}",
            term(FRAC_PI_2 / 3.0)
        );
    }
}
