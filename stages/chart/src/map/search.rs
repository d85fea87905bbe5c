//! The fit-inside placement search (issue 11): the largest pattern, and
//! where it goes, whose every point lies inside a chart with a margin.
//!
//! The pattern, turned as it will be placed and centred on its bounding-box
//! centre, is a set of offsets q_k at unit scale; a placement is a centre c
//! and a UV scale s, putting point k at c + s·q_k. It fits when every point
//! is at least s·μ inside the chart (μ: `placement.margin` times the placed
//! pattern's larger side, per unit scale). With d the signed distance to the
//! chart boundary that is the max-min problem
//!
//! ```text
//!     largest s  such that  max_c  min_k  d(c + s·q_k) − s·μ  ≥ 0,
//! ```
//!
//! solved by bisection on s, each step asking whether some centre gives a
//! non-negative value. That inner search scans candidate centres on the
//! distance field's grid (every other node of the chart's bounding box:
//! the pattern's centre need not lie inside the chart, e.g. a ring around a
//! hole) with branch and bound (a candidate is dropped as soon as one point
//! is worse than the best so far; points are tried farthest from the centre
//! first, the ones that fail first), then refines the best by a compass
//! search down to 1/16 of a cell.
//!
//! The real points, not the hull, are tested: on a non-convex chart or one
//! with a hole the hull is not inside when the pattern is. For speed the
//! bisection uses a thinned subset (one point per cell of 1/64 of the
//! pattern's diagonal), with the margin widened by the largest distance
//! from a dropped point to its kept one, so a subset that fits implies that
//! every point fits (d is 1-Lipschitz). The scale is then polished with all
//! points at the found centre, and the answer verified exactly: every point
//! located in a chart triangle by the same point location that lifts it
//! (a point on the boundary within rounding is inside) and no boundary edge
//! closer than the margin ([`EdgeGrid::clear`]). Should the field's
//! approximation make that fail, the scale shrinks by 1 % until it holds.

use super::field::{DistanceField, EdgeGrid};
use super::locate::{Locator, bbox};

/// Bisection steps on the scale: 2⁻¹² of the upper bound.
const BISECTIONS: usize = 12;

/// Thinning cell, as a fraction of the pattern's diagonal.
const THIN: f64 = 1.0 / 64.0;

/// The pattern as the search sees it: offsets from its bounding-box centre
/// in pattern units, before rotation.
pub(crate) struct Shape {
    /// Every point, in stroke order (for the exact test: consecutive points
    /// are close, so point location walks from the last one).
    ordered: Vec<[f64; 2]>,
    /// Every point, farthest from the centre first.
    all: Vec<[f64; 2]>,
    /// The thinned subset, farthest first.
    coarse: Vec<[f64; 2]>,
    /// Largest distance from a point to its kept one, pattern units.
    coarse_slack: f64,
}

impl Shape {
    /// `points` (pattern plane) relative to `centre`.
    pub fn new(points: &[[f64; 2]], centre: [f64; 2]) -> Shape {
        let ordered: Vec<[f64; 2]> = points
            .iter()
            .map(|p| [p[0] - centre[0], p[1] - centre[1]])
            .collect();
        let (lo, hi) = bbox(&ordered);
        let diag = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        let cell = THIN * diag;
        // Farthest first, ties in the given order (the keys computed once:
        // a comparison sort that takes `hypot` per comparison was a third
        // of an anchored map).
        let far_first = |v: Vec<[f64; 2]>| -> Vec<[f64; 2]> {
            let mut keyed: Vec<(f64, usize)> = v
                .iter()
                .enumerate()
                .map(|(i, q)| (q[0].hypot(q[1]), i))
                .collect();
            keyed.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
            keyed.into_iter().map(|(_, i)| v[i]).collect()
        };
        let all = far_first(ordered.clone());
        let (coarse, coarse_slack) = if cell > 0.0 {
            let key = |p: &[f64; 2]| {
                (
                    ((p[1] - lo[1]) / cell).floor() as i64,
                    ((p[0] - lo[0]) / cell).floor() as i64,
                )
            };
            // The first point (stroke order) of every occupied cell.
            let mut keyed: Vec<((i64, i64), usize)> = ordered
                .iter()
                .enumerate()
                .map(|(i, p)| (key(p), i))
                .collect();
            keyed.sort_unstable();
            let mut kept = Vec::new();
            let mut last = None;
            for (k, i) in keyed {
                if last != Some(k) {
                    kept.push(ordered[i]);
                    last = Some(k);
                }
            }
            (kept, cell * std::f64::consts::SQRT_2)
        } else {
            (ordered.clone(), 0.0)
        };
        let coarse = far_first(coarse);
        Shape {
            ordered,
            all,
            coarse,
            coarse_slack,
        }
    }
}

