//! Time-optimal path parameterisation by reachability analysis (TOPP-RA):
//! H. Pham, Q.-C. Pham, "A new approach to time-optimal path
//! parameterization based on reachability analysis", IEEE T-RO 34(3), 2018.
//!
//! The thesis leaves this as its outlook ("using a time-optimal trajectory
//! planning method can speed up the whole drawing process", chapter 7); the
//! equation numbers below are the paper's.
//!
//! Why here, in the runtime: the method is pure maths on a joint-space path
//! and needs the robot's dynamics (the torque constraint is built from RNEA
//! calls, [`crate::dynamics`]); the runtime already owns that model and has
//! no I/O. A stage (timing, or a new one after the IK) only has to sample
//! its path on a grid and call [`parameterize`].
//!
//! - **Problem** (eqs. 2–4): a path `q(s)` on a grid `s_0 < … < s_N`, with
//!   `q'`, `q''` at the grid points; unknowns `x_i = ṡ²(s_i)` and
//!   `u_i = s̈` on `[s_i, s_{i+1}]`, linked by `x_{i+1} = x_i + 2Δ_i u_i`
//!   (eq. 6, constant `s̈` per interval). Second-order constraints
//!   `a_i u + b_i x + c_i ∈ [lo, hi]` (eq. 3, vector-valued:
//!   [`SecondOrder`]) and first-order ones `x ≤ x_max,i` ([`FirstOrder`]).
//!   **Collocation** (section III-B; toppra's `DiscretizationType.Collocation`):
//!   the constraints of grid point `i` hold for `(u_i, x_i)`.
//! - **Backward pass** (Algorithm 1, eqs. 11–13): `K_N = {x_end}` ∩ the
//!   feasible set of `s_N`, and `K_i = Q_i(K_{i+1})`, the `x` from which some
//!   admissible `u` reaches `K_{i+1}` — two 2-variable LPs per point
//!   (module `lp`: exact and allocation-free).
//! - **Forward pass** (eq. 15): from `x_0 = x_start`, the greedy largest `u_i`
//!   that keeps `x_{i+1} ∈ K_{i+1}` — by theorem 1 of the paper the
//!   time-optimal law on the grid.
//! - **Time law** ([`TimeLaw`]): constant `s̈` per interval, so
//!   `Δt_i = 2Δ_i / (ṡ_i + ṡ_{i+1})` and `s(t)` is a parabola per interval.
//!
//! Constraint builders ([`constraints`]): joint velocity (first order),
//! joint acceleration `q' u + q'' x` (eq. 25), joint torque from the
//! dynamics `τ = M q' u + (M q'' + C(q, q')q') x + g − Jᵀw` (eq. 27, the
//! coefficients from RNEA calls as in toppra), Cartesian speed
//! `‖p'‖² x ≤ v²`.
//!
//! Tolerances, stated: the limits hold exactly at the grid points (up to
//! rounding); between them the collocation law is off by `O(Δ)` — the tests
//! bound it from the path's derivatives (`tests::iiwa_limits_hold_at_dense_samples`).

pub mod constraints;
mod law;
mod lp;

pub use constraints::{
    IIWA14_ACCELERATION_LIMITS, JointPath, cartesian_speed, joint_acceleration, joint_torque,
    joint_velocity,
};
pub use law::{PathState, SmoothLaw, SmoothPiece, TimeLaw};

use lp::{Certificate, StageLp, Tag};

/// Which kind of limit a constraint is, for the errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// Joint velocity |q̇_j| ≤ v_j.
    JointVelocity,
    /// Joint acceleration |q̈_j| ≤ a_j.
    JointAcceleration,
    /// Joint torque |τ_j| ≤ τ_j,max.
    JointTorque,
    /// Speed of the tool tip ‖ṗ‖ ≤ v.
    CartesianSpeed,
    /// Angular speed of the tool ‖ω‖ ≤ ω_max.
    AngularSpeed,
}

