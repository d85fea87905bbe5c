//! The hand-off to a real controller: the checked joint plan as the
//! waypoints ros2_control's joint trajectory controller (JTC) takes, written
//! as a ROS 2 bag (rosbag2's MCAP layout) and as CSV, with the Cartesian pen
//! path beside it.
//!
//! Design:
//! - The waypoints are the plan resampled at [`HandoffConfig::period_s`]
//!   (10 ms: the LBR stack's FRI send period and controller-manager rate for
//!   JTC), each with positions, velocities and accelerations so JTC
//!   interpolates quintic splines. Velocities and accelerations are the
//!   plan's (non-uniform) central differences, positions between samples
//!   cubic Hermite; on the check's 5 ms grid every waypoint is a sample.
//! - Every piece JTC interpolates (the quintic between two waypoints) is
//!   proven within the velocity limits ([`crate::between`]), as the check
//!   proved its own 5 ms pieces; a plan whose hand-off breaks one is
//!   refused, naming the time and the joint.
//! - The plan is rest to rest (the timing law's C2 ends), so the first and
//!   last waypoints carry zero velocity and acceleration exactly — JTC
//!   rejects a goal that does not end at rest — and the grid is rounded up
//!   to a whole period with the final pose held.
//! - Times are integer nanoseconds (`k · period`), so a waypoint's
//!   `time_from_start` has no rounding drift; the first waypoint is at
//!   [`HandoffConfig::lead_s`], where JTC interpolates from the measured
//!   state: the arm must already stand at the plan's first configuration.
//! - Joint names are the LBR FRI ROS 2 stack's `lbr_A1` … `lbr_A7`; the pen
//!   path is in the robot base frame, `lbr_link_0`.
//! - Bytes only: the engine writes the files. The bag's content is a
//!   function of the plan alone (log times from 0, no wall clock).

mod bag;
pub mod cdr;
pub mod msgs;

use std::fmt::Write;

use robodraw_path::Trajectory;
use robodraw_runtime::N_JOINTS;

use crate::JointPlan;
use crate::between::Piece;
pub use bag::{BAG_FILE, METADATA_FILE, PATH_TOPIC, RosBag, TRAJECTORY_TOPIC, ros2_bag};
use msgs::{Header, JointTrajectory, JointTrajectoryPoint, Path, PoseStamped, Stamp};

/// The LBR FRI ROS 2 stack's joint names.
pub const JOINT_NAMES: [&str; N_JOINTS] = [
    "lbr_A1", "lbr_A2", "lbr_A3", "lbr_A4", "lbr_A5", "lbr_A6", "lbr_A7",
];

/// The robot base frame in the LBR stack's URDF.
pub const BASE_FRAME: &str = "lbr_link_0";

/// How the plan is handed off.
#[derive(Clone, Debug, PartialEq)]
pub struct HandoffConfig {
    /// Waypoint spacing, s (rounded to whole nanoseconds).
    pub period_s: f64,
    /// `time_from_start` of the first waypoint, s.
    pub lead_s: f64,
}

impl Default for HandoffConfig {
    /// 10 ms waypoints, the first one a period after the start.
    fn default() -> Self {
        Self {
            period_s: 0.01,
            lead_s: 0.01,
        }
    }
}

/// Why the plan cannot be handed off.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HandoffError {
    /// The plan has fewer than two samples.
    #[error("the joint plan has {0} samples, at least 2 are needed; rerun the check stage")]
    ShortPlan(usize),
    /// A setting out of range.
    #[error("the hand-off {key} must be {requirement}, got {value}")]
    BadConfig {
        /// Which setting.
        key: &'static str,
        /// What was given.
        value: f64,
        /// What is allowed.
        requirement: &'static str,
    },
    /// The quintic JTC would run between two waypoints turns a joint
    /// faster than its limit (the samples keep it; a long hand-off period
    /// can lose it between them).
    #[error(
        "between the waypoints at t = {t:.3} s and the next the controller's quintic would turn joint {joint} at {value:.3} rad/s, over its limit of {limit:.3} rad/s (the check keeps it on its own 5 ms pieces; the hand-off's are a period long); lower path.speed_mm_s, path.travel_speed_mm_s or path.angular_speed_deg_s"
    )]
    Velocity {
        /// Plan time of the first waypoint, s.
        t: f64,
        /// 1-based joint.
        joint: usize,
        /// Bound of |q̇| on the piece, rad/s.
        value: f64,
        /// The joint's velocity limit, rad/s.
        limit: f64,
    },
    /// The MCAP writer failed (in memory, so only on a library bug).
    #[error("writing the MCAP bag: {0}")]
    Mcap(String),
}

