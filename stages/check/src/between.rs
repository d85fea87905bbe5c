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
//! The positions are bounded the same way against the joint limits.
//!
//! The torques are not a polynomial of the pieces but the dynamics of them,
//! `τ = M(q) q̈ + C(q, q̇) q̇ + g(q) − Jᵀ h` (2.36, 4.21), so they are bounded
//! by interval arithmetic ([`prove_torques`]): the Bernstein hulls of `q`,
//! `q̇` and `q̈` of a block of consecutive spans (all seven joints) make a
//! box of states, and the RNEA run on intervals over that box
//! ([`RobotModel::torque_bounds`]) encloses the torque of every state in
//! it. A block whose enclosure keeps every limit is proven at once; one
//! that does not is halved, down to a single span and then to halves of it
//! ([`MAX_TORQUE_DEPTH`] times, 1/64 of a span); an enclosure still over
//! the limit there refuses the plan, with the sub-span's time. Interval
//! enclosures grow with the box (and faster than it, by the wrapping of
//! interval rotations), so [`TORQUE_BLOCK`] spans are taken together: on
//! drawing motions their box is narrow, a plan whose torques stay well
//! inside the limits is proven by one evaluation per block, and the halving
//! only happens near a limit. The desired force between two samples is
//! taken within the range of its two sample values: the force law is
//! constant or a monotone ramp between any two of them.
//!
//! The check runs all of this a block of [`TORQUE_BLOCK`] spans at a time,
//! in one pass over them ([`Block`]): the ranges of the block's Bernstein
//! coefficients, joint by joint, are the largest of its pieces' hull
//! bounds, so where they keep the velocity and position limits every piece
//! does, with the same peaks, and grown by their rounding they are the box
//! of states of the torque proof. Only a block whose ranges cross a limit
//! has its spans rebuilt and judged one by one.
//!
//! Rigour: the interval operations round outward, and the boxes of states
//! are grown by a bound of the rounding of the hull coefficients they come
//! from (a few ulps of the positions, divided by the shortest piece's duration for
//! each derivative: 10⁻⁸ rad/s² at 5 ms). The velocity bounds compare
//! their hull coefficients, a few ulps from the exact ones, as they are.

use robodraw_runtime::interval::Interval;
use robodraw_runtime::{N_JOINTS, RobotModel};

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

    /// The Bernstein coefficients of `q`, `q̇` and `q̈` in one pass (each
    /// derivative's from the differences of the one before); `h` must be
    /// positive.
    pub fn hulls(&self) -> ([f64; 6], [f64; 5], [f64; 4]) {
        let b = self.position_hull();
        let (k5, k4) = (5.0 / self.h, 4.0 / self.h);
        let v: [f64; 5] = std::array::from_fn(|i| k5 * (b[i + 1] - b[i]));
        let a: [f64; 4] = std::array::from_fn(|i| k4 * (v[i + 1] - v[i]));
        (b, v, a)
    }

    /// The velocity's Bernstein coefficients.
    pub fn velocity_hull(&self) -> [f64; 5] {
        self.hulls().1
    }

    /// The acceleration's Bernstein coefficients.
    pub fn acceleration_hull(&self) -> [f64; 4] {
        self.hulls().2
    }

    /// Intervals holding `q`, `q̇` and `q̈` over the whole piece.
    pub fn state_box(&self) -> [Interval; 3] {
        let state = Block::of_piece(self).state();
        std::array::from_fn(|k| state[k][0])
    }

    /// The piece's two halves: the same polynomial on each half of the
    /// time, as the quintics through the state at the middle (de Casteljau
    /// of each derivative's coefficients).
    pub fn halves(&self) -> (Piece, Piece) {
        let mid = [
            split(self.position_hull()).0[5],
            split(self.velocity_hull()).0[4],
            split(self.acceleration_hull()).0[3],
        ];
        let h = 0.5 * self.h;
        (
            Piece {
                start: self.start,
                end: mid,
                h,
            },
            Piece {
                start: mid,
                end: self.end,
                h,
            },
        )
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

/// Spans proven together by one interval evaluation before halving
/// ([`prove_torques`]): 256 × 5 ms = 1.28 s of motion. On the example jobs
/// (61,419 samples, torques at up to 21 % of their limits) the blocks of
/// 64, 128, 256 and 512 spans took 964, 484, 246 and 138 evaluations, so
/// hardly any block was halved at any of these sizes; at 256 the proof
/// costs about one interval RNEA (20 point RNEAs) per 250 samples, ≈ 1 %
/// of the check, and a block near a limit is halved 8 times to one span.
pub const TORQUE_BLOCK: usize = 256;

/// Halvings of a single span whose enclosure crosses a limit before the
/// plan is refused: 1/64 of the span, where the enclosure is within a
/// fraction of a newton metre of the torques themselves.
pub const MAX_TORQUE_DEPTH: u32 = 6;

/// The motion of every joint between two consecutive samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span {
    /// Time of the first sample, s.
    pub t0: f64,
    /// Each joint's piece (all of the same duration).
    pub pieces: [Piece; N_JOINTS],
    /// The desired contact force's range over the span, N (signed along
    /// the pen axis, as the check's samples).
    pub force: Interval,
}

