//! The chain on non-analytic meshes: robodraw's own rabbit, and the real
//! meshes in `ROBODRAW_EXTRA_MESHES` (spot, bunny with holes, fandisk with
//! sharp features). The pattern is put on the surface by casting rays along
//! a view direction (a stand-in for the `map` stage), with face normals, so
//! the normals jump at every edge as they will on real input.

use parry3d_f64::math::Vector;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::TriMesh;
use robodraw_chart::{SurfacePoint, SurfaceStroke, SurfaceStrokes};
use robodraw_mesh::Mesh;
use robodraw_path::clearance::Clearance;
use robodraw_path::fixtures;
use robodraw_path::geom::{dist, dot, dot4, norm};
use robodraw_path::{SegmentKind, SplineConfig, StrokeOrder, TimingConfig, spline, timing};

/// Casts the pattern (scaled by `size`, centred on `centre`) onto the mesh
/// along `-axis` (an object axis index, looking from `+axis`).
fn project(mesh: &Mesh, centre: [f64; 3], axis: usize, size: f64) -> SurfaceStrokes {
    let tri = TriMesh::new(
        mesh.positions
            .iter()
            .map(|p| Vector::new(p[0], p[1], p[2]))
            .collect(),
        mesh.faces.clone(),
    )
    .unwrap();
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut strokes = Vec::new();
    for (i, s) in fixtures::pattern(6, 60).iter().enumerate() {
        let mut points = Vec::new();
        for &[u, v] in s {
            let mut o = centre;
            o[a] += u / 0.08 * size;
            o[b] += v / 0.08 * size;
            o[axis] += 10.0;
            let mut d = [0.0; 3];
            d[axis] = -1.0;
            let ray = Ray::new(Vector::new(o[0], o[1], o[2]), Vector::new(d[0], d[1], d[2]));
            let Some(hit) = tri.cast_local_ray_and_get_normal(&ray, 20.0, true) else {
                continue;
            };
            let p = [
                o[0] + d[0] * hit.time_of_impact,
                o[1] + d[1] * hit.time_of_impact,
                o[2] + d[2] * hit.time_of_impact,
            ];
            let mut n = [hit.normal.x, hit.normal.y, hit.normal.z];
            if dot(n, d) > 0.0 {
                n = n.map(|c| -c);
            }
            points.push(SurfacePoint {
                position: p,
                normal: n,
                face: 0,
                bary: [1.0, 0.0, 0.0],
                uv: [u, v],
            });
        }
        if points.len() > 1 {
            strokes.push(SurfaceStroke {
                pattern_stroke: i as u32,
                points,
                length_ratio: 1.0,
                max_corner_angle_error_deg: 0.0,
            });
        }
    }
    assert!(!strokes.is_empty(), "the pattern missed the mesh");
    SurfaceStrokes { chart: 0, strokes }
}

/// Runs the chain and checks continuity, limits, rest and clearance by
/// dense sampling.
/// Returns the drawing time.
fn check(mesh: &Mesh, strokes: &SurfaceStrokes, lift: f64, smoothing: f64) -> f64 {
    let scfg = SplineConfig {
        lift,
        order: StrokeOrder::Shortest,
        pen_axis_smoothing: smoothing,
        ..SplineConfig::default()
    };
    let tcfg = TimingConfig::default();
    let curves = spline(strokes, mesh, &scfg).expect("spline");
    let path = timing(&curves, &tcfg).expect("timing");
    let tl = &path.timeline;
    for i in 1..tl.pieces.len() {
        let (a, b) = (tl.eval(i - 1, tl.start[i]), tl.eval(i, tl.start[i]));
        assert!(
            dist(a.position, b.position) < 1e-9,
            "position jump at piece {i}"
        );
        assert!(
            dist(a.velocity, b.velocity) < 1e-8,
            "velocity jump at piece {i}"
        );
        assert!(
            dist(a.acceleration, b.acceleration) < 1e-6,
            "acceleration jump at piece {i}"
        );
    }
    let mut sampler = tl.sampler();
    let mut prev = tl.sample(0.0).orientation;
    let mut seg = 0;
    let dt = 2e-3;
    for k in 0..=(tl.duration / dt) as usize {
        let t = k as f64 * dt;
        while seg + 1 < path.segments.len() && t >= path.segments[seg].t_end {
            seg += 1;
        }
        let s = sampler.sample(t);
        let v_max = if path.segments[seg].kind.is_draw() {
            tcfg.speed
        } else {
            tcfg.travel_speed
        };
        assert!(norm(s.velocity) <= v_max * (1.0 + 1e-9), "speed at t = {t}");
        assert!(
            norm(s.acceleration) <= tcfg.accel * (1.0 + 1e-9),
            "acceleration {} at t = {t}",
            norm(s.acceleration)
        );
        assert!(
            norm(s.angular_velocity) <= tcfg.angular_speed * (1.0 + 1e-9),
            "angular speed at t = {t}"
        );
        assert!(
            dot4(prev, s.orientation) > 0.0,
            "quaternion flip at t = {t}"
        );
        prev = s.orientation;
    }
    for s in &path.segments {
        assert!(
            norm(tl.sample(s.t_start).velocity) < 1e-9 && norm(tl.sample(s.t_end).velocity) < 1e-9
        );
    }
    let c = Clearance::new(mesh).unwrap();
    for s in path
        .segments
        .iter()
        .filter(|s| matches!(s.kind, SegmentKind::Transition { .. }))
    {
        let (p, q) = (tl.sample(s.t_start).position, tl.sample(s.t_end).position);
        for k in 0..=300 {
            let x = tl
                .sample(s.t_start + (s.t_end - s.t_start) * k as f64 / 300.0)
                .position;
            if dist(x, p) >= lift && dist(x, q) >= lift {
                assert!(
                    c.signed(x) >= 0.5 * lift,
                    "transition {:?} too close at {x:?}",
                    s.kind
                );
            }
        }
    }
    path.report.draw_time
}

