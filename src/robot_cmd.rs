//! `robodraw robot …`: inspect the built-in robot model (robodraw-runtime).
//!
//! Design: every subcommand builds the built-in KUKA LBR iiwa 14 R820 with the
//! tool and mounting given on the command line, calls one runtime function
//! and prints one JSON document on stdout (`robot urdf` prints the URDF XML
//! itself, so `robodraw robot urdf > iiwa14.urdf` gives a usable file).
//! Joint vectors are 7 comma-separated values in radians (`--deg`: degrees);
//! poses are `x,y,z,qw,qx,qy,qz` in metres in base frame 0 (thesis DH frame 0,
//! see robodraw_runtime::model). An unreachable pose is an answer, not a
//! failure: `robot ik` then prints `"reachable": false` with the reason.

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use robodraw_runtime::bench::{BenchConfig, measure};
use robodraw_runtime::nalgebra::{SMatrix, Vector3};
use robodraw_runtime::spatial::Transform;
use robodraw_runtime::{
    ArmPose, GlobalConfig, IkConfig, Joints, Mount, RobotModel, Tool, arm_angle,
};
use serde_json::{Value, json};

/// `robodraw robot` subcommands.
#[derive(Subcommand, Debug)]
pub enum RobotCommand {
    /// Print the built-in URDF (iiwa 14 R820: Drake inertials, KUKA limits).
    Urdf,
    /// Forward kinematics: pen tip, flange, every DH frame, arm angle, configuration.
    Fk {
        /// Joint angles q1..q7, comma-separated (rad, or deg with --deg).
        #[arg(long, allow_hyphen_values = true, value_name = "Q1,…,Q7")]
        q: String,
        /// Read angles in degrees.
        #[arg(long)]
        deg: bool,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Inverse kinematics (arm angle): every global configuration at ψ, and
    /// the feasible ψ intervals of each configuration.
    Ik {
        /// Pen-tip pose x,y,z,qw,qx,qy,qz (m, unit quaternion) in base frame 0.
        #[arg(long, allow_hyphen_values = true, value_name = "X,Y,Z,QW,QX,QY,QZ")]
        pose: String,
        /// Arm angle ψ (rad, or deg with --deg). Without it, each configuration
        /// is solved at the middle of its widest feasible ψ interval.
        #[arg(long, allow_hyphen_values = true)]
        psi: Option<f64>,
        /// Read and print ψ in degrees.
        #[arg(long)]
        deg: bool,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Dynamics at (q, q̇, q̈): M, C, g, C q̇, τ = RNEA, tool Jacobian and J̇q̇.
    Dynamics {
        /// Joint angles (rad, or deg with --deg).
        #[arg(long, allow_hyphen_values = true, value_name = "Q1,…,Q7")]
        q: String,
        /// Joint velocities (rad/s, or deg/s with --deg); default 0.
        #[arg(long, allow_hyphen_values = true, value_name = "QD1,…,QD7")]
        qd: Option<String>,
        /// Joint accelerations (rad/s², or deg/s² with --deg); default 0.
        #[arg(long, allow_hyphen_values = true, value_name = "QDD1,…,QDD7")]
        qdd: Option<String>,
        /// Read angles in degrees.
        #[arg(long)]
        deg: bool,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Time every algorithm (ns per call, best of many rounds) against Pinocchio 4.1.
    Bench {
        /// Timed rounds per algorithm (the best is reported).
        #[arg(long, default_value_t = 200)]
        rounds: usize,
        /// Calls per round.
        #[arg(long, default_value_t = 4000)]
        calls: usize,
    },
}

/// Tool and mounting of the model.
#[derive(Args, Debug)]
pub struct ModelArgs {
    /// Pen length d_e from DH frame 7 (the wrist centre) to the tip [mm];
    /// the thesis pen is 276 mm (table A.1), 150 mm past the flange.
    #[arg(long, default_value_t = 276.0, value_name = "MM")]
    tool_length_mm: f64,
    /// Mounting: gravity along −z (floor) or +z (ceiling, the thesis cell).
    #[arg(long, value_enum, default_value_t = MountArg::Floor)]
    mount: MountArg,
}

/// Mounting on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum MountArg {
    /// Standing on the floor.
    Floor,
    /// Hanging from the ceiling.
    Ceiling,
}

impl ModelArgs {
    fn build(&self) -> Result<RobotModel> {
        let mount = match self.mount {
            MountArg::Floor => Mount::Floor,
            MountArg::Ceiling => Mount::Ceiling,
        };
        let tool = Tool {
            length: self.tool_length_mm / 1000.0,
            ..Tool::default()
        };
        let model = RobotModel::iiwa14()
            .with_tool(tool)
            .context("--tool-length-mm")?
            .with_mount(mount)?;
        Ok(model)
    }
}

/// Runs one `robodraw robot` subcommand, printing to stdout.
pub fn run(cmd: &RobotCommand) -> Result<()> {
    match cmd {
        RobotCommand::Urdf => {
            print!("{}", robodraw_runtime::IIWA14_URDF);
            Ok(())
        }
        RobotCommand::Fk { q, deg, model } => {
            let m = model.build()?;
            let q = parse_joints(q, *deg, "--q")?;
            print_json(&fk_json(&m, &q))
        }
        RobotCommand::Ik {
            pose,
            psi,
            deg,
            model,
        } => {
            let m = model.build()?;
            let pose = parse_pose(pose)?;
            if let Some(p) = psi
                && !p.is_finite()
            {
                bail!("--psi: {p} is not a finite arm angle");
            }
            let psi = psi.map(|p| if *deg { p.to_radians() } else { p });
            print_json(&ik_json(&m, &pose, psi, *deg))
        }
        RobotCommand::Dynamics {
            q,
            qd,
            qdd,
            deg,
            model,
        } => {
            let m = model.build()?;
            let q = parse_joints(q, *deg, "--q")?;
            let qd = match qd {
                Some(s) => parse_joints(s, *deg, "--qd")?,
                None => Joints::zeros(),
            };
            let qdd = match qdd {
                Some(s) => parse_joints(s, *deg, "--qdd")?,
                None => Joints::zeros(),
            };
            print_json(&dynamics_json(&m, &q, &qd, &qdd))
        }
        RobotCommand::Bench { rounds, calls } => {
            if *rounds == 0 || *calls == 0 {
                bail!("--rounds and --calls must be at least 1");
            }
            let m = RobotModel::iiwa14();
            let cfg = BenchConfig {
                calls_per_round: *calls,
                rounds: *rounds,
                ..BenchConfig::default()
            };
            let results: Vec<Value> = measure(&m, &cfg)
                .into_iter()
                .map(|r| {
                    json!({
                        "name": r.name,
                        "ns_per_call": r.ns_per_call,
                        "reference_ns": r.reference_ns,
                        "ratio": r.ns_per_call / r.reference_ns,
                    })
                })
                .collect();
            print_json(&json!({
                "reference": "Pinocchio 4.1, C++ -O3, same model, this machine class (ik: target 2 µs)",
                "rounds": rounds,
                "calls_per_round": calls,
                "results": results,
            }))
        }
    }
}

fn print_json(v: &Value) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

fn parse_numbers(text: &str, what: &str, n: usize) -> Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != n {
        bail!(
            "{what}: expected {n} comma-separated numbers, got {} in {text:?}",
            parts.len()
        );
    }
    parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let v: f64 = p
                .parse()
                .with_context(|| format!("{what}: value {} ({p:?}) is not a number", i + 1))?;
            if !v.is_finite() {
                bail!("{what}: value {} is not finite", i + 1);
            }
            Ok(v)
        })
        .collect()
}

