//! Stage `transform` (thesis 3.4.1, eq. 3.38): the timed path from the
//! object frame `j` to the robot base frame `0`.
//!
//! Design: a rigid transform maps each polynomial exactly, so the
//! trajectory keeps the same pieces with transformed coefficients and no
//! resampling: positions `x' = R x + t` (the constant coefficient gets the
//! translation, every coefficient the rotation), quaternions
//! `Q' = Q_0j ⊗ Q` (left multiplication is linear in the components, and
//! keeps the norm, so the renormalised spline maps exactly too).

use nalgebra::Isometry3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::geom::{qmul, qrotate};
use crate::pose::Pose;
use crate::spline::CurvePiece;
use crate::timeline::{Sample, Sampler, Timeline};
use crate::timing::{TimedPath, TimedSegment, TimingReport};

/// Artifact of `transform`: the desired pen trajectory in the robot base
/// frame `0`, ready for the `check` stage and the 8 kHz runtime.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Trajectory {
    /// The pieces, in the base frame.
    pub timeline: Timeline,
    /// Segments with their times (same as the timed path's).
    pub segments: Vec<TimedSegment>,
    /// The object pose `T_0^j` that was applied.
    pub t_0_j: Pose,
    /// The timing figures (frame-independent).
    pub report: TimingReport,
}

/// Maps `path` into the base frame with `t_0_j` (eq. 3.38).
pub fn transform(path: &TimedPath, t_0_j: &Isometry3<f64>) -> Trajectory {
    let pose = Pose::from_isometry(t_0_j);
    let curves = path
        .timeline
        .curves
        .iter()
        .map(|c| map_piece(c, &pose))
        .collect();
    Trajectory {
        timeline: Timeline {
            curves,
            ..path.timeline.clone()
        },
        segments: path.segments.clone(),
        t_0_j: pose,
        report: path.report.clone(),
    }
}

fn map_piece(c: &CurvePiece, pose: &Pose) -> CurvePiece {
    let q = pose.orientation;
    // Coefficient vectors per power of u, mapped, then back to per component.
    let pos: [[f64; 3]; 4] = std::array::from_fn(|k| {
        let v = qrotate(q, [c.position[0][k], c.position[1][k], c.position[2][k]]);
        if k == 0 {
            std::array::from_fn(|i| v[i] + pose.position[i])
        } else {
            v
        }
    });
    let rot: [[f64; 4]; 4] = std::array::from_fn(|k| {
        qmul(
            q,
            [
                c.orientation[0][k],
                c.orientation[1][k],
                c.orientation[2][k],
                c.orientation[3][k],
            ],
        )
    });
    CurvePiece {
        length: c.length,
        position: std::array::from_fn(|i| std::array::from_fn(|k| pos[k][i])),
        orientation: std::array::from_fn(|i| std::array::from_fn(|k| rot[k][i])),
    }
}

impl Trajectory {
    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.timeline.duration
    }

    /// The desired state at `t` (base frame); binary search for the piece.
    #[inline]
    pub fn sample(&self, t: f64) -> Sample {
        self.timeline.sample(t)
    }

    /// Cursor for increasing `t`, O(1) per step.
    pub fn sampler(&self) -> Sampler<'_> {
        self.timeline.sampler()
    }
}
