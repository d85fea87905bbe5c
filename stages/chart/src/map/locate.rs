//! Point location in a flattened chart (thesis 3.3.1, 3.3.2).
//!
//! As in the thesis, a uniform grid of cell size L_s is laid over the chart's
//! UV vertices (3.28), the vertex closest to the query is found, and its
//! one-ring triangles are tested. Two things the thesis leaves open are
//! made exact here:
//! - the closest vertex is searched ring by ring around the query's cell
//!   until no unvisited cell can hold a closer vertex (the query's own bin
//!   may be empty or hold a farther vertex than a neighbouring bin);
//! - the closest vertex's one-ring need not contain the query (long thin
//!   triangles, non-convex charts). Then a second grid, of the triangles
//!   overlapping each cell, built on first use, is searched; a query that no
//!   triangle there contains is outside the chart.
//!
//! Among the triangles that contain the query (it lies on an edge or a
//! vertex) the one in which it is deepest (largest smallest barycentric
//! coordinate) wins, ties to the lowest triangle index, so the result is
//! deterministic. Barycentric coordinates are the area ratios (3.29)–(3.30)
//! with signed areas, so they sum to 1 by construction.

use std::cell::OnceCell;

/// Barycentric tolerance: a query this far outside a triangle (relative to
/// its size) still counts as inside, so points on shared edges are never lost.
const INSIDE_EPS: f64 = 1e-10;

/// Most triangles [`Locator::locate_near`] walks before it searches.
const WALK_STEPS: usize = 4;

/// A triangle that holds a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Hit {
    /// Local triangle index.
    pub tri: u32,
    /// Barycentric coordinates in the triangle's local corner order.
    pub bary: [f64; 3],
}

/// Compressed lists of items per bin.
struct Bins {
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Bins {
    fn of(&self, cell: usize) -> &[u32] {
        &self.items[self.start[cell] as usize..self.start[cell + 1] as usize]
    }

    /// Builds bins from (cell, item) pairs by a counting sort: linear, and
    /// items keep their order inside a bin, so the result is deterministic.
    fn build(cells: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Bins {
        let mut start = vec![0u32; cells + 1];
        for (c, _) in pairs.clone() {
            start[c as usize + 1] += 1;
        }
        for i in 0..cells {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[cells] as usize];
        for (c, i) in pairs {
            items[fill[c as usize] as usize] = i;
            fill[c as usize] += 1;
        }
        Bins { start, items }
    }
}

/// Point-location structure of one chart.
pub(crate) struct Locator<'a> {
    uv: &'a [[f64; 2]],
    tris: &'a [[u32; 3]],
    lo: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    vertex_bins: Bins,
    /// Triangles around each local vertex (one-rings).
    rings: Bins,
    triangle_bins: OnceCell<Bins>,
}

impl<'a> Locator<'a> {
    /// Builds the vertex grid and the one-rings of a chart with UV `uv` and
    /// triangles `tris`. Cell size L_s: about two vertices per cell.
    pub fn new(uv: &'a [[f64; 2]], tris: &'a [[u32; 3]]) -> Locator<'a> {
        let (lo, hi) = bbox(uv);
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let n = uv.len().max(1) as f64;
        let mut cell = (2.0 * w * h / n).sqrt();
        if cell.is_nan() || cell <= 0.0 {
            cell = (w.max(h) / n.sqrt()).max(f64::MIN_POSITIVE);
        }
        let nx = ((w / cell) as usize + 1).min(4096);
        let ny = ((h / cell) as usize + 1).min(4096);
        let mut loc = Locator {
            uv,
            tris,
            lo,
            cell,
            nx,
            ny,
            vertex_bins: Bins {
                start: vec![0],
                items: Vec::new(),
            },
            rings: Bins {
                start: vec![0],
                items: Vec::new(),
            },
            triangle_bins: OnceCell::new(),
        };
        let cells: Vec<u32> = uv.iter().map(|&p| loc.cell_of(p) as u32).collect();
        loc.vertex_bins = Bins::build(
            nx * ny,
            cells.iter().enumerate().map(|(v, &c)| (c, v as u32)),
        );
        let ring_pairs = tris
            .iter()
            .enumerate()
            .flat_map(|(t, tri)| tri.map(|v| (v, t as u32)));
        loc.rings = Bins::build(uv.len(), ring_pairs);
        loc
    }

    /// Column and row of `p` (3.28), clamped to the grid.
    fn cell_ij(&self, p: [f64; 2]) -> (usize, usize) {
        let f = |x: f64, lo: f64, n: usize| {
            (((x - lo) / self.cell).floor().max(0.0) as usize).min(n - 1)
        };
        (f(p[0], self.lo[0], self.nx), f(p[1], self.lo[1], self.ny))
    }

    fn cell_of(&self, p: [f64; 2]) -> usize {
        let (i, j) = self.cell_ij(p);
        j * self.nx + i
    }