fn parse_joints(text: &str, deg: bool, what: &str) -> Result<Joints> {
    let v = parse_numbers(text, what, 7)?;
    Ok(Joints::from_fn(
        |i, _| if deg { v[i].to_radians() } else { v[i] },
    ))
}

fn parse_pose(text: &str) -> Result<Transform> {
    let v = parse_numbers(text, "--pose", 7)?;
    let norm = (v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]).sqrt();
    if (norm - 1.0).abs() > 1e-6 {
        bail!("--pose: quaternion (qw, qx, qy, qz) has norm {norm:.9}, expected a unit quaternion");
    }
    Ok(Transform::from_translation_quaternion(
        Vector3::new(v[0], v[1], v[2]),
        [v[3], v[4], v[5], v[6]],
    ))
}

fn pose_json(t: &Transform) -> Value {
    let r = &t.rotation;
    let p = &t.translation;
    json!({
        "position": [p.x, p.y, p.z],
        "quaternion_wxyz": t.quaternion_wxyz(),
        "matrix": (0..4).map(|i| {
            if i < 3 {
                vec![r[(i, 0)], r[(i, 1)], r[(i, 2)], p[i]]
            } else {
                vec![0.0, 0.0, 0.0, 1.0]
            }
        }).collect::<Vec<_>>(),
    })
}

