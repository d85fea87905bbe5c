//! Helpers shared by the integration tests: the real-mesh folder, writers
//! of STL and PLY bytes (through the independent `stl_io` and `ply-rs-bw`
//! crates where they can write the form, by hand otherwise), and the
//! invariants every cleaned mesh must satisfy.

#![allow(dead_code)] // each test binary uses a different subset

use std::collections::BTreeMap;
use std::path::PathBuf;

use robodraw_mesh::{MeshArtifact, clean, mesh::Mesh};

/// The folder of real meshes, or `None` (with the skip message on stderr)
/// when `ROBODRAW_EXTRA_MESHES` is unset.
pub fn extra_meshes(test: &str) -> Option<PathBuf> {
    match std::env::var_os("ROBODRAW_EXTRA_MESHES") {
        Some(dir) => Some(PathBuf::from(dir)),
        None => {
            eprintln!("skipped: {test}: ROBODRAW_EXTRA_MESHES is unset");
            None
        }
    }
}

/// Binary STL written by `stl_io`, coordinates divided by `metres_per_unit`.
pub fn stl_binary(mesh: &Mesh, metres_per_unit: f64) -> Vec<u8> {
    let tris: Vec<stl_io::Triangle> = mesh
        .faces
        .iter()
        .map(|f| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0; 3]),
            vertices: f.map(|v| {
                stl_io::Vertex::new(
                    mesh.positions[v as usize].map(|c| (c / metres_per_unit) as f32),
                )
            }),
        })
        .collect();
    let mut out = Vec::new();
    stl_io::write_stl(&mut out, tris.iter()).unwrap();
    out
}