    /// Like [`Locator::locate`], but first walks from triangle `hint` (the
    /// previous point's, for a dense polyline): up to [`WALK_STEPS`] steps,
    /// each across the edge opposite the most negative barycentric
    /// coordinate. A triangle is taken only when `p` lies strictly inside
    /// it, where the answer is unique, so the result is exactly that of
    /// `locate`; otherwise `locate` decides.
    pub fn locate_near(&self, p: [f64; 2], hint: Option<u32>) -> Option<Hit> {
        let mut t = hint;
        for _ in 0..WALK_STEPS {
            let Some(cur) = t else { break };
            let bary = barycentric(self.corners(cur), p);
            if bary.iter().all(|&b| b > INSIDE_EPS) {
                return Some(Hit { tri: cur, bary });
            }
            let k = (0..3)
                .min_by(|&i, &j| bary[i].total_cmp(&bary[j]))
                .unwrap_or(0);
            let tri = self.tris[cur as usize];
            t = self.across(cur, tri[(k + 1) % 3], tri[(k + 2) % 3]);
        }
        self.locate(p)
    }

    /// The triangle other than `t` on the edge `a b` (from the one-rings).
    fn across(&self, t: u32, a: u32, b: u32) -> Option<u32> {
        self.rings
            .of(a as usize)
            .iter()
            .copied()
            .find(|&u| u != t && self.tris[u as usize].contains(&b))
    }

    /// The triangle holding `p`, or `None` when `p` is outside the chart.
    pub fn locate(&self, p: [f64; 2]) -> Option<Hit> {
        if let Some(v) = self.nearest_vertex(p) {
            let hit = self.best_of(self.rings.of(v as usize), p);
            if hit.is_some() {
                return hit;
            }
        }
        let bins = self
            .triangle_bins
            .get_or_init(|| self.build_triangle_bins());
        let (i, j) = self.cell_ij(p);
        if !self.in_grid(p) {
            return None;
        }
        self.best_of(bins.of(j * self.nx + i), p)
    }

    fn in_grid(&self, p: [f64; 2]) -> bool {
        let hi = [
            self.lo[0] + self.nx as f64 * self.cell,
            self.lo[1] + self.ny as f64 * self.cell,
        ];
        let slack = self.cell * 1e-9;
        (self.lo[0] - slack..=hi[0] + slack).contains(&p[0])
            && (self.lo[1] - slack..=hi[1] + slack).contains(&p[1])
    }

    /// The deepest of `candidates` that contains `p`.
    fn best_of(&self, candidates: &[u32], p: [f64; 2]) -> Option<Hit> {
        let mut best: Option<(f64, Hit)> = None;
        for &t in candidates {
            let bary = barycentric(self.corners(t), p);
            let depth = bary[0].min(bary[1]).min(bary[2]);
            let better = match best {
                None => true,
                Some((d, b)) => depth > d || (depth == d && t < b.tri),
            };
            if better {
                best = Some((depth, Hit { tri: t, bary }));
            }
        }
        best.filter(|(d, _)| *d >= -INSIDE_EPS).map(|(_, h)| h)
    }

    /// Triangles around local vertex `v` (its one-ring).
    pub fn ring(&self, v: u32) -> &[u32] {
        self.rings.of(v as usize)
    }

    /// UV corners of local triangle `t`.
    pub fn corners(&self, t: u32) -> [[f64; 2]; 3] {
        self.tris[t as usize].map(|v| self.uv[v as usize])
    }

    /// The UV vertex closest to `p` (ties to the lowest index).
    pub fn nearest_vertex(&self, p: [f64; 2]) -> Option<u32> {
        let (ci, cj) = self.cell_ij(p);
        let mut best: Option<(f64, u32)> = None;
        let max_ring = self.nx.max(self.ny);
        for r in 0..=max_ring {
            let (i0, i1) = (ci.saturating_sub(r), (ci + r).min(self.nx - 1));
            let (j0, j1) = (cj.saturating_sub(r), (cj + r).min(self.ny - 1));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let on_ring = i.abs_diff(ci) == r || j.abs_diff(cj) == r;
                    if !on_ring {
                        continue;
                    }
                    for &v in self.vertex_bins.of(j * self.nx + i) {
                        let q = self.uv[v as usize];
                        let d2 = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
                        if best.is_none_or(|(bd, bv)| d2 < bd || (d2 == bd && v < bv)) {
                            best = Some((d2, v));
                        }
                    }
                }
            }
            // Cells on ring r + 1 are at least r · L_s away from p.
            if let Some((d2, _)) = best
                && d2.sqrt() <= r as f64 * self.cell
            {
                break;
            }
        }
        best.map(|(_, v)| v)
    }

    fn build_triangle_bins(&self) -> Bins {
        let mut pairs = Vec::new();
        for t in 0..self.tris.len() as u32 {
            let c = self.corners(t);
            let (lo, hi) = bbox(&c);
            let (i0, j0) = self.cell_ij(lo);
            let (i1, j1) = self.cell_ij(hi);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    pairs.push(((j * self.nx + i) as u32, t));
                }
            }
        }
        Bins::build(self.nx * self.ny, pairs.into_iter())
    }
}

