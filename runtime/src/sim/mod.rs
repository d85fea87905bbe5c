//! The simulated cell: a *true* robot that differs from the nominal one,
//! the spring-loaded pen touching the object's mesh at its true pose, and
//! noisy sensors — behind the [`Robot`] trait, so the controllers cannot
//! tell it from a real arm. Everything random is seeded: the same
//! configuration gives the same run, bit for bit.
//!
//! One tick ([`Robot::write`]): the pen's contact with the surface is
//! evaluated at the true state and held over the period (as the command
//! is), its force and moment act on the true arm through the true tool
//! Jacobian, and the plant ([`Plant`]: RK4 at T_s, reduced flexible joints,
//! friction) advances. The torque sensors then read the link-side torque of
//! the reduced model, `τ_s = τ_m + τ_f − (I + K_τ)⁻¹ B q̈` (2.40b, 2.42,
//! with q̈ the period's mean acceleration), plus bias and noise.

pub mod calibration;
pub mod fixtures;
pub mod pen;
pub mod rng;
pub mod sensors;
pub mod surface;

use nalgebra::{Rotation3, UnitQuaternion, Vector3, Vector6};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::control::{Robot, Sensors};
use crate::dynamics::FlexibleJoints;
use crate::model::{Jacobian, Joints, RobotModel};
use crate::plant::{Friction, Integrator, Plant, PlantConfig, PlantError};
use calibration::true_robot;
use pen::{Contact, PenConfig};
use rng::Rng;
use sensors::{JointSensorConfig, JointSensors, OpticalConfig, OpticalTracker};
use surface::Surface;

/// The simulated cell's settings (the job's `[execute.sim]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Seed of every random draw (errors and noise).
    #[serde(default = "d_seed")]
    pub seed: u64,
    /// How far the encoder-based pen tip is off the true one at the plan's
    /// first pose (kinematic calibration error), mm.
    #[serde(default = "d_calibration")]
    pub calibration_error_mm: f64,
    /// Relative spread of the true link inertias around the nominal ones.
    #[serde(default = "d_inertia")]
    pub inertia_error: f64,
    /// Where the true object is relative to its measured pose, base frame, mm.
    #[serde(default)]
    pub object_error_mm: [f64; 3],
    /// The true object's rotation relative to its measured pose (a rotation
    /// vector in the base frame, about the object's measured origin), degrees.
    #[serde(default)]
    pub object_error_deg: [f64; 3],
    /// The pen.
    #[serde(default)]
    pub pen: PenConfig,
    /// Encoders and torque sensors.
    #[serde(default)]
    pub sensors: JointSensorConfig,
    /// The optical tracker.
    #[serde(default)]
    pub optical: OpticalConfig,
    /// Joint friction of the true arm (Stürz et al. 2017) on or off.
    #[serde(default = "d_true")]
    pub friction: bool,
    /// Ink is left where the press force exceeds this, N.
    #[serde(default = "d_ink")]
    pub ink_threshold_n: f64,
}

fn d_seed() -> u64 {
    1
}
fn d_calibration() -> f64 {
    2.0
}
fn d_inertia() -> f64 {
    0.02
}
fn d_true() -> bool {
    true
}
fn d_ink() -> f64 {
    0.3
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            seed: d_seed(),
            calibration_error_mm: d_calibration(),
            inertia_error: d_inertia(),
            object_error_mm: [0.0; 3],
            object_error_deg: [0.0; 3],
            pen: PenConfig::default(),
            sensors: JointSensorConfig::default(),
            optical: OpticalConfig::default(),
            friction: true,
            ink_threshold_n: d_ink(),
        }
    }
}

/// The iiwa's drives in the reduced model (2.42): rotor inertias reflected
/// through the gears (≈ 160² · 1e-5 kg m² on the large axes) and a torque
/// loop gain of 4. robot.md has no published values; these are of the
/// right order, and the controllers know them as their nominal armature.
pub const IIWA_DRIVES: FlexibleJoints = FlexibleJoints {
    motor_inertia: [0.25, 0.25, 0.12, 0.12, 0.06, 0.03, 0.03],
    torque_gain: [4.0; 7],
};

/// The true state, for metrics only (controllers never see it).
#[derive(Clone, Copy, Debug)]
pub struct Truth {
    /// Time, s.
    pub time: f64,
    /// True joint angles, rad.
    pub q: Joints,
    /// True pen tip (extended) position, base frame, m.
    pub tip: Vector3<f64>,
    /// True tool orientation.
    pub orientation: UnitQuaternion<f64>,
    /// The contact, if the pen touches.
    pub contact: Option<Contact>,
}