/// The shape turned by θ and mirrored as it will be placed.
pub(crate) struct Turned {
    ordered: Vec<[f64; 2]>,
    all: Vec<[f64; 2]>,
    coarse: Vec<[f64; 2]>,
    coarse_slack: f64,
    /// Required clearance per unit scale (μ).
    margin: f64,
}

impl Turned {
    /// `shape` by the linear part of the placement, F·R(θ) (unit scale),
    /// with clearance `margin` per unit scale.
    pub fn new(shape: &Shape, m: [[f64; 2]; 2], margin: f64) -> Turned {
        let turn = |v: &[[f64; 2]]| -> Vec<[f64; 2]> {
            v.iter()
                .map(|d| {
                    [
                        m[0][0] * d[0] + m[0][1] * d[1],
                        m[1][0] * d[0] + m[1][1] * d[1],
                    ]
                })
                .collect()
        };
        Turned {
            ordered: turn(&shape.ordered),
            all: turn(&shape.all),
            coarse: turn(&shape.coarse),
            coarse_slack: shape.coarse_slack,
            margin,
        }
    }

    /// Clearance per unit scale the exact test asks for.
    pub fn margin(&self) -> f64 {
        self.margin
    }
}

/// Which points a test uses.
#[derive(Clone, Copy)]
enum Points {
    Coarse,
    All,
}

/// One chart, ready for the search.
pub(crate) struct Fitter<'a> {
    field: DistanceField,
    edges: EdgeGrid<'a>,
    loc: &'a Locator<'a>,
}

/// A placement that fits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Fit {
    /// UV centre c.
    pub centre: [f64; 2],
    /// UV scale s.
    pub scale: f64,
}