/// Bounding box of points.
pub(crate) fn bbox(pts: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in pts {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if pts.is_empty() {
        return ([0.0; 2], [0.0; 2]);
    }
    (lo, hi)
}

/// Twice the signed area of triangle (a, b, c) (3.30 without the ½ and the
/// absolute value: the sign says on which side of an edge a point lies).
#[inline]
pub(crate) fn area2(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Barycentric coordinates of `p` in triangle `t` (3.29), from signed areas.
#[inline]
pub(crate) fn barycentric(t: [[f64; 2]; 3], p: [f64; 2]) -> [f64; 3] {
    let total = area2(t[0], t[1], t[2]);
    let b1 = area2(p, t[1], t[2]) / total;
    let b2 = area2(t[0], p, t[2]) / total;
    [b1, b2, 1.0 - b1 - b2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A jittered grid of `n × n` squares over the unit square.
    fn jittered(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<[u32; 3]>) {
        let mut s = seed;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 33) as f64 / (1u64 << 31) as f64) - 0.5
        };
        let mut uv = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let inner = i > 0 && i < n && j > 0 && j < n;
                let jit = if inner { 0.6 / n as f64 } else { 0.0 };
                uv.push([
                    i as f64 / n as f64 + jit * rnd(),
                    j as f64 / n as f64 + jit * rnd(),
                ]);
            }
        }
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        (uv, tris)
    }

    fn brute_nearest(uv: &[[f64; 2]], p: [f64; 2]) -> f64 {
        uv.iter()
            .map(|q| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2))
            .fold(f64::INFINITY, f64::min)
    }

    proptest! {
        #[test]
        fn nearest_vertex_is_the_nearest(seed in 0u64..1000, x in -0.2f64..1.2, y in -0.2f64..1.2) {
            let (uv, tris) = jittered(9, seed);
            let loc = Locator::new(&uv, &tris);
            let v = loc.nearest_vertex([x, y]).unwrap();
            let d2 = (uv[v as usize][0] - x).powi(2) + (uv[v as usize][1] - y).powi(2);
            prop_assert!((d2 - brute_nearest(&uv, [x, y])).abs() < 1e-15);
        }

        #[test]
        fn every_inside_point_is_found_in_a_triangle_that_holds_it(
            seed in 0u64..1000, x in 0.0f64..1.0, y in 0.0f64..1.0,
        ) {
            let (uv, tris) = jittered(7, seed);
            let loc = Locator::new(&uv, &tris);
            let hit = loc.locate([x, y]).expect("inside the unit square");
            prop_assert!(hit.bary.iter().all(|b| *b >= -1e-9));
            let c = loc.corners(hit.tri);
            let back = [0, 1].map(|k| hit.bary[0] * c[0][k] + hit.bary[1] * c[1][k] + hit.bary[2] * c[2][k]);
            prop_assert!((back[0] - x).abs() < 1e-12 && (back[1] - y).abs() < 1e-12);
        }

        #[test]
        fn walking_from_a_hint_gives_the_same_answer(
            seed in 0u64..1000, x in -0.1f64..1.1, y in -0.1f64..1.1, hint in 0u32..98,
        ) {
            let (uv, tris) = jittered(7, seed);
            let loc = Locator::new(&uv, &tris);
            prop_assert_eq!(loc.locate_near([x, y], Some(hint)), loc.locate([x, y]));
        }

        #[test]
        fn outside_points_are_not_found(seed in 0u64..1000, x in 1.0001f64..2.0, y in -1.0f64..2.0) {
            let (uv, tris) = jittered(5, seed);
            let loc = Locator::new(&uv, &tris);
            prop_assert!(loc.locate([x, y]).is_none());
            prop_assert!(loc.locate([y, -x + 1.0]).is_none());
        }
    }

    #[test]
    fn the_fallback_finds_points_the_nearest_ring_misses() {
        // Two arms of long thin triangles: the vertex nearest to (0.5, 0.09)
        // is (0.9, 0.2) on the other arm, whose ring does not hold the point.
        let uv = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 0.1],
            [0.0, 0.1],
            [0.9, 0.2],
            [1.0, 0.2],
            [0.9, 1.0],
            [1.0, 1.0],
        ];
        let tris = vec![[0, 1, 2], [0, 2, 3], [4, 5, 7], [4, 7, 6]];
        let loc = Locator::new(&uv, &tris);
        assert_eq!(loc.nearest_vertex([0.5, 0.09]), Some(4));
        let hit = loc.locate([0.5, 0.09]).unwrap();
        assert!(hit.tri <= 1);
        assert!(loc.locate([0.5, 0.5]).is_none());
        let hit = loc.locate([0.95, 0.5]).unwrap();
        assert!(hit.tri >= 2);
    }

    #[test]
    fn points_on_a_shared_edge_are_located_deterministically() {
        let (uv, tris) = jittered(4, 3);
        let loc = Locator::new(&uv, &tris);
        // The midpoint of a shared edge lies in both of its triangles.
        let c = loc.corners(0);
        let mid = [(c[0][0] + c[2][0]) / 2.0, (c[0][1] + c[2][1]) / 2.0];
        let a = loc.locate(mid).unwrap();
        let b = loc.locate(mid).unwrap();
        assert_eq!(a, b);
        assert!(a.tri <= 1);
    }
}
