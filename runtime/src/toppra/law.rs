//! The time law of a TOPP-RA solution: `s(t)` from the grid's `ṡ²` and the
//! constant `s̈` of each interval (eq. 6 of Pham & Pham 2018).

use super::ToppraError;

/// The path parameter and its derivatives at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathState {
    /// Time, s.
    pub t: f64,
    /// Path parameter.
    pub s: f64,
    /// ṡ.
    pub sd: f64,
    /// s̈.
    pub sdd: f64,
}

/// The time-optimal law on the grid: `ṡ²` at the grid points, `s̈` per
/// interval, and the times of the grid points.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeLaw {
    /// The grid `s_i`.
    pub grid: Vec<f64>,
    /// `x_i = ṡ²(s_i)`.
    pub x: Vec<f64>,
    /// `u_i = s̈` on `[s_i, s_{i+1}]`.
    pub u: Vec<f64>,
    /// `t_i`, the time at `s_i` (`t_0 = 0`).
    pub t: Vec<f64>,
    /// The controllable sets `K_i = [lo, hi]` of `ṡ²` (eq. 12).
    pub controllable: Vec<[f64; 2]>,
}

impl TimeLaw {
    /// The law from the forward pass; refuses one that stalls.
    pub(crate) fn new(
        grid: Vec<f64>,
        x: Vec<f64>,
        u: Vec<f64>,
        controllable: Vec<[f64; 2]>,
    ) -> Result<Self, ToppraError> {
        let mut t = Vec::with_capacity(grid.len());
        t.push(0.0);
        for i in 0..u.len() {
            let speed = x[i].sqrt() + x[i + 1].sqrt();
            if speed <= 0.0 {
                return Err(ToppraError::Stalled {
                    index: i,
                    s: grid[i],
                });
            }
            // constant s̈ on the interval: the mean of ṡ is (ṡ_i + ṡ_{i+1}) / 2
            t.push(t[i] + 2.0 * (grid[i + 1] - grid[i]) / speed);
        }
        Ok(TimeLaw {
            grid,
            x,
            u,
            t,
            controllable,
        })
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// `ṡ` at grid point `i`.
    pub fn sd(&self, i: usize) -> f64 {
        self.x[i].sqrt()
    }

    /// The interval that contains `t` (clamped to the law's span).
    pub fn interval_at(&self, t: f64) -> usize {
        let i = self.t.partition_point(|&ti| ti <= t);
        i.saturating_sub(1).min(self.u.len() - 1)
    }

    /// The state at time `t`, clamped to `[0, duration]`.
    pub fn state(&self, t: f64) -> PathState {
        let t = t.clamp(0.0, self.duration());
        let i = self.interval_at(t);
        let tau = (t - self.t[i]).clamp(0.0, self.t[i + 1] - self.t[i]);
        let (sd0, sdd) = (self.sd(i), self.u[i]);
        let s = (self.grid[i] + sd0 * tau + 0.5 * sdd * tau * tau).min(self.grid[i + 1]);
        PathState {
            t,
            s,
            sd: (sd0 + sdd * tau).max(0.0),
            sdd,
        }
    }

    /// The law sampled every `dt` seconds, and at its end.
    pub fn sample(&self, dt: f64) -> Vec<PathState> {
        assert!(dt > 0.0, "the sampling period must be positive");
        let n = (self.duration() / dt).floor() as usize;
        let mut out: Vec<PathState> = (0..=n).map(|k| self.state(k as f64 * dt)).collect();
        if self.duration() - n as f64 * dt > 1e-12 {
            out.push(self.state(self.duration()));
        }
        out
    }
}
