//! Distance to a chart's boundary in UV, for the fit-inside placement
//! (issue 11; see `search`).
//!
//! Two structures over the chart's boundary edges (the edges of exactly one
//! UV triangle: the outline and every hole's outline):
//! - [`DistanceField`]: the signed distance (positive inside) sampled on a
//!   grid of about [`FIELD_CELLS`] cells along the chart's longer side and
//!   interpolated bilinearly. It is what the search evaluates thousands of
//!   times, so it must be a few loads and flops. Node distances come from a
//!   closest-edge propagation (each node takes the better of its own seeds
//!   and its neighbours' closest edges, in two raster sweeps, Danielsson's
//!   vector distance transform with edge ids in place of vectors), exact
//!   near the boundary where it matters and within a small fraction of a
//!   cell elsewhere; the sign is the crossing parity of the node's row, so
//!   holes count as outside. [`DistanceField::slack`] bounds what
//!   interpolation can overstate.
//! - [`EdgeGrid`]: the boundary edges binned by cell, for the *exact* test
//!   that a disc around a point meets no boundary edge. The search's answer
//!   is verified with it and with the chart's own point location, so what
//!   the field approximates can make the answer a little smaller than the
//!   optimum but never wrong.

use super::locate::bbox;

/// Cells of the distance field along the chart's longer side: 0.8 % of the
/// chart per cell, fine enough that the interpolation slack costs well under
/// a percent of the pattern size, and 128² nodes are built in about a
/// millisecond.
pub(crate) const FIELD_CELLS: usize = 128;

/// No edge (a node not reached yet).
const NONE: u32 = u32::MAX;

/// Boundary edges as UV segments.
pub(crate) fn boundary_segments(uv: &[[f64; 2]], tris: &[[u32; 3]]) -> Vec<[[f64; 2]; 2]> {
    super::lift::boundary_edges(tris)
        .into_iter()
        .map(|[a, b]| [uv[a as usize], uv[b as usize]])
        .collect()
}

/// Signed distance to the chart boundary on a grid (positive inside).
pub(crate) struct DistanceField {
    /// UV of node (0, 0).
    lo: [f64; 2],
    /// Node spacing, m.
    h: f64,
    /// Nodes per row and column.
    nx: usize,
    ny: usize,
    /// Row-major node values.
    d: Vec<f64>,
}

impl DistanceField {
    /// The field of the chart whose boundary is `edges`, over its bounding
    /// box and two cells around it.
    pub fn new(edges: &[[[f64; 2]; 2]]) -> DistanceField {
        let pts: Vec<[f64; 2]> = edges.iter().flatten().copied().collect();
        let (lo, hi) = bbox(&pts);
        let side = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
        let h = side / FIELD_CELLS as f64;
        let lo = [lo[0] - 2.0 * h, lo[1] - 2.0 * h];
        let nx = ((hi[0] - lo[0]) / h).ceil() as usize + 3;
        let ny = ((hi[1] - lo[1]) / h).ceil() as usize + 3;
        let mut field = DistanceField {
            lo,
            h,
            nx,
            ny,
            d: vec![f64::INFINITY; nx * ny],
        };
        let mut nearest = vec![NONE; nx * ny];
        field.seed(edges, &mut nearest);
        field.propagate(edges, &mut nearest);
        field.sign(edges);
        field
    }

    /// Node spacing, m.
    pub fn spacing(&self) -> f64 {
        self.h
    }

