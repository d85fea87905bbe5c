//! Property tests of identities that must hold for any input: cleaning is
//! idempotent, welding a triangle soup gives back the mesh, orientation
//! repair undoes random flips, and OBJ/PLY/STL bytes round-trip.

mod common;

use common::{assert_clean, assert_same, ply, same_up_to_numbering, soup, stl_ascii, stl_binary};
use proptest::prelude::*;
use robodraw_mesh::{LoadOptions, Mesh, MeshFormat, clean, load, write_obj};

/// A height field over an `nx × ny` grid with jittered vertices and a
/// random diagonal per cell: an open, clean, consistently oriented disk.
fn height_field() -> impl Strategy<Value = Mesh> {
    (2usize..7, 2usize..7).prop_flat_map(|(nx, ny)| {
        let nv = (nx + 1) * (ny + 1);
        (
            prop::collection::vec((-0.3f64..0.3, -0.3f64..0.3, -2.0f64..2.0), nv),
            prop::collection::vec(any::<bool>(), nx * ny),
        )
            .prop_map(move |(jitter, diagonals)| {
                let positions = (0..nv)
                    .map(|v| {
                        let (i, j) = ((v % (nx + 1)) as f64, (v / (nx + 1)) as f64);
                        let (dx, dy, z) = jitter[v];
                        [i + dx, j + dy, z]
                    })
                    .collect();
                let at = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
                let mut faces = Vec::new();
                for j in 0..ny {
                    for i in 0..nx {
                        let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                        if diagonals[j * nx + i] {
                            faces.extend([[a, b, c], [a, c, d]]);
                        } else {
                            faces.extend([[a, b, d], [b, c, d]]);
                        }
                    }
                }
                Mesh { positions, faces }
            })
    })
}

/// Anything: vertices on a coarse lattice (so duplicates, collinear and
/// coincident corners are common) and faces with random indices.
fn dirty_mesh() -> impl Strategy<Value = Mesh> {
    (3usize..30).prop_flat_map(|nv| {
        (
            prop::collection::vec((0i32..4, 0i32..4, 0i32..3), nv),
            prop::collection::vec((0..nv as u32, 0..nv as u32, 0..nv as u32), 1..60),
        )
            .prop_map(|(pts, tris)| Mesh {
                positions: pts
                    .iter()
                    .map(|&(x, y, z)| [f64::from(x), f64::from(y), f64::from(z) * 0.5])
                    .collect(),
                faces: tris.iter().map(|&(a, b, c)| [a, b, c]).collect(),
            })
    })
}

/// The unit cube subdivided `n` times per side into a closed, outward,
/// genus-0 mesh.
fn closed_box(n: u32) -> Mesh {
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut faces = Vec::new();
    // Each side as an (n+1)² grid; shared rims are welded by cleaning.
    let sides: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
        ([0., 0., 0.], [0., 1., 0.], [1., 0., 0.]),
        ([0., 0., 1.], [1., 0., 0.], [0., 1., 0.]),
        ([0., 0., 0.], [1., 0., 0.], [0., 0., 1.]),
        ([0., 1., 0.], [0., 0., 1.], [1., 0., 0.]),
        ([0., 0., 0.], [0., 0., 1.], [0., 1., 0.]),
        ([1., 0., 0.], [0., 1., 0.], [0., 0., 1.]),
    ];
    for (o, u, v) in sides {
        let first = positions.len() as u32;
        for j in 0..=n {
            for i in 0..=n {
                let (s, t) = (f64::from(i) / f64::from(n), f64::from(j) / f64::from(n));
                positions.push([0, 1, 2].map(|k| o[k] + s * u[k] + t * v[k]));
            }
        }
        let at = |i: u32, j: u32| first + j * (n + 1) + i;
        for j in 0..n {
            for i in 0..n {
                faces.extend([
                    [at(i, j), at(i + 1, j), at(i + 1, j + 1)],
                    [at(i, j), at(i + 1, j + 1), at(i, j + 1)],
                ]);
            }
        }
    }
    clean(&Mesh { positions, faces }).unwrap().mesh
}

