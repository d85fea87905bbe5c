//! Tests of `map` on atlases built directly (UV known exactly) and on the
//! real meshes through segment and flatten.

use proptest::prelude::*;
use robodraw_mesh::Mesh;
use robodraw_mesh::mesh::{dot, norm, sub};
use robodraw_pattern::{Stroke, Strokes};

use super::*;
use crate::atlas::{ChartMetrics, ChartUv};
use crate::segment::testmesh;

/// A one-chart atlas of the whole mesh with UV = `uv_of(position)`.
fn atlas_with(mesh: &Mesh, uv_of: impl Fn([f64; 3]) -> [f64; 2]) -> Atlas {
    let n = mesh.positions.len() as u32;
    Atlas {
        charts: vec![ChartUv {
            id: 0,
            source_chart: 0,
            faces: (0..mesh.faces.len() as u32).collect(),
            vertices: (0..n).collect(),
            triangles: mesh.faces.clone(),
            uv: mesh.positions.iter().map(|&p| uv_of(p)).collect(),
            pins: [0, 1],
            metrics: ChartMetrics {
                area: mesh.area(),
                ..Default::default()
            },
            method: crate::atlas::FlattenMethod::Lscm,
            alternative: None,
            arap: Default::default(),
        }],
    }
}

fn strokes(lines: Vec<Vec<[f64; 2]>>) -> Strokes {
    Strokes {
        strokes: lines
            .into_iter()
            .enumerate()
            .map(|(i, points)| Stroke {
                points,
                closed: false,
                corners: vec![],
                source: format!("strokes[{i}]"),
            })
            .collect(),
        info: Default::default(),
    }
}

/// A zig-zag with sharp corners, 40 × 20 mm, centred on the origin.
fn zigzag() -> Strokes {
    let pts = (0..=8)
        .map(|i| {
            [
                -0.02 + 0.005 * i as f64,
                if i % 2 == 0 { -0.01 } else { 0.01 },
            ]
        })
        .collect();
    strokes(vec![pts, vec![[-0.02, 0.0], [0.02, 0.0]]])
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    norm(sub(a, b)) <= tol
}

proptest! {
    /// A pattern mapped onto a plane reproduces the pattern exactly.
    #[test]
    fn a_plane_reproduces_the_pattern(
        x in 0.03f64..0.07, y in 0.03f64..0.07, rot in -3.2f64..3.2, size in 0.005f64..0.05,
    ) {
        let mesh = testmesh::grid(13, 11, 0.1, 0.1);
        let atlas = atlas_with(&mesh, |p| [p[0], p[1]]);
        let pattern = zigzag();
        let placement = Placement {
            anchor: Some(Anchor::Point([x, y, 0.0])),
            size: Some(size),
            rotation: rot,
            clip: true,
            ..Default::default()
        };
        let out = map(&mesh, &atlas, &pattern, &placement).unwrap();
        let s = size / 0.04;
        let (sn, cs) = rot.sin_cos();
        for st in &out.strokes {
            prop_assert!((st.length_ratio - 1.0).abs() < 1e-9);
            prop_assert!(st.max_corner_angle_error_deg < 1e-6);
            for sp in &st.points {
                prop_assert!(sp.position[2].abs() < 1e-15);
                prop_assert!(close(sp.normal, [0.0, 0.0, 1.0], 1e-12));
                prop_assert!((sp.position[0] - sp.uv[0]).abs() < 1e-15 && (sp.position[1] - sp.uv[1]).abs() < 1e-15);
            }
        }
        // Without clipping, points of a pattern inside the plane are where
        // the similarity puts them.
        let inside = size * 0.56 < 0.03;
        if inside {
            let exact = map(&mesh, &atlas, &pattern, &Placement { clip: false, ..placement }).unwrap();
            for (st, src) in exact.strokes.iter().zip(&pattern.strokes) {
                for (sp, q) in st.points.iter().zip(&src.points) {
                    let want = [x + s * (cs * q[0] - sn * q[1]), y + s * (sn * q[0] + cs * q[1]), 0.0];
                    prop_assert!(close(sp.position, want, 1e-12));
                }
            }
        }
    }
}

/// A height field z = f(x, y) over a grid, with UV = (x, y).
fn bumpy() -> (Mesh, Atlas) {
    let mut mesh = testmesh::grid(20, 16, 0.2, 0.16);
    for p in &mut mesh.positions {
        p[2] = 0.02 * (12.0 * p[0]).sin() * (9.0 * p[1]).cos();
    }
    let atlas = atlas_with(&mesh, |p| [p[0], p[1]]);
    (mesh, atlas)
}

