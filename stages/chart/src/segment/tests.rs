//! Tests of `segment` on generated and real meshes.

use robodraw_mesh::mesh::{dot, normalize};
use robodraw_mesh::topology::NONE;
use robodraw_mesh::{Mesh, Topology};

use super::testmesh;
use super::*;

/// Faces of every chart.
fn chart_faces(c: &Charts) -> Vec<Vec<u32>> {
    let mut out = vec![Vec::new(); c.chart_count as usize];
    for (f, &l) in c.face_chart.iter().enumerate() {
        out[l as usize].push(f as u32);
    }
    out
}

/// Asserts the invariants of the `segment` artifact.
pub(crate) fn check_invariants(mesh: &Mesh, charts: &Charts, cfg: &SegmentConfig) {
    let topo = Topology::new(mesh);
    assert_eq!(charts.face_chart.len(), mesh.faces.len());
    let cos_cap = cfg.max_normal_deviation_deg.to_radians().cos();
    let normals = smoothed_normals(mesh);
    for (c, faces) in chart_faces(charts).iter().enumerate() {
        assert!(!faces.is_empty(), "chart {c} is empty");
        let inside = |f: u32| charts.face_chart[f as usize] == c as u32;
        // Connected.
        let mut seen = vec![false; mesh.faces.len()];
        let mut stack = vec![faces[0]];
        seen[faces[0] as usize] = true;
        let mut count = 0;
        while let Some(f) = stack.pop() {
            count += 1;
            for &g in &topo.face_neighbors[f as usize] {
                if g != NONE && inside(g) && !seen[g as usize] {
                    seen[g as usize] = true;
                    stack.push(g);
                }
            }
        }
        assert_eq!(count, faces.len(), "chart {c} is not connected");
        // Manifold and open.
        let mut boundary = 0;
        for e in 0..topo.edges.len() {
            let n = topo.faces_of_edge(e).iter().filter(|&&g| inside(g)).count();
            assert!(n <= 2, "chart {c} has {n} faces on edge {e}");
            boundary += (n == 1) as usize;
        }
        assert!(boundary > 0, "chart {c} is closed");
        // Caps.
        if charts.anchor_chart != Some(c as u32) {
            assert!(faces.len() <= cfg.max_chart_faces as usize);
            let mut sum = [0.0; 3];
            for &f in faces {
                let a = mesh.face_area(f as usize);
                let n = normals[f as usize];
                add_scaled(&mut sum, a, n);
            }
            let mean = normalize(sum);
            let (mut off, mut total) = (0.0, 0.0);
            for &f in faces {
                total += mesh.face_area(f as usize);
                if dot(normals[f as usize], mean) < cos_cap - 1e-12 {
                    off += mesh.face_area(f as usize);
                }
            }
            assert!(
                off <= CAP_AREA_SLACK * total * (1.0 + 1e-9),
                "chart {c} breaks the normal cap on {:.2} % of its area",
                100.0 * off / total
            );
        }
    }
}

#[test]
fn a_plane_is_one_chart() {
    let m = testmesh::grid(10, 8, 1.0, 0.8);
    let cfg = SegmentConfig::default();
    let c = segment(&m, &cfg).unwrap();
    assert_eq!(c.chart_count, 1);
    assert!(c.feature_edges.is_empty());
    check_invariants(&m, &c, &cfg);
}

#[test]
fn a_cube_gives_its_six_sides() {
    let m = testmesh::cube(4);
    let cfg = SegmentConfig::default();
    let c = segment(&m, &cfg).unwrap();
    assert_eq!(c.chart_count, 6);
    assert_eq!(c.feature_edges.len(), 12 * 4);
    check_invariants(&m, &c, &cfg);
    // Each chart is one side: all its normals are equal.
    for faces in chart_faces(&c) {
        let n0 = m.face_normal(faces[0] as usize);
        assert!(
            faces
                .iter()
                .all(|&f| dot(m.face_normal(f as usize), n0) > 1.0 - 1e-12)
        );
    }
}