/// The simulated cell.
pub struct SimCell {
    plant: Plant,
    encoder_offset: Joints,
    sensors: JointSensors,
    tracker: OpticalTracker,
    surface: Surface,
    pen: PenConfig,
    armature: Joints,
    tau_link: Joints,
    contact: Option<Contact>,
    contact_jacobian: Option<Jacobian>,
    tip: Vector3<f64>,
    orientation: UnitQuaternion<f64>,
}

impl SimCell {
    /// A cell at rest whose encoders read `q_measured`; the true robot is
    /// calibrated off by `config.calibration_error_mm` at `q_ref`. `surface`
    /// is the object at its *true* pose, base frame.
    pub fn new(
        nominal: &RobotModel,
        config: &SimConfig,
        surface: Surface,
        q_measured: Joints,
        q_ref: Joints,
    ) -> Result<Self, PlantError> {
        let mut rng = Rng::stream(config.seed, 0);
        let truth = true_robot(
            nominal,
            &q_ref,
            config.calibration_error_mm * 1e-3,
            config.inertia_error,
            &mut rng,
        );
        let q0 = q_measured + truth.encoder_offset;
        let plant_cfg = PlantConfig {
            period: 125e-6,
            flexible: IIWA_DRIVES,
            friction: if config.friction {
                Friction::sturz_2017()
            } else {
                Friction::NONE
            },
            // half the cost of the full RK4, within a few µrad of it
            // (see `Integrator`), which is what keeps the cell > 20× real time
            integrator: Integrator::Rk4FrozenInertia,
        };
        let tau_link = truth.model.gravity_torques(&q0);
        let plant = Plant::new(truth.model, plant_cfg, q0, Joints::zeros())?;
        let mut cell = Self {
            armature: IIWA_DRIVES.armature(),
            plant,
            encoder_offset: truth.encoder_offset,
            sensors: JointSensors::new(config.sensors, Rng::stream(config.seed, 1)),
            tracker: OpticalTracker::new(config.optical, Rng::stream(config.seed, 2)),
            surface,
            pen: config.pen,
            tau_link,
            contact: None,
            contact_jacobian: None,
            tip: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
        };
        cell.update_contact();
        cell.tracker.capture(0.0, &cell.tip, &cell.orientation);
        Ok(cell)
    }

    /// The true state now.
    pub fn truth(&self) -> Truth {
        Truth {
            time: self.plant.time(),
            q: self.plant.state().q,
            tip: self.tip,
            orientation: self.orientation,
            contact: self.contact,
        }
    }

    /// The true robot model.
    pub fn true_model(&self) -> &RobotModel {
        self.plant.model()
    }

    fn update_contact(&mut self) {
        let s = *self.plant.state();
        let model = self.plant.model();
        let pose = model.tool_pose(&s.q);
        self.tip = pose.translation;
        self.orientation =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(pose.rotation));
        let axis = pose.rotation.column(2).into_owned();
        // the tip's velocity (a Jacobian) only when the pen touches; the
        // Jacobian is kept for the next write's contact torques (same q)
        let mut jacobian = None;
        let velocity = || {
            let j = model.tool_jacobian(&s.q);
            let v = (j * s.qd).fixed_rows::<3>(0).into_owned();
            jacobian = Some(j);
            v
        };
        self.contact = pen::contact(&self.pen, &self.surface, &self.tip, &axis, velocity);
        self.contact_jacobian = jacobian;
    }
}

impl Robot for SimCell {
    fn period(&self) -> f64 {
        self.plant.config().period
    }

    fn read(&mut self) -> Sensors {
        let t = self.plant.time();
        let q = self.plant.state().q - self.encoder_offset;
        Sensors {
            time: t,
            q: self.sensors.encoders(&q),
            tau: self.sensors.torques(&self.tau_link),
            optical: self.tracker.deliver(t),
        }
    }

    fn write(&mut self, tau: &Joints) {
        let before = *self.plant.state();
        let tau_ext = match (&self.contact, &self.contact_jacobian) {
            (Some(c), Some(j)) => {
                let mut w = Vector6::zeros();
                w.fixed_rows_mut::<3>(0).copy_from(&c.wrench_force);
                w.fixed_rows_mut::<3>(3).copy_from(&c.wrench_moment);
                j.transpose() * w
            }
            _ => Joints::zeros(),
        };
        let friction = self.plant.config().friction.torque(&before.qd);
        self.plant.step(tau, &tau_ext);
        let h = self.plant.config().period;
        let qdd = (self.plant.state().qd - before.qd) / h;
        self.tau_link = tau + friction - self.armature.component_mul(&qdd);
        self.update_contact();
        let t = self.plant.time();
        self.tracker.capture(t, &self.tip, &self.orientation);
    }
}