    fn node(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.lo[0] + i as f64 * self.h,
            self.lo[1] + j as f64 * self.h,
        ]
    }

    /// Exact distances at the nodes around every edge (its bounding box and
    /// one cell more), with the closest edge's id.
    fn seed(&mut self, edges: &[[[f64; 2]; 2]], nearest: &mut [u32]) {
        for (e, &[a, b]) in edges.iter().enumerate() {
            let (i0, j0) = self.cell(a[0].min(b[0]), a[1].min(b[1]));
            let (i1, j1) = self.cell(a[0].max(b[0]), a[1].max(b[1]));
            for j in j0.saturating_sub(1)..=(j1 + 2).min(self.ny - 1) {
                for i in i0.saturating_sub(1)..=(i1 + 2).min(self.nx - 1) {
                    let k = j * self.nx + i;
                    let d = segment_distance(self.node(i, j), a, b);
                    if d < self.d[k] {
                        self.d[k] = d;
                        nearest[k] = e as u32;
                    }
                }
            }
        }
    }

    /// Two raster sweeps, each node trying its already-swept neighbours'
    /// closest edges.
    fn propagate(&mut self, edges: &[[[f64; 2]; 2]], nearest: &mut [u32]) {
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        let forward: [(isize, isize); 4] = [(-1, 0), (-1, -1), (0, -1), (1, -1)];
        let backward: [(isize, isize); 4] = [(1, 0), (1, 1), (0, 1), (-1, 1)];
        for pass in 0..2 {
            let offsets = if pass == 0 { forward } else { backward };
            for jj in 0..ny {
                for ii in 0..nx {
                    let (i, j) = if pass == 0 {
                        (ii, jj)
                    } else {
                        (nx - 1 - ii, ny - 1 - jj)
                    };
                    let k = (j * nx + i) as usize;
                    let p = self.node(i as usize, j as usize);
                    for (di, dj) in offsets {
                        let (a, b) = (i + di, j + dj);
                        if a < 0 || b < 0 || a >= nx || b >= ny {
                            continue;
                        }
                        let e = nearest[(b * nx + a) as usize];
                        if e == NONE || e == nearest[k] {
                            continue;
                        }
                        let [s, t] = edges[e as usize];
                        let d = segment_distance(p, s, t);
                        if d < self.d[k] {
                            self.d[k] = d;
                            nearest[k] = e;
                        }
                    }
                }
            }
        }
    }

    /// Negates the distance of every node outside the chart: per row, the
    /// boundary crossings (half-open in v, so a vertex on the row counts
    /// once) sorted along u; nodes after an odd number of them are inside.
    fn sign(&mut self, edges: &[[[f64; 2]; 2]]) {
        let mut rows: Vec<Vec<f64>> = vec![Vec::new(); self.ny];
        for &[a, b] in edges {
            let (p, q) = if a[1] <= b[1] { (a, b) } else { (b, a) };
            let j0 = ((p[1] - self.lo[1]) / self.h).ceil().max(0.0) as usize;
            for (j, row) in rows.iter_mut().enumerate().skip(j0) {
                let v = self.lo[1] + j as f64 * self.h;
                if v >= q[1] {
                    break;
                }
                if v < p[1] {
                    continue;
                }
                let t = (v - p[1]) / (q[1] - p[1]);
                row.push(p[0] + t * (q[0] - p[0]));
            }
        }
        for (j, row) in rows.iter_mut().enumerate() {
            row.sort_by(f64::total_cmp);
            let mut crossed = 0;
            for i in 0..self.nx {
                let u = self.lo[0] + i as f64 * self.h;
                while crossed < row.len() && row[crossed] <= u {
                    crossed += 1;
                }
                if crossed % 2 == 0 {
                    let k = j * self.nx + i;
                    self.d[k] = -self.d[k];
                }
            }
        }
    }

    /// Column and row of the cell holding `(u, v)`, clamped to the grid.
    fn cell(&self, u: f64, v: f64) -> (usize, usize) {
        let f =
            |x: f64, lo: f64, n: usize| (((x - lo) / self.h).floor().max(0.0) as usize).min(n - 2);
        (f(u, self.lo[0], self.nx), f(v, self.lo[1], self.ny))
    }

    /// The interpolated signed distance at `p`; −∞ off the grid (the grid
    /// reaches two cells past the chart, so that is outside).
    #[inline]
    pub fn at(&self, p: [f64; 2]) -> f64 {
        let x = (p[0] - self.lo[0]) / self.h;
        let y = (p[1] - self.lo[1]) / self.h;
        if !(x >= 0.0 && y >= 0.0 && x < (self.nx - 1) as f64 && y < (self.ny - 1) as f64) {
            return f64::NEG_INFINITY;
        }
        let (i, j) = (x as usize, y as usize);
        let (fx, fy) = (x - i as f64, y - j as f64);
        let k = j * self.nx + i;
        let (d00, d10) = (self.d[k], self.d[k + 1]);
        let (d01, d11) = (self.d[k + self.nx], self.d[k + self.nx + 1]);
        let a = d00 + fx * (d10 - d00);
        let b = d01 + fx * (d11 - d01);
        a + fy * (b - a)
    }

    /// How much [`DistanceField::at`] can overstate the true distance: the
    /// distance is 1-Lipschitz, so each corner's value exceeds the value at
    /// `p` by at most its distance from `p`, and a convex combination of the
    /// corners by at most √2/2 of a cell (at the cell centre); one more half
    /// cell covers a node whose propagated closest edge is not the closest.
    pub fn slack(&self) -> f64 {
        1.25 * self.h
    }

    /// Every `stride`-th node in both directions, row-major: the search's
    /// candidate centres (a pattern's centre may lie outside the chart).
    pub fn grid_nodes(&self, stride: usize) -> impl Iterator<Item = [f64; 2]> + '_ {
        let stride = stride.max(1);
        (0..self.ny)
            .step_by(stride)
            .flat_map(move |j| (0..self.nx).step_by(stride).map(move |i| self.node(i, j)))
    }

    /// Nodes inside the chart, with their UV and distance, in row-major
    /// order.
    pub fn inside_nodes(&self, stride: usize) -> impl Iterator<Item = ([f64; 2], f64)> + '_ {
        let stride = stride.max(1);
        (0..self.ny).step_by(stride).flat_map(move |j| {
            (0..self.nx).step_by(stride).filter_map(move |i| {
                let d = self.d[j * self.nx + i];
                (d > 0.0).then(|| (self.node(i, j), d))
            })
        })
    }
}

