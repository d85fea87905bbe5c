//! Cleaning: turns what a file held into a mesh later stages can trust, and
//! counts every change in the [`RepairReport`].
//!
//! Steps, in order (each one's count is in the report):
//! 1. **Scale** to metres by the job's units.
//! 2. **Weld** vertices at exactly the same position (bit-equal after scaling,
//!    `-0.0 = 0.0`). STL needs it (a triangle soup); it is done for OBJ and PLY
//!    too, because files with per-corner attributes split positions at seams
//!    and a split surface would fall apart into charts along them. Exact
//!    equality only: a tolerance would merge distinct close vertices of fine
//!    meshes and is not this stage's decision. The kept vertex is the first.
//! 3. **Drop faces with a repeated vertex** (after welding).
//! 4. **Drop zero-area faces**: twice the area `|(p1-p0)×(p2-p0)|` at most
//!    [`ZERO_AREA_TOLERANCE`]` · d²`, `d` the bounding-box diagonal of the
//!    vertices faces use. Relative to the mesh so the units do not matter; 1e-12
//!    is far below any real triangle (for a 150 mm object, an edge of ~0.15 µm)
//!    yet above the rounding noise of exactly collinear corners (~1e-16 · d²).
//! 5. **Drop duplicate faces**: same three vertices in any order (so also a
//!    back-to-back pair); the first is kept.
//! 6. **Drop unreferenced vertices**; the survivors keep their file order.
//! 7. **Orient**: faces connected through manifold edges form a *part*. Each
//!    part is made consistent by breadth-first propagation from its lowest
//!    face, then keeps the winding of the majority of its faces (fewest
//!    changes). A closed part whose signed volume is negative is reversed as a
//!    whole, so normals point outward. A part where propagation meets a
//!    contradiction is non-orientable: it keeps the file's winding unchanged
//!    (any partial fix would be arbitrary) and is counted. This makes cleaning
//!    idempotent.
//! 8. **Report** components, boundary loops, non-manifold edges and vertices,
//!    Euler characteristic, bounding box and area. These are not errors.
//!
//! Faces keep their file order; a flipped face `[a, b, c]` becomes `[a, c, b]`.
//! Everything is sorting-based, so the result is the same on every run.

use crate::MeshArtifact;
use crate::error::{MeshError, Place};
use crate::mesh::{Mesh, cross, dot, norm, sub};
use crate::raw::RawMesh;
use crate::report::{InputSummary, OrientationReport, OutputSummary, RepairReport};
use crate::topology::{NONE, Topology};

/// Relative tolerance of the zero-area test (see the module docs).
pub const ZERO_AREA_TOLERANCE: f64 = 1e-12;

/// How many example indices the report lists for non-manifold edges and vertices.
const EXAMPLES: usize = 8;

/// Cleans an in-memory mesh (positions in metres) exactly as [`crate::load`]
/// cleans a file, after checking that every coordinate is finite and every
/// index is in range (errors name the vertex or face).
pub fn clean(mesh: &Mesh) -> Result<MeshArtifact, MeshError> {
    for (vertex, p) in mesh.positions.iter().enumerate() {
        if let Some(k) = p.iter().position(|c| !c.is_finite()) {
            return Err(MeshError::NonFiniteCoordinate {
                vertex,
                place: Place::Memory,
                axis: ['x', 'y', 'z'][k],
                value: p[k],
            });
        }
    }
    let n = mesh.positions.len();
    for (face, f) in mesh.faces.iter().enumerate() {
        if let Some(&v) = f.iter().find(|&&v| v as usize >= n) {
            return Err(MeshError::IndexOutOfRange {
                face,
                place: Place::Memory,
                index: i64::from(v),
                available: n,
            });
        }
    }
    let mut raw = RawMesh::new(None, None);
    raw.positions = mesh.positions.clone();
    raw.triangles = mesh.faces.clone();
    raw.input.polygons = mesh.faces.len() as u32;
    clean_raw(raw.finish(), 1.0)
}

/// Counts of the face and vertex steps (2–6).
#[derive(Default)]
struct Dropped {
    welded: u32,
    repeated: u32,
    zero_area: u32,
    duplicate: u32,
    unreferenced: u32,
}