impl Limit {
    /// Whether component `j` is a joint (numbered `j + 1` on the robot).
    fn per_joint(self) -> bool {
        !matches!(self, Limit::CartesianSpeed | Limit::AngularSpeed)
    }
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Limit::JointVelocity => "velocity",
            Limit::JointAcceleration => "acceleration",
            Limit::JointTorque => "torque",
            Limit::CartesianSpeed => "Cartesian speed",
            Limit::AngularSpeed => "angular speed",
        })
    }
}

/// A second-order constraint `lo_j ≤ a_ij u + b_ij x + c_ij ≤ hi_j` (eq. 3),
/// `dim` components per grid point, coefficients row-major by grid point.
#[derive(Clone, Debug, PartialEq)]
pub struct SecondOrder {
    /// What it limits.
    pub limit: Limit,
    /// Components per grid point.
    pub dim: usize,
    /// `a`, `(N + 1) · dim` values.
    pub a: Vec<f64>,
    /// `b`, `(N + 1) · dim` values.
    pub b: Vec<f64>,
    /// `c`, `(N + 1) · dim` values.
    pub c: Vec<f64>,
    /// Lower bounds, `dim` values (may be −∞).
    pub lo: Vec<f64>,
    /// Upper bounds, `dim` values (may be +∞).
    pub hi: Vec<f64>,
}

/// A first-order constraint `x ≤ x_max,ij` (eq. 4 with `ṡ² = x`), `dim`
/// components per grid point, row-major by grid point.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstOrder {
    /// What it limits.
    pub limit: Limit,
    /// Components per grid point.
    pub dim: usize,
    /// The caps on `x`, `(N + 1) · dim` values (`+∞`: none).
    pub x_max: Vec<f64>,
}

/// A TOPP-RA instance: the grid, the constraints and the boundary speeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The grid `s_0 < … < s_N`.
    pub grid: Vec<f64>,
    /// Second-order constraints.
    pub second_order: Vec<SecondOrder>,
    /// First-order constraints.
    pub first_order: Vec<FirstOrder>,
    /// `ṡ²` at `s_0` (0: start at rest).
    pub x_start: f64,
    /// `ṡ²` at `s_N` (0: end at rest).
    pub x_end: f64,
}

impl Problem {
    /// A problem on `grid` with no constraints, at rest at both ends.
    pub fn at_rest(grid: Vec<f64>) -> Self {
        Problem {
            grid,
            second_order: Vec::new(),
            first_order: Vec::new(),
            x_start: 0.0,
            x_end: 0.0,
        }
    }

    /// Adds a second-order constraint.
    pub fn with_second_order(mut self, c: SecondOrder) -> Self {
        self.second_order.push(c);
        self
    }

    /// Adds a first-order constraint.
    pub fn with_first_order(mut self, c: FirstOrder) -> Self {
        self.first_order.push(c);
        self
    }
}

/// What an infeasible grid point cannot satisfy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cause {
    /// A limit; `joint` is 1-based (as on the robot), `None` for a
    /// limit that is not per joint.
    Limit {
        /// Which limit.
        limit: Limit,
        /// 1-based joint.
        joint: Option<usize>,
    },
    /// Reaching the next grid point's controllable speeds (eq. 11): the
    /// path cannot slow down in time for what follows.
    NextPoint,
    /// `ṡ² ≥ 0`, i.e. the limits would need the path to stand still or
    /// move backwards.
    NonNegative,
}

impl std::fmt::Display for Cause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cause::Limit {
                limit,
                joint: Some(j),
            } => write!(f, "the {limit} limit of joint {j}"),
            Cause::Limit { limit, joint: None } => write!(f, "the {limit} limit"),
            Cause::NextPoint => f.write_str("slowing down in time for the next grid point"),
            Cause::NonNegative => f.write_str("moving forwards at all (ṡ² ≥ 0)"),
        }
    }
}

/// The causes after the first, as " (together with …)".
fn together(with: &[Cause]) -> String {
    if with.is_empty() {
        return String::new();
    }
    let list: Vec<String> = with.iter().map(|c| c.to_string()).collect();
    format!(" (together with {})", list.join(" and "))
}

