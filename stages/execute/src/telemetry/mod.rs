//! Telemetry: the recording of a run as Foxglove messages, for the
//! `telemetry.mcap` export and the live view (the engine publishes them; this
//! module only builds them).
//!
//! Design:
//! - One [`Telemetry`] builder per run. [`Telemetry::start`] gives the
//!   scene that does not move (the object mesh at its true pose, the planned
//!   path at the measured pose); [`Telemetry::row`] gives, per log row, the
//!   frame tree, the plot channels and the ink laid since the last row;
//!   [`Telemetry::fault`] a `foxglove.Log`. The export feeds it the
//!   recording, the live view the rows as they are logged: both give the
//!   same messages.
//! - Log time is simulation time (ns from 0), so Foxglove's timeline is the
//!   drawing's.
//! - The well-known schemas (`foxglove.FrameTransforms`, `foxglove.SceneUpdate`,
//!   `foxglove.Log`) for what Foxglove draws; JSON with a JSON Schema for the
//!   plot channels, whose field names the Plot panel completes.
//! - The frame tree: `world` (the robot base) → `iiwa_link_1` … `iiwa_link_7`
//!   (the nominal model at the encoder angles) → `pen`; `pen_true`,
//!   `pen_desired`, `pen_estimate` (the controller's fused position) and
//!   `object_true`, `object_measured` hang off `world`.

mod frames;
mod plots;
mod scene;

use foxglove::messages::{FrameTransforms, Log, SceneUpdate, Timestamp, log::Level};
use nalgebra::Vector3;
use robodraw_mesh::Mesh;
use robodraw_runtime::RobotModel;
use robodraw_runtime::control::ControlMode;

use crate::{Execution, FaultRecord, LogRow, RunStart};

pub use plots::{ContactPlot, ForcePlot, JointsPlot, TrackingPlot};

/// The channels, in the order they are advertised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Topic {
    /// `foxglove.FrameTransforms`: every link, the pen, the object.
    Tf,
    /// `foxglove.SceneUpdate`: the object mesh, once.
    Object,
    /// `foxglove.SceneUpdate`: the planned pen-down path, once.
    Plan,
    /// `foxglove.SceneUpdate`: the ink laid since the previous row.
    Ink,
    /// JSON [`JointsPlot`]: q, τ commanded and measured.
    Joints,
    /// JSON [`ForcePlot`]: desired, true, estimated force.
    Force,
    /// JSON [`TrackingPlot`]: tracking and absolute errors.
    Tracking,
    /// JSON [`ContactPlot`]: contact mode, observer residual.
    Contact,
    /// `foxglove.Log`: one per fault.
    Faults,
}

/// How a topic's messages are encoded.
pub enum Encoding {
    /// A Foxglove well-known schema (protobuf).
    WellKnown,
    /// JSON with this schema name and JSON Schema.
    Json {
        /// Schema name.
        name: &'static str,
        /// The JSON Schema, as JSON text.
        schema: Vec<u8>,
    },
}

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 9] = [
        Topic::Tf,
        Topic::Object,
        Topic::Plan,
        Topic::Ink,
        Topic::Joints,
        Topic::Force,
        Topic::Tracking,
        Topic::Contact,
        Topic::Faults,
    ];

    /// The topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Tf => "/tf",
            Topic::Object => "/scene/object",
            Topic::Plan => "/scene/plan",
            Topic::Ink => "/scene/ink",
            Topic::Joints => "/joints",
            Topic::Force => "/force",
            Topic::Tracking => "/tracking",
            Topic::Contact => "/contact",
            Topic::Faults => "/faults",
        }
    }

    /// The encoding and, for JSON topics, the schema.
    pub fn encoding(self) -> Encoding {
        match self {
            Topic::Joints => plots::encoding::<JointsPlot>("robodraw.Joints"),
            Topic::Force => plots::encoding::<ForcePlot>("robodraw.Force"),
            Topic::Tracking => plots::encoding::<TrackingPlot>("robodraw.Tracking"),
            Topic::Contact => plots::encoding::<ContactPlot>("robodraw.Contact"),
            _ => Encoding::WellKnown,
        }
    }
}

/// A message's body.
pub enum Body {
    /// On [`Topic::Tf`].
    Transforms(FrameTransforms),
    /// On [`Topic::Object`], [`Topic::Plan`] or [`Topic::Ink`].
    Scene(SceneUpdate),
    /// On [`Topic::Faults`].
    Log(Log),
    /// JSON bytes, on a plot topic.
    Json(Vec<u8>),
}

/// One message: where, when (simulation time, ns) and what.
pub struct Message {
    /// The channel.
    pub topic: Topic,
    /// Log time: simulation time, ns.
    pub log_time_ns: u64,
    /// The payload.
    pub body: Body,
}

