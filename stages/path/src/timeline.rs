//! The time-parameterised path and its evaluation, shared by [`TimedPath`]
//! (object frame) and [`Trajectory`] (robot base frame).
//!
//! Design: a flat list of time pieces, each tied to exactly one spline
//! piece, so evaluation is one search (binary, or O(1) with the
//! [`Sampler`] cursor) and then straight-line arithmetic: the time law
//! `u(τ)` (a quartic, Horner), the position and quaternion cubics at `u`
//! (Horner), the chain rule for the time derivatives, and the exact
//! derivatives of the quaternion normalisation. No allocation, no
//! trigonometry, one square root.
//!
//! [`TimedPath`]: crate::TimedPath
//! [`Trajectory`]: crate::Trajectory

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::cubic;
use crate::geom::{dot4, qconj, qmul};
use crate::spline::CurvePiece;

/// Time pieces and spline pieces of a whole path.
///
/// What is stored (the cache and the JSON export) is only `pieces`,
/// `curves`, `duration` and `force_target`: `start` and the search index are
/// derived, and are rebuilt when an artifact is read. They would otherwise
/// be 11 of the 78 bytes per time piece, duplicated in `timing` and
/// `transform`. `start` is the running sum of the durations, added in
/// order from 0 exactly as [`Timeline::new`] does, so the rebuilt times are
/// the same bits as the ones the stage computed.
#[derive(Clone, Debug, PartialEq, JsonSchema)]
pub struct Timeline {
    /// Start time of each time piece, s, strictly increasing from 0 (derived:
    /// the running sum of the durations).
    #[serde(skip)]
    pub start: Vec<f64>,
    /// Time pieces, parallel to `start`.
    pub pieces: Vec<TimePiece>,
    /// Spline pieces the time pieces refer to.
    pub curves: Vec<CurvePiece>,
    /// Total duration, s.
    pub duration: f64,
    /// Desired contact force at contact mode 1, N (`force.target_n`; the
    /// thesis uses −3 N: the force acts along the tool's −z).
    pub force_target: f64,
    /// Search index (derived from `start`): `bucket[b]` is the piece that
    /// holds time `b · bucket_width`. About one piece per bucket, so finding
    /// the piece of a random instant takes O(1) steps.
    #[serde(skip)]
    pub bucket: Vec<u32>,
    /// Width of a bucket, s (derived).
    #[serde(skip)]
    pub bucket_width: f64,
}

/// The stored fields of a [`Timeline`], in order (postcard encodes a struct
/// as its fields in order, so this is the artifact layout).
#[derive(Serialize)]
struct StoredRef<'a> {
    pieces: &'a [TimePiece],
    curves: &'a [CurvePiece],
    duration: f64,
    force_target: f64,
}

#[derive(Deserialize)]
struct Stored {
    pieces: Vec<TimePiece>,
    curves: Vec<CurvePiece>,
    duration: f64,
    force_target: f64,
}

impl Serialize for Timeline {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        StoredRef {
            pieces: &self.pieces,
            curves: &self.curves,
            duration: self.duration,
            force_target: self.force_target,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Timeline {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = Stored::deserialize(d)?;
        let t = Timeline::new(s.pieces, s.curves, s.force_target);
        // The stored total is the stage's running sum, the same as the
        // rebuilt one; a mismatch is a corrupt or hand-edited artifact.
        if t.duration.to_bits() != s.duration.to_bits() {
            return Err(serde::de::Error::custom(format!(
                "timeline: the pieces last {} s but the stored duration is {} s",
                t.duration, s.duration
            )));
        }
        Ok(t)
    }
}

/// A stretch of time on one spline piece.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TimePiece {
    /// Duration, s.
    pub duration: f64,
    /// Local spline parameter `u(τ) = Σ u[k] τ^k`, `τ` = time since the
    /// piece's start.
    pub u: [f64; 5],
    /// Index into [`Timeline::curves`].
    pub curve: u32,
    /// Contact mode at the start and the end of the piece; in between it
    /// follows the quintic smootherstep `10x³ − 15x⁴ + 6x⁵` of `x = τ /
    /// duration` (constant when both are equal).
    pub mode: [f64; 2],
}

