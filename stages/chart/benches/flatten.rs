//! Benchmarks of the `flatten` stage on the Stanford bunny (34,834 used
//! vertices, 69,451 faces, 5 holes), single thread unless named otherwise.
//!
//! `cargo bench -p robodraw-chart --bench flatten`; the mesh folder is
//! `ROBODRAW_EXTRA_MESHES` (default `../shared/meshes` next to the repo).
//!
//! * `bunny_one_chart/solve_chart`: one LSCM of the whole bunny as a single
//!   chart — local mesh, pins, assembly, ordering + symbolic, pinning,
//!   numeric factorisation (real LLᵀ + dense Schur complement: the bunny
//!   takes the real–complex split of `flatten::lscm`), solve, normalisation and
//!   all metrics (the issue's ≤ 100 ms target; libigl `igl::lscm` 0.47 s,
//!   plain faer normal equations 0.65 s here).
//! * `bunny_one_chart/phase_*`: the same, phase by phase (warm caches);
//!   the table printed first runs them in sequence with cold buffers, as
//!   `solve_chart` does.
//! * `bunny_one_chart/phase_6_numeric_complex_path`: the numeric phase on
//!   the complex LLᴴ path for comparison.
//! * `bunny_one_chart/flatten_until_valid`: the stage proper, which also
//!   splits the chart where the single LSCM folds and re-flattens the parts.
//! * `bunny_atlas_2_threads/segment_flatten`: `segment` with its defaults
//!   and `flatten` of its atlas on two threads (issue target ≤ 300 ms;
//!   uvunwrap 0.3 needs 0.82 s here for its 63-chart atlas), and
//!   `flatten_only` for the flatten share (both include the ARAP
//!   refinement of every chart, the default `flatten.method`).
//! * `bunny_anchor_chart/arap`: the ARAP refinement alone (factor of the
//!   cotangent Laplacian on the LSCM's symbolic analysis, local/global
//!   iterations to the default stop, turn, normalise) of the chart that
//!   holds the pattern in `tests/real_meshes.rs` (segment with the
//!   footprint of the 30 mm smiley at the bunny's back), issue 11's
//!   ≤ 50 ms target; `bunny_anchor_chart/lscm` is the LSCM of the same
//!   chart, and `flatten_chart` the stage's whole work on it (LSCM,
//!   metrics, ARAP, metrics).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use faer::c64;
use robodraw_chart::flatten::chart_mesh::ChartMesh;
use robodraw_chart::flatten::lscm::{self, LscmSymbolic, SolvePath};
use robodraw_chart::flatten::{
    FlattenConfig, flatten, flatten_faces, metrics, normalise, pins, solve_arap, solve_chart,
    solve_lscm,
};
use robodraw_chart::{Anchor, Charts, Footprint, SegmentConfig, segment};
use robodraw_mesh::Mesh;

fn bunny() -> Option<Mesh> {
    let dir = std::env::var("ROBODRAW_EXTRA_MESHES")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/meshes")
        });
    let bytes = std::fs::read(dir.join("stanford-bunny.obj")).ok()?;
    let opts = robodraw_mesh::LoadOptions {
        metres_per_unit: 1.0,
    };
    Some(
        robodraw_mesh::load(&bytes, robodraw_mesh::MeshFormat::Obj, &opts)
            .expect("bunny loads")
            .mesh,
    )
}

