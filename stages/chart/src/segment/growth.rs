//! Chart construction (thesis 3.2.2; Lévy et al. 2002, §3.2).
//!
//! 1. *Distance to features* per face: the distance from its centroid to
//!    the nearest feature edge, mesh boundary edge or non-manifold edge (all
//!    of them chart boundaries), "nearest" along the surface (the nearest
//!    edge is propagated over the face graph; see [`nearest_site_distance`]).
//!    The thesis counts edges; a metric distance does not depend on how
//!    finely a region is triangulated. A connected
//!    component that has none of them (a closed feature-less surface) is
//!    seeded with its two mutually farthest faces instead, and its "height"
//!    is minus the distance from those two seeds, so that the same growth
//!    cuts it along the bisector.
//! 2. *Seeds* at the local maxima of that distance (over the faces sharing a
//!    vertex). Plateau rule: faces are
//!    taken in order of decreasing distance, and a seed suppresses every face
//!    within `merge_distance_ratio ·` its own distance — two seeds that close
//!    would be merged by step 3 anyway, so this only avoids thousands of
//!    seeds on ridges and flat areas.
//! 3. *Growth*: one heap for all charts, keyed by the distance-to-features of
//!    the face to be added, largest first, so charts grow from their seeds
//!    downhill and meet at the features. A face joins the chart that reaches
//!    it first unless its normal deviates from the chart's mean normal by more
//!    than `max_normal_deviation_deg` (the chart size cap, which keeps the
//!    LSCM distortion low). When two charts meet, they merge if they meet
//!    within `merge_distance_ratio ·` the lower seed's height of that height,
//!    and the merged chart still respects the normal and face-count caps.
//!    This is Lévy's ε rule ("charts that meet at a small distance from
//!    their seeds") with two changes: it is relative, so it needs no unit,
//!    and it asks only the *lower* seed to be close — its topographic
//!    prominence is then small, so it is a ripple of the distance field (the
//!    medial axis of a plain rectangle has such ripples), while two real
//!    maxima separated by a deep saddle stay apart. Requiring both seeds to
//!    be close, as the paper does, leaves a chart at every ripple.
//!    Feature edges are never crossed. Faces that no chart took (refused by
//!    the cap, or in a region no seed reached) seed new charts, highest first.

use std::cmp::Ordering;
use std::collections::{BTreeSet, BinaryHeap};

use robodraw_mesh::mesh::{dot, norm, normalize, sub};
use robodraw_mesh::topology::NONE;

use super::geodesic::{Geodesic, Near, farthest_pair};
use super::{CAP_AREA_SLACK, Context, add_scaled};

/// Distance-to-features per face ("height") and the forced seed pairs of
/// components without any feature or boundary.
pub(crate) struct Heights {
    /// Per face: distance to features (≥ 0), or minus the distance from the
    /// forced seeds in a feature-less component (≤ 0).
    pub height: Vec<f64>,
    /// Seeds of feature-less components (two per component, never merged).
    pub forced_seeds: Vec<u32>,
}

/// Step 1: distance to features.
pub(crate) fn heights(ctx: &Context, geo: &mut Geodesic) -> Heights {
    let nf = ctx.mesh.faces.len();
    let mut sites: Vec<[[f64; 3]; 2]> = Vec::new();
    let mut sources: Vec<(u32, u32)> = Vec::new();
    for f in 0..nf {
        for k in 0..3 {
            let e = ctx.topo.face_edges[f][k] as usize;
            if ctx.feature[e] || ctx.topo.faces_of_edge(e).len() != 2 {
                let [a, b] = ctx.topo.edges[e];
                sources.push((f as u32, sites.len() as u32));
                sites.push([
                    ctx.mesh.positions[a as usize],
                    ctx.mesh.positions[b as usize],
                ]);
            }
        }
    }
    let mut height = nearest_site_distance(ctx, &sites, &sources);
    let mut forced_seeds = Vec::new();
    for f in 0..nf as u32 {
        if height[f as usize].is_finite() {
            continue;
        }
        // A component without features or boundary: cut it between its two
        // farthest faces (3.2.2, "in case no feature is detected").
        let free = |g: u32| height[g as usize].is_infinite();
        let (a, b) = farthest_pair(geo, &ctx.graph, f, free);
        geo.run(
            &ctx.graph,
            &[(a, 0.0), (b, 0.0)],
            f64::INFINITY,
            free,
            |_, _| true,
        );
        for &g in geo.settled() {
            height[g as usize] = -geo.dist(g);
        }
        forced_seeds.extend([a, b]);
        if a == b {
            forced_seeds.pop();
        }
    }
    Heights {
        height,
        forced_seeds,
    }
}

