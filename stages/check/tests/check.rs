//! The check's verdicts on trajectories made with the path crate's analytic
//! fixtures: a plane pattern at a reachable pose passes with a smooth joint
//! motion; behind the base, out of reach, too fast and too much force are
//! refused, naming the time and joint; a check stopped by its caller gives
//! way or answers exactly as one that was not.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robodraw_check::{CheckConfig, CheckError, check};
use robodraw_path::fixtures::{Body, plane_pattern};
use robodraw_path::{SplineConfig, TimingConfig, Trajectory, spline, timing, transform};
use robodraw_runtime::{Mount, RobotModel};

/// A 40 mm plane pattern (three strokes) timed with `t`, placed at `t_0_j`.
fn trajectory(t: &TimingConfig, t_0_j: Isometry3<f64>) -> Trajectory {
    let strokes = plane_pattern(3, 60);
    let mesh = Body::Plane.mesh(0.2, 20);
    let curves = spline(&strokes, &mesh, &SplineConfig::default()).unwrap();
    transform(&timing(&curves, t).unwrap(), &t_0_j)
}

fn on_table(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
}

fn model() -> RobotModel {
    RobotModel::iiwa14()
}

#[test]
fn a_reachable_plane_pattern_passes_with_smooth_joint_motion() {
    let traj = trajectory(&TimingConfig::default(), on_table(0.55, 0.0, 0.05));
    let plan = check(&traj, &model(), &CheckConfig::default()).unwrap();
    assert_eq!(plan.joints.len(), plan.arm_angles.len());
    assert!(plan.joints.len() as f64 >= traj.duration() / plan.period);
    // Smooth: the second difference of every joint stays small (no ψ kinks).
    let dt = plan.period;
    for w in plan.joints.windows(3) {
        for (j, ((a, b), c)) in w[0].iter().zip(&w[1]).zip(&w[2]).enumerate() {
            let qdd = (c - 2.0 * b + a) / (dt * dt);
            assert!(qdd.abs() < 20.0, "q̈_{} = {qdd:.1} rad/s²", j + 1);
        }
    }
    for j in 0..7 {
        assert!(plan.peaks.velocity[j] <= plan.peaks.velocity_limit[j]);
        assert!(plan.peaks.torque[j] <= plan.peaks.torque_limit[j]);
        assert!(plan.peaks.position_margin[j] > 0.0);
    }
}

#[test]
fn an_object_below_the_floor_is_behind_the_base() {
    let traj = trajectory(&TimingConfig::default(), on_table(0.55, 0.0, -0.3));
    match check(&traj, &model(), &CheckConfig::default()) {
        Err(CheckError::BehindBase {
            t, depth_mm, mount, ..
        }) => {
            assert_eq!(t, 0.0);
            assert!(depth_mm > 200.0, "{depth_mm}");
            assert_eq!(mount, "floor");
        }
        other => panic!("expected BehindBase, got {other:?}"),
    }
}

#[test]
fn a_ceiling_robot_works_below_its_base() {
    // Hanging from the ceiling (2.34) the base frame is upside down: the
    // robot still works at z > 0 of its base (physically below the ceiling);
    // gravity pulls along +z instead.
    let ceiling = model().with_mount(Mount::Ceiling).unwrap();
    let traj = trajectory(&TimingConfig::default(), on_table(0.55, 0.0, 0.05));
    check(&traj, &ceiling, &CheckConfig::default()).unwrap();
    let through = trajectory(&TimingConfig::default(), on_table(0.55, 0.0, -0.2));
    assert!(matches!(
        check(&through, &ceiling, &CheckConfig::default()),
        Err(CheckError::BehindBase {
            mount: "ceiling",
            ..
        })
    ));
}

#[test]
fn an_object_out_of_reach_is_refused_at_its_first_pose() {
    let traj = trajectory(&TimingConfig::default(), on_table(1.6, 0.0, 0.1));
    let err = check(&traj, &model(), &CheckConfig::default()).unwrap_err();
    assert!(
        matches!(err, CheckError::Unreachable { t, .. } if t == 0.0),
        "{err}"
    );
    assert!(err.to_string().contains("too far"), "{err}");
}

/// A plan far faster than a quarter of the robot's limits allows.
fn too_fast() -> (Trajectory, CheckConfig) {
    let fast = TimingConfig {
        speed: 2.0,
        travel_speed: 3.0,
        accel: 50.0,
        angular_speed: 20.0,
        ..TimingConfig::default()
    };
    let cfg = CheckConfig {
        limit_fraction: 0.25,
        ..CheckConfig::default()
    };
    (trajectory(&fast, on_table(0.45, 0.0, 0.05)), cfg)
}

#[test]
fn a_too_fast_plan_names_the_time_and_joint() {
    let (traj, cfg) = too_fast();
    match check(&traj, &model(), &cfg) {
        Err(e @ (CheckError::Velocity { .. } | CheckError::Torque { .. })) => {
            let s = e.to_string();
            assert!(s.contains("at t = ") && s.contains("joint "), "{s}");
        }
        other => panic!("expected a velocity or torque violation, got {other:?}"),
    }
}

#[test]
fn a_desired_force_over_the_limit_is_refused() {
    let strong = TimingConfig {
        force_target: -12.0,
        ..TimingConfig::default()
    };
    let traj = trajectory(&strong, on_table(0.55, 0.0, 0.05));
    match check(&traj, &model(), &CheckConfig::default()) {
        // The first offending point is on the contact ramp, between 10 and 12 N.
        Err(CheckError::Force { value, limit, .. }) => {
            assert!(value > limit && value <= 12.0 + 1e-9, "{value}")
        }
        other => panic!("expected a force violation, got {other:?}"),
    }
}

/// Runs `check_with` stopped at its `k`-th question, for k = 0, 1, …, until
/// it is not stopped; every answer must be `Stopped` or the unstopped one.
/// Returns how many times it was stopped.
fn stops_give_way_or_the_same_answer(traj: &Trajectory, cfg: &CheckConfig) -> usize {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let whole = check(traj, &model(), cfg);
    for k in 0.. {
        let asked = AtomicUsize::new(0);
        let stop = || asked.fetch_add(1, Ordering::SeqCst) >= k;
        match robodraw_check::check_with(traj, &model(), cfg, &stop) {
            Err(CheckError::Stopped) => assert!(k < 1000, "never finished"),
            answer => {
                assert_eq!(answer, whole, "stopped at question {k}");
                return k;
            }
        }
    }
    unreachable!()
}

#[test]
fn a_stopped_check_gives_way_or_answers_as_an_unstopped_one() {
    let traj = trajectory(&TimingConfig::default(), on_table(0.55, 0.0, 0.05));
    let stops = stops_give_way_or_the_same_answer(&traj, &CheckConfig::default());
    assert!(stops >= 5, "asked only {stops} times");
    // A refusal is not hidden by a stop either: the same violation or Stopped.
    let (traj, cfg) = too_fast();
    assert!(stops_give_way_or_the_same_answer(&traj, &cfg) >= 1);
}