/// The waypoints: one row per `time_from_start`.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoints {
    /// `time_from_start`, ns.
    pub t_ns: Vec<u64>,
    /// Plan time of each waypoint (clamped to the plan), s.
    pub plan_t: Vec<f64>,
    /// rad.
    pub positions: Vec<[f64; N_JOINTS]>,
    /// rad/s.
    pub velocities: Vec<[f64; N_JOINTS]>,
    /// rad/s².
    pub accelerations: Vec<[f64; N_JOINTS]>,
}

/// The plan's samples with their derivatives.
struct Derivatives {
    t: Vec<f64>,
    v: Vec<[f64; N_JOINTS]>,
    a: Vec<[f64; N_JOINTS]>,
}

/// Central differences on the plan's (possibly non-uniform) grid; zero at
/// both ends, where the plan is at rest.
fn derivatives(plan: &JointPlan) -> Derivatives {
    let n = plan.joints.len();
    let t: Vec<f64> = (0..n)
        .map(|k| (k as f64 * plan.period).min(plan.duration))
        .collect();
    let mut v = vec![[0.0; N_JOINTS]; n];
    let mut a = vec![[0.0; N_JOINTS]; n];
    for i in 1..n.saturating_sub(1) {
        let (h1, h2) = (t[i] - t[i - 1], t[i + 1] - t[i]);
        if h1 <= 0.0 || h2 <= 0.0 {
            continue;
        }
        let (q0, q1, q2) = (&plan.joints[i - 1], &plan.joints[i], &plan.joints[i + 1]);
        for j in 0..N_JOINTS {
            let (d1, d2) = (q1[j] - q0[j], q2[j] - q1[j]);
            v[i][j] = (h1 * h1 * d2 + h2 * h2 * d1) / (h1 * h2 * (h1 + h2));
            a[i][j] = 2.0 * (h1 * d2 - h2 * d1) / (h1 * h2 * (h1 + h2));
        }
    }
    Derivatives { t, v, a }
}

fn check_config(cfg: &HandoffConfig) -> Result<(), HandoffError> {
    let bad = |key, value, requirement| HandoffError::BadConfig {
        key,
        value,
        requirement,
    };
    if !(cfg.period_s.is_finite() && (1e-4..=1.0).contains(&cfg.period_s)) {
        return Err(bad("period_s", cfg.period_s, "between 0.1 ms and 1 s"));
    }
    if !(cfg.lead_s.is_finite() && (0.0..=60.0).contains(&cfg.lead_s)) {
        return Err(bad("lead_s", cfg.lead_s, "between 0 and 60 s"));
    }
    Ok(())
}

/// The plan resampled into waypoints (see the module docs).
pub fn waypoints(plan: &JointPlan, cfg: &HandoffConfig) -> Result<Waypoints, HandoffError> {
    check_config(cfg)?;
    if plan.joints.len() < 2 {
        return Err(HandoffError::ShortPlan(plan.joints.len()));
    }
    let d = derivatives(plan);
    let period_ns = (cfg.period_s * 1e9).round() as u64;
    let lead_ns = (cfg.lead_s * 1e9).round() as u64;
    let count = (plan.duration * 1e9 / period_ns as f64 - 1e-6)
        .ceil()
        .max(0.0) as u64
        + 1;
    let mut w = Waypoints {
        t_ns: Vec::new(),
        plan_t: Vec::new(),
        positions: Vec::new(),
        velocities: Vec::new(),
        accelerations: Vec::new(),
    };
    for k in 0..count {
        let t = (k * period_ns) as f64 * 1e-9;
        let last = k + 1 == count;
        let (q, v, a) = if last {
            let end = *plan.joints.last().expect("≥ 2 samples");
            (end, [0.0; N_JOINTS], [0.0; N_JOINTS])
        } else {
            at(plan, &d, t)
        };
        w.t_ns.push(lead_ns + k * period_ns);
        w.plan_t.push(t.min(plan.duration));
        w.positions.push(q);
        w.velocities.push(v);
        w.accelerations.push(a);
    }
    check_pieces(plan, &w)?;
    Ok(w)
}

