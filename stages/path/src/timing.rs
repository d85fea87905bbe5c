//! Stage `timing` (thesis 3.4, Fig 3.4; 5.2.3 contact mode): a time law per
//! segment that is C2, rests at both ends and keeps every limit.
//!
//! Design:
//! - **Limits per spline piece.** For each piece the stage bounds `|dx/du|`
//!   (`D`: sampled at 5 points plus `K h/8`, which is rigorous),
//!   `|d²x/du²|` (`K`, exact: it is linear in `u`) and the angular rate per
//!   unit parameter, `2|dq/du|` of the normalised quaternion (`W`: sampled
//!   at 5 points plus the largest change between neighbouring samples; there
//!   is no cheap exact bound, and dense sampling of random and jittered
//!   inputs in the tests finds no violation). With `u̇` the parameter speed,
//!   the tip speed is at most `D u̇`, the angular speed `W u̇`, and the
//!   acceleration `|ẍ| ≤ K u̇² + D |ü|` (centripetal and tangential
//!   together). The piece's speed cap is `min(v/D, ω/W, √(a/(2K)))`. The
//!   angular acceleration is not limited (the issue asks for none).
//! - **Zones.** Consecutive pieces whose caps are within 10 % of each other
//!   form a zone. A zone has one cap `c` (the smallest) and a ramp
//!   acceleration `a_z = (a − K c²)/D ≥ a/(2D)`, so inside the zone
//!   `K u̇² + D|ü| ≤ a` holds everywhere: **the bound is on the full
//!   acceleration vector, tangential plus centripetal.**
//! - **Profile.** The speeds at the zone boundaries come from a forward and
//!   a backward pass (as in CNC look-ahead), starting and ending at rest.
//!   Inside a zone the speed rises to at most `c`, cruises, and falls to
//!   the next boundary speed. A rise or fall from `v_a` to `v_b` is the
//!   smoothstep `u̇ = v_a + (v_b − v_a)(3x² − 2x³)`, `x = τ/T`,
//!   `T = 1.5|v_b − v_a|/a_z`: its acceleration is zero at both ends and
//!   peaks at `a_z`, so the whole law is C2 (jerk may jump) and, like
//!   Fig 3.4, accelerates from rest and decelerates to rest.
//! - **Contact mode** (5.2.3, Fig 5.5). 1 while drawing, 0 in transitions.
//!   The switches are ramps of `force_ramp` seconds placed where the pen is
//!   at rest: the ramp up after the pen has arrived at a stroke's start and
//!   before it moves, the ramp down after it has stopped at the stroke's
//!   end and before it lifts. The ramp is the quintic smootherstep, so the
//!   desired force `force_target × mode` is C2 too. Pressing while at rest
//!   lets the force controller settle before the pen drags.
//! - **Pieces.** The law is split at the spline knots, so that every time
//!   piece lies on one spline piece (see [`crate::timeline`]).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::PathError;
use crate::budget::TooLong;
use crate::cubic;
use crate::geom::{dot4, norm};
use crate::spline::{CurvePiece, Curves, SegmentKind, positive};
use crate::timeline::{Sample, Sampler, TimePiece, Timeline};

/// Settings of the `timing` stage, SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TimingConfig {
    /// Tip speed limit while drawing, m/s (`path.speed_mm_s`).
    pub speed: f64,
    /// Tip speed limit in transitions, approach and retreat, m/s
    /// (`path.travel_speed_mm_s`).
    pub travel_speed: f64,
    /// Limit of the tip's acceleration vector, m/s² (`path.accel_mm_s2`).
    pub accel: f64,
    /// Limit of the tool's angular speed, rad/s (`path.angular_speed_deg_s`).
    pub angular_speed: f64,
    /// Desired contact force while drawing, N (`force.target_n`).
    pub force_target: f64,
    /// Duration of each contact-mode ramp, s (`force.ramp_s`).
    pub force_ramp: f64,
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self {
            speed: 0.02,
            travel_speed: 0.05,
            accel: 0.2,
            angular_speed: 45f64.to_radians(),
            force_target: -3.0,
            force_ramp: 0.5,
        }
    }
}

impl TimingConfig {
    fn validate(&self) -> Result<(), PathError> {
        positive("path.speed_mm_s", self.speed * 1e3)?;
        positive("path.travel_speed_mm_s", self.travel_speed * 1e3)?;
        positive("path.accel_mm_s2", self.accel * 1e3)?;
        positive("path.angular_speed_deg_s", self.angular_speed.to_degrees())?;
        if !self.force_target.is_finite() {
            return Err(PathError::BadConfig {
                key: "force.target_n",
                value: self.force_target,
                requirement: "a finite number",
            });
        }
        if !(self.force_ramp.is_finite() && self.force_ramp >= 0.0) {
            return Err(PathError::BadConfig {
                key: "force.ramp_s",
                value: self.force_ramp,
                requirement: "a finite number ≥ 0",
            });
        }
        Ok(())
    }
}

