//! A small closed-loop scene for tests and benchmarks: the pen comes down
//! 10 mm onto a horizontal plate in front of the robot, ramps the force at
//! rest and draws a circle (as the planner's segments do: the plan starts
//! with the pen free, which is where the executor tares its observer). No
//! files, no planner: the reference is closed-form.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use super::surface::Surface;
use super::{SimCell, SimConfig};
use crate::control::executor::{Executor, ExecutorConfig};
use crate::control::{ControlMode, Desired, Reference};
use crate::ik::{ArmPose, GlobalConfig, IkConfig};
use crate::model::{Joints, RobotModel};
use crate::spatial::Transform;

/// Where the plate's surface is (base frame z, m) and the circle's centre.
pub const PLATE_Z: f64 = 0.25;
/// Centre of the circle (x, y), m.
pub const CENTRE: [f64; 2] = [0.6, 0.0];

/// The circle: a 1 s descent of 10 mm, a 0.5 s ramp at rest, then radius
/// 20 mm at 20 mm/s; the pen points straight down.
#[derive(Clone, Debug)]
pub struct PlateCircle {
    /// Press force at mode 1, N.
    pub force: f64,
    /// Duration, s.
    pub duration: f64,
}

const RADIUS: f64 = 0.02;
const SPEED: f64 = 0.02;
const DESCENT: f64 = 1.0;
const LIFT: f64 = 0.01;
const RAMP: f64 = 0.5;

impl PlateCircle {
    fn orientation() -> UnitQuaternion<f64> {
        // tool z along −z of the base
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_axis_angle(
            &Vector3::x_axis(),
            std::f64::consts::PI,
        ))
    }

    /// The start pose of the pen: 10 mm above the circle's first point.
    pub fn start_pose() -> Transform {
        let r = Self::orientation().to_rotation_matrix().into_inner();
        Transform::new(
            r,
            Vector3::new(CENTRE[0] + RADIUS, CENTRE[1], PLATE_Z + LIFT),
        )
    }
}

impl Reference for PlateCircle {
    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample(&mut self, t: f64) -> Desired {
        // descent: a quintic from LIFT above the plate onto it
        let xd = (t / DESCENT).clamp(0.0, 1.0);
        let h = LIFT * (1.0 - xd * xd * xd * (10.0 + xd * (-15.0 + 6.0 * xd)));
        let hd = -LIFT * 30.0 * xd * xd * (1.0 - xd) * (1.0 - xd) / DESCENT;
        let hdd = -LIFT * 60.0 * xd * (1.0 - xd) * (1.0 - 2.0 * xd) / (DESCENT * DESCENT);
        let t = t - DESCENT;
        let x = (t / RAMP).clamp(0.0, 1.0);
        let mode = x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
        // the angle: at rest during the ramp, then a smooth start over 1 s
        let (s, sd, sdd) = if t <= RAMP {
            (0.0, 0.0, 0.0)
        } else {
            let u = t - RAMP;
            let w = SPEED / RADIUS;
            if u < 1.0 {
                (0.5 * w * u * u, w * u, w)
            } else {
                (w * (u - 0.5), w, 0.0)
            }
        };
        let (sin, cos) = s.sin_cos();
        let p = Vector3::new(
            CENTRE[0] + RADIUS * cos,
            CENTRE[1] + RADIUS * sin,
            PLATE_Z + h,
        );
        let tangent = Vector3::new(-sin, cos, 0.0);
        let normal = Vector3::new(-cos, -sin, 0.0);
        Desired {
            position: p,
            orientation: Self::orientation(),
            velocity: tangent * (RADIUS * sd) + Vector3::z() * hd,
            angular_velocity: Vector3::zeros(),
            acceleration: tangent * (RADIUS * sdd)
                + normal * (RADIUS * sd * sd)
                + Vector3::z() * hdd,
            angular_acceleration: Vector3::zeros(),
            mode,
            press_force: self.force * mode,
        }
    }

    fn next_touchdown(&self, t: f64) -> Option<(f64, Vector3<f64>)> {
        (t <= DESCENT).then(|| {
            (
                DESCENT,
                Self::start_pose().translation - Vector3::z() * LIFT,
            )
        })
    }
}

/// A plate of 0.4 m × 0.4 m at [`PLATE_Z`], centred on [`CENTRE`].
pub fn plate() -> Surface {
    let (x, y, z, h) = (CENTRE[0], CENTRE[1], PLATE_Z, 0.2);
    let v = |dx: f64, dy: f64| Vector3::new(x + dx, y + dy, z);
    Surface::new(vec![
        [v(-h, -h), v(h, -h), v(h, h)],
        [v(-h, -h), v(h, h), v(-h, h)],
    ])
}

/// The first valid IK solution of the circle's start pose.
pub fn start_configuration(model: &RobotModel) -> Joints {
    let arm = ArmPose::new(model, &PlateCircle::start_pose(), &IkConfig::default())
        .expect("the plate is reachable");
    GlobalConfig::ALL
        .iter()
        .find_map(|gc| arm.solve_checked(0.3, *gc).ok())
        .expect("a configuration within the limits")
}

/// The cell and an executor for the circle, starting at rest on the start
/// configuration (no approach to speak of).
pub fn scene(
    mode: ControlMode,
    sim: &SimConfig,
    duration: f64,
) -> (SimCell, Executor<PlateCircle>) {
    let model = RobotModel::iiwa14();
    let q = start_configuration(&model);
    let cell = SimCell::new(&model, sim, plate(), q, q).expect("a valid cell");
    let mut cfg = ExecutorConfig::new(&model, mode);
    cfg.armature = super::IIWA_DRIVES.armature();
    cfg.press_depth_m = sim.pen.depth_for(4.0);
    let circle = PlateCircle {
        force: 4.0,
        duration,
    };
    (cell, Executor::new(model, cfg, circle, 125e-6, q, q))
}
