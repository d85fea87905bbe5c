//! Criterion benchmarks of the robot model, one per algorithm, on the same
//! random states as `robodraw robot bench` (see `robodraw_runtime::bench`).
//! Run: `cargo bench -p robodraw-runtime --bench robot`.

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_runtime::RobotModel;
use robodraw_runtime::bench::{Workload, sample_states};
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

criterion_group!(benches, algorithms);
criterion_main!(benches);