/// Artifact of `timing`: the time-parameterised path in the object frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TimedPath {
    /// The pieces; see [`Timeline`].
    pub timeline: Timeline,
    /// The segments of the curves with their times.
    pub segments: Vec<TimedSegment>,
    /// Figures for the report.
    pub report: TimingReport,
}

/// A curve segment placed in time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TimedSegment {
    /// What the segment is for.
    pub kind: SegmentKind,
    /// Start time (including a contact ramp before a stroke), s.
    pub t_start: f64,
    /// End time (including a contact ramp after a stroke), s.
    pub t_end: f64,
    /// Index of its first time piece.
    pub first_piece: u32,
    /// Number of time pieces.
    pub piece_count: u32,
}

/// Figures of the `timing` stage.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TimingReport {
    /// Total duration, s.
    pub duration: f64,
    /// Time spent in drawing segments, including contact ramps, s.
    pub draw_time: f64,
    /// Time spent in transitions, approach and retreat, s.
    pub travel_time: f64,
    /// Upper bound of the tip speed while drawing, m/s.
    pub max_draw_speed: f64,
    /// Upper bound of the tip speed elsewhere, m/s.
    pub max_travel_speed: f64,
    /// Upper bound of the angular speed, rad/s.
    pub max_angular_speed: f64,
    /// Upper bound of the acceleration magnitude, m/s².
    pub max_accel: f64,
    /// Zones of constant speed cap over all segments.
    pub zones: u32,
}

/// Largest ratio between the caps of the pieces merged into one zone.
const ZONE_RATIO: f64 = 1.0 / 0.9;
/// Samples per piece for the angular-rate bound.
const W_SAMPLES: usize = 5;

/// Runs the `timing` stage. See the module documentation for the design.
pub fn timing(curves: &Curves, cfg: &TimingConfig) -> Result<TimedPath, PathError> {
    cfg.validate()?;
    if curves.segments.is_empty() {
        return Err(PathError::EmptyCurves);
    }
    let mut out = Out::default();
    let mut report = TimingReport::default();
    for (si, seg) in curves.segments.iter().enumerate() {
        let first = seg.first_piece as usize;
        let pieces = curves.pieces.get(first..first + seg.piece_count as usize);
        let pieces = match pieces {
            Some(p) if !p.is_empty() => p,
            _ => return Err(PathError::BadSegment { segment: si }),
        };
        let t_start = out.t;
        let first_time_piece = out.pieces.len();
        let draw = seg.kind.is_draw();
        let curve0 = out.curves.len() as u32;
        out.curves.extend_from_slice(pieces);
        if draw {
            out.dwell(cfg.force_ramp, curve0, 0.0, [0.0, 1.0]);
        }
        let limit = Limits {
            speed: if draw { cfg.speed } else { cfg.travel_speed },
            ..Limits::from(cfg)
        };
        let plan = plan_segment(pieces, &limit);
        report.zones += plan.len() as u32;
        for z in &plan {
            let speed = z.cap * z.d;
            if draw {
                report.max_draw_speed = report.max_draw_speed.max(speed);
            } else {
                report.max_travel_speed = report.max_travel_speed.max(speed);
            }
            report.max_angular_speed = report.max_angular_speed.max(z.cap * z.w);
            report.max_accel = report.max_accel.max(z.k * z.cap * z.cap + z.d * z.accel);
        }
        out.motion(pieces, curve0, &plan, if draw { 1.0 } else { 0.0 });
        if draw {
            let last = curve0 + pieces.len() as u32 - 1;
            out.dwell(
                cfg.force_ramp,
                last,
                pieces[pieces.len() - 1].length,
                [1.0, 0.0],
            );
        }
        let t_end = out.t;
        if draw {
            report.draw_time += t_end - t_start;
        } else {
            report.travel_time += t_end - t_start;
        }
        out.segments.push(TimedSegment {
            kind: seg.kind,
            t_start,
            t_end,
            first_piece: first_time_piece as u32,
            piece_count: (out.pieces.len() - first_time_piece) as u32,
        });
    }
    if out.pieces.is_empty() {
        // A path that never moves (one dot, no ramp): one still piece.
        out.push(0.0, [0.0; 5], 0, [0.0, 0.0]);
    }
    // Refused here rather than in `check`, which would sample all of it:
    // the duration is known now, and nothing this long is cached.
    TooLong::check(out.t, false).map_err(PathError::TooLong)?;
    report.duration = out.t;
    let timeline = Timeline::new(out.pieces, out.curves, cfg.force_target);
    debug_assert_eq!(
        timeline.start, out.start,
        "the timeline's start times are the running sum"
    );
    Ok(TimedPath {
        timeline,
        segments: out.segments,
        report,
    })
}

