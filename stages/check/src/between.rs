//! Limits between samples (issue 13 item 3): proven from the pieces, not
//! sampled.
//!
//! The check samples the trajectory every 5 ms and solves the arm-angle IK
//! there; between two samples the joint motion is the piece a joint
//! trajectory controller runs from their positions, velocities and
//! accelerations: the quintic Hermite polynomial through `(q, q̇, q̈)` at
//! both ends (what ros2_control's JTC interpolates when it is given all
//! three, and what [`crate::handoff`] gives it). So a piece is a
//! polynomial, and its limit use has a bound that needs no further
//! sampling:
//!
//! - written in the Bernstein basis on the piece, a polynomial lies within
//!   the range of its Bernstein coefficients (convex hull property). For the
//!   quintic through `(p0, v0, a0)` and `(p1, v1, a1)` over `h` the
//!   coefficients are `p0, p0 + h v0/5, p0 + 2h v0/5 + h² a0/20, p1 − 2h
//!   v1/5 + h² a1/20, p1 − h v1/5, p1`, and those of its derivative (a
//!   quartic) `5 (b_{i+1} − b_i) / h`: `v0, v0 + h a0/4, …, v1 − h a1/4, v1`.
//! - the hull overestimates the peak by about `h |q̈| / 4` (0.02 rad/s at
//!   5 ms and 16 rad/s², 1.4 % of the smallest velocity limit). Where that
//!   alone would cross a limit that the end values keep, the piece is
//!   halved (de Casteljau) until the hull keeps the limit or the halves are
//!   1/256 of the piece; a bound still over the limit there refuses the
//!   plan, with the time of the sub-piece.
//!
//! The positions are bounded the same way against the joint limits. The
//! torques stay sampled: they are a non-polynomial function (the dynamics)
//! of the pieces, and a rigorous bound between samples needs bounds of the
//! inertia and Coriolis terms over a box of states, which this module does
//! not attempt (the crate docs give the sampling argument that covers them).

/// One joint's motion between two samples: the quintic Hermite piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    /// Position, velocity and acceleration at the start.
    pub start: [f64; 3],
    /// Position, velocity and acceleration at the end.
    pub end: [f64; 3],
    /// Duration, s.
    pub h: f64,
}

/// The extreme of a quantity over a piece: its bound and where (as a
/// fraction of the piece) the bound was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extreme {
    /// Upper bound of the quantity over the piece.
    pub value: f64,
    /// Fraction of the piece in `[0, 1]` where the bound sits.
    pub at: f64,
}

/// Bounds of a piece from its hulls alone ([`Piece::hull_range`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HullRange {
    /// Upper bound of `|q̇|`.
    pub speed: f64,
    /// Lower bound of `q`.
    pub low: f64,
    /// Upper bound of `q`.
    pub high: f64,
}

/// Halvings before a hull over the limit is taken as the answer: 1/256 of
/// a piece (20 µs at 5 ms), where the hull is within `(h/256)² |q⃛| / 8` of
/// the polynomial.
const MAX_DEPTH: u32 = 8;

impl Piece {
    /// The position's Bernstein coefficients.
    pub fn position_hull(&self) -> [f64; 6] {
        let ([p0, v0, a0], [p1, v1, a1], h) = (self.start, self.end, self.h);
        [
            p0,
            p0 + h * v0 / 5.0,
            p0 + 2.0 * h * v0 / 5.0 + h * h * a0 / 20.0,
            p1 - 2.0 * h * v1 / 5.0 + h * h * a1 / 20.0,
            p1 - h * v1 / 5.0,
            p1,
        ]
    }

    /// The velocity's Bernstein coefficients.
    pub fn velocity_hull(&self) -> [f64; 5] {
        let b = self.position_hull();
        std::array::from_fn(|i| 5.0 * (b[i + 1] - b[i]) / self.h)
    }

    /// The hulls' range: bounds of `|q̇|` and of `q` over the piece without
    /// any halving.
    pub fn hull_range(&self) -> HullRange {
        let b = self.position_hull();
        if self.h <= 0.0 {
            let speed = self.start[1].abs().max(self.end[1].abs());
            let (low, high) = (b[0].min(b[5]), b[0].max(b[5]));
            return HullRange { speed, low, high };
        }
        let (mut step, mut low, mut high) = (0.0f64, b[0], b[0]);
        for i in 0..5 {
            step = step.max((b[i + 1] - b[i]).abs());
            low = low.min(b[i + 1]);
            high = high.max(b[i + 1]);
        }
        HullRange {
            speed: step * (5.0 / self.h),
            low,
            high,
        }
    }

    /// An upper bound of `|q̇|` over the piece, tightened where the hull
    /// alone would cross `limit` (see the module docs).
    pub fn max_speed(&self, limit: f64) -> Extreme {
        if self.h <= 0.0 {
            let value = self.start[1].abs().max(self.end[1].abs());
            return Extreme { value, at: 0.0 };
        }
        extreme(self.velocity_hull(), |x| x.abs(), limit)
    }

    /// An upper bound of `q` (`upper`) and of `−q` (`lower`) over the piece,
    /// each tightened where the hull alone would cross its limit.
    pub fn position_extremes(&self, lower: f64, upper: f64) -> (Extreme, Extreme) {
        if self.h <= 0.0 {
            let ends = [self.start[0], self.end[0]];
            let at = |value: f64| Extreme { value, at: 0.0 };
            return (at(-ends[0].min(ends[1])), at(ends[0].max(ends[1])));
        }
        let b = self.position_hull();
        (extreme(b, |x| -x, -lower), extreme(b, |x| x, upper))
    }
}

