//! A trajectory re-timed: the same path, rests and contact ramps, with a
//! new time law on every motion (issue 13's `timing.method =
//! "time_optimal"`, whose laws the `check` stage computes in joint space).
//!
//! Design:
//! - A **motion** is the stretch of one segment between its rests: a
//!   drawing segment's pieces between its two contact ramps, a transition's
//!   (approach's, retreat's) pieces entirely. Its path parameter `s` is the
//!   running sum of the segment's spline parameters (`knots`), so a law
//!   `s(t)` says where on which spline piece the pen is.
//! - A **motion law** ([`MotionLaw`]) is `s(t)` as cubic pieces from the
//!   motion's `s_start` at rest to its `s_end` at rest. [`retime`] replaces
//!   each motion's time pieces by the law's, split at the spline knots so
//!   that every time piece again lies on one spline piece
//!   ([`crate::timeline`]); the contact ramps are copied as they are. The
//!   rests stay rests, so the force still ramps with the pen at rest.
//! - The timing figures of the re-timed trajectory are measured on it, not
//!   bounded (see [`RetimeReport`]).

use std::ops::Range;

use crate::PathError;
use crate::cubic;
use crate::geom::norm;
use crate::timeline::{TimePiece, Timeline};
use crate::timing::{TimedSegment, TimingReport, angular_rate, shift, solve};
use crate::transform::Trajectory;

/// One motion of a trajectory (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// Index of its segment.
    pub segment: usize,
    /// Whether the pen draws (contact mode 1) during it.
    pub draw: bool,
    /// Its time pieces.
    pub pieces: Range<usize>,
    /// The curve pieces of its segment.
    pub curves: Range<usize>,
    /// `s` at the start of each of those curve pieces, and at the end of
    /// the last (`curves.len() + 1` values).
    pub knots: Vec<f64>,
    /// `s` where the motion starts and ends.
    pub s: [f64; 2],
    /// Its start and end time in the trajectory it was found in, s.
    pub t: [f64; 2],
}

/// How fast the pen moves per unit of path parameter at one place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    /// `dp/ds` of the tip position.
    pub dp: [f64; 3],
    /// `d²p/ds²`.
    pub ddp: [f64; 3],
    /// `‖dp/ds‖`.
    pub speed: f64,
    /// `‖dω/ds‖`, the tool's angular rate per unit of `s`.
    pub angular: f64,
}

/// The motions of `traj`, in time order.
pub fn motions(traj: &Trajectory) -> Vec<Motion> {
    let tl = &traj.timeline;
    let mut out = Vec::new();
    for (si, seg) in traj.segments.iter().enumerate() {
        let all = seg.first_piece as usize..(seg.first_piece + seg.piece_count) as usize;
        let moving: Vec<usize> = all.clone().filter(|&i| moves(&tl.pieces[i])).collect();
        let (Some(&first), Some(&last)) = (moving.first(), moving.last()) else {
            continue;
        };
        let c0 = all.clone().map(|i| tl.pieces[i].curve).min().unwrap_or(0) as usize;
        let c1 = all.map(|i| tl.pieces[i].curve).max().unwrap_or(0) as usize + 1;
        let mut knots = Vec::with_capacity(c1 - c0 + 1);
        knots.push(0.0);
        for c in &tl.curves[c0..c1] {
            knots.push(knots[knots.len() - 1] + c.length);
        }
        let (p0, p1) = (&tl.pieces[first], &tl.pieces[last]);
        let s0 = knots[p0.curve as usize - c0] + p0.u[0];
        let s1 = (knots[p1.curve as usize - c0] + poly(&p1.u, p1.duration)).min(knots[c1 - c0]);
        out.push(Motion {
            segment: si,
            draw: seg.kind.is_draw(),
            pieces: first..last + 1,
            curves: c0..c1,
            knots,
            s: [s0, s1],
            t: [tl.start[first], tl.start[last] + p1.duration],
        });
    }
    out
}

/// Whether a time piece moves the pen (a rest has a constant `u`).
fn moves(p: &TimePiece) -> bool {
    p.u[1..].iter().any(|&c| c != 0.0)
}

