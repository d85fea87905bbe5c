//! The recorder: per tick, the executor's record and the cell's truth into
//! the metrics accumulators, the ink trace and the decimated log. The log
//! keeps what the telemetry (`telemetry.mcap`, the live view) draws beside
//! `joints.csv`: the pen's true, desired and estimated poses, the observer
//! residual and how much ink had been laid, so that the file and the live
//! view are built from the same rows.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use robodraw_runtime::control::executor::{Phase, StepRecord};
use robodraw_runtime::control::{ControlMode, Sensors};
use robodraw_runtime::sim::Truth;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::ExecuteSettings;
use crate::metrics::{AbsoluteError, ForceMetrics, Metrics, Rms, TrackingMetrics, judge_ink};

/// A pose in the base frame: position, m, and quaternion `(w, x, y, z)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LoggedPose {
    /// Position, m.
    pub p: [f64; 3],
    /// Orientation `(w, x, y, z)`.
    pub q: [f64; 4],
}

impl LoggedPose {
    fn new(p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Self {
        Self {
            p: [p.x, p.y, p.z],
            q: [q.w, q.i, q.j, q.k],
        }
    }
}

/// One row of the log (`joints.csv`, the telemetry).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LogRow {
    /// Run time, s.
    pub t: f64,
    /// Encoder angles, rad.
    pub q: [f64; 7],
    /// Torque-sensor readings, N m.
    pub tau_measured: [f64; 7],
    /// Commanded torques, N m.
    pub tau_commanded: [f64; 7],
    /// True press force, N.
    pub force_true: f64,
    /// Estimated press force, N.
    pub force_estimated: f64,
    /// Desired press force, N.
    pub force_desired: f64,
    /// Planned contact mode.
    pub mode: f64,
    /// Momentum-observer residual norm, N m.
    pub residual_nm: f64,
    /// The true pen tip, base frame.
    pub pen_true: LoggedPose,
    /// The desired pen tip (the held pose outside the drawing).
    pub pen_desired: LoggedPose,
    /// The pen position the controller used, base frame, m.
    pub pen_controlled: [f64; 3],
    /// The encoder-only pen position, base frame, m.
    pub pen_encoder: [f64; 3],
    /// The encoder position corrected by the optical offset, base frame, m.
    pub pen_optical: [f64; 3],
    /// Ink points laid so far (over all lines of the trace).
    pub ink_points: u32,
    /// Tracking error, planned − controlled pen position (base frame,
    /// without the pen-axis part force control owns), mm; 0 outside Draw.
    pub tracking_mm: [f64; 3],
    /// Orientation error of the controlled pose, degrees; 0 outside Draw.
    pub orientation_error_deg: f64,
    /// |true − encoder-based pen tip|, mm.
    pub abs_error_encoder_mm: f64,
    /// |true − optically corrected pen tip|, mm.
    pub abs_error_optical_mm: f64,
}

/// Ink points closer than this to the previous one are not kept, m.
const INK_STEP: f64 = 5e-5;
/// How long after a ramp a force still counts as a switching peak, s.
const SWITCH_AFTER: f64 = 0.3;

/// Accumulates a run.
pub struct Recorder {
    mode: ControlMode,
    target: f64,
    ink_threshold: f64,
    object_from_base: Isometry3<f64>,
    log_every: u64,
    ticks: u64,
    log: Vec<LogRow>,
    ink: Vec<Vec<Vector3<f64>>>,
    ink_points: u32,
    inking: bool,
    force_error: Rms,
    estimate_error: Rms,
    force_max: f64,
    switch_peak: f64,
    last_ramp: f64,
    tracking: Rms,
    orientation: Rms,
    abs_encoder: Rms,
    abs_optical: Rms,
}

impl Recorder {
    /// A recorder; `object_from_base` is the inverse of the *true* object
    /// pose. The log is sized for a run of `expected_s` seconds, so it is
    /// not copied as it grows (hundreds of rows a second, 600 bytes each).
    pub fn new(
        s: &ExecuteSettings,
        target: f64,
        period: f64,
        object_from_base: Isometry3<f64>,
        expected_s: f64,
    ) -> Self {
        let log_every = ((1.0 / (s.log_rate_hz * period)).round() as u64).max(1);
        let rows = (expected_s / (period * log_every as f64)).ceil() as usize + 1;
        Self {
            mode: s.mode,
            target,
            ink_threshold: s.sim.ink_threshold_n,
            object_from_base,
            log_every,
            ticks: 0,
            log: Vec::with_capacity(rows),
            ink: Vec::new(),
            ink_points: 0,
            inking: false,
            force_error: Rms::default(),
            estimate_error: Rms::default(),
            force_max: 0.0,
            switch_peak: 0.0,
            last_ramp: f64::NEG_INFINITY,
            tracking: Rms::default(),
            orientation: Rms::default(),
            abs_encoder: Rms::default(),
            abs_optical: Rms::default(),
        }
    }

