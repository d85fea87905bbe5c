//! The canonical reduction does not depend on how a URDF chooses its link
//! frames: the iiwa with link 3's frame tilted (Rz(0.2) Rx(0.3))
//! (joint axis, inertial and the next joint origin re-expressed to match) is
//! the same robot, and exercises the general (non-permutation) joint
//! placements of every algorithm.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robodraw_runtime::spatial::{Transform, rot_x, rot_z};
use robodraw_runtime::{IIWA14_URDF, Joints, RobotModel};

fn rpy(r: &Matrix3<f64>) -> String {
    let (roll, pitch, yaw) = Rotation3::from_matrix_unchecked(*r).euler_angles();
    format!("{roll:.17} {pitch:.17} {yaw:.17}")
}

fn xyz(v: &Vector3<f64>) -> String {
    format!("{:.17} {:.17} {:.17}", v.x, v.y, v.z)
}

fn tilted_urdf() -> String {
    // Rz(0.2) Rx(0.3): the canonical frame of link 3 ends up turned by 0.2 rad
    // about the joint axis, so its placements are no longer signed permutations
    let tilt = rot_z(0.2) * rot_x(0.3);
    let tt = tilt.transpose();
    let pi = std::f64::consts::PI;
    let half = std::f64::consts::FRAC_PI_2;
    let j3 = Transform::from_xyz_rpy([0.0, 0.2045, 0.0], [half, 0.0, pi]);
    let j4 = Transform::from_xyz_rpy([0.0, 0.0, 0.2155], [half, 0.0, 0.0]);
    let axis = tt * Vector3::z();
    let mut urdf = IIWA14_URDF.to_string();
    let replace = |u: &mut String, from: &str, to: String| {
        assert!(u.contains(from), "{from}");
        *u = u.replacen(from, &to, 1);
    };
    replace(
        &mut urdf,
        "<origin xyz=\"0 0.2045 0\" rpy=\"1.5707963267948966 0 3.141592653589793\"/>\n    <axis xyz=\"0 0 1\"/>",
        format!(
            "<origin xyz=\"0 0.2045 0\" rpy=\"{}\"/>\n    <axis xyz=\"{}\"/>",
            rpy(&(j3.rotation * tilt)),
            xyz(&axis)
        ),
    );
    replace(
        &mut urdf,
        "<origin xyz=\"0 0.03 0.13\" rpy=\"0 0 0\"/>",
        format!(
            "<origin xyz=\"{}\" rpy=\"{}\"/>",
            xyz(&(tt * Vector3::new(0.0, 0.03, 0.13))),
            rpy(&tt)
        ),
    );
    replace(
        &mut urdf,
        "<origin xyz=\"0 0 0.2155\" rpy=\"1.5707963267948966 0 0\"/>\n    <axis xyz=\"0 0 1\"/>\n    <limit lower=\"-2.0943951023931953\" upper=\"2.0943951023931953\" effort=\"176\"",
        format!(
            "<origin xyz=\"{}\" rpy=\"{}\"/>\n    <axis xyz=\"0 0 1\"/>\n    <limit lower=\"-2.0943951023931953\" upper=\"2.0943951023931953\" effort=\"176\"",
            xyz(&(tt * j4.translation)),
            rpy(&(tt * j4.rotation))
        ),
    );
    urdf
}

#[test]
fn tilted_link_frames_give_the_same_robot() {
    let a = RobotModel::iiwa14();
    let b = RobotModel::from_urdf(&tilted_urdf()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let q = Joints::from_fn(|_, _| rng.random_range(-2.0..2.0));
        let qd = Joints::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let qdd = Joints::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let (dp, dr) = a.tool_pose(&q).distance(&b.tool_pose(&q));
        assert!(dp < 1e-12 && dr < 1e-12);
        assert!((a.mass_matrix(&q) - b.mass_matrix(&q)).amax() < 1e-12);
        assert!((a.gravity_torques(&q) - b.gravity_torques(&q)).amax() < 1e-12);
        assert!((a.rnea(&q, &qd, &qdd) - b.rnea(&q, &qd, &qdd)).amax() < 1e-12);
        assert!((a.coriolis_matrix(&q, &qd) - b.coriolis_matrix(&q, &qd)).amax() < 1e-12);
        let tau = a.rnea(&q, &qd, &qdd);
        let z = Joints::zeros();
        assert!((b.aba(&q, &qd, &tau, &z) - qdd).amax() < 1e-9);
        assert!((a.tool_jacobian(&q) - b.tool_jacobian(&q)).amax() < 1e-12);
    }
}
