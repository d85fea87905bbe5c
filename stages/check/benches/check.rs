//! The `check` stage on a 40 mm plane pattern (three strokes, ~20 s of
//! drawing, ~4,000 samples at 5 ms) at a reachable pose, with either time law.

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_check::{CheckConfig, OptimalConfig, check, check_time_optimal};
use robodraw_path::fixtures::plane_trajectory;
use robodraw_runtime::RobotModel;

fn bench(c: &mut Criterion) {
    let traj = plane_trajectory();
    let model = RobotModel::iiwa14();
    let cfg = CheckConfig::default();
    let samples = check(&traj, &model, &cfg).unwrap().joints.len();
    c.bench_function(&format!("check/plane_pattern_{samples}_samples"), |b| {
        b.iter(|| check(&traj, &model, &cfg).unwrap())
    });
    // `timing.method = "time_optimal"`: the check, TOPP-RA on every motion,
    // the smoothing, the re-timing and the check of the re-timed plan.
    let opt = OptimalConfig::default();
    c.bench_function(
        &format!("check_time_optimal/plane_pattern_{samples}_samples"),
        |b| b.iter(|| check_time_optimal(&traj, &model, &cfg, &opt).unwrap()),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