/// Distance from every face centroid to its nearest site (a feature or
/// boundary edge segment), found by propagating the nearest site over the
/// face graph (vector propagation, as in Danielsson's distance transform).
/// Summing centroid-to-centroid steps instead, as a plain Dijkstra does,
/// overestimates distances by up to 25 % along grid diagonals and leaves
/// spurious local maxima there, each of which would seed a chart.
fn nearest_site_distance(
    ctx: &Context,
    sites: &[[[f64; 3]; 2]],
    sources: &[(u32, u32)],
) -> Vec<f64> {
    let nf = ctx.mesh.faces.len();
    let mut dist = vec![f64::INFINITY; nf];
    let mut site = vec![NONE; nf];
    let mut heap = BinaryHeap::new();
    let d =
        |f: u32, s: u32| point_segment_distance(ctx.graph.centroids[f as usize], sites[s as usize]);
    for &(f, s) in sources {
        let v = d(f, s);
        if v < dist[f as usize] {
            dist[f as usize] = v;
            site[f as usize] = s;
            heap.push(Near { dist: v, face: f });
        }
    }
    while let Some(Near { dist: v, face }) = heap.pop() {
        if v > dist[face as usize] {
            continue;
        }
        let s = site[face as usize];
        for &g in &ctx.topo.face_neighbors[face as usize] {
            if g == NONE {
                continue;
            }
            let w = d(g, s);
            if w < dist[g as usize] {
                dist[g as usize] = w;
                site[g as usize] = s;
                heap.push(Near { dist: w, face: g });
            }
        }
    }
    dist
}

