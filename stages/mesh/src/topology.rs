//! Edge and vertex adjacency of a triangle mesh, built once by sorting (no
//! hash maps, so the result is the same on every run and thread count).
//!
//! Naming rule: a *half-edge* `(f, k)` is the directed edge of face `f` from
//! corner `k` to corner `(k + 1) % 3`; an *edge* is the undirected pair of
//! vertex indices `[a, b]` with `a < b`. Edges are numbered in lexicographic
//! order of `[a, b]`.

use crate::mesh::Mesh;

/// Marks "no face" / "no edge" in the adjacency tables.
pub const NONE: u32 = u32::MAX;

/// Adjacency tables of a mesh.
#[derive(Clone, Debug)]
pub struct Topology {
    /// Undirected edges `[a, b]`, `a < b`, sorted.
    pub edges: Vec<[u32; 2]>,
    /// `edge_faces[edge_face_offsets[e]..edge_face_offsets[e + 1]]` are the
    /// faces around edge `e`, ascending. One face: boundary; two: manifold;
    /// more: non-manifold.
    pub edge_face_offsets: Vec<u32>,
    /// See [`Topology::edge_face_offsets`].
    pub edge_faces: Vec<u32>,
    /// Edge index of half-edge `(f, k)`.
    pub face_edges: Vec<[u32; 3]>,
    /// Face across half-edge `(f, k)` when exactly two faces share that edge,
    /// else [`NONE`]. Non-manifold edges therefore act as boundaries.
    pub face_neighbors: Vec<[u32; 3]>,
    /// `vertex_faces[vertex_face_offsets[v]..vertex_face_offsets[v + 1]]` are
    /// the faces using vertex `v`, ascending.
    pub vertex_face_offsets: Vec<u32>,
    /// See [`Topology::vertex_face_offsets`].
    pub vertex_faces: Vec<u32>,
}

impl Topology {
    /// Builds the tables for `mesh`. O(F log F).
    pub fn new(mesh: &Mesh) -> Topology {
        let nf = mesh.faces.len();
        // (a, b, face, corner) for every half-edge, sorted by the undirected key.
        let mut half: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(3 * nf);
        for (f, face) in mesh.faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (face[k], face[(k + 1) % 3]);
                half.push((a.min(b), a.max(b), f as u32, k as u8));
            }
        }
        half.sort_unstable();

        let mut edges = Vec::with_capacity(3 * nf / 2 + 1);
        let mut edge_face_offsets = vec![0u32];
        let mut edge_faces = Vec::with_capacity(3 * nf);
        let mut face_edges = vec![[NONE; 3]; nf];
        let mut i = 0;
        while i < half.len() {
            let (a, b) = (half[i].0, half[i].1);
            let e = edges.len() as u32;
            edges.push([a, b]);
            let mut j = i;
            while j < half.len() && half[j].0 == a && half[j].1 == b {
                let (_, _, f, k) = half[j];
                face_edges[f as usize][k as usize] = e;
                // A face can list the same edge twice only if it is degenerate;
                // keep one entry per face.
                if edge_faces.last() != Some(&f) || j == i {
                    edge_faces.push(f);
                }
                j += 1;
            }
            edge_face_offsets.push(edge_faces.len() as u32);
            i = j;
        }

        let mut face_neighbors = vec![[NONE; 3]; nf];
        for f in 0..nf {
            for k in 0..3 {
                let e = face_edges[f][k] as usize;
                let around =
                    &edge_faces[edge_face_offsets[e] as usize..edge_face_offsets[e + 1] as usize];
                if around.len() == 2 {
                    let other = if around[0] == f as u32 {
                        around[1]
                    } else {
                        around[0]
                    };
                    face_neighbors[f][k] = other;
                }
            }
        }

        let (vertex_face_offsets, vertex_faces) = vertex_faces(mesh);
        Topology {
            edges,
            edge_face_offsets,
            edge_faces,
            face_edges,
            face_neighbors,
            vertex_face_offsets,
            vertex_faces,
        }
    }

    /// Faces around edge `e`.
    #[inline]
    pub fn faces_of_edge(&self, e: usize) -> &[u32] {
        &self.edge_faces[self.edge_face_offsets[e] as usize..self.edge_face_offsets[e + 1] as usize]
    }

    /// Faces using vertex `v`.
    #[inline]
    pub fn faces_of_vertex(&self, v: usize) -> &[u32] {
        &self.vertex_faces
            [self.vertex_face_offsets[v] as usize..self.vertex_face_offsets[v + 1] as usize]
    }

    /// Reverses the winding of face `f` in `mesh` (`[a, b, c]` becomes
    /// `[a, c, b]`) and permutes its rows of the per-half-edge tables to match,
    /// so the tables stay valid without a rebuild.
    pub fn flip_face(&mut self, mesh: &mut Mesh, f: usize) {
        let [a, b, c] = mesh.faces[f];
        mesh.faces[f] = [a, c, b];
        // Half-edges a→b, b→c, c→a become a→c, c→b, b→a: old 2, 1, 0.
        let [e0, e1, e2] = self.face_edges[f];
        self.face_edges[f] = [e2, e1, e0];
        let [n0, n1, n2] = self.face_neighbors[f];
        self.face_neighbors[f] = [n2, n1, n0];
    }

    /// Edges shared by more than two faces.
    pub fn non_manifold_edges(&self) -> Vec<u32> {
        (0..self.edges.len())
            .filter(|&e| self.faces_of_edge(e).len() > 2)
            .map(|e| e as u32)
            .collect()
    }

    /// Closed loops of boundary half-edges (edges with exactly one face) of
    /// the faces `in_set` selects, each loop a list of vertices in the
    /// direction of its faces' orientation. An edge between a selected face
    /// and an unselected one counts as boundary, so this also gives chart
    /// boundaries. Loops are ordered by their smallest half-edge, so the
    /// result is deterministic.
    pub fn boundary_loops(&self, mesh: &Mesh, in_set: impl Fn(u32) -> bool) -> Vec<Vec<u32>> {
        // Boundary half-edges (from, to), then chain them.
        let mut out: Vec<(u32, u32)> = Vec::new();
        for (f, face) in mesh.faces.iter().enumerate() {
            if !in_set(f as u32) {
                continue;
            }
            for k in 0..3 {
                let e = self.face_edges[f][k] as usize;
                let inside = self.faces_of_edge(e).iter().filter(|&&g| in_set(g)).count();
                if inside == 1 {
                    out.push((face[k], face[(k + 1) % 3]));
                }
            }
        }
        out.sort_unstable();
        let mut used = vec![false; out.len()];
        let mut loops = Vec::new();
        for start in 0..out.len() {
            if used[start] {
                continue;
            }
            let mut lp = Vec::new();
            let mut cur = start;
            loop {
                used[cur] = true;
                lp.push(out[cur].0);
                let to = out[cur].1;
                // Next unused half-edge leaving `to` (several at a pinched vertex).
                let lo = out.partition_point(|h| h.0 < to);
                match (lo..out.len())
                    .take_while(|&i| out[i].0 == to)
                    .find(|&i| !used[i])
                {
                    Some(next) => cur = next,
                    None => break,
                }
            }
            loops.push(lp);
        }
        loops
    }
}

