//! The example bodies: their promised shape and topology, and that the
//! committed `examples/*.obj` files are exactly what the generators write
//! (`ROBODRAW_BLESS=1` rewrites them).

use std::path::PathBuf;

use robodraw_mesh::examples::{WHITEBOARD_SIZE, rabbit, whiteboard};
use robodraw_mesh::{
    LoadOptions, Mesh, MeshFormat, RepairReport, Topology, clean, load, write_obj,
};

/// Cleaning a generated body must change nothing: it is already clean.
fn assert_already_clean(mesh: &Mesh) -> RepairReport {
    let a = clean(mesh).unwrap();
    assert_eq!(&a.mesh, mesh, "cleaning changed the example");
    let r = a.report;
    assert_eq!(
        (
            r.welded_vertices,
            r.unreferenced_vertices,
            r.repeated_vertex_faces,
            r.zero_area_faces,
            r.duplicate_faces
        ),
        (0, 0, 0, 0, 0)
    );
    assert_eq!(
        (
            r.orientation.faces_flipped,
            r.orientation.parts_turned_outward
        ),
        (0, 0)
    );
    r
}

/// One closed, manifold, orientable genus-0 surface.
fn assert_closed_sphere(r: &RepairReport) {
    let o = &r.output;
    assert_eq!(o.components, 1);
    assert_eq!(o.closed_components, 1);
    assert!(o.boundary_loops.is_empty(), "{:?}", o.boundary_loops);
    assert_eq!(o.non_manifold_edges, 0);
    assert_eq!(
        o.non_manifold_vertices, 0,
        "e.g. {:?}",
        o.non_manifold_vertex_examples
    );
    assert_eq!(r.orientation.non_orientable_parts, 0);
    assert_eq!(o.euler_characteristic, 2);
}

/// Six times the signed volume (positive when normals point outward).
fn volume6(m: &Mesh) -> f64 {
    (0..m.faces.len())
        .map(|f| {
            let [a, b, c] = m.corners(f);
            robodraw_mesh::mesh::dot(a, robodraw_mesh::mesh::cross(b, c))
        })
        .sum()
}

#[test]
fn rabbit_is_a_smooth_closed_outward_genus_zero_body_about_150_mm_tall() {
    let m = rabbit();
    let r = assert_already_clean(&m);
    assert_closed_sphere(&r);
    assert!(volume6(&m) > 0.0);
    assert!(
        (10_000..=30_000).contains(&m.faces.len()),
        "{} faces",
        m.faces.len()
    );
    let (lo, hi) = m.bounds().unwrap();
    let height = hi[2] - lo[2];
    assert!((0.14..=0.16).contains(&height), "height {height}");
    assert!(lo[2].abs() < 1e-3, "stands on z = 0: {}", lo[2]);
    // Smooth: neighbouring normals within 60° (the generator gives 40°), and
    // no slivers (the generator's worst is about 0.4).
    let t = Topology::new(&m);
    let normals: Vec<[f64; 3]> = (0..m.faces.len()).map(|f| m.face_normal(f)).collect();
    let worst = (0..m.faces.len())
        .flat_map(|f| t.face_neighbors[f].iter().map(move |&g| (f, g as usize)))
        .map(|(f, g)| robodraw_mesh::mesh::dot(normals[f], normals[g]))
        .fold(1.0f64, f64::min);
    assert!(worst > 0.5, "a crease: neighbour normals at cos {worst}");
    let thinnest = (0..m.faces.len())
        .map(|f| quality(&m, f))
        .fold(1.0f64, f64::min);
    assert!(thinnest > 0.3, "a sliver of quality {thinnest}");
}

/// 4√3·area / Σ edge²: 1 for an equilateral triangle, 0 for a sliver.
fn quality(m: &Mesh, f: usize) -> f64 {
    use robodraw_mesh::mesh::{dot, sub};
    let [a, b, c] = m.corners(f);
    let e2 = [sub(b, a), sub(c, b), sub(a, c)]
        .iter()
        .map(|e| dot(*e, *e))
        .sum::<f64>();
    4.0 * 3f64.sqrt() * m.face_area(f) / e2
}

#[test]
fn whiteboard_is_a_closed_plate_with_a_fine_top() {
    let m = whiteboard();
    let r = assert_already_clean(&m);
    assert_closed_sphere(&r);
    assert!(volume6(&m) > 0.0);
    let (lo, hi) = m.bounds().unwrap();
    for k in 0..3 {
        assert!((hi[k] - lo[k] - WHITEBOARD_SIZE[k]).abs() < 1e-12);
    }
    assert_eq!(lo[2], 0.0);
    assert!(
        (lo[0] + hi[0]).abs() < 1e-12 && (lo[1] + hi[1]).abs() < 1e-12,
        "centred"
    );
    // The top: 120 × 80 squares of 5 mm, two triangles each, facing up.
    let top: Vec<usize> = (0..m.faces.len())
        .filter(|&f| m.face_normal(f)[2] > 0.999)
        .collect();
    assert_eq!(top.len(), 120 * 80 * 2);
    for &f in &top {
        assert!((m.face_area(f) - 0.5 * 0.005 * 0.005).abs() < 1e-12);
        assert!(m.corners(f).iter().all(|p| (p[2] - 0.02).abs() < 1e-15));
    }
    let top_area: f64 = top.iter().map(|&f| m.face_area(f)).sum();
    assert!((top_area - 0.6 * 0.4).abs() < 1e-9);
    assert!((volume6(&m) / 6.0 - 0.6 * 0.4 * 0.02).abs() < 1e-9);
}

fn examples_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// The committed file must equal the generator's output; with
/// `ROBODRAW_BLESS=1` it is rewritten instead.
fn check_committed(name: &str, mesh: &Mesh) {
    let path = examples_dir().join(name);
    let text = write_obj(mesh, 0.001);
    if std::env::var("ROBODRAW_BLESS").as_deref() == Ok("1") {
        std::fs::write(&path, &text).unwrap();
        eprintln!("blessed {}", path.display());
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run with ROBODRAW_BLESS=1 to write it",
            path.display()
        )
    });
    assert!(
        committed == text,
        "{} differs from the generator; rerun with ROBODRAW_BLESS=1 if intended",
        path.display()
    );
    // And it loads back, in millimetres, to exactly the generated mesh.
    let back = load(
        committed.as_bytes(),
        MeshFormat::Obj,
        &LoadOptions {
            metres_per_unit: 0.001,
        },
    )
    .unwrap();
    assert_eq!(&back.mesh, mesh);
}

#[test]
fn committed_rabbit_obj_is_the_generator_output() {
    check_committed("rabbit.obj", &rabbit());
}

#[test]
fn committed_whiteboard_obj_is_the_generator_output() {
    check_committed("whiteboard.obj", &whiteboard());
}

#[test]
fn generators_are_deterministic() {
    assert_eq!(rabbit(), rabbit());
    assert_eq!(whiteboard(), whiteboard());
}