impl TimedPath {
    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.timeline.duration
    }

    /// The desired state at `t` (object frame).
    pub fn sample(&self, t: f64) -> Sample {
        self.timeline.sample(t)
    }

    /// Cursor for increasing `t`.
    pub fn sampler(&self) -> Sampler<'_> {
        self.timeline.sampler()
    }
}

/// The limits that apply to one segment.
#[derive(Clone, Copy)]
struct Limits {
    speed: f64,
    accel: f64,
    angular: f64,
}

impl From<&TimingConfig> for Limits {
    fn from(c: &TimingConfig) -> Self {
        Self {
            speed: c.speed,
            accel: c.accel,
            angular: c.angular_speed,
        }
    }
}

/// Bounds of one spline piece (see the module documentation).
#[derive(Clone, Copy, Debug)]
struct Bounds {
    d: f64,
    k: f64,
    w: f64,
}

/// One zone of the plan: parameter range, cap, ramp acceleration, and the
/// boundary speeds.
#[derive(Clone, Copy, Debug)]
struct Zone {
    s0: f64,
    length: f64,
    d: f64,
    k: f64,
    w: f64,
    cap: f64,
    accel: f64,
    v_in: f64,
    v_out: f64,
}

fn bounds(c: &CurvePiece) -> Bounds {
    let h = c.length;
    if h <= 0.0 {
        return Bounds {
            d: 0.0,
            k: 0.0,
            w: 0.0,
        };
    }
    let vec = |k: usize| [c.position[0][k], c.position[1][k], c.position[2][k]];
    let (c1, c2, c3) = (vec(1), vec(2), vec(3));
    // x'' = 2 c2 + 6 c3 u is linear: its norm peaks at an end.
    let acc_end = norm(std::array::from_fn(|k| 2.0 * c2[k] + 6.0 * c3[k] * h));
    let k = (2.0 * norm(c2)).max(acc_end);
    // |x'| sampled at 5 points; between samples h/4 apart it can exceed
    // them by at most K·h/8.
    let mut d: f64 = 0.0;
    let mut w: f64 = 0.0;
    let mut w_prev: Option<f64> = None;
    let mut w_step: f64 = 0.0;
    for j in 0..W_SAMPLES {
        let u = h * j as f64 / (W_SAMPLES - 1) as f64;
        let v = std::array::from_fn(|i| c1[i] + (2.0 * c2[i] + 3.0 * c3[i] * u) * u);
        d = d.max(norm(v));
        let wj = angular_rate(c, u);
        w = w.max(wj);
        if let Some(p) = w_prev {
            w_step = w_step.max((wj - p).abs());
        }
        w_prev = Some(wj);
    }
    // The angular rate has no cheap exact bound; the largest change between
    // neighbouring samples is added as the margin for what lies between.
    Bounds {
        d: d + k * h / 8.0,
        k,
        w: w + w_step,
    }
}

/// `2|dq/du|` of the normalised quaternion at `u`.
pub(crate) fn angular_rate(c: &CurvePiece, u: f64) -> f64 {
    let mut r = [0.0; 4];
    let mut r1 = [0.0; 4];
    for k in 0..4 {
        let (v, d, _) = cubic::eval(&c.orientation[k], u);
        r[k] = v;
        r1[k] = d;
    }
    let n2 = dot4(r, r);
    let along = dot4(r, r1) / n2;
    let perp: [f64; 4] = std::array::from_fn(|k| r1[k] - r[k] * along);
    2.0 * dot4(perp, perp).sqrt() / n2.sqrt()
}

/// Cap of the parameter speed on a piece with bounds `b`.
fn cap(b: &Bounds, lim: &Limits) -> f64 {
    let mut c = f64::INFINITY;
    if b.d > 0.0 {
        c = c.min(lim.speed / b.d);
    }
    if b.w > 0.0 {
        c = c.min(lim.angular / b.w);
    }
    if b.k > 0.0 {
        c = c.min((0.5 * lim.accel / b.k).sqrt());
    }
    c
}

