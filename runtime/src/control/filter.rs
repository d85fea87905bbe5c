//! The state filter of thesis 5.2.2, eqs. (5.1)–(5.3): a critically damped
//! (for Table A.3's gains) second-order low pass that also gives the
//! derivative, discretised by zero-order hold at T_s.
//!
//! `κ̇ = A κ + b u`, `A = [0 1; −b₀ −b₁]`, `b = [0; b₀]` per channel. With the
//! input held over a period, the exact discrete system is
//! `κ_{k+1} = Φ κ_k + Γ u_k`, `Φ = e^{A T_s}`, `Γ = A⁻¹ (Φ − I) b`. Φ is
//! computed once by scaling and squaring of a Taylor series (the 2 × 2 `A T_s`
//! is tiny, so 16 terms after scaling are exact to rounding).

use nalgebra::{Matrix2, Vector2};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Gains `b₀` (1/s²) and `b₁` (1/s) of (5.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FilterGains {
    /// b₀, 1/s².
    pub b0: f64,
    /// b₁, 1/s.
    pub b1: f64,
}

impl FilterGains {
    /// Table A.3, position filter: b₀ = 10000, b₁ = 200 (ω = 100 rad/s, ζ = 1).
    pub const POSITION: FilterGains = FilterGains {
        b0: 10000.0,
        b1: 200.0,
    };
    /// Table A.3, orientation filter: b₀ = 2500, b₁ = 100 (ω = 50 rad/s, ζ = 1).
    pub const ORIENTATION: FilterGains = FilterGains {
        b0: 2500.0,
        b1: 100.0,
    };

    /// Critically damped at `omega` rad/s.
    pub fn critical(omega: f64) -> FilterGains {
        FilterGains {
            b0: omega * omega,
            b1: 2.0 * omega,
        }
    }
}

/// `N` independent channels of (5.1), discretised at one period.
#[derive(Clone, Copy, Debug)]
pub struct StateFilter<const N: usize> {
    phi: Matrix2<f64>,
    gamma: Vector2<f64>,
    state: [Vector2<f64>; N],
}

impl<const N: usize> StateFilter<N> {
    /// A filter at rest at `initial` (derivative zero).
    pub fn new(gains: FilterGains, period: f64, initial: [f64; N]) -> Self {
        let a = Matrix2::new(0.0, 1.0, -gains.b0, -gains.b1);
        let phi = expm(&(a * period));
        let b = Vector2::new(0.0, gains.b0);
        let gamma = a
            .try_inverse()
            .map(|ai| ai * (phi - Matrix2::identity()) * b)
            .unwrap_or_else(|| b * period);
        Self {
            phi,
            gamma,
            state: initial.map(|x| Vector2::new(x, 0.0)),
        }
    }

    /// Restarts every channel at `value` with zero derivative.
    pub fn reset(&mut self, value: [f64; N]) {
        self.state = value.map(|x| Vector2::new(x, 0.0));
    }

    /// One period with the input `u` held.
    #[inline]
    pub fn step(&mut self, u: &[f64; N]) {
        for (x, &ui) in self.state.iter_mut().zip(u) {
            *x = self.phi * *x + self.gamma * ui;
        }
    }

    /// Filtered values.
    #[inline]
    pub fn value(&self) -> [f64; N] {
        self.state.map(|x| x.x)
    }

    /// Their time derivatives.
    #[inline]
    pub fn derivative(&self) -> [f64; N] {
        self.state.map(|x| x.y)
    }
}

/// `e^M` of a small 2 × 2 matrix: scale to norm < 1/2, Taylor series, square back.
fn expm(m: &Matrix2<f64>) -> Matrix2<f64> {
    let norm = m.abs().max() * 2.0;
    let squarings = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let scaled = m / 2f64.powi(squarings);
    let mut term = Matrix2::identity();
    let mut sum = Matrix2::identity();
    for k in 1..=16 {
        term = term * scaled / k as f64;
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// Angular velocity from a filtered quaternion and its derivative (5.3):
/// `ω = 2 (η ε̇ − η̇ ε − ε̇ × ε)`.
pub fn angular_velocity(q: [f64; 4], qd: [f64; 4]) -> nalgebra::Vector3<f64> {
    let eps = nalgebra::Vector3::new(q[1], q[2], q[3]);
    let epsd = nalgebra::Vector3::new(qd[1], qd[2], qd[3]);
    (epsd * q[0] - eps * qd[0] - epsd.cross(&eps)) * 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Step response of the critically damped filter: `1 − (1 + ωt) e^{−ωt}`,
    /// derivative `ω² t e^{−ωt}` (exact at the samples under ZOH of a step).
    #[test]
    fn step_response_is_the_critically_damped_one() {
        let period = 125e-6;
        let w = 100.0;
        let mut f = StateFilter::<1>::new(FilterGains::POSITION, period, [0.0]);
        for k in 1..=400 {
            f.step(&[1.0]);
            let t = k as f64 * period;
            let want = 1.0 - (1.0 + w * t) * (-w * t).exp();
            let want_d = w * w * t * (-w * t).exp();
            assert!((f.value()[0] - want).abs() < 1e-12, "t = {t}");
            assert!((f.derivative()[0] - want_d).abs() < 1e-9, "t = {t}");
        }
    }

    #[test]
    fn a_ramp_is_followed_with_its_slope() {
        let period = 125e-6;
        let mut f = StateFilter::<2>::new(FilterGains::ORIENTATION, period, [0.0, 1.0]);
        for k in 0..8000 {
            let t = k as f64 * period;
            f.step(&[0.3 * t, 1.0]);
        }
        assert!((f.derivative()[0] - 0.3).abs() < 1e-6);
        assert!((f.value()[1] - 1.0).abs() < 1e-12);
        // lag of a ramp through 1/(s²/b0 + s b1/b0 + 1) is b1/b0 per unit
        // slope, and holding each input over a period adds half a period
        let lag = 0.3 * 100.0 / 2500.0;
        assert!((f.value()[0] - (0.3 * 7999.5 * period - lag)).abs() < 1e-9);
    }

    #[test]
    fn angular_velocity_of_a_constant_rotation() {
        let w = nalgebra::Vector3::new(0.2, -0.4, 0.9);
        let q0 = nalgebra::UnitQuaternion::from_euler_angles(0.3, 0.1, -0.5);
        let at = |t: f64| nalgebra::UnitQuaternion::from_scaled_axis(w * t) * q0;
        let h = 1e-6;
        let (a, b) = (at(-h), at(h));
        let q = at(0.0);
        let qd: [f64; 4] = std::array::from_fn(|i| {
            let idx = [3, 0, 1, 2][i]; // nalgebra stores (x, y, z, w)
            (b.coords[idx] - a.coords[idx]) / (2.0 * h)
        });
        let qv = [q.w, q.i, q.j, q.k];
        assert!((angular_velocity(qv, qd) - w).norm() < 1e-8);
    }
}