/// Why no time law exists or the input is malformed. Grid indices are
/// 0-based, `s` is the path parameter there.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ToppraError {
    /// Fewer than two points, or not strictly increasing and finite.
    #[error(
        "the grid needs at least two finite, strictly increasing points; point {index} is {value}"
    )]
    BadGrid {
        /// Where.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A constraint's arrays do not fit the grid.
    #[error(
        "the {limit} constraint has {len} coefficients in one of its arrays, expected {expected}"
    )]
    BadShape {
        /// Which constraint.
        limit: Limit,
        /// Length found.
        len: usize,
        /// Length expected.
        expected: usize,
    },
    /// A boundary `ṡ²` is negative or not finite.
    #[error("the boundary ṡ² must be finite and ≥ 0: {which} is {value}")]
    BadBoundary {
        /// `x_start` or `x_end`.
        which: &'static str,
        /// Its value.
        value: f64,
    },
    /// No `(s̈, ṡ²)` at grid point `index` keeps every limit.
    #[error(
        "no time law keeps the limits at grid point {index} (s = {s:.6}): {cause} cannot be met{}",
        together(with)
    )]
    Infeasible {
        /// Grid index.
        index: usize,
        /// Path parameter there.
        s: f64,
        /// The limit that cannot be kept (the first limit of the
        /// contradiction, if it has one).
        cause: Cause,
        /// The rest of the contradiction.
        with: Vec<Cause>,
    },
    /// The start speed is outside the controllable set `K_0`.
    #[error(
        "the path cannot start at ṡ² = {x_start}: from there the limits admit only ṡ² ∈ [{lo}, {hi}]"
    )]
    StartNotControllable {
        /// The requested `ṡ²`.
        x_start: f64,
        /// `K_0`.
        lo: f64,
        /// `K_0`.
        hi: f64,
    },
    /// The end speed is outside what the last grid point admits.
    #[error(
        "the path cannot end at ṡ² = {x_end}: the limits at its end admit only ṡ² ∈ [{lo}, {hi}]"
    )]
    EndNotFeasible {
        /// The requested `ṡ²`.
        x_end: f64,
        /// The feasible set of `s_N`.
        lo: f64,
        /// The feasible set of `s_N`.
        hi: f64,
    },
    /// Nothing bounds the speed at grid point `index` (no first-order cap
    /// and no row that bounds `ṡ²`).
    #[error(
        "nothing limits the path speed at grid point {index} (s = {s:.6}); add a velocity limit"
    )]
    Unbounded {
        /// Grid index.
        index: usize,
        /// Path parameter there.
        s: f64,
    },
    /// The greedy law comes to rest inside the path (`ṡ = 0` at two
    /// neighbouring grid points): it would take forever. A grid of a single
    /// interval with rest at both ends always stalls (one constant `s̈`
    /// cannot start and stop), so such a problem needs two intervals or more.
    #[error(
        "the path stalls between grid points {index} and {} (s = {s:.6}): the limits leave no speed there",
        index + 1
    )]
    Stalled {
        /// Grid index.
        index: usize,
        /// Path parameter there.
        s: f64,
    },
}

/// The time-optimal law of `problem` on its grid (Algorithm 1 of the paper:
/// backward pass, then the greedy forward pass).
pub fn parameterize(problem: &Problem) -> Result<TimeLaw, ToppraError> {
    validate(problem)?;
    let mut lp = StageLp::with_capacity(rows(problem) + 1);
    let k = controllable_sets(problem, &mut lp)?;
    let (x, u) = forward_pass(problem, &k)?;
    TimeLaw::new(problem.grid.clone(), x, u, k)
}

/// Two-sided rows per grid point (for the LP's buffers).
fn rows(problem: &Problem) -> usize {
    problem.second_order.iter().map(|c| c.dim).sum()
}