/// The desired pen state at one instant. Units SI; vectors in the frame of
/// the path (object frame for a `TimedPath`, base frame for a `Trajectory`);
/// angular velocity and acceleration are spatial (expressed in that frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Pen tip position, m.
    pub position: [f64; 3],
    /// Tool orientation as a unit quaternion `(w, x, y, z)`; the tool z axis
    /// is the pen axis, pointing into the surface.
    pub orientation: [f64; 4],
    /// Linear velocity, m/s.
    pub velocity: [f64; 3],
    /// Angular velocity, rad/s, eq. (5.3): `ω = 2 vec(Q̇ ⊗ Q*)`.
    pub angular_velocity: [f64; 3],
    /// Linear acceleration, m/s².
    pub acceleration: [f64; 3],
    /// Angular acceleration, rad/s²: `2 vec(Q̈ ⊗ Q*)`.
    pub angular_acceleration: [f64; 3],
    /// Contact mode, 0 (no contact) … 1 (drawing), Fig 5.5.
    pub mode: f64,
    /// Desired contact force, N: `force_target × mode` (5.2.3).
    pub force: f64,
}

impl Timeline {
    /// Assembles a timeline from its pieces and builds the derived `start`
    /// times (the running sum of the durations from 0) and search index.
    pub fn new(pieces: Vec<TimePiece>, curves: Vec<CurvePiece>, force_target: f64) -> Self {
        let mut start = Vec::with_capacity(pieces.len());
        let mut duration = 0.0;
        for p in &pieces {
            start.push(duration);
            duration += p.duration;
        }
        let count = pieces.len().max(1);
        let bucket_width = if duration > 0.0 {
            duration / count as f64
        } else {
            1.0
        };
        // The last piece starting at or before each bucket's time (as
        // `partition_point − 1`), by one forward walk: the times increase.
        let mut i = 0;
        let bucket = (0..count)
            .map(|b| {
                let at = b as f64 * bucket_width;
                while i + 1 < start.len() && start[i + 1] <= at {
                    i += 1;
                }
                i as u32
            })
            .collect();
        Self {
            start,
            pieces,
            curves,
            duration,
            force_target,
            bucket,
            bucket_width,
        }
    }

    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Index of the piece that holds time `t` (clamped to the path).
    #[inline]
    pub fn piece_at(&self, t: f64) -> usize {
        // The bucket bounds the search to the few pieces that overlap it;
        // `as usize` saturates (negative and NaN give bucket 0).
        let b = ((t / self.bucket_width) as usize).min(self.bucket.len() - 1);
        let lo = self.bucket[b] as usize;
        if self.start[lo] > t && lo > 0 {
            // Rounding put `t` just before the bucket's first piece.
            return self.start.partition_point(|&s| s <= t).saturating_sub(1);
        }
        let hi = self
            .bucket
            .get(b + 1)
            .map_or(self.start.len(), |&h| h as usize + 1);
        lo + self.start[lo..hi]
            .partition_point(|&s| s <= t)
            .saturating_sub(1)
    }

    /// The desired state at time `t`; before 0 and after the end the path
    /// rests at its first and last pose.
    #[inline]
    pub fn sample(&self, t: f64) -> Sample {
        self.eval(self.piece_at(t), t)
    }

    /// A cursor for increasing times: O(1) per call when the steps are small.
    pub fn sampler(&self) -> Sampler<'_> {
        Sampler {
            timeline: self,
            index: 0,
        }
    }

    /// Evaluates piece `i` at time `t`.
    #[inline]
    pub fn eval(&self, i: usize, t: f64) -> Sample {
        let tp = &self.pieces[i];
        let tau = (t - self.start[i]).clamp(0.0, tp.duration);
        let c = &tp.u;
        let u = (((c[4] * tau + c[3]) * tau + c[2]) * tau + c[1]) * tau + c[0];
        let ud = ((4.0 * c[4] * tau + 3.0 * c[3]) * tau + 2.0 * c[2]) * tau + c[1];
        let udd = (12.0 * c[4] * tau + 6.0 * c[3]) * tau + 2.0 * c[2];
        let cp = &self.curves[tp.curve as usize];
        let u = u.clamp(0.0, cp.length);

        let mut s = Sample::default();
        for k in 0..3 {
            let (x, x1, x2) = cubic::eval(&cp.position[k], u);
            s.position[k] = x;
            s.velocity[k] = x1 * ud;
            s.acceleration[k] = x2 * ud * ud + x1 * udd;
        }
        let (mut r, mut rd, mut rdd) = ([0.0; 4], [0.0; 4], [0.0; 4]);
        for k in 0..4 {
            let (x, x1, x2) = cubic::eval(&cp.orientation[k], u);
            r[k] = x;
            rd[k] = x1 * ud;
            rdd[k] = x2 * ud * ud + x1 * udd;
        }
        let (q, qd, qdd) = normalise(r, rd, rdd);
        s.orientation = q;
        let w = qmul(qd, qconj(q));
        let a = qmul(qdd, qconj(q));
        s.angular_velocity = [2.0 * w[1], 2.0 * w[2], 2.0 * w[3]];
        s.angular_acceleration = [2.0 * a[1], 2.0 * a[2], 2.0 * a[3]];
        s.mode = if tp.mode[0] == tp.mode[1] {
            tp.mode[0]
        } else {
            let x = if tp.duration > 0.0 {
                tau / tp.duration
            } else {
                1.0
            };
            tp.mode[0] + (tp.mode[1] - tp.mode[0]) * smootherstep(x)
        };
        s.force = self.force_target * s.mode;
        s
    }
}

