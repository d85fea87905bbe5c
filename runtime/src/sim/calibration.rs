//! The true robot: the nominal one with kinematic calibration errors (joint
//! placements and encoder offsets) and inertial errors.
//!
//! Design: the errors' *shape* is random (seeded): every joint placement
//! and the tool point shift by a normal vector, every encoder zero by a
//! normal angle, in the ratio 1 mm : 0.02°. Their *size* is then scaled so
//! that the encoder-based pen tip at a reference configuration is off by
//! exactly the requested distance (5.2.3 measured about 2 mm), which makes
//! the setting mean what a user reads it as. Masses, first moments and
//! inertias of each link are scaled by one factor `1 + ε`, ε normal with
//! the requested relative spread (clipped at three of them).

use nalgebra::Vector3;

use super::rng::Rng;
use crate::model::{Joints, RobotModel};
use crate::urdf::N_JOINTS;

/// The true robot and its encoders' zero errors.
#[derive(Clone, Debug)]
pub struct TrueRobot {
    /// The kinematics and dynamics the simulated arm really has.
    pub model: RobotModel,
    /// `q_true − q_measured`, rad.
    pub encoder_offset: Joints,
}

/// Error shape: per joint a placement shift (m per unit scale) and offset.
struct Shape {
    shifts: [Vector3<f64>; N_JOINTS],
    tool: Vector3<f64>,
    offsets: Joints,
}

fn apply(nominal: &RobotModel, shape: &Shape, scale: f64) -> TrueRobot {
    let mut model = nominal.clone();
    for i in 0..N_JOINTS {
        model.fast[i].translation += shape.shifts[i] * scale;
    }
    model.tool_in_link7.translation += shape.tool * scale;
    TrueRobot {
        model,
        encoder_offset: shape.offsets * scale,
    }
}

fn tip_error(nominal: &RobotModel, t: &TrueRobot, q_ref: &Joints) -> f64 {
    let truth = t.model.tool_pose(&(q_ref + t.encoder_offset)).translation;
    (truth - nominal.tool_pose(q_ref).translation).norm()
}

/// A true robot whose encoder-based tip at `q_ref` is `tip_error_m` off, and
/// whose link inertias are off by `inertia_error` (relative spread).
pub fn true_robot(
    nominal: &RobotModel,
    q_ref: &Joints,
    tip_error_m: f64,
    inertia_error: f64,
    rng: &mut Rng,
) -> TrueRobot {
    let mut v = || Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 1e-3;
    let shifts = std::array::from_fn(|_| v());
    let tool = v();
    let offsets = Joints::from_fn(|_, _| rng.normal() * 0.02f64.to_radians());
    let shape = Shape {
        shifts,
        tool,
        offsets,
    };
    let mut scale = 0.0;
    if tip_error_m > 0.0 {
        // the error is nearly linear in the scale: a few secant steps
        scale = 1.0;
        for _ in 0..6 {
            let e = tip_error(nominal, &apply(nominal, &shape, scale), q_ref);
            if e <= 0.0 {
                break;
            }
            scale *= tip_error_m / e;
        }
    }
    let mut t = apply(nominal, &shape, scale);
    for link in t.model.links.iter_mut() {
        let f =
            1.0 + (rng.normal() * inertia_error).clamp(-3.0 * inertia_error, 3.0 * inertia_error);
        link.mass *= f;
        link.h *= f;
        link.inertia *= f;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tip_error_is_the_one_asked_for() {
        let m = RobotModel::iiwa14();
        let q = Joints::from([0.1, 0.7, -0.2, -1.3, 0.2, 0.9, 0.3]);
        let t = true_robot(&m, &q, 2e-3, 0.02, &mut Rng::new(5));
        assert!((tip_error(&m, &t, &q) - 2e-3).abs() < 1e-6);
        // elsewhere it is of the same order, not the same
        let q2 = Joints::from([-0.3, 0.4, 0.3, -1.6, -0.2, 1.2, 0.0]);
        let e2 = tip_error(&m, &t, &q2);
        assert!(e2 > 0.3e-3 && e2 < 8e-3, "{e2}");
        let none = true_robot(&m, &q, 0.0, 0.0, &mut Rng::new(5));
        assert_eq!(tip_error(&m, &none, &q), 0.0);
    }
}
