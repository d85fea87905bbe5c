//! Resampling and cubic-spline smoothing of one stroke (thesis 5.2.1: "the
//! input 2D pattern is interpolated by cubic splines").
//!
//! Per stroke:
//! 1. **Thin**: points closer than `spacing / 4` to the last kept point are
//!    dropped (ends kept exactly). Nearly coincident points with a change of
//!    direction are what makes an interpolating spline loop or overshoot;
//!    mouse-drawn input is full of them.
//! 2. **Densify**: segments longer than `spacing` get evenly spaced points, so
//!    knot gaps stay within `[spacing / 4, spacing]`; a long straight segment
//!    next to a dense curve would otherwise bulge (a C2 spline carries the
//!    curve's bending into the long span).
//! 3. **Corners**: a vertex is a corner when the turning angle between the
//!    chords to the points about `spacing / 2` behind and ahead exceeds
//!    `corner_angle_deg`, and no vertex within `spacing / 2` turns more.
//!    Measuring at the spacing's scale, not between neighbours, keeps
//!    jitter and flattening facets from posing as corners; a bend tighter
//!    than the spacing can resolve is kept as a corner.
//! 4. **Spline**: each run between corners (or stroke ends) gets a natural C2
//!    spline with chord-length knots; a closed stroke without corners a
//!    periodic one (see [`crate::spline`]).
//! 5. **Resample**: each run at `⌈L / spacing⌉` equal arc-length steps, so
//!    points are at most `spacing` apart, corners and stroke ends are kept
//!    exactly, and no short step is left at a run's end. "At most" is
//!    checked, not assumed: the arc-length table places samples only to
//!    about 1e-5 relative, so a run whose longest chord exceeds
//!    `spacing (1 + 1e-6)` is resampled with one step more until none does.
//!
//! A stroke that thins to one point is a dot and stays a single point. A
//! closed stroke with corners starts at its first corner (a seam hides best
//! there); without corners it starts where the file starts it.

use crate::spline::Spline;
use crate::strokes::Stroke;

type P = [f64; 2];

/// Euclidean distance; `sqrt` of the sum rather than `hypot`, which costs a
/// quarter of the load time and guards against overflow our lengths never
/// reach.
pub(crate) fn dist(a: P, b: P) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    (dx * dx + dy * dy).sqrt()
}

/// Smoothing parameters (already validated by the caller).
#[derive(Clone, Copy, Debug)]
pub struct SmoothParams {
    /// Resampling spacing, m.
    pub spacing: f64,
    /// Turning angle above which a vertex is a corner, radians.
    pub corner_angle: f64,
}

/// Smooths one polyline. `closed` polylines do not repeat their start.
pub fn smooth(points: &[P], closed: bool, source: String, params: SmoothParams) -> Stroke {
    let gap = params.spacing / 4.0;
    let thinned = thin(points, closed, gap);
    if thinned.len() == 1 {
        return Stroke {
            points: thinned,
            closed: false,
            corners: Vec::new(),
            source,
        };
    }
    let closed = closed && thinned.len() >= 2;
    let dense = densify(&thinned, closed, params.spacing);
    let corners = find_corners(&dense, closed, params.spacing / 2.0, params.corner_angle);
    let seam_is_corner = closed && !corners.is_empty();
    let (points, corner_idx) = match (closed, corners.is_empty()) {
        (true, true) if dense.len() >= 3 => closed_smooth(&dense, params.spacing),
        (true, _) => {
            // Start at the first corner (the seam hides best there) and treat
            // the outline as an open run from it back to itself.
            let c0 = corners.first().copied().unwrap_or(0);
            let open: Vec<P> = dense[c0..].iter().chain(&dense[..=c0]).copied().collect();
            let n = dense.len();
            let mut cs: Vec<usize> = corners.iter().map(|&c| (c + n - c0) % n).collect();
            cs.push(n);
            cs.sort_unstable();
            open_smooth(&open, &cs, params.spacing)
        }
        (false, _) => {
            let mut cs = corners;
            cs.push(dense.len() - 1);
            open_smooth(&dense, &cs, params.spacing)
        }
    };
    let mut corners: Vec<u32> = corner_idx.into_iter().map(|i| i as u32).collect();
    if seam_is_corner {
        corners.insert(0, 0);
        corners.push((points.len() - 1) as u32);
    }
    Stroke {
        points,
        closed,
        corners,
        source,
    }
}