impl DistanceField {
    /// The level set d = `level` as segments (marching squares over the
    /// grid cells, a saddle split by the cell's mean): for `level` > 0 the
    /// chart's boundary inset by `level`, holes included.
    pub fn contour(&self, level: f64) -> Vec<[[f64; 2]; 2]> {
        let mut out = Vec::new();
        for j in 0..self.ny - 1 {
            for i in 0..self.nx - 1 {
                let k = j * self.nx + i;
                let v = [
                    self.d[k] - level,
                    self.d[k + 1] - level,
                    self.d[k + self.nx + 1] - level,
                    self.d[k + self.nx] - level,
                ];
                let corner = [
                    self.node(i, j),
                    self.node(i + 1, j),
                    self.node(i + 1, j + 1),
                    self.node(i, j + 1),
                ];
                let mut cuts = Vec::with_capacity(4);
                for e in 0..4 {
                    let (a, b) = (e, (e + 1) % 4);
                    if (v[a] >= 0.0) != (v[b] >= 0.0) {
                        let t = v[a] / (v[a] - v[b]);
                        cuts.push([
                            corner[a][0] + t * (corner[b][0] - corner[a][0]),
                            corner[a][1] + t * (corner[b][1] - corner[a][1]),
                        ]);
                    }
                }
                match cuts.len() {
                    2 => out.push([cuts[0], cuts[1]]),
                    4 => {
                        // Corners 0 and 2 on one side: the mean decides
                        // whether they are joined through the middle.
                        let joined = (v.iter().sum::<f64>() >= 0.0) == (v[0] >= 0.0);
                        if joined {
                            out.push([cuts[0], cuts[1]]);
                            out.push([cuts[2], cuts[3]]);
                        } else {
                            out.push([cuts[0], cuts[3]]);
                            out.push([cuts[1], cuts[2]]);
                        }
                    }
                    _ => {}
                }
            }
        }
        out
    }
}