#[test]
fn every_face_centroid_round_trips_uv_to_3d_to_uv() {
    let (mesh, atlas) = bumpy();
    let chart = &atlas.charts[0];
    let view = lift::ChartView::new(&mesh, chart, NormalMode::Interpolated);
    for t in 0..chart.triangles.len() as u32 {
        let c = view.loc.corners(t);
        let uv = [
            (c[0][0] + c[1][0] + c[2][0]) / 3.0,
            (c[0][1] + c[1][1] + c[2][1]) / 3.0,
        ];
        let hit = view.loc.locate(uv).expect("centroid inside");
        let sp = view.lift(uv, hit);
        let [a, b, d] = mesh.corners(chart.faces[t as usize] as usize);
        let centroid = std::array::from_fn(|k| (a[k] + b[k] + d[k]) / 3.0);
        assert!(close(sp.position, centroid, 1e-12), "triangle {t}");
        let back = view.uv_at(view.local_triangle(sp.face).unwrap(), sp.bary);
        assert!((back[0] - uv[0]).abs() < 1e-12 && (back[1] - uv[1]).abs() < 1e-12);
    }
}

#[test]
fn interpolated_normals_are_continuous_and_face_normals_are_the_faces() {
    let (mesh, atlas) = bumpy();
    let line: Vec<[f64; 2]> = (0..=400).map(|i| [i as f64 * 1e-4, 0.0]).collect();
    let pattern = strokes(vec![line]);
    let placement = Placement {
        anchor: Some(Anchor::Point([0.1, 0.08, mesh_z(0.1, 0.08)])),
        size: Some(0.04),
        ..Default::default()
    };
    let smooth = map(&mesh, &atlas, &pattern, &placement).unwrap();
    let flat = map(
        &mesh,
        &atlas,
        &pattern,
        &Placement {
            normals: NormalMode::Face,
            ..placement
        },
    )
    .unwrap();
    let pts = &smooth.strokes[0].points;
    let step_max = pts
        .windows(2)
        .map(|w| norm(sub(w[1].normal, w[0].normal)))
        .fold(0.0, f64::max);
    let flat_pts = &flat.strokes[0].points;
    let flat_step_max = flat_pts
        .windows(2)
        .map(|w| norm(sub(w[1].normal, w[0].normal)))
        .fold(0.0, f64::max);
    assert!(
        step_max < 0.3 * flat_step_max,
        "smooth {step_max} vs face {flat_step_max}"
    );
    for sp in flat_pts {
        assert!(close(sp.normal, mesh.face_normal(sp.face as usize), 1e-15));
    }
    for sp in pts {
        assert!((norm(sp.normal) - 1.0).abs() < 1e-12);
        assert!(dot(sp.normal, mesh.face_normal(sp.face as usize)) > 0.9);
    }
}

fn mesh_z(x: f64, y: f64) -> f64 {
    0.02 * (12.0 * x).sin() * (9.0 * y).cos()
}

#[test]
fn up_aligns_the_pattern_and_a_mirrored_chart_is_not_mirrored() {
    let mesh = testmesh::grid(10, 10, 0.1, 0.1);
    let pattern = strokes(vec![
        vec![[0.0, 0.0], [0.0, 0.01]],
        vec![[0.0, 0.0], [0.01, 0.0]],
    ]);
    for (name, uv_of) in [
        (
            "rotated",
            Box::new(|p: [f64; 3]| [-p[1], p[0]]) as Box<dyn Fn([f64; 3]) -> [f64; 2]>,
        ),
        ("mirrored", Box::new(|p: [f64; 3]| [p[0], -p[1]])),
    ] {
        let atlas = atlas_with(&mesh, uv_of);
        let placement = Placement {
            anchor: Some(Anchor::Point([0.05, 0.05, 0.0])),
            size: Some(0.01),
            up: Some([0.0, 1.0, 0.3]),
            ..Default::default()
        };
        let out = map(&mesh, &atlas, &pattern, &placement).unwrap();
        let dir = |s: usize| {
            let p = &out.strokes[s].points;
            sub(p[1].position, p[0].position)
        };
        // Pattern +y runs along object +y, pattern +x along object +x
        // (as seen from outside, +z): not mirrored.
        assert!(
            close(dir(0), [0.0, 0.01, 0.0], 1e-12),
            "{name}: {:?}",
            dir(0)
        );
        assert!(
            close(dir(1), [0.01, 0.0, 0.0], 1e-12),
            "{name}: {:?}",
            dir(1)
        );
        // The recorded placement turns UV back so that the pattern reads
        // upright: pattern +y up, +x right, at the recorded scale.
        let pl = out.placement;
        assert_eq!(pl.mirrored, name == "mirrored", "{name}");
        let upright = |s: usize| {
            let p = &out.strokes[s].points;
            let (a, b) = (pl.upright(p[0].uv), pl.upright(p[1].uv));
            [(b[0] - a[0]) / pl.scale, (b[1] - a[1]) / pl.scale, 0.0]
        };
        assert!(close(upright(0), [0.0, 0.01, 0.0], 1e-12), "{name}");
        assert!(close(upright(1), [0.01, 0.0, 0.0], 1e-12), "{name}");
    }
}

