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

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_chart::anchor::closest_point_on_mesh;
use robodraw_chart::{
    Anchor, Atlas, ChartUv, FlattenConfig, Footprint, Placement, SegmentConfig, flatten, map,
    segment,
};
use robodraw_mesh::{LoadOptions, Mesh, MeshFormat, load};
use robodraw_pattern::{Stroke, Strokes};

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

/// 100 strokes of 100 points: a spiral of loops, 1 × 1 (pattern units).
fn pattern() -> Strokes {
    let strokes = (0..100)
        .map(|s| {
            let points = (0..100)
                .map(|i| {
                    let t = i as f64 / 99.0 * std::f64::consts::TAU;
                    let r = 0.05 + 0.004 * s as f64;
                    [0.5 + r * t.cos(), 0.5 + r * t.sin()]
                })
                .collect();
            Stroke {
                points,
                closed: false,
                corners: vec![],
                source: format!("strokes[{s}]"),
            }
        })
        .collect();
    Strokes {
        strokes,
        info: Default::default(),
    }
}

fn bench(c: &mut Criterion) {
    let Some(mesh) = bunny() else {
        eprintln!("skipped: map bench: stanford-bunny.obj not found (set ROBODRAW_EXTRA_MESHES)");
        return;
    };
    let (lo, hi) = mesh.bounds().unwrap();
    let probe = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2]];
    let anchor = closest_point_on_mesh(&mesh, probe).point;
    let size = 0.03;
    let cfg = SegmentConfig {
        footprint: Some(Footprint {
            anchor: Anchor::Point(anchor),
            radius: size * 0.75,
        }),
        ..Default::default()
    };
    let atlas = flatten(
        &mesh,
        &segment(&mesh, &cfg).unwrap(),
        &FlattenConfig::default(),
    )
    .unwrap();
    let strokes = pattern();
    let placement = Placement {
        anchor: Some(Anchor::Point(anchor)),
        size: Some(size),
        ..Default::default()
    };
    // map is sequential.
    c.bench_function("bunny/map_10000_points", |b| {
        b.iter(|| map(black_box(&mesh), &atlas, &strokes, &placement).unwrap())
    });
    let whole = flatten(
        &mesh,
        &segment(&mesh, &SegmentConfig::default()).unwrap(),
        &FlattenConfig::default(),
    )
    .unwrap();
    let largest = whole
        .charts
        .iter()
        .max_by(|a, b| a.metrics.area.total_cmp(&b.metrics.area))
        .unwrap();
    let one = Atlas {
        charts: vec![ChartUv {
            id: 0,
            ..largest.clone()
        }],
    };
    let free = Placement::default();
    eprintln!(
        "largest chart: {} faces; {} charts in the atlas",
        largest.faces.len(),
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