/// CSR list of the faces around each vertex.
fn vertex_faces(mesh: &Mesh) -> (Vec<u32>, Vec<u32>) {
    let nv = mesh.positions.len();
    let mut count = vec![0u32; nv + 1];
    for face in &mesh.faces {
        for &v in face {
            count[v as usize + 1] += 1;
        }
    }
    for i in 0..nv {
        count[i + 1] += count[i];
    }
    let offsets = count.clone();
    let mut fill = count;
    let mut faces = vec![0u32; offsets[nv] as usize];
    for (f, face) in mesh.faces.iter().enumerate() {
        for &v in face {
            let slot = &mut fill[v as usize];
            faces[*slot as usize] = f as u32;
            *slot += 1;
        }
    }
    (offsets, faces)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles forming a unit square.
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
    fn square_has_five_edges_and_one_boundary_loop() {
        let m = square();
        let t = Topology::new(&m);
        assert_eq!(t.edges, vec![[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]);
        assert_eq!(t.face_neighbors[0], [NONE, NONE, 1]);
        assert_eq!(t.face_neighbors[1], [0, NONE, NONE]);
        let loops = t.boundary_loops(&m, |_| true);
        assert_eq!(loops, vec![vec![0, 1, 2, 3]]);
        assert_eq!(t.faces_of_vertex(0), &[0, 1]);
        assert_eq!(t.faces_of_vertex(1), &[0]);
    }

    #[test]
    fn subset_boundary_follows_the_selected_face() {
        let m = square();
        let t = Topology::new(&m);
        assert_eq!(t.boundary_loops(&m, |f| f == 1), vec![vec![0, 2, 3]]);
    }

    #[test]
    fn flipping_a_face_keeps_the_tables_valid() {
        let mut m = square();
        let mut t = Topology::new(&m);
        t.flip_face(&mut m, 1);
        assert_eq!(m.faces[1], [0, 3, 2]);
        let rebuilt = Topology::new(&m);
        assert_eq!(t.face_edges, rebuilt.face_edges);
        assert_eq!(t.face_neighbors, rebuilt.face_neighbors);
    }

    #[test]
    fn three_faces_on_one_edge_are_non_manifold() {
        let mut m = square();
        m.positions.push([0.5, 0.5, 1.0]);
        m.faces.push([0, 2, 4]);
        let t = Topology::new(&m);
        assert_eq!(t.non_manifold_edges(), vec![1]);
        assert_eq!(t.face_neighbors[0][2], NONE);
    }
}
