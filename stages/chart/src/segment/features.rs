//! Feature detection (thesis 3.2.1; Lévy et al. 2002, §3.1).
//!
//! Every manifold edge gets the sharpness of the second-order difference
//! operator (3.21), the angle between its two face normals. Edges sharper
//! than `feature_angle_deg` start feature curves, sharpest first. A curve is
//! grown from both ends of its start edge: at the current end vertex a
//! depth-first search looks at every string of up to `search_depth` edges
//! that never turns back by 90° or more, and the string with the largest
//! total sharpness wins; its first edge, which must itself be sharper than
//! τ (else a string could cut a corner through a flat edge), extends the
//! curve. Growth stops when
//! the best string is not sharp enough (its mean sharpness below τ =
//! `continuation_ratio · feature_angle`; Lévy compares the total with
//! `max_string_length · τ`, which also cuts the last edges before a curve's
//! end or the mesh boundary, where strings are short), when it reaches another feature
//! (a junction), or when the curve closes. Curves shorter than the minimum
//! length are discarded: on a scan such as the bunny they are noise. Edges
//! touching an accepted curve do not start new curves, so one crease gives one
//! curve, not several parallel ones.
//!
//! Boundary and non-manifold edges have no sharpness here: they are chart
//! boundaries anyway.

use robodraw_mesh::mesh::{dot, norm, sub};
use robodraw_mesh::{Mesh, Topology};

/// Parameters of feature growing, in internal units (radians, metres).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FeatureParams {
    /// Sharpness (rad) above which an edge starts a feature curve.
    pub angle: f64,
    /// Mean sharpness (rad) a continuation string must have.
    pub tau: f64,
    /// Longest continuation string, edges.
    pub depth: usize,
    /// Shortest curve kept, metres.
    pub min_length: f64,
}

/// Sharpness (3.21) of every edge, radians; −1 for boundary and
/// non-manifold edges, which never become features.
pub(crate) fn sharpness(topo: &Topology, normals: &[[f64; 3]]) -> Vec<f64> {
    (0..topo.edges.len())
        .map(|e| match *topo.faces_of_edge(e) {
            [f, g] => dot(normals[f as usize], normals[g as usize])
                .clamp(-1.0, 1.0)
                .acos(),
            _ => -1.0,
        })
        .collect()
}

/// Edges around each vertex, CSR.
struct VertexEdges {
    offsets: Vec<u32>,
    edges: Vec<u32>,
}

impl VertexEdges {
    fn new(nv: usize, edges: &[[u32; 2]]) -> VertexEdges {
        let mut offsets = vec![0u32; nv + 1];
        for &[a, b] in edges {
            offsets[a as usize + 1] += 1;
            offsets[b as usize + 1] += 1;
        }
        for i in 0..nv {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut out = vec![0u32; offsets[nv] as usize];
        for (e, &[a, b]) in edges.iter().enumerate() {
            for v in [a, b] {
                out[fill[v as usize] as usize] = e as u32;
                fill[v as usize] += 1;
            }
        }
        VertexEdges {
            offsets,
            edges: out,
        }
    }

    fn around(&self, v: u32) -> &[u32] {
        &self.edges[self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize]
    }
}

/// State of the feature detector.
struct Detector<'a> {
    mesh: &'a Mesh,
    edges: &'a [[u32; 2]],
    sharp: &'a [f64],
    around: VertexEdges,
    params: FeatureParams,
    feature: Vec<bool>,
    feature_vertex: Vec<bool>,
    /// Stamp of the curve a vertex belongs to while that curve grows.
    curve_stamp: Vec<u32>,
    stamp: u32,
}

/// The best continuation string found by the depth-first search.
#[derive(Clone, Copy)]
struct Best {
    first: u32,
    /// Total sharpness of the string.
    score: f64,
    /// Its number of edges.
    len: usize,
}

