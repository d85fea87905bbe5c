//! Dynamics identities: RNEA = M q̈ + C q̇ + g (2.36), Ṁ − 2C skew, C from the
//! Christoffel symbols of M (2.37), M from the Jacobian sum (2.32), g = ∂V/∂q
//! (2.35), ABA = Cholesky, and energy conservation of the simulated plant.

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robodraw_runtime::{
    FlexibleJoints, JointMatrix, Joints, Mount, Plant, PlantConfig, RobotModel, Tool,
};

fn vec7() -> impl Strategy<Value = Joints> {
    proptest::array::uniform7(-2.0f64..2.0).prop_map(Joints::from)
}

fn model() -> RobotModel {
    // a tool mass and a custom gravity so no term hides behind a zero
    RobotModel::iiwa14()
        .with_tool(Tool {
            length: 0.276,
            mass: 0.4,
            com_distance: 0.2,
        })
        .unwrap()
        .with_mount(Mount::Custom([1.0, -2.0, 9.5]))
        .unwrap()
}

/// ∂M/∂q_i by central differences.
fn dm(m: &RobotModel, q: &Joints, i: usize) -> JointMatrix {
    let h = 1e-6;
    let mut qp = *q;
    qp[i] += h;
    let mut qm = *q;
    qm[i] -= h;
    (m.mass_matrix(&qp) - m.mass_matrix(&qm)) / (2.0 * h)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn rnea_equals_m_qdd_plus_c_qd_plus_g(q in vec7(), qd in vec7(), qdd in vec7()) {
        let m = model();
        let lhs = m.rnea(&q, &qd, &qdd);
        let rhs = m.mass_matrix(&q) * qdd + m.coriolis_matrix(&q, &qd) * qd + m.gravity_torques(&q);
        prop_assert!((lhs - rhs).norm() < 1e-10, "{}", (lhs - rhs).norm());
    }

    #[test]
    fn mdot_minus_2c_is_skew_symmetric(q in vec7(), qd in vec7()) {
        let m = model();
        let h = 1e-6;
        let mdot = (m.mass_matrix(&(q + qd * h)) - m.mass_matrix(&(q - qd * h))) / (2.0 * h);
        let n = mdot - m.coriolis_matrix(&q, &qd) * 2.0;
        prop_assert!((n + n.transpose()).amax() < 1e-7, "{}", (n + n.transpose()).amax());
    }

    #[test]
    fn coriolis_transpose_qd_is_mdot_qd_minus_c_qd(q in vec7(), qd in vec7()) {
        let m = model();
        let h = 1e-6;
        let mdot = (m.mass_matrix(&(q + qd * h)) - m.mass_matrix(&(q - qd * h))) / (2.0 * h);
        let expect = mdot * qd - m.coriolis_torques(&q, &qd);
        prop_assert!((m.coriolis_transpose_qd(&q, &qd) - expect).norm() < 1e-7);
    }

    #[test]
    fn coriolis_matrix_is_the_christoffel_one(q in vec7(), qd in vec7()) {
        let m = model();
        let d: Vec<JointMatrix> = (0..7).map(|i| dm(&m, &q, i)).collect();
        let c = m.coriolis_matrix(&q, &qd);
        for k in 0..7 {
            for j in 0..7 {
                let ckj: f64 = (0..7)
                    .map(|i| 0.5 * (d[i][(k, j)] + d[j][(k, i)] - d[k][(i, j)]) * qd[i])
                    .sum();
                prop_assert!((ckj - c[(k, j)]).abs() < 1e-7, "C[{k}][{j}] {} vs {}", c[(k, j)], ckj);
            }
        }
    }

    #[test]
    fn crba_equals_the_jacobian_sum_2_32(q in vec7()) {
        let m = model();
        let js = m.com_jacobians(&q);
        let frames = m.link_frames(&q);
        let mut sum = JointMatrix::zeros();
        for (k, link) in m.link_inertias().iter().enumerate() {
            let jv = js[k].fixed_rows::<3>(0);
            let jw = js[k].fixed_rows::<3>(3);
            let r = frames[k].rotation;
            let i0 = r * link.inertia_about_com() * r.transpose();
            sum += jv.transpose() * jv * link.mass + jw.transpose() * i0 * jw;
        }
        prop_assert!((sum - m.mass_matrix(&q)).amax() < 1e-12);
    }

    #[test]
    fn gravity_is_the_gradient_of_the_potential(q in vec7()) {
        let m = model();
        let g = m.gravity_torques(&q);
        let h = 1e-6;
        for i in 0..7 {
            let mut qp = q; qp[i] += h;
            let mut qm = q; qm[i] -= h;
            let fd = (m.potential_energy(&qp) - m.potential_energy(&qm)) / (2.0 * h);
            prop_assert!((fd - g[i]).abs() < 1e-7);
        }
    }

    #[test]
    fn aba_equals_cholesky_forward_dynamics(q in vec7(), qd in vec7(), tau in vec7()) {
        let m = model();
        let arm = Joints::from([0.3, 0.3, 0.2, 0.2, 0.1, 0.05, 0.05]);
        for a in [Joints::zeros(), arm] {
            let x = m.aba(&q, &qd, &(tau * 20.0), &a);
            let y = m.forward_dynamics_cholesky(&q, &qd, &(tau * 20.0), &a);
            prop_assert!((x - y).norm() < 1e-8 * (1.0 + y.norm()));
        }
    }
}