impl Span {
    /// Duration, s.
    pub fn h(&self) -> f64 {
        self.pieces[0].h
    }
}

/// A torque whose enclosure over a span stays over its limit after every
/// halving ([`prove_torques`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueOver {
    /// Start of the (sub-)span, s.
    pub t0: f64,
    /// Its end, s.
    pub t1: f64,
    /// 0-based joint.
    pub joint: usize,
    /// The bound of `|τ|` there, N m.
    pub bound: f64,
}

/// The hulls of a block of consecutive spans, joint by joint: the range of
/// all their Bernstein coefficients of `q`, `q̇` and `q̈`, and of their
/// desired force. Built span by span in one pass without intervals (it runs
/// for every joint of every span), it settles a whole block at once: its
/// `q̇` range bounds every piece's speed, its `q` range every piece's
/// position, exactly as the pieces' own hulls would (the largest of their
/// bounds), and grown by a bound of the coefficients' rounding it is the box
/// of states whose interval RNEA encloses every torque of the block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Block {
    low: [[f64; 3]; N_JOINTS],
    high: [[f64; 3]; N_JOINTS],
    force: [f64; 2],
    /// The shortest piece with a duration: the rounding of a derivative's
    /// coefficients is divided by it.
    min_h: f64,
    spans: usize,
}

impl Default for Block {
    fn default() -> Self {
        Block {
            low: [[f64::INFINITY; 3]; N_JOINTS],
            high: [[f64::NEG_INFINITY; 3]; N_JOINTS],
            force: [f64::INFINITY, f64::NEG_INFINITY],
            min_h: f64::INFINITY,
            spans: 0,
        }
    }
}

impl Block {
    /// The block of `spans`.
    pub fn of(spans: &[Span]) -> Self {
        let mut block = Block::default();
        spans.iter().for_each(|span| block.add(span));
        block
    }

    /// The hull of a single piece, as joint 0's.
    pub fn of_piece(piece: &Piece) -> Self {
        let mut block = Block::default();
        block.add_piece(0, piece);
        block
    }

    /// Adds a span.
    pub fn add(&mut self, span: &Span) {
        for (j, piece) in span.pieces.iter().enumerate() {
            self.add_piece(j, piece);
        }
        self.force = [
            self.force[0].min(span.force.lo),
            self.force[1].max(span.force.hi),
        ];
        self.spans += 1;
    }

    /// Adds joint `j`'s piece: its Bernstein coefficients, or its end
    /// values where they are exact (no duration, or the joint at rest).
    fn add_piece(&mut self, j: usize, piece: &Piece) {
        let h = piece.h;
        // the samples are finite: plain comparisons, without the NaN
        // handling of `f64::min`
        let (low, high) = (&mut self.low[j], &mut self.high[j]);
        let mut grow = |k: usize, x: f64| {
            low[k] = if x < low[k] { x } else { low[k] };
            high[k] = if x > high[k] { x } else { high[k] };
        };
        let at_rest = piece.start == piece.end && piece.start[1] == 0.0 && piece.start[2] == 0.0;
        if h <= 0.0 || at_rest {
            for k in 0..3 {
                grow(k, piece.start[k]);
                grow(k, piece.end[k]);
            }
            return;
        }
        self.min_h = self.min_h.min(h);
        let (b, v, a) = piece.hulls();
        b.into_iter().for_each(|x| grow(0, x));
        v.into_iter().for_each(|x| grow(1, x));
        a.into_iter().for_each(|x| grow(2, x));
    }

    /// Spans added.
    pub fn spans(&self) -> usize {
        self.spans
    }

    /// An upper bound of joint `j`'s `|q̇|` over the block, from the
    /// coefficients as computed (a few ulps from the exact ones).
    pub fn speed(&self, j: usize) -> f64 {
        self.low[j][1].abs().max(self.high[j][1].abs())
    }

