//! The orientation error of operational-space control, eqs. (4.1)–(4.4).

use nalgebra::{UnitQuaternion, Vector3};

/// `e_o = Δε = η_e ε_d − η_d ε_e − S(ε_d) ε_e` (4.4): the vector part of
/// `ΔQ = Q_d ⊗ Q_e⁻¹` (4.3), expressed in the base frame.
///
/// The sign of `Q_e` is chosen in the hemisphere of `Q_d` first: `Q` and
/// `−Q` are the same rotation, and without this the error of a small
/// rotation could point the long way round (|e_o| near 1 for a tiny error).
#[inline]
pub fn orientation_error(qd: &UnitQuaternion<f64>, qe: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (d, mut e) = (qd.quaternion(), *qe.quaternion());
    if d.coords.dot(&e.coords) < 0.0 {
        e = -e;
    }
    let (eta_d, eps_d) = (d.w, d.vector().into_owned());
    let (eta_e, eps_e) = (e.w, e.vector().into_owned());
    eps_d * eta_e - eps_e * eta_d - eps_d.cross(&eps_e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_the_vector_part_of_qd_times_qe_inverse() {
        let qd = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let qe = UnitQuaternion::from_euler_angles(0.25, -0.1, 1.0);
        let dq = qd * qe.inverse();
        let e = orientation_error(&qd, &qe);
        let v = dq.quaternion().vector() * dq.quaternion().w.signum();
        assert!((e - v).norm() < 1e-14, "{e} vs {v}");
    }

    #[test]
    fn aligned_is_zero_and_sign_flip_is_harmless() {
        let q = UnitQuaternion::from_euler_angles(0.7, 0.1, -2.0);
        let neg = UnitQuaternion::new_unchecked(-*q.quaternion());
        assert!(orientation_error(&q, &q).norm() < 1e-15);
        assert!(orientation_error(&q, &neg).norm() < 1e-15);
    }

    #[test]
    fn small_rotation_gives_half_the_angle_about_the_axis() {
        let qe = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let axis = Vector3::new(1.0, 2.0, -0.5).normalize();
        let qd = UnitQuaternion::from_scaled_axis(axis * 1e-3) * qe;
        let e = orientation_error(&qd, &qe);
        assert!((e - axis * 0.5e-3).norm() < 1e-9);
    }
}
