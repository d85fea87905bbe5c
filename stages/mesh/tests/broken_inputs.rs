//! Broken inputs made in the tests, through the engine's entry point
//! [`load`]: each must fail with an error that names the place and says
//! what to do.

mod common;

use common::{ply, stl_binary};
use robodraw_mesh::examples::whiteboard;
use robodraw_mesh::{LoadOptions, MeshError, MeshFormat, Place, load};

const MM: LoadOptions = LoadOptions {
    metres_per_unit: 0.001,
};

fn fail(bytes: &[u8], format: MeshFormat) -> MeshError {
    load(bytes, format, &MM).expect_err("should not load")
}

const TETRA_OBJ: &str =
    "# a tetrahedron\nv 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

#[test]
fn the_tetrahedron_itself_loads() {
    let a = load(TETRA_OBJ.as_bytes(), MeshFormat::Obj, &MM).unwrap();
    assert_eq!(a.mesh.positions[1], [0.01, 0.0, 0.0]);
    assert_eq!(a.report.output.closed_components, 1);
    assert_eq!(a.report.orientation.parts_turned_outward, 0);
}

#[test]
fn truncated_binary_stl_names_the_triangle_offset_and_sizes() {
    let mut bytes = stl_binary(&whiteboard(), 0.001);
    let full = bytes.len();
    bytes.truncate(full - 30);
    let n = (full - 84) / 50;
    let e = fail(&bytes, MeshFormat::Stl);
    assert_eq!(
        e,
        MeshError::Truncated {
            what: format!("binary STL triangle {} of {n}", n - 1),
            offset: full - 50,
            needed: full,
            size: full - 30
        }
    );
    let text = e.to_string();
    assert!(
        text.contains(&format!("byte offset {}", full - 50))
            && text.contains("get a complete copy"),
        "{text}"
    );
    // Cut inside the header.
    assert!(matches!(
        fail(&bytes[..50], MeshFormat::Stl),
        MeshError::Truncated {
            needed: 84,
            size: 50,
            ..
        }
    ));
}