#[test]
fn a_fold_is_cut_along_its_crease() {
    let m = testmesh::folded_sheet(6, 6, 60f64.to_radians());
    let cfg = SegmentConfig::default();
    let c = segment(&m, &cfg).unwrap();
    assert_eq!(c.chart_count, 2);
    check_invariants(&m, &c, &cfg);
    for (f, &l) in c.face_chart.iter().enumerate() {
        let left = m.corners(f).iter().all(|p| p[0] <= 1e-12);
        assert_eq!(l == c.face_chart[0], left, "face {f} is on the wrong side");
    }
}

#[test]
fn a_closed_smooth_surface_is_always_cut() {
    let m = testmesh::sphere(32, 16);
    for deviation in [50.0, 89.0] {
        let cfg = SegmentConfig {
            max_normal_deviation_deg: deviation,
            ..Default::default()
        };
        let c = segment(&m, &cfg).unwrap();
        assert!(c.chart_count >= 2, "sphere in {} charts", c.chart_count);
        check_invariants(&m, &c, &cfg);
    }
}

#[test]
fn the_normal_cap_splits_a_curved_sheet() {
    // A half cylinder: normals span 180°, so a 50° cap needs ≥ 2 charts.
    let mut m = testmesh::grid(24, 6, std::f64::consts::PI, 1.0);
    for p in &mut m.positions {
        let t = p[0];
        *p = [t.cos(), p[1], t.sin()];
    }
    // Orientation: outward is +radial; the grid faces +z, which maps to −radial here.
    for f in &mut m.faces {
        f.swap(1, 2);
    }
    let cfg = SegmentConfig::default();
    let c = segment(&m, &cfg).unwrap();
    assert!(c.chart_count >= 2);
    check_invariants(&m, &c, &cfg);
}

#[test]
fn footprint_across_a_crease_merges_the_two_charts() {
    let m = testmesh::folded_sheet(6, 6, 45f64.to_radians());
    let base = SegmentConfig {
        feature_angle_deg: 30.0,
        ..Default::default()
    };
    assert_eq!(segment(&m, &base).unwrap().chart_count, 2);
    let cfg = SegmentConfig {
        footprint: Some(Footprint {
            anchor: Anchor::Point([0.0, 0.5, 0.0]),
            radius: 0.2,
        }),
        ..base
    };
    let c = segment(&m, &cfg).unwrap();
    assert_eq!(c.chart_count, 1);
    assert_eq!(c.anchor_chart, Some(0));
    check_invariants(&m, &c, &cfg);
}

#[test]
fn footprint_on_a_cube_corner_keeps_the_disc_in_one_chart() {
    let m = testmesh::cube(6);
    let radius = 0.3;
    let corner = [1.0, 1.0, 1.0];
    let cfg = SegmentConfig {
        footprint: Some(Footprint {
            anchor: Anchor::Point(corner),
            radius,
        }),
        ..Default::default()
    };
    let c = segment(&m, &cfg).unwrap();
    check_invariants(&m, &c, &cfg);
    let anchor = c.anchor_chart.expect("anchor chart");
    for f in 0..m.faces.len() {
        let near = m
            .corners(f)
            .iter()
            .all(|p| robodraw_mesh::mesh::norm(robodraw_mesh::mesh::sub(*p, corner)) < radius);
        if near {
            assert_eq!(
                c.face_chart[f], anchor,
                "disc face {f} outside the anchor chart"
            );
        }
    }
    // The three sides are not merged whole: the union breaks the 50° cap.
    assert!(c.chart_count > 1);
}

#[test]
fn segmentation_is_deterministic() {
    let m = testmesh::sphere(40, 20);
    let cfg = SegmentConfig::default();
    assert_eq!(segment(&m, &cfg).unwrap(), segment(&m, &cfg).unwrap());
}

#[test]
fn bad_input_is_named() {
    let m = testmesh::grid(2, 2, 1.0, 1.0);
    let err = segment(&Mesh::default(), &SegmentConfig::default()).unwrap_err();
    assert_eq!(err, SegmentError::EmptyMesh);
    let cfg = SegmentConfig {
        feature_angle_deg: -1.0,
        ..Default::default()
    };
    let msg = segment(&m, &cfg).unwrap_err().to_string();
    assert!(msg.contains("segment.feature_angle_deg = -1"), "{msg}");
    let cfg = SegmentConfig {
        footprint: Some(Footprint {
            anchor: Anchor::Point([0.5, 0.5, 0.01]),
            radius: 0.1,
        }),
        ..Default::default()
    };
    let msg = segment(&m, &cfg).unwrap_err().to_string();
    assert!(msg.contains("10.00 mm off the object surface"), "{msg}");
    let mut bad = m.clone();
    bad.faces[1][2] = 99;
    assert!(matches!(
        segment(&bad, &SegmentConfig::default()),
        Err(SegmentError::FaceIndex {
            face: 1,
            vertex: 99,
            ..
        })
    ));
}