/// Cleans a parsed mesh; `metres_per_unit` scales its positions.
pub(crate) fn clean_raw(raw: RawMesh, metres_per_unit: f64) -> Result<MeshArtifact, MeshError> {
    if !(metres_per_unit.is_finite() && metres_per_unit > 0.0) {
        return Err(MeshError::InvalidUnits(metres_per_unit));
    }
    let RawMesh {
        mut positions,
        triangles,
        mut input,
    } = raw;
    input.metres_per_unit = metres_per_unit;
    scale(&mut positions, metres_per_unit)?;
    far_vertex(&positions)?;

    let mut dropped = Dropped::default();
    let rep = weld(&positions, &mut dropped.welded);
    let faces = drop_bad_faces(&positions, &triangles, &rep, &mut dropped);
    let mut mesh = compact(&positions, &faces);
    // Welded-away duplicates are never referenced; they were counted as welded.
    dropped.unreferenced = positions.len() as u32 - dropped.welded - mesh.positions.len() as u32;
    if mesh.faces.is_empty() {
        return Err(MeshError::Empty {
            detail: empty_detail(&input, &dropped),
        });
    }

    let mut topo = Topology::new(&mesh);
    let orientation = orient(&mut mesh, &mut topo);
    let output = summarise(&mesh, &topo);
    let report = RepairReport {
        input,
        welded_vertices: dropped.welded,
        unreferenced_vertices: dropped.unreferenced,
        repeated_vertex_faces: dropped.repeated,
        zero_area_faces: dropped.zero_area,
        duplicate_faces: dropped.duplicate,
        orientation,
        output,
    };
    Ok(MeshArtifact { mesh, report })
}

/// Largest coordinate accepted, metres: far beyond any object the arm can
/// reach, small enough that areas and normals cannot overflow (a vertex at
/// 10³⁰⁸ made every face "zero area").
pub const MAX_COORDINATE_M: f64 = 1e3;

fn far_vertex(positions: &[[f64; 3]]) -> Result<(), MeshError> {
    for (vertex, p) in positions.iter().enumerate() {
        if let Some(k) = p.iter().position(|c| c.abs() > MAX_COORDINATE_M) {
            return Err(MeshError::FarVertex {
                vertex,
                axis: ['x', 'y', 'z'][k],
                value_m: p[k],
                limit_m: MAX_COORDINATE_M,
            });
        }
    }
    Ok(())
}

fn scale(positions: &mut [[f64; 3]], metres_per_unit: f64) -> Result<(), MeshError> {
    if metres_per_unit == 1.0 {
        return Ok(());
    }
    for (vertex, p) in positions.iter_mut().enumerate() {
        for (k, c) in p.iter_mut().enumerate() {
            *c *= metres_per_unit;
            if !c.is_finite() {
                // Only reachable by overflow, e.g. 1e308 in kilometres.
                return Err(MeshError::NonFiniteCoordinate {
                    vertex,
                    place: Place::Memory,
                    axis: ['x', 'y', 'z'][k],
                    value: *c,
                });
            }
        }
    }
    Ok(())
}

fn empty_detail(input: &InputSummary, d: &Dropped) -> String {
    if input.triangles == 0 {
        format!(": the file has {} vertices and no faces", input.vertices)
    } else {
        format!(
            " after cleaning: all {} triangles were dropped ({} with a repeated vertex, {} with zero area, {} duplicates)",
            input.triangles, d.repeated, d.zero_area, d.duplicate
        )
    }
}

/// For each vertex, the first vertex at the same position.
fn weld(positions: &[[f64; 3]], welded: &mut u32) -> Vec<u32> {
    // `+ 0.0` turns -0.0 into 0.0; NaN was rejected by the parsers.
    let key = |v: u32| positions[v as usize].map(|c| (c + 0.0).to_bits());
    let mut order: Vec<([u64; 3], u32)> =
        (0..positions.len() as u32).map(|v| (key(v), v)).collect();
    order.sort_unstable();
    let mut rep: Vec<u32> = (0..positions.len() as u32).collect();
    for pair in order.windows(2) {
        let ((ka, a), (kb, b)) = (pair[0], pair[1]);
        if ka == kb {
            rep[b as usize] = rep[a as usize];
            *welded += 1;
        }
    }
    rep
}

