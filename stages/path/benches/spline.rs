//! Benchmarks of the `spline` stage on meshes of real size: a rotation-only
//! re-plan reruns `map` and what follows, so `spline` must take a few
//! milliseconds however large the object mesh is. Targets, for a 4-stroke,
//! ~250-point pattern 40 mm across: ≤ 5 ms on robodraw's rabbit (26,744
//! faces), ≤ 15 ms on the Stanford bunny (69,451 faces; measured only when
//! `ROBODRAW_EXTRA_MESHES` names the folder of the real meshes).
//!
//! Each mesh has three cases: the stage as it is (a grid of the faces near
//! the strokes), the same with a grid of the whole mesh, and the same with
//! parry's `TriMesh` (BVH and pseudo-normals over the whole mesh), which
//! the stage used before. All three give the same curves.
//!
//! Run: `ROBODRAW_EXTRA_MESHES=/work/shared/meshes cargo bench -p robodraw-path --bench spline`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_chart::SurfaceStrokes;
use robodraw_mesh::Mesh;
use robodraw_path::clearance::Clearance;
use robodraw_path::fixtures::{self, Cast, ParryDistance};
use robodraw_path::{SplineConfig, spline, spline_on};

/// The pattern: 4 strokes of 63 points (a wavy line, a circle, a spiral,
/// a wavy line), 40 mm across.
fn pattern(mesh: &Mesh, centre: [f64; 3], axis: usize) -> SurfaceStrokes {
    let cast = Cast {
        centre,
        axis,
        size: 0.04,
    };
    fixtures::cast(mesh, &fixtures::pattern(4, 63), cast)
}

fn bench(c: &mut Criterion, name: &str, mesh: &Mesh, strokes: &SurfaceStrokes) {
    let points: usize = strokes.strokes.iter().map(|s| s.points.len()).sum();
    let cfg = SplineConfig::default();
    let label = format!(
        "spline {name} ({} faces, {} strokes, {points} points)",
        mesh.faces.len(),
        strokes.strokes.len()
    );
    let curves = spline(strokes, mesh, &cfg).unwrap();
    let whole = |s: &SurfaceStrokes| spline_on(s, &Clearance::whole(mesh).unwrap(), &cfg).unwrap();
    let parry = |s: &SurfaceStrokes| spline_on(s, &ParryDistance::new(mesh), &cfg).unwrap();
    assert_eq!(curves, whole(strokes));
    assert_eq!(curves, parry(strokes));
    c.bench_function(&label, |b| {
        b.iter(|| black_box(spline(black_box(strokes), mesh, &cfg).unwrap()))
    });
    c.bench_function(&format!("{label}, whole-mesh grid"), |b| {
        b.iter(|| black_box(whole(black_box(strokes))))
    });
    c.bench_function(&format!("{label}, parry TriMesh"), |b| {
        b.iter(|| black_box(parry(black_box(strokes))))
    });
}

fn rabbit(c: &mut Criterion) {
    let mesh = robodraw_mesh::examples::rabbit();
    // The rabbit job's anchor on the left flank, seen from +y.
    let strokes = pattern(&mesh, [-0.005, 0.038, 0.040], 1);
    bench(c, "rabbit", &mesh, &strokes);
}

fn bunny(c: &mut Criterion) {
    let Ok(dir) = std::env::var("ROBODRAW_EXTRA_MESHES") else {
        eprintln!("skipped: spline bunny: ROBODRAW_EXTRA_MESHES is unset");
        return;
    };
    let bytes = std::fs::read(std::path::Path::new(&dir).join("stanford-bunny.obj"))
        .expect("stanford-bunny.obj in ROBODRAW_EXTRA_MESHES");
    let opts = robodraw_mesh::LoadOptions {
        metres_per_unit: 1.0,
    };
    let mesh = robodraw_mesh::load(&bytes, robodraw_mesh::MeshFormat::Obj, &opts)
        .expect("the bunny loads")
        .mesh;
    let (lo, hi) = mesh.bounds().unwrap();
    let centre = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    // Seen from above, like the crate's bunny test.
    let strokes = pattern(&mesh, centre, 2);
    bench(c, "bunny", &mesh, &strokes);
}

criterion_group!(benches, rabbit, bunny);
criterion_main!(benches);