/// Every piece JTC interpolates between two waypoints (the quintic through
/// their q, q̇, q̈) keeps the velocity limits ([`crate::between`]): the
/// check proved its own 5 ms pieces, these span a hand-off period.
fn check_pieces(plan: &JointPlan, w: &Waypoints) -> Result<(), HandoffError> {
    for k in 1..w.t_ns.len() {
        let h = (w.t_ns[k] - w.t_ns[k - 1]) as f64 * 1e-9;
        for j in 0..N_JOINTS {
            let state = |i: usize| [w.positions[i][j], w.velocities[i][j], w.accelerations[i][j]];
            let piece = Piece {
                start: state(k - 1),
                end: state(k),
                h,
            };
            let limit = plan.peaks.velocity_limit[j];
            let speed = piece.max_speed(limit);
            if speed.value > limit {
                return Err(HandoffError::Velocity {
                    t: w.plan_t[k - 1],
                    joint: j + 1,
                    value: speed.value,
                    limit,
                });
            }
        }
    }
    Ok(())
}

type State = ([f64; N_JOINTS], [f64; N_JOINTS], [f64; N_JOINTS]);

/// Position (cubic Hermite), velocity (its derivative) and acceleration
/// (linear) at plan time `t`; exactly the sample's values on a sample.
fn at(plan: &JointPlan, d: &Derivatives, t: f64) -> State {
    let n = plan.joints.len();
    // a waypoint on a sample takes it exactly (t / period is not exact in
    // floating point: 0.03 / 0.005 = 5.999…)
    let x = t / plan.period;
    if (x - x.round()).abs() < 1e-6 && (x.round() as usize) < n {
        let i = x.round() as usize;
        return (plan.joints[i], d.v[i], d.a[i]);
    }
    let i = (x.floor() as usize).min(n - 2);
    let h = d.t[i + 1] - d.t[i];
    let s = if h > 0.0 {
        ((t - d.t[i]) / h).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (s2, s3) = (s * s, s * s * s);
    let (h00, h10, h01, h11) = (
        2.0 * s3 - 3.0 * s2 + 1.0,
        s3 - 2.0 * s2 + s,
        -2.0 * s3 + 3.0 * s2,
        s3 - s2,
    );
    let (g00, g10, g01, g11) = (
        6.0 * s2 - 6.0 * s,
        3.0 * s2 - 4.0 * s + 1.0,
        -6.0 * s2 + 6.0 * s,
        3.0 * s2 - 2.0 * s,
    );
    let (mut q, mut v, mut a) = ([0.0; N_JOINTS], [0.0; N_JOINTS], [0.0; N_JOINTS]);
    let (p0, p1) = (&plan.joints[i], &plan.joints[i + 1]);
    for j in 0..N_JOINTS {
        let (m0, m1) = (d.v[i][j] * h, d.v[i + 1][j] * h);
        q[j] = h00 * p0[j] + h10 * m0 + h01 * p1[j] + h11 * m1;
        v[j] = (g00 * p0[j] + g10 * m0 + g01 * p1[j] + g11 * m1) / h;
        a[j] = d.a[i][j] + s * (d.a[i + 1][j] - d.a[i][j]);
    }
    (q, v, a)
}

/// The waypoints as a `trajectory_msgs/msg/JointTrajectory` (stamp 0: JTC
/// starts it on receipt).
pub fn joint_trajectory(w: &Waypoints) -> JointTrajectory {
    JointTrajectory {
        header: Header {
            stamp: Stamp::from_nanos(0),
            frame_id: String::new(),
        },
        joint_names: JOINT_NAMES.iter().map(|s| (*s).to_owned()).collect(),
        points: (0..w.t_ns.len())
            .map(|k| JointTrajectoryPoint {
                positions: w.positions[k].to_vec(),
                velocities: w.velocities[k].to_vec(),
                accelerations: w.accelerations[k].to_vec(),
                effort: Vec::new(),
                time_from_start: Stamp::from_nanos(w.t_ns[k]),
            })
            .collect(),
    }
}

/// The planned pen tip pose at each waypoint as a `nav_msgs/msg/Path` in
/// the base frame; each pose's stamp is its waypoint's `time_from_start`.
pub fn pen_path(traj: &Trajectory, w: &Waypoints) -> Path {
    let mut sampler = traj.sampler();
    let frame = |ns: u64| Header {
        stamp: Stamp::from_nanos(ns),
        frame_id: BASE_FRAME.into(),
    };
    Path {
        header: frame(0),
        poses: w
            .t_ns
            .iter()
            .zip(&w.plan_t)
            .map(|(ns, t)| {
                let s = sampler.sample(*t);
                let [qw, qx, qy, qz] = s.orientation;
                PoseStamped {
                    header: frame(*ns),
                    position: s.position,
                    orientation_xyzw: [qx, qy, qz, qw],
                }
            })
            .collect(),
    }
}

/// The waypoints as CSV: `time_from_start_s`, then per joint position
/// (rad), velocity (rad/s) and acceleration (rad/s²) columns named after
/// the joint.
pub fn waypoints_csv(w: &Waypoints) -> String {
    let mut s = String::from("time_from_start_s");
    for (unit, name) in [("pos", "rad"), ("vel", "rad_s"), ("acc", "rad_s2")] {
        for j in JOINT_NAMES {
            let _ = write!(s, ",{j}_{unit}_{name}");
        }
    }
    s.push('\n');
    for k in 0..w.t_ns.len() {
        let _ = write!(s, "{:.3}", w.t_ns[k] as f64 * 1e-9);
        for row in [&w.positions[k], &w.velocities[k], &w.accelerations[k]] {
            for v in row {
                let _ = write!(s, ",{v:.9}");
            }
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Peaks;

    /// A plan whose joints follow the rest-to-rest quintic
    /// s(t) = 10τ³ − 15τ⁴ + 6τ⁵ (τ = t/T), sampled at 5 ms like the check
    /// does; the last sample at the duration, off the grid.
    fn quintic_plan(duration: f64) -> JointPlan {
        let period = 5e-3;
        let n = (duration / period).ceil() as usize + 1;
        let joints = (0..n)
            .map(|k| {
                let tau = ((k as f64 * period).min(duration)) / duration;
                let s = tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau);
                std::array::from_fn(|j| 0.1 * j as f64 + 0.5 * s)
            })
            .collect();
        let zero = [0.0; N_JOINTS];
        JointPlan {
            period,
            duration,
            arm_angles: vec![0.0; n],
            joints,
            config: "(+-+)".into(),
            peaks: Peaks {
                velocity: zero,
                // the quintic's peak is 0.9375 / duration rad/s
                velocity_limit: [20.0; N_JOINTS],
                torque: zero,
                torque_limit: zero,
                position_margin: zero,
                force: 0.0,
            },
            retimed: None,
        }
    }

    fn quintic_velocity(t: f64, duration: f64) -> f64 {
        let tau = t / duration;
        0.5 * 30.0 * tau * tau * (1.0 - tau).powi(2) / duration
    }

    fn quintic_acceleration(t: f64, duration: f64) -> f64 {
        let tau = t / duration;
        0.5 * 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (duration * duration)
    }

    #[test]
    fn waypoints_are_every_10_ms_match_the_motion_and_end_at_rest() {
        let duration = 1.2345;
        let plan = quintic_plan(duration);
        let w = waypoints(&plan, &HandoffConfig::default()).unwrap();
        // 0 … 1.24 s of plan time: 125 waypoints, the last one holding the end
        assert_eq!(w.t_ns.len(), 125);
        assert_eq!(w.t_ns[0], 10_000_000);
        assert!(w.t_ns.windows(2).all(|p| p[1] - p[0] == 10_000_000));
        assert_eq!(*w.plan_t.last().unwrap(), duration);
        assert_eq!(w.velocities.last().unwrap(), &[0.0; N_JOINTS]);
        assert_eq!(w.accelerations.last().unwrap(), &[0.0; N_JOINTS]);
        assert_eq!(w.positions.last().unwrap(), plan.joints.last().unwrap());
        assert_eq!(w.velocities[0], [0.0; N_JOINTS]);
        for k in 1..w.t_ns.len() - 1 {
            let t = w.plan_t[k];
            // on the 5 ms grid: every waypoint is a sample
            assert_eq!(w.positions[k], plan.joints[2 * k]);
            for j in 0..N_JOINTS {
                // central differences of a quintic at 5 ms: O(h²) errors
                let ev = (w.velocities[k][j] - quintic_velocity(t, duration)).abs();
                let ea = (w.accelerations[k][j] - quintic_acceleration(t, duration)).abs();
                assert!(ev < 2e-4, "velocity off by {ev} at {t}");
                assert!(ea < 2e-2, "acceleration off by {ea} at {t}");
            }
        }
    }

    #[test]
    fn off_the_grid_the_positions_are_hermite_interpolated() {
        let duration = 0.5;
        let plan = quintic_plan(duration);
        let cfg = HandoffConfig {
            period_s: 0.007,
            lead_s: 0.0,
        };
        let w = waypoints(&plan, &cfg).unwrap();
        assert_eq!(w.t_ns[1], 7_000_000);
        for k in 0..w.t_ns.len() {
            let tau = w.plan_t[k] / duration;
            let s = tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau);
            let e = (w.positions[k][3] - (0.3 + 0.5 * s)).abs();
            assert!(e < 1e-6, "position off by {e} at {}", w.plan_t[k]);
        }
    }

    #[test]
    fn a_bad_period_or_a_one_sample_plan_is_refused_by_name() {
        let plan = quintic_plan(0.1);
        let cfg = HandoffConfig {
            period_s: 0.0,
            ..HandoffConfig::default()
        };
        let e = waypoints(&plan, &cfg).unwrap_err().to_string();
        assert!(e.contains("period_s"), "{e}");
        let mut short = plan.clone();
        short.joints.truncate(1);
        assert_eq!(
            waypoints(&short, &HandoffConfig::default()),
            Err(HandoffError::ShortPlan(1))
        );
    }

    #[test]
    fn a_joint_too_fast_only_between_two_waypoints_is_refused() {
        // the plan's joints peak at 0.9375 rad/s at t = 0.5 s; waypoints
        // every 0.4 s see 0.864 and 0.384 rad/s, and JTC's quintic between
        // them (the plan's own polynomial) the peak
        let mut plan = quintic_plan(1.0);
        plan.peaks.velocity_limit = [0.9; N_JOINTS];
        let cfg = HandoffConfig {
            period_s: 0.4,
            lead_s: 0.0,
        };
        let w = waypoints(&plan, &cfg);
        match w {
            Err(HandoffError::Velocity {
                t,
                joint: 1,
                value,
                limit,
            }) => {
                assert!((t - 0.4).abs() < 1e-12 && limit == 0.9, "{t} {limit}");
                // the waypoints carry differences, not the exact derivatives
                assert!((0.937..0.94).contains(&value), "{value}");
            }
            other => panic!("{other:?}"),
        }
        plan.peaks.velocity_limit = [0.95; N_JOINTS];
        assert!(waypoints(&plan, &cfg).is_ok());
    }

    #[test]
    fn the_csv_has_a_column_per_joint_and_quantity_and_a_row_per_waypoint() {
        let w = waypoints(&quintic_plan(0.2), &HandoffConfig::default()).unwrap();
        let csv = waypoints_csv(&w);
        let mut lines = csv.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(head.len(), 22);
        assert_eq!(head[1], "lbr_A1_pos_rad");
        assert_eq!(head[21], "lbr_A7_acc_rad_s2");
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), w.t_ns.len());
        assert!(rows[0].starts_with("0.010,"));
    }
}