#[test]
fn on_a_rectangle_the_default_is_the_gamma_fit_centred() {
    // On a rectangular chart the γ fit (3.25) fits with room to spare:
    // γ = 0.8 of min(0.2 / 0.04, 0.1 / 0.02) = 4, so the 40 × 20 mm zig-zag
    // becomes 160 × 80 mm, centred on the chart (3.22) to the search's
    // resolution (1/16 of a distance-field cell, 0.1 mm here).
    let mesh = testmesh::grid(10, 10, 0.2, 0.1);
    let atlas = atlas_with(&mesh, |p| [p[0], p[1]]);
    let out = map(&mesh, &atlas, &zigzag(), &Placement::default()).unwrap();
    let xs: Vec<f64> = out
        .strokes
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.position[0]))
        .collect();
    let ys: Vec<f64> = out
        .strokes
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.position[1]))
        .collect();
    let (xlo, xhi) = (
        xs.iter().cloned().fold(1.0, f64::min),
        xs.iter().cloned().fold(-1.0, f64::max),
    );
    let (ylo, yhi) = (
        ys.iter().cloned().fold(1.0, f64::min),
        ys.iter().cloned().fold(-1.0, f64::max),
    );
    assert!((xhi - xlo - 0.16).abs() < 1e-12 && (yhi - ylo - 0.08).abs() < 1e-12);
    let cell = 0.2 / field::FIELD_CELLS as f64;
    assert!(((xhi + xlo) / 2.0 - 0.1).abs() <= cell / 8.0, "{xlo} {xhi}");
    assert!(
        ((yhi + ylo) / 2.0 - 0.05).abs() <= cell / 8.0,
        "{ylo} {yhi}"
    );
    assert_eq!(out.fit.rule, FitRule::Largest);
    assert!((out.fit.of_gamma_fit - 1.0).abs() < 1e-12);
    assert!((out.fit.width - 0.16).abs() < 1e-9);
    assert!((out.fit.margin - 0.02 * 0.16).abs() < 1e-12);
}

/// An L-shaped plane: the square [0, 0.1]² without [0.05, 0.1]².
fn l_shape() -> (Mesh, Atlas) {
    let mut mesh = testmesh::grid(10, 10, 0.1, 0.1);
    mesh.faces.retain(|f| {
        let c: [f64; 3] = std::array::from_fn(|k| {
            f.iter()
                .map(|&v| mesh.positions[v as usize][k])
                .sum::<f64>()
                / 3.0
        });
        !(c[0] > 0.05 && c[1] > 0.05)
    });
    let atlas = atlas_with(&mesh, |p| [p[0], p[1]]);
    (mesh, atlas)
}

#[test]
fn the_default_on_a_non_convex_chart_lands_inside_it() {
    // The bounding-box fit (3.25) would put a square pattern over the L's
    // missing quarter; the search puts it into an arm, as large as fits.
    let (mesh, atlas) = l_shape();
    let square = strokes(vec![vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]]);
    let out = map(&mesh, &atlas, &dense(&square, 50), &Placement::default()).unwrap();
    let margin = out.fit.margin;
    for p in out.strokes.iter().flat_map(|s| &s.points) {
        let [x, y, _] = p.position;
        let clearance = if x <= 0.05 || y <= 0.05 {
            let to_l = if x <= 0.05 && y <= 0.05 {
                x.min(y)
            } else if x <= 0.05 {
                x.min(0.05 - x).min(0.1 - y)
            } else {
                y.min(0.05 - y).min(0.1 - x)
            };
            to_l.min(0.1 - x.max(y))
        } else {
            -1.0
        };
        assert!(
            clearance >= margin - 1e-12,
            "{x} {y}: {clearance} < {margin}"
        );
    }
    // An arm is 50 mm wide: the square is at most 50 / 1.04 mm, and the
    // search comes within the field's resolution of it.
    assert!(out.fit.width <= 0.05 / 1.04 + 1e-9, "{:?}", out.fit);
    assert!(out.fit.width >= 0.045, "{:?}", out.fit);
    assert!(out.fit.of_gamma_fit < 1.0);
}