    /// Bounds of joint `j`'s `q` over the block, as [`Block::speed`].
    pub fn position(&self, j: usize) -> (f64, f64) {
        (self.low[j][0], self.high[j][0])
    }

    /// Intervals holding every `q`, `q̇` and `q̈` (indexed so, then by
    /// joint) of the block: the coefficients' ranges grown by a bound of
    /// their rounding. Each coefficient is a few roundings of values of
    /// magnitude up to `m` away from the exact one; the differences of the
    /// derivatives divide that by the piece's duration.
    pub fn state(&self) -> [[Interval; N_JOINTS]; 3] {
        let m: [f64; N_JOINTS] = std::array::from_fn(|j| {
            self.low[j][0].abs().max(self.high[j][0].abs()) * (8.0 * f64::EPSILON)
        });
        let h = self.min_h;
        let rounding = |j: usize| match h.is_finite() {
            true => [m[j], 10.0 * m[j] / h, 100.0 * m[j] / (h * h)],
            false => [0.0; 3],
        };
        std::array::from_fn(|k| {
            std::array::from_fn(|j| {
                let r = rounding(j)[k];
                Interval::new(self.low[j][k] - r, self.high[j][k] + r)
            })
        })
    }

    /// Bounds of the torques of every state of the block.
    pub fn torque_bounds(&self, model: &RobotModel) -> [Interval; N_JOINTS] {
        let [q, qd, qdd] = self.state();
        let force = Interval::new(self.force[0], self.force[1]);
        model.torque_bounds(&q, &qd, &qdd, force)
    }
}

/// Proves that `|τ_j| ≤ limit[j]` over every span (see the module docs for
/// the method), or names the first (sub-)span and joint where it cannot.
pub fn prove_torques(
    model: &RobotModel,
    spans: &[Span],
    limit: &[f64; N_JOINTS],
) -> Result<(), TorqueOver> {
    spans
        .chunks(TORQUE_BLOCK)
        .try_for_each(|block| prove_block(model, &Block::of(block), limit, || block.to_vec()))
}

/// Proves the torques of `block`, whose spans are `spans`: at once over its
/// box of states, which settles nearly every block; only where that
/// enclosure crosses a limit are the spans (rebuilt for it) halved.
pub fn prove_block(
    model: &RobotModel,
    block: &Block,
    limit: &[f64; N_JOINTS],
    spans: impl FnOnce() -> Vec<Span>,
) -> Result<(), TorqueOver> {
    if block.spans == 0 || over(&block.torque_bounds(model), limit).is_none() {
        return Ok(());
    }
    let spans = spans();
    let (left, right) = spans.split_at(spans.len() / 2);
    prove(model, left, limit, 0)?;
    prove(model, right, limit, 0)
}

/// The first joint whose torque bound crosses its limit, and the bound.
fn over(tau: &[Interval; N_JOINTS], limit: &[f64; N_JOINTS]) -> Option<(usize, f64)> {
    (0..N_JOINTS)
        .find(|&j| tau[j].mag() > limit[j])
        .map(|j| (j, tau[j].mag()))
}