/// Steps 3–5: the surviving faces, re-indexed to welded vertices.
fn drop_bad_faces(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    rep: &[u32],
    d: &mut Dropped,
) -> Vec<[u32; 3]> {
    let mut faces: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
    for t in triangles {
        let f = t.map(|v| rep[v as usize]);
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            d.repeated += 1;
        } else {
            faces.push(f);
        }
    }

    let tol = ZERO_AREA_TOLERANCE * diagonal_squared(positions, &faces);
    let before = faces.len();
    faces.retain(|&[a, b, c]| {
        let (p0, p1, p2) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        norm(cross(sub(p1, p0), sub(p2, p0))) > tol
    });
    d.zero_area = (before - faces.len()) as u32;

    // Duplicates: sort by the sorted vertex triple, keep the first of each run.
    let mut keyed: Vec<([u32; 3], u32)> = faces
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut k = *f;
            k.sort_unstable();
            (k, i as u32)
        })
        .collect();
    keyed.sort_unstable();
    let mut keep = vec![true; faces.len()];
    for pair in keyed.windows(2) {
        if pair[0].0 == pair[1].0 {
            keep[pair[1].1 as usize] = false;
            d.duplicate += 1;
        }
    }
    faces
        .into_iter()
        .zip(keep)
        .filter_map(|(f, k)| k.then_some(f))
        .collect()
}

