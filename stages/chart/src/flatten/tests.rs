//! Properties and bad inputs of the flatten stage.

use proptest::prelude::*;
use robodraw_mesh::Mesh;
use robodraw_mesh::mesh::{norm, sub};

use super::test_meshes::{disk, extra_meshes, grid, keep_faces};
use super::*;

fn all_faces(mesh: &Mesh) -> Vec<u32> {
    (0..mesh.faces.len() as u32).collect()
}

fn one_chart(mesh: &Mesh) -> Charts {
    Charts {
        face_chart: vec![0; mesh.faces.len()],
        chart_count: 1,
        feature_edges: Vec::new(),
        anchor_chart: None,
    }
}

/// Largest relative change of an edge length from 3D to UV.
fn max_edge_error(mesh: &Mesh, c: &ChartUv) -> f64 {
    let mut worst: f64 = 0.0;
    for t in &c.triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let l3 = norm(sub(
                mesh.positions[c.vertices[b] as usize],
                mesh.positions[c.vertices[a] as usize],
            ));
            let luv = (c.uv[b][0] - c.uv[a][0]).hypot(c.uv[b][1] - c.uv[a][1]);
            worst = worst.max((luv / l3 - 1.0).abs());
        }
    }
    worst
}

/// Mean relative change of an edge length from 3D to UV (each edge once
/// per triangle).
fn mean_edge_error(mesh: &Mesh, c: &ChartUv) -> f64 {
    let mut sum = 0.0;
    for t in &c.triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let l3 = norm(sub(
                mesh.positions[c.vertices[b] as usize],
                mesh.positions[c.vertices[a] as usize],
            ));
            let luv = (c.uv[b][0] - c.uv[a][0]).hypot(c.uv[b][1] - c.uv[a][1]);
            sum += (luv / l3 - 1.0).abs();
        }
    }
    sum / (3 * c.triangles.len()) as f64
}

fn uv_area_total(c: &ChartUv) -> f64 {
    c.triangles
        .iter()
        .map(|&t| metrics::uv_area(&c.uv, t))
        .sum()
}

/// Asserts the invariants every output chart has.
fn assert_valid(mesh: &Mesh, c: &ChartUv) {
    let m = &c.metrics;
    assert_eq!(
        (m.flipped, m.collapsed, m.overlaps),
        (0, 0, 0),
        "chart {}: {m:?}",
        c.id
    );
    assert!(m.qc_mean >= 1.0 && m.qc_mean.is_finite(), "{m:?}");
    let area3: f64 = c.faces.iter().map(|&f| mesh.face_area(f as usize)).sum();
    assert!(
        (uv_area_total(c) / area3 - 1.0).abs() < 1e-9,
        "UV area must equal 3D area"
    );
    assert!((m.area / area3 - 1.0).abs() < 1e-12);
    assert_eq!(c.faces.len(), c.triangles.len());
    assert!(c.faces.windows(2).all(|w| w[0] < w[1]));
    for (t, &f) in c.triangles.iter().zip(&c.faces) {
        assert_eq!(t.map(|v| c.vertices[v as usize]), mesh.faces[f as usize]);
    }
}

/// An irregular planar patch, tilted in space: interior vertices of a
/// 12 × 8 grid moved by up to ±jitter/2 cells (below ±0.25 no triangle
/// inverts, so the patch itself is not folded).
fn tilted_plane(jitter: f64, seed: u64) -> Mesh {
    let mut s = seed;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let offsets: Vec<[f64; 2]> = (0..13 * 9)
        .map(|_| [rnd() * jitter, rnd() * jitter])
        .collect();
    let (nx, ny) = (12u32, 8u32);
    grid(nx, ny, |x, y| {
        let i =
            (x * nx as f64).round() as usize + (y * ny as f64).round() as usize * (nx as usize + 1);
        let on_edge = x == 0.0 || y == 0.0 || x == 1.0 || y == 1.0;
        let (dx, dy) = if on_edge {
            (0.0, 0.0)
        } else {
            (offsets[i][0] / nx as f64, offsets[i][1] / ny as f64)
        };
        let (u, v) = (0.3 * (x + dx), 0.2 * (y + dy));
        // Plane spanned by two orthonormal vectors, through (1, 2, 3).
        let e1 = [0.6, 0.8, 0.0];
        let e2 = [-0.48, 0.36, 0.8];
        [
            1.0 + u * e1[0] + v * e2[0],
            2.0 + u * e1[1] + v * e2[1],
            3.0 + u * e1[2] + v * e2[2],
        ]
    })
}

