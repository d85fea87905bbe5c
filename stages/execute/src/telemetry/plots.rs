//! The plot channels: small JSON messages whose fields the Foxglove Plot
//! panel picks by path (`/force.true_n`, `/joints.q_rad[3]`).

use nalgebra::{UnitQuaternion, Vector3};
use robodraw_runtime::control::ControlMode;
use schemars::JsonSchema;
use serde::Serialize;

use super::Encoding;
use crate::LogRow;

/// `/joints`.
#[derive(Serialize, JsonSchema)]
pub struct JointsPlot {
    /// Encoder angles, rad.
    pub q_rad: [f64; 7],
    /// Commanded torques, N m.
    pub tau_commanded_nm: [f64; 7],
    /// Torque-sensor readings, N m.
    pub tau_measured_nm: [f64; 7],
}

/// `/force`.
#[derive(Serialize, JsonSchema)]
pub struct ForcePlot {
    /// Desired press force, N (0 off the drawing).
    pub desired_n: f64,
    /// True press force (the pen spring), N.
    pub true_n: f64,
    /// The momentum observer's estimate, N.
    pub estimated_n: f64,
    /// True − desired, N.
    pub error_n: f64,
    /// Estimated − true, N.
    pub estimate_error_n: f64,
}

/// `/tracking`.
#[derive(Serialize, JsonSchema)]
pub struct TrackingPlot {
    /// Desired − controlled pen position, base frame, mm.
    pub error_mm: [f64; 3],
    /// The tracking error as the metrics count it (in contact with force
    /// control: across the pen axis only), mm.
    pub tracking_mm: f64,
    /// |true − encoder-only pen position|, mm.
    pub absolute_encoder_mm: f64,
    /// |true − optically corrected pen position|, mm.
    pub absolute_optical_mm: f64,
}

/// `/contact`.
#[derive(Serialize, JsonSchema)]
pub struct ContactPlot {
    /// Planned contact mode, 0 (free) … 1 (pressing), Fig 5.5.
    pub mode: f64,
    /// Whether the pen touches (true force > 0).
    pub in_contact: bool,
    /// Momentum-observer residual norm, N m (4.23).
    pub residual_nm: f64,
}

pub(super) fn encoding<T: JsonSchema>(name: &'static str) -> Encoding {
    let schema = serde_json::to_vec(&schemars::schema_for!(T)).expect("schemas serialise");
    Encoding::Json { name, schema }
}

fn bytes(v: &impl Serialize) -> Vec<u8> {
    serde_json::to_vec(v).expect("plot messages serialise")
}

pub(super) fn joints(r: &LogRow) -> Vec<u8> {
    bytes(&JointsPlot {
        q_rad: r.q,
        tau_commanded_nm: r.tau_commanded,
        tau_measured_nm: r.tau_measured,
    })
}

pub(super) fn force(r: &LogRow) -> Vec<u8> {
    bytes(&ForcePlot {
        desired_n: r.force_desired,
        true_n: r.force_true,
        estimated_n: r.force_estimated,
        error_n: r.force_true - r.force_desired,
        estimate_error_n: r.force_estimated - r.force_true,
    })
}

pub(super) fn tracking(r: &LogRow, mode: ControlMode) -> Vec<u8> {
    let desired = Vector3::from(r.pen_desired.p);
    let controlled = Vector3::from(r.pen_controlled);
    let truth = Vector3::from(r.pen_true.p);
    let e = desired - controlled;
    // As the recorder's tracking metric: with force control in contact the
    // depth along the pen axis is the force loop's, not a tracking error.
    let mut across = e;
    if mode != ControlMode::Motion && r.mode > 0.0 {
        let [w, x, y, z] = r.pen_desired.q;
        let q = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z));
        let axis = q * Vector3::z();
        across -= axis * axis.dot(&e);
    }
    bytes(&TrackingPlot {
        error_mm: (e * 1e3).into(),
        tracking_mm: across.norm() * 1e3,
        absolute_encoder_mm: (truth - Vector3::from(r.pen_encoder)).norm() * 1e3,
        absolute_optical_mm: (truth - Vector3::from(r.pen_optical)).norm() * 1e3,
    })
}

pub(super) fn contact(r: &LogRow) -> Vec<u8> {
    bytes(&ContactPlot {
        mode: r.mode,
        in_contact: r.force_true > 0.0,
        residual_nm: r.residual_nm,
    })
}
