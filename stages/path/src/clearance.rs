//! Distance of the pen tip to the mesh, for keeping transitions clear
//! (5.2.1: the pen is lifted between segments; the issue asks for at least
//! `lift / 2` between tip and surface during the travel).
//!
//! Design: a parry `TriMesh` (BVH over the faces) with `ORIENTED`, so that
//! the projection also says whether the point is behind the surface, by the
//! angle-weighted pseudo-normal of the closest feature. That test is local,
//! so it also works on meshes with holes as long as the faces around the
//! query are oriented outward (the mesh stage's invariant).

use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use robodraw_mesh::Mesh;

use crate::PathError;
use crate::geom::{add_scaled, dist, sub};

/// The mesh prepared for distance queries.
pub struct Clearance {
    tri: TriMesh,
    /// Bounding box diagonal: the farthest a point ever needs to be raised.
    pub diagonal: f64,
}

/// Where a point lies relative to the mesh.
#[derive(Clone, Copy, Debug)]
pub struct Probe {
    /// Distance to the closest point of the surface, m.
    pub distance: f64,
    /// Behind the surface (inside the object).
    pub inside: bool,
    /// The closest point on the surface.
    pub closest: [f64; 3],
}

impl Probe {
    /// Distance, negative inside the object.
    pub fn signed(&self) -> f64 {
        if self.inside {
            -self.distance
        } else {
            self.distance
        }
    }

    /// Unit direction from the surface to the point (away from the object).
    pub fn outward(&self, point: [f64; 3]) -> [f64; 3] {
        let d = sub(point, self.closest);
        let k = if self.inside { -1.0 } else { 1.0 } / self.distance.max(1e-300);
        [d[0] * k, d[1] * k, d[2] * k]
    }
}

impl Clearance {
    /// Builds the BVH. Fails on a mesh without faces.
    pub fn new(mesh: &Mesh) -> Result<Self, PathError> {
        let (lo, hi) = mesh.bounds().ok_or(PathError::EmptyMesh)?;
        let vertices = mesh
            .positions
            .iter()
            .map(|p| Vector::new(p[0], p[1], p[2]))
            .collect();
        let tri = TriMesh::with_flags(vertices, mesh.faces.clone(), TriMeshFlags::ORIENTED)
            .map_err(|_| PathError::EmptyMesh)?;
        Ok(Self {
            tri,
            diagonal: dist(lo, hi),
        })
    }

    /// Projects `p` onto the mesh.
    pub fn probe(&self, p: [f64; 3]) -> Probe {
        let q = Vector::new(p[0], p[1], p[2]);
        let (proj, _) = self.tri.project_local_point_and_get_location(q, false);
        let closest = [proj.point.x, proj.point.y, proj.point.z];
        Probe {
            distance: dist(p, closest),
            inside: proj.is_inside,
            closest,
        }
    }

    /// Signed distance of `p` (negative inside).
    pub fn signed(&self, p: [f64; 3]) -> f64 {
        self.probe(p).signed()
    }

    /// Moves `p` along unit `up` by the least amount (found by marching in
    /// steps of `target / 2`, then bisection) after which it lies outside the
    /// object at least `target` from the surface. `None` if no such point is
    /// within the mesh's size.
    pub fn raise(&self, p: [f64; 3], up: [f64; 3], target: f64) -> Option<[f64; 3]> {
        let clear = |lambda: f64| self.signed(add_scaled(p, up, lambda)) >= target;
        if clear(0.0) {
            return Some(p);
        }
        let step = 0.5 * target;
        let limit = self.diagonal + 4.0 * target;
        let mut lambda = step;
        while !clear(lambda) {
            lambda += step;
            if lambda > limit {
                return None;
            }
        }
        let (mut bad, mut good) = (lambda - step, lambda);
        for _ in 0..30 {
            let mid = 0.5 * (bad + good);
            if clear(mid) { good = mid } else { bad = mid }
        }
        Some(add_scaled(p, up, good))
    }
}
