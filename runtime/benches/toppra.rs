//! TOPP-RA on 1,000 grid points of a 7-joint iiwa path
//! (`robodraw_runtime::bench::toppra_path`) with joint velocity,
//! acceleration and torque limits. Target: ≤ 2 ms for the whole
//! parameterisation (constraints from the dynamics + both passes).
//! Run: `cargo bench -p robodraw-runtime --bench toppra`.
//!
//! - `toppra_1000/parameterize`: the constraints built from the path
//!   (2 RNEA calls + g(q) per grid point) and solved — what the issue times.
//! - `toppra_1000/solve`: the passes alone, on built constraints.
//! - `toppra_1000_torque25/…`: the same with the torque limits at 25 %,
//!   where the shoulder's binds.

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_runtime::RobotModel;
use robodraw_runtime::bench::{toppra_path, toppra_problem};
use robodraw_runtime::toppra::parameterize;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = RobotModel::iiwa14();
    let (grid, path) = toppra_path(1000);
    for (name, scale) in [("toppra_1000", 1.0), ("toppra_1000_torque25", 0.25)] {
        let mut g = c.benchmark_group(name);
        g.bench_function("parameterize", |b| {
            b.iter(|| {
                let p = toppra_problem(&model, black_box(&path), &grid, scale);
                black_box(parameterize(&p).unwrap().duration())
            })
        });
        let problem = toppra_problem(&model, &path, &grid, scale);
        g.bench_function("solve", |b| {
            b.iter(|| black_box(parameterize(black_box(&problem)).unwrap().duration()))
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
