//! Benchmarks of the `segment` stage on the Stanford bunny (69,451 faces)
//! and of segment + flatten together (the issue's ≤ 300 ms on 2 threads).
//!
//! `cargo bench -p robodraw-chart --bench segment`; the mesh folder is
//! `ROBODRAW_EXTRA_MESHES` (default `../shared/meshes` next to the repo).

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_chart::{FlattenConfig, SegmentConfig, flatten, segment};
use robodraw_mesh::{LoadOptions, Mesh, MeshFormat, load};

fn bunny() -> Option<Mesh> {
    let dir = std::env::var("ROBODRAW_EXTRA_MESHES")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/meshes")
        });
    let bytes = std::fs::read(dir.join("stanford-bunny.obj")).ok()?;
    Some(
        load(
            &bytes,
            MeshFormat::Obj,
            &LoadOptions {
                metres_per_unit: 1.0,
            },
        )
        .expect("bunny loads")
        .mesh,
    )
}

fn bench(c: &mut Criterion) {
    let Some(mesh) = bunny() else {
        eprintln!(
            "skipped: segment benches: stanford-bunny.obj not found (set ROBODRAW_EXTRA_MESHES)"
        );
        return;
    };
    let cfg = SegmentConfig::default();
    let mut g = c.benchmark_group("bunny");
    g.sample_size(20);
    // segment is sequential; flatten runs its charts on rayon.
    g.bench_function("segment", |b| {
        b.iter(|| segment(black_box(&mesh), &cfg).unwrap())
    });
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let fcfg = FlattenConfig::default();
    g.bench_function("segment_flatten_2_threads", |b| {
        b.iter(|| {
            two.install(|| {
                flatten(&mesh, &segment(black_box(&mesh), &cfg).unwrap(), &fcfg).unwrap()
            })
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
