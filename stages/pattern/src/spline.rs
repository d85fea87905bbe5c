//! Interpolating C2 cubic splines in the plane, parameterised by chord
//! length, and their resampling at equal arc length.
//!
//! Thesis 5.2.1 interpolates the input pattern by cubic splines without
//! fixing the flavour; this module chooses:
//! - chord-length knots (the parameter grows like arc length, so equal
//!   parameter steps are nearly equal distances, and the caller's point
//!   preparation keeps knot gaps within a factor 4 of each other);
//! - natural end conditions (zero second derivative) for open runs, because a
//!   run ends at a stroke end or a corner, where no curvature is known;
//! - periodic conditions for a closed stroke without corners.
//!
//! The second derivatives `m` solve the usual tridiagonal moment equations
//! `h[i-1] m[i-1] + 2 (h[i-1] + h[i]) m[i] + h[i] m[i+1] = 6 (d[i] - d[i-1])`
//! with `d[i]` the chord slopes; the cyclic system is reduced to two
//! tridiagonal solves (Sherman–Morrison).

type P = [f64; 2];

fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1]]
}

/// Euclidean distance (`sqrt` of the sum: `hypot` is several times slower).
fn dist(a: P, b: P) -> f64 {
    let d = sub(a, b);
    (d[0] * d[0] + d[1] * d[1]).sqrt()
}

/// A spline through `points` at knots `t`, with second derivatives `m`.
#[derive(Clone, Debug)]
pub struct Spline {
    t: Vec<f64>,
    points: Vec<P>,
    m: Vec<P>,
}

impl Spline {
    /// Natural spline through `points` (at least 2, consecutive ones
    /// distinct).
    pub fn natural(points: &[P]) -> Spline {
        let t = knots(points);
        let n = points.len();
        let mut m = vec![[0.0; 2]; n];
        if n > 2 {
            let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            let (lower, diag, upper, rhs) = moment_system(points, &h, 1..n - 1);
            let inner = solve_tridiagonal(&lower, &diag, &upper, rhs);
            m[1..n - 1].copy_from_slice(&inner);
        }
        Spline {
            t,
            points: points.to_vec(),
            m,
        }
    }

    /// Periodic spline through the closed polygon `points` (at least 3,
    /// first not repeated at the end).
    pub fn periodic(points: &[P]) -> Spline {
        let mut closed = points.to_vec();
        closed.push(points[0]);
        let t = knots(&closed);
        let n = points.len();
        let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let (lower, diag, upper, rhs) = moment_system(&closed, &h, 0..n);
        let mut m = solve_cyclic(&lower, &diag, &upper, rhs);
        m.push(m[0]);
        Spline {
            t,
            points: closed,
            m,
        }
    }

    /// Position at parameter `s` in knot interval `i`.
    fn eval_in(&self, i: usize, s: f64) -> P {
        let h = self.t[i + 1] - self.t[i];
        let b = (s - self.t[i]) / h;
        let a = 1.0 - b;
        let (ca, cb) = ((a * a * a - a) * h * h / 6.0, (b * b * b - b) * h * h / 6.0);
        let (p0, p1, m0, m1) = (self.points[i], self.points[i + 1], self.m[i], self.m[i + 1]);
        [0, 1].map(|k| a * p0[k] + b * p1[k] + ca * m0[k] + cb * m1[k])
    }

    /// Samples at equal arc-length steps (to ~1e-5 relative), as many as
    /// `steps(arc length)` says (at least 1); the first and last points are
    /// exactly the end knots.
    pub fn resample(&self, steps: impl Fn(f64) -> usize) -> Vec<P> {
        const SUB: usize = 8;
        // Dense table of (parameter, cumulative length, interval).
        let intervals = self.t.len() - 1;
        let mut table: Vec<(f64, f64, usize)> = Vec::with_capacity(intervals * SUB + 1);
        table.push((0.0, 0.0, 0));
        let mut prev = self.points[0];
        let mut len = 0.0;
        for i in 0..intervals {
            for k in 1..=SUB {
                let s = self.t[i] + (self.t[i + 1] - self.t[i]) * k as f64 / SUB as f64;
                let p = if k == SUB {
                    self.points[i + 1]
                } else {
                    self.eval_in(i, s)
                };
                len += dist(p, prev);
                prev = p;
                table.push((s, len, i));
            }
        }
        let n = steps(len).max(1);
        let mut out = Vec::with_capacity(n + 1);
        out.push(self.points[0]);
        let mut j = 0;
        for k in 1..n {
            let target = len * k as f64 / n as f64;
            while table[j + 1].1 < target {
                j += 1;
            }
            let (s0, l0, _) = table[j];
            let (s1, l1, i) = table[j + 1];
            let f = if l1 > l0 {
                (target - l0) / (l1 - l0)
            } else {
                0.0
            };
            out.push(self.eval_in(i, s0 + f * (s1 - s0)));
        }
        out.push(self.points[self.points.len() - 1]);
        out
    }
}

fn knots(points: &[P]) -> Vec<f64> {
    let mut t = Vec::with_capacity(points.len());
    t.push(0.0);
    for w in points.windows(2) {
        t.push(t[t.len() - 1] + dist(w[0], w[1]));
    }
    t
}

type System = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<P>);