#[test]
fn a_size_without_an_anchor_goes_where_it_has_most_room_or_names_the_largest() {
    let (mesh, atlas) = l_shape();
    let square = dense(
        &strokes(vec![vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]]),
        50,
    );
    let sized = Placement {
        size: Some(0.03),
        ..Default::default()
    };
    let out = map(&mesh, &atlas, &square, &sized).unwrap();
    assert_eq!(out.fit.rule, FitRule::Sized);
    assert!((out.fit.width - 0.03).abs() < 1e-12);
    let big = Placement {
        size: Some(0.06),
        ..Default::default()
    };
    let err = map(&mesh, &atlas, &square, &big).unwrap_err();
    let MapError::FitsNowhere { largest, .. } = err else {
        panic!("{err}")
    };
    assert!((0.045..=0.05).contains(&largest), "{largest}");
    let shrunk = map(
        &mesh,
        &atlas,
        &square,
        &Placement {
            fit: FitMode::Shrink,
            ..big
        },
    )
    .unwrap();
    assert_eq!(shrunk.fit.rule, FitRule::Shrunk);
    assert_eq!(shrunk.fit.requested, Some(0.06));
    assert!((shrunk.fit.width - largest).abs() < 1e-12);
}

#[test]
fn points_outside_the_chart_are_named_or_clipped() {
    // The vertices inside the hole stay in the chart with an empty one-ring,
    // which exercises the locator's fallback.
    let (mesh, atlas) = l_shape();
    let line = strokes(vec![vec![[0.0, 0.0], [0.02, 0.02], [0.04, 0.04]]]);
    let placement = Placement {
        anchor: Some(Anchor::Point([0.04, 0.04, 0.0])),
        size: Some(0.04),
        ..Default::default()
    };
    let err = map(&mesh, &atlas, &line, &placement).unwrap_err();
    let MapError::DoesNotFitAtAnchor(e) = &err else {
        panic!("unexpected {err}")
    };
    let NotFitAtAnchor {
        outside: Some(outside),
        largest,
        nearest: Some(nearest),
        ..
    } = e.as_ref()
    else {
        panic!("unexpected {err}")
    };
    assert_eq!((outside.stroke, outside.point), (0, 2));
    assert!(
        (outside.distance - 0.01).abs() < 1e-12,
        "{}",
        outside.distance
    );
    // Centred at (40, 40) mm the diagonal line reaches the missing quarter
    // at 10 mm from the centre: at most 20 mm wide, less the margin.
    assert!((0.019..=0.02 / 1.02 + 1e-9).contains(largest), "{largest}");
    // At 40 mm it fits 10.8 mm away (the line's end 0.8 mm inside the
    // left arm's edge x = 50 mm, or the lower arm's y = 50 mm).
    assert!((0.0105..0.0125).contains(&nearest.distance), "{nearest:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("at placement.size_mm = 40.0 pattern stroke 0 (strokes[0]) point 2 falls 10.00 mm outside chart 0"),
        "{msg}"
    );
    assert!(msg.contains("the largest size that fits at this anchor (with the 2 % margin) is placement.size_mm = 19."), "{msg}");
    assert!(
        msg.contains("at size_mm = 40.0 it fits with the anchor at point_mm = ["),
        "{msg}"
    );
    let shrunk = map(
        &mesh,
        &atlas,
        &line,
        &Placement {
            fit: FitMode::Shrink,
            ..placement.clone()
        },
    )
    .unwrap();
    assert_eq!(shrunk.fit.rule, FitRule::Shrunk);
    assert!((shrunk.fit.width - largest).abs() < 1e-12);
    // Without a size the largest that fits at the anchor is drawn.
    let at = map(
        &mesh,
        &atlas,
        &line,
        &Placement {
            size: None,
            ..placement.clone()
        },
    )
    .unwrap();
    assert_eq!(at.fit.rule, FitRule::LargestAtAnchor);
    assert!(
        (at.fit.width - largest).abs() < 1e-6,
        "{:?} vs {largest}",
        at.fit
    );

    let out = map(
        &mesh,
        &atlas,
        &line,
        &Placement {
            clip: true,
            ..placement
        },
    )
    .unwrap();
    assert_eq!(out.strokes.len(), 1);
    let last = out.strokes[0].points.last().unwrap().position;
    assert!(close(last, [0.05, 0.05, 0.0], 1e-9), "{last:?}");
    // A stroke that leaves and re-enters becomes two pieces: a U from the
    // upper arm across the missing square into the right arm (placed 1:1).
    let mut u: Vec<[f64; 2]> = (3..=7).map(|i| [0.01 * i as f64, 0.08]).collect();
    u.extend((3..=7).rev().map(|j| [0.07, 0.01 * j as f64]));
    let across = strokes(vec![u]);
    let place = Placement {
        anchor: Some(Anchor::Point([0.05, 0.055, 0.0])),
        size: Some(0.04),
        clip: true,
        ..Default::default()
    };
    let out = map(&mesh, &atlas, &across, &place).unwrap();
    for s in &out.strokes {
        for p in &s.points {
            assert!(
                !(p.position[0] > 0.05 + 1e-9 && p.position[1] > 0.05 + 1e-9),
                "{:?} is in the hole",
                p.position
            );
        }
    }
    assert!(out.strokes.iter().all(|s| s.pattern_stroke == 0));
    assert_eq!(out.strokes.len(), 2);
}