fn poly(c: &[f64; 5], x: f64) -> f64 {
    (((c[4] * x + c[3]) * x + c[2]) * x + c[1]) * x + c[0]
}

impl Motion {
    /// The path parameter of the trajectory's own law at time `t` (clamped
    /// to the motion).
    pub fn s_at(&self, tl: &Timeline, t: f64) -> f64 {
        let t = t.clamp(self.t[0], self.t[1]);
        let i = tl.piece_at(t).clamp(self.pieces.start, self.pieces.end - 1);
        let p = &tl.pieces[i];
        let tau = (t - tl.start[i]).clamp(0.0, p.duration);
        let c = p.curve as usize - self.curves.start;
        (self.knots[c] + poly(&p.u, tau).clamp(0.0, tl.curves[p.curve as usize].length))
            .clamp(self.s[0], self.s[1])
    }

    /// The curve piece (index into the timeline's curves) and its local
    /// parameter at `s`.
    pub fn locate(&self, s: f64) -> (usize, f64) {
        let n = self.curves.len();
        let k = self.knots[1..n].partition_point(|&knot| knot <= s);
        (self.curves.start + k, (s - self.knots[k]).max(0.0))
    }

    /// [`Rates`] at `s`.
    pub fn rates(&self, tl: &Timeline, s: f64) -> Rates {
        let (c, u) = self.locate(s);
        let cp = &tl.curves[c];
        let u = u.min(cp.length);
        let (mut dp, mut ddp) = ([0.0; 3], [0.0; 3]);
        for k in 0..3 {
            let (_, d1, d2) = cubic::eval(&cp.position[k], u);
            dp[k] = d1;
            ddp[k] = d2;
        }
        Rates {
            dp,
            ddp,
            speed: norm(dp),
            angular: angular_rate(cp, u),
        }
    }
}

/// A motion's new time law: `s(τ) = Σ s[k] τ^k` per piece (at most
/// quartic, like the smooth law's), `τ` since the piece's start, from the
/// motion's `s_start` at rest to its `s_end` at rest, non-decreasing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotionLaw {
    /// `(duration, coefficients)` per piece, in time order.
    pub pieces: Vec<(f64, [f64; 5])>,
}

impl MotionLaw {
    /// The law the trajectory already has on motion `m`.
    pub fn of(m: &Motion, tl: &Timeline) -> Self {
        let pieces = tl.pieces[m.pieces.clone()]
            .iter()
            .map(|p| {
                let mut u = p.u;
                u[0] += m.knots[p.curve as usize - m.curves.start];
                (p.duration, u)
            })
            .collect();
        MotionLaw { pieces }
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.pieces.iter().map(|p| p.0).sum()
    }
}

/// What the re-timed trajectory's figures mean.
///
/// The smooth law's [`TimingReport`] holds bounds from its zones; a
/// re-timed trajectory's speeds and accelerations are sampled at the ends
/// and the middle of every time piece (the `check` judges the limits that
/// matter in joint space, at its own samples).
pub type RetimeReport = TimingReport;

/// `traj` with the time pieces of its `i`-th motion replaced by `laws[i]`
/// (one law per motion of [`motions`], in order).
pub fn retime(traj: &Trajectory, laws: &[MotionLaw]) -> Result<Trajectory, PathError> {
    let all = motions(traj);
    if all.len() != laws.len() {
        return Err(PathError::Retime {
            reason: format!("{} laws for {} motions", laws.len(), all.len()),
        });
    }
    let tl = &traj.timeline;
    let mut out = Builder::default();
    let mut next = all.iter().zip(laws).peekable();
    for seg in &traj.segments {
        let first = out.pieces.len();
        let t_start = out.t;
        let range = seg.first_piece as usize..(seg.first_piece + seg.piece_count) as usize;
        let mut i = range.start;
        while i < range.end {
            match next.peek() {
                Some((m, law)) if m.pieces.start == i => {
                    let mode = tl.pieces[i].mode;
                    out.motion(m, law, mode)?;
                    i = m.pieces.end;
                    next.next();
                }
                _ => {
                    out.push(tl.pieces[i]);
                    i += 1;
                }
            }
        }
        out.segments.push(TimedSegment {
            t_start,
            t_end: out.t,
            first_piece: first as u32,
            piece_count: (out.pieces.len() - first) as u32,
            ..*seg
        });
    }
    let timeline = Timeline::new(out.pieces, tl.curves.clone(), tl.force_target);
    let mut retimed = Trajectory {
        timeline,
        segments: out.segments,
        t_0_j: traj.t_0_j,
        report: TimingReport::default(),
    };
    retimed.report = measure(&retimed, traj.report.zones);
    Ok(retimed)
}

