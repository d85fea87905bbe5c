//! Bisection of a chart that did not flatten validly (flips, collapse,
//! overlap or, if configured, too much distortion).
//!
//! Design: a geodesic Voronoi split of the triangle graph (triangles joined
//! across manifold edges, weighted by centroid distance) between two
//! mutually far triangles: seed a is the triangle farthest from the first
//! one, seed b the triangle farthest from a (a double sweep, which on a
//! surface gives about the longest geodesic). Each triangle joins the seed
//! its shortest path comes from, so both halves are edge-connected, and
//! the cut runs across the middle of the chart, where LSCM's distortion
//! piles up. Ties are broken by triangle index: the split is reproducible.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use robodraw_mesh::mesh::norm;

use super::chart_mesh::ChartMesh;

/// The chart's mesh faces in two halves, each ascending. Triangles the
/// manifold graph does not reach from either seed go with the first half
/// (the caller splits halves into components anyway).
pub fn bisect(chart: &ChartMesh) -> [Vec<u32>; 2] {
    let nbr = chart.triangle_neighbours();
    let centroid: Vec<[f64; 3]> = chart
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| chart.positions[v as usize]);
            [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0)
        })
        .collect();
    let far_a = dijkstra(&nbr, &centroid, &[0]).farthest;
    let far_b = dijkstra(&nbr, &centroid, &[far_a]).farthest;
    let sweep = dijkstra(&nbr, &centroid, &[far_a, far_b]);
    let mut halves = [Vec::new(), Vec::new()];
    for (t, &f) in chart.faces.iter().enumerate() {
        let side = (sweep.label[t] == 1) as usize;
        halves[side].push(f);
    }
    halves
}

struct Sweep {
    /// Index of the seed each triangle was reached from (`u32::MAX`: never).
    label: Vec<u32>,
    /// Reached triangle with the largest distance (smallest index on ties).
    farthest: u32,
}

/// Multi-source Dijkstra over the triangle graph.
fn dijkstra(nbr: &[[u32; 3]], centroid: &[[f64; 3]], seeds: &[u32]) -> Sweep {
    let n = nbr.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut label = vec![u32::MAX; n];
    let mut heap = BinaryHeap::new();
    for (k, &s) in seeds.iter().enumerate() {
        if dist[s as usize] > 0.0 {
            dist[s as usize] = 0.0;
            label[s as usize] = k as u32;
            heap.push(Reverse((0u64, s)));
        }
    }
    let mut farthest = (0.0, seeds[0]);
    while let Some(Reverse((bits, t))) = heap.pop() {
        let d = f64::from_bits(bits);
        if d > dist[t as usize] {
            continue;
        }
        if d > farthest.0 || (d == farthest.0 && t < farthest.1) {
            farthest = (d, t);
        }
        for &u in &nbr[t as usize] {
            if u == u32::MAX {
                continue;
            }
            let c = centroid[t as usize];
            let e = centroid[u as usize];
            let nd = d + norm([e[0] - c[0], e[1] - c[1], e[2] - c[2]]);
            if nd < dist[u as usize] {
                dist[u as usize] = nd;
                label[u as usize] = label[t as usize];
                // Non-negative f64 order equals the order of their bits.
                heap.push(Reverse((nd.to_bits(), u)));
            }
        }
    }
    Sweep {
        label,
        farthest: farthest.1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robodraw_mesh::Mesh;

    /// A 1 × 8 strip of 16 triangles along x.
    fn strip() -> Mesh {
        let mut positions = Vec::new();
        for i in 0..=8 {
            positions.push([i as f64, 0.0, 0.0]);
            positions.push([i as f64, 1.0, 0.0]);
        }
        let mut faces = Vec::new();
        for i in 0..8u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1);
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
        Mesh { positions, faces }
    }

    #[test]
    fn a_strip_is_cut_in_the_middle() {
        let m = strip();
        let all: Vec<u32> = (0..16).collect();
        let chart = ChartMesh::new(&m, &all);
        let [a, b] = bisect(&chart);
        assert_eq!(a.len() + b.len(), 16);
        assert_eq!(a.len(), 8, "{a:?} | {b:?}");
        // One half is the left end, the other the right end.
        let left = |h: &Vec<u32>| h.iter().all(|&f| f < 8);
        let right = |h: &Vec<u32>| h.iter().all(|&f| f >= 8);
        assert!((left(&a) && right(&b)) || (right(&a) && left(&b)));
    }
}
