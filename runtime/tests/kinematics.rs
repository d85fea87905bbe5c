//! Kinematics identities: DH table 2.1 against the URDF chain, Jacobians
//! (2.25) and J̇q̇ against finite differences.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robodraw_runtime::spatial::{Transform, rot_z, rotation_angle};
use robodraw_runtime::{Joints, RobotModel, Tool};

fn random_q(rng: &mut ChaCha8Rng, m: &RobotModel) -> Joints {
    let l = m.limits();
    Joints::from_fn(|i, _| rng.random_range(l.lower[i]..l.upper[i]))
}

#[test]
fn dh_fk_equals_urdf_fk_on_random_q() {
    let m = RobotModel::iiwa14();
    let off = *m.dh_frame_offsets();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        let q = random_q(&mut rng, &m);
        let dh = m.dh_frames(&q);
        let urdf = m.link_frames(&q);
        for i in 0..7 {
            let (dp, dr) = dh[i].compose(&off[i]).distance(&urdf[i]);
            worst = worst.max(dp).max(dr);
        }
        let (dp, dr) = m.dh_tool_pose(&q).distance(&m.tool_pose(&q));
        worst = worst.max(dp).max(dr);
    }
    assert!(worst < 1e-13, "largest DH/URDF difference {worst:e}");
}

/// Flange pose straight from the URDF text (independent of the canonical
/// reduction): product of `origin · Rz(q)` along Drake's joints.
fn drake_flange(q: &Joints) -> Transform {
    let robot = urdf_rs::read_from_string(robodraw_runtime::IIWA14_URDF).unwrap();
    let mut t = Transform::IDENTITY;
    let mut link = "iiwa_link_0".to_string();
    let mut i = 0;
    while let Some(j) = robot.joints.iter().find(|j| j.parent.link == link) {
        let o = Transform::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
        t = t.compose(&o);
        if j.joint_type == urdf_rs::JointType::Revolute {
            assert_eq!(j.axis.xyz.0, [0.0, 0.0, 1.0]);
            t = t.compose(&Transform::from_rotation(rot_z(q[i])));
            i += 1;
        }
        link = j.child.link.clone();
    }
    assert_eq!(link, "iiwa_link_ee_kuka");
    t
}

#[test]
fn thesis_base_is_drake_base_turned_by_pi_and_flange_is_0126_past_frame_7() {
    let m = RobotModel::iiwa14();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let base = Transform::from_rotation(rot_z(std::f64::consts::PI));
    for _ in 0..200 {
        let q = random_q(&mut rng, &m);
        let drake = base.compose(&drake_flange(&q));
        let ours = m.frame_pose("iiwa_link_ee_kuka", &q).unwrap();
        let (dp, dr) = drake.distance(&ours);
        assert!(dp < 1e-13 && dr < 1e-13);
        // DH frame 7 (wrist centre) + 0.126 m along z7 is the flange, turned by π about z
        let f7 = m.dh_frames(&q)[6];
        let flange = f7.compose(&Transform::new(
            rot_z(std::f64::consts::PI),
            Vector3::new(0.0, 0.0, 0.126),
        ));
        let (dp, dr) = flange.distance(&drake);
        assert!(dp < 1e-13 && dr < 1e-13, "{dp} {dr}");
    }
}

#[test]
fn tool_length_is_measured_from_frame_7() {
    let m = RobotModel::iiwa14()
        .with_tool(Tool::from_flange(0.15))
        .unwrap();
    assert!((m.tool().length - 0.276).abs() < 1e-15);
    let q = Joints::from([0.3, 0.5, -0.2, -1.0, 0.4, 1.1, 0.0]);
    let f7 = m.dh_frames(&q)[6];
    let tip = m.tool_pose(&q);
    assert!((tip.translation - f7.transform_point(&Vector3::new(0.0, 0.0, 0.276))).norm() < 1e-14);
    assert!((tip.rotation - f7.rotation).norm() < 1e-14);
}

/// Orientation difference as a rotation vector (small angles).
fn rotvec(r: &Matrix3<f64>) -> Vector3<f64> {
    let a = rotation_angle(r);
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    if a < 1e-12 {
        v * 0.5
    } else {
        v * (a / (2.0 * a.sin()))
    }
}

fn q_strategy() -> impl Strategy<Value = Joints> {
    proptest::array::uniform7(-2.0f64..2.0).prop_map(Joints::from)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn tool_jacobian_matches_finite_differences(q in q_strategy()) {
        let m = RobotModel::iiwa14();
        let j = m.tool_jacobian(&q);
        let h = 1e-6;
        for k in 0..7 {
            let mut qp = q; qp[k] += h;
            let mut qm = q; qm[k] -= h;
            let (tp, tm) = (m.tool_pose(&qp), m.tool_pose(&qm));
            let v = (tp.translation - tm.translation) / (2.0 * h);
            let w = rotvec(&(tp.rotation * tm.rotation.transpose())) / (2.0 * h);
            for r in 0..3 {
                prop_assert!((j[(r, k)] - v[r]).abs() < 1e-8);
                prop_assert!((j[(r + 3, k)] - w[r]).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn com_jacobians_match_finite_differences(q in q_strategy()) {
        let m = RobotModel::iiwa14();
        let js = m.com_jacobians(&q);
        let h = 1e-6;
        for k in 0..7 {
            let mut qp = q; qp[k] += h;
            let mut qm = q; qm[k] -= h;
            let (cp, cm) = (m.link_coms(&qp), m.link_coms(&qm));
            let (fp, fm) = (m.link_frames(&qp), m.link_frames(&qm));
            for link in 0..7 {
                let v = (cp[link] - cm[link]) / (2.0 * h);
                let w = rotvec(&(fp[link].rotation * fm[link].rotation.transpose())) / (2.0 * h);
                for r in 0..3 {
                    prop_assert!((js[link][(r, k)] - v[r]).abs() < 1e-8);
                    prop_assert!((js[link][(r + 3, k)] - w[r]).abs() < 1e-8);
                }
            }
        }
    }

    #[test]
    fn jdot_qdot_matches_finite_differences(q in q_strategy(), qd in q_strategy()) {
        let m = RobotModel::iiwa14();
        let h = 1e-6;
        let jp = m.tool_jacobian(&(q + qd * h));
        let jm = m.tool_jacobian(&(q - qd * h));
        let fd = (jp - jm) / (2.0 * h) * qd;
        let a = m.tool_jdot_qdot(&q, &qd);
        prop_assert!((fd - a).norm() < 1e-6, "{} vs {}", fd, a);
    }

    #[test]
    fn joint_jacobians_give_every_point_jacobian(q in q_strategy()) {
        let m = RobotModel::iiwa14();
        let s = m.joint_jacobians(&q);
        let tip = m.tool_pose(&q).translation;
        let j = m.tool_jacobian(&q);
        for k in 0..7 {
            let z = Vector3::new(s[(3, k)], s[(4, k)], s[(5, k)]);
            let v = Vector3::new(s[(0, k)], s[(1, k)], s[(2, k)]) + z.cross(&tip);
            for r in 0..3 {
                prop_assert!((v[r] - j[(r, k)]).abs() < 1e-12);
            }
        }
    }
}
