//! Benchmarks of the trajectory stages (issue 4 targets):
//! - spline + timing + transform of a 10,000-point pattern ≤ 20 ms;
//! - one trajectory sample ≤ 0.2 µs (random instant, binary search) and the
//!   8 kHz cursor (sequential instants).
//!
//! Run: `cargo bench -p robodraw-path --bench trajectory`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_path::fixtures::{self, Body};
use robodraw_path::pose::{default_t_0_m, default_t_r_j, object_in_base};
use robodraw_path::{
    SplineConfig, StrokeOrder, TimingConfig, Trajectory, spline, timing, transform,
};

/// 50 strokes × 200 points on a sphere of radius 0.1 m (mesh of 3,200 faces).
fn inputs() -> (robodraw_chart::SurfaceStrokes, robodraw_mesh::Mesh) {
    let body = Body::Sphere(0.1);
    (body.wrap(&fixtures::pattern(50, 200)), body.mesh(0.0, 40))
}

fn pose() -> nalgebra::Isometry3<f64> {
    object_in_base(
        &default_t_0_m(),
        &nalgebra::Isometry3::identity(),
        &default_t_r_j(),
    )
}

fn pipeline(c: &mut Criterion) {
    let (strokes, mesh) = inputs();
    let t_0_j = pose();
    let (scfg, tcfg) = (SplineConfig::default(), TimingConfig::default());
    c.bench_function("spline+timing+transform 10k points", |b| {
        b.iter(|| {
            let curves = spline(black_box(&strokes), &mesh, &scfg).unwrap();
            let path = timing(&curves, &tcfg).unwrap();
            black_box(transform(&path, &t_0_j))
        })
    });
    let shortest = SplineConfig {
        order: StrokeOrder::Shortest,
        ..SplineConfig::default()
    };
    c.bench_function("spline (shortest order) 10k points", |b| {
        b.iter(|| black_box(spline(black_box(&strokes), &mesh, &shortest).unwrap()))
    });
    let curves = spline(&strokes, &mesh, &scfg).unwrap();
    c.bench_function("timing 10k points", |b| {
        b.iter(|| black_box(timing(black_box(&curves), &tcfg).unwrap()))
    });
}

fn trajectory() -> Trajectory {
    let (strokes, mesh) = inputs();
    let curves = spline(&strokes, &mesh, &SplineConfig::default()).unwrap();
    transform(&timing(&curves, &TimingConfig::default()).unwrap(), &pose())
}

fn sampling(c: &mut Criterion) {
    let traj = trajectory();
    let d = traj.duration();
    // A fixed pseudo-random sequence of instants (xorshift), so runs compare.
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let times: Vec<f64> = (0..4096)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            d * (state >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect();
    let mut i = 0;
    c.bench_function("sample at a random instant", |b| {
        b.iter(|| {
            i = (i + 1) & 4095;
            black_box(traj.sample(black_box(times[i])))
        })
    });
    // The same instant again and again: the arithmetic alone, all in cache.
    let t_fixed = 0.37 * d;
    c.bench_function("sample at one instant (in cache)", |b| {
        b.iter(|| black_box(traj.sample(black_box(t_fixed))))
    });
    let mut sampler = traj.sampler();
    let mut t = 0.0;
    c.bench_function("sampler at 8 kHz (sequential)", |b| {
        b.iter(|| {
            t += 125e-6;
            if t > d {
                t = 0.0;
            }
            black_box(sampler.sample(black_box(t)))
        })
    });
}

criterion_group!(benches, pipeline, sampling);
criterion_main!(benches);
