//! Points between the pattern's own, so that a pattern placed larger than
//! drawn keeps `pattern.spacing_mm` on the surface.
//!
//! The pattern stage resamples every stroke to at most `spacing` apart in
//! the pattern plane, before the placement is known. Placed at a surface
//! scale `k` (surface mm per pattern mm), consecutive points are up to
//! `k · spacing` apart on the surface: 10 mm for the smiley spread over
//! spot's flank (`k` ≈ 10). Between lifted points the pen follows the
//! spline of the lifted points, not the map, so the drawn curve leaves the
//! mapped one where the chart's Jacobian changes, and a corner the chart
//! turns shows as a 5° kink at one point instead of a bend over several.
//!
//! So before lifting, [`densify`] inserts points in the pattern plane
//! wherever a step would exceed `spacing` on the surface: on the centripetal
//! Catmull–Rom curve through the step's end points and their neighbours
//! (Barry–Goldman's pyramid, α = ½: no cusps or loops between close points),
//! which reproduces the smooth curve the pattern stage sampled to second
//! order in the step. At the stroke's kept corners (`Stroke::corners`) and
//! open ends, the missing neighbour is the step's end point reflected, so
//! the curve arrives along the chord: a corner stays a corner and a straight
//! run stays straight. A stroke placed at or below its drawn size is
//! returned as it is.

use robodraw_pattern::Stroke;

/// `stroke` with points inserted where a step is longer than `max_step`
/// (pattern-plane metres), evenly in the curve's parameter; its corners
/// re-indexed. `None` when no step is longer (the caller keeps the stroke).
pub(super) fn densify(stroke: &Stroke, max_step: f64) -> Option<Stroke> {
    let p = &stroke.points;
    let steps = |i: usize| (dist(p[i], p[i + 1]) / max_step * (1.0 - 1e-9)).ceil() as usize;
    if max_step.is_nan()
        || max_step <= 0.0
        || p.len() < 2
        || (0..p.len() - 1).all(|i| steps(i) <= 1)
    {
        return None;
    }
    let corner = |i: usize| stroke.corners.binary_search(&(i as u32)).is_ok();
    let n = p.len();
    // A closed stroke repeats its first point last: its neighbours wrap
    // over that seam unless the seam is a corner.
    let wraps = stroke.closed && n >= 4 && p[0] == p[n - 1] && !corner(0);
    let before = |i: usize| match i {
        0 if wraps => Some(p[n - 2]),
        0 => None,
        _ if corner(i) => None,
        _ => Some(p[i - 1]),
    };
    let after = |i: usize| match i + 1 {
        j if j == n - 1 && wraps => Some(p[1]),
        j if j == n - 1 || corner(j) => None,
        j => Some(p[j + 1]),
    };
    let mut points = Vec::with_capacity(n);
    let mut corners = Vec::with_capacity(stroke.corners.len());
    for i in 0..n - 1 {
        if corner(i) {
            corners.push(points.len() as u32);
        }
        points.push(p[i]);
        let (a, b) = (p[i], p[i + 1]);
        let k = steps(i);
        if k > 1 {
            let a0 = before(i).unwrap_or_else(|| reflect(b, a));
            let b1 = after(i).unwrap_or_else(|| reflect(a, b));
            for s in 1..k {
                points.push(catmull_rom([a0, a, b, b1], s as f64 / k as f64));
            }
        }
    }
    if corner(n - 1) {
        corners.push(points.len() as u32);
    }
    points.push(p[n - 1]);
    Some(Stroke {
        points,
        corners,
        ..stroke.clone()
    })
}