    /// One tick; whether it was logged (the row is then [`Recorder::last_row`]).
    pub fn record(&mut self, s: &Sensors, step: &StepRecord, truth: &Truth) -> bool {
        let force = truth.contact.map_or(0.0, |c| c.force);
        let d = &step.desired;
        self.force_max = self.force_max.max(force);
        let drawing = step.phase == Phase::Draw;
        if drawing && d.mode > 0.0 && d.mode < 1.0 {
            self.last_ramp = s.time;
        }
        if drawing && s.time - self.last_ramp <= SWITCH_AFTER {
            self.switch_peak = self.switch_peak.max(force);
        }
        let steady = drawing && d.mode >= 1.0;
        if steady {
            self.force_error.add(force - d.press_force);
            self.estimate_error.add(step.press_force - force);
            self.abs_encoder
                .add((truth.tip - step.position_encoder).norm() * 1e3);
            self.abs_optical
                .add((truth.tip - step.position_optical).norm() * 1e3);
        }
        let tracking = drawing.then(|| {
            let mut e = d.position - step.position;
            if self.mode != ControlMode::Motion && d.mode > 0.0 {
                let axis = d.orientation * Vector3::z();
                e -= axis * axis.dot(&e);
            }
            e
        });
        if let Some(e) = tracking {
            self.tracking.add(e.norm() * 1e3);
            self.orientation.add(step.orientation_error.to_degrees());
        }
        self.ink(truth, force);
        let logged = self.ticks.is_multiple_of(self.log_every);
        self.ticks += 1;
        if !logged {
            return false;
        }
        let v = |p: &Vector3<f64>| [p.x, p.y, p.z];
        self.log.push(LogRow {
            t: s.time,
            q: s.q.into(),
            tau_measured: s.tau.into(),
            tau_commanded: step.tau.into(),
            force_true: force,
            force_estimated: step.press_force,
            force_desired: if drawing { d.press_force } else { 0.0 },
            mode: if drawing { d.mode } else { 0.0 },
            residual_nm: step.residual,
            pen_true: LoggedPose::new(&truth.tip, &truth.orientation),
            pen_desired: LoggedPose::new(&d.position, &d.orientation),
            pen_controlled: v(&step.position),
            pen_encoder: v(&step.position_encoder),
            pen_optical: v(&step.position_optical),
            ink_points: self.ink_points,
            tracking_mm: (tracking.unwrap_or_default() * 1e3).into(),
            orientation_error_deg: if drawing {
                step.orientation_error.to_degrees()
            } else {
                0.0
            },
            abs_error_encoder_mm: (truth.tip - step.position_encoder).norm() * 1e3,
            abs_error_optical_mm: (truth.tip - step.position_optical).norm() * 1e3,
        });
        true
    }

    /// The last log row.
    pub fn last_row(&self) -> Option<&LogRow> {
        self.log.last()
    }

    /// The ink trace so far (object frame, m).
    pub fn ink_so_far(&self) -> &[Vec<Vector3<f64>>] {
        &self.ink
    }

    fn ink(&mut self, truth: &Truth, force: f64) {
        let Some(c) = truth.contact.filter(|_| force > self.ink_threshold) else {
            self.inking = false;
            return;
        };
        let p = (self.object_from_base * Point3::from(c.point)).coords;
        if !self.inking {
            self.ink.push(vec![p]);
            self.ink_points += 1;
            self.inking = true;
            return;
        }
        let line = self.ink.last_mut().expect("inking has a line");
        if (line.last().expect("lines are not empty") - p).norm() >= INK_STEP {
            line.push(p);
            self.ink_points += 1;
        }
    }

    /// The metrics, the ink trace (object frame) and the log.
    pub fn finish(
        self,
        duration_s: f64,
        planned: &[Vec<Vector3<f64>>],
    ) -> (Metrics, Vec<Vec<Vector3<f64>>>, Vec<LogRow>) {
        let ink = judge_ink(planned, &self.ink);
        let metrics = Metrics {
            duration_s,
            ink,
            force: ForceMetrics {
                target_n: self.target,
                rms_error_n: self.force_error.rms(),
                max_error_n: self.force_error.max(),
                max_n: self.force_max,
                switch_peak_n: self.switch_peak,
                estimate_rms_error_n: self.estimate_error.rms(),
            },
            tracking: TrackingMetrics {
                position_rms_mm: self.tracking.rms(),
                position_max_mm: self.tracking.max(),
                orientation_rms_deg: self.orientation.rms(),
            },
            absolute_error_mm: AbsoluteError {
                encoder: self.abs_encoder.rms(),
                optical: self.abs_optical.rms(),
            },
        };
        (metrics, self.ink, self.log)
    }
}
