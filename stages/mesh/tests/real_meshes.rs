//! Loader tests on the real meshes in `ROBODRAW_EXTRA_MESHES` (skipped with
//! a message when it is unset): the known counts, the cleaning invariants
//! on every mesh there, a cross-check against `tobj`, and round trips
//! through OBJ, STL and PLY bytes.

mod common;

use std::io::BufReader;
use std::path::Path;

use common::{
    assert_clean, assert_same, extra_meshes, ply, same_up_to_numbering, stl_ascii, stl_binary,
};
use robodraw_mesh::{LoadOptions, MeshArtifact, MeshFormat, load, write_obj};

const METRES: LoadOptions = LoadOptions {
    metres_per_unit: 1.0,
};

fn load_file(path: &Path) -> MeshArtifact {
    load_in(path, &METRES)
}

fn load_in(path: &Path, opts: &LoadOptions) -> MeshArtifact {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let format = MeshFormat::from_extension(ext).unwrap();
    let bytes = std::fs::read(path).unwrap();
    load(&bytes, format, opts).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Loads `name` from the folder, or `None` when the folder is not set.
fn real(test: &str, name: &str) -> Option<MeshArtifact> {
    let dir = extra_meshes(test)?;
    Some(load_file(&dir.join(name)))
}

#[test]
fn stanford_bunny_counts() {
    let Some(a) = real("stanford_bunny_counts", "stanford-bunny.obj") else {
        return;
    };
    for line in a.report.summary_lines() {
        eprintln!("{line}");
    }
    let r = &a.report;
    assert_eq!(r.input.vertices, 35_947);
    assert_eq!(r.unreferenced_vertices, 1_113);
    assert_eq!(r.welded_vertices, 0);
    assert_eq!((r.output.vertices, r.output.faces), (34_834, 69_451));
    assert_eq!(r.output.boundary_loops.len(), 5);
    assert_eq!((r.output.components, r.output.closed_components), (1, 0));
    assert_eq!(r.output.euler_characteristic, -3);
    assert_eq!(
        (r.output.non_manifold_edges, r.output.non_manifold_vertices),
        (0, 0)
    );
    assert_clean(&a);
}

#[test]
fn spot_is_closed() {
    let Some(a) = real("spot_is_closed", "spot.obj") else {
        return;
    };
    let r = &a.report;
    assert_eq!((r.output.vertices, r.output.faces), (2_930, 5_856));
    assert!(r.output.boundary_loops.is_empty());
    assert_eq!((r.output.components, r.output.closed_components), (1, 1));
    assert_eq!(r.output.euler_characteristic, 2);
    assert_eq!(r.orientation.non_orientable_parts, 0);
    assert_clean(&a);
}

#[test]
fn fandisk_is_closed() {
    let Some(a) = real("fandisk_is_closed", "fandisk.obj") else {
        return;
    };
    let r = &a.report;
    assert_eq!((r.output.vertices, r.output.faces), (6_475, 12_946));
    assert!(r.output.boundary_loops.is_empty());
    assert_eq!((r.output.components, r.output.closed_components), (1, 1));
    assert_eq!(r.output.euler_characteristic, 2);
    assert_clean(&a);
}

/// Every mesh file in the folder loads, cleans to the invariants, agrees
/// with `tobj` (OBJ) and survives the round trips.
#[test]
fn every_extra_mesh_loads_cleans_and_round_trips() {
    let Some(dir) = extra_meshes("every_extra_mesh_loads_cleans_and_round_trips") else {
        return;
    };
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .and_then(MeshFormat::from_extension)
                .is_some()
        })
        .collect();
    paths.sort();
    assert!(!paths.is_empty(), "no mesh files in {}", dir.display());
    for path in paths {
        eprintln!("{}", path.display());
        let a = load_file(&path);
        assert_clean(&a);
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"))
        {
            agrees_with_tobj(&path, &a);
        }
        round_trips(&a);
        // In millimetres too: export in the file's units loads back exactly.
        let mm = LoadOptions {
            metres_per_unit: 0.001,
        };
        let a = load_in(&path, &mm);
        let back = load(write_obj(&a.mesh, 0.001).as_bytes(), MeshFormat::Obj, &mm).unwrap();
        assert_same(&a.mesh, &back.mesh, "OBJ round trip in mm");
    }
}