#[test]
fn bad_placements_get_clear_messages() {
    let mesh = testmesh::grid(10, 10, 0.1, 0.1);
    let atlas = atlas_with(&mesh, |p| [p[0], p[1]]);
    let off = Placement {
        anchor: Some(Anchor::Point([0.05, 0.05, 0.02])),
        ..Default::default()
    };
    let msg = map(&mesh, &atlas, &zigzag(), &off).unwrap_err().to_string();
    assert!(msg.contains("20.00 mm off the object surface"), "{msg}");
    let big = Placement {
        size: Some(0.3),
        ..Default::default()
    };
    let msg = map(&mesh, &atlas, &zigzag(), &big).unwrap_err().to_string();
    assert!(
        msg.contains("placement.size_mm = 300.0 fits on no chart: the largest size that fits anywhere (inside chart 0, with the 2 % margin) is 9"),
        "{msg}"
    );
    let margin = Placement {
        margin: 0.5,
        ..Default::default()
    };
    let msg = map(&mesh, &atlas, &zigzag(), &margin)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("placement.margin = 0.5 is invalid"), "{msg}");
    let up = Placement {
        up: Some([0.0, 0.0, 1.0]),
        ..Default::default()
    };
    assert!(matches!(
        map(&mesh, &atlas, &zigzag(), &up),
        Err(MapError::UpAlongNormal { .. })
    ));
    let face = Placement {
        anchor: Some(Anchor::Face {
            face: 999,
            bary: [1.0, 0.0, 0.0],
        }),
        ..Default::default()
    };
    assert!(matches!(
        map(&mesh, &atlas, &zigzag(), &face),
        Err(MapError::Anchor(AnchorError::FaceOutOfRange { .. }))
    ));
    let empty = Strokes {
        strokes: vec![],
        info: Default::default(),
    };
    assert_eq!(
        map(&mesh, &atlas, &empty, &Placement::default()),
        Err(MapError::EmptyPattern)
    );
    let mut folded = atlas.clone();
    folded.charts[0].metrics.flipped = 3;
    let anchored = Placement {
        anchor: Some(Anchor::Point([0.05, 0.05, 0.0])),
        ..Default::default()
    };
    let msg = map(&mesh, &folded, &zigzag(), &anchored)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("3 of its triangles are flipped"), "{msg}");
    // Without an anchor a chart that cannot be drawn on is no candidate.
    let msg = map(&mesh, &folded, &zigzag(), &Placement::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("no chart has room for the pattern"), "{msg}");
}