/// Boundary edges binned by cell, for exact clearance tests.
pub(crate) struct EdgeGrid<'e> {
    edges: &'e [[[f64; 2]; 2]],
    lo: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl<'e> EdgeGrid<'e> {
    /// Bins `edges` into cells of about one edge length.
    pub fn new(edges: &'e [[[f64; 2]; 2]]) -> EdgeGrid<'e> {
        let pts: Vec<[f64; 2]> = edges.iter().flatten().copied().collect();
        let (lo, hi) = bbox(&pts);
        let side = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
        let cells = (edges.len() as f64).sqrt().clamp(1.0, 256.0);
        let cell = side / cells;
        let nx = ((hi[0] - lo[0]) / cell) as usize + 1;
        let ny = ((hi[1] - lo[1]) / cell) as usize + 1;
        let mut grid = EdgeGrid {
            edges,
            lo,
            cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: Vec::new(),
        };
        let mut pairs = Vec::new();
        for (e, &[a, b]) in edges.iter().enumerate() {
            let (i0, j0) = grid.cell_ij([a[0].min(b[0]), a[1].min(b[1])]);
            let (i1, j1) = grid.cell_ij([a[0].max(b[0]), a[1].max(b[1])]);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    pairs.push(((j * nx + i) as u32, e as u32));
                }
            }
        }
        pairs.sort_unstable();
        for &(c, _) in &pairs {
            grid.start[c as usize + 1] += 1;
        }
        for i in 0..nx * ny {
            grid.start[i + 1] += grid.start[i];
        }
        grid.items = pairs.into_iter().map(|(_, e)| e).collect();
        grid
    }

    fn cell_ij(&self, p: [f64; 2]) -> (usize, usize) {
        let f = |x: f64, lo: f64, n: usize| {
            (((x - lo) / self.cell).floor().max(0.0) as usize).min(n - 1)
        };
        (f(p[0], self.lo[0], self.nx), f(p[1], self.lo[1], self.ny))
    }

    /// Whether no boundary edge comes closer to `p` than `r` (a point inside
    /// the chart then has the whole disc of radius `r` inside).
    pub fn clear(&self, p: [f64; 2], r: f64) -> bool {
        if r <= 0.0 {
            return true;
        }
        let (i0, j0) = self.cell_ij([p[0] - r, p[1] - r]);
        let (i1, j1) = self.cell_ij([p[0] + r, p[1] + r]);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = j * self.nx + i;
                let bin = &self.items[self.start[c] as usize..self.start[c + 1] as usize];
                for &e in bin {
                    let [a, b] = self.edges[e as usize];
                    if segment_distance(p, a, b) < r {
                        return false;
                    }
                }
            }
        }
        true
    }
}

