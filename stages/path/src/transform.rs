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

use crate::geom::qmul;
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
    let r = t_0_j.rotation.to_rotation_matrix();
    let r: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)]));
    let curves = path
        .timeline
        .curves
        .iter()
        .map(|c| map_piece(c, &r, &pose))
        .collect();
    let tl = &path.timeline;
    Trajectory {
        timeline: Timeline {
            start: tl.start.clone(),
            pieces: tl.pieces.clone(),
            curves,
            duration: tl.duration,
            force_target: tl.force_target,
            bucket: tl.bucket.clone(),
            bucket_width: tl.bucket_width,
        },
        segments: path.segments.clone(),
        t_0_j: pose,
        report: path.report.clone(),
    }
}

/// Maps one piece: every position coefficient by the rotation matrix `r`
/// (the constant one also shifted), every quaternion coefficient by `Q_0j ⊗`.
fn map_piece(c: &CurvePiece, r: &[[f64; 3]; 3], pose: &Pose) -> CurvePiece {
    let q = pose.orientation;
    let position = std::array::from_fn(|i| {
        std::array::from_fn(|k| {
            let shift = if k == 0 { pose.position[i] } else { 0.0 };
            r[i][0] * c.position[0][k]
                + r[i][1] * c.position[1][k]
                + r[i][2] * c.position[2][k]
                + shift
        })
    });
    let rotated: [[f64; 4]; 4] = std::array::from_fn(|k| {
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
    let orientation = std::array::from_fn(|i| std::array::from_fn(|k| rotated[k][i]));
    CurvePiece {
        length: c.length,
        position,
        orientation,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{self, Body};
    use crate::geom::{dist, dot4};
    use crate::{SplineConfig, TimingConfig, spline, timing};
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn path() -> TimedPath {
        let body = Body::Sphere(0.05);
        let strokes = body.wrap(&fixtures::pattern(3, 30));
        let curves = spline(&strokes, &body.mesh(0.0, 24), &SplineConfig::default()).unwrap();
        timing(&curves, &TimingConfig::default()).unwrap()
    }

    fn times(p: &TimedPath) -> impl Iterator<Item = f64> + '_ {
        (0..=500).map(move |k| p.duration() * k as f64 / 500.0)
    }

    #[test]
    fn round_trip_is_the_identity() {
        let p = path();
        let t = Isometry3::from_parts(
            Translation3::new(0.6, -0.1, 0.25),
            UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0),
        );
        let there = transform(&p, &t);
        let back = transform(
            &TimedPath {
                timeline: there.timeline.clone(),
                ..p.clone()
            },
            &t.inverse(),
        );
        for t in times(&p) {
            let (a, b) = (p.sample(t), back.sample(t));
            assert!(dist(a.position, b.position) < 1e-12);
            assert!(dist(a.velocity, b.velocity) < 1e-12);
            assert!(dist(a.acceleration, b.acceleration) < 1e-10);
            assert!(dist(a.angular_velocity, b.angular_velocity) < 1e-10);
            assert!(dot4(a.orientation, b.orientation) > 1.0 - 1e-12);
            assert_eq!(a.mode, b.mode);
        }
    }

    #[test]
    fn hand_computed_quarter_turn() {
        // T_0^j: 90° about z, then shift by (0.5, 0, 0.2). A point (x, y, z)
        // goes to (0.5 − y, x, z + 0.2); vectors (a, b, c) to (−b, a, c);
        // orientations are premultiplied by (cos 45°, 0, 0, sin 45°).
        let p = path();
        let t = Isometry3::from_parts(
            Translation3::new(0.5, 0.0, 0.2),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
        );
        let traj = transform(&p, &t);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for t in times(&p) {
            let (a, b) = (p.sample(t), traj.sample(t));
            let [x, y, z] = a.position;
            assert!(dist(b.position, [0.5 - y, x, z + 0.2]) < 1e-12);
            let [vx, vy, vz] = a.velocity;
            assert!(dist(b.velocity, [-vy, vx, vz]) < 1e-12);
            let [wx, wy, wz] = a.angular_velocity;
            assert!(dist(b.angular_velocity, [-wy, wx, wz]) < 1e-10);
            let q = crate::geom::qmul([h, 0.0, 0.0, h], a.orientation);
            assert!(dot4(q, b.orientation) > 1.0 - 1e-12);
            assert_eq!(a.force, b.force);
        }
        assert_eq!(traj.duration(), p.duration());
        let mut s = traj.sampler();
        assert_eq!(s.sample(1.0), traj.sample(1.0));
    }
}