fn bench_bunny(c: &mut Criterion) {
    let Some(mesh) = bunny() else {
        eprintln!("skipped: flatten benches: stanford-bunny.obj not found");
        return;
    };
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let cfg = FlattenConfig::default();
    let faces: Vec<u32> = (0..mesh.faces.len() as u32).collect();
    let chart = ChartMesh::new(&mesh, &faces);
    let boundary = chart.boundary_vertices();
    let pin = pins::farthest_pair(&chart.positions, &boundary).unwrap();
    let assembled = lscm::assemble(&chart, cfg.degenerate_clamp);
    let symbolic = LscmSymbolic::analyse(&chart, &assembled).unwrap();
    let target = {
        let [p, q] = pin.map(|v| chart.positions[v as usize]);
        let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
        [c64::new(0.0, 0.0), c64::new(d, 0.0)]
    };
    let mut val = assembled.clone();
    let rhs = lscm::pin(&chart, &mut val, pin, target);
    let factor = symbolic.factorize(&chart, &val).unwrap();
    let x = factor.solve(&chart, rhs.clone()).unwrap();
    let uv: Vec<[f64; 2]> = x.iter().map(|z| [z.re, z.im]).collect();
    eprintln!(
        "bunny: {} vertices, {} faces, {} boundary vertices, nnz(C lower) {}, nnz(L) {}, supernodal {}, \
         real-complex split: {:?} coupled vertices",
        chart.vertex_count(),
        chart.faces.len(),
        boundary.len(),
        chart.row_idx.len(),
        symbolic.factor_nnz(),
        symbolic.is_supernodal(),
        symbolic.coupled_count()
    );

    print_phase_table(&mesh, &faces, &cfg);

    let mut g = c.benchmark_group("bunny_one_chart");
    g.sample_size(20);
    g.bench_function("solve_chart", |b| {
        b.iter(|| one_thread.install(|| solve_chart(&ChartMesh::new(&mesh, &faces), &cfg).unwrap()))
    });
    g.bench_function("phase_1_chart_mesh", |b| {
        b.iter(|| ChartMesh::new(&mesh, black_box(&faces)))
    });
    g.bench_function("phase_2_pins", |b| {
        b.iter(|| pins::farthest_pair(&chart.positions, &chart.boundary_vertices()))
    });
    g.bench_function("phase_3_assemble", |b| {
        b.iter(|| lscm::assemble(&chart, cfg.degenerate_clamp))
    });
    g.bench_function("phase_4_ordering_symbolic", |b| {
        b.iter(|| LscmSymbolic::analyse(&chart, &assembled))
    });
    g.bench_function("phase_5_pin", |b| {
        b.iter(|| {
            let mut val = assembled.clone();
            lscm::pin(&chart, &mut val, pin, target)
        })
    });
    g.bench_function("phase_6_numeric", |b| {
        b.iter(|| symbolic.factorize(&chart, &val).unwrap())
    });
    let complex = LscmSymbolic::analyse_with(&chart, &assembled, SolvePath::Complex).unwrap();
    g.bench_function("phase_6_numeric_complex_path", |b| {
        b.iter(|| complex.factorize(&chart, &val).unwrap())
    });
    g.bench_function("phase_7_solve", |b| {
        b.iter(|| factor.solve(&chart, rhs.clone()).unwrap())
    });
    g.bench_function("phase_8_normalise_metrics", |b| {
        b.iter(|| {
            let mut uv = uv.clone();
            normalise(&chart, &mut uv);
            metrics::chart_metrics(&chart, &uv)
        })
    });
    let charts = Charts {
        face_chart: vec![0; mesh.faces.len()],
        chart_count: 1,
        feature_edges: Vec::new(),
        anchor_chart: None,
    };
    g.bench_function("flatten_until_valid", |b| {
        b.iter(|| one_thread.install(|| flatten(&mesh, &charts, &cfg).unwrap()))
    });
    g.finish();

    // The stage pair as the pipeline runs it, on two threads.
    let two_threads = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let seg = SegmentConfig::default();
    let charts = segment(&mesh, &seg).unwrap();
    let atlas = flatten(&mesh, &charts, &cfg).unwrap();
    eprintln!(
        "bunny segment: {} charts -> {} flattened charts",
        charts.chart_count,
        atlas.charts.len()
    );
    let mut g = c.benchmark_group("bunny_atlas_2_threads");
    g.sample_size(20);
    g.bench_function("segment_flatten", |b| {
        b.iter(|| {
            two_threads.install(|| flatten(&mesh, &segment(&mesh, &seg).unwrap(), &cfg).unwrap())
        })
    });
    g.bench_function("flatten_only", |b| {
        b.iter(|| two_threads.install(|| flatten(&mesh, &charts, &cfg).unwrap()))
    });
    g.finish();
}

