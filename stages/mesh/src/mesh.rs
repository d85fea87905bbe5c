//! The indexed triangle mesh every stage works on, and the small geometric
//! helpers that all of them need.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// An indexed triangle mesh. Positions are in metres (the loader applies the
/// job's `object.units`); faces are counter-clockwise seen from outside where
/// the orientation could be made consistent.
///
/// Invariant after cleaning: every vertex is referenced by a face, no face has
/// a repeated index or zero area, and no two faces use the same three vertices.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub positions: Vec<[f64; 3]>,
    /// Triangles as indices into `positions`.
    pub faces: Vec<[u32; 3]>,
}

/// `b - a`.
#[inline]
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Cross product.
#[inline]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Dot product.
#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Euclidean length.
#[inline]
pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `a / |a|`, or zero for a zero vector.
#[inline]
pub fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = norm(a);
    if n > 0.0 {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        [0.0; 3]
    }
}

impl Mesh {
    /// The three corner positions of face `f`.
    #[inline]
    pub fn corners(&self, f: usize) -> [[f64; 3]; 3] {
        let [a, b, c] = self.faces[f];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// `(p1 - p0) × (p2 - p0)`: the face normal scaled by twice the area.
    #[inline]
    pub fn face_cross(&self, f: usize) -> [f64; 3] {
        let [p0, p1, p2] = self.corners(f);
        cross(sub(p1, p0), sub(p2, p0))
    }

    /// Unit normal of face `f` (zero for a degenerate face).
    #[inline]
    pub fn face_normal(&self, f: usize) -> [f64; 3] {
        normalize(self.face_cross(f))
    }

    /// Area of face `f`, m².
    #[inline]
    pub fn face_area(&self, f: usize) -> f64 {
        0.5 * norm(self.face_cross(f))
    }

    /// Total surface area, m².
    pub fn area(&self) -> f64 {
        (0..self.faces.len()).map(|f| self.face_area(f)).sum()
    }

    /// Axis-aligned bounding box `(min, max)`; `None` for an empty mesh.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let first = *self.positions.first()?;
        let mut lo = first;
        let mut hi = first;
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Some((lo, hi))
    }

    /// Area-weighted vertex normals (unit length; zero for isolated vertices).
    pub fn vertex_normals(&self) -> Vec<[f64; 3]> {
        let mut n = vec![[0.0; 3]; self.positions.len()];
        for (f, face) in self.faces.iter().enumerate() {
            let c = self.face_cross(f);
            for &v in face {
                let acc = &mut n[v as usize];
                for k in 0..3 {
                    acc[k] += c[k];
                }
            }
        }
        n.into_iter().map(normalize).collect()
    }
}
