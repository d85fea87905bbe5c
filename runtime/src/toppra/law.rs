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

/// A piece of a [`SmoothLaw`]: `s(τ) = Σ s[k] τ^k` for `τ ∈ [0, duration]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothPiece {
    /// Duration, s.
    pub duration: f64,
    /// Cubic coefficients of the path parameter in the local time `τ`.
    pub s: [f64; 4],
}

/// A C2 time law with bounded jerk, from rest to rest: see
/// [`TimeLaw::smoothed`].
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothLaw {
    /// The pieces, in time order; `s` is continuous with its first two
    /// derivatives across them.
    pub pieces: Vec<SmoothPiece>,
    /// The averaging window, s.
    pub window: f64,
}

impl SmoothLaw {
    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.pieces.iter().map(|p| p.duration).sum()
    }
}

impl TimeLaw {
    /// The law made C2 with bounded jerk by a moving average of `s(t)` over
    /// `window` seconds: `s̃(t) = (1/T) ∫_{t−T}^{t} s(r) dr`, with `s` held
    /// at its ends outside the law (Pham & Pham leave the law's `s̈` jumps
    /// to the user; toppra itself offers spline fits that do not keep the
    /// limits).
    ///
    /// Why this filter: `ṡ̃ = (s(t) − s(t−T))/T` is the mean of `ṡ` over the
    /// window, so `0 ≤ ṡ̃ ≤ max ṡ` there and `s̃` rests at both ends;
    /// `s̈̃ = (ṡ(t) − ṡ(t−T))/T` is continuous because `ṡ` is, and lies
    /// within the range of `s̈` over the window; the jerk
    /// `(s̈(t) − s̈(t−T))/T` is piecewise constant, `|s⃛| ≤ 2 max|s̈| / T`.
    /// A speed cap holds at `s̃(t)` if it holds on the stretch of path the
    /// window covers (at most `T · max ṡ` long): the caller erodes its
    /// first-order caps by that length before the solve. The law lasts `T`
    /// longer. `s̃` is cubic between the breakpoints `{t_i} ∪ {t_i + T}`.
    pub fn smoothed(&self, window: f64) -> SmoothLaw {
        assert!(window > 0.0, "the smoothing window must be positive");
        let d = self.duration();
        let breaks = merge_breaks(&self.t, window);
        let (mut lead, mut trail) = (Cursor::default(), Cursor::default());
        let mut s = self.grid[0];
        let mut pieces = Vec::with_capacity(breaks.len());
        for w in breaks.windows(2) {
            let (b, duration) = (w[0], w[1] - w[0]);
            if duration <= 0.0 {
                continue;
            }
            // s on [b, b + duration] at the leading edge and at the trailing
            // edge (b − T), each as A + B τ + C τ² (held at the law's ends);
            // the midpoint picks the interval, away from its boundaries.
            let mid = 0.5 * duration;
            let one = lead.quadratic(self, b, mid, d);
            let zero = trail.quadratic(self, b - window, mid, d);
            let c = [
                s,
                (one[0] - zero[0]) / window,
                (one[1] - zero[1]) / (2.0 * window),
                (one[2] - zero[2]) / (3.0 * window),
            ];
            s = ((c[3] * duration + c[2]) * duration + c[1]) * duration + c[0];
            pieces.push(SmoothPiece { duration, s: c });
        }
        SmoothLaw { pieces, window }
    }
}

/// `{0} ∪ {t_i} ∪ {t_i + T}`, sorted (both lists are sorted: a merge).
fn merge_breaks(t: &[f64], window: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(2 * t.len());
    let (mut i, mut j) = (0, 0);
    while i < t.len() || j < t.len() {
        let a = t.get(i).copied().unwrap_or(f64::INFINITY);
        let b = t.get(j).map_or(f64::INFINITY, |&x| x + window);
        if a <= b {
            out.push(a);
            i += 1;
        } else {
            out.push(b);
            j += 1;
        }
    }
    out.dedup();
    out
}

/// A forward-only search for the law's interval that holds a time.
#[derive(Default)]
struct Cursor {
    interval: usize,
}

impl Cursor {
    /// `s(r0 + τ) = A + B τ + C τ²` on the stretch from `r0` on that holds
    /// `r0 + probe`; outside `[0, d]` the law rests at its ends.
    fn quadratic(&mut self, law: &TimeLaw, r0: f64, probe: f64, d: f64) -> [f64; 3] {
        let r = r0 + probe;
        if r <= 0.0 {
            return [law.grid[0], 0.0, 0.0];
        }
        if r >= d {
            return [law.grid[law.grid.len() - 1], 0.0, 0.0];
        }
        while self.interval + 1 < law.u.len() && law.t[self.interval + 1] <= r {
            self.interval += 1;
        }
        let i = self.interval;
        let (v, a) = (law.sd(i), law.u[i]);
        let delta = r0 - law.t[i];
        [
            law.grid[i] + v * delta + 0.5 * a * delta * delta,
            v + a * delta,
            0.5 * a,
        ]
    }
}
