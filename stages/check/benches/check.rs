//! The `check` stage on a 40 mm plane pattern (three strokes, ~20 s of
//! drawing, ~4,000 samples at 5 ms) at a reachable pose, with either time law.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robodraw_check::{CheckConfig, OptimalConfig, check, check_time_optimal};
use robodraw_path::fixtures::{Body, plane_pattern};
use robodraw_path::{SplineConfig, TimingConfig, spline, timing, transform};
use robodraw_runtime::RobotModel;

fn bench(c: &mut Criterion) {
    let strokes = plane_pattern(3, 60);
    let mesh = Body::Plane.mesh(0.2, 20);
    let curves = spline(&strokes, &mesh, &SplineConfig::default()).unwrap();
    let timed = timing(&curves, &TimingConfig::default()).unwrap();
    let pose = Isometry3::from_parts(
        Translation3::new(0.55, 0.0, 0.05),
        UnitQuaternion::identity(),
    );
    let traj = transform(&timed, &pose);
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