/// Step 1. Keeps the first and last point; for a closed polyline also drops
/// trailing points too close to the start.
fn thin(points: &[P], closed: bool, gap: f64) -> Vec<P> {
    let mut out: Vec<P> = Vec::with_capacity(points.len());
    let Some((&first, rest)) = points.split_first() else {
        return out;
    };
    out.push(first);
    for &p in rest {
        if dist(p, out[out.len() - 1]) >= gap {
            out.push(p);
        }
    }
    let last = points[points.len() - 1];
    if closed {
        while out.len() > 1 && dist(out[out.len() - 1], first) < gap {
            out.pop();
        }
    } else if out[out.len() - 1] != last {
        // The end must stay put: it replaces the last kept point unless that
        // is the start.
        if out.len() > 1 {
            out.pop();
        }
        if dist(last, out[out.len() - 1]) > 0.0 {
            out.push(last);
        }
    }
    out
}

/// Step 2. Splits segments (and the closing one) longer than `spacing`.
fn densify(points: &[P], closed: bool, spacing: f64) -> Vec<P> {
    let mut out = Vec::with_capacity(points.len());
    let n = points.len();
    let segments = if closed { n } else { n - 1 };
    for i in 0..segments {
        let (a, b) = (points[i], points[(i + 1) % n]);
        let pieces = (dist(a, b) / spacing - 1e-6).ceil().max(1.0) as usize;
        for k in 0..pieces {
            let f = k as f64 / pieces as f64;
            out.push([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
        }
    }
    if !closed {
        out.push(points[n - 1]);
    }
    out
}

/// Step 3. Corner indices, ascending.
fn find_corners(points: &[P], closed: bool, window: f64, threshold: f64) -> Vec<usize> {
    let n = points.len();
    let turn: Vec<f64> = (0..n).map(|i| turning(points, closed, i, window)).collect();
    let mut corners = Vec::new();
    for i in 0..n {
        if turn[i] <= threshold {
            continue;
        }
        // Non-maximum suppression within the window; ties go to the earlier.
        let beats = |j: usize, earlier: bool| {
            if earlier {
                turn[j] >= turn[i]
            } else {
                turn[j] > turn[i]
            }
        };
        let mut dominated = false;
        for dir in [-1isize, 1] {
            let mut j = i;
            let mut along = 0.0;
            while let Some(next) = step(j, dir, n, closed) {
                along += dist(points[j], points[next]);
                if along >= window || next == i {
                    break;
                }
                j = next;
                let earlier = if closed { dir < 0 } else { j < i };
                if beats(j, earlier) {
                    dominated = true;
                }
            }
        }
        if !dominated {
            corners.push(i);
        }
    }
    corners
}

fn step(j: usize, dir: isize, n: usize, closed: bool) -> Option<usize> {
    let k = j as isize + dir;
    if closed {
        Some(k.rem_euclid(n as isize) as usize)
    } else if (0..n as isize).contains(&k) {
        Some(k as usize)
    } else {
        None
    }
}

/// Turning angle at `i` between the chords from the point about `window`
/// behind and to the point about `window` ahead (0 at open ends).
fn turning(points: &[P], closed: bool, i: usize, window: f64) -> f64 {
    let n = points.len();
    let reach = |dir: isize| {
        let mut j = i;
        let mut along = 0.0;
        while let Some(next) = step(j, dir, n, closed) {
            along += dist(points[j], points[next]);
            j = next;
            if along >= window || j == i {
                break;
            }
        }
        j
    };
    let (back, ahead) = (reach(-1), reach(1));
    if back == i || ahead == i {
        return 0.0;
    }
    let (p, a, b) = (points[i], points[back], points[ahead]);
    let u = [p[0] - a[0], p[1] - a[1]];
    let v = [b[0] - p[0], b[1] - p[1]];
    let cross = u[0] * v[1] - u[1] * v[0];
    let dot = u[0] * v[0] + u[1] * v[1];
    cross.atan2(dot).abs()
}

/// Steps 4–5 for runs `[0, cs[0]], [cs[0], cs[1]], …`; `cs` ends with the
/// last index. Returns the points and the output indices of the interior
/// run boundaries (the corners).
fn open_smooth(points: &[P], cs: &[usize], spacing: f64) -> (Vec<P>, Vec<usize>) {
    let mut out = vec![points[0]];
    let mut corners = Vec::new();
    let mut start = 0;
    for &end in cs {
        if end == start {
            continue;
        }
        if start > 0 {
            corners.push(out.len() - 1);
        }
        let spline = Spline::natural(&points[start..=end]);
        out.extend_from_slice(&resample_within(&spline, spacing, 1)[1..]);
        start = end;
    }
    (out, corners)
}

/// Steps 4–5 for a closed stroke without corners.
fn closed_smooth(points: &[P], spacing: f64) -> (Vec<P>, Vec<usize>) {
    let spline = Spline::periodic(points);
    (resample_within(&spline, spacing, 3), Vec::new())
}

/// Relative slack on the spacing: usvg's f32 transforms make a 40 mm line
/// 40.000001 mm, which should still take 40 steps of 1 mm.
const SLACK: f64 = 1e-6;

/// Step 5 for one spline: at least `min_steps` equal arc-length steps, and
/// as few as keep every chord within `spacing (1 + SLACK)`. The first guess
/// `⌈L / spacing⌉` can miss by ~1e-5 relative where the spline's speed
/// changes fast within one table chord (a tight bend between knots), so
/// the bound is checked and the run resampled with one more step if needed
/// (the test suite's `step > spacing` failure, issue 9).
fn resample_within(spline: &Spline, spacing: f64, min_steps: usize) -> Vec<P> {
    let limit = spacing * (1.0 + SLACK);
    // A NaN or infinite chord (coordinates that overflow) never fits; it is not
    // this loop's to report, and must not make it spin.
    let fits = |d: f64| d <= limit || !d.is_finite();
    let mut extra = 0;
    loop {
        let out = spline.resample(|len| steps_for(len, spacing).max(min_steps) + extra);
        if out.windows(2).all(|w| fits(dist(w[0], w[1]))) {
            return out;
        }
        extra += 1;
    }
}

fn steps_for(length: f64, spacing: f64) -> usize {
    (length / spacing - SLACK).ceil().max(1.0) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    const PARAMS: SmoothParams = SmoothParams {
        spacing: 1.0,
        corner_angle: 35f64 * std::f64::consts::PI / 180.0,
    };

    fn max_step(points: &[P]) -> f64 {
        points
            .windows(2)
            .map(|w| dist(w[0], w[1]))
            .fold(0.0, f64::max)
    }

    #[test]
    fn thinning_keeps_ends() {
        let pts = [[0.0, 0.0], [0.1, 0.0], [0.5, 0.0], [0.55, 0.0], [0.6, 0.0]];
        assert_eq!(thin(&pts, false, 0.25), vec![[0.0, 0.0], [0.6, 0.0]]);
        assert_eq!(
            thin(&[[1.0, 1.0], [1.0, 1.0]], false, 0.25),
            vec![[1.0, 1.0]]
        );
    }

    #[test]
    fn square_keeps_its_four_corners() {
        let sq = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let s = smooth(&sq, true, "sq".into(), PARAMS);
        assert!(s.closed);
        assert_eq!(s.points.first(), s.points.last());
        assert_eq!(s.points.len(), 41);
        assert_eq!(s.corners, vec![0, 10, 20, 30, 40]);
        for &c in &s.corners {
            let p = s.points[c as usize];
            assert!(sq.iter().any(|q| dist(*q, p) < 1e-12), "corner {p:?} moved");
        }
        // Straight sides stay straight.
        for p in &s.points {
            let on_side = [p[0], p[1], 10.0 - p[0], 10.0 - p[1]]
                .iter()
                .any(|d| d.abs() < 1e-9);
            assert!(on_side, "{p:?} off the square");
        }
    }

    #[test]
    fn jitter_is_not_a_corner() {
        // A straight line sampled every 0.3 with ±0.05 alternating jitter.
        let pts: Vec<P> = (0..40)
            .map(|i| [0.3 * i as f64, if i % 2 == 0 { 0.05 } else { -0.05 }])
            .collect();
        let s = smooth(&pts, false, "j".into(), PARAMS);
        assert!(s.corners.is_empty(), "{:?}", s.corners);
        assert!(s.points.iter().all(|p| p[1].abs() <= 0.06));
    }

    #[test]
    fn open_ends_stay_put_and_spacing_holds() {
        let pts: Vec<P> = (0..=20)
            .map(|i| {
                let a = i as f64 / 20.0 * 3.0;
                [10.0 * a.cos(), 10.0 * a.sin()]
            })
            .collect();
        let s = smooth(&pts, false, "arc".into(), PARAMS);
        assert_eq!(s.points[0], pts[0]);
        assert_eq!(*s.points.last().unwrap(), pts[20]);
        assert!(max_step(&s.points) <= 1.0 + 1e-9);
        assert!(s.corners.is_empty());
    }

    #[test]
    fn a_point_is_a_dot() {
        let s = smooth(&[[2.0, 3.0], [2.0, 3.0]], true, "dot".into(), PARAMS);
        assert_eq!(s.points, vec![[2.0, 3.0]]);
        assert!(!s.closed);
    }

    #[test]
    fn hairpin_is_one_corner() {
        let s = smooth(
            &[[0.0, 0.0], [5.0, 0.0], [0.0, 0.01]],
            false,
            "v".into(),
            PARAMS,
        );
        assert_eq!(s.corners.len(), 1);
        assert_eq!(s.points[s.corners[0] as usize], [5.0, 0.0]);
    }
}