#[test]
fn a_planar_patch_flattens_to_a_similarity() {
    let mesh = tilted_plane(0.4, 7);
    let out = flatten_faces(&mesh, &all_faces(&mesh), &FlattenConfig::default()).unwrap();
    assert_eq!(out.len(), 1);
    let c = &out[0];
    assert_valid(&mesh, c);
    assert!(c.metrics.qc_max - 1.0 < 1e-9, "{:?}", c.metrics);
    // With the area rescale a similarity is an isometry.
    assert!(
        max_edge_error(&mesh, c) < 1e-9,
        "{}",
        max_edge_error(&mesh, c)
    );
    assert!((c.metrics.area_p99 - 1.0).abs() < 1e-9 && (c.metrics.l2_stretch - 1.0).abs() < 1e-9);
}

#[test]
fn a_cylinder_patch_unrolls_isometrically() {
    // Half a turn of radius 0.05 m, 0.08 m high: flat quads, so exactly developable.
    let (r, turn) = (0.05, std::f64::consts::PI);
    let mesh = grid(24, 10, |x, y| {
        [r * (turn * x).cos(), r * (turn * x).sin(), 0.08 * y]
    });
    let out = flatten_faces(&mesh, &all_faces(&mesh), &FlattenConfig::default()).unwrap();
    assert_eq!(out.len(), 1);
    assert_valid(&mesh, &out[0]);
    assert!(
        max_edge_error(&mesh, &out[0]) < 1e-9,
        "{}",
        max_edge_error(&mesh, &out[0])
    );
    assert!(out[0].metrics.qc_max - 1.0 < 1e-9);
}

#[test]
fn uv_is_centred_and_pins_lie_on_the_u_axis() {
    let mesh = disk(6, |x, y| 0.2 * (x * x - y * y));
    let c = &flatten_faces(&mesh, &all_faces(&mesh), &FlattenConfig::default()).unwrap()[0];
    assert_valid(&mesh, c);
    let [p, q] = c.pins.map(|v| c.uv[v as usize]);
    assert!((p[1] - q[1]).abs() < 1e-12 && q[0] > p[0]);
    let (mut cu, mut cv, mut w) = (0.0, 0.0, 0.0);
    for &t in &c.triangles {
        let a = metrics::uv_area(&c.uv, t);
        cu += a * t.iter().map(|&v| c.uv[v as usize][0]).sum::<f64>() / 3.0;
        cv += a * t.iter().map(|&v| c.uv[v as usize][1]).sum::<f64>() / 3.0;
        w += a;
    }
    assert!(cu.abs() / w < 1e-12 && cv.abs() / w < 1e-12);
    // Pins are the farthest boundary pair: opposite points of the rim.
    let d = norm(sub(
        mesh.positions[c.vertices[c.pins[0] as usize] as usize],
        mesh.positions[c.vertices[c.pins[1] as usize] as usize],
    ));
    assert!(d > 1.99, "{d}");
}

