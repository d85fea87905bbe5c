//! A chart as a small mesh of its own: local vertex numbering, and the
//! sparsity pattern of the LSCM matrix built straight from the triangles.
//!
//! Design: the pattern of the Hermitian matrix C (3.14) is the vertex graph
//! of the chart plus the diagonal. It is built as a lower-triangular CSC
//! directly from the triangles' edges (no triplet list, no global sort):
//! column `v` holds `v` itself and every neighbour `w > v`, ascending. Each
//! triangle remembers the storage slot of its three edges, so assembling the
//! values is one pass over the triangles, and the slot counters double as
//! the edge–face incidence that gives the chart boundary and its
//! edge-connected components.

use std::cell::RefCell;

use robodraw_mesh::Mesh;
use robodraw_mesh::mesh::{cross, norm, sub};

thread_local! {
    /// Global → local vertex map, all `u32::MAX` between uses. Kept per
    /// thread so that flattening many small charts of a big mesh costs
    /// O(chart) rather than O(mesh) each.
    static LOCAL_OF: RefCell<Vec<u32>> = const { RefCell::new(Vec::new()) };
}

/// One chart with local vertex indices and its LSCM sparsity pattern.
#[derive(Clone, Debug)]
pub struct ChartMesh {
    /// Mesh faces of the chart, ascending.
    pub faces: Vec<u32>,
    /// Mesh vertex of each local vertex, in order of first use by `faces`.
    pub vertices: Vec<u32>,
    /// Position of each local vertex, metres.
    pub positions: Vec<[f64; 3]>,
    /// Triangles in local vertex indices, in the order of `faces`.
    pub triangles: Vec<[u32; 3]>,
    /// Lower-triangular CSC pattern of C: column pointers (`n + 1`).
    pub col_ptr: Vec<u32>,
    /// Row indices per column, ascending; the diagonal comes first.
    pub row_idx: Vec<u32>,
    /// Storage slot of edge `(t[k], t[(k + 1) % 3])` of each triangle.
    pub edge_slot: Vec<[u32; 3]>,
    /// Number of chart triangles on the edge stored in each slot (0 on the
    /// diagonal): 1 is a boundary edge, 2 interior, more non-manifold.
    pub slot_faces: Vec<u8>,
    /// Twice the 3D area of each triangle, |(p1 − p0) × (p2 − p0)| (the d_T
    /// of 3.16): assembly, normalisation and metrics all need it.
    pub twice_area: Vec<f64>,
}

