//! Interpolating C2 cubic splines with non-uniform knots (thesis 3.4: "a
//! parametric cubic spline curve is constructed for both position and
//! orientation, which passes through the projected points").
//!
//! Design: the classic second-derivative (moment) formulation. For knots
//! `s_0 < … < s_{n-1}` with spacings `h_i` and values `y_i` (any dimension
//! `D`), the moments `M_i = y''(s_i)` solve one tridiagonal system, shared by
//! all `D` components; the Thomas algorithm solves it in O(n). Each piece is
//! then stored as a polynomial in the local parameter `u = s - s_i`,
//! `y(u) = c0 + c1 u + c2 u² + c3 u³`, which is what the sampler evaluates
//! with Horner's scheme.

/// End condition of a spline at one end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum End<const D: usize> {
    /// Zero second derivative ("natural" spline).
    Natural,
    /// Prescribed first derivative `dy/ds`.
    Clamped([f64; D]),
}

/// Coefficients `[c0, c1, c2, c3]` of one component on one piece.
pub type Poly3 = [f64; 4];

/// Interpolates `values` at knots separated by `spacing` (`spacing.len() ==
/// values.len() - 1`, all spacings > 0) and returns one `[Poly3; D]` per
/// piece. Fewer than two values give no pieces.
pub fn interpolate<const D: usize>(
    values: &[[f64; D]],
    spacing: &[f64],
    start: End<D>,
    end: End<D>,
) -> Vec<[Poly3; D]> {
    let n = values.len();
    if n < 2 {
        return Vec::new();
    }
    debug_assert_eq!(spacing.len(), n - 1);
    let moments = solve_moments(values, spacing, start, end);
    (0..n - 1)
        .map(|i| {
            let h = spacing[i];
            std::array::from_fn(|k| {
                let (y0, y1) = (values[i][k], values[i + 1][k]);
                let (m0, m1) = (moments[i][k], moments[i + 1][k]);
                [
                    y0,
                    (y1 - y0) / h - h * (2.0 * m0 + m1) / 6.0,
                    m0 / 2.0,
                    (m1 - m0) / (6.0 * h),
                ]
            })
        })
        .collect()
}

/// Solves the tridiagonal moment system `a_i M_{i-1} + b_i M_i + c_i M_{i+1}
/// = r_i` by the Thomas algorithm (diagonally dominant, so no pivoting).
fn solve_moments<const D: usize>(
    y: &[[f64; D]],
    h: &[f64],
    start: End<D>,
    end: End<D>,
) -> Vec<[f64; D]> {
    let n = y.len();
    let slope = |i: usize, k: usize| (y[i + 1][k] - y[i][k]) / h[i];
    let mut a = vec![0.0; n];
    let mut b = vec![1.0; n];
    let mut c = vec![0.0; n];
    let mut r = vec![[0.0; D]; n];
    for i in 1..n - 1 {
        a[i] = h[i - 1];
        b[i] = 2.0 * (h[i - 1] + h[i]);
        c[i] = h[i];
        r[i] = std::array::from_fn(|k| 6.0 * (slope(i, k) - slope(i - 1, k)));
    }
    if let End::Clamped(d) = start {
        b[0] = 2.0 * h[0];
        c[0] = h[0];
        r[0] = std::array::from_fn(|k| 6.0 * (slope(0, k) - d[k]));
    }
    if let End::Clamped(d) = end {
        a[n - 1] = h[n - 2];
        b[n - 1] = 2.0 * h[n - 2];
        r[n - 1] = std::array::from_fn(|k| 6.0 * (d[k] - slope(n - 2, k)));
    }
    // Forward sweep.
    for i in 1..n {
        let w = a[i] / b[i - 1];
        b[i] -= w * c[i - 1];
        let prev = r[i - 1];
        for (rk, pk) in r[i].iter_mut().zip(prev) {
            *rk -= w * pk;
        }
    }
    // Back substitution.
    let mut m = vec![[0.0; D]; n];
    m[n - 1] = std::array::from_fn(|k| r[n - 1][k] / b[n - 1]);
    for i in (0..n - 1).rev() {
        m[i] = std::array::from_fn(|k| (r[i][k] - c[i] * m[i + 1][k]) / b[i]);
    }
    m
}

/// Value, first and second derivative of `p` at `u` (Horner).
#[inline(always)]
pub fn eval(p: &Poly3, u: f64) -> (f64, f64, f64) {
    let v = ((p[3] * u + p[2]) * u + p[1]) * u + p[0];
    let d1 = (3.0 * p[3] * u + 2.0 * p[2]) * u + p[1];
    let d2 = 6.0 * p[3] * u + 2.0 * p[2];
    (v, d1, d2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn check_c2(pieces: &[[Poly3; 1]], h: &[f64]) {
        for i in 0..pieces.len() - 1 {
            let (v0, d0, a0) = eval(&pieces[i][0], h[i]);
            let (v1, d1, a1) = eval(&pieces[i + 1][0], 0.0);
            assert!((v0 - v1).abs() < 1e-9, "value jump at knot {}", i + 1);
            assert!((d0 - d1).abs() < 1e-7, "slope jump at knot {}", i + 1);
            assert!((a0 - a1).abs() < 1e-5, "curvature jump at knot {}", i + 1);
        }
    }

    #[test]
    fn natural_spline_reproduces_a_line() {
        let y = [[0.0], [1.0], [3.0], [4.5]];
        let h = [1.0, 2.0, 1.5];
        let p = interpolate(&y, &h, End::Natural, End::Natural);
        for piece in &p {
            assert!(piece[0][2].abs() < 1e-12 && piece[0][3].abs() < 1e-12);
            assert!((piece[0][1] - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn clamped_spline_reproduces_a_cubic() {
        let f = |s: f64| 1.0 + 2.0 * s - 0.5 * s * s + 0.25 * s * s * s;
        let df = |s: f64| 2.0 - s + 0.75 * s * s;
        let knots = [0.0, 0.4, 1.1, 1.5, 2.6];
        let y: Vec<[f64; 1]> = knots.iter().map(|&s| [f(s)]).collect();
        let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let p = interpolate(&y, &h, End::Clamped([df(0.0)]), End::Clamped([df(2.6)]));
        for (i, piece) in p.iter().enumerate() {
            let mid = 0.5 * h[i];
            let (v, _, _) = eval(&piece[0], mid);
            assert!((v - f(knots[i] + mid)).abs() < 1e-12);
        }
    }

    proptest! {
        #[test]
        fn spline_is_c2_and_interpolates(
            ys in prop::collection::vec(-10.0f64..10.0, 2..30),
            hs in prop::collection::vec(0.01f64..3.0, 29),
            d0 in -5.0f64..5.0,
        ) {
            let y: Vec<[f64; 1]> = ys.iter().map(|&v| [v]).collect();
            let h = &hs[..y.len() - 1];
            let p = interpolate(&y, h, End::Clamped([d0]), End::Natural);
            for (i, piece) in p.iter().enumerate() {
                prop_assert!((eval(&piece[0], 0.0).0 - y[i][0]).abs() < 1e-9);
                prop_assert!((eval(&piece[0], h[i]).0 - y[i + 1][0]).abs() < 1e-8);
            }
            prop_assert!((eval(&p[0][0], 0.0).1 - d0).abs() < 1e-8);
            check_c2(&p, h);
        }
    }
}