/// `2a − b`: `b` reflected through `a`.
fn reflect(b: [f64; 2], a: [f64; 2]) -> [f64; 2] {
    [2.0 * a[0] - b[0], 2.0 * a[1] - b[1]]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The centripetal Catmull–Rom curve through `p[0..4]` at fraction `f` of
/// its segment `p[1] → p[2]` (in its knot parameter), by Barry and
/// Goldman's recursive form. Knot gaps are `√|Δp|` (α = ½); a zero gap
/// (repeated point) is replaced by a tiny one, which only the degenerate
/// neighbour it belongs to notices.
fn catmull_rom(p: [[f64; 2]; 4], f: f64) -> [f64; 2] {
    let gap = |a, b| dist(a, b).sqrt().max(1e-12);
    let t1 = gap(p[0], p[1]);
    let t2 = t1 + gap(p[1], p[2]);
    let t3 = t2 + gap(p[2], p[3]);
    let t = t1 + f * (t2 - t1);
    let mix = |a: [f64; 2], b: [f64; 2], ta: f64, tb: f64| {
        let w = (t - ta) / (tb - ta);
        [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
    };
    let a1 = mix(p[0], p[1], 0.0, t1);
    let a2 = mix(p[1], p[2], t1, t2);
    let a3 = mix(p[2], p[3], t2, t3);
    let b1 = mix(a1, a2, 0.0, t2);
    let b2 = mix(a2, a3, t1, t3);
    mix(b1, b2, t1, t2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(points: Vec<[f64; 2]>, closed: bool, corners: Vec<u32>) -> Stroke {
        Stroke {
            points,
            closed,
            corners,
            source: "test".into(),
        }
    }

    #[test]
    fn short_steps_are_kept_as_they_are() {
        let s = stroke(vec![[0.0, 0.0], [1e-3, 0.0], [2e-3, 0.0]], false, vec![]);
        assert_eq!(densify(&s, 1e-3), None);
        assert_eq!(densify(&s, 1.0), None);
    }

    #[test]
    fn a_circle_gets_points_on_the_circle_and_every_step_within_the_spacing() {
        // 24 points on a circle of radius 20 mm (steps of 5.2 mm), closed.
        let r = 0.02;
        let n = 24;
        let mut pts: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        pts.push(pts[0]);
        let d = densify(&stroke(pts.clone(), true, vec![]), 1e-3).unwrap();
        assert!(d.points.len() > 5 * n, "{}", d.points.len());
        for w in d.points.windows(2) {
            assert!(
                dist(w[0], w[1]) <= 1e-3 * (1.0 + 1e-6),
                "step {}",
                dist(w[0], w[1])
            );
        }
        // On the circle to a small fraction of the step (second order).
        let worst = d
            .points
            .iter()
            .map(|q| (q[0].hypot(q[1]) - r).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2e-5, "off the circle by {worst} m");
        // The original points are all kept, in order, first and last too.
        let kept: Vec<_> = pts.iter().filter(|q| d.points.contains(q)).collect();
        assert_eq!(kept.len(), pts.len());
        assert_eq!((d.points[0], *d.points.last().unwrap()), (pts[0], pts[n]));
    }

    #[test]
    fn a_closed_square_keeps_its_corners_seam_included() {
        // 10 mm square, closed, every point a corner (the seam as 0 and 4).
        let sq = vec![
            [0.0, 0.0],
            [0.01, 0.0],
            [0.01, 0.01],
            [0.0, 0.01],
            [0.0, 0.0],
        ];
        let d = densify(&stroke(sq, true, vec![0, 1, 2, 3, 4]), 2.5e-3).unwrap();
        assert_eq!(d.points.len(), 17);
        assert_eq!(d.corners, vec![0, 4, 8, 12, 16]);
        for (k, q) in d.points.iter().enumerate() {
            let on_edge = q[0].abs() < 1e-15
                || q[1].abs() < 1e-15
                || (q[0] - 0.01).abs() < 1e-15
                || (q[1] - 0.01).abs() < 1e-15;
            assert!(on_edge, "point {k} {q:?} is off the square");
        }
        assert_eq!(d.points[16], d.points[0]);
    }

    #[test]
    fn corners_and_straight_runs_stay_as_drawn() {
        // An L: (0,0) → (10,0) → (10,10) mm, corner at 1.
        let s = stroke(vec![[0.0, 0.0], [0.01, 0.0], [0.01, 0.01]], false, vec![1]);
        let d = densify(&s, 1e-3).unwrap();
        assert_eq!(d.points.len(), 21);
        assert_eq!(d.corners, vec![10]);
        assert_eq!(d.points[10], [0.01, 0.0]);
        // Both legs straight: every inserted point on its leg.
        assert!(d.points[..=10].iter().all(|q| q[1].abs() < 1e-15));
        assert!(d.points[10..].iter().all(|q| (q[0] - 0.01).abs() < 1e-15));
        for w in d.points.windows(2) {
            assert!(dist(w[0], w[1]) <= 1e-3 * (1.0 + 1e-6));
        }
    }
}
