//! The per-stage two-variable LP of TOPP-RA, solved exactly and without
//! allocation.
//!
//! At grid point `i` the pair `(u, x) = (s̈, ṡ²)` must satisfy half-planes
//! `lo ≤ a u + b x ≤ hi` (the constraint set Ω_i of Pham & Pham 2018, eq. 9,
//! and, in the backward pass, `x + 2Δ_i u ∈ K_{i+1}`, eq. 11) and bounds
//! `x_lo ≤ x ≤ x_hi`. Three questions are asked of it: the largest and the
//! smallest feasible `x` (the ends of the one-step set `Q_i(K_{i+1})`,
//! eq. 13) and, at a fixed `x`, the interval of feasible `u` (the forward
//! pass, eq. 15).
//!
//! Method — why not Seidel or a general LP: every row with `a ≠ 0` bounds `u`
//! by a line in `x`, so for a fixed `x` the feasible `u` are
//! `[L(x), U(x)]` with `U` the lower envelope of the upper lines (concave)
//! and `L` the upper envelope of the lower lines (convex). The feasible `x`
//! are where the concave, piecewise-linear `h = U − L` is ≥ 0. The largest
//! such `x` is found by a Newton walk from `x_hi` on `h`: the two lines
//! active at the current `x` give a line `T ≥ h` (they bound the envelopes
//! from the outside), so the root of `T` never overshoots the root of `h`,
//! and `T` not rising towards the other bound *proves* infeasibility. Each
//! step lands on a vertex of the feasible polygon; `h` has finitely many
//! pieces, so the walk ends, in practice after 1–3 steps of `O(rows)` each.
//! It is the dual simplex method specialised to two variables, with no
//! randomness (Seidel's algorithm needs a random order to be fast), and an
//! infeasible stage ends with at most three rows that contradict each other
//! (Helly), which the error names.

/// What a row or bound of the stage LP stands for, so that an infeasible
/// stage can say which limit it cannot keep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tag {
    /// Component `j` of second-order constraint `c`.
    Row { c: u32, j: u32 },
    /// Component `j` of first-order constraint `c`.
    Cap { c: u32, j: u32 },
    /// `x + 2Δu ∈ K_{i+1}`: the next grid point's controllable set.
    Next,
    /// `x ≥ 0` (ṡ² cannot be negative).
    NonNegative,
}

/// `u = p + r x`, one side of a row.
#[derive(Clone, Copy, Debug)]
struct Line {
    p: f64,
    r: f64,
    tag: Tag,
}

impl Line {
    fn at(&self, x: f64) -> f64 {
        self.p + self.r * x
    }
}

/// Below this `|a|` a row is taken as a bound on `x` alone: `|a u|` is then
/// negligible for any `u` a robot can reach, while `1/a` would overflow.
pub(crate) const TINY_A: f64 = 1e-200;

/// A contradiction: the rows (and bound) that no `(u, x)` satisfies together.
pub(crate) type Certificate = [Option<Tag>; 3];

/// The stage LP; its buffers are kept between stages (allocation-free once
/// they have grown to the largest stage).
#[derive(Debug, Default)]
pub(crate) struct StageLp {
    upper: Vec<Line>,
    lower: Vec<Line>,
    x_lo: f64,
    x_lo_tag: Option<Tag>,
    x_hi: f64,
    x_hi_tag: Option<Tag>,
}

impl StageLp {
    /// An empty LP with room for `rows` two-sided rows.
    pub(crate) fn with_capacity(rows: usize) -> Self {
        StageLp {
            upper: Vec::with_capacity(rows),
            lower: Vec::with_capacity(rows),
            ..Self::default()
        }
    }

    /// Starts a new stage: no rows, `0 ≤ x < ∞`.
    pub(crate) fn clear(&mut self) {
        self.upper.clear();
        self.lower.clear();
        self.x_lo = 0.0;
        self.x_lo_tag = Some(Tag::NonNegative);
        self.x_hi = f64::INFINITY;
        self.x_hi_tag = None;
    }

    /// Adds `x ≤ cap`.
    pub(crate) fn cap_x(&mut self, cap: f64, tag: Tag) {
        if cap < self.x_hi {
            self.x_hi = cap;
            self.x_hi_tag = Some(tag);
        }
    }