/// Simulation time in ns (negative and non-finite times clamp to 0).
pub fn nanos(t_s: f64) -> u64 {
    if t_s.is_finite() && t_s > 0.0 {
        (t_s * 1e9).round() as u64
    } else {
        0
    }
}

fn stamp(t_s: f64) -> Timestamp {
    Timestamp::saturating_from_epoch_secs_f64(t_s.max(0.0))
}

/// Builds the messages of one run.
pub struct Telemetry {
    model: RobotModel,
    mode: ControlMode,
    object_measured: nalgebra::Isometry3<f64>,
    object_true: nalgebra::Isometry3<f64>,
    ink: scene::InkCursor,
}

impl Telemetry {
    /// A builder for the run `start` describes, with the scene messages.
    pub fn start(start: &RunStart<'_>) -> (Self, Vec<Message>) {
        let messages = vec![
            Message {
                topic: Topic::Object,
                log_time_ns: 0,
                body: Body::Scene(scene::object(start.mesh)),
            },
            Message {
                topic: Topic::Plan,
                log_time_ns: 0,
                body: Body::Scene(scene::plan(start.planned)),
            },
        ];
        let t = Self {
            model: start.model.clone(),
            mode: start.mode,
            object_measured: start.object_measured,
            object_true: start.object_true,
            ink: scene::InkCursor::default(),
        };
        (t, messages)
    }

    /// The messages of one log row; `ink` is the trace so far (object frame).
    pub fn row<P: Copy + Into<[f64; 3]>>(&mut self, row: &LogRow, ink: &[Vec<P>]) -> Vec<Message> {
        let at = nanos(row.t);
        let json = |topic, bytes| Message {
            topic,
            log_time_ns: at,
            body: Body::Json(bytes),
        };
        let mut out = vec![
            Message {
                topic: Topic::Tf,
                log_time_ns: at,
                body: Body::Transforms(frames::transforms(
                    &self.model,
                    row,
                    &self.object_measured,
                    &self.object_true,
                )),
            },
            json(Topic::Joints, plots::joints(row)),
            json(Topic::Force, plots::force(row)),
            json(Topic::Tracking, plots::tracking(row, self.mode)),
            json(Topic::Contact, plots::contact(row)),
        ];
        if let Some(update) = self.ink.advance(ink, row.ink_points, row.t) {
            out.push(Message {
                topic: Topic::Ink,
                log_time_ns: at,
                body: Body::Scene(update),
            });
        }
        out
    }

    /// The ink laid after the last row, at `t_s` (the end of the run).
    pub fn finish<P: Copy + Into<[f64; 3]>>(
        &mut self,
        ink: &[Vec<P>],
        t_s: f64,
    ) -> Option<Message> {
        let total = ink.iter().map(Vec::len).sum::<usize>();
        let total = u32::try_from(total).unwrap_or(u32::MAX);
        self.ink.advance(ink, total, t_s).map(|u| Message {
            topic: Topic::Ink,
            log_time_ns: nanos(t_s),
            body: Body::Scene(u),
        })
    }

    /// A `foxglove.Log` for a fault: an error when it stopped the run, a
    /// warning when the drawing went on (the optical tracker lost).
    pub fn fault(fault: &FaultRecord) -> Message {
        let level = if fault.kind == "optical_lost" {
            Level::Warning
        } else {
            Level::Error
        };
        Message {
            topic: Topic::Faults,
            log_time_ns: nanos(fault.t_s),
            body: Body::Log(Log {
                timestamp: Some(stamp(fault.t_s)),
                level: level as i32,
                message: fault.message.clone(),
                name: format!("execute/{}", fault.kind),
                file: String::new(),
                line: 0,
            }),
        }
    }
}

/// Every message of a recorded run, in time order (the scene first, each
/// fault before the row at or after its time, the last ink at the end).
pub fn messages(
    exec: &Execution,
    mesh: &Mesh,
    model: &RobotModel,
    poses: ObjectPoses,
) -> Vec<Message> {
    let planned: Vec<Vec<Vector3<f64>>> = exec
        .planned
        .iter()
        .map(|l| l.iter().map(|p| Vector3::from(*p)).collect())
        .collect();
    let (mut t, mut out) = Telemetry::start(&RunStart {
        mode: exec.mode,
        planned: &planned,
        object_measured: poses.measured,
        object_true: poses.truth,
        mesh,
        model,
        expected_s: exec.metrics.duration_s,
    });
    let mut faults = exec.faults.iter().peekable();
    for row in &exec.log {
        while let Some(f) = faults.next_if(|f| f.t_s <= row.t) {
            out.push(Telemetry::fault(f));
        }
        out.extend(t.row(row, &exec.ink));
    }
    let end = exec.metrics.duration_s;
    out.extend(faults.map(Telemetry::fault));
    out.extend(t.finish(&exec.ink, end));
    out
}