fn prove(
    model: &RobotModel,
    spans: &[Span],
    limit: &[f64; N_JOINTS],
    depth: u32,
) -> Result<(), TorqueOver> {
    let Some(first) = spans.first() else {
        return Ok(());
    };
    let Some((joint, bound)) = over(&Block::of(spans).torque_bounds(model), limit) else {
        return Ok(());
    };
    if spans.len() > 1 {
        let (left, right) = spans.split_at(spans.len() / 2);
        prove(model, left, limit, depth)?;
        return prove(model, right, limit, depth);
    }
    if depth == MAX_TORQUE_DEPTH {
        return Err(TorqueOver {
            t0: first.t0,
            t1: first.t0 + first.h(),
            joint,
            bound,
        });
    }
    let halves = first.pieces.map(|p| p.halves());
    let left = Span {
        pieces: halves.map(|h| h.0),
        ..*first
    };
    let right = Span {
        t0: first.t0 + 0.5 * first.h(),
        pieces: halves.map(|h| h.1),
        ..*first
    };
    prove(model, &[left], limit, depth + 1)?;
    prove(model, &[right], limit, depth + 1)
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
    fn the_state_box_and_the_halves_hold_the_piece() {
        for p in pieces() {
            let [q, v, a] = p.state_box();
            let (left, right) = p.halves();
            for k in 0..=200 {
                let s = k as f64 / 200.0;
                let (qs, vs) = eval(&p, s);
                assert!(q.contains(qs) && v.contains(vs), "{p:?} at {s}");
                // the halves are the same polynomial on each half
                let (half, u) = if s <= 0.5 {
                    (&left, 2.0 * s)
                } else {
                    (&right, 2.0 * s - 1.0)
                };
                let (qh, vh) = eval(half, u);
                assert!((qh - qs).abs() <= 1e-9 * (1.0 + qs.abs()), "{qh} vs {qs}");
                assert!((vh - vs).abs() <= 1e-7 * (1.0 + vs.abs()), "{vh} vs {vs}");
            }
            // q̈ at the ends is the hull's first and last coefficient
            let c = p.acceleration_hull();
            assert!((c[0] - p.start[2]).abs() <= 1e-6 * (1.0 + p.start[2].abs()));
            assert!((c[3] - p.end[2]).abs() <= 1e-6 * (1.0 + p.end[2].abs()));
            for k in 0..=200 {
                assert!(a.contains(bernstein(&c, k as f64 / 200.0)), "{p:?}");
            }
        }
    }

    /// The polynomial with Bernstein coefficients `c` at `u ∈ [0, 1]`.
    fn bernstein(c: &[f64], u: f64) -> f64 {
        let n = c.len() - 1;
        (0..=n)
            .map(|i| {
                let b = (1..=i).fold(1.0, |b, m| b * (n + 1 - m) as f64 / m as f64);
                b * u.powi(i as i32) * (1.0 - u).powi((n - i) as i32) * c[i]
            })
            .sum()
    }

    /// Spans of a motion of all seven joints: a smooth swing sampled
    /// every 5 ms, with q̇ and q̈ exact.
    fn swing(n: usize, amplitude: f64, period: f64) -> Vec<Span> {
        let w = std::f64::consts::TAU / period;
        let state = |t: f64, j: usize| {
            let (phase, base) = (j as f64 * 0.7, [0.2, 0.6, -0.3, -1.2, 0.4, 0.9, -0.2][j]);
            let (s, c) = (w * t + phase).sin_cos();
            [
                base + amplitude * s,
                amplitude * w * c,
                -amplitude * w * w * s,
            ]
        };
        (0..n)
            .map(|k| {
                let (t0, h) = (k as f64 * 0.005, 0.005);
                Span {
                    t0,
                    pieces: std::array::from_fn(|j| Piece {
                        start: state(t0, j),
                        end: state(t0 + h, j),
                        h,
                    }),
                    force: Interval::new(-4.0, -4.0),
                }
            })
            .collect()
    }

    #[test]
    fn a_drawing_motion_is_proven_and_a_limit_at_its_peak_is_found() {
        let model = RobotModel::iiwa14();
        let spans = swing(400, 0.3, 2.0);
        // the torques at 4,000 instants of the motion: their peak per joint
        let mut peak = [0.0f64; N_JOINTS];
        for span in &spans {
            for k in 0..10 {
                let u = k as f64 / 10.0;
                let (mut q, mut qd, mut qdd) = ([0.0; 7], [0.0; 7], [0.0; 7]);
                for (j, p) in span.pieces.iter().enumerate() {
                    let s = |c: &[f64]| bernstein(c, u);
                    q[j] = s(&p.position_hull());
                    qd[j] = s(&p.velocity_hull());
                    qdd[j] = s(&p.acceleration_hull());
                }
                let tau = model.rnea(&q.into(), &qd.into(), &qdd.into())
                    - model.tool_jacobian(&q.into()).transpose() * {
                        let f = model.tool_pose(&q.into()).rotation.column(2) * -4.0;
                        robodraw_runtime::nalgebra::Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
                    };
                for j in 0..N_JOINTS {
                    peak[j] = peak[j].max(tau[j].abs());
                }
            }
        }
        // the iiwa's own limits: proven
        prove_torques(&model, &spans, &model.limits().effort).unwrap();
        // limits 1 % of the iiwa's above each joint's peak (3.2 N m for
        // joints 1–2, 0.4 N m for 6–7): still proven, by halving near them
        let effort = model.limits().effort;
        let near: [f64; N_JOINTS] = std::array::from_fn(|j| peak[j] + 0.01 * effort[j]);
        prove_torques(&model, &spans, &near).unwrap();
        // 0.5 % under joint 2's peak: refused, at joint 2
        let mut limit = peak.map(|p| 2.0 * p);
        limit[1] = 0.995 * peak[1];
        let over = prove_torques(&model, &spans, &limit).unwrap_err();
        assert_eq!(over.joint, 1, "{over:?}");
        assert!(over.bound > limit[1] && over.t1 > over.t0, "{over:?}");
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