/// Feature edges of the mesh (true per edge of `topo.edges`).
pub(crate) fn detect(
    mesh: &Mesh,
    topo: &Topology,
    sharp: &[f64],
    params: FeatureParams,
) -> Vec<bool> {
    let mut order: Vec<u32> = (0..sharp.len() as u32)
        .filter(|&e| sharp[e as usize] > params.angle)
        .collect();
    order.sort_unstable_by(|&a, &b| {
        sharp[b as usize]
            .total_cmp(&sharp[a as usize])
            .then(a.cmp(&b))
    });
    let nv = mesh.positions.len();
    let mut d = Detector {
        mesh,
        edges: &topo.edges,
        sharp,
        around: VertexEdges::new(nv, &topo.edges),
        params,
        feature: vec![false; sharp.len()],
        feature_vertex: vec![false; nv],
        curve_stamp: vec![0; nv],
        stamp: 0,
    };
    let mut tried = vec![false; sharp.len()];
    for e in order {
        let [a, b] = d.edges[e as usize];
        if tried[e as usize] || d.feature_vertex[a as usize] || d.feature_vertex[b as usize] {
            continue;
        }
        let curve = d.grow(e);
        for &c in &curve {
            tried[c as usize] = true;
        }
        if d.length(&curve) >= params.min_length {
            for &c in &curve {
                d.feature[c as usize] = true;
                let [a, b] = d.edges[c as usize];
                d.feature_vertex[a as usize] = true;
                d.feature_vertex[b as usize] = true;
            }
        }
    }
    d.feature
}