#[test]
fn real_meshes_keep_the_chart_invariants() {
    let Some(meshes) = testmesh::extra_meshes("real_meshes_keep_the_chart_invariants") else {
        return;
    };
    for (name, m) in meshes {
        let cfg = SegmentConfig::default();
        let c = segment(&m, &cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut sizes: Vec<usize> = chart_faces(&c).iter().map(Vec::len).collect();
        sizes.sort_unstable();
        let small = sizes.iter().filter(|&&s| s < 20).count();
        eprintln!(
            "{name}: {} charts ({small} under 20 faces, largest {:?}), {} feature edges",
            c.chart_count,
            &sizes[sizes.len().saturating_sub(5)..],
            c.feature_edges.len()
        );
        check_invariants(&m, &c, &cfg);
    }
}

#[test]
fn the_footprint_does_not_wrap_far_around_a_plate() {
    // A 1 × 1 × 0.2 plate, the anchor 5 cm from the rim of its top. Bottom
    // faces near x = 0.75 are within 0.3 in space but ~0.45 away along the
    // surface: not part of the footprint.
    let mut m = testmesh::cube(20);
    for p in &mut m.positions {
        p[2] *= 0.2;
    }
    let cfg = SegmentConfig {
        footprint: Some(Footprint {
            anchor: Anchor::Point([0.95, 0.5, 0.2]),
            radius: 0.3,
        }),
        ..Default::default()
    };
    let c = segment(&m, &cfg).unwrap();
    check_invariants(&m, &c, &cfg);
    let anchor = c.anchor_chart.unwrap();
    for f in 0..m.faces.len() {
        let x = m.corners(f).iter().map(|p| p[0]).sum::<f64>() / 3.0;
        if c.face_chart[f] == anchor && m.face_normal(f)[2] < -0.5 {
            assert!(x > 0.8, "bottom face {f} at x = {x} is in the anchor chart");
        }
    }
}

/// Runs `f` on the [`Context`] `segment` would use for `mesh`.
fn with_context<R>(mesh: &Mesh, cfg: &SegmentConfig, f: impl FnOnce(&Context) -> R) -> R {
    let surface = Surface::new(mesh, cfg);
    f(&surface.context(mesh, cfg))
}

#[test]
fn a_sliver_left_after_the_splits_joins_its_neighbour() {
    let m = testmesh::grid(10, 8, 1.0, 0.8);
    let cfg = SegmentConfig::default();
    let sliver = vec![0, 1];
    let rest: Vec<u32> = (2..m.faces.len() as u32).collect();
    with_context(&m, &cfg, |ctx| {
        let all = constraints::absorb_small(ctx, vec![sliver.clone(), rest.clone()], 50);
        assert_eq!(all, vec![(0..m.faces.len() as u32).collect::<Vec<_>>()]);
        // At the size limit it stays.
        let kept = constraints::absorb_small(ctx, vec![sliver.clone(), rest.clone()], 2);
        assert_eq!(kept.len(), 2);
    });
}

#[test]
fn slivers_beyond_the_normal_cap_stay_charts() {
    // Each side of a cube is 90° off its neighbours: none may join another,
    // however small the sides are counted.
    let m = testmesh::cube(4);
    let cfg = SegmentConfig::default();
    let mut sides: Vec<Vec<u32>> = vec![Vec::new(); 6];
    for f in 0..m.faces.len() {
        let n = m.face_normal(f);
        let axis = (0..3)
            .max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs()))
            .unwrap();
        sides[2 * axis + (n[axis] > 0.0) as usize].push(f as u32);
    }
    sides.sort_by_key(|s| s[0]);
    with_context(&m, &cfg, |ctx| {
        let out = constraints::absorb_small(ctx, sides.clone(), 10_000);
        assert_eq!(out, sides);
    });
}