#[test]
fn gravity_and_mass_matrix_match_robot_md_anchor_bent_pose() {
    // notes/robot.md §1.4: q = [0, 30, 0, −60, 0, 90, 0]°, Drake set, floor
    let m = RobotModel::iiwa14()
        .with_tool(Tool {
            mass: 0.0,
            ..Tool::default()
        })
        .unwrap();
    let q = Joints::from([0.0f64, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0].map(f64::to_radians));
    let g = m.gravity_torques(&q);
    let expect = [0.0, -51.18, -0.43, 23.02, -0.71, 0.0, 0.0];
    let diag = [2.376, 3.874, 0.643, 0.765, 0.0242, 0.0168, 0.0010];
    let mm = m.mass_matrix(&q);
    for i in 0..7 {
        assert!(
            (g[i] - expect[i]).abs() < 0.006,
            "g{} {} vs {}",
            i + 1,
            g[i],
            expect[i]
        );
        assert!(
            (mm[(i, i)] - diag[i]).abs() < 6e-4,
            "M{i}{i} {}",
            mm[(i, i)]
        );
    }
}

fn energy_drift(model: RobotModel, config: PlantConfig, seed: u64) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let q0 = Joints::from_fn(|_, _| rng.random_range(-1.5..1.5));
    let qd0 = Joints::from_fn(|_, _| rng.random_range(-1.0..1.0));
    let mut plant = Plant::new(model, config, q0, qd0).unwrap();
    let e0 = plant.energy();
    let zero = Joints::zeros();
    let steps = (10.0 / config.period).round() as usize;
    let mut worst: f64 = 0.0;
    for k in 0..steps {
        plant.step(&zero, &zero);
        if k % 80 == 0 {
            worst = worst.max((plant.energy() - e0).abs());
        }
    }
    worst = worst.max((plant.energy() - e0).abs());
    // relative to the energy scale of the motion: kinetic energy plus the
    // potential range the arm swings through (V's zero is arbitrary)
    let scale = e0.abs().max(1.0);
    worst / scale
}

#[test]
fn unforced_frictionless_plant_keeps_its_energy_for_10_s() {
    let rigid = energy_drift(RobotModel::iiwa14(), PlantConfig::default(), 7);
    assert!(rigid <= 1e-6, "rigid relative drift {rigid:e}");
    let flex = PlantConfig {
        flexible: FlexibleJoints {
            motor_inertia: [0.4, 0.4, 0.2, 0.2, 0.1, 0.05, 0.05],
            torque_gain: [1.0; 7],
        },
        ..PlantConfig::default()
    };
    let ceiling = RobotModel::iiwa14().with_mount(Mount::Ceiling).unwrap();
    let flexible = energy_drift(ceiling, flex, 8);
    eprintln!("relative energy drift over 10 s: rigid {rigid:.2e}, flexible {flexible:.2e}");
    assert!(flexible <= 1e-6, "flexible relative drift {flexible:e}");
}

#[test]
fn friction_dissipates_energy() {
    let config = PlantConfig {
        friction: robodraw_runtime::Friction::sturz_2017(),
        ..PlantConfig::default()
    };
    let q0 = Joints::from([0.0, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0]);
    let mut plant =
        Plant::new(RobotModel::iiwa14(), config, q0, Joints::from_element(0.5)).unwrap();
    let mut e = plant.energy();
    let zero = Joints::zeros();
    for _ in 0..40 {
        for _ in 0..100 {
            plant.step(&zero, &zero);
        }
        let now = plant.energy();
        assert!(now < e, "energy rose from {e} to {now}");
        e = now;
    }
}
