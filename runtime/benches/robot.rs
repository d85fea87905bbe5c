//! Criterion benchmarks of the robot model, one per algorithm, on the same
//! random states as `robodraw robot bench` (see `robodraw_runtime::bench`).
//! Run: `cargo bench -p robodraw-runtime --bench robot`.

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_runtime::bench::{Workload, sample_states};
use robodraw_runtime::nalgebra::Vector3;
use robodraw_runtime::spatial::{Transform, rot_x};
use robodraw_runtime::{PathIkConfig, RobotModel, solve_path};
use std::hint::black_box;

fn algorithms(c: &mut Criterion) {
    let model = RobotModel::iiwa14();
    let states = sample_states(&model, 256);
    for w in Workload::ALL {
        let mut k = 0usize;
        c.bench_function(w.name(), |b| {
            b.iter(|| {
                k = (k + 1) % states.len();
                black_box(w.run(&model, black_box(&states[k])))
            })
        });
    }
}

/// The `check` stage's load: IK along 10,000 poses (a 0.15 m circle drawn
/// pen-down in front of the robot, 0.09 mm apart), with the default
/// settings (`path_ik_10k`) and with the `check` stage's (`path_ik_10k_check`:
/// the poses 5 ms apart, i.e. the circle drawn at 19 mm/s, ψ̇ ≤ 2 rad/s, a
/// jump beyond three times the smallest velocity limit).
fn path_ik(c: &mut Criterion) {
    let model = RobotModel::iiwa14();
    let poses: Vec<Transform> = (0..10_000)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 10_000.0;
            let p = Vector3::new(0.55 + 0.15 * a.cos(), 0.15 * a.sin(), 0.2);
            Transform::new(rot_x(std::f64::consts::PI), p)
        })
        .collect();
    let period = 5e-3;
    let check = PathIkConfig {
        max_psi_step: 2.0 * period,
        max_joint_step: 3.0 * 1.309 * period,
        ..PathIkConfig::default()
    };
    let mut g = c.benchmark_group("path");
    g.sample_size(10);
    for (name, cfg) in [
        ("path_ik_10k", PathIkConfig::default()),
        ("path_ik_10k_check", check),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| black_box(solve_path(&model, black_box(&poses), None, &cfg).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, algorithms, path_ik);
criterion_main!(benches);
