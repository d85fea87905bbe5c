//! Geodesic distances between faces: Dijkstra over the dual graph.
//!
//! The thesis (3.2.2) measures distance as a number of edges; on irregular
//! meshes such as the bunny scan that makes dense regions look far away. We
//! use the length of the path through face centroids instead: two faces are
//! neighbours across a manifold edge, and the step costs the distance between
//! their centroids. It is a good approximation of the geodesic distance on
//! any triangulation and just as cheap.
//!
//! One [`Geodesic`] is reused for many runs restricted to small face sets
//! (chart splits): it resets only the faces the previous run touched, so a
//! run costs O(faces reached · log), not O(mesh).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use robodraw_mesh::mesh::{norm, sub};
use robodraw_mesh::topology::NONE;

/// Face adjacency and centroids.
pub(crate) struct FaceGraph<'a> {
    /// Face across half-edge `(f, k)` ([`NONE`] at boundaries and
    /// non-manifold edges).
    pub neighbors: &'a [[u32; 3]],
    /// Face centroids.
    pub centroids: &'a [[f64; 3]],
}

impl FaceGraph<'_> {
    /// Step cost between neighbouring faces.
    #[inline]
    pub fn step(&self, f: u32, g: u32) -> f64 {
        norm(sub(self.centroids[f as usize], self.centroids[g as usize]))
    }
}

/// A heap item, ordered so that the smallest distance pops first and ties go
/// to the smaller face index (determinism).
#[derive(Clone, Copy, PartialEq)]
pub(crate) struct Near {
    /// Distance (smaller pops first).
    pub dist: f64,
    /// Face.
    pub face: u32,
}

impl Eq for Near {}

impl Ord for Near {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .dist
            .total_cmp(&self.dist)
            .then(other.face.cmp(&self.face))
    }
}

impl PartialOrd for Near {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Reusable multi-source Dijkstra.
pub(crate) struct Geodesic {
    dist: Vec<f64>,
    source: Vec<u32>,
    touched: Vec<u32>,
    settled: Vec<u32>,
    heap: BinaryHeap<Near>,
}

impl Geodesic {
    /// Workspace for a mesh with `faces` faces.
    pub fn new(faces: usize) -> Geodesic {
        Geodesic {
            dist: vec![f64::INFINITY; faces],
            source: vec![NONE; faces],
            touched: Vec::new(),
            settled: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// Distances from `sources` (face, initial distance), moving only into
    /// faces `allowed` accepts and across edges `cross(f, k)` accepts, up to
    /// `max_dist`. Afterwards [`Geodesic::dist`] and [`Geodesic::source`]
    /// (index into `sources` of the nearest source) are valid for the
    /// settled faces; all other faces read as unreached.
    pub fn run(
        &mut self,
        graph: &FaceGraph,
        sources: &[(u32, f64)],
        max_dist: f64,
        allowed: impl Fn(u32) -> bool,
        cross: impl Fn(u32, usize) -> bool,
    ) {
        for &f in &self.touched {
            self.dist[f as usize] = f64::INFINITY;
            self.source[f as usize] = NONE;
        }
        self.touched.clear();
        self.settled.clear();
        self.heap.clear();
        for (i, &(f, d)) in sources.iter().enumerate() {
            if d < self.dist[f as usize] {
                if self.dist[f as usize].is_infinite() {
                    self.touched.push(f);
                }
                self.dist[f as usize] = d;
                self.source[f as usize] = i as u32;
                self.heap.push(Near { dist: d, face: f });
            }
        }
        while let Some(Near { dist, face }) = self.heap.pop() {
            if dist > self.dist[face as usize] {
                continue;
            }
            self.settled.push(face);
            for k in 0..3 {
                let g = graph.neighbors[face as usize][k];
                if g == NONE || !allowed(g) || !cross(face, k) {
                    continue;
                }
                let nd = dist + graph.step(face, g);
                if nd < self.dist[g as usize] && nd <= max_dist {
                    if self.dist[g as usize].is_infinite() {
                        self.touched.push(g);
                    }
                    self.dist[g as usize] = nd;
                    self.source[g as usize] = self.source[face as usize];
                    self.heap.push(Near { dist: nd, face: g });
                }
            }
        }
    }

    /// Distance of face `f` after the last run (infinite when unreached).
    #[inline]
    pub fn dist(&self, f: u32) -> f64 {
        self.dist[f as usize]
    }

    /// Index of the source nearest to `f` in the last run ([`NONE`] when unreached).
    #[inline]
    pub fn source(&self, f: u32) -> u32 {
        self.source[f as usize]
    }

    /// Faces settled by the last run, in order of distance.
    pub fn settled(&self) -> &[u32] {
        &self.settled
    }

    /// The settled face farthest from the sources (last settled).
    pub fn farthest(&self) -> Option<u32> {
        self.settled.last().copied()
    }
}

/// The two faces of a connected face set that are (approximately) farthest
/// apart, by a double sweep: the farthest face from `start`, then the
/// farthest face from that one.
pub(crate) fn farthest_pair(
    geo: &mut Geodesic,
    graph: &FaceGraph,
    start: u32,
    allowed: impl Fn(u32) -> bool + Copy,
) -> (u32, u32) {
    geo.run(graph, &[(start, 0.0)], f64::INFINITY, allowed, |_, _| true);
    let a = geo.farthest().unwrap_or(start);
    geo.run(graph, &[(a, 0.0)], f64::INFINITY, allowed, |_, _| true);
    let b = geo.farthest().unwrap_or(a);
    (a, b)
}