impl<'a> Fitter<'a> {
    /// The chart with boundary `edges` and point location `loc`.
    pub fn new(edges: &'a [[[f64; 2]; 2]], loc: &'a Locator<'a>) -> Fitter<'a> {
        Fitter {
            field: DistanceField::new(edges),
            edges: EdgeGrid::new(edges),
            loc,
        }
    }

    /// The chart's deepest grid node: the centre of its largest inscribed
    /// disc, to the grid's resolution.
    pub fn deepest(&self) -> [f64; 2] {
        self.field
            .inside_nodes(1)
            .fold(([0.0; 2], f64::NEG_INFINITY), |best, (p, d)| {
                if d > best.1 { (p, d) } else { best }
            })
            .0
    }

    /// min_k d(c + s·q_k) − s·need − slack, stopping early once below
    /// `floor`.
    fn value(&self, t: &Turned, which: Points, c: [f64; 2], s: f64, floor: f64) -> f64 {
        let (pts, need) = match which {
            Points::Coarse => (&t.coarse, t.margin + t.coarse_slack),
            Points::All => (&t.all, t.margin),
        };
        let offset = s * need + self.field.slack();
        let mut worst = f64::INFINITY;
        for q in pts {
            let v = self.field.at([c[0] + s * q[0], c[1] + s * q[1]]) - offset;
            if v < worst {
                worst = v;
                // −∞ (a point off the grid) cannot get worse: without this a
                // centre off the chart read every point while the best so
                // far was still −∞.
                if worst < floor || worst == f64::NEG_INFINITY {
                    break;
                }
            }
        }
        worst
    }

    /// The centre of largest value at scale `s` (branch and bound over the
    /// grid, then a compass search); returns early with the first centre
    /// whose value reaches `enough`.
    fn best_centre(
        &self,
        t: &Turned,
        which: Points,
        s: f64,
        warm: Option<[f64; 2]>,
        enough: f64,
    ) -> ([f64; 2], f64) {
        let mut best = ([0.0; 2], f64::NEG_INFINITY);
        // Candidates whose value is below `floor` are dropped as soon as one
        // point shows it (their value is then not exact, so never kept).
        let try_at = |c: [f64; 2], best: &mut ([f64; 2], f64), floor: f64| {
            let f = best.1.max(floor);
            let v = self.value(t, which, c, s, f);
            if v >= f && v > best.1 {
                *best = (c, v);
            }
        };
        let mut floor = f64::NEG_INFINITY;
        if let Some(c) = warm {
            try_at(c, &mut best, floor);
            if best.1 >= enough {
                return best;
            }
        } else {
            // Without a warm start the scan began with nothing to compare
            // with, so every centre until a good one read many points. The
            // value of one scanned node (the deepest of the stride) is a
            // floor that drops nothing the scan could return: the answer is
            // the first node reaching `enough` or, when none does, the
            // first of the largest value, which is at least that node's.
            if let Some((c, _)) = self.field.inside_nodes(2).fold(None, |b, (p, d)| match b {
                Some((_, bd)) if bd >= d => b,
                _ => Some((p, d)),
            }) {
                floor = self.value(t, which, c, s, f64::NEG_INFINITY).min(enough);
            }
        }
        for c in self.field.grid_nodes(2) {
            try_at(c, &mut best, floor);
            if best.1 >= enough {
                return best;
            }
        }
        if best.1 == f64::NEG_INFINITY {
            return best;
        }
        let mut step = self.field.spacing();
        const H: f64 = std::f64::consts::FRAC_1_SQRT_2;
        let dirs = [
            [1.0, 0.0],
            [-1.0, 0.0],
            [0.0, 1.0],
            [0.0, -1.0],
            [H, H],
            [-H, H],
            [H, -H],
            [-H, -H],
        ];
        while step > self.field.spacing() / 16.0 && best.1 < enough {
            let from = best.0;
            for d in dirs {
                try_at(
                    [from[0] + step * d[0], from[1] + step * d[1]],
                    &mut best,
                    floor,
                );
            }
            if best.0 == from {
                step *= 0.5;
            }
        }
        best
    }

    /// The largest placement at most `s_max` (none when not even a tiny
    /// pattern fits: a chart thinner than the field's resolution).
    pub fn largest(&self, t: &Turned, s_max: f64) -> Option<Fit> {
        let (c, v) = self.best_centre(t, Points::Coarse, s_max, None, 0.0);
        let (mut lo, centre) = if v >= 0.0 {
            (s_max, c)
        } else {
            let deep = self.deepest();
            if self.field.at(deep) <= self.field.slack() {
                return None;
            }
            let (mut lo, mut hi, mut centre) = (0.0, s_max, deep);
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                let (c, v) = self.best_centre(t, Points::Coarse, mid, Some(centre), 0.0);
                if v >= 0.0 {
                    (lo, centre) = (mid, c);
                } else {
                    hi = mid;
                }
            }
            (lo, centre)
        };
        // At the best scale, centre the pattern in what room is left.
        let centre = self.balance(t, lo, centre);
        if lo < s_max {
            lo = self.polish(t, centre, lo, s_max);
        }
        let fit = self.verified(t, Fit { centre, scale: lo })?;
        Some(self.grow(t, fit, s_max))
    }