fn vec_json(v: &Joints) -> Vec<f64> {
    v.iter().copied().collect()
}

fn matrix_json<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    (0..R)
        .map(|i| (0..C).map(|j| m[(i, j)]).collect())
        .collect()
}

fn fk_json(m: &RobotModel, q: &Joints) -> Value {
    let config = GlobalConfig::of(q).map(|gc| gc.to_string());
    json!({
        "q": vec_json(q),
        "within_limits": m.within_limits(q),
        "tool_length_m": m.tool().length,
        "tool": pose_json(&m.tool_pose(q)),
        "flange": m.frame_pose("iiwa_link_ee_kuka", q).map(|t| pose_json(&t)),
        "dh_frames": m.dh_frames(q).iter().map(pose_json).collect::<Vec<_>>(),
        "arm_angle": arm_angle(m, q),
        "global_config": config,
    })
}

fn ik_json(m: &RobotModel, pose: &Transform, psi: Option<f64>, deg: bool) -> Value {
    let show = |a: f64| if deg { a.to_degrees() } else { a };
    let arm = match ArmPose::new(m, pose, &IkConfig::default()) {
        Ok(a) => a,
        Err(e) => {
            return json!({ "reachable": false, "reason": e.to_string() });
        }
    };
    let configs: Vec<Value> = GlobalConfig::ALL
        .iter()
        .map(|&gc| {
            let f = arm.feasible_arm_angles(gc);
            let chosen = psi.or_else(|| {
                f.intervals
                    .iter()
                    .max_by(|a, b| (a.1 - a.0).total_cmp(&(b.1 - b.0)))
                    .map(|(a, b)| 0.5 * (a + b))
            });
            let solution = chosen.map(|p| arm.solve_checked(p, gc));
            json!({
                "config": gc.to_string(),
                "feasible_psi": f.intervals.iter().map(|(a, b)| [show(*a), show(*b)]).collect::<Vec<_>>(),
                "blocking_joints": f.blocking_joints,
                "psi": chosen.map(show),
                "q": match &solution { Some(Ok(q)) => Some(vec_json(q)), _ => None },
                "error": match &solution {
                    Some(Err(e)) => Some(e.to_string()),
                    None => Some("no feasible arm angle".to_string()),
                    _ => None,
                },
            })
        })
        .collect();
    json!({
        "reachable": true,
        "angles_in": if deg { "deg" } else { "rad" },
        "shoulder_wrist_distance_m": arm.shoulder_wrist_distance(),
        "configurations": configs,
    })
}

