//! One control step and one simulated tick, in steady contact (the pen
//! pressing 4 N while drawing a circle on a plate, hybrid control with the
//! optical fusion).
//! Run: `cargo bench -p robodraw-runtime --bench control`.

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_runtime::control::{ControlMode, Robot};
use robodraw_runtime::sim::SimConfig;
use robodraw_runtime::sim::fixtures::scene;

fn control(c: &mut Criterion) {
    let (mut cell, mut exec) = scene(ControlMode::HybridOptical, &SimConfig::default(), 60.0);
    // into steady contact: settle, descent, ramp and 1 s of circle
    for _ in 0..(3.5 / 125e-6) as usize {
        let s = cell.read();
        let (tau, _) = exec.step(&s);
        cell.write(&tau);
    }
    assert!(
        cell.truth().contact.is_some_and(|k| k.force > 3.0),
        "not in contact"
    );
    let s = cell.read();
    c.bench_function("control_step/hybrid_optical_in_contact", |b| {
        b.iter(|| exec.step(&s))
    });
    c.bench_function("tick/read_step_write", |b| {
        b.iter(|| {
            let s = cell.read();
            let (tau, _) = exec.step(&s);
            cell.write(&tau);
        })
    });
}

criterion_group!(benches, control);
criterion_main!(benches);
