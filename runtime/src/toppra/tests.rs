//! Tests of the solver against closed forms, the limits at dense samples,
//! the builders' identities and the refusals.

use super::*;
use crate::bench::{toppra_path, toppra_path_at};
use crate::model::RobotModel;
use crate::urdf::N_JOINTS;
use nalgebra::Vector6;
use proptest::prelude::*;

/// One joint moving along `q(s) = s`: `q' = 1`, `q'' = 0`.
fn line_path(grid: &[f64]) -> JointPath {
    let mut p = JointPath::with_capacity(1, grid.len());
    for &s in grid {
        p.push(&[s], &[1.0], &[0.0]);
    }
    p
}

fn bang_bang(grid: Vec<f64>, v: f64, a: f64) -> Problem {
    let path = line_path(&grid);
    Problem::at_rest(grid)
        .with_first_order(joint_velocity(&path, &[v]))
        .with_second_order(joint_acceleration(&path, &[a]))
}

/// The continuous optimum of a rest-to-rest move of length `l` with speed
/// cap `v` and acceleration cap `a`: `ṡ² = min(2as, v², 2a(l − s))`.
fn optimal_x(s: f64, l: f64, v: f64, a: f64) -> f64 {
    (2.0 * a * s).min(v * v).min(2.0 * a * (l - s)).max(0.0)
}

/// Its duration: a trapezoid `l/v + v/a`, or a triangle `2√(l/a)` when the
/// cap is never reached.
fn optimal_duration(l: f64, v: f64, a: f64) -> f64 {
    if l >= v * v / a {
        l / v + v / a
    } else {
        2.0 * (l / a).sqrt()
    }
}

/// How much longer than the optimum the grid law may be. On the grid the
/// law *is* the optimum's `ṡ²` (see `bang_bang_matches_closed_form`), and
/// between grid points it interpolates `ṡ²` linearly — exact where the
/// optimum is linear in `s`, so only the intervals holding a kink of
/// `min(2as, v², 2a(l − s))` lose time: at most the grid law's time there
/// minus `Δ / v_kink`, the least time any law with speed ≤ `v_kink` needs.
/// `O(Δ²)` per kink.
fn kink_tolerance(grid: &[f64], v: f64, a: f64) -> f64 {
    let l = grid[grid.len() - 1];
    let (kinks, peak) = if l >= v * v / a {
        (vec![v * v / (2.0 * a), l - v * v / (2.0 * a)], v)
    } else {
        (vec![l / 2.0], (a * l).sqrt())
    };
    let mut tol = 0.0;
    for w in grid.windows(2) {
        if kinks.iter().any(|&k| k > w[0] && k < w[1]) {
            let (x0, x1) = (optimal_x(w[0], l, v, a), optimal_x(w[1], l, v, a));
            let delta = w[1] - w[0];
            tol += 2.0 * delta / (x0.sqrt() + x1.sqrt()) - delta / peak;
        }
    }
    tol
}

fn uniform(points: usize, l: f64) -> Vec<f64> {
    (0..points)
        .map(|i| l * i as f64 / (points - 1) as f64)
        .collect()
}

#[test]
fn bang_bang_matches_closed_form() {
    // (length, v, a): a trapezoid and a triangle
    for (l, v, a) in [(1.0, 0.5, 2.0), (1.0, 3.0, 2.0)] {
        for points in [11, 101, 1001] {
            let grid = uniform(points, l);
            let law = parameterize(&bang_bang(grid.clone(), v, a)).unwrap();
            for (i, &s) in grid.iter().enumerate() {
                let want = optimal_x(s, l, v, a);
                assert!((law.x[i] - want).abs() <= 1e-12 * want.max(1.0), "x[{i}]");
            }
            let (t, t_opt) = (law.duration(), optimal_duration(l, v, a));
            let tol = kink_tolerance(&grid, v, a) + 1e-12 * t_opt;
            assert!(
                t >= t_opt - 1e-12 * t_opt,
                "{t} shorter than the optimum {t_opt}"
            );
            assert!(t - t_opt <= tol, "{points} points: {t} − {t_opt} > {tol}");
        }
    }
}

