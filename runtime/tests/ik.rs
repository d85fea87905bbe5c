//! Arm-angle IK (2.1.2): round trips on random reachable poses, the flip rule
//! (2.23)–(2.24), unreachable and singular poses, and IK along a path.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robodraw_runtime::spatial::{Transform, rot_x};
use robodraw_runtime::{
    ArmPose, ConfigError, GlobalConfig, IkConfig, IkError, Joints, PathIkConfig, PathIkReason,
    RobotModel, arm_angle, ik, solve_path,
};
use std::f64::consts::PI;

fn random_q(rng: &mut ChaCha8Rng, m: &RobotModel) -> Joints {
    let l = m.limits();
    Joints::from_fn(|i, _| rng.random_range(l.lower[i]..l.upper[i]))
}

fn same_angle(a: f64, b: f64) -> bool {
    robodraw_runtime::ik::circ_dist(a, b) < 1e-9
}

#[test]
fn ik_fk_round_trip_on_100k_random_reachable_poses() {
    let m = RobotModel::iiwa14();
    let cfg = IkConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let (mut poses, mut solutions, mut own_found) = (0usize, 0usize, 0usize);
    let (mut worst_p, mut worst_r): (f64, f64) = (0.0, 0.0);
    while poses < 100_000 {
        let q = random_q(&mut rng, &m);
        let pose = m.tool_pose(&q);
        let psi = arm_angle(&m, &q);
        let Ok(arm) = ArmPose::new(&m, &pose, &cfg) else {
            continue; // singular by the tolerances (wrist on axis 1, stretched elbow)
        };
        poses += 1;
        let sols = arm.solve_all(psi);
        for (gc, qq) in sols.valid() {
            let (dp, dr) = m.tool_pose(&qq).distance(&pose);
            worst_p = worst_p.max(dp);
            worst_r = worst_r.max(dr);
            assert!(m.within_limits(&qq), "{gc}: {qq:?}");
            assert_eq!(GlobalConfig::of(&qq), Some(gc));
            solutions += 1;
        }
        let own = GlobalConfig::of(&q).unwrap();
        match &sols.results[own.index()] {
            Ok(qq) => {
                own_found += 1;
                for i in 0..7 {
                    assert!(
                        same_angle(qq[i], q[i]),
                        "joint {}: {} vs {}",
                        i + 1,
                        qq[i],
                        q[i]
                    );
                }
            }
            Err(ConfigError::Singular { .. }) => {}
            Err(e) => panic!("the sampled configuration {q:?} was refused: {e}"),
        }
    }
    eprintln!(
        "{poses} poses, {solutions} solutions, own configuration recovered {own_found} times; worst {worst_p:.2e} m, {worst_r:.2e} rad"
    );
    assert!(
        worst_p < 1e-10 && worst_r < 1e-10,
        "{worst_p:e} m, {worst_r:e} rad"
    );
    assert!(own_found > 99_000);
}

#[test]
fn pose_reachable_only_after_the_flip_rule() {
    let m = RobotModel::iiwa14();
    // q1 near the lower end: the (−,+,+) branch puts q1 = q1 + π beyond +170°
    let valid = Joints::from([-0.14, 0.8, 0.3, 1.2, 0.5, 0.9, 0.2]);
    let pose = m.tool_pose(&valid);
    let psi = arm_angle(&m, &valid);
    let arm = ArmPose::new(&m, &pose, &IkConfig::default()).unwrap();
    let first = GlobalConfig {
        shoulder: -1,
        elbow: 1,
        wrist: 1,
    };
    let raw = arm.solve_checked(psi, first);
    assert!(
        matches!(raw, Err(ConfigError::Limit { joint: 1, .. })),
        "{raw:?}"
    );
    let (q, gc) = arm.solve_with_flips(psi, first).unwrap();
    assert_eq!(
        gc,
        GlobalConfig {
            shoulder: 1,
            elbow: 1,
            wrist: 1
        }
    );
    assert!((q - valid).norm() < 1e-12);

    // the wrist flip: q5 beyond −170° on the (+,+,−) branch
    let valid = Joints::from([0.4, 0.8, 0.3, 1.2, 0.1, 0.9, 0.2]);
    let pose = m.tool_pose(&valid);
    let psi = arm_angle(&m, &valid);
    let arm = ArmPose::new(&m, &pose, &IkConfig::default()).unwrap();
    let first = GlobalConfig {
        shoulder: 1,
        elbow: 1,
        wrist: -1,
    };
    let raw = arm.solve_checked(psi, first);
    assert!(
        matches!(raw, Err(ConfigError::Limit { joint: 5, .. })),
        "{raw:?}"
    );
    let (q, _) = arm.solve_with_flips(psi, first).unwrap();
    assert!((q - valid).norm() < 1e-12);
}

