//! IK along a path that passes through the wrist singularity at a fixed arm
//! angle: the arm angle must take the wrist around it (path_ik eqs. C1, C2).
//!
//! The path: q3 = q5 = q7 = 0, so the arm stays in a vertical plane and
//! ψ = 0 all along, while q1 sweeps 0.3 rad and the wrist bends from
//! q6 = +0.25 rad through 0 to −0.25 rad. The pen tip moves 0.23 m across
//! the front of the robot (x ≈ 0.75 m, z ≈ 0.15 m) while the pen's tilt
//! from the vertical turns slowly from 51° to 34°; sampled every 5 ms at
//! 20 mm/s (11.6 s) and solved with the `check` stage's settings
//! (ψ̇ ≤ 2 rad/s, a jump is more than three times the smallest velocity
//! limit). At ψ = 0 the wrist passes exactly through q6 = 0 halfway; at
//! other arm angles the pen axis and the forearm stay apart.

use robodraw_runtime::{
    ArmPose, GlobalConfig, IkConfig, Joints, PathIkConfig, PathIkReason, PathIkSolution,
    RobotModel, Transform, arm_angle, solve_path,
};

const PERIOD: f64 = 5e-3;
const PEN_SPEED: f64 = 0.02;

/// `k_s` of [`PathIkConfig::default`].
const DEFAULT_WEIGHT: f64 = 2.0;

/// The joint path q(s), s ∈ [0, 1].
fn sweep(s: f64) -> Joints {
    let mid = Joints::from([0.0, -0.8, 0.0, 1.6, 0.0, 0.0, 0.0]);
    let along = Joints::from([0.3, 0.1, 0.0, -0.1, 0.0, -0.5, 0.0]);
    mid + along * (s - 0.5)
}

/// The pen-tip poses of the sweep, `PEN_SPEED · PERIOD` apart along the
/// tip's path (the last one at its end), and the s of each.
fn timed_sweep(m: &RobotModel) -> (Vec<Transform>, Vec<f64>) {
    let n = 20_000;
    let mut arc = vec![0.0];
    let mut prev = m.tool_pose(&sweep(0.0)).translation;
    for i in 1..=n {
        let p = m.tool_pose(&sweep(i as f64 / n as f64)).translation;
        arc.push(arc[i - 1] + (p - prev).norm());
        prev = p;
    }
    let total = arc[n];
    let (mut poses, mut ss) = (Vec::new(), Vec::new());
    let mut j = 0;
    for k in 0.. {
        let l = (k as f64 * PEN_SPEED * PERIOD).min(total);
        while j + 1 < n && arc[j + 1] < l {
            j += 1;
        }
        let f = ((l - arc[j]) / (arc[j + 1] - arc[j])).clamp(0.0, 1.0);
        let s = (j as f64 + f) / n as f64;
        poses.push(m.tool_pose(&sweep(s)));
        ss.push(s);
        if l >= total {
            break;
        }
    }
    (poses, ss)
}

/// The `check` stage's settings with the singularity weight `k_s`.
fn check_settings(m: &RobotModel, singularity_weight: f64) -> PathIkConfig {
    let slowest = m.limits().velocity.iter().copied().fold(f64::MAX, f64::min);
    PathIkConfig {
        max_psi_step: 2.0 * PERIOD,
        max_joint_step: 3.0 * slowest * PERIOD,
        singularity_weight,
        ..PathIkConfig::default()
    }
}

/// Peak |q̇_i| / v_i over the solution (differences of consecutive poses).
fn peak_speed_fractions(m: &RobotModel, sol: &PathIkSolution) -> [f64; 7] {
    let mut peak = [0.0f64; 7];
    for w in sol.joints.windows(2) {
        for i in 0..7 {
            let v = (w[1][i] - w[0][i]).abs() / PERIOD;
            peak[i] = peak[i].max(v / m.limits().velocity[i]);
        }
    }
    peak
}

fn min_abs(sol: &PathIkSolution, joint: usize, from: usize) -> f64 {
    sol.joints[from..]
        .iter()
        .map(|q| q[joint - 1].abs())
        .fold(f64::MAX, f64::min)
}

#[test]
fn default_singularity_weight_is_the_one_tested() {
    assert_eq!(PathIkConfig::default().singularity_weight, DEFAULT_WEIGHT);
}

