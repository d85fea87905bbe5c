//! The chain on non-analytic meshes: robodraw's own rabbit, and the real
//! meshes in `ROBODRAW_EXTRA_MESHES` (spot, bunny with holes, fandisk with
//! sharp features). The pattern is put on the surface by casting rays along
//! a view direction (a stand-in for the `map` stage), with face normals, so
//! the normals jump at every edge as they will on real input.

use robodraw_chart::SurfaceStrokes;
use robodraw_mesh::Mesh;
use robodraw_path::clearance::{Clearance, SignedDistance};
use robodraw_path::fixtures::{self, Cast, ParryDistance};
use robodraw_path::geom::{dist, dot4, norm};
use robodraw_path::grid::Aabb;
use robodraw_path::spline::REACH;
use robodraw_path::{
    Curves, PathError, SegmentKind, SplineConfig, StrokeOrder, TimingConfig, spline, spline_on,
    timing,
};

/// Casts the pattern (scaled by `size`, centred on `centre`) onto the mesh
/// along `-axis` (an object axis index, looking from `+axis`).
fn project(mesh: &Mesh, centre: [f64; 3], axis: usize, size: f64) -> SurfaceStrokes {
    let cast = Cast { centre, axis, size };
    let strokes = fixtures::cast(mesh, &fixtures::pattern(6, 60), cast);
    assert!(!strokes.strokes.is_empty(), "the pattern missed the mesh");
    strokes
}

/// The bench's pattern: 4 strokes, 252 points, 40 mm across.
fn small_pattern(mesh: &Mesh, centre: [f64; 3], axis: usize) -> SurfaceStrokes {
    let cast = Cast {
        centre,
        axis,
        size: 0.04,
    };
    let strokes = fixtures::cast(mesh, &fixtures::pattern(4, 63), cast);
    assert!(!strokes.strokes.is_empty(), "the pattern missed the mesh");
    strokes
}

/// The stage, whose distances come from a grid of the faces near the
/// strokes, gives the same bytes as with a grid of the whole mesh, and as
/// with parry's `TriMesh` over the whole mesh (its distances before).
/// Returns whether the grid of the near faces alone answered every query.
fn same_curves_as_from_the_whole_mesh(
    mesh: &Mesh,
    strokes: &SurfaceStrokes,
    lift: f64,
    order: StrokeOrder,
) -> bool {
    let cfg = SplineConfig {
        lift,
        order,
        ..SplineConfig::default()
    };
    // Errors are answers too: the same one, with the same figures.
    let json = |c: Result<Curves, PathError>| match c {
        Ok(c) => serde_json::to_string(&c).unwrap(),
        Err(e) => format!("{e:?}"),
    };
    let fast = json(spline(strokes, mesh, &cfg));
    let whole = Clearance::whole(mesh).unwrap();
    assert_eq!(fast, json(spline_on(strokes, &whole, &cfg)));
    let parry = ParryDistance::new(mesh);
    assert_eq!(fast, json(spline_on(strokes, &parry, &cfg)));
    // The same reach as `spline` takes, to see whether it sufficed.
    let points = strokes
        .strokes
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.position));
    let near = Clearance::near(mesh, Aabb::around(points, REACH * lift).unwrap()).unwrap();
    assert_eq!(fast, json(spline_on(strokes, &near, &cfg)));
    !near.used_whole_mesh()
}

/// [`same_curves_as_from_the_whole_mesh`] for the bench's pattern (given
/// order, 10 mm lift) and the tests' (shortest order, 8 mm lift).
fn fast_path_is_exact(test: &str, mesh: &Mesh, centre: [f64; 3], axis: usize, size: f64) {
    let small = small_pattern(mesh, centre, axis);
    let a = same_curves_as_from_the_whole_mesh(mesh, &small, 0.010, StrokeOrder::Given);
    let big = project(mesh, centre, axis, size);
    let b = same_curves_as_from_the_whole_mesh(mesh, &big, 0.008, StrokeOrder::Shortest);
    eprintln!("{test}: the faces near the strokes sufficed: {a}, {b}");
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
    let c = Clearance::whole(mesh).unwrap();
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
fn rabbit_fast_path_is_exact() {
    let mesh = robodraw_mesh::examples::rabbit();
    // The rabbit job's anchor on the left flank, seen from +y.
    fast_path_is_exact("rabbit", &mesh, [-0.005, 0.038, 0.040], 1, 0.05);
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

#[test]
fn whiteboard_fast_path_is_exact() {
    let mesh = robodraw_mesh::examples::whiteboard();
    let (lo, hi) = mesh.bounds().unwrap();
    let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2]];
    fast_path_is_exact("whiteboard", &mesh, centre, 2, 0.3);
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
    fast_path_is_exact("spot", &mesh, centre_of(&mesh), 0, 0.04);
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
    fast_path_is_exact("bunny", &mesh, centre_of(&mesh), 2, 0.04);
}

#[test]
fn fandisk_real_mesh_with_sharp_features() {
    // fandisk.obj is about 5 units: read at 0.03 m per unit.
    let Some(mesh) = extra("fandisk_real_mesh_with_sharp_features", "fandisk.obj", 0.03) else {
        return;
    };
    let strokes = project(&mesh, centre_of(&mesh), 2, 0.05);
    check(&mesh, &strokes, 0.008, 0.0);
    fast_path_is_exact("fandisk", &mesh, centre_of(&mesh), 2, 0.05);
}