#[test]
fn face_index_past_the_end_names_face_and_line() {
    let obj = TETRA_OBJ.replace("f 2 3 4", "f 2 3 5");
    let e = fail(obj.as_bytes(), MeshFormat::Obj);
    assert_eq!(
        e,
        MeshError::IndexOutOfRange {
            face: 3,
            place: Place::Line(9),
            index: 5,
            available: 4
        }
    );
    assert!(e.to_string().contains(
        "face 3 (line 9): vertex index 5 is out of range, 4 vertices are defined before it"
    ));

    let tetra = load(TETRA_OBJ.as_bytes(), MeshFormat::Obj, &MM)
        .unwrap()
        .mesh;
    let mut bad = tetra.clone();
    bad.faces[2][1] = 4;
    let ascii = ply(&bad, 0.001, ply_rs_bw::ply::Encoding::Ascii);
    let e = fail(&ascii, MeshFormat::Ply);
    assert!(
        matches!(
            e,
            MeshError::IndexOutOfRange {
                face: 2,
                place: Place::Line(_),
                index: 4,
                available: 4
            }
        ),
        "{e}"
    );
    let binary = ply(&bad, 0.001, ply_rs_bw::ply::Encoding::BinaryLittleEndian);
    let e = fail(&binary, MeshFormat::Ply);
    assert!(
        matches!(
            e,
            MeshError::IndexOutOfRange {
                face: 2,
                place: Place::Byte(_),
                index: 4,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn nan_vertex_is_named_in_every_format() {
    let obj = TETRA_OBJ.replace("v 10 0 0", "v 10 NaN 0");
    let e = fail(obj.as_bytes(), MeshFormat::Obj);
    assert!(matches!(
        e,
        MeshError::NonFiniteCoordinate {
            vertex: 1,
            place: Place::Line(3),
            axis: 'y',
            ..
        }
    ));
    assert!(
        e.to_string()
            .contains("vertex 1 (line 3): coordinate y is NaN"),
        "{e}"
    );

    let tetra = load(TETRA_OBJ.as_bytes(), MeshFormat::Obj, &MM)
        .unwrap()
        .mesh;
    let mut bad = tetra.clone();
    bad.positions[3][0] = f64::INFINITY;
    let stl = stl_binary(&bad, 0.001);
    // Vertex 3 is used by faces 1, 2, 3; its first corner is face 1, corner 2.
    let e = fail(&stl, MeshFormat::Stl);
    assert_eq!(
        e,
        MeshError::NonFiniteCoordinate {
            vertex: 5,
            place: Place::Byte(84 + 50 + 12 + 24),
            axis: 'x',
            value: f64::INFINITY
        }
    );
    let e = fail(
        &ply(&bad, 0.001, ply_rs_bw::ply::Encoding::BinaryBigEndian),
        MeshFormat::Ply,
    );
    assert!(
        matches!(
            e,
            MeshError::NonFiniteCoordinate {
                vertex: 3,
                place: Place::Byte(_),
                axis: 'x',
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn garbage_token_on_line_7_is_named_with_its_column() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\n# fine so far\ng part\nf 1 2 3\nv 2 2 x2\n";
    let e = fail(obj.as_bytes(), MeshFormat::Obj);
    assert!(
        matches!(&e, MeshError::Syntax { line: 7, column: 7, text, .. } if text == "x2"),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with("line 7, column 7: not a number: `x2`; a vertex line is"),
        "{e}"
    );
}

#[test]
fn empty_files_are_errors_in_every_format() {
    for format in [MeshFormat::Obj, MeshFormat::Stl, MeshFormat::Ply] {
        for bytes in [&b""[..], b"  \n\r\n"] {
            let e = fail(bytes, format);
            assert_eq!(
                e,
                MeshError::Empty {
                    detail: ": the file is empty".into()
                }
            );
            assert!(
                e.to_string().contains("has no faces: the file is empty"),
                "{e}"
            );
        }
    }
    let e = fail(b"v 0 0 0\nv 1 0 0\n", MeshFormat::Obj);
    assert!(
        e.to_string()
            .contains("the file has 2 vertices and no faces"),
        "{e}"
    );
    let e = fail(b"solid empty\nendsolid empty\n", MeshFormat::Stl);
    assert!(matches!(e, MeshError::Empty { .. }), "{e}");
}

#[test]
fn a_file_of_degenerate_faces_is_an_error_that_counts_them() {
    // Zero area is tested before duplicates, so the reversed copy counts as zero-area.
    let obj = "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\nf 3 2 1\n";
    let e = fail(obj.as_bytes(), MeshFormat::Obj);
    assert!(e.to_string().contains("all 3 triangles were dropped (1 with a repeated vertex, 2 with zero area, 0 duplicates)"), "{e}");
}

#[test]
fn wrong_format_gives_a_first_line_error() {
    let e = fail(TETRA_OBJ.as_bytes(), MeshFormat::Ply);
    assert!(matches!(e, MeshError::Header { line: 1, .. }), "{e}");
    let stl_ascii = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n";
    let e = fail(stl_ascii.as_bytes(), MeshFormat::Obj);
    assert!(
        matches!(
            e,
            MeshError::Syntax {
                line: 1,
                column: 1,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn binary_files_with_extra_bytes_are_errors() {
    let tetra = load(TETRA_OBJ.as_bytes(), MeshFormat::Obj, &MM)
        .unwrap()
        .mesh;
    let mut stl = stl_binary(&tetra, 0.001);
    stl.extend_from_slice(&[0; 7]);
    assert_eq!(
        fail(&stl, MeshFormat::Stl),
        MeshError::SizeMismatch {
            what: "binary STL with 4 triangles".into(),
            expected: 284,
            size: 291
        }
    );
    let mut p = ply(&tetra, 0.001, ply_rs_bw::ply::Encoding::BinaryLittleEndian);
    let len = p.len();
    p.push(0);
    assert!(
        matches!(fail(&p, MeshFormat::Ply), MeshError::SizeMismatch { expected, .. } if expected == len)
    );
    // Truncated binary PLY names the element and the offset.
    let e = fail(&p[..len - 3], MeshFormat::Ply);
    assert!(
        matches!(&e, MeshError::Truncated { what, .. } if what == "binary PLY element `face` 3 of 4"),
        "{e}"
    );
}

#[test]
fn bad_units_are_an_error() {
    let e = load(
        TETRA_OBJ.as_bytes(),
        MeshFormat::Obj,
        &LoadOptions {
            metres_per_unit: 0.0,
        },
    )
    .unwrap_err();
    assert_eq!(e, MeshError::InvalidUnits(0.0));
}

#[test]
fn a_vertex_kilometres_away_is_named_instead_of_overflowing_the_areas() {
    let obj = TETRA_OBJ.replace("v 10 0 0", "v 1e308 0 0");
    let e = fail(obj.as_bytes(), MeshFormat::Obj);
    assert!(
        matches!(
            e,
            MeshError::FarVertex {
                vertex: 1,
                axis: 'x',
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("check the mesh's units"), "{e}");
}