/// The re-timed timeline under construction.
#[derive(Default)]
struct Builder {
    t: f64,
    pieces: Vec<TimePiece>,
    segments: Vec<TimedSegment>,
}

impl Builder {
    fn push(&mut self, p: TimePiece) {
        self.t += p.duration;
        self.pieces.push(p);
    }

    /// The law's pieces split at the motion's knots.
    fn motion(&mut self, m: &Motion, law: &MotionLaw, mode: [f64; 2]) -> Result<(), PathError> {
        let n = m.curves.len();
        let mut ci = 0;
        for &(duration, q) in &law.pieces {
            if !(duration.is_finite() && duration >= 0.0 && q.iter().all(|v| v.is_finite())) {
                return Err(PathError::Retime {
                    reason: format!("segment {}: a law piece is not finite", m.segment),
                });
            }
            let s_end = poly(&q, duration);
            let (mut tau, mut s_at) = (0.0, q[0]);
            loop {
                while ci + 1 < n && m.knots[ci + 1] <= s_at {
                    ci += 1;
                }
                let knot = m.knots[ci + 1];
                let (tau_end, done) = if knot < s_end && ci + 1 < n {
                    (solve(&q, knot, tau, duration), false)
                } else {
                    (duration, true)
                };
                if tau_end - tau > 1e-12 {
                    let mut u = shift(&q, tau);
                    u[0] -= m.knots[ci];
                    self.push(TimePiece {
                        duration: tau_end - tau,
                        u,
                        curve: (m.curves.start + ci) as u32,
                        mode,
                    });
                }
                if done {
                    break;
                }
                tau = tau_end;
                s_at = knot;
            }
        }
        Ok(())
    }
}