/// segment → flatten → map on the real meshes: no flipped triangle in any
/// chart, the anchor chart within σ1/σ2 ≤ 1.05 (area-weighted mean), every
/// face centroid round-trips uv → 3D → uv, and a pattern maps.
#[test]
fn real_meshes_segment_flatten_and_map() {
    use crate::flatten::{FlattenConfig, flatten};
    use crate::segment::{Footprint, SegmentConfig, segment};
    let Some(meshes) = testmesh::extra_meshes("real_meshes_segment_flatten_and_map") else {
        return;
    };
    for (name, mesh) in meshes {
        let (lo, hi) = mesh.bounds().unwrap();
        let diag = norm(sub(hi, lo));
        let c: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        for axis in [0, 1, 2] {
            let mut probe = c;
            probe[axis] = hi[axis];
            let anchor = crate::anchor::closest_point_on_mesh(&mesh, probe).point;
            let radius = 0.05 * diag;
            let cfg = SegmentConfig {
                footprint: Some(Footprint {
                    anchor: Anchor::Point(anchor),
                    radius,
                }),
                ..Default::default()
            };
            let charts = segment(&mesh, &cfg).unwrap();
            let atlas = flatten(&mesh, &charts, &FlattenConfig::default()).unwrap();
            for ch in &atlas.charts {
                assert_eq!(
                    ch.metrics.flipped, 0,
                    "{name}: chart {} has flipped triangles",
                    ch.id
                );
            }
            let holder = atlas
                .charts
                .iter()
                .find(|ch| ch.faces.binary_search(&charts_face(&mesh, anchor)).is_ok())
                .unwrap();
            eprintln!(
                "{name} axis {axis}: {} charts, anchor chart {} faces, qc mean {:.4}",
                atlas.charts.len(),
                holder.faces.len(),
                holder.metrics.qc_mean
            );
            assert!(
                holder.metrics.qc_mean <= 1.05,
                "{name}: anchor chart qc mean {}",
                holder.metrics.qc_mean
            );
            let placement = Placement {
                anchor: Some(Anchor::Point(anchor)),
                size: Some(radius),
                ..Default::default()
            };
            let out = map(&mesh, &atlas, &dense(&zigzag(), 200), &placement)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            // The length ratio is the conformal scale's variation under the
            // pattern (reported, not a target); a gross value means a bug.
            for s in &out.strokes {
                eprintln!(
                    "  stroke {}: length ratio {:.3}, corner error {:.1}°",
                    s.pattern_stroke, s.length_ratio, s.max_corner_angle_error_deg
                );
                assert!(
                    (0.5..2.0).contains(&s.length_ratio),
                    "{name}: length ratio {}",
                    s.length_ratio
                );
            }
        }
        // Centroid round trip on every chart of one atlas.
        let atlas = flatten(
            &mesh,
            &segment(&mesh, &SegmentConfig::default()).unwrap(),
            &FlattenConfig::default(),
        )
        .unwrap();
        for ch in &atlas.charts {
            let view = lift::ChartView::new(&mesh, ch, NormalMode::Face);
            for t in 0..ch.triangles.len() as u32 {
                let k = view.loc.corners(t);
                let uv = [
                    (k[0][0] + k[1][0] + k[2][0]) / 3.0,
                    (k[0][1] + k[1][1] + k[2][1]) / 3.0,
                ];
                let hit = view
                    .loc
                    .locate(uv)
                    .unwrap_or_else(|| panic!("{name}: chart {} centroid {t} not found", ch.id));
                let sp = view.lift(uv, hit);
                let back = view.uv_at(view.local_triangle(sp.face).unwrap(), sp.bary);
                let scale = norm(sub(hi, lo));
                assert!(
                    (back[0] - uv[0]).abs() < 1e-9 * scale
                        && (back[1] - uv[1]).abs() < 1e-9 * scale
                );
            }
        }
    }
}

fn charts_face(mesh: &Mesh, p: [f64; 3]) -> u32 {
    crate::anchor::closest_point_on_mesh(mesh, p).face
}

/// `pattern` with every segment cut into `n` equal steps, as the pattern
/// stage's resampling would (the length ratio measures point-to-point chords).
fn dense(pattern: &Strokes, n: usize) -> Strokes {
    let lines = pattern
        .strokes
        .iter()
        .map(|s| {
            let mut pts = vec![s.points[0]];
            for w in s.points.windows(2) {
                pts.extend((1..=n).map(|i| {
                    let t = i as f64 / n as f64;
                    [
                        w[0][0] + t * (w[1][0] - w[0][0]),
                        w[0][1] + t * (w[1][1] - w[0][1]),
                    ]
                }));
            }
            pts
        })
        .collect();
    strokes(lines)
}