#[test]
fn bang_bang_tolerance_shrinks_quadratically() {
    // the stated tolerance itself: ≈ 100× smaller for 10× more points
    let (l, v, a) = (1.0, 0.5, 2.0);
    let coarse = kink_tolerance(&uniform(101, l), v, a);
    let fine = kink_tolerance(&uniform(1001, l), v, a);
    assert!(fine < coarse / 50.0, "{coarse} → {fine}");
    assert!(fine / optimal_duration(l, v, a) < 1e-5);
}

/// A strictly increasing random grid on `[0, l]` from positive weights.
fn grid_from(weights: &[f64], l: f64) -> Vec<f64> {
    let total: f64 = weights.iter().sum();
    let mut s = vec![0.0];
    let mut acc = 0.0;
    for w in weights {
        acc += w;
        s.push(l * acc / total);
    }
    *s.last_mut().unwrap() = l;
    s
}

proptest! {
    /// The same on random non-uniform grids and limits.
    #[test]
    fn bang_bang_on_random_grids(
        l in 0.05..5.0f64,
        v in 0.05..3.0f64,
        a in 0.1..20.0f64,
        weights in proptest::collection::vec(0.2..5.0f64, 2..300),
    ) {
        let grid = grid_from(&weights, l);
        let law = parameterize(&bang_bang(grid.clone(), v, a)).unwrap();
        let (t, t_opt) = (law.duration(), optimal_duration(l, v, a));
        let tol = kink_tolerance(&grid, v, a) + 1e-10 * t_opt;
        prop_assert!(t >= t_opt - 1e-10 * t_opt && t - t_opt <= tol, "{t} vs {t_opt} ± {tol}");
        prop_assert_eq!(law.x[0], 0.0);
        prop_assert_eq!(law.x[grid.len() - 1], 0.0);
    }

    /// The torque coefficients are the dynamics: `a u + b x + c` equals
    /// `rnea(q, q' ṡ, q' u + q'' x) − Jᵀw` for any state (eq. 27).
    #[test]
    fn torque_coefficients_are_the_dynamics(
        q in proptest::array::uniform7(-1.5..1.5f64),
        dq in proptest::array::uniform7(-2.0..2.0f64),
        ddq in proptest::array::uniform7(-5.0..5.0f64),
        u in -3.0..3.0f64,
        x in 0.0..4.0f64,
        w in proptest::array::uniform6(-20.0..20.0f64),
    ) {
        let model = RobotModel::iiwa14();
        let mut path = JointPath::with_capacity(N_JOINTS, 1);
        path.push(&q, &dq, &ddq);
        let w = Vector6::from_column_slice(&w);
        let c = joint_torque(&model, &path, &model.limits().effort, &[w]);
        let (q, dq, ddq) = path.joints(0);
        let tau = model.rnea(&q, &(dq * x.sqrt()), &(dq * u + ddq * x))
            - model.tool_jacobian(&q).tr_mul(&w);
        for j in 0..N_JOINTS {
            let lin = c.a[j] * u + c.b[j] * x + c.c[j];
            prop_assert!((lin - tau[j]).abs() <= 1e-9 * (1.0 + tau[j].abs()), "joint {}", j + 1);
        }
    }
}

/// The iiwa on the benchmark's path with every limit kind; torque limits
/// scaled by `torque_scale` (below 1 so that they bind somewhere).
fn iiwa_problem(points: usize, torque_scale: f64, speed: Option<f64>) -> (Problem, JointPath) {
    let model = RobotModel::iiwa14();
    let (grid, path) = toppra_path(points);
    let torque = model.limits().effort.map(|t| t * torque_scale);
    let mut p = Problem::at_rest(grid)
        .with_first_order(joint_velocity(&path, &model.limits().velocity))
        .with_second_order(joint_acceleration(&path, &IIWA14_ACCELERATION_LIMITS))
        .with_second_order(joint_torque(&model, &path, &torque, &[]));
    if let Some(v) = speed {
        p = p.with_first_order(cartesian_speed(&model, &path, v));
    }
    (p, path)
}