    /// The max-min centre at scale `s`, then moved to the middle of the
    /// centres as good as it along u and along v: the max-min centre is not
    /// unique when one direction limits the pattern (a wide chart), and a
    /// user expects the pattern in the middle of its room.
    fn balance(&self, t: &Turned, s: f64, warm: [f64; 2]) -> [f64; 2] {
        let (mut c, best) = self.best_centre(t, Points::Coarse, s, Some(warm), f64::INFINITY);
        let tol = self.field.spacing() / 8.0;
        let good = |p: [f64; 2]| self.value(t, Points::Coarse, p, s, best - tol) >= best - tol;
        for axis in 0..2 {
            let reach = |sign: f64, c: [f64; 2]| {
                let at = |k: f64| {
                    let mut p = c;
                    p[axis] += sign * k;
                    p
                };
                let (mut lo, mut hi) = (0.0, self.field.spacing());
                while good(at(hi)) && hi < 1e3 * self.field.spacing() {
                    (lo, hi) = (hi, 2.0 * hi);
                }
                for _ in 0..8 {
                    let mid = 0.5 * (lo + hi);
                    if good(at(mid)) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                lo
            };
            let shift = 0.5 * (reach(1.0, c) - reach(-1.0, c));
            c[axis] += shift;
        }
        c
    }

    /// `fit` (which passes the exact test) grown by bisection on the exact
    /// test to what the field's slack hid, at most `s_max`: the field
    /// understates the room by up to its slack, which on a pattern small
    /// against the chart is a large share of the margin.
    fn grow(&self, t: &Turned, fit: Fit, s_max: f64) -> Fit {
        let reach = t.all.first().map_or(0.0, |q| q[0].hypot(q[1])) + t.margin;
        if reach <= 0.0 || fit.scale >= s_max {
            return fit;
        }
        let mut lo = fit.scale;
        let mut hi = s_max.min(lo + 2.0 * self.field.slack() / reach);
        if self.fits_exactly(t, Fit { scale: hi, ..fit }) {
            return Fit { scale: hi, ..fit };
        }
        for _ in 0..6 {
            let mid = 0.5 * (lo + hi);
            if self.fits_exactly(t, Fit { scale: mid, ..fit }) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Fit { scale: lo, ..fit }
    }

    /// The largest scale in `[lo, hi]` at centre `c` by all points.
    fn polish(&self, t: &Turned, c: [f64; 2], lo: f64, hi: f64) -> f64 {
        let (mut lo, mut hi) = (lo, hi);
        if self.value(t, Points::All, c, hi, 0.0) >= 0.0 {
            return hi;
        }
        for _ in 0..8 {
            let mid = 0.5 * (lo + hi);
            if self.value(t, Points::All, c, mid, 0.0) >= 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// A centre at which scale `s` fits, the one with most room.
    pub fn at_scale(&self, t: &Turned, s: f64) -> Option<Fit> {
        let (c, v) = self.best_centre(t, Points::Coarse, s, None, f64::INFINITY);
        let centre = if v >= 0.0 {
            c
        } else {
            let (c, v) = self.best_centre(t, Points::All, s, Some(c), 0.0);
            if v < 0.0 {
                return None;
            }
            c
        };
        let fit = Fit { centre, scale: s };
        self.fits_exactly(t, fit).then_some(fit)
    }

    /// The largest scale at most `s_max` that fits at centre `c`.
    pub fn largest_at(&self, t: &Turned, c: [f64; 2], s_max: f64) -> Option<Fit> {
        let (mut lo, mut hi) = (0.0, s_max);
        if self.value(t, Points::All, c, s_max, 0.0) >= 0.0 {
            lo = s_max;
        } else {
            for _ in 0..BISECTIONS + 8 {
                let mid = 0.5 * (lo + hi);
                if self.value(t, Points::All, c, mid, 0.0) >= 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
        }
        if lo == 0.0 {
            return None;
        }
        let fit = self.verified(
            t,
            Fit {
                centre: c,
                scale: lo,
            },
        )?;
        Some(self.grow(t, fit, s_max))
    }

    /// The centre nearest to `a` at which scale `s` fits: grid nodes by
    /// distance from `a`, the first that fits exactly, then a bisection on
    /// the exact test along the way back to `a`.
    pub fn nearest(&self, t: &Turned, a: [f64; 2], s: f64) -> Option<Fit> {
        let mut nodes: Vec<[f64; 2]> = self.field.grid_nodes(1).collect();
        let d2 = |p: &[f64; 2]| (p[0] - a[0]).powi(2) + (p[1] - a[1]).powi(2);
        nodes.sort_by(|p, q| d2(p).total_cmp(&d2(q)));
        let at = |k: f64, c: [f64; 2]| Fit {
            centre: [a[0] + k * (c[0] - a[0]), a[1] + k * (c[1] - a[1])],
            scale: s,
        };
        let c = nodes.into_iter().find(|&c| {
            self.value(t, Points::All, c, s, 0.0) >= -2.0 * self.field.slack()
                && self.fits_exactly(t, at(1.0, c))
        })?;
        let (mut near, mut far) = (0.0, 1.0);
        for _ in 0..12 {
            let mid = 0.5 * (near + far);
            if self.fits_exactly(t, at(mid, c)) {
                far = mid;
            } else {
                near = mid;
            }
        }
        Some(at(far, c))
    }

    /// `fit`, shrunk by 1 % steps until it passes the exact test.
    fn verified(&self, t: &Turned, fit: Fit) -> Option<Fit> {
        let mut fit = fit;
        for _ in 0..30 {
            if self.fits_exactly(t, fit) {
                return Some(fit);
            }
            fit.scale *= 0.99;
        }
        None
    }

    /// Every point located in a chart triangle and clear of the boundary by
    /// the margin.
    ///
    /// A point tested this way also gives a disc around it that holds no
    /// boundary edge ([`EdgeGrid::clearance`], exact): that open disc lies
    /// inside the chart (it holds an inside point and meets no boundary
    /// edge; the chart does not fold, `check_chart`). So a following point
    /// in that disc is in a triangle without being located, and one whose
    /// margin disc lies in it also clears every boundary edge (triangle
    /// inequality) without being tested. Points are located only when they
    /// leave the last disc, which a dense pattern seldom does; the answer
    /// is the same as locating and testing every point.
    pub fn fits_exactly(&self, t: &Turned, fit: Fit) -> bool {
        // Relative safety on the disc tests, far above rounding.
        const SAFE: f64 = 1.0 + 1e-9;
        let r = fit.scale * t.margin;
        let mut hint = None;
        // The last disc: centre, and the squared distances from it within
        // which a point passes (its margin disc inside) or is inside.
        let mut safe: Option<([f64; 2], f64, f64)> = None;
        for q in &t.ordered {
            let p = [
                fit.centre[0] + fit.scale * q[0],
                fit.centre[1] + fit.scale * q[1],
            ];
            let mut inside = false;
            if let Some((c, pass2, inside2)) = safe {
                let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2);
                if d2 < pass2 {
                    continue;
                }
                inside = d2 < inside2;
            }
            if !inside {
                match self.loc.locate_near(p, hint) {
                    Some(hit) => hint = Some(hit.tri),
                    None => return false,
                }
            }
            // Look as far as the field says the boundary is, and a cell more.
            let reach = self.field.at(p).max(0.0) + 2.0 * self.field.spacing();
            let room = self.edges.clearance(p, reach);
            if room < r && !self.edges.clear(p, r) {
                return false;
            }
            safe = (room > 0.0).then(|| {
                let pass = (room / SAFE - r).max(0.0);
                (p, pass * pass, (room / SAFE).powi(2))
            });
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::field::boundary_segments;

    /// A `n × n` grid of squares over `[0, size]²` without the faces whose
    /// centre `drop` rejects.
    fn chart(
        n: usize,
        size: f64,
        drop: impl Fn([f64; 2]) -> bool,
    ) -> (Vec<[f64; 2]>, Vec<[u32; 3]>) {
        let mut uv = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                uv.push([size * i as f64 / n as f64, size * j as f64 / n as f64]);
            }
        }
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let c = [
                    size * (i as f64 + 0.5) / n as f64,
                    size * (j as f64 + 0.5) / n as f64,
                ];
                if !drop(c) {
                    tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                    tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
        }
        (uv, tris)
    }

    const IDENTITY: [[f64; 2]; 2] = [[1.0, 0.0], [0.0, 1.0]];

    /// The outline of the unit square, densely sampled.
    fn square_outline() -> Vec<[f64; 2]> {
        let mut pts = Vec::new();
        for k in 0..100 {
            let t = k as f64 / 100.0;
            pts.extend([[t, 0.0], [1.0, t], [1.0 - t, 1.0], [0.0, 1.0 - t]]);
        }
        pts
    }

    #[test]
    fn a_square_in_an_l_goes_into_one_arm_at_the_arms_width() {
        // The L: [0, 1]² without [0.5, 1]². The largest square inside is
        // 0.5 wide (an arm's width); the bounding-box fit would be 1 wide
        // and cover the missing quarter.
        let (uv, tris) = chart(20, 1.0, |c| c[0] > 0.5 && c[1] > 0.5);
        let edges = boundary_segments(&uv, &tris);
        let loc = Locator::new(&uv, &tris);
        let f = Fitter::new(&edges, &loc);
        let shape = Shape::new(&square_outline(), [0.5, 0.5]);
        let t = Turned::new(&shape, IDENTITY, 0.0);
        let fit = f.largest(&t, 1.0).unwrap();
        assert!(fit.scale <= 0.5 + 1e-9, "{fit:?}");
        assert!(fit.scale >= 0.47, "within the field's resolution: {fit:?}");
        assert!(f.fits_exactly(&t, fit));
        // Every point of the placed square is inside the L.
        for q in &t.ordered {
            let p = [
                fit.centre[0] + fit.scale * q[0],
                fit.centre[1] + fit.scale * q[1],
            ];
            assert!(
                !(p[0] > 0.5 + 1e-9 && p[1] > 0.5 + 1e-9),
                "{p:?} in the missing quarter"
            );
        }
        // The convex hull of the pattern would have said the same here; an
        // L-shaped pattern shows that the real points are tested: it fits
        // the L at full size, where its hull (the square) does not.
        let l_pattern: Vec<[f64; 2]> = (0..=100)
            .map(|k| [0.25, k as f64 / 100.0])
            .chain((0..=100).map(|k| [k as f64 / 100.0, 0.25]))
            .collect();
        let shape = Shape::new(&l_pattern, [0.5, 0.5]);
        let t = Turned::new(&shape, IDENTITY, 0.0);
        let fit = f.largest(&t, 0.9).unwrap();
        assert!(fit.scale >= 0.85, "{fit:?}");
    }

    #[test]
    fn a_ring_goes_around_a_hole() {
        // The square [0, 1]² with the hole [0.4, 0.6]²: a circle of
        // radius 0.3 around the hole fits (its centre is in the hole), a
        // disc of that size would not.
        let (uv, tris) = chart(20, 1.0, |c| {
            (0.4..0.6).contains(&c[0]) && (0.4..0.6).contains(&c[1])
        });
        let edges = boundary_segments(&uv, &tris);
        let loc = Locator::new(&uv, &tris);
        let f = Fitter::new(&edges, &loc);
        let circle: Vec<[f64; 2]> = (0..200)
            .map(|k| {
                let a = k as f64 / 200.0 * std::f64::consts::TAU;
                [a.cos(), a.sin()]
            })
            .collect();
        let shape = Shape::new(&circle, [0.0, 0.0]);
        let t = Turned::new(&shape, IDENTITY, 0.02);
        let fit = f.at_scale(&t, 0.3).expect("the ring fits around the hole");
        assert!(f.fits_exactly(&t, fit));
        let d = (fit.centre[0] - 0.5).hypot(fit.centre[1] - 0.5);
        assert!(d < 0.1 + 1e-9, "around the hole: {fit:?}");
        // A filled disc of that size does not fit anywhere (its convex hull
        // is the circle's, so a hull test could not tell the two apart).
        let disc: Vec<[f64; 2]> = (-20..=20)
            .flat_map(|i| (-20..=20).map(move |j| [i as f64 / 20.0, j as f64 / 20.0]))
            .filter(|p| p[0].hypot(p[1]) <= 1.0)
            .collect();
        let t = Turned::new(&Shape::new(&disc, [0.0, 0.0]), IDENTITY, 0.02);
        assert!(f.at_scale(&t, 0.3).is_none());
        let fit = f.largest(&t, 1.0).unwrap();
        assert!(
            fit.scale < 0.25 && fit.scale > 0.18 && f.fits_exactly(&t, fit),
            "{fit:?}"
        );
    }

    #[test]
    fn a_point_exactly_on_the_boundary_is_inside() {
        // A pattern as wide as the chart, with no margin, fits at full size:
        // its points lie on the boundary edges exactly.
        let (uv, tris) = chart(10, 1.0, |_| false);
        let edges = boundary_segments(&uv, &tris);
        let loc = Locator::new(&uv, &tris);
        let f = Fitter::new(&edges, &loc);
        let t = Turned::new(&Shape::new(&square_outline(), [0.5, 0.5]), IDENTITY, 0.0);
        let fit = Fit {
            centre: [0.5, 0.5],
            scale: 1.0,
        };
        assert!(f.fits_exactly(&t, fit));
        assert!(!f.fits_exactly(
            &t,
            Fit {
                scale: 1.0 + 1e-6,
                ..fit
            }
        ));
        // With a margin it does not, and the largest that does leaves it.
        let t = Turned::new(&Shape::new(&square_outline(), [0.5, 0.5]), IDENTITY, 0.02);
        assert!(!f.fits_exactly(&t, fit));
        let best = f.largest(&t, 1.0).unwrap();
        assert!(
            best.scale <= 1.0 / 1.04 + 1e-9 && best.scale > 0.9,
            "{best:?}"
        );
    }

    /// The exact test point by point, without the discs that skip points.
    fn fits_point_by_point(f: &Fitter, t: &Turned, fit: Fit) -> bool {
        let r = fit.scale * t.margin;
        t.ordered.iter().all(|q| {
            let p = [
                fit.centre[0] + fit.scale * q[0],
                fit.centre[1] + fit.scale * q[1],
            ];
            f.loc.locate(p).is_some() && f.edges.clear(p, r)
        })
    }

    #[test]
    fn skipping_points_inside_a_clear_disc_gives_the_same_answer() {
        // The square with a hole and the L; dense outlines and a filled
        // disc, at many centres and scales around the limit.
        let charts = [
            chart(20, 1.0, |c| {
                (0.4..0.6).contains(&c[0]) && (0.4..0.6).contains(&c[1])
            }),
            chart(20, 1.0, |c| c[0] > 0.5 && c[1] > 0.5),
        ];
        let circle: Vec<[f64; 2]> = (0..400)
            .map(|k| {
                let a = k as f64 / 400.0 * std::f64::consts::TAU;
                [0.5 * a.cos(), 0.5 * a.sin()]
            })
            .collect();
        let disc: Vec<[f64; 2]> = (-20..=20)
            .flat_map(|i| (-20..=20).map(move |j| [i as f64 / 40.0, j as f64 / 40.0]))
            .filter(|p| p[0].hypot(p[1]) <= 0.5)
            .collect();
        let mut passes = 0;
        let mut cases = 0;
        for (uv, tris) in &charts {
            let edges = boundary_segments(uv, tris);
            let loc = Locator::new(uv, tris);
            let f = Fitter::new(&edges, &loc);
            for pts in [square_outline(), circle.clone(), disc.clone()] {
                for margin in [0.0, 0.02] {
                    let t = Turned::new(&Shape::new(&pts, [0.0, 0.0]), IDENTITY, margin);
                    for i in 0..=12 {
                        for j in 0..=12 {
                            for s in [0.1, 0.2, 0.3, 0.45, 0.6] {
                                let fit = Fit {
                                    centre: [i as f64 / 12.0, j as f64 / 12.0],
                                    scale: s,
                                };
                                let want = fits_point_by_point(&f, &t, fit);
                                assert_eq!(f.fits_exactly(&t, fit), want, "{fit:?}");
                                passes += usize::from(want);
                                cases += 1;
                            }
                        }
                    }
                }
            }
        }
        assert!(passes > 100 && passes < cases - 100, "{passes} of {cases}");
    }

    #[test]
    fn the_nearest_fitting_centre_is_found_and_a_fixed_centre_is_sized() {
        let (uv, tris) = chart(20, 1.0, |_| false);
        let edges = boundary_segments(&uv, &tris);
        let loc = Locator::new(&uv, &tris);
        let f = Fitter::new(&edges, &loc);
        let t = Turned::new(&Shape::new(&square_outline(), [0.5, 0.5]), IDENTITY, 0.0);
        // A 0.4 square centred at (0.1, 0.5) sticks out; the nearest centre
        // where it fits is (0.2, 0.5).
        let near = f.nearest(&t, [0.1, 0.5], 0.4).unwrap();
        assert!(
            (near.centre[0] - 0.2).abs() < 0.02 && (near.centre[1] - 0.5).abs() < 0.02,
            "{near:?}"
        );
        // Centred at (0.1, 0.5) the largest that fits is 0.2 wide.
        let at = f.largest_at(&t, [0.1, 0.5], 1.0).unwrap();
        assert!(at.scale <= 0.2 + 1e-9 && at.scale > 0.18, "{at:?}");
    }
}