/// ASCII STL (written here: `stl_io` writes binary only) with the f32
/// coordinates a binary file has, written exactly.
pub fn stl_ascii(mesh: &Mesh, metres_per_unit: f64) -> String {
    let mut s = String::from("solid test\n");
    for (f, face) in mesh.faces.iter().enumerate() {
        let n = mesh.face_normal(f);
        s += &format!(
            "  facet normal {} {} {}\n    outer loop\n",
            n[0], n[1], n[2]
        );
        for &v in face {
            let p = mesh.positions[v as usize].map(|c| f64::from((c / metres_per_unit) as f32));
            s += &format!("      vertex {:e} {:e} {:e}\n", p[0], p[1], p[2]);
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid test\n"
}

/// PLY written by `ply-rs-bw` with double coordinates and an int index list.
pub fn ply(mesh: &Mesh, metres_per_unit: f64, encoding: ply_rs_bw::ply::Encoding) -> Vec<u8> {
    use ply_rs_bw::ply::{
        Addable, DefaultElement, ElementDef, Ply, Property, PropertyDef, PropertyType, ScalarType,
    };
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = encoding;
    let mut vertex = ElementDef::new("vertex".to_string());
    for axis in ["x", "y", "z"] {
        vertex.properties.add(PropertyDef::new(
            axis.to_string(),
            PropertyType::Scalar(ScalarType::Double),
        ));
    }
    ply.header.elements.add(vertex);
    let mut face = ElementDef::new("face".to_string());
    face.properties.add(PropertyDef::new(
        "vertex_indices".to_string(),
        PropertyType::List(ScalarType::UChar, ScalarType::Int),
    ));
    ply.header.elements.add(face);
    let vertices = mesh
        .positions
        .iter()
        .map(|p| {
            let mut e = DefaultElement::new();
            for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
                e.insert(axis.to_string(), Property::Double(p[k] / metres_per_unit));
            }
            e
        })
        .collect();
    ply.payload.insert("vertex".to_string(), vertices);
    let faces = mesh
        .faces
        .iter()
        .map(|f| {
            let mut e = DefaultElement::new();
            e.insert(
                "vertex_indices".to_string(),
                Property::ListInt(f.iter().map(|&v| v as i32).collect()),
            );
            e
        })
        .collect();
    ply.payload.insert("face".to_string(), faces);
    let mut out = Vec::new();
    ply_rs_bw::writer::Writer::new()
        .write_ply(&mut out, &mut ply)
        .unwrap();
    out
}

/// Each face with its own three vertices.
pub fn soup(mesh: &Mesh) -> Mesh {
    Mesh {
        positions: mesh
            .faces
            .iter()
            .flat_map(|f| f.map(|v| mesh.positions[v as usize]))
            .collect(),
        faces: (0..mesh.faces.len() as u32)
            .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
            .collect(),
    }
}

/// Whether `b` is `a` with its vertices renumbered (positions must be
/// distinct, as they are after cleaning): same positions, same faces with
/// the same corner order.
pub fn same_up_to_numbering(a: &Mesh, b: &Mesh) -> bool {
    if a.positions.len() != b.positions.len() || a.faces.len() != b.faces.len() {
        return false;
    }
    let key = |p: [f64; 3]| p.map(f64::to_bits);
    let index: BTreeMap<[u64; 3], u32> = a
        .positions
        .iter()
        .enumerate()
        .map(|(i, &p)| (key(p), i as u32))
        .collect();
    let Some(map): Option<Vec<u32>> = b
        .positions
        .iter()
        .map(|&p| index.get(&key(p)).copied())
        .collect()
    else {
        return false;
    };
    a.faces
        .iter()
        .zip(&b.faces)
        .all(|(fa, fb)| *fa == fb.map(|v| map[v as usize]))
}

/// `a == b`, with a short message naming the first difference (meshes are
/// too big for `assert_eq!`'s output).
pub fn assert_same(a: &Mesh, b: &Mesh, what: &str) {
    assert_eq!(a.positions.len(), b.positions.len(), "{what}: vertex count");
    assert_eq!(a.faces.len(), b.faces.len(), "{what}: face count");
    if let Some(v) = (0..a.positions.len()).find(|&v| a.positions[v] != b.positions[v]) {
        panic!(
            "{what}: vertex {v} is {:?}, not {:?}",
            b.positions[v], a.positions[v]
        );
    }
    if let Some(f) = (0..a.faces.len()).find(|&f| a.faces[f] != b.faces[f]) {
        panic!("{what}: face {f} is {:?}, not {:?}", b.faces[f], a.faces[f]);
    }
}

/// The invariants of a cleaned mesh and its report.
pub fn assert_clean(a: &MeshArtifact) {
    let (m, r) = (&a.mesh, &a.report);
    let nv = m.positions.len();
    let mut used = vec![false; nv];
    for f in &m.faces {
        assert!(
            f.iter().all(|&v| (v as usize) < nv),
            "index out of range in {f:?}"
        );
        assert!(
            f[0] != f[1] && f[1] != f[2] && f[0] != f[2],
            "repeated vertex in {f:?}"
        );
        f.iter().for_each(|&v| used[v as usize] = true);
    }
    assert!(used.iter().all(|&u| u), "an unreferenced vertex");
    let mut sets: Vec<[u32; 3]> = m
        .faces
        .iter()
        .map(|f| {
            let mut s = *f;
            s.sort_unstable();
            s
        })
        .collect();
    sets.sort_unstable();
    assert!(sets.windows(2).all(|w| w[0] != w[1]), "a duplicate face");
    assert!(m.positions.iter().flatten().all(|c| c.is_finite()));

    assert_eq!(
        (r.output.vertices as usize, r.output.faces as usize),
        (nv, m.faces.len())
    );
    assert_eq!(
        r.input.vertices,
        r.output.vertices + r.welded_vertices + r.unreferenced_vertices
    );
    assert_eq!(
        r.input.triangles,
        r.output.faces + r.repeated_vertex_faces + r.zero_area_faces + r.duplicate_faces
    );
    assert_eq!(
        r.output.euler_characteristic,
        r.output.vertices as i64 - r.output.edges as i64 + r.output.faces as i64
    );

    // Cleaning is idempotent: a second pass changes and repairs nothing.
    let again = clean(m).unwrap();
    assert_same(m, &again.mesh, "a second cleaning");
    let r2 = &again.report;
    assert_eq!(
        (
            r2.welded_vertices,
            r2.unreferenced_vertices,
            r2.repeated_vertex_faces,
            r2.zero_area_faces,
            r2.duplicate_faces
        ),
        (0, 0, 0, 0, 0)
    );
    assert_eq!(
        (
            r2.orientation.faces_flipped,
            r2.orientation.parts_turned_outward
        ),
        (0, 0)
    );
    assert_eq!(r2.output, r.output);
}