/// Our faces, as corner positions, are `tobj`'s faces in the same order,
/// minus the ones cleaning dropped (none in these files) and with the same
/// winding unless cleaning flipped it.
fn agrees_with_tobj(path: &Path, a: &MeshArtifact) {
    let opts = tobj::LoadOptions {
        triangulate: true,
        ..Default::default()
    };
    let mut reader = BufReader::new(std::fs::File::open(path).unwrap());
    let (models, _) = tobj::load_obj_buf(&mut reader, &opts, |_| Ok(Default::default())).unwrap();
    let theirs: Vec<[[f64; 3]; 3]> = models
        .iter()
        .flat_map(|m| {
            let p = &m.mesh.positions;
            m.mesh.indices.chunks_exact(3).map(move |t| {
                t.try_into()
                    .map(|t: [u32; 3]| t.map(|v| [0, 1, 2].map(|k| p[3 * v as usize + k])))
                    .unwrap()
            })
        })
        .collect();
    let r = &a.report;
    assert_eq!(
        r.repeated_vertex_faces + r.zero_area_faces + r.duplicate_faces,
        0,
        "test assumes no dropped faces"
    );
    assert_eq!(
        r.orientation.faces_flipped + r.orientation.parts_turned_outward,
        0,
        "test assumes no flips"
    );
    assert_eq!(theirs.len(), a.mesh.faces.len());
    for (f, t) in theirs.iter().enumerate() {
        assert_eq!(a.mesh.corners(f), *t, "face {f}");
    }
}

fn round_trips(a: &MeshArtifact) {
    let m = &a.mesh;
    // OBJ: bit-exact.
    let back = load(write_obj(m, 1.0).as_bytes(), MeshFormat::Obj, &METRES).unwrap();
    assert_same(m, &back.mesh, "OBJ round trip");
    // PLY with double coordinates, ASCII and both binaries: bit-exact.
    use ply_rs_bw::ply::Encoding;
    for enc in [
        Encoding::Ascii,
        Encoding::BinaryLittleEndian,
        Encoding::BinaryBigEndian,
    ] {
        let back = load(&ply(m, 1.0, enc), MeshFormat::Ply, &METRES).unwrap();
        assert_same(m, &back.mesh, &format!("PLY {enc:?} round trip"));
    }
    // STL stores f32: the soup welds back to the same topology, and the
    // ASCII form gives the same mesh as the binary one.
    let bin = load(&stl_binary(m, 1.0), MeshFormat::Stl, &METRES).unwrap();
    let asc = load(stl_ascii(m, 1.0).as_bytes(), MeshFormat::Stl, &METRES).unwrap();
    assert_same(&bin.mesh, &asc.mesh, "ASCII vs binary STL");
    assert_eq!(
        bin.report.welded_vertices as usize,
        3 * m.faces.len() - m.positions.len()
    );
    let f32_mesh = robodraw_mesh::Mesh {
        positions: m
            .positions
            .iter()
            .map(|p| p.map(|c| f64::from(c as f32)))
            .collect(),
        faces: m.faces.clone(),
    };
    assert!(
        same_up_to_numbering(&f32_mesh, &bin.mesh),
        "STL round trip changed the topology"
    );
    let (o, ob) = (&a.report.output, &bin.report.output);
    assert_eq!(
        (ob.edges, ob.components, ob.euler_characteristic),
        (o.edges, o.components, o.euler_characteristic)
    );
    // Loops are ordered by edge number, which the renumbering changes.
    let sorted = |l: &[u32]| {
        let mut l = l.to_vec();
        l.sort_unstable();
        l
    };
    assert_eq!(sorted(&ob.boundary_loops), sorted(&o.boundary_loops));
}
