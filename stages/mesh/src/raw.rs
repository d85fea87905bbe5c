//! What a parser hands to cleaning: positions in file units (already checked
//! to be finite), triangles whose indices are in range, and counts of what
//! was read.
//!
//! Polygons with more than three corners are split here, the same way for
//! every format: a convex polygon (seen along its Newell normal) becomes the
//! fan `(v0, vi, vi+1)` (what other loaders do, so triangle order matches
//! theirs); a non-convex one is split by ear clipping, which gives triangles
//! inside the polygon where a fan would fold over. A polygon whose outline
//! crosses itself has no valid split; after ear clipping finds no more ears
//! its remainder is fanned.

use crate::mesh::cross;
use crate::report::{Encoding, InputSummary, MeshFormat};

/// A mesh as read, before cleaning.
#[derive(Clone, Debug)]
pub(crate) struct RawMesh {
    /// Positions in file units.
    pub positions: Vec<[f64; 3]>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Counts for the report (`metres_per_unit` is filled in by `load`).
    pub input: InputSummary,
}

impl RawMesh {
    pub fn new(format: Option<MeshFormat>, encoding: Option<Encoding>) -> RawMesh {
        RawMesh {
            positions: Vec::new(),
            triangles: Vec::new(),
            input: InputSummary {
                format,
                encoding,
                metres_per_unit: 1.0,
                vertices: 0,
                polygons: 0,
                polygons_split: 0,
                nonconvex_polygons: 0,
                triangles: 0,
                ignored_elements: 0,
            },
        }
    }

    /// Adds a polygon whose indices are already checked to be in range.
    pub fn add_polygon(&mut self, poly: &[u32]) {
        debug_assert!(poly.len() >= 3);
        self.input.polygons += 1;
        if let [a, b, c] = *poly {
            self.triangles.push([a, b, c]);
            return;
        }
        self.input.polygons_split += 1;
        if !split_polygon(poly, &self.positions, &mut self.triangles) {
            self.input.nonconvex_polygons += 1;
        }
    }

    /// Fills in the totals once parsing is done.
    pub fn finish(mut self) -> RawMesh {
        self.input.vertices = self.positions.len() as u32;
        self.input.triangles = self.triangles.len() as u32;
        self
    }
}

/// Splits `poly` into triangles appended to `out`; returns `true` when it
/// was convex (fan), `false` when ear clipping was needed.
fn split_polygon(poly: &[u32], positions: &[[f64; 3]], out: &mut Vec<[u32; 3]>) -> bool {
    let pts: Vec<[f64; 3]> = poly.iter().map(|&v| positions[v as usize]).collect();
    let plane = project_to_plane(&pts);
    match plane {
        Some(p2) if !is_convex(&p2) => {
            ear_clip(poly, &p2, out);
            false
        }
        _ => {
            // Convex, or degenerate (no plane): a fan. Degenerate triangles
            // are then dropped and counted by cleaning.
            out.extend((1..poly.len() - 1).map(|i| [poly[0], poly[i], poly[i + 1]]));
            true
        }
    }
}

/// 2D coordinates of the polygon in the plane of its Newell normal, oriented
/// so that the polygon winds counter-clockwise; `None` if it has no area.
fn project_to_plane(pts: &[[f64; 3]]) -> Option<Vec<[f64; 2]>> {
    let mut n = [0.0; 3];
    for i in 0..pts.len() {
        let c = cross(pts[i], pts[(i + 1) % pts.len()]);
        for k in 0..3 {
            n[k] += c[k];
        }
    }
    // Drop the axis where the normal is largest; keep the other two in
    // cyclic order so the projected winding has the sign of that component.
    let axis = (0..3)
        .max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs()))
        .unwrap_or(2);
    if n[axis] == 0.0 || !n[axis].is_finite() {
        return None;
    }
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let sign = n[axis].signum();
    Some(pts.iter().map(|p| [p[u], sign * p[v]]).collect())
}

/// z-component of `(b - a) × (c - b)`.
fn turn(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
}

fn is_convex(p: &[[f64; 2]]) -> bool {
    let n = p.len();
    (0..n).all(|i| turn(p[i], p[(i + 1) % n], p[(i + 2) % n]) >= 0.0)
}

/// Ear clipping on a counter-clockwise polygon. Ears are searched from the
/// second remaining corner on, so convex stretches come out as fans from
/// the first corner.
fn ear_clip(poly: &[u32], p: &[[f64; 2]], out: &mut Vec<[u32; 3]>) {
    let mut ring: Vec<usize> = (0..poly.len()).collect();
    while ring.len() > 3 {
        let m = ring.len();
        let ear = (0..m).map(|i| (i + 1) % m).find(|&i| is_ear(&ring, i, p));
        let Some(i) = ear else { break };
        let (a, b, c) = (ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]);
        out.push([poly[a], poly[b], poly[c]]);
        ring.remove(i);
    }
    // Three corners left, or no ear (self-intersecting outline): fan the rest.
    out.extend((1..ring.len() - 1).map(|i| [poly[ring[0]], poly[ring[i]], poly[ring[i + 1]]]));
}

