//! Global overlap test of a flattened chart: crossings between its boundary
//! edges in UV, found with a uniform grid (as xatlas' `UniformGrid2`).
//!
//! Why the boundary suffices: a map with no flipped or collapsed triangle is
//! a local homeomorphism, and it is one-to-one exactly when the image of the
//! boundary does not cross itself (a chart that folds over itself without
//! any flip — e.g. a flat spiral ramp of more than one turn — shows up here
//! and nowhere else).

/// Number of pairs of `edges` (local vertex pairs) that intersect in UV,
/// not counting pairs that share a vertex. Touching and collinear overlap
/// count as crossing.
pub fn boundary_crossings(uv: &[[f64; 2]], edges: &[[u32; 2]]) -> u32 {
    if edges.len() < 2 {
        return 0;
    }
    let grid = Grid::new(uv, edges);
    let mut count = 0;
    for cell in 0..grid.cells() {
        let members = grid.members(cell);
        for (i, &a) in members.iter().enumerate() {
            for &b in &members[i + 1..] {
                let (ea, eb) = (edges[a as usize], edges[b as usize]);
                if ea[0] == eb[0] || ea[0] == eb[1] || ea[1] == eb[0] || ea[1] == eb[1] {
                    continue;
                }
                // Count each pair once: in the first cell where both boxes meet.
                if grid.first_shared_cell(uv, ea, eb) != cell {
                    continue;
                }
                let [p, q] = ea.map(|v| uv[v as usize]);
                let [r, s] = eb.map(|v| uv[v as usize]);
                if segments_intersect(p, q, r, s) {
                    count += 1;
                }
            }
        }
    }
    count
}

/// Uniform grid of about one cell per edge over the UV box of the edges.
struct Grid {
    lo: [f64; 2],
    inv_cell: [f64; 2],
    dim: [usize; 2],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn new(uv: &[[f64; 2]], edges: &[[u32; 2]]) -> Grid {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for e in edges {
            for &v in e {
                for k in 0..2 {
                    lo[k] = lo[k].min(uv[v as usize][k]);
                    hi[k] = hi[k].max(uv[v as usize][k]);
                }
            }
        }
        let side = (edges.len() as f64).sqrt().ceil().clamp(1.0, 1024.0) as usize;
        let dim = [side, side];
        let inv_cell = [0, 1].map(|k| {
            let ext = hi[k] - lo[k];
            if ext > 0.0 { dim[k] as f64 / ext } else { 0.0 }
        });
        let mut grid = Grid {
            lo,
            inv_cell,
            dim,
            start: vec![0; dim[0] * dim[1] + 1],
            items: Vec::new(),
        };
        // Two passes (count, fill) give a compact, deterministic layout.
        for e in edges {
            let (c0, c1) = grid.cell_box(uv, *e);
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    grid.start[y * dim[0] + x + 1] += 1;
                }
            }
        }
        for i in 0..grid.cells() {
            grid.start[i + 1] += grid.start[i];
        }
        let mut fill = grid.start.clone();
        grid.items = vec![0; grid.start[grid.cells()] as usize];
        for (i, e) in edges.iter().enumerate() {
            let (c0, c1) = grid.cell_box(uv, *e);
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    let c = y * dim[0] + x;
                    grid.items[fill[c] as usize] = i as u32;
                    fill[c] += 1;
                }
            }
        }
        grid
    }

    fn cells(&self) -> usize {
        self.dim[0] * self.dim[1]
    }

    fn members(&self, cell: usize) -> &[u32] {
        &self.items[self.start[cell] as usize..self.start[cell + 1] as usize]
    }

    fn coord(&self, x: f64, k: usize) -> usize {
        (((x - self.lo[k]) * self.inv_cell[k]).max(0.0) as usize).min(self.dim[k] - 1)
    }

    /// Cell range covered by the bounding box of edge `e`.
    fn cell_box(&self, uv: &[[f64; 2]], e: [u32; 2]) -> ([usize; 2], [usize; 2]) {
        let [p, q] = e.map(|v| uv[v as usize]);
        let c0 = [0, 1].map(|k| self.coord(p[k].min(q[k]), k));
        let c1 = [0, 1].map(|k| self.coord(p[k].max(q[k]), k));
        (c0, c1)
    }

    /// Lowest cell (row-major) inside both edges' cell ranges.
    fn first_shared_cell(&self, uv: &[[f64; 2]], a: [u32; 2], b: [u32; 2]) -> usize {
        let (a0, _) = self.cell_box(uv, a);
        let (b0, _) = self.cell_box(uv, b);
        a0[1].max(b0[1]) * self.dim[0] + a0[0].max(b0[0])
    }
}

/// Twice the signed area of (a, b, c).
#[inline]
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Closed segments pq and rs share a point.
pub fn segments_intersect(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
    let (d1, d2) = (orient(r, s, p), orient(r, s, q));
    let (d3, d4) = (orient(p, q, r), orient(p, q, s));
    if d1 == 0.0 && d2 == 0.0 {
        // Collinear: overlap of the projections on both axes.
        return (0..2)
            .all(|k| p[k].min(q[k]) <= r[k].max(s[k]) && r[k].min(s[k]) <= p[k].max(q[k]));
    }
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_cases() {
        let o = [0.0, 0.0];
        assert!(segments_intersect(o, [2.0, 2.0], [0.0, 2.0], [2.0, 0.0]));
        assert!(!segments_intersect(o, [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]));
        assert!(segments_intersect(o, [2.0, 0.0], [1.0, 0.0], [3.0, 0.0]));
        assert!(!segments_intersect(o, [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]));
        assert!(segments_intersect(o, [2.0, 0.0], [1.0, 0.0], [1.0, 5.0]));
    }

    #[test]
    fn a_square_loop_is_simple_and_a_bowtie_crosses_once() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let lp = [[0, 1], [1, 2], [2, 3], [3, 0]];
        assert_eq!(boundary_crossings(&square, &lp), 0);
        let bowtie = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(boundary_crossings(&bowtie, &lp), 1);
    }

    #[test]
    fn grid_counts_every_crossing_of_a_star_once() {
        // A 7-point star polygon {7/3}: every edge crosses four others, 14 pairs.
        let uv: Vec<[f64; 2]> = (0..7)
            .map(|i| {
                let t = i as f64 * std::f64::consts::TAU / 7.0;
                [t.cos(), t.sin()]
            })
            .collect();
        let edges: Vec<[u32; 2]> = (0..7u32).map(|i| [i * 3 % 7, (i + 1) * 3 % 7]).collect();
        assert_eq!(boundary_crossings(&uv, &edges), 14);
    }
}