/// Plans one segment: zones with caps and boundary speeds.
fn plan_segment(pieces: &[CurvePiece], lim: &Limits) -> Vec<Zone> {
    let mut zones = make_zones(pieces, lim);
    // Forward and backward passes on the boundary speeds (v² changes by at
    // most 2·a_eff·length per zone, a_eff = 2/3 a_z for the smoothstep).
    let n = zones.len();
    let mut w = vec![0.0; n + 1];
    for i in 0..n {
        let cap_next = if i + 1 < n {
            zones[i].cap.min(zones[i + 1].cap)
        } else {
            0.0
        };
        let reach = (w[i] * w[i] + 2.0 * a_eff(&zones[i]) * zones[i].length).sqrt();
        w[i + 1] = cap_next.min(reach);
    }
    for i in (0..n).rev() {
        let reach = (w[i + 1] * w[i + 1] + 2.0 * a_eff(&zones[i]) * zones[i].length).sqrt();
        w[i] = w[i].min(reach);
    }
    for (i, z) in zones.iter_mut().enumerate() {
        z.v_in = w[i];
        z.v_out = w[i + 1];
        let peak = (0.5 * (w[i] * w[i] + w[i + 1] * w[i + 1]) + a_eff(z) * z.length).sqrt();
        z.cap = z.cap.min(peak).max(w[i]).max(w[i + 1]);
    }
    zones
}

fn a_eff(z: &Zone) -> f64 {
    2.0 * z.accel / 3.0
}

/// Groups the pieces of a segment into zones of similar cap.
fn make_zones(pieces: &[CurvePiece], lim: &Limits) -> Vec<Zone> {
    let mut zones: Vec<Zone> = Vec::new();
    let mut s = 0.0;
    let mut hi = 0.0;
    for p in pieces {
        if p.length <= 0.0 {
            continue;
        }
        let b = bounds(p);
        let c = cap(&b, lim);
        let joins = zones.last().is_some_and(|z| {
            let (lo, top) = (z.cap.min(c), f64::max(hi, c));
            top <= lo * ZONE_RATIO
        });
        if joins {
            let z = zones.last_mut().expect("checked");
            z.length += p.length;
            z.d = z.d.max(b.d);
            z.k = z.k.max(b.k);
            z.w = z.w.max(b.w);
            z.cap = z.cap.min(c);
            hi = f64::max(hi, c);
        } else {
            zones.push(Zone {
                s0: s,
                length: p.length,
                d: b.d,
                k: b.k,
                w: b.w,
                cap: c,
                accel: 0.0,
                v_in: 0.0,
                v_out: 0.0,
            });
            hi = c;
        }
        s += p.length;
    }
    for z in &mut zones {
        // Finite even on a straight zone limited only by speed.
        let cap = z.cap.min(lim.speed / z.d.max(1e-300));
        z.cap = cap;
        z.accel = (lim.accel - z.k * cap * cap) / z.d.max(1e-300);
    }
    zones
}

/// A polynomial piece of the parameter law `s(τ)` of one segment.
struct Motion {
    duration: f64,
    poly: [f64; 5],
    s_end: f64,
}

/// Ramp/cruise/ramp of each zone.
fn motions(zones: &[Zone]) -> Vec<Motion> {
    let mut out = Vec::new();
    for z in zones {
        let ae = a_eff(z);
        let up = (z.cap * z.cap - z.v_in * z.v_in).max(0.0) / (2.0 * ae);
        let down = (z.cap * z.cap - z.v_out * z.v_out).max(0.0) / (2.0 * ae);
        let cruise = (z.length - up - down).max(0.0);
        let mut s = z.s0;
        if up > 0.0 {
            out.push(ramp(s, z.v_in, z.cap, z.accel));
            s += up;
        }
        if cruise > 0.0 && z.cap > 0.0 {
            out.push(Motion {
                duration: cruise / z.cap,
                poly: [s, z.cap, 0.0, 0.0, 0.0],
                s_end: s + cruise,
            });
            s += cruise;
        }
        if down > 0.0 {
            out.push(ramp(s, z.cap, z.v_out, z.accel));
        }
        if let Some(last) = out.last_mut() {
            // The zone ends exactly at its boundary (rounding aside).
            last.s_end = z.s0 + z.length;
        }
    }
    out
}

/// Smoothstep speed change from `va` to `vb` starting at `s0`, peak
/// acceleration `accel`: `s(τ) = s0 + va τ + Δ(τ³/T² − τ⁴/(2T³))`.
fn ramp(s0: f64, va: f64, vb: f64, accel: f64) -> Motion {
    let dv = vb - va;
    let t = 1.5 * dv.abs() / accel;
    Motion {
        duration: t,
        poly: [s0, va, 0.0, dv / (t * t), -dv / (2.0 * t * t * t)],
        s_end: s0 + 0.5 * (va + vb) * t,
    }
}