/// A chart that flatten had to split: the pattern that straddles the split
/// is reported as such, never silently drawn on one part.
#[test]
fn a_pattern_across_a_flatten_split_is_reported() {
    let mesh = testmesh::grid(10, 10, 0.1, 0.1);
    let whole = atlas_with(&mesh, |p| [p[0], p[1]]).charts.remove(0);
    let part = |id: u32, left: bool| {
        let faces: Vec<u32> = (0..mesh.faces.len() as u32)
            .filter(|&f| {
                (mesh.corners(f as usize).iter().map(|p| p[0]).sum::<f64>() / 3.0 < 0.05) == left
            })
            .collect();
        ChartUv {
            id,
            triangles: faces.iter().map(|&f| whole.triangles[f as usize]).collect(),
            faces,
            ..whole.clone()
        }
    };
    let atlas = Atlas {
        charts: vec![part(0, true), part(1, false)],
    };
    let line = strokes(vec![(0..=20).map(|i| [i as f64 * 0.002, 0.0]).collect()]);
    let placement = Placement {
        anchor: Some(Anchor::Point([0.04, 0.05, 0.0])),
        size: Some(0.04),
        ..Default::default()
    };
    let msg = map(&mesh, &atlas, &line, &placement)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("segment chart 0 was split by flatten into 2 parts"),
        "{msg}"
    );
    assert!(
        msg.contains("point 16 falls 2.00 mm outside chart 0"),
        "{msg}"
    );
}

#[test]
fn map_is_deterministic() {
    let (mesh, atlas) = bumpy();
    let placement = Placement {
        anchor: Some(Anchor::Point([0.1, 0.08, mesh_z(0.1, 0.08)])),
        size: Some(0.05),
        rotation: 0.4,
        ..Default::default()
    };
    let a = map(&mesh, &atlas, &dense(&zigzag(), 20), &placement).unwrap();
    let b = map(&mesh, &atlas, &dense(&zigzag(), 20), &placement).unwrap();
    assert_eq!(a, b);
}

#[test]
fn a_face_anchor_places_like_the_point_it_names() {
    let (mesh, atlas) = bumpy();
    let point = Placement {
        anchor: Some(Anchor::Point([0.1, 0.08, mesh_z(0.1, 0.08)])),
        size: Some(0.05),
        ..Default::default()
    };
    let snapped = crate::anchor::snap(&mesh, point.anchor.as_ref().unwrap()).unwrap();
    let face = Placement {
        anchor: Some(Anchor::Face {
            face: snapped.face,
            bary: snapped.bary,
        }),
        ..point.clone()
    };
    let a = map(&mesh, &atlas, &dense(&zigzag(), 10), &point).unwrap();
    let b = map(&mesh, &atlas, &dense(&zigzag(), 10), &face).unwrap();
    for (sa, sb) in a.strokes.iter().zip(&b.strokes) {
        for (pa, pb) in sa.points.iter().zip(&sb.points) {
            assert!(close(pa.position, pb.position, 1e-12));
        }
    }
}

#[test]
fn a_vertical_line_off_the_origin_is_sized_by_its_height() {
    // At x = 0.1 m the line's width after unit conversion is rounding
    // noise (~1e-17 m), not a width to scale to size_mm.
    let mesh = testmesh::grid(10, 10, 0.1, 0.1);
    let atlas = atlas_with(&mesh, |p| [p[0], p[1]]);
    let x = 0.1 * (1.0 / 3.0);
    let line = strokes(vec![vec![[x, 0.0], [x + 1e-17, 0.01]]]);
    let placement = Placement {
        anchor: Some(Anchor::Point([0.05, 0.05, 0.0])),
        size: Some(0.04),
        ..Default::default()
    };
    let out = map(&mesh, &atlas, &line, &placement).unwrap();
    let p = &out.strokes[0].points;
    let length = norm(sub(p[p.len() - 1].position, p[0].position));
    assert!((length - 0.04).abs() < 1e-9, "{length}");
}

#[test]
fn the_corner_error_p99_is_by_nearest_rank() {
    assert_eq!(distortion::percentile_99(vec![]), 0.0);
    assert_eq!(distortion::percentile_99(vec![5.0]), 5.0);
    let hundred: Vec<f64> = (1..=100).rev().map(f64::from).collect();
    assert_eq!(distortion::percentile_99(hundred), 99.0);
    let many: Vec<f64> = (1..=1000).map(f64::from).collect();
    assert_eq!(distortion::percentile_99(many), 990.0);
    // One bad corner among many does not set it (it sets the worst corner).
    let mut one_bad = vec![1.0; 199];
    one_bad.push(40.0);
    assert_eq!(distortion::percentile_99(one_bad), 1.0);
}