fn flip(f: [u32; 3]) -> [u32; 3] {
    [f[0], f[2], f[1]]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn cleaning_any_mesh_gives_the_invariants_and_is_idempotent(m in dirty_mesh()) {
        // `assert_clean` cleans a second time and checks nothing changes.
        if let Ok(a) = clean(&m) {
            assert_clean(&a);
        }
    }

    #[test]
    fn welding_the_soup_of_a_mesh_gives_it_back(m in height_field()) {
        let a = clean(&m).unwrap();
        let s = clean(&soup(&a.mesh)).unwrap();
        prop_assert_eq!(s.report.welded_vertices as usize, 3 * a.mesh.faces.len() - a.mesh.positions.len());
        prop_assert!(same_up_to_numbering(&a.mesh, &s.mesh));
        prop_assert_eq!(s.report.output.edges, a.report.output.edges);
        prop_assert_eq!(s.report.output.euler_characteristic, 1);
        prop_assert_eq!(s.report.output.boundary_loops.len(), 1);
    }

    #[test]
    fn flipping_fewer_than_half_of_a_disk_is_undone(m in height_field(), picks in prop::collection::vec(any::<prop::sample::Index>(), 0..8)) {
        let mut flipped = m.clone();
        let mut chosen: Vec<usize> = picks.iter().map(|p| p.index(m.faces.len())).collect();
        chosen.sort_unstable();
        chosen.dedup();
        prop_assume!(2 * chosen.len() < m.faces.len());
        for &f in &chosen {
            flipped.faces[f] = flip(flipped.faces[f]);
        }
        let a = clean(&flipped).unwrap();
        prop_assert_eq!(a.report.orientation.faces_flipped as usize, chosen.len());
        prop_assert_eq!(&a.mesh, &m);
    }

    #[test]
    fn any_flips_of_a_closed_box_come_back_outward(n in 1u32..4, picks in prop::collection::vec(any::<bool>(), 216)) {
        let m = closed_box(n);
        let mut flipped = m.clone();
        for (f, face) in flipped.faces.iter_mut().enumerate() {
            if picks[f % picks.len()] {
                *face = flip(*face);
            }
        }
        let a = clean(&flipped).unwrap();
        prop_assert_eq!(&a.mesh, &m);
        prop_assert_eq!(a.report.output.euler_characteristic, 2);
    }

    #[test]
    fn obj_text_round_trips_exactly_in_the_file_units(
        m in height_field(),
        units in prop::sample::select(vec![1.0, 0.001, 0.01, 0.0254, 0.3048]),
    ) {
        // A mesh as it would come from a file in these units.
        let opts = LoadOptions { metres_per_unit: units };
        let a = load(write_obj(&m, 1.0).as_bytes(), MeshFormat::Obj, &opts).unwrap();
        let back = load(write_obj(&a.mesh, units).as_bytes(), MeshFormat::Obj, &opts).unwrap();
        assert_same(&a.mesh, &back.mesh, "OBJ round trip");
        prop_assert_eq!(back.report.output, a.report.output);
    }

    #[test]
    fn ply_and_stl_bytes_round_trip(m in height_field()) {
        let metres = LoadOptions { metres_per_unit: 1.0 };
        let m = clean(&m).unwrap().mesh;
        for enc in [ply_rs_bw::ply::Encoding::Ascii, ply_rs_bw::ply::Encoding::BinaryLittleEndian, ply_rs_bw::ply::Encoding::BinaryBigEndian] {
            let back = load(&ply(&m, 1.0, enc), MeshFormat::Ply, &metres).unwrap();
            prop_assert_eq!(&back.mesh, &m);
        }
        let f32_mesh = Mesh { positions: m.positions.iter().map(|p| p.map(|c| f64::from(c as f32))).collect(), faces: m.faces.clone() };
        let bin = load(&stl_binary(&m, 1.0), MeshFormat::Stl, &metres).unwrap();
        let asc = load(stl_ascii(&m, 1.0).as_bytes(), MeshFormat::Stl, &metres).unwrap();
        prop_assert!(same_up_to_numbering(&f32_mesh, &bin.mesh));
        prop_assert_eq!(&asc.mesh, &bin.mesh);
    }
}