    fn floor_x(&mut self, floor: f64, tag: Tag) {
        if floor > self.x_lo {
            self.x_lo = floor;
            self.x_lo_tag = Some(tag);
        }
    }

    /// Adds `lo ≤ a u + b x ≤ hi` (either side may be infinite).
    pub(crate) fn row(&mut self, a: f64, b: f64, lo: f64, hi: f64, tag: Tag) {
        if a.abs() < TINY_A {
            self.x_only_row(b, lo, hi, tag);
            return;
        }
        let inv = 1.0 / a;
        let r = -b * inv;
        // dividing by a < 0 swaps the sides
        let (up, down) = if a > 0.0 { (hi, lo) } else { (lo, hi) };
        if up.is_finite() {
            self.upper.push(Line {
                p: up * inv,
                r,
                tag,
            });
        }
        if down.is_finite() {
            self.lower.push(Line {
                p: down * inv,
                r,
                tag,
            });
        }
    }

    /// `lo ≤ b x ≤ hi`.
    fn x_only_row(&mut self, b: f64, lo: f64, hi: f64, tag: Tag) {
        if b > 0.0 {
            self.cap_x(hi / b, tag);
            self.floor_x(lo / b, tag);
        } else if b < 0.0 {
            self.cap_x(lo / b, tag);
            self.floor_x(hi / b, tag);
        } else if lo > 0.0 || hi < 0.0 {
            // 0 ∉ [lo, hi]: no x at all
            self.x_hi = f64::NEG_INFINITY;
            self.x_hi_tag = Some(tag);
        }
    }

    /// The feasible `u` at `x`: `[L(x), U(x)]` (empty if `L > U`); the
    /// forward pass computes its upper end straight from the rows.
    #[cfg(test)]
    pub(crate) fn u_range(&self, x: f64) -> (f64, f64) {
        let hi = self
            .upper
            .iter()
            .map(|l| l.at(x))
            .fold(f64::INFINITY, f64::min);
        let lo = self
            .lower
            .iter()
            .map(|l| l.at(x))
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    }

    /// The largest feasible `x` (the upper end of `Q_i`, eq. 13).
    pub(crate) fn max_x(&self) -> Result<f64, Certificate> {
        self.extreme_x(1.0)
    }

    /// The smallest feasible `x` (the lower end of `Q_i`, eq. 13).
    pub(crate) fn min_x(&self) -> Result<f64, Certificate> {
        self.extreme_x(-1.0)
    }

    /// The Newton walk of the module doc: from the bound on the side `dir`
    /// (+1: `x_hi`, −1: `x_lo`) towards the other one. `x_hi` may be +∞
    /// (no first-order cap): the walk then starts from the two lines that
    /// are active as x → ∞.
    fn extreme_x(&self, dir: f64) -> Result<f64, Certificate> {
        if self.x_lo > self.x_hi {
            return Err([self.x_lo_tag, self.x_hi_tag, None]);
        }
        let (mut x, start_tag, far, far_tag) = if dir > 0.0 {
            (self.x_hi, self.x_hi_tag, self.x_lo, self.x_lo_tag)
        } else {
            (self.x_lo, self.x_lo_tag, self.x_hi, self.x_hi_tag)
        };
        debug_assert!(x < f64::INFINITY || dir > 0.0, "x_lo is finite");
        loop {
            let (Some(up), Some(down)) = (self.active_upper(x, dir), self.active_lower(x, dir))
            else {
                return Ok(x); // one side has no rows: any u works
            };
            let dr = up.r - down.r;
            let feasible = if x.is_finite() {
                up.at(x) >= down.at(x)
            } else {
                dr > 0.0 || (dr == 0.0 && up.p >= down.p)
            };
            if feasible {
                return Ok(x);
            }
            // h = U − L along the two active lines must rise towards `far`
            if dir * dr >= 0.0 {
                return Err([Some(up.tag), Some(down.tag), start_tag]);
            }
            let next = (down.p - up.p) / dr;
            if (next - far) * dir < 0.0 {
                return Err([Some(up.tag), Some(down.tag), far_tag]);
            }
            if (next - x) * dir >= 0.0 {
                return Ok(x); // no progress: h(x) ≥ 0 up to rounding
            }
            x = next;
        }
    }

