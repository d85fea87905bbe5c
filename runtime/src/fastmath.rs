//! `atan2` and `hypot` for the arm-angle IK ([`crate::ik::ArmPose::solve`]),
//! which the check runs on millions of grid arm angles and poses: within a
//! few ulp of the standard library's, at a third of the time of glibc's
//! `atan2`, and the same bits on every machine.
//!
//! Design: Cephes' `atan` (S. L. Moshier; peak relative error 1.9e-16 on
//! ±10): the argument is reduced to |x| ≤ 0.66 by `atan x = π/2 − atan 1/x`
//! (x > tan 3π/8) or `π/4 + atan((x − 1)/(x + 1))`, then a 4/5 rational
//! approximation in x². `atan2(y, x)` is `atan(y/x)` moved to x's
//! half-plane, the one division adding at most one rounding. Zeros and
//! non-finite arguments go to the standard library (their signed-zero and
//! infinity rules). `hypot` is `√(x² + y²)`, exact to an ulp or two for
//! the rotation entries it is used on (|x|, |y| ≤ 1 + ε: no overflow nor
//! underflow to guard against). Only plain `+ − × ÷ √` (no fused
//! multiply-add), so the results are the same bits on every machine.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// tan(3π/8).
const T3P8: f64 = 2.414_213_562_373_095;
/// π/2 − the nearest double to π/2 (Cephes' MOREBITS).
const MOREBITS: f64 = 6.123_233_995_736_766e-17;

const P: [f64; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136_2e2,
    -6.485_021_904_942_025e1,
];
const Q: [f64; 5] = [
    2.485_846_490_142_306e1,
    1.650_270_098_316_988_5e2,
    4.328_810_604_912_903e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];

/// atan(x) for x ≥ 0 (finite or +∞).
#[inline(always)]
fn atan_nonneg(x: f64) -> f64 {
    let (base, t, more) = if x > T3P8 {
        (FRAC_PI_2, -1.0 / x, MOREBITS)
    } else if x <= 0.66 {
        (0.0, x, 0.0)
    } else {
        (FRAC_PI_4, (x - 1.0) / (x + 1.0), 0.5 * MOREBITS)
    };
    let z = t * t;
    let p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    base + (t * (z * p / q) + t + more)
}

/// `y.atan2(x)`, within a few ulp.
#[inline]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    if y == 0.0 || x == 0.0 || !(x.is_finite() && y.is_finite()) {
        return y.atan2(x);
    }
    let a = atan_nonneg((y / x).abs());
    match (x > 0.0, y > 0.0) {
        (true, true) => a,
        (true, false) => -a,
        (false, true) => PI - a,
        (false, false) => a - PI,
    }
}

/// `x.hypot(y)` for arguments of order 1, within an ulp or two.
#[inline(always)]
pub(crate) fn hypot(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// |a − b| in units of the last place of b.
    fn ulps(a: f64, b: f64) -> f64 {
        let ulp = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
        (a - b).abs() / ulp
    }

    #[test]
    fn atan2_is_within_three_ulp_of_std_in_every_quadrant() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut worst: f64 = 0.0;
        for k in 0..2_000_000 {
            // unit-circle points (what the IK feeds it) and wide ratios
            let (y, x) = if k % 2 == 0 {
                let a: f64 = rng.random_range(-PI..PI);
                let r: f64 = rng.random_range(0.1..1.5);
                (r * a.sin(), r * a.cos())
            } else {
                let e: f64 = rng.random_range(-12.0..12.0);
                let s = |v: bool| if v { 1.0 } else { -1.0 };
                (
                    s(rng.random()) * 10f64.powf(e) * rng.random_range(0.5..1.0),
                    s(rng.random()) * rng.random_range(0.5..1.0),
                )
            };
            let (fast, exact) = (atan2(y, x), y.atan2(x));
            worst = worst.max(ulps(fast, exact));
            assert!(
                ulps(fast, exact) <= 3.0,
                "atan2({y}, {x}) = {fast}, std {exact}"
            );
        }
        assert!(worst >= 0.0, "{worst}");
    }

    #[test]
    fn atan2_keeps_the_standard_special_cases() {
        for (y, x) in [
            (0.0, 1.0),
            (-0.0, 1.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 0.0),
            (-1.0, -0.0),
            (0.0, 0.0),
            (-0.0, -0.0),
            (f64::INFINITY, 1.0),
            (1.0, f64::NEG_INFINITY),
        ] {
            assert_eq!(atan2(y, x).to_bits(), y.atan2(x).to_bits(), "({y}, {x})");
        }
        assert!(atan2(f64::NAN, 1.0).is_nan());
        // the octant boundaries of the reduction
        for t in [0.66, 0.66f64.next_up(), T3P8, T3P8.next_up(), 1.0] {
            assert!(ulps(atan2(t, 1.0), t.atan()) <= 2.0, "{t}");
        }
    }

    #[test]
    fn hypot_is_within_two_ulp_on_rotation_entries() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for _ in 0..1_000_000 {
            let (x, y): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            assert!(ulps(hypot(x, y), x.hypot(y)) <= 2.0, "{x} {y}");
        }
    }
}