#[test]
fn a_curved_disk_flattens_without_flips_and_nearly_conformal() {
    // Spherical cap of 60° half-angle on the unit disk.
    let mesh = disk(16, |x, y| (4.0 / 3.0 - x * x - y * y).max(0.0).sqrt());
    let cfg = FlattenConfig {
        method: FlattenMethod::Lscm,
        ..FlattenConfig::default()
    };
    let out = flatten_faces(&mesh, &all_faces(&mesh), &cfg).unwrap();
    assert_eq!(out.len(), 1);
    assert_valid(&mesh, &out[0]);
    assert!(out[0].metrics.qc_mean < 1.05, "{:?}", out[0].metrics);
    // Its ARAP refinement trades a little of that for lengths, unfolded.
    let arap = &out[0].alternative.as_ref().unwrap().metrics;
    assert!(arap.is_valid_map() && arap.qc_mean < 1.1, "{arap:?}");
}

#[test]
fn a_mesh_with_holes_flattens_as_one_chart() {
    let base = grid(30, 20, |x, y| {
        [x, 0.7 * y, 0.15 * (3.0 * x).sin() * (2.0 * y).cos()]
    });
    let hole = |c: [f64; 3], x0: f64, y0: f64| (c[0] - x0).hypot(c[1] - y0) < 0.12;
    let mesh = keep_faces(&base, |_, t| {
        let c = [0, 1, 2].map(|k| (t[0][k] + t[1][k] + t[2][k]) / 3.0);
        !hole(c, 0.3, 0.35) && !hole(c, 0.7, 0.35)
    });
    let topo = robodraw_mesh::Topology::new(&mesh);
    assert_eq!(
        topo.boundary_loops(&mesh, |_| true).len(),
        3,
        "outer rim and two holes"
    );
    let out = flatten_faces(&mesh, &all_faces(&mesh), &FlattenConfig::default()).unwrap();
    assert_eq!(out.len(), 1);
    assert_valid(&mesh, &out[0]);
    assert!(out[0].metrics.qc_mean < 1.05, "{:?}", out[0].metrics);
}

/// A flat ramp of 1.5 turns (a helicoid of tiny pitch): almost isometric to
/// an annulus sector of 540°, so LSCM unrolls it over itself without any
/// flipped triangle. Only the overlap test sees it, and the chart is split.
#[test]
fn a_spiral_ramp_that_overlaps_itself_is_split_until_valid() {
    let turns = 1.5 * std::f64::consts::TAU;
    let mesh = grid(90, 6, |x, y| {
        let (r, t) = (1.0 + y, turns * x);
        [r * t.cos(), r * t.sin(), 0.02 * t]
    });
    let chart = ChartMesh::new(&mesh, &all_faces(&mesh));
    let whole = solve_chart(&chart, &FlattenConfig::default()).unwrap();
    assert_eq!(whole.metrics.flipped, 0);
    assert!(whole.metrics.overlaps > 0, "{:?}", whole.metrics);

    let out = flatten_faces(&mesh, &all_faces(&mesh), &FlattenConfig::default()).unwrap();
    assert!(out.len() >= 2);
    let mut covered: Vec<u32> = out.iter().flat_map(|c| c.faces.iter().copied()).collect();
    covered.sort_unstable();
    assert_eq!(covered, all_faces(&mesh), "the parts partition the chart");
    for c in &out {
        assert_valid(&mesh, c);
    }
}

#[test]
fn the_qc_limit_splits_a_distorted_chart() {
    let mesh = disk(12, |x, y| (1.05 - x * x - y * y).max(0.0).sqrt());
    let plain = flatten_faces(&mesh, &all_faces(&mesh), &FlattenConfig::default()).unwrap();
    assert_eq!(plain.len(), 1);
    let limit = 1.0 + 0.5 * (plain[0].metrics.qc_mean - 1.0);
    let cfg = FlattenConfig {
        max_qc_mean: Some(limit),
        ..FlattenConfig::default()
    };
    let out = flatten_faces(&mesh, &all_faces(&mesh), &cfg).unwrap();
    assert!(out.len() >= 2);
    for c in &out {
        assert_valid(&mesh, c);
        // Both flattenings keep the limit, so both methods give these charts.
        assert!(c.metrics.qc_mean <= limit);
        assert!(c.alternative.as_ref().unwrap().metrics.qc_mean <= limit);
    }
}