/// `q = r/|r|` and its first two time derivatives from those of `r`:
/// `ṅ = q·ṙ`, `q̇ = (ṙ − q ṅ)/n`, `n̈ = q̇·ṙ + q·r̈`, `q̈ = (r̈ − 2q̇ṅ − q n̈)/n`.
#[inline(always)]
fn normalise(r: [f64; 4], rd: [f64; 4], rdd: [f64; 4]) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let n = dot4(r, r).sqrt();
    let inv = 1.0 / n;
    let q = r.map(|v| v * inv);
    let nd = dot4(q, rd);
    let qd: [f64; 4] = std::array::from_fn(|k| (rd[k] - q[k] * nd) * inv);
    let ndd = dot4(qd, rd) + dot4(q, rdd);
    let qdd: [f64; 4] = std::array::from_fn(|k| (rdd[k] - 2.0 * qd[k] * nd - q[k] * ndd) * inv);
    (q, qd, qdd)
}

/// `10x³ − 15x⁴ + 6x⁵`: 0 → 1 with zero first and second derivative at both
/// ends, so the desired force switches without a jerk (Fig 5.5's ramps, made
/// C2).
#[inline]
pub fn smootherstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (x * (6.0 * x - 15.0) + 10.0)
}

/// Cursor over a [`Timeline`] for the 8 kHz loop: remembers the last piece
/// and walks forward from it.
pub struct Sampler<'a> {
    timeline: &'a Timeline,
    index: usize,
}

impl Sampler<'_> {
    /// The desired state at `t`. O(1) when `t` moved forward by less than a
    /// few pieces since the last call; otherwise a binary search.
    #[inline]
    pub fn sample(&mut self, t: f64) -> Sample {
        let start = &self.timeline.start;
        let mut i = self.index;
        if t < start[i] {
            i = self.timeline.piece_at(t);
        } else {
            let mut steps = 0;
            while i + 1 < start.len() && t >= start[i + 1] {
                i += 1;
                steps += 1;
                if steps == 8 {
                    i = self.timeline.piece_at(t);
                    break;
                }
            }
        }
        self.index = i;
        self.timeline.eval(i, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn still(p: [f64; 3]) -> CurvePiece {
        CurvePiece {
            length: 0.0,
            position: std::array::from_fn(|k| [p[k], 0.0, 0.0, 0.0]),
            orientation: std::array::from_fn(|k| [if k == 0 { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0]),
        }
    }

    fn timeline(durations: &[f64]) -> Timeline {
        let pieces = (0..durations.len())
            .map(|i| TimePiece {
                duration: durations[i],
                u: [0.0; 5],
                curve: 0,
                mode: [0.0, 0.0],
            })
            .collect();
        Timeline::new(pieces, vec![still([0.0; 3])], 1.0)
    }

    proptest! {
        #[test]
        fn bucket_search_equals_binary_search(
            durations in prop::collection::vec(1e-6f64..2.0, 1..200),
            xs in prop::collection::vec(-0.1f64..1.1, 50),
        ) {
            let tl = timeline(&durations);
            let plain = |t: f64| tl.start.partition_point(|&s| s <= t).saturating_sub(1);
            let mut probes: Vec<f64> = xs.iter().map(|x| x * tl.duration).collect();
            probes.extend(tl.start.iter().copied());
            probes.extend((0..tl.bucket.len()).map(|b| b as f64 * tl.bucket_width));
            probes.extend([0.0, tl.duration, -1.0, tl.duration + 1.0]);
            for t in probes {
                prop_assert_eq!(tl.piece_at(t), plain(t), "t = {}", t);
            }
        }
    }

    #[test]
    fn smootherstep_is_c2_at_the_ends() {
        // Near the ends it departs like 10 x³: slope and curvature vanish.
        let h = 1e-3;
        assert_eq!(smootherstep(0.0), 0.0);
        assert_eq!(smootherstep(1.0), 1.0);
        assert!((smootherstep(h) / (h * h * h) - 10.0).abs() < 0.1);
        assert!(((1.0 - smootherstep(1.0 - h)) / (h * h * h) - 10.0).abs() < 0.1);
        assert!((smootherstep(0.5) - 0.5).abs() < 1e-15);
    }
}