/// Whether corner `i` of `ring` is a convex corner whose triangle contains
/// no other corner of the ring.
fn is_ear(ring: &[usize], i: usize, p: &[[f64; 2]]) -> bool {
    let m = ring.len();
    let (a, b, c) = (ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]);
    if turn(p[a], p[b], p[c]) <= 0.0 {
        return false;
    }
    ring.iter()
        .all(|&j| j == a || j == b || j == c || !in_triangle(p[j], p[a], p[b], p[c]))
}

/// Point in the closed counter-clockwise triangle `abc`.
fn in_triangle(q: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    turn(a, b, q) >= 0.0 && turn(b, c, q) >= 0.0 && turn(c, a, q) >= 0.0
}

/// Twice the signed area of a triangle projected along `n` (used in tests
/// of the split).
#[cfg(test)]
fn signed_twice_area(a: [f64; 3], b: [f64; 3], c: [f64; 3], n: [f64; 3]) -> f64 {
    use crate::mesh::{dot, sub};
    dot(cross(sub(b, a), sub(c, a)), n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw_with(points: &[[f64; 3]]) -> RawMesh {
        let mut raw = RawMesh::new(None, None);
        raw.positions = points.to_vec();
        raw
    }

    #[test]
    fn convex_quad_becomes_a_fan() {
        let mut raw = raw_with(&[[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]]);
        raw.add_polygon(&[0, 1, 2, 3]);
        assert_eq!(raw.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(
            (raw.input.polygons_split, raw.input.nonconvex_polygons),
            (1, 0)
        );
    }

    /// An arrow-head written from a corner next to the reflex one: the fan
    /// from there would cover the notch outside the polygon.
    #[test]
    fn nonconvex_polygon_is_ear_clipped_inside_its_outline() {
        // Counter-clockwise: (1,0) → (0.5,1) → (0,0) → notch (0.5,0.4).
        let pts = [[0.5, 0.4, 0.], [0., 0., 0.], [0.5, 1., 0.], [1., 0., 0.]];
        let mut raw = raw_with(&pts);
        raw.add_polygon(&[3, 2, 1, 0]);
        assert_eq!(
            (raw.input.polygons_split, raw.input.nonconvex_polygons),
            (1, 1)
        );
        assert_eq!(raw.triangles.len(), 2);
        let n = [0.0, 0.0, 1.0];
        let total: f64 = raw
            .triangles
            .iter()
            .map(|t| {
                signed_twice_area(
                    pts[t[0] as usize],
                    pts[t[1] as usize],
                    pts[t[2] as usize],
                    n,
                )
            })
            .sum();
        // Both triangles have the polygon's winding and together its area
        // (0.5 · 1 · 1 − 0.5 · 1 · 0.4 = 0.3, doubled 0.6).
        for t in &raw.triangles {
            assert!(
                signed_twice_area(
                    pts[t[0] as usize],
                    pts[t[1] as usize],
                    pts[t[2] as usize],
                    n
                ) > 0.0
            );
        }
        assert!((total - 0.6).abs() < 1e-12, "{total}");
    }

    #[test]
    fn clockwise_nonconvex_polygon_keeps_its_winding() {
        // L-shape written clockwise (seen from +z).
        let pts = [
            [0., 0., 0.],
            [0., 2., 0.],
            [1., 2., 0.],
            [1., 1., 0.],
            [2., 1., 0.],
            [2., 0., 0.],
        ];
        let mut raw = raw_with(&pts);
        raw.add_polygon(&[0, 1, 2, 3, 4, 5]);
        assert_eq!(raw.triangles.len(), 4);
        let n = [0.0, 0.0, -1.0];
        let mut total = 0.0;
        for t in &raw.triangles {
            let a = signed_twice_area(
                pts[t[0] as usize],
                pts[t[1] as usize],
                pts[t[2] as usize],
                n,
            );
            assert!(a > 0.0, "{t:?}");
            total += a;
        }
        assert!((total - 6.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_polygon_is_fanned() {
        let mut raw = raw_with(&[[0., 0., 0.], [1., 0., 0.], [2., 0., 0.], [3., 0., 0.]]);
        raw.add_polygon(&[0, 1, 2, 3]);
        assert_eq!(raw.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }
}