#[test]
fn two_components_become_two_charts() {
    let a = grid(4, 4, |x, y| [x, y, 0.0]);
    let mut mesh = a.clone();
    let off = mesh.positions.len() as u32;
    mesh.positions
        .extend(a.positions.iter().map(|p| [p[0] + 3.0, p[1], 0.5 * p[0]]));
    mesh.faces
        .extend(a.faces.iter().map(|t| t.map(|v| v + off)));
    let atlas = flatten(&mesh, &one_chart(&mesh), &FlattenConfig::default()).unwrap();
    assert_eq!(atlas.charts.len(), 2);
    assert_eq!(
        atlas
            .charts
            .iter()
            .map(|c| (c.id, c.source_chart))
            .collect::<Vec<_>>(),
        vec![(0, 0), (1, 0)]
    );
    assert_eq!(atlas.charts[0].faces, (0..32).collect::<Vec<u32>>());
}

#[test]
fn bad_inputs_have_clear_errors() {
    let mesh = grid(3, 3, |x, y| [x, y, 0.0]);
    let cfg = FlattenConfig::default();
    assert_eq!(flatten_faces(&mesh, &[], &cfg), Err(FlattenError::NoFaces));
    let e = flatten_faces(&mesh, &[0, 99], &cfg).unwrap_err();
    assert_eq!(
        e,
        FlattenError::FaceOutOfRange {
            position: 1,
            face: 99,
            face_count: 18
        }
    );
    assert!(
        e.to_string().contains("entry 1 of the face set is face 99"),
        "{e}"
    );
    assert_eq!(
        flatten_faces(&mesh, &[3, 1, 3], &cfg),
        Err(FlattenError::DuplicateFace { face: 3 })
    );

    let mut charts = one_chart(&mesh);
    charts.face_chart.pop();
    assert!(matches!(
        flatten(&mesh, &charts, &cfg),
        Err(FlattenError::ChartsMismatch {
            labels: 17,
            faces: 18
        })
    ));
    let mut charts = one_chart(&mesh);
    charts.face_chart[5] = 3;
    assert!(matches!(
        flatten(&mesh, &charts, &cfg),
        Err(FlattenError::ChartOutOfRange {
            face: 5,
            chart: 3,
            ..
        })
    ));
    let mut charts = one_chart(&mesh);
    charts.chart_count = 2;
    assert_eq!(
        flatten(&mesh, &charts, &cfg),
        Err(FlattenError::EmptyChart { chart: 1 })
    );
}

/// A limit no chart can meet ends in a single triangle that still fails:
/// a clear error naming the faces, not a panic or an endless split.
#[test]
fn a_chart_that_cannot_be_made_valid_is_an_error() {
    let mesh = grid(2, 2, |x, y| [x, y, 0.0]);
    let cfg = FlattenConfig {
        max_qc_mean: Some(0.5),
        ..FlattenConfig::default()
    };
    let e = flatten_faces(&mesh, &all_faces(&mesh), &cfg).unwrap_err();
    let FlattenError::Unflattenable {
        faces: 1,
        first_face,
        flipped: 0,
        depth,
        ref listed,
        ..
    } = e
    else {
        panic!("{e:?}");
    };
    assert!(depth >= 3 && listed == &vec![first_face], "{e:?}");
    let text = format!("the chart part of 1 faces containing face {first_face}");
    assert!(e.to_string().contains(&text), "{e}");
}

/// A closed surface has no boundary to pin: a clear error, no panic.
#[test]
fn a_closed_chart_cannot_be_flattened() {
    let mesh = Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        faces: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
    };
    let e = flatten(&mesh, &one_chart(&mesh), &FlattenConfig::default()).unwrap_err();
    assert_eq!(
        e,
        FlattenError::InChart {
            chart: 0,
            source: Box::new(FlattenError::NoBoundary {
                faces: 4,
                first_face: 0
            })
        }
    );
    assert!(
        e.to_string()
            .contains("segment chart 0: the chart of 4 faces containing face 0 is closed"),
        "{e}"
    );
}