impl ChartMesh {
    /// Builds the local mesh of `faces` (ascending, in range, no repeats).
    pub fn new(mesh: &Mesh, faces: &[u32]) -> ChartMesh {
        let (vertices, triangles) = localise(mesh, faces);
        let positions: Vec<[f64; 3]> = vertices
            .iter()
            .map(|&v| mesh.positions[v as usize])
            .collect();
        let twice_area = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                norm(cross(sub(b, a), sub(c, a)))
            })
            .collect();
        let Pattern {
            col_ptr,
            row_idx,
            edge_slot,
            slot_faces,
        } = pattern(vertices.len(), &triangles);
        ChartMesh {
            faces: faces.to_vec(),
            vertices,
            positions,
            triangles,
            col_ptr,
            row_idx,
            edge_slot,
            slot_faces,
            twice_area,
        }
    }

    /// Number of local vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// Local vertices on a boundary edge (one chart face) or a non-manifold
    /// edge (three or more), ascending.
    pub fn boundary_vertices(&self) -> Vec<u32> {
        let mut on = vec![false; self.vertex_count()];
        for col in 0..self.vertex_count() {
            for s in self.col_range(col) {
                let k = self.slot_faces[s];
                if k != 0 && k != 2 {
                    on[col] = true;
                    on[self.row_idx[s] as usize] = true;
                }
            }
        }
        (0..on.len() as u32).filter(|&v| on[v as usize]).collect()
    }

    /// Boundary edges (exactly one chart face) as local vertex pairs, in
    /// slot order.
    pub fn boundary_edges(&self) -> Vec<[u32; 2]> {
        let mut out = Vec::new();
        for col in 0..self.vertex_count() {
            for s in self.col_range(col) {
                if self.slot_faces[s] == 1 {
                    out.push([col as u32, self.row_idx[s]]);
                }
            }
        }
        out
    }

    /// Storage range of column `col`.
    #[inline]
    pub fn col_range(&self, col: usize) -> std::ops::Range<usize> {
        self.col_ptr[col] as usize..self.col_ptr[col + 1] as usize
    }

    /// Edge-connected components: the component of each triangle (numbered
    /// in order of first triangle) and the component count. Triangles that
    /// only share a vertex are not connected, because LSCM with two pins is
    /// singular on such a chart (one side could turn about the shared vertex).
    pub fn components(&self) -> (Vec<u32>, u32) {
        let nt = self.triangles.len();
        let mut parent: Vec<u32> = (0..nt as u32).collect();
        let mut first = vec![u32::MAX; self.row_idx.len()];
        for (t, slots) in self.edge_slot.iter().enumerate() {
            for &s in slots {
                let s = s as usize;
                if first[s] == u32::MAX {
                    first[s] = t as u32;
                } else {
                    union(&mut parent, first[s], t as u32);
                }
            }
        }
        let mut label = vec![u32::MAX; nt];
        let mut count = 0;
        let out = (0..nt as u32)
            .map(|t| {
                let r = find(&mut parent, t) as usize;
                if label[r] == u32::MAX {
                    label[r] = count;
                    count += 1;
                }
                label[r]
            })
            .collect();
        (out, count)
    }

    /// Triangles across each edge of each triangle where exactly two chart
    /// triangles share it, else `u32::MAX`.
    pub fn triangle_neighbours(&self) -> Vec<[u32; 3]> {
        let mut first = vec![u32::MAX; self.row_idx.len()];
        let mut out = vec![[u32::MAX; 3]; self.triangles.len()];
        for (t, slots) in self.edge_slot.iter().enumerate() {
            for (k, &s) in slots.iter().enumerate() {
                let s = s as usize;
                if self.slot_faces[s] != 2 {
                    continue;
                }
                match first[s] {
                    u32::MAX => first[s] = ((t as u32) << 2) | k as u32,
                    code => {
                        let (u, j) = ((code >> 2) as usize, (code & 3) as usize);
                        out[t][k] = u as u32;
                        out[u][j] = t as u32;
                    }
                }
            }
        }
        out
    }
}

/// Local vertex numbering (order of first use) and local triangles.
fn localise(mesh: &Mesh, faces: &[u32]) -> (Vec<u32>, Vec<[u32; 3]>) {
    LOCAL_OF.with(|cell| {
        let mut map = cell.borrow_mut();
        if map.len() < mesh.positions.len() {
            map.resize(mesh.positions.len(), u32::MAX);
        }
        let mut vertices = Vec::new();
        let mut triangles = Vec::with_capacity(faces.len());
        for &f in faces {
            let mut tri = [0u32; 3];
            for (k, &v) in mesh.faces[f as usize].iter().enumerate() {
                let slot = &mut map[v as usize];
                if *slot == u32::MAX {
                    *slot = vertices.len() as u32;
                    vertices.push(v);
                }
                tri[k] = *slot;
            }
            triangles.push(tri);
        }
        for &v in &vertices {
            map[v as usize] = u32::MAX;
        }
        (vertices, triangles)
    })
}