/// One grid point's path as a `JointPath` (to build coefficients between
/// grid points).
fn point_path(s: f64) -> JointPath {
    let (q, dq, ddq) = toppra_path_at(s);
    let mut p = JointPath::with_capacity(N_JOINTS, 1);
    p.push(&q, &dq, &ddq);
    p
}

/// Largest excess over each limit kind at 1 ms samples, each *minus its
/// stated tolerance*: at a sample at `s` in `[s_i, s_{i+1}]` the
/// collocation law keeps a row `f = a u_i + b x + c` at `s_i`, so `f(s)`
/// may differ from a kept value by at most
/// `|a(s) − a_i||u_i| + |b(s) − b_i| x(s) + |b_i||x(s) − x_i| + |c(s) − c_i|`
/// (`O(Δ)`). Returns (excess beyond tolerance, largest excess relative to
/// the limit) per kind: velocity, acceleration, torque.
fn limit_excess(problem: &Problem, law: &TimeLaw, torque_scale: f64) -> [(f64, f64); 3] {
    let model = RobotModel::iiwa14();
    let vel = model.limits().velocity;
    let torque = model.limits().effort.map(|t| t * torque_scale);
    let mut out = [(f64::NEG_INFINITY, 0.0f64); 3];
    let mut note = |k: usize, value: f64, limit: f64, tol: f64| {
        out[k].0 = out[k].0.max(value.abs() - limit - tol - 1e-9 * limit);
        out[k].1 = out[k].1.max((value.abs() - limit) / limit);
    };
    for st in law.sample(1e-3) {
        let i = law.interval_at(st.t);
        let (here, grid) = (point_path(st.s), point_path(problem.grid[i]));
        let (q, dq, ddq) = here.joints(0);
        let (_, dq_i, ddq_i) = grid.joints(0);
        let (x, x_i, u) = (st.sd * st.sd, law.x[i], law.u[i]);
        for j in 0..N_JOINTS {
            let tol = (dq[j] - dq_i[j]).abs() * st.sd + dq_i[j].abs() * (st.sd - law.sd(i)).abs();
            note(0, dq[j] * st.sd, vel[j], tol);
            let tol = (dq[j] - dq_i[j]).abs() * u.abs()
                + (ddq[j] - ddq_i[j]).abs() * x
                + ddq_i[j].abs() * (x - x_i).abs();
            note(
                1,
                dq[j] * u + ddq[j] * x,
                IIWA14_ACCELERATION_LIMITS[j],
                tol,
            );
        }
        let (c, c_i) = (
            joint_torque(&model, &here, &torque, &[]),
            joint_torque(&model, &grid, &torque, &[]),
        );
        let tau = model.rnea(&q, &(dq * st.sd), &(dq * u + ddq * x));
        for j in 0..N_JOINTS {
            let tol = (c.a[j] - c_i.a[j]).abs() * u.abs()
                + (c.b[j] - c_i.b[j]).abs() * x
                + c_i.b[j].abs() * (x - x_i).abs()
                + (c.c[j] - c_i.c[j]).abs();
            note(2, tau[j], torque[j], tol);
        }
    }
    out
}

