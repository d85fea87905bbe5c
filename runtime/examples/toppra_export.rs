//! Writes the TOPP-RA benchmark's problem (`robodraw_runtime::bench::
//! toppra_path`, 1,000 grid points) as JSON for the peer script
//! `benches/peers/toppra.sh`, with our durations and timings in it.
//!
//!   cargo run --release -p robodraw-runtime --example toppra_export -- OUT.json
//!
//! The JSON has the grid, `q`, `q'`, `q''` per grid point, the dynamics
//! terms the peer's torque constraint needs there (`M(q)`, `g(q)` and
//! `C(q, q')q'` = `rnea(q, q', 0) − g`), the limits, and per case (torque
//! limits at 100 % and 25 %) our duration and the time of the whole
//! parameterisation (constraints + passes) and of the passes alone, min and
//! median of 200 runs.

use robodraw_runtime::bench::{toppra_path, toppra_problem};
use robodraw_runtime::toppra::{IIWA14_ACCELERATION_LIMITS, parameterize};
use robodraw_runtime::{Joints, RobotModel};
use serde_json::json;
use std::time::Instant;

/// Min and median wall time of `runs` calls of `f`, ms.
fn time_ms(runs: usize, mut f: impl FnMut()) -> serde_json::Value {
    for _ in 0..runs / 10 {
        f();
    }
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    json!({ "min": t[0], "median": t[runs / 2] })
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .expect("usage: toppra_export OUT.json");
    let model = RobotModel::iiwa14();
    let (grid, path) = toppra_path(1000);
    let rows = |v: &[f64]| -> Vec<Vec<f64>> { v.chunks(7).map(|c| c.to_vec()).collect() };
    let (mut mass, mut gravity, mut coriolis) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..grid.len() {
        let (q, dq, _) = path.joints(i);
        let m = model.mass_matrix(&q);
        mass.push(
            (0..7)
                .map(|r| (0..7).map(|c| m[(r, c)]).collect::<Vec<f64>>())
                .collect::<Vec<_>>(),
        );
        let g = model.gravity_torques(&q);
        gravity.push(g.as_slice().to_vec());
        coriolis.push(
            (model.rnea(&q, &dq, &Joints::zeros()) - g)
                .as_slice()
                .to_vec(),
        );
    }
    let mut cases = Vec::new();
    for scale in [1.0, 0.25] {
        let problem = toppra_problem(&model, &path, &grid, scale);
        let law = parameterize(&problem).expect("the bench problem is feasible");
        let whole = time_ms(200, || {
            let p = toppra_problem(&model, &path, &grid, scale);
            std::hint::black_box(parameterize(&p).unwrap());
        });
        let solve = time_ms(200, || {
            std::hint::black_box(parameterize(&problem).unwrap());
        });
        cases.push(json!({
            "torque_scale": scale,
            "duration": law.duration(),
            "sd": law.x.iter().map(|x| x.sqrt()).collect::<Vec<f64>>(),
            "parameterize_ms": whole,
            "solve_ms": solve,
        }));
    }
    let doc = json!({
        "grid": grid,
        "q": rows(&path.q),
        "dq": rows(&path.dq),
        "ddq": rows(&path.ddq),
        "mass": mass,
        "gravity": gravity,
        "coriolis": coriolis,
        "velocity_limit": model.limits().velocity,
        "acceleration_limit": IIWA14_ACCELERATION_LIMITS,
        "torque_limit": model.limits().effort,
        "cases": cases,
    });
    std::fs::write(&out, serde_json::to_vec(&doc).unwrap()).expect("cannot write the JSON");
}