fn validate(p: &Problem) -> Result<(), ToppraError> {
    let g = &p.grid;
    if g.len() < 2 {
        return Err(ToppraError::BadGrid {
            index: g.len(),
            value: f64::NAN,
        });
    }
    for (i, &s) in g.iter().enumerate() {
        if !s.is_finite() || (i > 0 && s <= g[i - 1]) {
            return Err(ToppraError::BadGrid { index: i, value: s });
        }
    }
    let points = g.len();
    let shape = |limit, dim: usize, lens: &[usize]| {
        let expected = points * dim;
        match lens.iter().find(|&&l| l != expected) {
            Some(&len) => Err(ToppraError::BadShape {
                limit,
                len,
                expected,
            }),
            None => Ok(()),
        }
    };
    for c in &p.second_order {
        shape(c.limit, c.dim, &[c.a.len(), c.b.len(), c.c.len()])?;
        if c.lo.len() != c.dim || c.hi.len() != c.dim {
            return Err(ToppraError::BadShape {
                limit: c.limit,
                len: c.lo.len().min(c.hi.len()),
                expected: c.dim,
            });
        }
    }
    for c in &p.first_order {
        shape(c.limit, c.dim, &[c.x_max.len()])?;
    }
    for (which, value) in [("x_start", p.x_start), ("x_end", p.x_end)] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(ToppraError::BadBoundary { which, value });
        }
    }
    Ok(())
}

/// Loads grid point `i` into `lp`: its constraints and, if `next` is given,
/// `x + 2Δ_i u ∈ next` (eq. 11).
fn load_stage(p: &Problem, i: usize, next: Option<[f64; 2]>, lp: &mut StageLp) {
    lp.clear();
    for (ci, c) in p.first_order.iter().enumerate() {
        let at = &c.x_max[i * c.dim..(i + 1) * c.dim];
        for (j, &cap) in at.iter().enumerate() {
            lp.cap_x(
                cap,
                Tag::Cap {
                    c: ci as u32,
                    j: j as u32,
                },
            );
        }
    }
    for (ci, c) in p.second_order.iter().enumerate() {
        let base = i * c.dim;
        for j in 0..c.dim {
            let (a, b, cc) = (c.a[base + j], c.b[base + j], c.c[base + j]);
            let tag = Tag::Row {
                c: ci as u32,
                j: j as u32,
            };
            lp.row(a, b, c.lo[j] - cc, c.hi[j] - cc, tag);
        }
    }
    if let Some([lo, hi]) = next {
        let delta = p.grid[i + 1] - p.grid[i];
        lp.row(2.0 * delta, 1.0, lo, hi, Tag::Next);
    }
}

/// The backward pass: `K_N` and `K_i = Q_i(K_{i+1})` (eqs. 11–13).
fn controllable_sets(p: &Problem, lp: &mut StageLp) -> Result<Vec<[f64; 2]>, ToppraError> {
    let n = p.grid.len() - 1;
    let mut k = vec![[0.0; 2]; n + 1];
    load_stage(p, n, None, lp);
    let feasible = extremes(lp).map_err(|cert| infeasible(p, n, cert))?;
    if !within(p.x_end, feasible) {
        return Err(ToppraError::EndNotFeasible {
            x_end: p.x_end,
            lo: feasible[0],
            hi: feasible[1],
        });
    }
    k[n] = [p.x_end, p.x_end];
    for i in (0..n).rev() {
        load_stage(p, i, Some(k[i + 1]), lp);
        k[i] = extremes(lp).map_err(|cert| infeasible(p, i, cert))?;
    }
    Ok(k)
}

fn extremes(lp: &StageLp) -> Result<[f64; 2], Certificate> {
    Ok([lp.min_x()?, lp.max_x()?])
}

/// `x ∈ [lo, hi]` up to the rounding of the LP (relative 1e-12).
fn within(x: f64, [lo, hi]: [f64; 2]) -> bool {
    let tol = 1e-12 * hi.abs().max(1.0);
    x >= lo - tol && x <= hi + tol
}

