//! Meshes for the flatten tests, made here, and the real meshes of
//! `ROBODRAW_EXTRA_MESHES` loaded and cleaned by `robodraw_mesh`.

use robodraw_mesh::Mesh;

/// A `nx × ny` grid of quads, each split into two counter-clockwise
/// triangles, with vertex `(i, j)` at `at(i / nx, j / ny)`.
pub fn grid(nx: u32, ny: u32, at: impl Fn(f64, f64) -> [f64; 3]) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            positions.push(at(i as f64 / nx as f64, j as f64 / ny as f64));
        }
    }
    let id = |i: u32, j: u32| j * (nx + 1) + i;
    let mut faces = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            // Alternate the diagonal so the mesh has no preferred direction.
            if (i + j) % 2 == 0 {
                faces.push([a, b, c]);
                faces.push([a, c, d]);
            } else {
                faces.push([a, b, d]);
                faces.push([b, c, d]);
            }
        }
    }
    Mesh { positions, faces }
}

/// A polar disk of radius 1 in z = `height(x, y)`: `rings` rings, the k-th
/// with 6k vertices, triangulated between neighbouring rings.
pub fn disk(rings: u32, height: impl Fn(f64, f64) -> f64) -> Mesh {
    let mut positions = vec![[0.0, 0.0, height(0.0, 0.0)]];
    let mut ring_start = vec![0u32];
    for k in 1..=rings {
        ring_start.push(positions.len() as u32);
        let r = k as f64 / rings as f64;
        for s in 0..6 * k {
            let t = s as f64 / (6 * k) as f64 * std::f64::consts::TAU;
            let (x, y) = (r * t.cos(), r * t.sin());
            positions.push([x, y, height(x, y)]);
        }
    }
    let mut faces = Vec::new();
    for k in 1..=rings {
        let (inner_n, outer_n) = (6 * (k - 1), 6 * k);
        let (inner, outer) = (ring_start[k as usize - 1], ring_start[k as usize]);
        let at_inner = |s: u32| if inner_n == 0 { 0 } else { inner + s % inner_n };
        let at_outer = |s: u32| outer + s % outer_n;
        // Walk both rings by angle, emitting the triangle that advances the
        // ring whose next vertex comes first.
        let (mut i, mut o) = (0u32, 0u32);
        while i < inner_n || o < outer_n {
            let ti = if inner_n == 0 {
                f64::INFINITY
            } else {
                (i as f64 + 1.0) / inner_n as f64
            };
            let to = (o as f64 + 1.0) / outer_n as f64;
            if o < outer_n && (to <= ti || i >= inner_n) {
                faces.push([at_inner(i), at_outer(o), at_outer(o + 1)]);
                o += 1;
            } else {
                faces.push([at_inner(i), at_outer(o), at_inner(i + 1)]);
                i += 1;
            }
        }
    }
    Mesh { positions, faces }
}

/// The unit sphere as an octahedron subdivided `levels` times (each
/// triangle into four, new vertices pushed onto the sphere by `sqrt` only),
/// outward-oriented, with four small holes: the faces touching the vertex
/// nearest to each of four directions are removed.
pub fn holed_sphere(levels: u32) -> Mesh {
    let mut positions: Vec<[f64; 3]> = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::BTreeMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<[f64; 3]>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (p, q) = (positions[a as usize], positions[b as usize]);
                let m = [p[0] + q[0], p[1] + q[1], p[2] + q[2]];
                let r = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
                positions.push(m.map(|c| c / r));
                positions.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(4 * faces.len());
        for [a, b, c] in faces {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        faces = next;
    }
    let centres = [
        [0.6, 0.0, 0.8],
        [-0.6, 0.0, 0.8],
        [0.0, 0.8, -0.6],
        [0.0, -0.8, -0.6],
    ];
    let holes: Vec<u32> = centres
        .iter()
        .map(|c| {
            let d2 = |p: &[f64; 3]| (0..3).map(|i| (p[i] - c[i]).powi(2)).sum::<f64>();
            (0..positions.len() as u32)
                .min_by(|&a, &b| d2(&positions[a as usize]).total_cmp(&d2(&positions[b as usize])))
                .expect("vertices")
        })
        .collect();
    let faces = faces
        .into_iter()
        .filter(|t| !t.iter().any(|v| holes.contains(v)))
        .collect();
    compact(&positions, faces)
}

/// Keeps the faces `keep` selects and drops vertices left unreferenced.
pub fn keep_faces(mesh: &Mesh, keep: impl Fn(usize, [[f64; 3]; 3]) -> bool) -> Mesh {
    let faces: Vec<[u32; 3]> = mesh
        .faces
        .iter()
        .enumerate()
        .filter(|&(f, _)| keep(f, mesh.corners(f)))
        .map(|(_, &t)| t)
        .collect();
    compact(&mesh.positions, faces)
}

/// A mesh with only the referenced vertices of `faces`, renumbered in order.
pub fn compact(positions: &[[f64; 3]], faces: Vec<[u32; 3]>) -> Mesh {
    let mut map = vec![u32::MAX; positions.len()];
    let mut out = Vec::new();
    let faces = faces
        .into_iter()
        .map(|t| {
            t.map(|v| {
                if map[v as usize] == u32::MAX {
                    map[v as usize] = out.len() as u32;
                    out.push(positions[v as usize]);
                }
                map[v as usize]
            })
        })
        .collect();
    Mesh {
        positions: out,
        faces,
    }
}

/// Meshes in `ROBODRAW_EXTRA_MESHES` (`*.obj`, sorted by name), or `None`
/// after printing the skip notice the house rules ask for.
pub fn extra_meshes(test: &str) -> Option<Vec<(String, Mesh)>> {
    let Ok(dir) = std::env::var("ROBODRAW_EXTRA_MESHES") else {
        eprintln!("skipped: {test}: ROBODRAW_EXTRA_MESHES is unset");
        return None;
    };
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .expect("ROBODRAW_EXTRA_MESHES is a folder")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .collect();
    names.sort();
    Some(
        names
            .into_iter()
            .map(|p| {
                let bytes = std::fs::read(&p).expect("readable mesh");
                let opts = robodraw_mesh::LoadOptions {
                    metres_per_unit: 1.0,
                };
                let format = robodraw_mesh::MeshFormat::Obj;
                let loaded = robodraw_mesh::load(&bytes, format, &opts).expect("mesh loads");
                (
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    loaded.mesh,
                )
            })
            .collect(),
    )
}