/// Squared bounding-box diagonal of the vertices `faces` use.
fn diagonal_squared(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &v in faces.iter().flatten() {
        let p = positions[v as usize];
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if faces.is_empty() {
        0.0
    } else {
        dot(sub(hi, lo), sub(hi, lo))
    }
}

/// Step 6: keeps the referenced vertices, in their original order.
fn compact(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> Mesh {
    let mut new_index = vec![NONE; positions.len()];
    for &v in faces.iter().flatten() {
        new_index[v as usize] = 0;
    }
    let mut kept = Vec::new();
    for (v, slot) in new_index.iter_mut().enumerate() {
        if *slot == 0 {
            *slot = kept.len() as u32;
            kept.push(positions[v]);
        }
    }
    Mesh {
        positions: kept,
        faces: faces
            .iter()
            .map(|f| f.map(|v| new_index[v as usize]))
            .collect(),
    }
}

/// Step 7. Flips faces in `mesh` and keeps `topo` in step.
fn orient(mesh: &mut Mesh, topo: &mut Topology) -> OrientationReport {
    let nf = mesh.faces.len();
    let mut flip = vec![false; nf];
    let mut visited = vec![false; nf];
    let mut report = OrientationReport {
        faces_flipped: 0,
        parts_turned_outward: 0,
        non_orientable_parts: 0,
        parts: 0,
    };
    let centre = mesh.bounds().map_or([0.0; 3], |(lo, hi)| {
        [
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            0.5 * (lo[2] + hi[2]),
        ]
    });
    let mut part = Vec::new();
    for seed in 0..nf {
        if visited[seed] {
            continue;
        }
        report.parts += 1;
        let consistent = propagate(mesh, topo, seed, &mut flip, &mut visited, &mut part);
        if !consistent {
            report.non_orientable_parts += 1;
            part.iter().for_each(|&f| flip[f as usize] = false);
            continue;
        }
        let flipped = part.iter().filter(|&&f| flip[f as usize]).count();
        if 2 * flipped > part.len() {
            part.iter().for_each(|&f| flip[f as usize] ^= true);
        }
        report.faces_flipped += flipped.min(part.len() - flipped) as u32;
        let closed = part
            .iter()
            .all(|&f| topo.face_neighbors[f as usize].iter().all(|&g| g != NONE));
        if closed && signed_volume(mesh, &part, &flip, centre) < 0.0 {
            part.iter().for_each(|&f| flip[f as usize] ^= true);
            report.parts_turned_outward += 1;
        }
    }
    for (f, &fl) in flip.iter().enumerate() {
        if fl {
            topo.flip_face(mesh, f);
        }
    }
    report
}

/// Breadth-first propagation of a consistent winding through manifold edges
/// from `seed`; fills `part` with the faces reached (in visiting order) and
/// returns whether no contradiction was met.
fn propagate(
    mesh: &Mesh,
    topo: &Topology,
    seed: usize,
    flip: &mut [bool],
    visited: &mut [bool],
    part: &mut Vec<u32>,
) -> bool {
    part.clear();
    part.push(seed as u32);
    visited[seed] = true;
    let mut consistent = true;
    let mut head = 0;
    while head < part.len() {
        let f = part[head] as usize;
        head += 1;
        for k in 0..3 {
            let g = topo.face_neighbors[f][k];
            if g == NONE {
                continue;
            }
            let g = g as usize;
            let (a, b) = (mesh.faces[f][k], mesh.faces[f][(k + 1) % 3]);
            // Neighbours agree when they run along the shared edge in opposite
            // directions, so g must be flipped relative to f iff it runs a → b too.
            let want = flip[f] ^ runs_along(mesh.faces[g], a, b);
            if !visited[g] {
                visited[g] = true;
                flip[g] = want;
                part.push(g as u32);
            } else if flip[g] != want {
                consistent = false;
            }
        }
    }
    consistent
}

/// Whether face `f` has the directed edge `a → b`.
fn runs_along(f: [u32; 3], a: u32, b: u32) -> bool {
    (0..3).any(|k| f[k] == a && f[(k + 1) % 3] == b)
}

/// Six times the signed volume enclosed by `part` with windings `flip`,
/// measured from `centre` (the result does not depend on it for a closed
/// part; a central point keeps rounding small).
fn signed_volume(mesh: &Mesh, part: &[u32], flip: &[bool], centre: [f64; 3]) -> f64 {
    part.iter()
        .map(|&f| {
            let [p0, p1, p2] = mesh.corners(f as usize).map(|p| sub(p, centre));
            let v = dot(p0, cross(p1, p2));
            if flip[f as usize] { -v } else { v }
        })
        .sum()
}

/// Step 8.
fn summarise(mesh: &Mesh, topo: &Topology) -> OutputSummary {
    let (nv, nf, ne) = (mesh.positions.len(), mesh.faces.len(), topo.edges.len());
    let open: Vec<bool> = topo
        .face_neighbors
        .iter()
        .map(|n| n.contains(&NONE))
        .collect();

    let mut comps = UnionFind::new(nv);
    for f in &mesh.faces {
        comps.union(f[0], f[1]);
        comps.union(f[0], f[2]);
    }
    let mut comp_open = vec![None; nv];
    for (f, face) in mesh.faces.iter().enumerate() {
        let r = comps.find(face[0]) as usize;
        let slot = comp_open[r].get_or_insert(false);
        *slot |= open[f];
    }
    let components = comp_open.iter().filter(|c| c.is_some()).count() as u32;
    let closed_components = comp_open.iter().filter(|c| **c == Some(false)).count() as u32;

    let nm_edges = topo.non_manifold_edges();
    let nm_vertices = non_manifold_vertices(mesh, topo);
    let loops = boundary_loop_lengths(topo);
    let (bounds_min, bounds_max) = mesh.bounds().expect("cleaned mesh has vertices");
    OutputSummary {
        vertices: nv as u32,
        faces: nf as u32,
        edges: ne as u32,
        components,
        closed_components,
        euler_characteristic: nv as i64 - ne as i64 + nf as i64,
        boundary_loops: loops,
        non_manifold_edges: nm_edges.len() as u32,
        non_manifold_edge_examples: nm_edges
            .iter()
            .take(EXAMPLES)
            .map(|&e| topo.edges[e as usize])
            .collect(),
        non_manifold_vertices: nm_vertices.len() as u32,
        non_manifold_vertex_examples: nm_vertices.iter().take(EXAMPLES).copied().collect(),
        bounds_min,
        bounds_max,
        area: mesh.area(),
    }
}

/// Lengths (in edges) of the boundary loops, found by walking boundary
/// edges (edges with one face) without regard to their direction, so parts
/// whose orientation is inconsistent still give whole loops; a walk closes
/// when it is back at its first vertex, so two holes touching at a vertex
/// count as two. At a vertex with several boundary edges the walk takes
/// the lowest-numbered unused one. Loops are ordered by their first edge.
fn boundary_loop_lengths(topo: &Topology) -> Vec<u32> {
    let boundary: Vec<u32> = (0..topo.edges.len())
        .filter(|&e| topo.faces_of_edge(e).len() == 1)
        .map(|e| e as u32)
        .collect();
    // Boundary edges at each vertex, as (vertex, edge) pairs sorted by vertex.
    let mut at: Vec<(u32, u32)> = boundary
        .iter()
        .flat_map(|&e| topo.edges[e as usize].map(|v| (v, e)))
        .collect();
    at.sort_unstable();
    let mut used = vec![false; topo.edges.len()];
    let mut lengths = Vec::new();
    for &start in &boundary {
        if used[start as usize] {
            continue;
        }
        used[start as usize] = true;
        let [first, mut cur] = topo.edges[start as usize];
        let mut len = 1;
        while cur != first {
            let lo = at.partition_point(|&(v, _)| v < cur);
            let next = at[lo..]
                .iter()
                .take_while(|&&(v, _)| v == cur)
                .map(|&(_, e)| e)
                .find(|&e| !used[e as usize]);
            let Some(e) = next else { break }; // an open chain ending at a non-manifold edge
            used[e as usize] = true;
            let [a, b] = topo.edges[e as usize];
            cur = if a == cur { b } else { a };
            len += 1;
        }
        lengths.push(len);
    }
    lengths
}

/// Vertices whose faces form more than one fan: corners at a vertex are
/// joined when their faces share an edge at that vertex, and a vertex with
/// more than one group of corners is non-manifold.
fn non_manifold_vertices(mesh: &Mesh, topo: &Topology) -> Vec<u32> {
    let corner = |f: u32, v: u32| {
        let k = mesh.faces[f as usize]
            .iter()
            .position(|&w| w == v)
            .expect("face has the edge's vertex");
        3 * f + k as u32
    };
    let mut fans = UnionFind::new(3 * mesh.faces.len());
    for (e, &[a, b]) in topo.edges.iter().enumerate() {
        let around = topo.faces_of_edge(e);
        for pair in around.windows(2) {
            fans.union(corner(pair[0], a), corner(pair[1], a));
            fans.union(corner(pair[0], b), corner(pair[1], b));
        }
    }
    let mut count = vec![0u32; mesh.positions.len()];
    for (f, face) in mesh.faces.iter().enumerate() {
        for (k, &v) in face.iter().enumerate() {
            let c = (3 * f + k) as u32;
            if fans.find(c) == c {
                count[v as usize] += 1;
            }
        }
    }
    (0..mesh.positions.len() as u32)
        .filter(|&v| count[v as usize] > 1)
        .collect()
}

/// Disjoint sets over `0..n`; the root of a set is its smallest element, so
/// results do not depend on the order of unions.
struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    fn new(n: usize) -> UnionFind {
        UnionFind {
            parent: (0..n as u32).collect(),
        }
    }

    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = p;
        }
        x
    }

    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        self.parent[hi as usize] = lo;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit cube, outward, 8 vertices and 12 triangles.
    fn cube() -> Mesh {
        let positions = (0..8)
            .map(|i| {
                [
                    f64::from(i & 1),
                    f64::from((i >> 1) & 1),
                    f64::from((i >> 2) & 1),
                ]
            })
            .collect();
        // Quads counter-clockwise seen from outside, split on a diagonal.
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let faces = quads
            .iter()
            .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
            .collect();
        Mesh { positions, faces }
    }

    fn volume6(m: &Mesh) -> f64 {
        (0..m.faces.len())
            .map(|f| {
                let [a, b, c] = m.corners(f);
                dot(a, cross(b, c))
            })
            .sum()
    }

    #[test]
    fn a_clean_cube_is_unchanged_and_closed() {
        let m = cube();
        assert!(volume6(&m) > 0.0);
        let a = clean(&m).unwrap();
        assert_eq!(a.mesh, m);
        let o = &a.report.output;
        assert_eq!(
            (o.vertices, o.faces, o.edges, o.euler_characteristic),
            (8, 12, 18, 2)
        );
        assert_eq!((o.components, o.closed_components), (1, 1));
        assert!(o.boundary_loops.is_empty());
        assert_eq!(
            a.report.orientation,
            OrientationReport {
                faces_flipped: 0,
                parts_turned_outward: 0,
                non_orientable_parts: 0,
                parts: 1
            }
        );
        assert!((o.area - 6.0).abs() < 1e-12);
        assert_eq!((o.bounds_min, o.bounds_max), ([0.0; 3], [1.0; 3]));
    }

    #[test]
    fn a_triangle_soup_is_welded_back() {
        let m = cube();
        let soup = Mesh {
            positions: m
                .faces
                .iter()
                .flat_map(|f| f.map(|v| m.positions[v as usize]))
                .collect(),
            faces: (0..12u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
        };
        let a = clean(&soup).unwrap();
        assert_eq!(a.report.welded_vertices, 36 - 8);
        assert_eq!(a.report.unreferenced_vertices, 0);
        assert_eq!((a.mesh.positions.len(), a.mesh.faces.len()), (8, 12));
        assert_eq!(a.report.output.euler_characteristic, 2);
        // Same faces as the cube, up to the vertex numbering.
        for (f, g) in a.mesh.faces.iter().zip(&m.faces) {
            assert_eq!(
                f.map(|v| a.mesh.positions[v as usize]),
                g.map(|v| m.positions[v as usize])
            );
        }
    }

    #[test]
    fn negative_zero_welds_with_zero() {
        let m = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [-0.0, 0.0, -0.0],
            ],
            faces: vec![[0, 1, 2], [3, 2, 1]],
        };
        let a = clean(&m).unwrap();
        assert_eq!(a.report.welded_vertices, 1);
        assert_eq!(a.report.duplicate_faces, 1);
    }

    #[test]
    fn bad_faces_and_unreferenced_vertices_are_dropped_and_counted() {
        let mut m = cube();
        m.positions.push([5.0, 5.0, 5.0]); // 8: unreferenced
        m.positions.push([0.5, 0.0, 0.0]); // 9: on the edge 0–1
        m.faces.push([0, 0, 1]); // repeated vertex
        m.faces.push([0, 9, 1]); // zero area
        m.faces.push([3, 0, 2]); // face 0 ([0, 2, 3]) in another order
        let a = clean(&m).unwrap();
        let r = &a.report;
        assert_eq!(
            (
                r.repeated_vertex_faces,
                r.zero_area_faces,
                r.duplicate_faces
            ),
            (1, 1, 1)
        );
        // Vertex 9 was only used by the zero-area face, 8 by nothing.
        assert_eq!(r.unreferenced_vertices, 2);
        assert_eq!(a.mesh, cube());
    }

    #[test]
    fn inconsistent_faces_are_flipped_to_the_majority() {
        let mut m = cube();
        m.faces[3] = [m.faces[3][0], m.faces[3][2], m.faces[3][1]];
        m.faces[7] = [m.faces[7][1], m.faces[7][0], m.faces[7][2]];
        let a = clean(&m).unwrap();
        assert_eq!(a.report.orientation.faces_flipped, 2);
        assert_eq!(a.report.orientation.parts_turned_outward, 0);
        assert!(volume6(&a.mesh) > 0.0);
        let t = Topology::new(&a.mesh);
        assert!(t.boundary_loops(&a.mesh, |_| true).is_empty());
        // [a, c, b] flips back to [a, b, c]; [b, a, c] to its rotation [b, c, a].
        assert_eq!(a.mesh.faces[3], cube().faces[3]);
        let [x, y, z] = cube().faces[7];
        assert_eq!(a.mesh.faces[7], [y, z, x]);
    }

    #[test]
    fn an_inward_closed_part_is_turned_outward() {
        let mut m = cube();
        for f in &mut m.faces {
            f.swap(1, 2);
        }
        let a = clean(&m).unwrap();
        assert_eq!(a.report.orientation.faces_flipped, 0);
        assert_eq!(a.report.orientation.parts_turned_outward, 1);
        assert_eq!(a.mesh, cube());
    }

    /// A strip of 6 quads whose ends are glued with a half twist.
    fn mobius() -> Mesh {
        let n = 6;
        let mut positions = Vec::new();
        for i in 0..n {
            let x = i as f64;
            positions.push([x, 0.0, (x * 0.7).sin()]);
            positions.push([x, 1.0, (x * 1.3).cos()]);
        }
        let mut faces = Vec::new();
        for i in 0..n {
            let (a, b) = (2 * i as u32, 2 * i as u32 + 1);
            // The last quad joins bottom to top and top to bottom.
            let (c, d) = if i + 1 < n { (a + 2, b + 2) } else { (1, 0) };
            faces.push([a, c, d]);
            faces.push([a, d, b]);
        }
        Mesh { positions, faces }
    }

    #[test]
    fn a_mobius_strip_is_reported_non_orientable_and_kept_as_is() {
        let m = mobius();
        let a = clean(&m).unwrap();
        assert_eq!(a.report.orientation.non_orientable_parts, 1);
        assert_eq!(a.report.orientation.faces_flipped, 0);
        assert_eq!(a.mesh, m);
        assert_eq!(
            a.report.output.boundary_loops.len(),
            1,
            "a Möbius strip has one boundary"
        );
        assert!(
            a.report
                .summary_lines()
                .iter()
                .any(|l| l.contains("cannot be oriented"))
        );
    }

    #[test]
    fn non_manifold_edges_and_vertices_are_reported_with_examples() {
        // Three triangles on the edge 0–1.
        let fin = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.5, 1.0, 0.0],
                [0.5, -1.0, 0.0],
                [0.5, 0.0, 1.0],
            ],
            faces: vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]],
        };
        let r = clean(&fin).unwrap().report;
        assert_eq!(r.output.non_manifold_edges, 1);
        assert_eq!(r.output.non_manifold_edge_examples, vec![[0, 1]]);
        assert!(
            r.summary_lines()
                .iter()
                .any(|l| l.starts_with("warning: 1 non-manifold edges"))
        );

        // Two cubes touching at one corner: vertex 7 of the first is vertex 0 of the second.
        let mut two = cube();
        let second = cube();
        two.positions
            .extend(second.positions.iter().skip(1).map(|p| p.map(|c| c + 1.0)));
        let map = |v: u32| if v == 0 { 7 } else { v + 7 };
        two.faces.extend(second.faces.iter().map(|f| f.map(map)));
        let r = clean(&two).unwrap().report;
        assert_eq!(r.output.non_manifold_vertices, 1);
        assert_eq!(r.output.non_manifold_vertex_examples, vec![7]);
        assert_eq!(r.output.non_manifold_edges, 0);
        assert_eq!((r.output.components, r.output.closed_components), (1, 1));
        assert_eq!(r.orientation.parts, 2);
    }

    #[test]
    fn nothing_left_is_an_error_that_says_why() {
        let m = Mesh {
            positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            faces: vec![[0, 1, 2], [0, 0, 1]],
        };
        let e = clean(&m).unwrap_err();
        assert!(e.to_string().contains("all 2 triangles were dropped (1 with a repeated vertex, 1 with zero area, 0 duplicates)"), "{e}");
    }

    #[test]
    fn in_memory_problems_name_vertex_and_face() {
        let mut m = cube();
        m.positions[5][2] = f64::NAN;
        assert!(matches!(
            clean(&m),
            Err(MeshError::NonFiniteCoordinate {
                vertex: 5,
                place: Place::Memory,
                axis: 'z',
                ..
            })
        ));
        let mut m = cube();
        m.faces[4][1] = 8;
        assert_eq!(
            clean(&m).unwrap_err(),
            MeshError::IndexOutOfRange {
                face: 4,
                place: Place::Memory,
                index: 8,
                available: 8
            }
        );
    }

    #[test]
    fn units_must_be_positive_and_finite() {
        for u in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut raw = RawMesh::new(None, None);
            raw.positions = cube().positions;
            raw.triangles = cube().faces;
            assert!(matches!(clean_raw(raw, u), Err(MeshError::InvalidUnits(_))));
        }
    }

    #[test]
    fn vertex_and_face_counts_add_up() {
        let mut m = cube();
        m.positions.push([0.0; 3]); // duplicate of vertex 0
        m.positions.push([9.0; 3]); // unreferenced
        m.faces.push([8, 2, 3]); // welds into a duplicate of face 0
        let r = clean(&m).unwrap().report;
        assert_eq!(
            r.input.vertices,
            r.output.vertices + r.welded_vertices + r.unreferenced_vertices
        );
        assert_eq!(
            r.input.triangles,
            r.output.faces + r.repeated_vertex_faces + r.zero_area_faces + r.duplicate_faces
        );
        assert_eq!(
            (
                r.welded_vertices,
                r.unreferenced_vertices,
                r.duplicate_faces
            ),
            (1, 1, 1)
        );
    }
}