/// The forward pass (eq. 15): the largest admissible `u_i` that keeps
/// `x_{i+1}` in `K_{i+1}`; returns `(x, u)`.
fn forward_pass(p: &Problem, k: &[[f64; 2]]) -> Result<(Vec<f64>, Vec<f64>), ToppraError> {
    let n = p.grid.len() - 1;
    if !within(p.x_start, k[0]) {
        return Err(ToppraError::StartNotControllable {
            x_start: p.x_start,
            lo: k[0][0],
            hi: k[0][1],
        });
    }
    let mut x = vec![0.0; n + 1];
    let mut u = vec![0.0; n];
    x[0] = p.x_start.clamp(k[0][0], k[0][1]);
    for i in 0..n {
        let u_max = largest_u(p, i, k[i + 1], x[i]);
        if !u_max.is_finite() {
            return Err(ToppraError::Unbounded {
                index: i,
                s: p.grid[i],
            });
        }
        let delta = p.grid[i + 1] - p.grid[i];
        // x_i ∈ K_i guarantees a u in range; rounding can put x_{i+1} an
        // ulp outside K_{i+1}, so it is clamped and u made consistent.
        let raw = x[i] + 2.0 * delta * u_max;
        debug_assert!(
            within(raw, [k[i + 1][0], f64::INFINITY]),
            "grid point {i}: x_(i+1) = {raw} below K_(i+1) = {:?}",
            k[i + 1]
        );
        let next = raw.clamp(k[i + 1][0], k[i + 1][1]);
        x[i + 1] = next.max(0.0);
        u[i] = (x[i + 1] - x[i]) / (2.0 * delta);
    }
    Ok((x, u))
}

/// The largest `u` at grid point `i` with `x` fixed (eq. 15): the smallest
/// upper bound of the rows and of `x + 2Δu ≤ K_{i+1}`. Straight from the
/// coefficients — with `x` fixed there is no polygon to build.
fn largest_u(p: &Problem, i: usize, next: [f64; 2], x: f64) -> f64 {
    let delta = p.grid[i + 1] - p.grid[i];
    let mut u_max = (next[1] - x) / (2.0 * delta);
    for c in &p.second_order {
        let r = i * c.dim..(i + 1) * c.dim;
        for (j, ((&a, &b), &cc)) in c.a[r.clone()]
            .iter()
            .zip(&c.b[r.clone()])
            .zip(&c.c[r])
            .enumerate()
        {
            if a.abs() < lp::TINY_A {
                continue; // a bound on x alone, kept by x ∈ K_i
            }
            let bound = if a > 0.0 { c.hi[j] } else { c.lo[j] };
            u_max = u_max.min((bound - cc - b * x) / a);
        }
    }
    u_max
}

/// The error for a contradiction at grid point `i`.
fn infeasible(p: &Problem, i: usize, cert: Certificate) -> ToppraError {
    let mut causes: Vec<Cause> = Vec::with_capacity(3);
    for tag in cert.into_iter().flatten() {
        let cause = cause_of(p, tag);
        if !causes.contains(&cause) {
            causes.push(cause);
        }
    }
    // the first limit (not a structural row) names the error
    let first = causes
        .iter()
        .position(|c| matches!(c, Cause::Limit { .. }))
        .unwrap_or(0);
    let cause = causes.get(first).copied().unwrap_or(Cause::NonNegative);
    if !causes.is_empty() {
        causes.remove(first);
    }
    ToppraError::Infeasible {
        index: i,
        s: p.grid[i],
        cause,
        with: causes,
    }
}

fn cause_of(p: &Problem, tag: Tag) -> Cause {
    let limit = |limit: Limit, j: u32| Cause::Limit {
        limit,
        joint: limit.per_joint().then_some(j as usize + 1),
    };
    match tag {
        Tag::Row { c, j } => limit(p.second_order[c as usize].limit, j),
        Tag::Cap { c, j } => limit(p.first_order[c as usize].limit, j),
        Tag::Next => Cause::NextPoint,
        Tag::NonNegative => Cause::NonNegative,
    }
}

#[cfg(test)]
mod tests;