/// Distance from `p` to the segment `s`.
fn point_segment_distance(p: [f64; 3], s: [[f64; 3]; 2]) -> f64 {
    let ab = sub(s[1], s[0]);
    let ap = sub(p, s[0]);
    let t = (dot(ap, ab) / dot(ab, ab).max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
    norm(sub(ap, [ab[0] * t, ab[1] * t, ab[2] * t]))
}

/// `(height, index)` order: larger height first, then smaller index.
#[inline]
fn higher(height: &[f64], f: u32, g: u32) -> bool {
    match height[f as usize].total_cmp(&height[g as usize]) {
        Ordering::Greater => true,
        Ordering::Less => false,
        Ordering::Equal => f < g,
    }
}

/// Step 2: seeds at local maxima of the distance to features.
pub(crate) fn seeds(ctx: &Context, h: &Heights, geo: &mut Geodesic) -> Vec<u32> {
    let nf = ctx.mesh.faces.len() as u32;
    let mut order: Vec<u32> = (0..nf).filter(|&f| h.height[f as usize] >= 0.0).collect();
    order.sort_unstable_by(|&a, &b| {
        h.height[b as usize]
            .total_cmp(&h.height[a as usize])
            .then(a.cmp(&b))
    });
    let mut suppressed = vec![false; nf as usize];
    let mut seeds = h.forced_seeds.clone();
    for f in order {
        if suppressed[f as usize] {
            continue;
        }
        // Over all faces sharing a vertex: across edges only, the faces in
        // the corners of a grid would be maxima of their own.
        let local_max = ctx.mesh.faces[f as usize]
            .iter()
            .flat_map(|&v| ctx.topo.faces_of_vertex(v as usize))
            .all(|&g| g == f || higher(&h.height, f, g));
        if !local_max {
            continue;
        }
        seeds.push(f);
        let radius = ctx.merge_ratio * h.height[f as usize];
        geo.run(&ctx.graph, &[(f, 0.0)], radius, |_| true, |_, _| true);
        for &g in geo.settled() {
            suppressed[g as usize] = true;
        }
    }
    seeds
}

/// A growth front entry: chart `chart` proposes to take `face`, reached
/// from its face `from`.
#[derive(Clone, Copy, PartialEq)]
struct Front {
    key: f64,
    face: u32,
    chart: u32,
    from: u32,
}

impl Eq for Front {}

impl Ord for Front {
    fn cmp(&self, o: &Self) -> Ordering {
        self.key
            .total_cmp(&o.key)
            .then(o.face.cmp(&self.face))
            .then(o.chart.cmp(&self.chart))
            .then(o.from.cmp(&self.from))
    }
}

impl PartialOrd for Front {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// The charts while they grow (a union–find over chart ids).
struct Grower<'c, 'a> {
    ctx: &'c Context<'a>,
    height: &'c [f64],
    chart_of: Vec<u32>,
    parent: Vec<u32>,
    members: Vec<Vec<u32>>,
    normal_sum: Vec<[f64; 3]>,
    seed_height: Vec<f64>,
    no_merge: Vec<bool>,
    refused: BTreeSet<(u32, u32)>,
    heap: BinaryHeap<Front>,
}

/// Step 3: multi-source growth from `seeds`. Returns the chart label of
/// every face (labels are not compact).
pub(crate) fn grow(ctx: &Context, h: &Heights, seeds: &[u32]) -> Vec<u32> {
    let nf = ctx.mesh.faces.len();
    let mut g = Grower {
        ctx,
        height: &h.height,
        chart_of: vec![NONE; nf],
        parent: Vec::new(),
        members: Vec::new(),
        normal_sum: Vec::new(),
        seed_height: Vec::new(),
        no_merge: Vec::new(),
        refused: BTreeSet::new(),
        heap: BinaryHeap::new(),
    };
    let forced: BTreeSet<u32> = h.forced_seeds.iter().copied().collect();
    for &s in seeds {
        if g.chart_of[s as usize] == NONE {
            g.new_chart(s, forced.contains(&s));
        }
    }
    g.drain();
    // Faces no chart took start charts of their own, highest first.
    let mut order: Vec<u32> = (0..nf as u32).collect();
    order.sort_unstable_by(|&a, &b| {
        h.height[b as usize]
            .total_cmp(&h.height[a as usize])
            .then(a.cmp(&b))
    });
    for f in order {
        if g.chart_of[f as usize] == NONE {
            g.new_chart(f, h.height[f as usize] < 0.0);
            g.drain();
        }
    }
    let mut labels = g.chart_of.clone();
    for l in &mut labels {
        *l = g.find(*l);
    }
    labels
}

impl Grower<'_, '_> {
    fn find(&mut self, mut c: u32) -> u32 {
        while self.parent[c as usize] != c {
            let p = self.parent[c as usize];
            self.parent[c as usize] = self.parent[p as usize];
            c = p;
        }
        c
    }

    fn new_chart(&mut self, seed: u32, no_merge: bool) {
        let c = self.parent.len() as u32;
        self.parent.push(c);
        self.members.push(Vec::new());
        self.normal_sum.push([0.0; 3]);
        self.seed_height.push(self.height[seed as usize]);
        self.no_merge.push(no_merge);
        self.assign(seed, c);
    }

    fn assign(&mut self, f: u32, c: u32) {
        self.chart_of[f as usize] = c;
        self.members[c as usize].push(f);
        let n = self.ctx.normals[f as usize];
        let a = self.ctx.areas[f as usize];
        add_scaled(&mut self.normal_sum[c as usize], a, n);
        for k in 0..3 {
            let g = self.ctx.topo.face_neighbors[f as usize][k];
            if self.ctx.crossable(f, k) && self.chart_of[g as usize] != c {
                self.heap.push(Front {
                    key: self.height[g as usize],
                    face: g,
                    chart: c,
                    from: f,
                });
            }
        }
    }

    fn drain(&mut self) {
        while let Some(Front {
            face, chart, from, ..
        }) = self.heap.pop()
        {
            let c = self.find(chart);
            match self.chart_of[face as usize] {
                NONE => {
                    let mean = normalize(self.normal_sum[c as usize]);
                    let fits = dot(self.ctx.normals[face as usize], mean) >= self.ctx.cos_cap
                        && self.members[c as usize].len() < self.ctx.max_faces;
                    if fits {
                        self.assign(face, c);
                    }
                }
                other => {
                    let d = self.find(other);
                    if d != c {
                        let meet = self.height[face as usize].min(self.height[from as usize]);
                        self.try_merge(c, d, meet);
                    }
                }
            }
        }
    }

    /// Lévy's ε rule plus the caps; merges `d` into `c` (or the reverse).
    fn try_merge(&mut self, c: u32, d: u32, meet: f64) {
        let key = (c.min(d), c.max(d));
        if self.no_merge[c as usize] || self.no_merge[d as usize] || self.refused.contains(&key) {
            return;
        }
        // The lower seed is a spurious maximum when the charts meet close to
        // its height: its prominence is small.
        let low = self.seed_height[c as usize].min(self.seed_height[d as usize]);
        if low - meet > self.ctx.merge_ratio * low {
            return;
        }
        let (mc, md) = (&self.members[c as usize], &self.members[d as usize]);
        let fits = mc.len() + md.len() <= self.ctx.max_faces && {
            let s = self.normal_sum[c as usize];
            let t = self.normal_sum[d as usize];
            let mean = normalize([s[0] + t[0], s[1] + t[1], s[2] + t[2]]);
            self.ctx.off_cap_fraction(mc.iter().chain(md), mean) <= CAP_AREA_SLACK
        };
        if !fits {
            self.refused.insert(key);
            return;
        }
        let (big, small) = if mc.len() >= md.len() { (c, d) } else { (d, c) };
        let moved = std::mem::take(&mut self.members[small as usize]);
        self.members[big as usize].extend(moved);
        let t = self.normal_sum[small as usize];
        add_scaled(&mut self.normal_sum[big as usize], 1.0, t);
        self.seed_height[big as usize] =
            self.seed_height[c as usize].max(self.seed_height[d as usize]);
        self.parent[small as usize] = big;
    }
}

/// Step 4: charts smaller than `min_faces` (slivers the normal cap left
/// between charts, pockets between noise features) join the neighbour they
/// share the most edges with, if the union still respects the caps. Charts
/// are visited smallest first, ties by label; labels change in place.
pub(crate) fn absorb_small(ctx: &Context, labels: &mut [u32], min_faces: usize) {
    let count = labels.iter().copied().max().map_or(0, |m| m as usize + 1);
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); count];
    for (f, &l) in labels.iter().enumerate() {
        members[l as usize].push(f as u32);
    }
    let mut order: Vec<u32> = (0..count as u32)
        .filter(|&c| !members[c as usize].is_empty())
        .collect();
    order.sort_unstable_by_key(|&c| (members[c as usize].len(), c));
    for c in order {
        let faces = &members[c as usize];
        if faces.is_empty() || faces.len() >= min_faces {
            continue;
        }
        for d in ctx.neighbours_by_shared_edges(labels, faces, c) {
            let union: Vec<u32> = members[d as usize].iter().chain(faces).copied().collect();
            if union.len() <= ctx.max_faces && ctx.within_cap(&union) {
                for &f in faces {
                    labels[f as usize] = d;
                }
                let moved = std::mem::take(&mut members[c as usize]);
                members[d as usize].extend(moved);
                break;
            }
        }
    }
}