#[test]
fn the_atlas_is_the_same_for_any_thread_count() {
    let base = grid(40, 30, |x, y| {
        [x, y, 0.3 * ((6.0 * x).sin() + (5.0 * y).cos())]
    });
    // Four charts by quadrant, one of them the spiral-like strongly curved part.
    let charts = Charts {
        face_chart: (0..base.faces.len())
            .map(|f| {
                let c = base.corners(f)[0];
                (c[0] > 0.5) as u32 + 2 * (c[1] > 0.5) as u32
            })
            .collect(),
        chart_count: 4,
        feature_edges: Vec::new(),
        anchor_chart: None,
    };
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| flatten(&base, &charts, &FlattenConfig::default()).unwrap())
    };
    let (one, four) = (run(1), run(4));
    assert_eq!(format!("{one:?}"), format!("{four:?}"));
    assert_eq!(one.charts.len(), 4);
    for c in &one.charts {
        assert_valid(&base, c);
    }
}

/// Real meshes as segment-like charts: each whole mesh (if it has a
/// boundary) and its two halves below and above the median height.
#[test]
fn real_meshes_flatten_without_flips() {
    let Some(meshes) = extra_meshes("real_meshes_flatten_without_flips") else {
        return;
    };
    for (name, mesh) in meshes {
        let topo = robodraw_mesh::Topology::new(&mesh);
        if !topo.boundary_loops(&mesh, |_| true).is_empty() {
            let atlas = flatten(&mesh, &one_chart(&mesh), &FlattenConfig::default())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            for c in &atlas.charts {
                assert_valid(&mesh, c);
            }
            let big = atlas.charts.iter().max_by_key(|c| c.faces.len()).unwrap();
            eprintln!(
                "{name} as one chart: {} valid charts, largest {} faces, qc mean {:.4}",
                atlas.charts.len(),
                big.faces.len(),
                big.metrics.qc_mean
            );
        }
        let mut heights: Vec<f64> = (0..mesh.faces.len())
            .map(|f| mesh.corners(f)[0][2])
            .collect();
        heights.sort_unstable_by(f64::total_cmp);
        let median = heights[heights.len() / 2];
        let charts = Charts {
            face_chart: (0..mesh.faces.len())
                .map(|f| (mesh.corners(f)[0][2] > median) as u32)
                .collect(),
            chart_count: 2,
            feature_edges: Vec::new(),
            anchor_chart: None,
        };
        let atlas = flatten(&mesh, &charts, &FlattenConfig::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        for c in &atlas.charts {
            assert_valid(&mesh, c);
        }
        let faces: usize = atlas.charts.iter().map(|c| c.faces.len()).sum();
        assert_eq!(faces, mesh.faces.len(), "{name}");
        eprintln!("{name}: {} charts from 2 halves", atlas.charts.len());
    }
}

/// The pipeline's own charts: `segment` with its defaults, then flatten.
/// Every chart is valid; prints the distortion of the largest one.
#[test]
fn real_meshes_segmented_flatten_without_flips() {
    let Some(meshes) = extra_meshes("real_meshes_segmented_flatten_without_flips") else {
        return;
    };
    for (name, mesh) in meshes {
        let charts = crate::segment(&mesh, &crate::SegmentConfig::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let atlas = flatten(&mesh, &charts, &FlattenConfig::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        // An ARAP map that folds is dropped (the bunny has one such chart of
        // its ~150): the chart keeps its valid LSCM and has no alternative;
        // every other chart draws with ARAP.
        let mut folded = 0;
        for c in &atlas.charts {
            assert_valid(&mesh, c);
            if c.arap.outcome == ArapOutcome::Folded {
                folded += 1;
                assert_eq!(c.method, FlattenMethod::Lscm, "{name} chart {}", c.id);
                assert!(c.alternative.is_none());
            } else {
                assert_eq!(c.method, FlattenMethod::Arap, "{name} chart {}", c.id);
            }
        }
        assert!(
            folded * 50 <= atlas.charts.len(),
            "{name}: {folded} charts fold under ARAP"
        );
        let big = atlas.charts.iter().max_by_key(|c| c.faces.len()).unwrap();
        let mut iterations: Vec<u32> = atlas.charts.iter().map(|c| c.arap.iterations).collect();
        iterations.sort_unstable();
        let capped = atlas
            .charts
            .iter()
            .filter(|c| c.arap.outcome == ArapOutcome::IterationCap)
            .count();
        eprintln!(
            "{name}: {} segment charts -> {} charts; largest {} faces, σ1/σ2 mean {:.4} p99 {:.3}; \
             ARAP iterations median {}, 90th percentile {}, most {}, {capped} at the cap, {folded} folded",
            charts.chart_count,
            atlas.charts.len(),
            big.faces.len(),
            big.metrics.qc_mean,
            big.metrics.qc_p99,
            iterations[iterations.len() / 2],
            iterations[iterations.len() * 9 / 10],
            iterations[iterations.len() - 1]
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// LSCM of any planar patch is a similarity (σ1/σ2 = 1 within 1e-9).
    #[test]
    fn planar_patches_are_similarities(jitter in 0.0..0.4f64, seed in 0u64..1000) {
        let mesh = tilted_plane(jitter, seed);
        let out = flatten_faces(&mesh, &all_faces(&mesh), &FlattenConfig::default()).unwrap();
        prop_assert_eq!(out.len(), 1);
        prop_assert!(out[0].metrics.qc_max - 1.0 < 1e-9);
        prop_assert_eq!(out[0].metrics.flipped, 0);
    }
}

// ---- ARAP ------------------------------------------------------------------

/// Largest relative change of an edge length from 3D to `uv` on `chart`.
fn chart_edge_error(chart: &ChartMesh, uv: &[[f64; 2]]) -> f64 {
    let mut worst: f64 = 0.0;
    for t in &chart.triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let l3 = norm(sub(chart.positions[b], chart.positions[a]));
            let luv = (uv[b][0] - uv[a][0]).hypot(uv[b][1] - uv[a][1]);
            worst = worst.max((luv / l3 - 1.0).abs());
        }
    }
    worst
}

fn cylinder_patch() -> Mesh {
    // Half a turn of radius 0.05 m, 0.08 m high: flat quads, exactly developable.
    let (r, turn) = (0.05, std::f64::consts::PI);
    grid(24, 10, |x, y| {
        [r * (turn * x).cos(), r * (turn * x).sin(), 0.08 * y]
    })
}

/// Started far from the answer — the LSCM unrolling sheared and stretched
/// by 30 % — ARAP brings a developable cylinder patch back to an isometry:
/// every edge keeps its length to 1e-6, and the energy falls to rounding.
#[test]
fn arap_unrolls_a_cylinder_patch_from_a_distorted_start() {
    let mesh = cylinder_patch();
    let chart = ChartMesh::new(&mesh, &all_faces(&mesh));
    let cfg = FlattenConfig::default();
    let lscm = solve_lscm(&chart, &cfg).unwrap();
    assert!(chart_edge_error(&chart, &lscm.uv) < 1e-9);
    let start: Vec<[f64; 2]> = lscm
        .uv
        .iter()
        .map(|p| {
            [
                1.3 * p[0] + 0.4 * p[1],
                0.9 * p[1] + 0.05 * (20.0 * p[0]).sin(),
            ]
        })
        .collect();
    assert!(chart_edge_error(&chart, &start) > 0.2);
    let stop = arap::ArapStop {
        max_iterations: 2000,
        relative_tolerance: 1e-12,
    };
    let refined = arap::refine(
        &chart,
        &lscm.symbolic,
        cfg.degenerate_clamp,
        &start,
        lscm.pins[0],
        stop,
    )
    .unwrap();
    let e = chart_edge_error(&chart, &refined.uv);
    assert!(
        e < 1e-6,
        "edge error {e:e} after {} iterations, energy {:e} → {:e}",
        refined.energies.len() - 1,
        refined.energies[0],
        refined.energies.last().unwrap()
    );
    // And through the stage: the ARAP map of the patch is an isometry too.
    let out = flatten_faces(&mesh, &all_faces(&mesh), &cfg).unwrap();
    assert_eq!(out[0].method, FlattenMethod::Arap);
    assert_valid(&mesh, &out[0]);
    assert!(max_edge_error(&mesh, &out[0]) < 1e-9);
}

/// Local and global steps each minimise the energy over their block, so it
/// never rises (to rounding), on curved charts where it cannot reach 0.
#[test]
fn arap_energy_decreases_monotonically() {
    let shapes = [
        disk(12, |x, y| 0.6 * (-(x * x + y * y) * 3.0).exp()),
        disk(10, |x, y| 0.3 * x * y + 0.2 * (3.0 * x).sin()),
        keep_faces(&super::test_meshes::holed_sphere(3), |_, p| {
            p.iter().all(|c| c[2] > -0.2)
        }),
    ];
    for (i, mesh) in shapes.iter().enumerate() {
        let chart = ChartMesh::new(mesh, &all_faces(mesh));
        let cfg = FlattenConfig::default();
        let lscm = solve_lscm(&chart, &cfg).unwrap();
        let stop = arap::ArapStop {
            max_iterations: 40,
            relative_tolerance: 0.0,
        };
        let r = arap::refine(
            &chart,
            &lscm.symbolic,
            cfg.degenerate_clamp,
            &lscm.uv,
            lscm.pins[0],
            stop,
        )
        .unwrap();
        assert_eq!(r.energies.len(), 41, "shape {i}");
        assert!(
            r.energies[0] > 1e-6,
            "shape {i} is curved: {:?}",
            r.energies[0]
        );
        for (k, w) in r.energies.windows(2).enumerate() {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-12),
                "shape {i}: energy rose at iteration {}: {:e} → {:e}",
                k + 1,
                w[0],
                w[1]
            );
        }
        assert!(
            r.energies[40] < 0.9 * r.energies[0],
            "shape {i}: {:?}",
            r.energies
        );
    }
}

/// ARAP keeps lengths better than LSCM on a doubly curved chart: on this
/// Gaussian bump the mean relative change of an edge's length falls from
/// 4.6 % to 2.9 % (the rest is the bump's curvature, which no flattening
/// removes: ARAP has converged after a few iterations, its energy halved).
#[test]
fn arap_keeps_lengths_where_lscm_does_not() {
    let mesh = disk(14, |x, y| 0.5 * (-(x * x + y * y) * 2.0).exp());
    let faces = all_faces(&mesh);
    let spread = |method| {
        let cfg = FlattenConfig {
            method,
            ..FlattenConfig::default()
        };
        let out = flatten_faces(&mesh, &faces, &cfg).unwrap();
        assert_eq!(out.len(), 1);
        let c = &out[0];
        assert_eq!(c.method, method);
        assert_valid(&mesh, c);
        mean_edge_error(&mesh, c)
    };
    let (lscm, arap) = (spread(FlattenMethod::Lscm), spread(FlattenMethod::Arap));
    assert!(
        arap < 0.7 * lscm,
        "edge length error: ARAP {arap:.4}, LSCM {lscm:.4}"
    );
}

/// Both flattenings are in every chart, whichever the job names, and they
/// cover the same triangles: `uv` and `alternative` swap with the method.
#[test]
fn every_chart_carries_both_flattenings() {
    let mesh = disk(8, |x, y| 0.3 * (x * x - y * y));
    let faces = all_faces(&mesh);
    let run = |method| {
        let cfg = FlattenConfig {
            method,
            ..FlattenConfig::default()
        };
        flatten_faces(&mesh, &faces, &cfg).unwrap().remove(0)
    };
    let (l, a) = (run(FlattenMethod::Lscm), run(FlattenMethod::Arap));
    let (la, aa) = (
        l.alternative.as_ref().unwrap(),
        a.alternative.as_ref().unwrap(),
    );
    assert_eq!(
        (la.method, aa.method),
        (FlattenMethod::Arap, FlattenMethod::Lscm)
    );
    assert_eq!(l.uv, aa.uv);
    assert_eq!(a.uv, la.uv);
    assert_eq!(l.metrics, aa.metrics);
    assert_eq!(l.arap, a.arap);
    assert!(matches!(
        a.arap.outcome,
        ArapOutcome::Converged | ArapOutcome::IterationCap
    ));
    assert!(a.arap.energy_end < a.arap.energy_start);
}

/// An ARAP map that folds is not used: the chart keeps its LSCM, says so,
/// and carries no ARAP alternative.
#[test]
fn a_folded_arap_map_falls_back_to_the_lscm() {
    let lscm_set = (FlattenMethod::Lscm, vec![[0.0; 2]], ChartMetrics::default());
    let folded = ChartMetrics {
        flipped: 3,
        ..ChartMetrics::default()
    };
    let arap_set = (FlattenMethod::Arap, vec![[1.0; 2]], folded);
    let (chosen, alternative) = choose(FlattenMethod::Arap, lscm_set.clone(), arap_set.clone());
    assert_eq!(chosen.0, FlattenMethod::Lscm);
    assert!(alternative.is_none());
    let ok = (FlattenMethod::Arap, vec![[1.0; 2]], ChartMetrics::default());
    let (chosen, alternative) = choose(FlattenMethod::Arap, lscm_set, ok);
    assert_eq!(chosen.0, FlattenMethod::Arap);
    assert_eq!(alternative.unwrap().0, FlattenMethod::Lscm);
}

/// No generated shape folds under ARAP: the curved disks, the holed sphere
/// flattened whole (split where its LSCM folds) and the project's rabbit and
/// whiteboard through `segment`.
#[test]
fn arap_folds_no_generated_shape() {
    let mut meshes = vec![
        (
            "bump".to_string(),
            disk(12, |x, y| 0.6 * (-(x * x + y * y) * 3.0).exp()),
        ),
        ("saddle".to_string(), disk(10, |x, y| 0.4 * (x * x - y * y))),
        (
            "holed sphere".to_string(),
            super::test_meshes::holed_sphere(4),
        ),
        ("cylinder".to_string(), cylinder_patch()),
    ];
    let segmented = [
        ("rabbit", robodraw_mesh::examples::rabbit()),
        ("whiteboard", robodraw_mesh::examples::whiteboard()),
    ];
    for (name, mesh) in meshes.drain(..) {
        let atlas = flatten(&mesh, &one_chart(&mesh), &FlattenConfig::default()).unwrap();
        assert_no_arap_fold(&name, &mesh, &atlas);
    }
    for (name, mesh) in segmented {
        let charts = crate::segment(&mesh, &crate::SegmentConfig::default()).unwrap();
        let atlas = flatten(&mesh, &charts, &FlattenConfig::default()).unwrap();
        assert_no_arap_fold(name, &mesh, &atlas);
    }
}

fn assert_no_arap_fold(name: &str, mesh: &Mesh, atlas: &Atlas) {
    for c in &atlas.charts {
        assert_valid(mesh, c);
        assert_eq!(
            c.method,
            FlattenMethod::Arap,
            "{name} chart {}: {:?}",
            c.id,
            c.arap
        );
        assert_ne!(c.arap.outcome, ArapOutcome::Folded, "{name} chart {}", c.id);
        let alt = c.alternative.as_ref().expect("the LSCM alternative");
        assert!(alt.metrics.is_valid_map());
    }
}
