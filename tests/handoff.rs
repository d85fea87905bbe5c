//! The hand-off to a real controller through the CLI: `export --stage
//! check` of the rabbit job writes a ROS 2 bag whose CDR decodes back to
//! the checked joint plan at 10 ms, ending at rest, and a CSV with the same
//! waypoints; no simulation runs for it.

mod common;

use common::*;
use robodraw_check::JointPlan;
use robodraw_check::handoff::msgs::{JointTrajectory, Path};

struct Exported {
    plan: JointPlan,
    traj: JointTrajectory,
    path: Path,
    csv: String,
    metadata: String,
    stderr: String,
}

fn export_rabbit() -> Exported {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let out_dir = sb.path().join("out");
    let out = sb.export(&job, "check", &out_dir, &[]);
    assert_code(&out, 0);
    let read = |f: &str| std::fs::read(out_dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    let bag = read("trajectory_bag/trajectory_0.mcap");
    let msgs: Vec<_> = mcap::MessageStream::new(&bag)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(msgs.len(), 2);
    let schema = |i: usize| msgs[i].channel.schema.as_ref().unwrap().name.clone();
    assert_eq!(
        msgs[0].channel.topic,
        "/lbr/joint_trajectory_controller/joint_trajectory"
    );
    assert_eq!(schema(0), "trajectory_msgs/msg/JointTrajectory");
    assert_eq!(msgs[1].channel.topic, "/robodraw/pen_path");
    assert_eq!(schema(1), "nav_msgs/msg/Path");
    Exported {
        plan: serde_json::from_slice(&read("check.json")).unwrap(),
        traj: JointTrajectory::decode(&msgs[0].data).unwrap(),
        path: Path::decode(&msgs[1].data).unwrap(),
        csv: String::from_utf8(read("trajectory.csv")).unwrap(),
        metadata: String::from_utf8(read("trajectory_bag/metadata.yaml")).unwrap(),
        stderr: stderr(&out),
    }
}

#[test]
fn the_bag_decodes_to_the_checked_plan_every_10_ms_ending_at_rest() {
    let e = export_rabbit();
    assert!(
        !e.stderr.contains("execute"),
        "the hand-off must not need the simulation: {}",
        e.stderr
    );
    let names: Vec<String> = (1..=7).map(|j| format!("lbr_A{j}")).collect();
    assert_eq!(e.traj.joint_names, names);
    assert_eq!(e.traj.header.stamp.seconds(), 0.0);
    let pts = &e.traj.points;
    let n_expected = (e.plan.duration / 0.01 - 1e-6).ceil() as usize + 1;
    assert_eq!(pts.len(), n_expected);
    assert!(pts.len() > 1000, "{} points", pts.len());
    assert_eq!(e.plan.period, 0.005);
    for (k, p) in pts.iter().enumerate() {
        let ns = p.time_from_start.sec as u64 * 1_000_000_000 + p.time_from_start.nanosec as u64;
        assert_eq!(ns, (k as u64 + 1) * 10_000_000, "point {k}");
        assert_eq!(p.positions.len(), 7);
        assert_eq!(p.velocities.len(), 7);
        assert_eq!(p.accelerations.len(), 7);
        assert!(p.effort.is_empty());
        // the plan's samples (check.json is parsed to within the last bit)
        let q = e.plan.joints[(2 * k).min(e.plan.joints.len() - 1)];
        for (j, (a, b)) in p.positions.iter().zip(q).enumerate() {
            assert!((a - b).abs() < 1e-12, "point {k} joint {j}");
        }
        for j in 0..7 {
            assert!(
                p.velocities[j].abs() <= e.plan.peaks.velocity_limit[j],
                "point {k} joint {j}"
            );
        }
    }
    let last = pts.last().unwrap();
    assert_eq!(last.velocities, vec![0.0; 7]);
    assert_eq!(last.accelerations, vec![0.0; 7]);
    let end = e.plan.joints.last().unwrap();
    assert!((0..7).all(|j| (last.positions[j] - end[j]).abs() < 1e-12));
    // velocities agree with the positions' own differences
    for k in 1..pts.len() - 1 {
        for j in 0..7 {
            let fd = (pts[k + 1].positions[j] - pts[k - 1].positions[j]) / 0.02;
            let v = pts[k].velocities[j];
            assert!((fd - v).abs() < 0.02, "point {k} joint {j}: {v} vs {fd}");
        }
    }
}

#[test]
fn the_pen_path_and_the_csv_follow_the_same_waypoints() {
    let e = export_rabbit();
    assert_eq!(e.path.header.frame_id, "lbr_link_0");
    assert_eq!(e.path.poses.len(), e.traj.points.len());
    for (pose, pt) in e.path.poses.iter().zip(&e.traj.points) {
        assert_eq!(pose.header.stamp, pt.time_from_start);
        let q = pose.orientation_xyzw;
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-9);
        // the rabbit sits 800 mm in front of the robot
        assert!(
            (0.5..1.0).contains(&pose.position[0]),
            "{:?}",
            pose.position
        );
    }
    let rows: Vec<&str> = e.csv.lines().skip(1).collect();
    assert_eq!(rows.len(), e.traj.points.len());
    for (row, pt) in rows.iter().zip(&e.traj.points) {
        let v: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 22);
        assert!((v[0] - pt.time_from_start.seconds()).abs() < 1e-9);
        for j in 0..7 {
            assert!((v[1 + j] - pt.positions[j]).abs() < 1e-9);
            assert!((v[8 + j] - pt.velocities[j]).abs() < 1e-9);
            assert!((v[15 + j] - pt.accelerations[j]).abs() < 1e-9);
        }
    }
    assert!(
        e.metadata
            .contains("relative_file_paths:\n    - trajectory_0.mcap\n")
    );
    assert!(e.metadata.contains("message_count: 2\n"));
}