/// Value of a quartic at `x`.
fn poly_at(c: &[f64; 5], x: f64) -> f64 {
    (((c[4] * x + c[3]) * x + c[2]) * x + c[1]) * x + c[0]
}

/// Derivative of a quartic at `x`.
fn poly_d(c: &[f64; 5], x: f64) -> f64 {
    ((4.0 * c[4] * x + 3.0 * c[3]) * x + 2.0 * c[2]) * x + c[1]
}

/// Coefficients of `p(x + a)`.
pub(crate) fn shift(c: &[f64; 5], a: f64) -> [f64; 5] {
    [
        poly_at(c, a),
        poly_d(c, a),
        (12.0 * c[4] * a + 6.0 * c[3]) * a / 2.0 + c[2],
        4.0 * c[4] * a + c[3],
        c[4],
    ]
}

/// The `τ` in `[lo, hi]` where the non-decreasing quartic reaches `target`
/// (safeguarded Newton).
pub(crate) fn solve(c: &[f64; 5], target: f64, lo: f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (lo, hi);
    let mut x = 0.5 * (lo + hi);
    for _ in 0..100 {
        let f = poly_at(c, x) - target;
        if f == 0.0 || hi - lo <= 1e-15 * hi.max(1.0) {
            break;
        }
        if f > 0.0 {
            hi = x
        } else {
            lo = x
        }
        let d = poly_d(c, x);
        let next = x - f / d;
        x = if d > 0.0 && next > lo && next < hi {
            next
        } else {
            0.5 * (lo + hi)
        };
    }
    x
}

/// The timeline under construction.
#[derive(Default)]
struct Out {
    t: f64,
    start: Vec<f64>,
    pieces: Vec<TimePiece>,
    curves: Vec<CurvePiece>,
    segments: Vec<TimedSegment>,
}

impl Out {
    fn push(&mut self, duration: f64, u: [f64; 5], curve: u32, mode: [f64; 2]) {
        self.start.push(self.t);
        self.pieces.push(TimePiece {
            duration,
            u,
            curve,
            mode,
        });
        self.t += duration;
    }

    /// The pen rests at `u` of `curve` for `duration` while the mode ramps.
    fn dwell(&mut self, duration: f64, curve: u32, u: f64, mode: [f64; 2]) {
        if duration > 0.0 {
            self.push(duration, [u, 0.0, 0.0, 0.0, 0.0], curve, mode);
        }
    }

    /// Emits the motion of one segment, split at the spline knots.
    fn motion(&mut self, pieces: &[CurvePiece], curve0: u32, zones: &[Zone], mode: f64) {
        let mut knot = 0.0; // s at the start of spline piece `ci`
        let mut ci = 0usize;
        for m in motions(zones) {
            let mut tau = 0.0;
            let mut s_at = m.poly[0];
            loop {
                // Skip pieces that end at or before the current s.
                while ci + 1 < pieces.len() && knot + pieces[ci].length <= s_at {
                    knot += pieces[ci].length;
                    ci += 1;
                }
                let next_knot = knot + pieces[ci].length;
                let (tau_end, done) = if next_knot < m.s_end && ci + 1 < pieces.len() {
                    (solve(&m.poly, next_knot, tau, m.duration), false)
                } else {
                    (m.duration, true)
                };
                let duration = tau_end - tau;
                if duration > 1e-12 {
                    let mut u = shift(&m.poly, tau);
                    u[0] -= knot;
                    self.push(duration, u, curve0 + ci as u32, [mode, mode]);
                }
                if done {
                    break;
                }
                tau = tau_end;
                s_at = next_knot;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures;
    use crate::{SplineConfig, spline};

    #[test]
    fn a_plan_longer_than_the_check_allows_is_refused_with_its_duration() {
        let mesh = fixtures::plane_mesh(0.3, 10);
        let curves = spline(
            &fixtures::plane_pattern(2, 10),
            &mesh,
            &SplineConfig::default(),
        )
        .unwrap();
        // Four contact ramps of 3.5 h each: 14 h, over the 12 h limit.
        let cfg = TimingConfig {
            force_ramp: 3.5 * 3600.0,
            ..TimingConfig::default()
        };
        let err = timing(&curves, &cfg).unwrap_err();
        let text = err.to_string();
        let PathError::TooLong(t) = err else {
            panic!("{text}")
        };
        assert!(!t.at_least && t.duration_s > 14.0 * 3600.0, "{text}");
        assert!(text.contains("(14.0 h), longer than the 12 h"), "{text}");
    }
}
