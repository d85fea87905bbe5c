//! Anchors: where on the object the pattern goes, snapped to the surface.
//!
//! Design: an [`Anchor`] is either a point in the object frame, snapped to the
//! closest point of the mesh, or a face with barycentric coordinates. Both
//! `segment` (the pattern footprint) and `map` (the pattern centre) resolve an
//! anchor with [`snap`], so they agree on the face. The closest-point search
//! is a linear scan over all faces with a bounding-box lower bound that skips
//! the exact point–triangle test for almost every face: one query on the
//! 69k-face bunny costs well under a millisecond, which is less than building
//! any spatial index for it would.

use robodraw_mesh::Mesh;
use robodraw_mesh::mesh::{dot, sub};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How far (m) a point anchor may lie off the surface before it is refused:
/// 1 mm, the accuracy a measured point on a real object can be expected to
/// have. Farther away the anchor is probably in the wrong frame or units.
pub const ANCHOR_TOLERANCE: f64 = 1e-3;

/// Tolerance on barycentric coordinates given by the user: each must be
/// ≥ −1e-9 and their sum within 1e-6 of 1.
const BARY_TOLERANCE: f64 = 1e-6;

/// A place on the object surface, in the object frame `j`, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub enum Anchor {
    /// A point near the surface; it is snapped to the closest surface point.
    Point([f64; 3]),
    /// A point given as a mesh face and barycentric coordinates in it.
    Face {
        /// Mesh face index.
        face: u32,
        /// Barycentric coordinates of the point in the face; sum to 1.
        bary: [f64; 3],
    },
}

/// An anchor resolved to a surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SnappedAnchor {
    /// Mesh face that holds the point.
    pub face: u32,
    /// Barycentric coordinates of the point in `face`, summing to 1.
    pub bary: [f64; 3],
    /// The surface point, metres.
    pub point: [f64; 3],
    /// Distance from the given point to the surface (0 for a face anchor), m.
    pub distance: f64,
}

/// Why an anchor could not be resolved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnchorError {
    /// The anchor point is farther from the surface than [`ANCHOR_TOLERANCE`].
    #[error(
        "anchor ({:.2}, {:.2}, {:.2}) mm is {:.2} mm off the object surface \
         (nearest surface point ({:.2}, {:.2}, {:.2}) mm on face {face}); \
         give a point on the surface, in millimetres in the object's (the mesh's) frame",
        .point[0] * 1e3, .point[1] * 1e3, .point[2] * 1e3, .distance * 1e3,
        .nearest[0] * 1e3, .nearest[1] * 1e3, .nearest[2] * 1e3
    )]
    OffSurface {
        /// The anchor as given, m.
        point: [f64; 3],
        /// Its distance from the surface, m.
        distance: f64,
        /// The nearest surface point, m.
        nearest: [f64; 3],
        /// The face holding the nearest point.
        face: u32,
    },
    /// A face anchor names a face the mesh does not have.
    #[error("anchor face {face} does not exist: the mesh has {count} faces (0..{count})")]
    FaceOutOfRange {
        /// The face given.
        face: u32,
        /// Number of faces of the mesh.
        count: usize,
    },
    /// Barycentric coordinates that are negative, not finite or do not sum to 1.
    #[error(
        "anchor barycentric coordinates {bary:?} on face {face} are invalid: \
         each must be in [0, 1] and they must sum to 1 (sum is {sum})"
    )]
    BadBarycentric {
        /// The face given.
        face: u32,
        /// The coordinates given.
        bary: [f64; 3],
        /// Their sum.
        sum: f64,
    },
    /// A point anchor with a NaN or infinite coordinate.
    #[error("anchor point {point:?} has a coordinate that is not a finite number")]
    NotFinite {
        /// The point given.
        point: [f64; 3],
    },
    /// The mesh has no faces.
    #[error("cannot place an anchor on a mesh without faces")]
    EmptyMesh,
}

/// Resolves `anchor` to a surface point of `mesh`.
///
/// A [`Anchor::Point`] farther than [`ANCHOR_TOLERANCE`] from the surface is
/// an error naming the distance and the nearest surface point. Among faces at
/// the same distance (a point on an edge or vertex) the lowest face index
/// wins, so the result is deterministic.
pub fn snap(mesh: &Mesh, anchor: &Anchor) -> Result<SnappedAnchor, AnchorError> {
    if mesh.faces.is_empty() {
        return Err(AnchorError::EmptyMesh);
    }
    match *anchor {
        Anchor::Face { face, bary } => snap_face(mesh, face, bary),
        Anchor::Point(point) => {
            if point.iter().any(|c| !c.is_finite()) {
                return Err(AnchorError::NotFinite { point });
            }
            let near = closest_point_on_mesh(mesh, point);
            if near.distance > ANCHOR_TOLERANCE {
                return Err(AnchorError::OffSurface {
                    point,
                    distance: near.distance,
                    nearest: near.point,
                    face: near.face,
                });
            }
            Ok(near)
        }
    }
}

fn snap_face(mesh: &Mesh, face: u32, bary: [f64; 3]) -> Result<SnappedAnchor, AnchorError> {
    if face as usize >= mesh.faces.len() {
        return Err(AnchorError::FaceOutOfRange {
            face,
            count: mesh.faces.len(),
        });
    }
    let sum: f64 = bary.iter().sum();
    let valid =
        bary.iter().all(|b| b.is_finite() && *b >= -1e-9) && (sum - 1.0).abs() <= BARY_TOLERANCE;
    if !valid {
        return Err(AnchorError::BadBarycentric { face, bary, sum });
    }
    let bary = bary.map(|b| b.max(0.0) / sum);
    let point = interpolate(mesh.corners(face as usize), bary);
    Ok(SnappedAnchor {
        face,
        bary,
        point,
        distance: 0.0,
    })
}