/// The figures of a re-timed trajectory, sampled (see [`RetimeReport`]).
fn measure(traj: &Trajectory, zones: u32) -> TimingReport {
    let tl = &traj.timeline;
    let mut r = TimingReport {
        duration: tl.duration,
        zones,
        ..TimingReport::default()
    };
    for seg in &traj.segments {
        let draw = seg.kind.is_draw();
        if draw {
            r.draw_time += seg.t_end - seg.t_start;
        } else {
            r.travel_time += seg.t_end - seg.t_start;
        }
        for i in seg.first_piece as usize..(seg.first_piece + seg.piece_count) as usize {
            for x in [0.0, 0.5, 1.0] {
                let s = tl.eval(i, tl.start[i] + x * tl.pieces[i].duration);
                let v = norm(s.velocity);
                if draw {
                    r.max_draw_speed = r.max_draw_speed.max(v);
                } else {
                    r.max_travel_speed = r.max_travel_speed.max(v);
                }
                r.max_angular_speed = r.max_angular_speed.max(norm(s.angular_velocity));
                r.max_accel = r.max_accel.max(norm(s.acceleration));
            }
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{self, Body};
    use crate::geom::dist;
    use crate::{SplineConfig, TimingConfig, spline, timing, transform};
    use nalgebra::Isometry3;

    fn trajectory() -> Trajectory {
        let body = Body::Sphere(0.05);
        let strokes = body.wrap(&fixtures::pattern(3, 30));
        let curves = spline(&strokes, &body.mesh(0.0, 24), &SplineConfig::default()).unwrap();
        transform(
            &timing(&curves, &TimingConfig::default()).unwrap(),
            &Isometry3::identity(),
        )
    }

    /// A rest-to-rest smoothstep over `[s0, s1]` lasting `t`.
    fn smoothstep(s: [f64; 2], t: f64) -> MotionLaw {
        let l = s[1] - s[0];
        MotionLaw {
            pieces: vec![(
                t,
                [s[0], 0.0, 3.0 * l / (t * t), -2.0 * l / (t * t * t), 0.0],
            )],
        }
    }

    #[test]
    fn its_own_law_gives_back_the_same_trajectory() {
        let traj = trajectory();
        let laws: Vec<_> = motions(&traj)
            .iter()
            .map(|m| MotionLaw::of(m, &traj.timeline))
            .collect();
        let again = retime(&traj, &laws).unwrap();
        assert_eq!(again.timeline.pieces.len(), traj.timeline.pieces.len());
        for k in 0..=2000 {
            let t = traj.duration() * k as f64 / 2000.0;
            let (a, b) = (traj.sample(t), again.sample(t));
            assert!(dist(a.position, b.position) < 1e-12, "t = {t}");
            assert!(dist(a.velocity, b.velocity) < 1e-9, "t = {t}");
            assert!((a.mode - b.mode).abs() < 1e-9, "t = {t}");
        }
    }

    #[test]
    fn a_new_law_keeps_the_path_the_rests_and_the_contact_ramps() {
        let traj = trajectory();
        let old = motions(&traj);
        let laws: Vec<_> = old.iter().map(|m| smoothstep(m.s, 0.3)).collect();
        let new_traj = retime(&traj, &laws).unwrap();
        let new = motions(&new_traj);
        assert_eq!(new.len(), old.len());
        let rests = traj.duration() - old.iter().map(|m| m.t[1] - m.t[0]).sum::<f64>();
        let expected = rests + 0.3 * old.len() as f64;
        assert!((new_traj.duration() - expected).abs() < 1e-9);
        let (tl0, tl1) = (&traj.timeline, &new_traj.timeline);
        for (a, b) in old.iter().zip(&new) {
            assert!((b.t[1] - b.t[0] - 0.3).abs() < 1e-9);
            assert_eq!((a.draw, a.segment), (b.draw, b.segment));
            assert!((a.s[0] - b.s[0]).abs() < 1e-12 && (a.s[1] - b.s[1]).abs() < 1e-12);
            // the same place at the same path parameter, every 1 % of the way
            for k in 0..=100 {
                let x = k as f64 / 100.0;
                let s = smoothstep(a.s, 0.3).pieces[0].1;
                let tau = 0.3 * x;
                let at = (((s[3] * tau) + s[2]) * tau + s[1]) * tau + s[0];
                let (c, u) = a.locate(at);
                let on_curve: [f64; 3] =
                    std::array::from_fn(|k| cubic::eval(&tl0.curves[c].position[k], u).0);
                let p_new = tl1.sample(b.t[0] + tau);
                assert!(dist(on_curve, p_new.position) < 1e-12, "x = {x}");
                assert!((b.s_at(tl1, b.t[0] + tau) - at).abs() < 1e-12);
            }
            let (start, end) = (tl1.sample(b.t[0]), tl1.sample(b.t[1]));
            assert!(crate::geom::norm(start.velocity) < 1e-12, "starts at rest");
            assert!(crate::geom::norm(end.velocity) < 1e-9, "ends at rest");
        }
        // the contact ramps: the same mode profile around every stroke
        for (s0, s1) in traj.segments.iter().zip(&new_traj.segments) {
            assert_eq!(s0.kind, s1.kind);
            if s0.kind.is_draw() {
                for x in [0.0, 0.1, 0.25, 0.49] {
                    let (a, b) = (tl0.sample(s0.t_start + x), tl1.sample(s1.t_start + x));
                    assert!((a.mode - b.mode).abs() < 1e-9, "ramp up, x = {x}");
                    let (a, b) = (tl0.sample(s0.t_end - x), tl1.sample(s1.t_end - x));
                    assert!((a.mode - b.mode).abs() < 1e-9, "ramp down, x = {x}");
                }
            }
        }
    }

    #[test]
    fn laws_that_do_not_fit_are_refused() {
        let traj = trajectory();
        let err = retime(&traj, &[]).unwrap_err();
        assert!(err.to_string().contains("0 laws for"), "{err}");
    }
}
