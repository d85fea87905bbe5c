//! `atan2`, `hypot` and `sin_cos` for the arm-angle IK
//! ([`crate::ik::ArmPose::solve`]) and the joint trigonometry of every
//! kinematics and dynamics algorithm, which the check runs on millions of
//! grid arm angles, poses and samples and the simulated cell at 8 kHz:
//! within a few ulp of the standard library's, at a third to a half of the
//! time of glibc's, and the same bits on every machine.
//!
//! Design: Cephes' `atan` (S. L. Moshier; peak relative error 1.9e-16 on
//! ±10): the argument is reduced to |x| ≤ 0.66 by `atan x = π/2 − atan 1/x`
//! (x > tan 3π/8) or `π/4 + atan((x − 1)/(x + 1))`, then a 4/5 rational
//! approximation in x². `atan2(y, x)` is `atan(y/x)` moved to x's
//! half-plane, the one division adding at most one rounding. Zeros and
//! non-finite arguments go to the standard library (their signed-zero and
//! infinity rules). `hypot` is `√(x² + y²)`, exact to an ulp or two for
//! the rotation entries it is used on (|x|, |y| ≤ 1 + ε: no overflow nor
//! underflow to guard against). `sin_cos` is Cephes' `sin`/`cos` (peak
//! relative error 2.2e-16 on ±2³⁰): the argument is reduced by the nearest
//! even multiple of π/4 in three parts (Cody–Waite; the first two have
//! short mantissas, so their products with the multiple are exact), then
//! degree-13 and degree-12 polynomials on |z| ≤ π/4; one reduction serves
//! both. Arguments beyond 2²⁹ and non-finite ones go to the standard
//! library. Only plain `+ − × ÷ √` (no fused multiply-add), so the results
//! are the same bits on every machine — glibc's `sin_cos` and `atan2` pick
//! an FMA variant at run time where the CPU has one, so theirs are not.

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

/// π/4 in three parts (Cephes' DP1–DP3): DP1 and DP2 have 24-bit
/// mantissas, so `k · DP1` and `k · DP2` are exact for the `k < 2²⁹` used.
const DP: [f64; 3] = [
    7.853_981_256_484_985e-1,
    3.774_894_707_930_798e-8,
    2.695_151_429_079_059_5e-15,
];
/// Largest |x| reduced here.
const SIN_COS_RANGE: f64 = 536_870_912.0;
const SIN: [f64; 6] = [
    1.589_623_015_765_465_7e-10,
    -2.505_074_776_285_780_7e-8,
    2.755_731_362_138_572_4e-6,
    -1.984_126_982_958_954e-4,
    8.333_333_333_322_118e-3,
    -1.666_666_666_666_663e-1,
];
const COS: [f64; 6] = [
    -1.135_853_652_138_768_2e-11,
    2.087_570_084_197_473e-9,
    -2.755_731_417_929_674e-7,
    2.480_158_728_885_170_5e-5,
    -1.388_888_888_887_305_6e-3,
    4.166_666_666_666_659_3e-2,
];

/// `x.sin_cos()`, within a couple of ulp (see the module documentation).
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    let a = x.abs();
    if a.is_nan() || a > SIN_COS_RANGE {
        return x.sin_cos();
    }
    // j = ⌊a / (π/4)⌋ (truncation is the floor for a ≥ 0, and needs no
    // library call where the baseline x86-64 has no rounding instruction),
    // rounded up to even: z = a − jπ/4 in [−π/4, π/4]
    let mut j = (a * (4.0 / PI)) as u64;
    j += j & 1;
    let k = j as f64;
    let j = j & 7;
    let z = ((a - k * DP[0]) - k * DP[1]) - k * DP[2];
    let zz = z * z;
    let poly =
        |c: &[f64; 6]| ((((c[0] * zz + c[1]) * zz + c[2]) * zz + c[3]) * zz + c[4]) * zz + c[5];
    let s = z + z * zz * poly(&SIN);
    let c = 1.0 - 0.5 * zz + zz * zz * poly(&COS);
    // a = jπ/4 + z: quadrant j/2 of the circle
    let (sin_a, cos_a) = match j {
        0 => (s, c),
        2 => (c, -s),
        4 => (-s, -c),
        _ => (-c, s),
    };
    (if x.is_sign_negative() { -sin_a } else { sin_a }, cos_a)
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
    fn sin_cos_is_within_two_ulp_of_std() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        // absolute error near the zeros of sin and cos, where an ulp of
        // the result is tiny and the reduction's rounding dominates
        let close =
            |fast: f64, exact: f64| ulps(fast, exact) <= 2.0 || (fast - exact).abs() <= 2e-17;
        for k in 0..2_000_000 {
            let x: f64 = match k % 4 {
                // joint angles and arm angles, and unwrapped ψ of long plans
                0 | 1 => rng.random_range(-PI..PI),
                2 => rng.random_range(-1e3..1e3),
                // near the multiples of π/4 where the quadrant changes
                _ => {
                    FRAC_PI_4 * f64::from(rng.random_range(-64..64)) + rng.random_range(-1e-9..1e-9)
                }
            };
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            assert!(
                close(s, es) && close(c, ec),
                "sin_cos({x}) = ({s}, {c}), std ({es}, {ec})"
            );
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            FRAC_PI_2,
            -PI,
            PI,
            1e9,
            f64::NAN,
            f64::INFINITY,
        ] {
            let ((s, c), (es, ec)) = (sin_cos(x), x.sin_cos());
            assert!(
                (s.is_nan() && es.is_nan())
                    || (close(s, es)
                        && close(c, ec)
                        && s.is_sign_negative() == es.is_sign_negative()),
                "sin_cos({x}) = ({s}, {c}), std ({es}, {ec})"
            );
        }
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