/// `Σ bᵢ·pᵢ`.
#[inline]
pub(crate) fn interpolate(p: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|k| b[0] * p[0][k] + b[1] * p[1][k] + b[2] * p[2][k])
}

/// The closest point of `mesh` to `p` (no tolerance applied). Ties go to
/// the lowest face index. The mesh must have a face.
pub fn closest_point_on_mesh(mesh: &Mesh, p: [f64; 3]) -> SnappedAnchor {
    let mut best = SnappedAnchor {
        face: 0,
        bary: [1.0, 0.0, 0.0],
        point: p,
        distance: f64::INFINITY,
    };
    let mut best_d2 = f64::INFINITY;
    for (f, face) in mesh.faces.iter().enumerate() {
        let tri = face.map(|v| mesh.positions[v as usize]);
        if aabb_distance2(&tri, p) >= best_d2 {
            continue;
        }
        let (q, bary) = closest_point_on_triangle(p, tri);
        let d = sub(q, p);
        let d2 = dot(d, d);
        if d2 < best_d2 {
            best_d2 = d2;
            best = SnappedAnchor {
                face: f as u32,
                bary,
                point: q,
                distance: d2.sqrt(),
            };
        }
    }
    best
}

/// Squared distance from `p` to the bounding box of a triangle: a lower
/// bound of the distance to the triangle. Branch-free: this runs for every
/// face of the mesh.
#[inline]
fn aabb_distance2(tri: &[[f64; 3]; 3], p: [f64; 3]) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let lo = tri[0][k].min(tri[1][k]).min(tri[2][k]);
        let hi = tri[0][k].max(tri[1][k]).max(tri[2][k]);
        let d = (lo - p[k]).max(p[k] - hi).max(0.0);
        d2 += d * d;
    }
    d2
}

/// Closest point of triangle `t` to `p` and its barycentric coordinates, by
/// the Voronoi-region tests of Ericson, *Real-Time Collision Detection*, §5.1.5.
pub fn closest_point_on_triangle(p: [f64; 3], t: [[f64; 3]; 3]) -> ([f64; 3], [f64; 3]) {
    let [a, b, c] = t;
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (interpolate(t, [1.0 - v, v, 0.0]), [1.0 - v, v, 0.0]);
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (interpolate(t, [1.0 - w, 0.0, w]), [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (interpolate(t, [0.0, 1.0 - w, w]), [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    let bary = [1.0 - v - w, v, w];
    (interpolate(t, bary), bary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn square() -> Mesh {
        Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            faces: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn point_on_surface_snaps_to_its_face() {
        let s = snap(&square(), &Anchor::Point([0.25, 0.75, 0.0005])).unwrap();
        assert_eq!(s.face, 1);
        assert!((s.distance - 0.0005).abs() < 1e-12);
        assert!(s.point[2].abs() < 1e-15);
        let back = interpolate(square().corners(1), s.bary);
        assert!(back.iter().zip(s.point).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn point_off_the_object_names_distance_and_nearest_point() {
        let err = snap(&square(), &Anchor::Point([2.0, 0.5, 0.0])).unwrap_err();
        match &err {
            AnchorError::OffSurface {
                distance, nearest, ..
            } => {
                assert!((distance - 1.0).abs() < 1e-12);
                assert!((nearest[0] - 1.0).abs() < 1e-12 && (nearest[1] - 0.5).abs() < 1e-12);
            }
            other => panic!("unexpected {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("1000.00 mm off"), "{msg}");
    }

    #[test]
    fn face_anchor_is_validated() {
        let m = square();
        assert!(matches!(
            snap(
                &m,
                &Anchor::Face {
                    face: 2,
                    bary: [1.0, 0.0, 0.0]
                }
            ),
            Err(AnchorError::FaceOutOfRange { face: 2, count: 2 })
        ));
        assert!(matches!(
            snap(
                &m,
                &Anchor::Face {
                    face: 0,
                    bary: [0.5, 0.6, 0.0]
                }
            ),
            Err(AnchorError::BadBarycentric { .. })
        ));
        assert!(matches!(
            snap(
                &m,
                &Anchor::Face {
                    face: 0,
                    bary: [1.2, -0.2, 0.0]
                }
            ),
            Err(AnchorError::BadBarycentric { .. })
        ));
        let s = snap(
            &m,
            &Anchor::Face {
                face: 0,
                bary: [0.0, 0.5, 0.5],
            },
        )
        .unwrap();
        assert_eq!(s.point, [1.0, 0.5, 0.0]);
    }

    proptest! {
        /// The closest point is no farther than any of many sampled triangle points.
        #[test]
        fn closest_point_beats_samples(
            p in prop::array::uniform3(-2.0f64..2.0),
            t in prop::array::uniform3(prop::array::uniform3(-1.0f64..1.0)),
        ) {
            let (q, b) = closest_point_on_triangle(p, t);
            prop_assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            prop_assert!(b.iter().all(|x| *x >= -1e-9));
            let dq = dot(sub(q, p), sub(q, p));
            for i in 0..=10 {
                for j in 0..=(10 - i) {
                    let s = [i as f64 / 10.0, j as f64 / 10.0, (10 - i - j) as f64 / 10.0];
                    let x = interpolate(t, s);
                    prop_assert!(dq <= dot(sub(x, p), sub(x, p)) + 1e-9);
                }
            }
        }
    }
}