#[test]
fn rabbit_from_the_side() {
    let mesh = robodraw_mesh::examples::rabbit();
    let (lo, hi) = mesh.bounds().unwrap();
    let centre = [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.4 * (lo[2] + hi[2]),
    ];
    let strokes = project(&mesh, centre, 0, 0.05);
    check(&mesh, &strokes, 0.008, 0.0);
}

#[test]
fn whiteboard_from_above() {
    // The thesis's planar experiment (5.2.3): a 600 × 400 × 20 mm plate.
    let mesh = robodraw_mesh::examples::whiteboard();
    let (lo, hi) = mesh.bounds().unwrap();
    let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2]];
    let strokes = project(&mesh, centre, 2, 0.3);
    check(&mesh, &strokes, 0.01, 0.0);
}

/// Reads `name` from `ROBODRAW_EXTRA_MESHES`, or says why the test is skipped.
fn extra(test: &str, name: &str, metres_per_unit: f64) -> Option<Mesh> {
    let Ok(dir) = std::env::var("ROBODRAW_EXTRA_MESHES") else {
        eprintln!("skipped: {test}: ROBODRAW_EXTRA_MESHES is unset");
        return None;
    };
    let bytes = std::fs::read(std::path::Path::new(&dir).join(name)).expect("mesh file");
    let opts = robodraw_mesh::LoadOptions { metres_per_unit };
    Some(
        robodraw_mesh::load(&bytes, robodraw_mesh::MeshFormat::Obj, &opts)
            .expect("load")
            .mesh,
    )
}

/// Scales a real mesh's bounding box to about `size` metres, returns the
/// pattern centre on the side seen from `+axis`.
fn centre_of(mesh: &Mesh) -> [f64; 3] {
    let (lo, hi) = mesh.bounds().unwrap();
    std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]))
}

#[test]
fn spot_real_mesh() {
    // spot.obj is about 1.7 units long: read at 0.1 m per unit (17 cm).
    let Some(mesh) = extra("spot_real_mesh", "spot.obj", 0.1) else {
        return;
    };
    let strokes = project(&mesh, centre_of(&mesh), 0, 0.04);
    check(&mesh, &strokes, 0.008, 0.0);
}

#[test]
fn bunny_real_mesh_with_holes() {
    // stanford-bunny.obj is in metres (about 0.15 m).
    let Some(mesh) = extra("bunny_real_mesh_with_holes", "stanford-bunny.obj", 1.0) else {
        return;
    };
    let strokes = project(&mesh, centre_of(&mesh), 2, 0.04);
    let exact = check(&mesh, &strokes, 0.008, 0.0);
    // Face normals of the scan jitter from facet to facet; averaging them
    // over 3 mm lets the angular limit allow a much faster drawing.
    let smoothed = check(&mesh, &strokes, 0.008, 0.003);
    eprintln!(
        "bunny drawing time: {exact:.1} s with face normals, {smoothed:.1} s smoothed over 3 mm"
    );
    assert!(smoothed < 0.5 * exact);
}

#[test]
fn fandisk_real_mesh_with_sharp_features() {
    // fandisk.obj is about 5 units: read at 0.03 m per unit.
    let Some(mesh) = extra("fandisk_real_mesh_with_sharp_features", "fandisk.obj", 0.03) else {
        return;
    };
    let strokes = project(&mesh, centre_of(&mesh), 2, 0.05);
    check(&mesh, &strokes, 0.008, 0.0);
}