/// At 1 ms samples every limit holds to the tolerance of [`limit_excess`];
/// how far beyond the limit itself (2026-12-17): velocity 8e-5 / 2e-5 of
/// the limit at 1,000 / 2,000 points (`ṡ²` is continuous, so `O(Δ²)`),
/// acceleration 5.4 % / 2.7 % (`s̈` jumps at the grid points, `O(Δ)`).
/// The torque limits are scaled to 25 % so that the shoulder's binds.
#[test]
fn iiwa_limits_hold_at_dense_samples() {
    let scale = 0.25;
    let mut rel = Vec::new();
    for points in [1000, 2000] {
        let (problem, _) = iiwa_problem(points, scale, None);
        let law = parameterize(&problem).unwrap();
        let excess = limit_excess(&problem, &law, scale);
        for (k, name) in ["velocity", "acceleration", "torque"].iter().enumerate() {
            assert!(
                excess[k].0 <= 0.0,
                "{points} points, {name}: {:?}",
                excess[k]
            );
        }
        rel.push(excess.map(|e| e.1));
    }
    eprintln!("relative excess at 1,000 and 2,000 points: {rel:?}");
    // first-order convergence at least: twice the points, half the excess
    for k in 0..3 {
        assert!(rel[1][k] <= 0.55 * rel[0][k] + 1e-12, "{rel:?}");
    }
    assert!(rel[0][1] < 0.06 && rel[0][0] < 1e-4, "{rel:?}");
}

#[test]
fn iiwa_law_rests_at_both_ends_and_is_deterministic() {
    let (problem, _) = iiwa_problem(500, 0.35, Some(0.5));
    let law = parameterize(&problem).unwrap();
    assert_eq!(law.x[0], 0.0);
    assert_eq!(law.x[law.x.len() - 1], 0.0);
    let (start, end) = (law.state(0.0), law.state(law.duration()));
    assert_eq!((start.s, start.sd), (0.0, 0.0));
    assert!(
        (end.s - 1.0).abs() < 1e-12 && end.sd.abs() < 1e-12,
        "{end:?}"
    );
    assert_eq!(parameterize(&problem).unwrap(), law);
}

#[test]
fn time_optimal_law_touches_a_limit_in_every_interval() {
    // Theorem 1's bang-bang structure: each u_i is the largest admissible,
    // so in every interval either some row of grid point i is active or
    // x_{i+1} is at the top of K_{i+1}.
    let (problem, _) = iiwa_problem(300, 0.35, None);
    let law = parameterize(&problem).unwrap();
    let mut lp = StageLp::with_capacity(rows(&problem) + 1);
    for i in 0..law.u.len() {
        load_stage(&problem, i, Some(law.controllable[i + 1]), &mut lp);
        let (_, u_max) = lp.u_range(law.x[i]);
        let top = law.controllable[i + 1][1];
        assert!(
            (law.u[i] - u_max).abs() <= 1e-9 * (1.0 + u_max.abs())
                || (law.x[i + 1] - top).abs() <= 1e-9 * top.max(1.0),
            "interval {i}: u {} < u_max {u_max}",
            law.u[i]
        );
    }
}

#[test]
fn cartesian_speed_cap_holds() {
    let v = 0.3;
    let (problem, _) = iiwa_problem(1000, 1.0, Some(v));
    let law = parameterize(&problem).unwrap();
    let model = RobotModel::iiwa14();
    let mut peak = 0.0f64;
    for st in law.sample(1e-3) {
        let (q, dq, _) = point_path(st.s).joints(0);
        let speed = (model.tool_jacobian(&q).fixed_rows::<3>(0) * dq).norm() * st.sd;
        peak = peak.max(speed);
    }
    // binding (the arm could go faster) and kept to the discretisation
    assert!(peak > 0.99 * v && peak < 1.01 * v, "peak tool speed {peak}");
}

#[test]
fn torque_that_gravity_alone_breaks_is_refused_with_joint_and_place() {
    // arm stretched out horizontally (q2 = 90°), only the flange turns: the
    // shoulder must hold the arm's weight, and half of that is its limit
    let model = RobotModel::iiwa14();
    let grid = uniform(101, 1.0);
    let mut path = JointPath::with_capacity(N_JOINTS, grid.len());
    for &s in &grid {
        let q = [0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, s];
        path.push(&q, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], &[0.0; 7]);
    }
    let g2 = model.gravity_torques(&path.joints(0).0)[1].abs();
    assert!(g2 > 50.0, "the test needs a loaded shoulder: {g2}");
    let mut torque = model.limits().effort;
    torque[1] = 0.5 * g2;
    let (err, index, s) =
        refused_at_the_shoulder(&model, &path, grid, &torque, &IIWA14_ACCELERATION_LIMITS);
    // the backward pass meets the last grid point first
    assert_eq!((index, s), (100, 1.0));
    let msg = err.to_string();
    assert!(
        msg.contains("grid point 100") && msg.contains("joint 2"),
        "{msg}"
    );
}