fn dynamics_json(m: &RobotModel, q: &Joints, qd: &Joints, qdd: &Joints) -> Value {
    json!({
        "q": vec_json(q),
        "qd": vec_json(qd),
        "qdd": vec_json(qdd),
        "gravity_vector": [m.gravity().x, m.gravity().y, m.gravity().z],
        "mass_matrix": matrix_json(&m.mass_matrix(q)),
        "coriolis_matrix": matrix_json(&m.coriolis_matrix(q, qd)),
        "gravity_torques": vec_json(&m.gravity_torques(q)),
        "coriolis_torques": vec_json(&m.coriolis_torques(q, qd)),
        "tau": vec_json(&m.rnea(q, qd, qdd)),
        "tool_jacobian": matrix_json(&m.tool_jacobian(q)),
        "tool_jdot_qdot": m.tool_jdot_qdot(q, qd).iter().copied().collect::<Vec<_>>(),
        "kinetic_energy": m.kinetic_energy(q, qd, &Joints::zeros()),
        "potential_energy": m.potential_energy(q),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> RobotModel {
        ModelArgs {
            tool_length_mm: 276.0,
            mount: MountArg::Floor,
        }
        .build()
        .unwrap()
    }

    #[test]
    fn joints_parse_in_radians_and_degrees_and_name_bad_values() {
        let q = parse_joints("0, 90, 0, -90, 0, 0, 0", true, "--q").unwrap();
        assert!((q[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        let e = parse_joints("0,1,2", false, "--q").unwrap_err().to_string();
        assert!(e.contains("expected 7") && e.contains("got 3"), "{e}");
        let e = parse_joints("0,1,x,3,4,5,6", false, "--qd")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--qd: value 3"), "{e}");
        let e = parse_pose("0,0,1,1,1,0,0").unwrap_err().to_string();
        assert!(e.contains("unit quaternion"), "{e}");
    }

    #[test]
    fn fk_of_the_straight_arm_puts_the_pen_at_1456_mm() {
        let v = fk_json(&model(), &Joints::zeros());
        let z = v["tool"]["position"][2].as_f64().unwrap();
        // 0.36 + 0.42 + 0.40 + 0.276 m
        assert!((z - 1.456).abs() < 1e-12);
        assert_eq!(v["dh_frames"].as_array().unwrap().len(), 7);
    }

    #[test]
    fn ik_json_round_trips_fk_and_reports_unreachable_poses() {
        let m = model();
        let q = Joints::from([0.3, 0.7, -0.2, -1.3, 0.4, 1.0, 0.1]);
        let t = m.tool_pose(&q);
        let psi = arm_angle(&m, &q);
        let v = ik_json(&m, &t, Some(psi), false);
        assert_eq!(v["reachable"], true);
        let own = GlobalConfig::of(&q).unwrap().to_string();
        let entry = v["configurations"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["config"] == own.as_str())
            .unwrap();
        let back: Vec<f64> = entry["q"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        for i in 0..7 {
            assert!((back[i] - q[i]).abs() < 1e-10);
        }
        let far = Transform::from_translation(Vector3::new(2.0, 0.0, 0.0));
        let v = ik_json(&m, &far, None, false);
        assert_eq!(v["reachable"], false);
        assert!(v["reason"].as_str().unwrap().contains("too far"));
    }

    #[test]
    fn dynamics_json_has_7x7_matrices_and_6x7_jacobian() {
        let z = Joints::zeros();
        let v = dynamics_json(&model(), &Joints::from_element(0.3), &z, &z);
        assert_eq!(v["mass_matrix"].as_array().unwrap().len(), 7);
        assert_eq!(v["tool_jacobian"].as_array().unwrap().len(), 6);
        for i in 0..7 {
            let tau = v["tau"][i].as_f64().unwrap();
            let g = v["gravity_torques"][i].as_f64().unwrap();
            assert!((tau - g).abs() < 1e-12, "at rest τ = g(q)");
        }
    }
}