/// Rows `rows` of the moment equations (indices into `points`, cyclic when
/// a row needs `h[-1]`).
fn moment_system(points: &[P], h: &[f64], rows: std::ops::Range<usize>) -> System {
    let nh = h.len();
    let slope = |i: usize| {
        let d = sub(points[i + 1], points[i]);
        [d[0] / h[i], d[1] / h[i]]
    };
    let mut sys: System = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in rows {
        let before = (i + nh - 1) % nh;
        let (d0, d1) = (slope(before), slope(i));
        sys.0.push(h[before]);
        sys.1.push(2.0 * (h[before] + h[i]));
        sys.2.push(h[i]);
        sys.3.push([6.0 * (d1[0] - d0[0]), 6.0 * (d1[1] - d0[1])]);
    }
    sys
}

/// Thomas algorithm; `lower[0]` and `upper[n-1]` are ignored.
fn solve_tridiagonal(lower: &[f64], diag: &[f64], upper: &[f64], mut rhs: Vec<P>) -> Vec<P> {
    let n = diag.len();
    let mut c = vec![0.0; n];
    c[0] = upper[0] / diag[0];
    rhs[0] = rhs[0].map(|v| v / diag[0]);
    for i in 1..n {
        let denom = diag[i] - lower[i] * c[i - 1];
        c[i] = upper[i] / denom;
        let prev = rhs[i - 1];
        rhs[i] = [0, 1].map(|k| (rhs[i][k] - lower[i] * prev[k]) / denom);
    }
    for i in (0..n - 1).rev() {
        let next = rhs[i + 1];
        rhs[i] = [0, 1].map(|k| rhs[i][k] - c[i] * next[k]);
    }
    rhs
}

/// Cyclic tridiagonal system (`lower[0]` couples to the last unknown,
/// `upper[n-1]` to the first), by Sherman–Morrison.
fn solve_cyclic(lower: &[f64], diag: &[f64], upper: &[f64], rhs: Vec<P>) -> Vec<P> {
    let n = diag.len();
    let (alpha, beta) = (upper[n - 1], lower[0]);
    let gamma = -diag[0];
    let mut bb = diag.to_vec();
    bb[0] -= gamma;
    bb[n - 1] -= alpha * beta / gamma;
    let x = solve_tridiagonal(lower, &bb, upper, rhs);
    let mut u = vec![[0.0; 2]; n];
    u[0] = [gamma; 2];
    u[n - 1] = [alpha; 2];
    let z = solve_tridiagonal(lower, &bb, upper, u);
    let fact = [0, 1].map(|k| {
        (x[0][k] + beta * x[n - 1][k] / gamma) / (1.0 + z[0][k] + beta * z[n - 1][k] / gamma)
    });
    x.iter()
        .zip(&z)
        .map(|(xi, zi)| [0, 1].map(|k| xi[k] - fact[k] * zi[k]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(n: usize, r: f64) -> Vec<P> {
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                [r * a.cos(), r * a.sin()]
            })
            .collect()
    }

    #[test]
    fn two_points_give_a_straight_line() {
        let s = Spline::natural(&[[0.0, 0.0], [3.0, 4.0]]);
        let pts = s.resample(|_| 5);
        for (k, p) in pts.iter().enumerate() {
            assert!(dist(*p, [0.6 * k as f64, 0.8 * k as f64]) < 1e-12);
        }
    }

    #[test]
    fn collinear_points_stay_on_the_line() {
        let pts: Vec<P> = [0.0, 0.3, 1.0, 1.2, 3.0]
            .iter()
            .map(|&x| [x, 2.0 * x])
            .collect();
        let s = Spline::natural(&pts);
        for p in s.resample(|_| 40) {
            assert!((p[1] - 2.0 * p[0]).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn periodic_spline_reproduces_a_circle() {
        let s = Spline::periodic(&circle(24, 10.0));
        let out = s.resample(|_| 100);
        let worst = out
            .iter()
            .map(|p| (p[0].hypot(p[1]) - 10.0).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2e-4, "radial error {worst}");
        assert!(dist(out[0], out[100]) < 1e-12);
        // Equal arc length: chords all alike.
        let chords: Vec<f64> = out.windows(2).map(|w| dist(w[0], w[1])).collect();
        let (lo, hi) = chords
            .iter()
            .fold((f64::MAX, 0.0_f64), |(l, h), &c| (l.min(c), h.max(c)));
        assert!((hi - lo) / hi < 1e-4, "chords {lo}..{hi}");
    }

    #[test]
    fn natural_spline_interpolates_its_knots() {
        let pts = vec![[0.0, 0.0], [1.0, 1.0], [2.5, 0.5], [3.0, -1.0], [4.0, 0.0]];
        let s = Spline::natural(&pts);
        for i in 0..pts.len() - 1 {
            assert!(dist(s.eval_in(i, s.t[i]), pts[i]) < 1e-12);
            assert!(dist(s.eval_in(i, s.t[i + 1]), pts[i + 1]) < 1e-12);
        }
        // C2 at interior knots: second derivatives from both sides agree by
        // construction (shared m); check C1 numerically.
        for i in 1..pts.len() - 1 {
            let e = 1e-7;
            let left = sub(s.eval_in(i - 1, s.t[i]), s.eval_in(i - 1, s.t[i] - e));
            let right = sub(s.eval_in(i, s.t[i] + e), s.eval_in(i, s.t[i]));
            assert!(dist(left, right) < 1e-10, "kink at knot {i}");
        }
    }
}