#[test]
fn infeasible_stretch_inside_the_path_is_named_where_it_ends() {
    // the shoulder goes from upright (no gravity torque) down towards
    // horizontal and back up, with a torque limit the weight exceeds near
    // horizontal; a small acceleration limit keeps the arm from simply
    // falling through. The backward pass meets the stretch from its end.
    let model = RobotModel::iiwa14();
    let grid = uniform(201, 1.0);
    let pi = std::f64::consts::PI;
    let mut path = JointPath::with_capacity(N_JOINTS, grid.len());
    for &s in &grid {
        let (q2, dq2, ddq2) = (
            1.5 * (pi * s).sin(),
            1.5 * pi * (pi * s).cos(),
            -1.5 * pi * pi * (pi * s).sin(),
        );
        let q = [0.0, q2, 0.0, 0.0, 0.0, 0.0, 0.0];
        path.push(
            &q,
            &[0.0, dq2, 0.0, 0.0, 0.0, 0.0, 0.0],
            &[0.0, ddq2, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
    }
    let g = |i: usize| model.gravity_torques(&path.joints(i).0)[1].abs();
    let mut torque = model.limits().effort;
    torque[1] = 0.6 * g(100);
    let mut accel = IIWA14_ACCELERATION_LIMITS;
    accel[1] = 0.5;
    let (err, index, s) = refused_at_the_shoulder(&model, &path, grid.clone(), &torque, &accel);
    assert!(index > 100 && index < 200, "{err}");
    assert_eq!(s, grid[index]);
    // gravity alone exceeds the limit there, and not at the path's end
    assert!(g(index) > torque[1] && g(200) < torque[1], "{err}");
}

/// Parameterises `path` under the joint velocity, `accel` and `torque`
/// limits, which must be infeasible because of joint 2's torque; the error
/// and where the backward pass met it (grid index and s).
fn refused_at_the_shoulder(
    model: &RobotModel,
    path: &JointPath,
    grid: Vec<f64>,
    torque: &[f64; N_JOINTS],
    accel: &[f64; N_JOINTS],
) -> (ToppraError, usize, f64) {
    let problem = Problem::at_rest(grid)
        .with_first_order(joint_velocity(path, &model.limits().velocity))
        .with_second_order(joint_acceleration(path, accel))
        .with_second_order(joint_torque(model, path, torque, &[]));
    let err = parameterize(&problem).unwrap_err();
    let ToppraError::Infeasible {
        index,
        s,
        cause,
        ref with,
    } = err
    else {
        panic!("{err:?}")
    };
    let shoulder = Cause::Limit {
        limit: Limit::JointTorque,
        joint: Some(2),
    };
    assert!(cause == shoulder || with.contains(&shoulder), "{err}");
    (err, index, s)
}

#[test]
fn start_outside_controllable_set_is_refused() {
    let mut p = bang_bang(uniform(11, 1.0), 0.5, 2.0);
    p.x_start = 1.0; // above v² = 0.25
    assert!(matches!(
        parameterize(&p),
        Err(ToppraError::StartNotControllable { .. })
    ));
    let mut p = bang_bang(uniform(11, 1.0), 0.5, 2.0);
    p.x_end = 1.0;
    assert!(matches!(
        parameterize(&p),
        Err(ToppraError::EndNotFeasible { .. })
    ));
}

#[test]
fn unconstrained_and_malformed_problems_are_refused() {
    assert!(matches!(
        parameterize(&Problem::at_rest(vec![0.0, 0.5, 1.0])),
        Err(ToppraError::Unbounded { index: 0, .. })
    ));
    assert!(matches!(
        parameterize(&Problem::at_rest(vec![0.0, 0.0])),
        Err(ToppraError::BadGrid { index: 1, .. })
    ));
    let mut p = bang_bang(uniform(11, 1.0), 0.5, 2.0);
    p.second_order[0].a.pop();
    assert!(matches!(
        parameterize(&p),
        Err(ToppraError::BadShape { .. })
    ));
}

#[test]
fn zero_speed_cap_stops_or_stalls() {
    let grid = uniform(11, 1.0);
    let path = line_path(&grid);
    let problem = |zeros: &[usize]| {
        let mut v = joint_velocity(&path, &[1.0]);
        for &i in zeros {
            v.x_max[i] = 0.0;
        }
        Problem::at_rest(grid.clone())
            .with_first_order(v)
            .with_second_order(joint_acceleration(&path, &[1.0]))
    };
    // ṡ = 0 at one inner grid point is a stop: the law goes on after it
    let law = parameterize(&problem(&[5])).unwrap();
    assert_eq!(law.x[5], 0.0);
    assert!(law.duration().is_finite());
    // at two neighbouring ones the path cannot be traversed
    assert!(matches!(
        parameterize(&problem(&[5, 6])),
        Err(ToppraError::Stalled { index: 5, .. })
    ));
}

/// `s, ṡ, s̈` of a smooth law at time `t` (clamped to it).
fn smooth_state(law: &SmoothLaw, t: f64) -> [f64; 3] {
    let mut start = 0.0;
    for (k, p) in law.pieces.iter().enumerate() {
        if t < start + p.duration || k + 1 == law.pieces.len() {
            let x = (t - start).clamp(0.0, p.duration);
            let c = &p.s;
            return [
                ((c[3] * x + c[2]) * x + c[1]) * x + c[0],
                (3.0 * c[3] * x + 2.0 * c[2]) * x + c[1],
                6.0 * c[3] * x + 2.0 * c[2],
            ];
        }
        start += p.duration;
    }
    unreachable!("a law has pieces")
}

#[test]
fn smoothed_law_is_c2_with_bounded_jerk_and_keeps_the_bang_bang_limits() {
    let (l, v, a, window) = (0.3, 0.1, 1.0, 0.05);
    let law = parameterize(&bang_bang(uniform(301, l), v, a)).unwrap();
    let smooth = law.smoothed(window);
    assert!((smooth.duration() - (law.duration() + window)).abs() < 1e-9);
    let mut t = 0.0;
    let last = smooth.pieces.len() - 1;
    for (k, p) in smooth.pieces.iter().enumerate() {
        // continuity of s, ṡ, s̈ at every piece boundary
        let end = smooth_state(&smooth, t + p.duration - 1e-12);
        if k < last {
            let next = smooth_state(&smooth, t + p.duration + 1e-12);
            for d in 0..3 {
                assert!((end[d] - next[d]).abs() < 1e-8, "piece {k}, derivative {d}");
            }
        }
        // the jerk is 6 c3: bounded by 2 max|s̈| / T
        assert!(
            6.0 * p.s[3].abs() <= 2.0 * a / window * (1.0 + 1e-9),
            "piece {k}"
        );
        t += p.duration;
    }
    let first = smooth_state(&smooth, 0.0);
    let end = smooth_state(&smooth, smooth.duration());
    assert_eq!(first, [0.0, 0.0, 0.0], "starts at rest");
    assert!((end[0] - l).abs() < 1e-9 && end[1].abs() < 1e-9 && end[2].abs() < 1e-6);
    // the velocity and acceleration caps hold at dense samples
    for k in 0..=10_000 {
        let [_, sd, sdd] = smooth_state(&smooth, smooth.duration() * k as f64 / 10_000.0);
        assert!((-1e-12..=v * (1.0 + 1e-9)).contains(&sd), "ṡ = {sd}");
        assert!(sdd.abs() <= a * (1.0 + 1e-9), "s̈ = {sdd}");
    }
}