/// Issue 11: the p99 over every corner of all strokes, under both methods.
#[test]
fn the_corner_error_p99_covers_every_corner_under_both_methods() {
    use crate::surface::{MethodDistortion, StrokeDistortion};
    let placement = Placement {
        anchor: Some(Anchor::Point([0.1, 0.08, 0.0])),
        size: Some(0.06),
        ..Default::default()
    };
    let pattern = dense(&zigzag(), 40);
    // On a plane, every corner is kept exactly.
    let mesh = testmesh::grid(13, 11, 0.2, 0.16);
    let flat = map(
        &mesh,
        &atlas_with(&mesh, |p| [p[0], p[1]]),
        &pattern,
        &placement,
    )
    .unwrap();
    assert!(
        flat.corner_angle_error_p99.lscm.unwrap() < 1e-6,
        "{:?}",
        flat.corner_angle_error_p99
    );
    // No ARAP map in this atlas: no ARAP figure.
    assert_eq!(flat.corner_angle_error_p99.arap, None);

    // A bumpy surface, with a second (stretched) flattening standing in for ARAP.
    let (mesh, mut atlas) = bumpy();
    let chart = &mut atlas.charts[0];
    chart.alternative = Some(crate::atlas::AlternativeUv {
        method: crate::atlas::FlattenMethod::Arap,
        uv: mesh
            .positions
            .iter()
            .map(|p| [p[0], 0.7 * p[1] + 0.3 * p[0] * p[0]])
            .collect(),
        metrics: chart.metrics.clone(),
    });
    let on_bumps = Placement {
        anchor: Some(Anchor::Point([
            0.1,
            0.08,
            0.02 * 1.2f64.sin() * 0.72f64.cos(),
        ])),
        ..placement
    };
    let out = map(&mesh, &atlas, &pattern, &on_bumps).unwrap();
    let p99 = out.corner_angle_error_p99;
    let (lscm, arap) = (p99.lscm.unwrap(), p99.arap.unwrap());
    let worst = |pick: fn(&StrokeDistortion) -> Option<MethodDistortion>| {
        out.distortion
            .iter()
            .filter_map(pick)
            .map(|d| d.max_corner_angle_error_deg)
            .fold(0.0, f64::max)
    };
    let corners: usize = out
        .strokes
        .iter()
        .map(|s| s.points.len().saturating_sub(2))
        .sum();
    assert!(corners > 200, "{corners} corners");
    for (p, w) in [(lscm, worst(|d| d.lscm)), (arap, worst(|d| d.arap))] {
        assert!(p > 0.0 && p <= w, "p99 {p}° vs worst corner {w}°");
    }
    assert_ne!(
        lscm, arap,
        "the two flattenings place the corners differently"
    );
}

/// `spacing` holds on the surface: the zigzag (legs of 20.6 mm, 40 mm
/// wide) placed at 80 mm on a plane has legs of 41.2 mm, so each becomes 42
/// steps of ≤ 1 mm, on the straight leg (the zigzag's corners are listed,
/// so they stay); placed at 20 mm with 11 mm spacing nothing is inserted.
#[test]
fn spacing_is_kept_on_the_surface_where_the_pattern_is_placed_larger() {
    let mesh = testmesh::grid(13, 11, 0.2, 0.2);
    let atlas = atlas_with(&mesh, |p| [p[0], p[1]]);
    let mut pattern = zigzag();
    pattern.strokes[0].corners = (1..8).collect();
    let placement = |size: f64, spacing: f64| Placement {
        anchor: Some(Anchor::Point([0.1, 0.1, 0.0])),
        size: Some(size),
        spacing: Some(spacing),
        ..Default::default()
    };
    let out = map(&mesh, &atlas, &pattern, &placement(0.08, 1e-3)).unwrap();
    let zig = &out.strokes[0].points;
    assert_eq!(zig.len(), 8 * 42 + 1);
    for w in zig.windows(2) {
        let step = norm(sub(w[1].position, w[0].position));
        assert!(step <= 1e-3 * (1.0 + 1e-9) && step > 0.9e-3, "step {step}");
    }
    // Each leg is straight: the inserted points lie on the chord between
    // the two corners around them (the 3D turning is 0 there).
    for k in 0..8 {
        let (a, b) = (zig[42 * k].position, zig[42 * k + 42].position);
        for p in &zig[42 * k + 1..42 * k + 42] {
            let t = (p.position[0] - a[0]) / (b[0] - a[0]);
            let on = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), 0.0];
            assert!(close(p.position, on, 1e-12), "{:?} off the leg", p.position);
        }
    }
    assert!(out.strokes[0].max_corner_angle_error_deg < 1e-6);
    let small = map(&mesh, &atlas, &pattern, &placement(0.02, 11e-3)).unwrap();
    assert_eq!(
        small.strokes[0].points.len(),
        pattern.strokes[0].points.len()
    );
}