/// Where the object is, measured and true (`T_0^j`).
#[derive(Clone, Copy, Debug)]
pub struct ObjectPoses {
    /// As measured (the plan's pose).
    pub measured: nalgebra::Isometry3<f64>,
    /// As it is in the cell.
    pub truth: nalgebra::Isometry3<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::LoggedPose;
    use nalgebra::Isometry3;

    fn row(t: f64, ink_points: u32) -> LogRow {
        let pose = LoggedPose {
            p: [0.6, 0.0, 0.3],
            q: [1.0, 0.0, 0.0, 0.0],
        };
        LogRow {
            t,
            q: [0.1, 0.5, 0.0, -1.2, 0.0, 1.0, 0.0],
            tau_measured: [1.0; 7],
            tau_commanded: [2.0; 7],
            force_true: 3.9,
            force_estimated: 4.1,
            force_desired: 4.0,
            mode: 1.0,
            residual_nm: 0.7,
            pen_true: pose,
            pen_desired: pose,
            pen_controlled: [0.6, 0.0, 0.301],
            pen_encoder: [0.6, 0.002, 0.3],
            pen_optical: [0.6, 0.0, 0.3],
            ink_points,
            ..LogRow::default()
        }
    }

    fn builder() -> Telemetry {
        let mesh = Mesh::default();
        let model = RobotModel::iiwa14();
        let start = RunStart {
            mode: ControlMode::HybridOptical,
            planned: &[],
            object_measured: Isometry3::identity(),
            object_true: Isometry3::identity(),
            mesh: &mesh,
            model: &model,
            expected_s: 0.0,
        };
        let (t, scene) = Telemetry::start(&start);
        let topics: Vec<Topic> = scene.iter().map(|m| m.topic).collect();
        assert_eq!(topics, [Topic::Object, Topic::Plan]);
        t
    }

    #[test]
    fn a_row_is_the_frame_tree_and_the_plots_at_its_simulation_time() {
        let mut t = builder();
        let ink = vec![vec![[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0]]];
        let msgs = t.row(&row(1.25, 2), &ink);
        let topics: Vec<Topic> = msgs.iter().map(|m| m.topic).collect();
        assert_eq!(
            topics,
            [
                Topic::Tf,
                Topic::Joints,
                Topic::Force,
                Topic::Tracking,
                Topic::Contact,
                Topic::Ink
            ]
        );
        assert!(msgs.iter().all(|m| m.log_time_ns == 1_250_000_000));
        let Body::Transforms(tf) = &msgs[0].body else {
            panic!("/tf is FrameTransforms")
        };
        // 7 links, the pen, 3 pen poses, 2 object poses.
        assert_eq!(tf.transforms.len(), 13);
        let Body::Json(force) = &msgs[2].body else {
            panic!("/force is JSON")
        };
        let f: serde_json::Value = serde_json::from_slice(force).unwrap();
        assert!((f["error_n"].as_f64().unwrap() + 0.1).abs() < 1e-12, "{f}");
        let Body::Json(tracking) = &msgs[3].body else {
            panic!("/tracking is JSON")
        };
        let tr: serde_json::Value = serde_json::from_slice(tracking).unwrap();
        // 1 mm along the pen axis is the force loop's, not tracking error.
        assert!(tr["tracking_mm"].as_f64().unwrap() < 1e-9, "{tr}");
        assert!(
            (tr["absolute_encoder_mm"].as_f64().unwrap() - 2.0).abs() < 1e-9,
            "{tr}"
        );
        // Nothing new laid: no ink message.
        assert_eq!(t.row(&row(1.26, 2), &ink).len(), 5);
    }

    #[test]
    fn a_fault_that_stopped_the_run_is_an_error_and_a_lost_tracker_a_warning() {
        let f = |kind: &str| FaultRecord {
            t_s: 2.5,
            kind: kind.into(),
            message: "at t = 2.500 s: …".into(),
        };
        let Body::Log(stop) = Telemetry::fault(&f("no_contact")).body else {
            panic!("a Log")
        };
        let Body::Log(warn) = Telemetry::fault(&f("optical_lost")).body else {
            panic!("a Log")
        };
        assert_eq!(
            (stop.level, warn.level),
            (Level::Error as i32, Level::Warning as i32)
        );
        assert_eq!(Telemetry::fault(&f("x")).log_time_ns, 2_500_000_000);
    }
}