    /// The upper line that is smallest just past `x` in the walk's direction
    /// (at +∞: the smallest slope). Plain compare-and-keep loops: this is
    /// the solver's inner loop, and a generic `min_by` on tuples was most
    /// of its time.
    fn active_upper(&self, x: f64, dir: f64) -> Option<Line> {
        let mut lines = self.upper.iter();
        let mut best = *lines.next()?;
        if x.is_finite() {
            let mut best_v = best.at(x);
            for l in lines {
                let v = l.at(x);
                if v < best_v || (v == best_v && dir * l.r > dir * best.r) {
                    (best, best_v) = (*l, v);
                }
            }
        } else {
            for l in lines {
                if l.r < best.r || (l.r == best.r && l.p < best.p) {
                    best = *l;
                }
            }
        }
        Some(best)
    }

    /// The lower line that is largest just past `x` in the walk's direction
    /// (at +∞: the largest slope).
    fn active_lower(&self, x: f64, dir: f64) -> Option<Line> {
        let mut lines = self.lower.iter();
        let mut best = *lines.next()?;
        if x.is_finite() {
            let mut best_v = best.at(x);
            for l in lines {
                let v = l.at(x);
                if v > best_v || (v == best_v && dir * l.r < dir * best.r) {
                    (best, best_v) = (*l, v);
                }
            }
        } else {
            for l in lines {
                if l.r > best.r || (l.r == best.r && l.p > best.p) {
                    best = *l;
                }
            }
        }
        Some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const T: Tag = Tag::Next;

    /// Every vertex of the polygon, by brute force: all pairs of boundary
    /// lines, kept if they satisfy every row to `tol`.
    fn brute_extremes(rows: &[(f64, f64, f64, f64)], x_hi: f64, tol: f64) -> Option<[f64; 2]> {
        // boundaries as α u + β x = γ
        let mut lines: Vec<(f64, f64, f64)> = vec![(0.0, 1.0, 0.0), (0.0, 1.0, x_hi)];
        for &(a, b, lo, hi) in rows {
            lines.push((a, b, lo));
            lines.push((a, b, hi));
        }
        let ok = |u: f64, x: f64| {
            x >= -tol
                && x <= x_hi + tol
                && rows.iter().all(|&(a, b, lo, hi)| {
                    let v = a * u + b * x;
                    let scale = 1.0 + lo.abs().max(hi.abs());
                    v >= lo - tol * scale && v <= hi + tol * scale
                })
        };
        let mut best: Option<[f64; 2]> = None;
        for (k, l1) in lines.iter().enumerate() {
            for l2 in &lines[k + 1..] {
                let det = l1.0 * l2.1 - l1.1 * l2.0;
                if det.abs() < 1e-12 {
                    continue;
                }
                let u = (l1.2 * l2.1 - l1.1 * l2.2) / det;
                let x = (l1.0 * l2.2 - l1.2 * l2.0) / det;
                if ok(u, x) {
                    let b = best.get_or_insert([x, x]);
                    b[0] = b[0].min(x);
                    b[1] = b[1].max(x);
                }
            }
        }
        best
    }

    fn lp_of(rows: &[(f64, f64, f64, f64)], x_hi: f64) -> StageLp {
        let mut lp = StageLp::with_capacity(rows.len());
        lp.clear();
        lp.cap_x(x_hi, T);
        for &(a, b, lo, hi) in rows {
            lp.row(a, b, lo, hi, T);
        }
        lp
    }

    /// A row through the point `(u0, x0)` with slack on both sides.
    fn row_through() -> impl Strategy<Value = (f64, f64, f64, f64)> {
        (-3.0..3.0f64, -3.0..3.0f64, 0.01..2.0f64, 0.01..2.0f64)
    }

    /// The rows of [`row_through`] placed through `(u0, x0)`, and a row
    /// bounding u, so that the polygon is bounded in u and holds the point.
    fn rows_through(rows: &[(f64, f64, f64, f64)], u0: f64, x0: f64) -> Vec<(f64, f64, f64, f64)> {
        let mut rs: Vec<_> = rows
            .iter()
            .map(|&(a, b, below, above)| {
                let v = a * u0 + b * x0;
                (a, b, v - below, v + above)
            })
            .collect();
        rs.push((1.0, 0.0, u0 - 10.0, u0 + 10.0));
        rs
    }

    proptest! {
        /// The Newton walk finds the same extreme x as enumerating every
        /// vertex, on random polygons that contain a known point.
        #[test]
        fn extremes_match_vertex_enumeration(
            u0 in -2.0..2.0f64,
            x0 in 0.0..3.0f64,
            x_hi_slack in 0.0..5.0f64,
            rows in proptest::collection::vec(row_through(), 1..12),
        ) {
            let rs = rows_through(&rows, u0, x0);
            let x_hi = x0 + x_hi_slack;
            let lp = lp_of(&rs, x_hi);
            let [lo, hi] = brute_extremes(&rs, x_hi, 1e-12).unwrap();
            let (min, max) = (lp.min_x().unwrap(), lp.max_x().unwrap());
            prop_assert!((min - lo).abs() <= 1e-9 * (1.0 + lo.abs()), "min {min} vs {lo}");
            prop_assert!((max - hi).abs() <= 1e-9 * (1.0 + hi.abs()), "max {max} vs {hi}");
            // and u_range is non-empty at both ends and at x0
            for x in [min, max, x0] {
                let (ul, uh) = lp.u_range(x);
                prop_assert!(ul <= uh + 1e-9 * (1.0 + uh.abs()), "x {x}: u ∈ [{ul}, {uh}]");
            }
        }

        /// Without an x cap the walk starts at +∞ and still finds the
        /// largest vertex.
        #[test]
        fn uncapped_x(
            u0 in -2.0..2.0f64,
            x0 in 0.0..3.0f64,
            rows in proptest::collection::vec(row_through(), 1..8),
        ) {
            let mut rs = rows_through(&rows, u0, x0);
            // x bounded by a row too (not by a cap)
            rs.push((1.0, 1.0, u0 + x0 - 7.0, u0 + x0 + 7.0));
            let lp = lp_of(&rs, f64::INFINITY);
            let [_, hi] = brute_extremes(&rs, 1e6, 1e-12).unwrap();
            let max = lp.max_x().unwrap();
            prop_assert!((max - hi).abs() <= 1e-9 * (1.0 + hi.abs()), "max {max} vs {hi}");
        }
    }

    #[test]
    fn contradiction_is_reported_with_its_rows() {
        let mut lp = StageLp::with_capacity(2);
        lp.clear();
        lp.cap_x(4.0, Tag::Cap { c: 0, j: 0 });
        // u ≥ 1 + x and u ≤ −x: no x ≥ 0 satisfies both
        lp.row(1.0, -1.0, 1.0, f64::INFINITY, Tag::Row { c: 0, j: 1 });
        lp.row(1.0, 1.0, f64::NEG_INFINITY, 0.0, Tag::Row { c: 1, j: 2 });
        let cert = lp.max_x().unwrap_err();
        assert!(cert.contains(&Some(Tag::Row { c: 0, j: 1 })));
        assert!(cert.contains(&Some(Tag::Row { c: 1, j: 2 })));
        assert!(lp.min_x().is_err());
    }

    #[test]
    fn x_only_rows_bound_x() {
        let mut lp = StageLp::with_capacity(1);
        lp.clear();
        // a = 0: 2 ≤ 4x ≤ 8, so x ∈ [0.5, 2]
        lp.row(0.0, 4.0, 2.0, 8.0, T);
        lp.row(1.0, 0.0, -1.0, 1.0, T);
        assert_eq!(lp.min_x().unwrap(), 0.5);
        assert_eq!(lp.max_x().unwrap(), 2.0);
        // and 0 ∉ [lo, hi] with b = 0 is infeasible
        lp.row(0.0, 0.0, 1.0, 2.0, Tag::NonNegative);
        assert!(lp.max_x().is_err());
    }
}
