//! Distortion of the pattern itself, per stroke.
//!
//! - Length ratio: the surface polyline's length over the placed pattern
//!   polyline's length (pattern length times the placement scale), so 1
//!   means the stroke is drawn as long as the user asked.
//! - Corner angle error: at every interior point the turning angle of the
//!   pattern polyline is compared with the turning angle of the surface
//!   polyline measured in the tangent plane at that point (the two segments
//!   projected onto it, signed about the point's normal); the largest
//!   difference, in degrees. Signs are comparable because the placement
//!   never mirrors the pattern as seen from outside. Over every corner of
//!   all strokes together, the 99th percentile of the difference
//!   ([`percentile_99`]).

//!
//! Both flattening methods: [`compare`] places the pattern a second time on
//! the chart's other flattening, which the flatten artifact carries
//! ([`crate::atlas::AlternativeUv`]), and reports every pattern stroke under
//! both. The second UV set is stored rather than recomputed here because a
//! re-plan (a rotation change reruns `map`) must stay in milliseconds: an
//! ARAP solve is tens of milliseconds on a large chart, a stored UV set
//! costs only its bytes in the cache. The two placements run on rayon
//! side by side.

use robodraw_mesh::mesh::{cross, dot, norm, sub};

use crate::atlas::{Atlas, FlattenMethod};
use crate::surface::{
    MethodDistortion, StrokeDistortion, SurfacePoint, SurfaceStroke, SurfaceStrokes,
};

/// The atlas with every chart's alternative flattening in its place (and
/// its own as the alternative), or `None` when no chart has one.
pub(crate) fn swapped(atlas: &Atlas) -> Option<Atlas> {
    if atlas.charts.iter().all(|c| c.alternative.is_none()) {
        return None;
    }
    let charts = atlas
        .charts
        .iter()
        .map(|c| {
            let mut c = c.clone();
            if let Some(mut alt) = c.alternative.take() {
                std::mem::swap(&mut c.uv, &mut alt.uv);
                std::mem::swap(&mut c.metrics, &mut alt.metrics);
                std::mem::swap(&mut c.method, &mut alt.method);
                c.alternative = Some(alt);
            }
            c
        })
        .collect();
    Some(Atlas { charts })
}

/// Fills `main.distortion` from its own strokes and, when it is a mapping
/// on the other method's flattening, from `other`'s (`pattern_strokes`:
/// the pattern's stroke count).
pub(crate) fn compare(
    main: &mut SurfaceStrokes,
    other: Option<&SurfaceStrokes>,
    pattern_strokes: usize,
) {
    let mine = per_pattern_stroke(&main.strokes, pattern_strokes);
    let theirs = other
        .filter(|o| o.method != main.method)
        .map(|o| per_pattern_stroke(&o.strokes, pattern_strokes))
        .unwrap_or_else(|| vec![None; pattern_strokes]);
    main.distortion = mine
        .into_iter()
        .zip(theirs)
        .map(|(m, o)| match main.method {
            FlattenMethod::Lscm => StrokeDistortion { lscm: m, arap: o },
            FlattenMethod::Arap => StrokeDistortion { lscm: o, arap: m },
        })
        .collect();
}

/// Length error and worst corner of every pattern stroke over its pieces
/// (`None` for a stroke no piece of which landed).
fn per_pattern_stroke(strokes: &[SurfaceStroke], count: usize) -> Vec<Option<MethodDistortion>> {
    // (surface length, drawn length, worst corner) per pattern stroke.
    let mut acc: Vec<Option<(f64, f64, f64)>> = vec![None; count];
    for s in strokes {
        let Some(slot) = acc.get_mut(s.pattern_stroke as usize) else {
            continue;
        };
        let surface = polyline_length(&s.points);
        let drawn = if s.length_ratio > 0.0 {
            surface / s.length_ratio
        } else {
            0.0
        };
        let a = slot.get_or_insert((0.0, 0.0, 0.0));
        a.0 += surface;
        a.1 += drawn;
        a.2 = a.2.max(s.max_corner_angle_error_deg);
    }
    acc.into_iter()
        .map(|a| {
            a.map(|(surface, drawn, corner)| MethodDistortion {
                length_error_pct: if drawn > 0.0 {
                    100.0 * (surface / drawn - 1.0)
                } else {
                    0.0
                },
                max_corner_angle_error_deg: corner,
            })
        })
        .collect()
}

fn polyline_length(points: &[SurfacePoint]) -> f64 {
    points
        .windows(2)
        .map(|w| norm(sub(w[1].position, w[0].position)))
        .sum()
}

/// Surface length / placed pattern length; 1 for a stroke of no length.
pub(crate) fn length_ratio(surface: &[SurfacePoint], pattern: &[[f64; 2]], scale: f64) -> f64 {
    let s = polyline_length(surface);
    let p: f64 = pattern
        .windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
        .sum();
    if p * scale > 0.0 {
        s / (p * scale)
    } else {
        1.0
    }
}

/// The difference of turning angles at every corner, degrees (none for
/// fewer than 3 points). `closed`: the stroke's last point returns to its
/// first, which is then a corner too.
pub(crate) fn corner_errors_deg(
    surface: &[SurfacePoint],
    pattern: &[[f64; 2]],
    closed: bool,
) -> Vec<f64> {
    let n = surface.len();
    let mut out = Vec::with_capacity(n);
    let mut corner = |a: usize, b: usize, c: usize| {
        let tp = turn_2d(pattern[a], pattern[b], pattern[c]);
        let ts = turn_3d(
            surface[a].position,
            surface[b].position,
            surface[c].position,
            surface[b].normal,
        );
        if let (Some(tp), Some(ts)) = (tp, ts) {
            out.push(wrap(ts - tp).abs().to_degrees());
        }
    };
    for k in 1..n.saturating_sub(1) {
        corner(k - 1, k, k + 1);
    }
    let returns = n >= 4 && norm(sub(surface[0].position, surface[n - 1].position)) < 1e-12;
    if closed && returns {
        corner(n - 2, 0, 1);
    }
    out
}

/// The 99th percentile of `errors` by nearest rank (the ⌈0.99 n⌉-th
/// smallest), 0 for none. NaNs sort last.
pub(crate) fn percentile_99(mut errors: Vec<f64>) -> f64 {
    if errors.is_empty() {
        return 0.0;
    }
    errors.sort_by(f64::total_cmp);
    let rank = (0.99 * errors.len() as f64).ceil() as usize;
    errors[rank.clamp(1, errors.len()) - 1]
}

fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}

/// Signed turning angle at b of the polyline a → b → c in the plane.
fn turn_2d(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Option<f64> {
    let u = [b[0] - a[0], b[1] - a[1]];
    let v = [c[0] - b[0], c[1] - b[1]];
    let cr = u[0] * v[1] - u[1] * v[0];
    let d = u[0] * v[0] + u[1] * v[1];
    (cr != 0.0 || d != 0.0).then(|| cr.atan2(d))
}

/// Signed turning angle at b about `n` of a → b → c, both segments
/// projected onto the tangent plane.
fn turn_3d(a: [f64; 3], b: [f64; 3], c: [f64; 3], n: [f64; 3]) -> Option<f64> {
    let project = |x: [f64; 3]| {
        let k = dot(x, n);
        [x[0] - k * n[0], x[1] - k * n[1], x[2] - k * n[2]]
    };
    let u = project(sub(b, a));
    let v = project(sub(c, b));
    let cr = dot(cross(u, v), n);
    let d = dot(u, v);
    (cr != 0.0 || d != 0.0).then(|| cr.atan2(d))
}