/// Runs the phases of `solve_chart` in sequence, as the stage does (cold
/// buffers each time), and prints the median time of each.
fn print_phase_table(mesh: &Mesh, faces: &[u32], cfg: &FlattenConfig) {
    const RUNS: usize = 15;
    let names = [
        "chart mesh",
        "pins",
        "assemble",
        "ordering + symbolic",
        "pin",
        "numeric",
        "solve",
        "normalise + metrics",
    ];
    let mut times = vec![Vec::new(); names.len()];
    for _ in 0..RUNS {
        let mut t = Instant::now();
        let mut lap = |k: usize| {
            times[k].push(t.elapsed().as_secs_f64() * 1e3);
            t = Instant::now();
        };
        let chart = ChartMesh::new(mesh, faces);
        lap(0);
        let pin = pins::farthest_pair(&chart.positions, &chart.boundary_vertices()).unwrap();
        lap(1);
        let mut val = lscm::assemble(&chart, cfg.degenerate_clamp);
        lap(2);
        let symbolic = LscmSymbolic::analyse(&chart, &val).unwrap();
        lap(3);
        let [p, q] = pin.map(|v| chart.positions[v as usize]);
        let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
        let rhs = lscm::pin(
            &chart,
            &mut val,
            pin,
            [c64::new(0.0, 0.0), c64::new(d, 0.0)],
        );
        lap(4);
        let factor = symbolic.factorize(&chart, &val).unwrap();
        lap(5);
        let x = factor.solve(&chart, rhs).unwrap();
        lap(6);
        let mut uv: Vec<[f64; 2]> = x.iter().map(|z| [z.re, z.im]).collect();
        normalise(&chart, &mut uv);
        black_box(metrics::chart_metrics(&chart, &uv));
        lap(7);
    }
    let mut total = 0.0;
    for (name, mut ts) in names.iter().zip(times) {
        ts.sort_by(f64::total_cmp);
        total += ts[RUNS / 2];
        eprintln!("  {name:<22} {:>7.2} ms (median of {RUNS})", ts[RUNS / 2]);
    }
    eprintln!("  {:<22} {total:>7.2} ms", "sum of medians");
}

/// The anchor chart of `tests/real_meshes.rs`'s bunny case: the smiley,
/// 30 mm wide, at (−25.3, 126.2, 11.5) mm.
fn bench_anchor_chart(c: &mut Criterion) {
    let Some(mesh) = bunny() else {
        eprintln!("skipped: flatten benches: stanford-bunny.obj not found");
        return;
    };
    let seg = SegmentConfig {
        footprint: Some(Footprint {
            anchor: Anchor::Point([-0.0253, 0.1262, 0.0115]),
            // Half the diagonal of the smiley's (square) box at 30 mm.
            radius: 0.5 * 0.030 * std::f64::consts::SQRT_2,
        }),
        ..SegmentConfig::default()
    };
    let charts = segment(&mesh, &seg).unwrap();
    let anchor = charts.anchor_chart.expect("the footprint has a chart");
    let faces: Vec<u32> = (0..mesh.faces.len() as u32)
        .filter(|&f| charts.face_chart[f as usize] == anchor)
        .collect();
    let cfg = FlattenConfig::default();
    let chart = ChartMesh::new(&mesh, &faces);
    let lscm = solve_lscm(&chart, &cfg).unwrap();
    let (_, refined) = solve_arap(&chart, &cfg, &lscm).unwrap();
    let parts = flatten_faces(&mesh, &faces, &cfg).unwrap();
    eprintln!(
        "bunny anchor chart: {} faces, {} vertices, {} part(s); ARAP {} iterations, energy {:.3e} -> {:.3e}",
        faces.len(),
        chart.vertex_count(),
        parts.len(),
        refined.energies.len() - 1,
        refined.energies[0],
        refined.energies.last().unwrap()
    );
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut g = c.benchmark_group("bunny_anchor_chart");
    g.bench_function("arap", |b| {
        b.iter(|| black_box(solve_arap(&chart, &cfg, &lscm).unwrap()))
    });
    g.bench_function("lscm", |b| {
        b.iter(|| black_box(solve_lscm(&chart, &cfg).unwrap()))
    });
    g.bench_function("flatten_chart", |b| {
        b.iter(|| one_thread.install(|| black_box(flatten_faces(&mesh, &faces, &cfg).unwrap())))
    });
    g.finish();
}

criterion_group!(benches, bench_bunny, bench_anchor_chart);
criterion_main!(benches);