/// Lower-triangular pattern (diagonal first, then neighbours above `v`),
/// the slot of every triangle edge and how many triangles use each slot.
///
/// Every triangle edge is bucketed under its smaller vertex (counting
/// sort); per bucket the distinct larger vertices are collected with a
/// marker array, sorted (a handful of `u32`), and each edge then finds its
/// slot through `slot_of`: no search, no global sort.
fn pattern(n: usize, triangles: &[[u32; 3]]) -> Pattern {
    let mut start = vec![0u32; n + 2];
    for t in triangles {
        for k in 0..3 {
            start[t[k].min(t[(k + 1) % 3]) as usize + 2] += 1;
        }
    }
    for i in 0..n {
        start[i + 2] += start[i + 1];
    }
    // bucket[start[v + 1]..] holds (larger vertex, 3·triangle + k) of v's edges.
    let mut bucket = vec![(0u32, 0u32); 3 * triangles.len()];
    for (ti, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let slot = &mut start[a.min(b) as usize + 1];
            bucket[*slot as usize] = (a.max(b), 3 * ti as u32 + k as u32);
            *slot += 1;
        }
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(n + 3 * triangles.len() / 2 + 8);
    let mut edge_slot = vec![[0u32; 3]; triangles.len()];
    // seen[w] == v: w is already a row of column v; slot_of[w]: its slot.
    let mut seen = vec![u32::MAX; n];
    let mut slot_of = vec![0u32; n];
    col_ptr.push(0);
    for v in 0..n {
        row_idx.push(v as u32);
        let first = row_idx.len();
        let edges = &bucket[start[v] as usize..start[v + 1] as usize];
        for &(w, _) in edges {
            if seen[w as usize] != v as u32 {
                seen[w as usize] = v as u32;
                row_idx.push(w);
            }
        }
        row_idx[first..].sort_unstable();
        for (s, &w) in (first..).zip(&row_idx[first..]) {
            slot_of[w as usize] = s as u32;
        }
        for &(w, code) in edges {
            edge_slot[(code / 3) as usize][(code % 3) as usize] = slot_of[w as usize];
        }
        col_ptr.push(row_idx.len() as u32);
    }
    let mut slot_faces = vec![0u8; row_idx.len()];
    for slots in &edge_slot {
        for &s in slots {
            slot_faces[s as usize] = slot_faces[s as usize].saturating_add(1);
        }
    }
    Pattern {
        col_ptr,
        row_idx,
        edge_slot,
        slot_faces,
    }
}

struct Pattern {
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    edge_slot: Vec<[u32; 3]>,
    slot_faces: Vec<u8>,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

/// Union by smaller root, so labels do not depend on call order details.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Mesh {
        Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            faces: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn square_pattern_and_boundary() {
        let c = ChartMesh::new(&square(), &[0, 1]);
        assert_eq!(c.vertices, vec![0, 1, 2, 3]);
        assert_eq!(c.col_ptr, vec![0, 4, 6, 8, 9]);
        assert_eq!(c.row_idx, vec![0, 1, 2, 3, 1, 2, 2, 3, 3]);
        // Diagonal 0 (0,0) unused, (0,2) is the interior diagonal edge.
        assert_eq!(c.slot_faces, vec![0, 1, 2, 1, 0, 1, 0, 1, 0]);
        assert_eq!(c.boundary_vertices(), vec![0, 1, 2, 3]);
        assert_eq!(c.boundary_edges().len(), 4);
        assert_eq!(c.components(), (vec![0, 0], 1));
        assert_eq!(
            c.triangle_neighbours(),
            vec![[u32::MAX, u32::MAX, 1], [0, u32::MAX, u32::MAX]]
        );
    }

    #[test]
    fn triangles_sharing_only_a_vertex_are_two_components() {
        let mesh = Mesh {
            positions: vec![
                [0.0; 3],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [-1.0, 0.0, 0.0],
                [0.0, -1.0, 0.0],
            ],
            faces: vec![[0, 1, 2], [0, 3, 4]],
        };
        let c = ChartMesh::new(&mesh, &[0, 1]);
        assert_eq!(c.components(), (vec![0, 1], 2));
    }
}