#[test]
fn at_the_fixed_arm_angle_the_sweep_passes_through_the_wrist_singularity() {
    let m = RobotModel::iiwa14();
    let (poses, ss) = timed_sweep(&m);
    let gc = GlobalConfig {
        shoulder: -1,
        elbow: 1,
        wrist: 1,
    };
    let mut closest = f64::MAX;
    for (pose, &s) in poses.iter().zip(&ss) {
        assert!(
            arm_angle(&m, &sweep(s)).abs() < 1e-9,
            "ψ = 0 along the sweep"
        );
        let q = ArmPose::new(&m, pose, &IkConfig::default())
            .unwrap()
            .solve(0.0, gc);
        closest = closest.min(q[5].abs());
    }
    // 0.2 mm of pen travel per sample: the nearest sample is within 1 mrad
    assert!(closest < 1e-3, "closest |q6| at ψ = 0: {closest:e} rad");
    assert!(poses.len() > 2000, "{} poses", poses.len());
}

#[test]
fn starting_on_the_singular_arm_angle_the_arm_angle_leaves_it() {
    let m = RobotModel::iiwa14();
    let (poses, _) = timed_sweep(&m);
    let q0 = sweep(0.0);
    // scoring joint limits only, ψ stays at the symmetric ψ = 0 (∂c/∂ψ = 0
    // there) and the wrist flips through the singularity: a jump of q5/q7
    let limits_only = solve_path(&m, &poses, Some(&q0), &check_settings(&m, 0.0)).unwrap_err();
    assert!(
        matches!(limits_only.reason, PathIkReason::Jump { joint: 5 | 7, .. }),
        "{limits_only}"
    );
    let sol = solve_path(&m, &poses, Some(&q0), &check_settings(&m, DEFAULT_WEIGHT)).unwrap();
    let peak = peak_speed_fractions(&m, &sol);
    let start = q0[5].abs();
    let (overall, second_half) = (min_abs(&sol, 6, 0), min_abs(&sol, 6, poses.len() / 2));
    eprintln!(
        "from the start: |q6| ≥ {:.1}° (start {:.1}°), ≥ {:.1}° in the second half; peak speeds {:?} % of the limits",
        overall.to_degrees(),
        start.to_degrees(),
        second_half.to_degrees(),
        peak.map(|p| (p * 100.0).round())
    );
    // the wrist starts 14.3° from the singularity and, while ψ gets going,
    // comes at most a few degrees closer; from where ψ = 0 would cross it
    // on, it is well clear
    assert!(start > 14f64.to_radians());
    assert!(overall > 12f64.to_radians(), "{overall}");
    assert!(second_half > 40f64.to_radians(), "{second_half}");
    for (i, p) in peak.iter().enumerate() {
        assert!(
            *p < 1.0,
            "joint {} at {:.0} % of its limit",
            i + 1,
            p * 100.0
        );
    }
}

#[test]
fn free_start_keeps_the_wrist_away_from_the_singularity() {
    let m = RobotModel::iiwa14();
    let (poses, _) = timed_sweep(&m);
    let sol = solve_path(&m, &poses, None, &check_settings(&m, DEFAULT_WEIGHT)).unwrap();
    let peak = peak_speed_fractions(&m, &sol);
    let (q2, q6) = (min_abs(&sol, 2, 0), min_abs(&sol, 6, 0));
    eprintln!(
        "{}: |q2| ≥ {:.1}°, |q6| ≥ {:.1}°; peak speeds {:?} % of the limits",
        sol.config,
        q2.to_degrees(),
        q6.to_degrees(),
        peak.map(|p| (p * 100.0).round())
    );
    assert!(q6 > 45f64.to_radians(), "min |q6| = {q6}");
    assert!(q2 > 45f64.to_radians(), "min |q2| = {q2}");
    for (i, p) in peak.iter().enumerate() {
        assert!(
            *p < 1.0,
            "joint {} at {:.0} % of its limit",
            i + 1,
            p * 100.0
        );
    }
    // every pose exact, ψ continuous
    for (k, q) in sol.joints.iter().enumerate() {
        let (dp, dr) = m.tool_pose(&Joints::from(*q)).distance(&poses[k]);
        assert!(dp < 1e-10 && dr < 1e-10);
    }
    let cfg = check_settings(&m, DEFAULT_WEIGHT);
    for w in sol.arm_angles.windows(2) {
        assert!(robodraw_runtime::ik::circ_dist(w[0], w[1]) <= cfg.max_psi_step + 1e-12);
    }
}