#[test]
fn poses_out_of_reach_say_why_with_distances() {
    let m = RobotModel::iiwa14();
    let cfg = IkConfig::default();
    let down = rot_x(PI); // pen pointing down (−z)
    let far = Transform::new(down, Vector3::new(1.0, 0.3, 0.1));
    match ik(&m, &far, 0.0, &cfg) {
        Err(IkError::TooFar { distance, reach }) => {
            assert!(distance > reach && (reach - 0.82).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    // the wrist 0.30 m from the shoulder: the elbow would have to fold past 120°
    let close = Transform::new(down, Vector3::new(0.30, 0.0, 0.36 - 0.276));
    match ik(&m, &close, 0.0, &cfg) {
        Err(e @ IkError::TooClose { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains("too close") && text.contains("0.3000"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    // stretched straight up: elbow singularity
    let up = Transform::from_translation(Vector3::new(0.0, 0.0, 0.36 + 0.82 + 0.276));
    assert!(matches!(
        ik(&m, &up, 0.0, &cfg),
        Err(IkError::ElbowSingular { .. })
    ));
    // wrist centre right above the shoulder: shoulder singularity
    let above = Transform::from_translation(Vector3::new(0.0, 0.0, 0.36 + 0.6 + 0.276));
    assert!(matches!(
        ik(&m, &above, 0.0, &cfg),
        Err(IkError::ShoulderSingular { .. })
    ));
}

#[test]
fn wrist_singularity_is_refused_by_name() {
    let m = RobotModel::iiwa14();
    let q = Joints::from([0.3, 0.9, -0.4, -1.1, 0.7, 0.0, 0.2]);
    let pose = m.tool_pose(&q);
    let psi = arm_angle(&m, &q);
    let arm = ArmPose::new(&m, &pose, &IkConfig::default()).unwrap();
    let r = arm.solve_checked(
        psi,
        GlobalConfig {
            shoulder: 1,
            elbow: -1,
            wrist: 1,
        },
    );
    assert!(
        matches!(r, Err(ConfigError::Singular { joint: 6, .. })),
        "{r:?}"
    );
}

#[test]
fn pen_pointing_back_at_the_shoulder_is_blocked_by_joint_6() {
    let m = RobotModel::iiwa14();
    // wrist centre 0.7 m in front of the shoulder, pen pointing back at it
    let w = Vector3::new(0.7, 0.0, 0.36);
    let z = Vector3::new(-1.0, 0.0, 0.0);
    let r = nalgebra::Matrix3::from_columns(&[
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(0.0, 1.0, 0.0).cross(&z).cross(&z) * -1.0,
        z,
    ]);
    let r = nalgebra::Matrix3::from_columns(&[r.column(1).cross(&z), r.column(1).into_owned(), z]);
    let pose = Transform::new(r, w + z * 0.276);
    let arm = ArmPose::new(&m, &pose, &IkConfig::default()).unwrap();
    for gc in GlobalConfig::ALL {
        let f = arm.feasible_arm_angles(gc);
        assert!(f.intervals.is_empty(), "{gc}: {:?}", f.intervals);
        assert!(f.blocking_joints.contains(&6));
    }
    let e = solve_path(&m, &[pose], None, &PathIkConfig::default()).unwrap_err();
    assert_eq!(e.index, 0);
    assert!(
        matches!(e.reason, PathIkReason::Blocked { ref joints, .. } if joints.contains(&6)),
        "{e}"
    );
}

/// A drawing-like path: pen down, a 0.3 m line at 1 mm spacing in front of the robot.
fn line(m: &RobotModel, from: Vector3<f64>, to: Vector3<f64>, n: usize) -> Vec<Transform> {
    let _ = m;
    (0..n)
        .map(|k| {
            let t = k as f64 / (n - 1) as f64;
            Transform::new(rot_x(PI), from + (to - from) * t)
        })
        .collect()
}

#[test]
fn path_ik_is_continuous_and_exact() {
    let m = RobotModel::iiwa14();
    let poses = line(
        &m,
        Vector3::new(0.55, -0.25, 0.2),
        Vector3::new(0.55, 0.25, 0.2),
        500,
    );
    let cfg = PathIkConfig::default();
    let sol = solve_path(&m, &poses, None, &cfg).unwrap();
    assert_eq!(sol.joints.len(), 500);
    for (k, q) in sol.joints.iter().enumerate() {
        let q = Joints::from(*q);
        let (dp, dr) = m.tool_pose(&q).distance(&poses[k]);
        assert!(dp < 1e-10 && dr < 1e-10);
        assert!(m.within_limits(&q));
        assert_eq!(GlobalConfig::of(&q), Some(sol.config));
        if k > 0 {
            let prev = Joints::from(sol.joints[k - 1]);
            assert!((q - prev).amax() <= cfg.max_joint_step);
            assert!(
                robodraw_runtime::ik::circ_dist(sol.arm_angles[k], sol.arm_angles[k - 1])
                    <= cfg.max_psi_step + 1e-15
            );
        }
    }
    // ψ does not chatter: its direction of motion reverses only rarely
    let steps: Vec<f64> = sol
        .arm_angles
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| d.abs() > 1e-15)
        .collect();
    let reversals = steps.windows(2).filter(|w| w[0] * w[1] < 0.0).count();
    eprintln!(
        "ψ moved on {} of 499 steps, {reversals} reversals",
        steps.len()
    );
    assert!(reversals <= 3, "{reversals} reversals of ψ");
    // from a given start configuration the configuration and ψ are kept
    let start = Joints::from(sol.joints[0]);
    let again = solve_path(&m, &poses, Some(&start), &cfg).unwrap();
    assert_eq!(again.config, sol.config);
    assert!((Joints::from(again.joints[0]) - start).amax() <= cfg.max_joint_step);
}

#[test]
fn path_leaving_the_workspace_fails_at_the_first_unreachable_pose() {
    let m = RobotModel::iiwa14();
    let poses = line(
        &m,
        Vector3::new(0.5, 0.0, 0.3),
        Vector3::new(1.4, 0.0, 0.3),
        901,
    );
    // the first unreachable pose: wrist (pen down, d_e above the tip) beyond 0.82 m
    let first_far = poses
        .iter()
        .position(|p| (p.translation + Vector3::new(0.0, 0.0, 0.276 - 0.36)).norm() > 0.82)
        .unwrap();
    // with the default jump threshold the straightening elbow (q4 → 0, the
    // elbow singularity) already needs joint steps beyond it before the border
    let e = solve_path(&m, &poses, None, &PathIkConfig::default()).unwrap_err();
    assert!(
        matches!(e.reason, PathIkReason::Jump { joint: 4, .. }),
        "{e}"
    );
    assert!(e.index > 0 && e.index < first_far);
    // allowing any step, the path fails exactly at the border
    let lax = PathIkConfig {
        max_joint_step: 10.0,
        ..PathIkConfig::default()
    };
    let e = solve_path(&m, &poses, None, &lax).unwrap_err();
    assert!(
        matches!(e.reason, PathIkReason::Unreachable(IkError::TooFar { .. })),
        "{e}"
    );
    assert_eq!(e.index, first_far);
}

/// A [`Fork`] on the calling thread that says "stopped" once it has been
/// asked `budget` times.
struct StopAfter {
    asked: std::sync::atomic::AtomicUsize,
    budget: usize,
}

impl robodraw_runtime::path_ik::Fork for StopAfter {
    fn join(&self, a: &mut (dyn FnMut() + Send), b: &mut (dyn FnMut() + Send)) {
        a();
        b();
    }

    fn stopped(&self) -> bool {
        use std::sync::atomic::Ordering;
        self.asked.fetch_add(1, Ordering::Relaxed) >= self.budget
    }
}

#[test]
fn a_stopped_path_ik_answers_stopped_or_the_whole_solution() {
    let m = RobotModel::iiwa14();
    let poses = line(
        &m,
        Vector3::new(0.55, -0.25, 0.2),
        Vector3::new(0.55, 0.25, 0.2),
        30_000,
    );
    let cfg = PathIkConfig::default();
    let whole = solve_path(&m, &poses, None, &cfg).unwrap();
    let mut stopped_at = Vec::new();
    for budget in 0.. {
        let fork = StopAfter {
            asked: 0.into(),
            budget,
        };
        match robodraw_runtime::path_ik::solve_path_with(&m, &poses, None, &cfg, &fork) {
            Ok(sol) => {
                assert_eq!(sol, whole, "a solve that was not stopped is the same");
                break;
            }
            Err(e) => {
                assert_eq!(e.reason, PathIkReason::Stopped, "budget {budget}: {e}");
                stopped_at.push(e.index);
            }
        }
        assert!(budget < 100, "never finished");
    }
    // stopped in the plan (at pose 0) and then between the tracker's blocks
    eprintln!("stopped at poses {stopped_at:?}");
    assert_eq!(stopped_at[0], 0);
    assert!(stopped_at.windows(2).all(|w| w[0] <= w[1]));
    assert!(stopped_at.iter().any(|&i| i > 0), "{stopped_at:?}");
}

/// ψ smoothed while it is tracked is the same, bit for bit, as smoothing
/// the tracked ψ afterwards and solving every pose at it (what the check
/// did before): over several of the tracker's blocks, with a rest (the
/// same pose repeated) in the middle, and the narrow window that no pose
/// misses as well as the whole pass.
#[test]
fn arm_angle_smoothed_while_tracking_is_smoothing_afterwards() {
    use robodraw_runtime::path_ik::{Sequential, Smoothing, box_filter, solve_path_smoothed};
    let m = RobotModel::iiwa14();
    let mut poses = line(
        &m,
        Vector3::new(0.55, -0.25, 0.2),
        Vector3::new(0.55, 0.25, 0.2),
        1500,
    );
    let rest = vec![poses[1499]; 700];
    poses.extend(rest);
    poses.extend(line(
        &m,
        Vector3::new(0.55, 0.25, 0.2),
        Vector3::new(0.45, 0.0, 0.3),
        1200,
    ));
    let cfg = PathIkConfig {
        max_psi_step: 0.01,
        ..PathIkConfig::default()
    };
    for half in [3, 80] {
        let (sol, smoothing) =
            solve_path_smoothed(&m, &poses, None, &cfg, half, &Sequential).unwrap();
        let Smoothing::Done(smoothed) = smoothing else {
            panic!("half {half}: {smoothing:?}")
        };
        let unwrapped = robodraw_runtime::ik::unwrap_angles(&sol.arm_angles);
        let psi = box_filter(&box_filter(&box_filter(&unwrapped, half), half), half);
        let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<u64>>();
        assert_eq!(bits(&smoothed.arm_angles), bits(&psi), "half {half}: ψ");
        for (k, pose) in poses.iter().enumerate() {
            let arm = ArmPose::new(&m, pose, &cfg.ik).unwrap();
            let q = arm.solve_checked(psi[k], sol.config).unwrap();
            assert_eq!(
                bits(q.as_slice()),
                bits(&smoothed.joints[k]),
                "half {half}: pose {k}"
            );
        }
        // the smoothed ψ moves less than the tracked one
        let travel = |v: &[f64]| v.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>();
        assert!(travel(&psi) <= travel(&unwrapped) + 1e-12, "half {half}");
    }
    // a window the tracker cannot keep prepared poses for is left to the caller
    let (_, smoothing) = solve_path_smoothed(&m, &poses, None, &cfg, 400, &Sequential).unwrap();
    assert_eq!(smoothing, Smoothing::NotTried);
}

/// A pose path of `n` poses from the tool pose at one random joint vector to
/// that at another: positions linear, orientations by slerp. The `trial`-th
/// such path of the random sequence `seed` (two joint vectors a path).
fn random_path(m: &RobotModel, seed: u64, trial: usize, n: usize) -> Vec<Transform> {
    use nalgebra::{Rotation3, UnitQuaternion};
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ends: Vec<Transform> = (0..2 * (trial + 1))
        .map(|_| m.tool_pose(&random_q(&mut rng, m)))
        .collect();
    let (a, b) = (&ends[2 * trial], &ends[2 * trial + 1]);
    let quat = |t: &Transform| {
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(t.rotation))
    };
    let (qa, qb) = (quat(a), quat(b));
    (0..n)
        .map(|k| {
            let t = k as f64 / (n - 1) as f64;
            let r = qa.slerp(&qb, t).to_rotation_matrix().into_inner();
            Transform::new(r, a.translation + (b.translation - a.translation) * t)
        })
        .collect()
}

/// Where the widest window's smoothed ψ leaves the joints' valid set, the
/// tracker says `Missed` (and `check` tries narrower windows): then
/// smoothing afterwards finds a pose with no solution at its smoothed ψ too,
/// and a narrow enough window is `Done`. (Two of 300 random joint-space
/// paths miss at half-width 80; this is the first.)
#[test]
fn a_smoothed_arm_angle_that_leaves_the_valid_set_is_missed() {
    use robodraw_runtime::path_ik::{Sequential, Smoothing, box_filter, solve_path_smoothed};
    let m = RobotModel::iiwa14();
    let cfg = PathIkConfig {
        max_psi_step: 0.01,
        ..PathIkConfig::default()
    };
    let poses = random_path(&m, 7, 48, 1000);
    let (sol, smoothing) = solve_path_smoothed(&m, &poses, None, &cfg, 80, &Sequential).unwrap();
    assert_eq!(smoothing, Smoothing::Missed);
    let unwrapped = robodraw_runtime::ik::unwrap_angles(&sol.arm_angles);
    let psi = box_filter(&box_filter(&box_filter(&unwrapped, 80), 80), 80);
    let unsolved = poses.iter().zip(&psi).position(|(pose, &psi)| {
        let arm = ArmPose::new(&m, pose, &cfg.ik).unwrap();
        arm.solve_checked(psi, sol.config).is_err()
    });
    assert!(
        unsolved.is_some(),
        "missed, but every pose solves at the smoothed ψ"
    );
    let narrow = [40, 20, 10, 5, 3].into_iter().find(|&half| {
        let (_, s) = solve_path_smoothed(&m, &poses, None, &cfg, half, &Sequential).unwrap();
        matches!(s, Smoothing::Done(_))
    });
    eprintln!(
        "first unsolved pose {unsolved:?}; the widest narrower window that smooths: half {narrow:?}"
    );
    assert!(narrow.is_some(), "no window smooths this path");
}
