//! Benchmarks of the `map` stage on the Stanford bunny, single thread:
//! - `bunny/map_10000_points`: 10,000 pattern points onto the anchor chart
//!   at a given size (issue 4's ≤ 5 ms);
//! - `bunny/search_largest_chart_10000_points`: the fit-inside placement
//!   search (issue 11's ≤ 20 ms) for the same pattern with no anchor and no
//!   size on the bunny's largest chart, the lift included;
//! - `bunny/map_no_anchor_10000_points`: the same over the whole atlas (all
//!   the candidate charts the search looks at).
//!
//! `cargo bench -p robodraw-chart --bench map`; the mesh folder is
//! `ROBODRAW_EXTRA_MESHES` (default `../shared/meshes` next to the repo).

mod fixtures;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_chart::{Anchor, Placement, map};

fn bench(c: &mut Criterion) {
    let Some(mesh) = fixtures::mesh("stanford-bunny.obj") else {
        eprintln!("skipped: map bench: stanford-bunny.obj not found (set ROBODRAW_EXTRA_MESHES)");
        return;
    };
    let anchor = fixtures::back_anchor(&mesh);
    let size = 0.03;
    let atlas = fixtures::anchored_atlas(&mesh, anchor, size);
    let strokes = fixtures::spiral();
    let placement = Placement {
        anchor: Some(Anchor::Point(anchor)),
        size: Some(size),
        ..Default::default()
    };
    // map is sequential.
    c.bench_function("bunny/map_10000_points", |b| {
        b.iter(|| map(black_box(&mesh), &atlas, &strokes, &placement).unwrap())
    });
    let (whole, one) = fixtures::whole_and_largest(&mesh);
    let free = Placement::default();
    eprintln!(
        "largest chart: {} faces; {} charts in the atlas",
        one.charts[0].faces.len(),
        whole.charts.len()
    );
    c.bench_function("bunny/search_largest_chart_10000_points", |b| {
        b.iter(|| map(black_box(&mesh), &one, &strokes, &free).unwrap())
    });
    c.bench_function("bunny/map_no_anchor_10000_points", |b| {
        b.iter(|| map(black_box(&mesh), &whole, &strokes, &free).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
