//! Bézier paths → polylines whose vertices lie **on** the curve.
//!
//! Each quadratic or cubic is cut into `n` equal parameter steps with
//! `n = max(n_tol, n_len)`:
//! - `n_tol = ⌈sqrt(max|B''| / (8 tol))⌉`, from the chord bound: a curve
//!   piece over a parameter step `h` is within `h² max|B''| / 8` of its chord,
//!   so every chord is within `tol` of the curve;
//! - `n_len = ⌈control polygon length / max_step⌉`, so no chord is longer
//!   than `max_step` (the control polygon is at least the arc length).
//!
//! Why not `kurbo::flatten`: it meets the tolerance with as few vertices as
//! possible, so gentle curves come out as long chords; the smoothing spline
//! (thesis 5.2.1) then needs extra points on those chords, which are off the
//! curve and make its curvature lumpy (straight between vertices, bent at
//! them). Vertices on the curve at most a spacing apart avoid that.

use kurbo::{BezPath, PathEl, Point};

/// A flattened subpath: points (the start not repeated) and whether it is
/// closed.
pub type Subpath = (Vec<[f64; 2]>, bool);

/// Flattens `path` within `tol`, chords at most `max_step` long (straight
/// segments are kept whole). A subpath that is only a moveto renders nothing
/// and is dropped.
pub fn flatten(path: &BezPath, tol: f64, max_step: f64) -> Vec<Subpath> {
    let mut out = Vec::new();
    let mut current: Vec<[f64; 2]> = Vec::new();
    let mut last = Point::ZERO;
    let mut segments = 0usize;
    let finish =
        |pts: &mut Vec<[f64; 2]>, segments: usize, closed: bool, out: &mut Vec<Subpath>| {
            if !pts.is_empty() && (segments > 0 || closed) {
                out.push((std::mem::take(pts), closed));
            }
            pts.clear();
        };
    for el in path.elements() {
        match *el {
            PathEl::MoveTo(p) => {
                finish(&mut current, segments, false, &mut out);
                current.push([p.x, p.y]);
                segments = 0;
                last = p;
            }
            PathEl::LineTo(p) => {
                current.push([p.x, p.y]);
                segments += 1;
                last = p;
            }
            PathEl::QuadTo(c, p) => {
                let curve = kurbo::QuadBez::new(last, c, p);
                let d2 = 2.0 * (last.to_vec2() - 2.0 * c.to_vec2() + p.to_vec2()).hypot();
                let polygon = (c - last).hypot() + (p - c).hypot();
                push_samples(
                    &mut current,
                    |t| kurbo::ParamCurve::eval(&curve, t),
                    steps(d2, polygon, tol, max_step),
                );
                segments += 1;
                last = p;
            }
            PathEl::CurveTo(c1, c2, p) => {
                let curve = kurbo::CubicBez::new(last, c1, c2, p);
                let a = last.to_vec2() - 2.0 * c1.to_vec2() + c2.to_vec2();
                let b = c1.to_vec2() - 2.0 * c2.to_vec2() + p.to_vec2();
                let d2 = 6.0 * a.hypot().max(b.hypot());
                let polygon = (c1 - last).hypot() + (c2 - c1).hypot() + (p - c2).hypot();
                push_samples(
                    &mut current,
                    |t| kurbo::ParamCurve::eval(&curve, t),
                    steps(d2, polygon, tol, max_step),
                );
                segments += 1;
                last = p;
            }
            PathEl::ClosePath => {
                finish(&mut current, segments, true, &mut out);
                segments = 0;
            }
        }
    }
    finish(&mut current, segments, false, &mut out);
    out
}

/// Number of parameter steps for a curve with `max|B''| = d2` and control
/// polygon length `polygon`.
fn steps(d2: f64, polygon: f64, tol: f64, max_step: f64) -> usize {
    let n_tol = (d2 / (8.0 * tol)).sqrt().ceil();
    let n_len = (polygon / max_step).ceil();
    n_tol.max(n_len).clamp(1.0, 1e7) as usize
}

fn push_samples(out: &mut Vec<[f64; 2]>, eval: impl Fn(f64) -> Point, n: usize) {
    for k in 1..=n {
        let p = eval(k as f64 / n as f64);
        out.push([p.x, p.y]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use kurbo::ParamCurve;

    #[test]
    fn cubic_chords_are_within_tolerance_and_short() {
        let mut path = BezPath::new();
        path.move_to((0.0, 0.0));
        path.curve_to((30.0, 90.0), (60.0, -90.0), (90.0, 0.0));
        let curve = kurbo::CubicBez::new((0.0, 0.0), (30.0, 90.0), (60.0, -90.0), (90.0, 0.0));
        let (pts, closed) = &flatten(&path, 0.01, 2.0)[0];
        assert!(!closed);
        // Every vertex is on the curve: check against dense samples.
        let dense: Vec<Point> = (0..=20000)
            .map(|k| curve.eval(k as f64 / 20000.0))
            .collect();
        for w in pts.windows(2) {
            let (a, b) = (Point::new(w[0][0], w[0][1]), Point::new(w[1][0], w[1][1]));
            assert!((b - a).hypot() <= 2.0 + 1e-12);
            let seg = kurbo::Line::new(a, b);
            // Curve points between the two vertices stay within tol of the chord.
            let near: Vec<&Point> = dense
                .iter()
                .filter(|q| (**q - a).hypot() + (**q - b).hypot() <= (b - a).hypot() + 1e-3)
                .collect();
            for q in near {
                let t = ((*q - a).dot(b - a) / (b - a).hypot2()).clamp(0.0, 1.0);
                assert!((*q - seg.eval(t)).hypot() <= 0.01 + 1e-9);
            }
        }
    }

    #[test]
    fn lines_are_kept_whole_and_moveto_alone_is_dropped() {
        let mut path = BezPath::new();
        path.move_to((0.0, 0.0));
        path.line_to((100.0, 0.0));
        path.close_path();
        path.move_to((5.0, 5.0));
        let out = flatten(&path, 0.01, 1.0);
        assert_eq!(out, vec![(vec![[0.0, 0.0], [100.0, 0.0]], true)]);
    }
}