/// An upper bound of `f(x(s))` for `s ∈ [0, 1]`, `x` the polynomial with
/// Bernstein coefficients `c` and `f` convex (|x|, x or −x), halved where the
/// hull crosses `limit` but the end values do not.
fn extreme<const N: usize>(c: [f64; N], f: impl Fn(f64) -> f64 + Copy, limit: f64) -> Extreme {
    let hull = |c: &[f64; N]| {
        c.iter()
            .enumerate()
            .map(|(i, &x)| (f(x), i))
            .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a })
    };
    // the common case, a hull within the limit, without the stack
    let (value, i) = hull(&c);
    if value <= limit {
        let at = i as f64 / (N - 1) as f64;
        return Extreme { value, at };
    }
    let mut best = Extreme {
        value: f64::NEG_INFINITY,
        at: 0.0,
    };
    let mut stack = vec![(c, 0.0, 1.0, 0u32)];
    while let Some((c, s0, s1, depth)) = stack.pop() {
        let (hull, i) = hull(&c);
        let ends = f(c[0]).max(f(c[N - 1]));
        if hull <= limit || ends > limit || depth == MAX_DEPTH {
            if hull > best.value {
                let at = s0 + (s1 - s0) * i as f64 / (N - 1) as f64;
                best = Extreme { value: hull, at };
            }
            continue;
        }
        let (left, right) = split(c);
        let mid = 0.5 * (s0 + s1);
        stack.push((right, mid, s1, depth + 1));
        stack.push((left, s0, mid, depth + 1));
    }
    best
}

/// De Casteljau at `s = 1/2`: the Bernstein coefficients of both halves.
fn split<const N: usize>(c: [f64; N]) -> ([f64; N], [f64; N]) {
    let (mut left, mut right) = ([0.0; N], [0.0; N]);
    let mut row = c;
    for k in 0..N {
        left[k] = row[0];
        right[N - 1 - k] = row[N - 1 - k];
        for i in 0..N - 1 - k {
            row[i] = 0.5 * (row[i] + row[i + 1]);
        }
    }
    (left, right)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quintic itself, by its power form, for comparison.
    fn eval(p: &Piece, s: f64) -> (f64, f64) {
        let b = p.position_hull();
        let binom = [1.0, 5.0, 10.0, 10.0, 5.0, 1.0];
        let q = (0..6)
            .map(|i| binom[i] * s.powi(i as i32) * (1.0 - s).powi(5 - i as i32) * b[i])
            .sum();
        let c = p.velocity_hull();
        let binom4 = [1.0, 4.0, 6.0, 4.0, 1.0];
        let v = (0..5)
            .map(|i| binom4[i] * s.powi(i as i32) * (1.0 - s).powi(4 - i as i32) * c[i])
            .sum();
        (q, v)
    }

    fn pieces() -> Vec<Piece> {
        // a fixed, varied set: rest to rest, through a peak, sign changes
        let mut out = Vec::new();
        let mut x = 0.3f64;
        let mut next = || {
            x = (x * 3.7 + 0.11).fract();
            2.0 * x - 1.0
        };
        for _ in 0..200 {
            out.push(Piece {
                start: [next(), 2.0 * next(), 40.0 * next()],
                end: [next(), 2.0 * next(), 40.0 * next()],
                h: 0.005 + 0.2 * next().abs(),
            });
        }
        out
    }

    #[test]
    fn the_hull_ends_are_the_samples_and_the_interpolant_matches_them() {
        for p in pieces() {
            let (q0, v0) = eval(&p, 0.0);
            let (q1, v1) = eval(&p, 1.0);
            assert!((q0 - p.start[0]).abs() < 1e-12 && (q1 - p.end[0]).abs() < 1e-12);
            assert!((v0 - p.start[1]).abs() < 1e-12 && (v1 - p.end[1]).abs() < 1e-12);
            // the derivative of the Bernstein form is the velocity
            let e = 1e-6;
            let slope = (eval(&p, 0.5 + e).0 - eval(&p, 0.5 - e).0) / (2.0 * e * p.h);
            assert!((slope - eval(&p, 0.5).1).abs() < 1e-5 * (1.0 + slope.abs()));
        }
    }

    #[test]
    fn the_bounds_hold_at_dense_samples_and_are_tight_at_the_limit() {
        for p in pieces() {
            let dense = (0..=2000).map(|k| eval(&p, k as f64 / 2000.0));
            let (qmin, qmax, vmax) = dense.fold((f64::MAX, f64::MIN, 0.0f64), |a, (q, v)| {
                (a.0.min(q), a.1.max(q), a.2.max(v.abs()))
            });
            // a limit at the true peak: the bound must not fall below it,
            // and halving brings it close
            let speed = p.max_speed(vmax);
            assert!(speed.value >= vmax - 1e-12, "{} < {vmax}", speed.value);
            let (low, high) = p.position_extremes(qmin, qmax);
            assert!(high.value >= qmax - 1e-12 && -low.value <= qmin + 1e-12);
            let tight = p.max_speed(vmax * (1.0 + 1e-3));
            assert!(
                tight.value <= vmax * 1.002 + 1e-9,
                "{} vs peak {vmax}",
                tight.value
            );
        }
    }

    #[test]
    fn a_peak_between_samples_is_found_where_it_is() {
        // v = 0 at both ends, accelerating then braking: the peak is in the
        // middle, unseen by the samples
        let p = Piece {
            start: [0.0, 0.0, 0.0],
            end: [1.0, 0.0, 0.0],
            h: 1.0,
        };
        // the quintic smoothstep peaks at 15/8 in the middle
        let e = p.max_speed(1.0);
        assert!((1.875..1.876).contains(&e.value), "{e:?}");
        let e = p.max_speed(2.0);
        assert!(e.value >= 1.875 && e.value <= 2.0, "{e:?}");
        assert!((e.at - 0.5).abs() < 0.3, "{e:?}");
    }
}
