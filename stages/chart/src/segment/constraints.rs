//! Chart invariants, enforced by splitting.
//!
//! Every chart that leaves `segment` is
//! - **connected** across manifold edges;
//! - **manifold**: no edge has more than two of its faces in one chart
//!   (non-manifold edges become chart boundaries);
//! - **open**: it has a boundary, so LSCM can pin two boundary vertices
//!   (closed charts collapse, notes/mesh.md §3);
//! - **capped**: at most `max_chart_faces` faces, and no more than
//!   [`CAP_AREA_SLACK`] of its area has a normal deviating from the chart's
//!   area-weighted mean normal by more than `max_normal_deviation_deg`. The cap is what keeps the LSCM angle
//!   distortion of a chart low; the anchor chart is exempt, because its
//!   footprint must stay in one piece (`map` reports when it flattens badly).
//!
//! A chart that breaks a rule is cut into two by a geodesic Voronoi split
//! between two seed faces chosen for that rule, and both halves are checked
//! again. Each split makes both parts strictly smaller, so this ends.

use robodraw_mesh::mesh::dot;
use robodraw_mesh::topology::NONE;

use super::geodesic::{Geodesic, farthest_pair};
use super::{CAP_AREA_SLACK, Context};

/// A chart being checked, and whether it is exempt from the caps.
struct Work {
    faces: Vec<u32>,
    exempt: bool,
}

/// What to do with a chart.
enum Verdict {
    Keep,
    Components(Vec<Vec<u32>>),
    Split(u32, u32),
}

/// Checks every chart of `labels` and splits the ones that break a rule.
/// `exempt_face` is a face whose chart is exempt from the caps (the anchor
/// face). Returns the charts as face lists, ordered by their smallest face.
pub(crate) fn enforce(
    ctx: &Context,
    labels: &[u32],
    exempt_face: Option<u32>,
    geo: &mut Geodesic,
) -> Vec<Vec<u32>> {
    let mut by_label: Vec<(u32, u32)> = labels
        .iter()
        .enumerate()
        .map(|(f, &l)| (l, f as u32))
        .collect();
    by_label.sort_unstable();
    let mut stack: Vec<Work> = Vec::new();
    for group in by_label.chunk_by(|a, b| a.0 == b.0) {
        let faces: Vec<u32> = group.iter().map(|&(_, f)| f).collect();
        let exempt = exempt_face.is_some_and(|a| faces.binary_search(&a).is_ok());
        stack.push(Work { faces, exempt });
    }
    stack.reverse();
    let mut checker = Checker {
        ctx,
        mark: vec![NONE; ctx.mesh.faces.len()],
        stamp: 0,
    };
    let mut done = Vec::new();
    while let Some(w) = stack.pop() {
        match checker.verdict(&w, geo) {
            Verdict::Keep => done.push(w.faces),
            Verdict::Components(parts) => {
                for faces in parts.into_iter().rev() {
                    let exempt =
                        w.exempt && exempt_face.is_some_and(|a| faces.binary_search(&a).is_ok());
                    stack.push(Work { faces, exempt });
                }
            }
            Verdict::Split(a, b) => {
                let parts = checker.voronoi_split(&w.faces, a, b, geo);
                for faces in parts.into_iter().rev() {
                    let exempt =
                        w.exempt && exempt_face.is_some_and(|x| faces.binary_search(&x).is_ok());
                    stack.push(Work { faces, exempt });
                }
            }
        }
    }
    done.sort_by_key(|faces| faces[0]);
    done
}

/// Charts smaller than `min_faces` (slivers the caps left between charts,
/// fragments the footprint merge cut off) join the neighbour they share the
/// most edges with, if the union passes every rule above (see
/// `Checker::may_absorb` for the cap).
/// Smallest first, ties by position; returns the charts ordered by their
/// smallest face, as [`enforce`] does.
pub(crate) fn absorb_small(
    ctx: &Context,
    charts: Vec<Vec<u32>>,
    min_faces: usize,
) -> Vec<Vec<u32>> {
    let mut label = vec![NONE; ctx.mesh.faces.len()];
    for (c, faces) in charts.iter().enumerate() {
        for &f in faces {
            label[f as usize] = c as u32;
        }
    }
    let mut order: Vec<usize> = (0..charts.len())
        .filter(|&c| charts[c].len() < min_faces)
        .collect();
    order.sort_by_key(|&c| (charts[c].len(), c));
    let mut members = charts;
    let mut checker = Checker {
        ctx,
        mark: vec![NONE; ctx.mesh.faces.len()],
        stamp: 0,
    };
    for c in order {
        if members[c].len() >= min_faces {
            continue; // grew by absorbing a smaller one
        }
        for d in ctx.neighbours_by_shared_edges(&label, &members[c], c as u32) {
            let mut union: Vec<u32> = members[d as usize]
                .iter()
                .chain(&members[c])
                .copied()
                .collect();
            union.sort_unstable();
            if checker.may_absorb(&union, &members[d as usize]) {
                for &f in &members[c] {
                    label[f as usize] = d;
                }
                members[c].clear();
                members[d as usize] = union;
                break;
            }
        }
    }
    members.retain(|faces| !faces.is_empty());
    members.sort_by_key(|faces| faces[0]);
    members
}

struct Checker<'c, 'a> {
    ctx: &'c Context<'a>,
    /// `mark[f] == stamp` while `f` belongs to the chart being checked.
    mark: Vec<u32>,
    stamp: u32,
}

impl Checker<'_, '_> {
    fn select(&mut self, faces: &[u32]) {
        self.stamp += 1;
        for &f in faces {
            self.mark[f as usize] = self.stamp;
        }
    }