impl EdgeGrid<'_> {
    /// A lower bound on the distance from `p` to every boundary edge, exact
    /// (the distance to the nearest edge) when that edge is within about
    /// `reach`: the cells are searched ring by ring around `p`'s until the
    /// nearest edge found is closer than any cell not searched yet, or the
    /// rings pass `reach`. 0 for a point outside the edges' bounding box.
    pub fn clearance(&self, p: [f64; 2], reach: f64) -> f64 {
        let x = (p[0] - self.lo[0]) / self.cell;
        let y = (p[1] - self.lo[1]) / self.cell;
        if !(x >= 0.0 && y >= 0.0 && x < self.nx as f64 && y < self.ny as f64) {
            return 0.0;
        }
        let (ci, cj) = (x as usize, y as usize);
        let rings = ((reach / self.cell).ceil().max(1.0) as usize).min(self.nx.max(self.ny));
        let near = |i: usize, j: usize| {
            let c = j * self.nx + i;
            self.items[self.start[c] as usize..self.start[c + 1] as usize]
                .iter()
                .map(|&e| {
                    let [a, b] = self.edges[e as usize];
                    segment_distance(p, a, b)
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut best = f64::INFINITY;
        for r in 0..=rings {
            let (i0, i1) = (ci.saturating_sub(r), (ci + r).min(self.nx - 1));
            let (j0, j1) = (cj.saturating_sub(r), (cj + r).min(self.ny - 1));
            for j in j0..=j1 {
                if j.abs_diff(cj) == r {
                    for i in i0..=i1 {
                        best = best.min(near(i, j));
                    }
                } else {
                    // Inside the ring's rows only its two end cells.
                    if ci >= r {
                        best = best.min(near(ci - r, j));
                    }
                    if r > 0 && ci + r < self.nx {
                        best = best.min(near(ci + r, j));
                    }
                }
            }
            // A cell r + 1 rings away is at least r cells from p.
            let unseen = r as f64 * self.cell;
            if best <= unseen {
                return best;
            }
        }
        best.min(rings as f64 * self.cell)
    }
}

/// Distance from `p` to segment `a b` in the plane.
pub(crate) fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((ap[0] - t * ab[0]).powi(2) + (ap[1] - t * ab[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The boundary of the square [0, 1]² with the hole [0.4, 0.6]².
    fn square_with_hole() -> Vec<[[f64; 2]; 2]> {
        let ring = |pts: [[f64; 2]; 4]| (0..4).map(move |k| [pts[k], pts[(k + 1) % 4]]);
        ring([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
            .chain(ring([[0.4, 0.4], [0.4, 0.6], [0.6, 0.6], [0.6, 0.4]]))
            .collect()
    }

    fn exact(edges: &[[[f64; 2]; 2]], p: [f64; 2]) -> f64 {
        edges
            .iter()
            .map(|&[a, b]| segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_field_is_signed_and_close_to_the_exact_distance_holes_included() {
        let edges = square_with_hole();
        let f = DistanceField::new(&edges);
        for k in 0..=200 {
            for l in 0..=200 {
                let p = [
                    -0.05 + 1.1 * k as f64 / 200.0,
                    -0.05 + 1.1 * l as f64 / 200.0,
                ];
                let inside = (0.0..=1.0).contains(&p[0])
                    && (0.0..=1.0).contains(&p[1])
                    && !((0.4..=0.6).contains(&p[0]) && (0.4..=0.6).contains(&p[1]));
                let d = if inside { 1.0 } else { -1.0 } * exact(&edges, p);
                let got = f.at(p);
                if got == f64::NEG_INFINITY {
                    assert!(d < 0.0, "{p:?} is off the grid but inside");
                    continue;
                }
                assert!(got <= d + f.slack(), "{p:?}: field {got}, exact {d}");
                assert!(got >= d - f.slack(), "{p:?}: field {got}, exact {d}");
            }
        }
        assert!(f.at([0.5, 0.5]) < 0.0, "the hole is outside");
        assert_eq!(f.at([3.0, 0.5]), f64::NEG_INFINITY);
    }

    #[test]
    fn the_inset_contour_runs_at_the_margin() {
        let edges = square_with_hole();
        let f = DistanceField::new(&edges);
        let inset = f.contour(0.05);
        assert!(!inset.is_empty());
        for seg in &inset {
            for p in seg {
                let d = exact(&edges, *p);
                assert!(
                    (d - 0.05).abs() <= f.slack(),
                    "{p:?} is {d} from the boundary"
                );
            }
        }
        // Both the outline and the hole have an inset: points near u = 0.05
        // and near u = 0.35 (the hole's left side at 0.4).
        assert!(
            inset
                .iter()
                .any(|s| (s[0][0] - 0.05).abs() < 0.01 && (s[0][1] - 0.5).abs() < 0.02)
        );
        assert!(
            inset
                .iter()
                .any(|s| (s[0][0] - 0.35).abs() < 0.01 && (s[0][1] - 0.5).abs() < 0.02)
        );
    }

    #[test]
    fn the_edge_grid_clearance_is_exact() {
        let edges = square_with_hole();
        let g = EdgeGrid::new(&edges);
        assert!(g.clear([0.2, 0.2], 0.19));
        assert!(!g.clear([0.2, 0.2], 0.2 + 1e-12));
        assert!(!g.clear([0.7, 0.5], 0.11), "the hole's edge at u = 0.6");
        assert!(g.clear([0.7, 0.5], 0.099));
        assert!(g.clear([1.0, 0.5], 0.0), "a radius of 0 is always clear");
    }

    #[test]
    fn the_clearance_is_a_lower_bound_and_exact_within_reach() {
        let edges = square_with_hole();
        let g = EdgeGrid::new(&edges);
        for k in 0..=60 {
            for l in 0..=60 {
                let p = [-0.1 + 1.2 * k as f64 / 60.0, -0.1 + 1.2 * l as f64 / 60.0];
                let d = exact(&edges, p);
                let inside_box = (0.0..=1.0).contains(&p[0]) && (0.0..=1.0).contains(&p[1]);
                for reach in [0.0, 0.05, 0.3, 2.0] {
                    let c = g.clearance(p, reach);
                    assert!(c <= d, "{p:?} reach {reach}: {c} > exact {d}");
                    if reach >= 2.0 && inside_box {
                        assert_eq!(c, d, "{p:?}");
                    }
                }
            }
        }
    }
}