impl Detector<'_> {
    fn pos(&self, v: u32) -> [f64; 3] {
        self.mesh.positions[v as usize]
    }

    fn other(&self, e: u32, v: u32) -> u32 {
        let [a, b] = self.edges[e as usize];
        if a == v { b } else { a }
    }

    fn length(&self, curve: &[u32]) -> f64 {
        curve
            .iter()
            .map(|&e| {
                let [a, b] = self.edges[e as usize];
                norm(sub(self.pos(b), self.pos(a)))
            })
            .sum()
    }

    /// Grows the curve through `start` in both directions.
    fn grow(&mut self, start: u32) -> Vec<u32> {
        self.stamp += 1;
        let [a, b] = self.edges[start as usize];
        self.curve_stamp[a as usize] = self.stamp;
        self.curve_stamp[b as usize] = self.stamp;
        let mut curve = vec![start];
        // ends[0] grows forward from b, ends[1] backward from a.
        let mut ends = [(b, a), (a, b)];
        for side in 0..2 {
            let (mut v, mut prev) = ends[side];
            let far_end = ends[1 - side].0;
            loop {
                if self.feature_vertex[v as usize] {
                    break; // reached another feature: a junction
                }
                let dir = sub(self.pos(v), self.pos(prev));
                let Some(best) = self.best_string(v, dir, far_end) else {
                    break;
                };
                if best.score < best.len as f64 * self.params.tau {
                    break;
                }
                curve.push(best.first);
                let w = self.other(best.first, v);
                if w == far_end {
                    return curve; // the curve closed
                }
                self.curve_stamp[w as usize] = self.stamp;
                prev = v;
                v = w;
            }
            ends[side] = (v, prev);
        }
        curve
    }

    /// The sharpest string of at most `depth` edges leaving `v` without
    /// turning back; `far_end` (the curve's other end) may end a string.
    fn best_string(&self, v: u32, dir: [f64; 3], far_end: u32) -> Option<Best> {
        let mut best: Option<Best> = None;
        for &e in self.around.around(v) {
            let Some(score) = self.step_score(e, v, dir, far_end) else {
                continue;
            };
            if score < self.params.tau {
                continue; // the edge added must itself be sharp, not a shortcut
            }
            let w = self.other(e, v);
            let (rest, len) = if w == far_end {
                (0.0, 0)
            } else {
                self.search(
                    w,
                    sub(self.pos(w), self.pos(v)),
                    far_end,
                    self.params.depth - 1,
                    v,
                )
            };
            let total = score + rest;
            // Ties go to the shorter string: flat edges add nothing.
            if best.is_none_or(|b| total > b.score || (total == b.score && len + 1 < b.len)) {
                best = Some(Best {
                    first: e,
                    score: total,
                    len: len + 1,
                });
            }
        }
        best
    }

    /// Sharpness of edge `e` as a step from `v` along `dir`, or `None` when
    /// the step is not allowed (no sharpness, already used, turns back, or
    /// revisits the growing curve).
    fn step_score(&self, e: u32, v: u32, dir: [f64; 3], far_end: u32) -> Option<f64> {
        let s = self.sharp[e as usize];
        if s < 0.0 || self.feature[e as usize] {
            return None;
        }
        let w = self.other(e, v);
        if self.curve_stamp[w as usize] == self.stamp && w != far_end {
            return None;
        }
        if dot(sub(self.pos(w), self.pos(v)), dir) <= 0.0 {
            return None;
        }
        Some(s)
    }

    /// Best total sharpness of a string of at most `depth` edges from `v`,
    /// and the number of edges of that string.
    fn search(
        &self,
        v: u32,
        dir: [f64; 3],
        far_end: u32,
        depth: usize,
        came_from: u32,
    ) -> (f64, usize) {
        if depth == 0 {
            return (0.0, 0);
        }
        let mut best = (0.0f64, 0usize);
        for &e in self.around.around(v) {
            let w = self.other(e, v);
            if w == came_from {
                continue;
            }
            let Some(score) = self.step_score(e, v, dir, far_end) else {
                continue;
            };
            let (rest, len) = if w == far_end {
                (0.0, 0)
            } else {
                self.search(w, sub(self.pos(w), self.pos(v)), far_end, depth - 1, v)
            };
            if score + rest > best.0 || (score + rest == best.0 && len + 1 < best.1) {
                best = (score + rest, len + 1);
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segment::testmesh;

    fn params(angle_deg: f64, min_length: f64) -> FeatureParams {
        let angle = angle_deg.to_radians();
        FeatureParams {
            angle,
            tau: 0.5 * angle,
            depth: 5,
            min_length,
        }
    }

    fn detect_on(mesh: &Mesh, p: FeatureParams) -> (Topology, Vec<bool>) {
        let topo = Topology::new(mesh);
        let normals: Vec<_> = (0..mesh.faces.len()).map(|f| mesh.face_normal(f)).collect();
        let sharp = sharpness(&topo, &normals);
        let feat = detect(mesh, &topo, &sharp, p);
        (topo, feat)
    }

    #[test]
    fn sharpness_of_a_right_angle_fold_is_ninety_degrees() {
        let m = testmesh::folded_sheet(4, 4, 90f64.to_radians());
        let topo = Topology::new(&m);
        let normals: Vec<_> = (0..m.faces.len()).map(|f| m.face_normal(f)).collect();
        let sharp = sharpness(&topo, &normals);
        let max = sharp.iter().cloned().fold(f64::MIN, f64::max);
        assert!((max - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn a_fold_is_one_feature_curve_along_the_crease() {
        let m = testmesh::folded_sheet(8, 6, 60f64.to_radians());
        let (topo, feat) = detect_on(&m, params(30.0, 0.1));
        let feature_edges: Vec<_> = (0..feat.len()).filter(|&e| feat[e]).collect();
        // The crease runs along x = 0 over the full height: 6 edges.
        assert_eq!(feature_edges.len(), 6, "{feature_edges:?}");
        for e in feature_edges {
            let [a, b] = topo.edges[e];
            assert!(
                m.positions[a as usize][0].abs() < 1e-12
                    && m.positions[b as usize][0].abs() < 1e-12
            );
        }
    }

    #[test]
    fn short_isolated_creases_are_filtered() {
        // A cube's edges are 90° creases of length 1: kept with a 0.5 minimum,
        // filtered with a minimum longer than the whole edge network.
        let m = testmesh::cube(3);
        let (_, kept) = detect_on(&m, params(40.0, 0.5));
        assert_eq!(kept.iter().filter(|&&f| f).count(), 12 * 3);
        let (_, none) = detect_on(&m, params(40.0, 100.0));
        assert_eq!(none.iter().filter(|&&f| f).count(), 0);
    }

    #[test]
    fn smooth_surfaces_have_no_features() {
        let m = testmesh::sphere(24, 12);
        let (_, feat) = detect_on(&m, params(40.0, 0.01));
        assert!(feat.iter().all(|&f| !f));
    }
}