    fn inside(&self, f: u32) -> bool {
        self.mark[f as usize] == self.stamp
    }

    fn verdict(&mut self, w: &Work, geo: &mut Geodesic) -> Verdict {
        self.select(&w.faces);
        let parts = self.components(&w.faces);
        if parts.len() > 1 {
            return Verdict::Components(parts);
        }
        self.select(&w.faces);
        if let Some((a, b)) = self.non_manifold_pair(&w.faces) {
            return Verdict::Split(a, b);
        }
        if !self.has_boundary(&w.faces) {
            let (a, b) = farthest_pair(geo, &self.ctx.graph, w.faces[0], |g| self.inside(g));
            return Verdict::Split(a, b);
        }
        if w.exempt {
            return Verdict::Keep;
        }
        if w.faces.len() > self.ctx.max_faces {
            let (a, b) = farthest_pair(geo, &self.ctx.graph, w.faces[0], |g| self.inside(g));
            return Verdict::Split(a, b);
        }
        match self.normal_extremes(&w.faces) {
            Some((a, b)) => Verdict::Split(a, b),
            None => Verdict::Keep,
        }
    }

    /// Whether `target` may take in a smaller neighbour, giving `union`
    /// (connected, as two charts sharing an edge are): the union breaks
    /// none of the rules of [`enforce`]. For the anchor chart, exempt from
    /// the cap, the union's off-cap area fraction may be as large as the
    /// anchor chart's own already is, so it takes the slivers the footprint
    /// merge cut off but nothing that makes it fold more easily.
    ///
    /// A sliver whose faces are off-cap for every neighbour stays a chart:
    /// the splits leave most charts close to the cap, and letting slivers
    /// bring their own off-cap area (tried: 109 instead of 163 charts on
    /// the bunny) breaks the cap by up to a third on small meshes.
    fn may_absorb(&mut self, union: &[u32], target: &[u32]) -> bool {
        let ctx = self.ctx;
        let off = |faces: &[u32]| ctx.off_cap_fraction(faces, ctx.mean_normal(faces));
        self.select(union);
        union.len() <= ctx.max_faces
            && self.non_manifold_pair(union).is_none()
            && self.has_boundary(union)
            && off(union) <= off(target).max(CAP_AREA_SLACK)
    }

    /// Connected components (across manifold edges) of the selected faces,
    /// each sorted. Faces in the first list of the result contain `faces[0]`.
    fn components(&mut self, faces: &[u32]) -> Vec<Vec<u32>> {
        let mut parts = Vec::new();
        let mut stack = Vec::new();
        for &s in faces {
            if !self.inside(s) {
                continue;
            }
            let mut part = Vec::new();
            self.mark[s as usize] = NONE;
            stack.push(s);
            while let Some(f) = stack.pop() {
                part.push(f);
                for &g in &self.ctx.topo.face_neighbors[f as usize] {
                    if g != NONE && self.inside(g) {
                        self.mark[g as usize] = NONE;
                        stack.push(g);
                    }
                }
            }
            part.sort_unstable();
            parts.push(part);
        }
        parts
    }

    /// Two chart faces on one non-manifold edge, if there are any.
    fn non_manifold_pair(&self, faces: &[u32]) -> Option<(u32, u32)> {
        for &f in faces {
            for &e in &self.ctx.topo.face_edges[f as usize] {
                let around = self.ctx.topo.faces_of_edge(e as usize);
                if around.len() > 2 {
                    let mut inside = around.iter().copied().filter(|&g| self.inside(g));
                    if let (Some(a), Some(b)) = (inside.next(), inside.next()) {
                        return Some((a, b));
                    }
                }
            }
        }
        None
    }

    /// Whether some edge of the chart has exactly one chart face.
    fn has_boundary(&self, faces: &[u32]) -> bool {
        faces.iter().any(|&f| {
            self.ctx.topo.face_edges[f as usize].iter().any(|&e| {
                self.ctx
                    .topo
                    .faces_of_edge(e as usize)
                    .iter()
                    .filter(|&&g| self.inside(g))
                    .count()
                    == 1
            })
        })
    }

    /// When the normal cap is broken: the face deviating most from the mean
    /// normal and the face deviating most from that one.
    fn normal_extremes(&self, faces: &[u32]) -> Option<(u32, u32)> {
        let n = self.ctx.normals;
        let mean = self.ctx.mean_normal(faces);
        if self.ctx.off_cap_fraction(faces, mean) <= CAP_AREA_SLACK {
            return None;
        }
        let most_off = |axis: [f64; 3]| {
            faces
                .iter()
                .copied()
                .min_by(|&a, &b| {
                    dot(n[a as usize], axis)
                        .total_cmp(&dot(n[b as usize], axis))
                        .then(a.cmp(&b))
                })
                .expect("a chart has faces")
        };
        let a = most_off(mean);
        let b = most_off(n[a as usize]);
        if a == b {
            return None;
        }
        Some((a, b))
    }

    /// Splits the selected chart into the faces nearer to `a` and those
    /// nearer to `b` (geodesically, inside the chart).
    fn voronoi_split(&self, faces: &[u32], a: u32, b: u32, geo: &mut Geodesic) -> Vec<Vec<u32>> {
        geo.run(
            &self.ctx.graph,
            &[(a, 0.0), (b, 0.0)],
            f64::INFINITY,
            |g| self.inside(g),
            |_, _| true,
        );
        let (mut pa, mut pb) = (Vec::new(), Vec::new());
        for &f in faces {
            if geo.source(f) == 1 {
                pb.push(f)
            } else {
                pa.push(f)
            }
        }
        vec![pa, pb]
    }
}
