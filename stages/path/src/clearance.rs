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

    /// Moves `p` along unit `up` until it lies outside the object at least
    /// `target` from the surface. `None` if no such point is within the
    /// mesh's size.
    ///
    /// First guess: a point `d < target` outside, with `up` close to the
    /// surface normal, needs about `target − d`; 10 % more is tried. If that
    /// is not clear, march in steps of `target / 2` and bisect the last step
    /// to 1/256 of it, so the raise is at most 0.2 % of `target` more than
    /// needed.
    pub fn raise(&self, p: [f64; 3], up: [f64; 3], target: f64) -> Option<[f64; 3]> {
        let clear = |lambda: f64| self.signed(add_scaled(p, up, lambda)) >= target;
        let d = self.signed(p);
        if d >= target {
            return Some(p);
        }
        if d > 0.0 {
            let guess = 1.1 * (target - d);
            if clear(guess) {
                return Some(add_scaled(p, up, guess));
            }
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
        for _ in 0..8 {
            let mid = 0.5 * (bad + good);
            if clear(mid) { good = mid } else { bad = mid }
        }
        Some(add_scaled(p, up, good))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{plane_mesh, sphere_mesh};

    #[test]
    fn signed_distance_to_a_plane_and_a_sphere() {
        let plane = Clearance::new(&plane_mesh(1.0, 4)).unwrap();
        assert!((plane.signed([0.1, 0.2, 0.03]) - 0.03).abs() < 1e-12);
        assert!((plane.signed([0.1, 0.2, -0.02]) + 0.02).abs() < 1e-12);
        let sphere = Clearance::new(&sphere_mesh(0.1, 32)).unwrap();
        // The inscribed mesh is at most the sagitta inside the sphere.
        let d = sphere.signed([0.0, 0.0, 0.15]);
        assert!(d > 0.05 - 1e-12 && d < 0.0505, "{d}");
        assert!(sphere.signed([0.01, 0.0, 0.0]) < -0.08);
        assert!(matches!(
            Clearance::new(&Mesh::default()),
            Err(PathError::EmptyMesh)
        ));
    }

    #[test]
    fn raise_reaches_the_target_and_not_much_more() {
        let plane = Clearance::new(&plane_mesh(1.0, 4)).unwrap();
        for z in [-0.3, -0.01, 0.0, 0.004, 0.0099] {
            let p = plane.raise([0.1, 0.0, z], [0.0, 0.0, 1.0], 0.01).unwrap();
            assert!(p[2] >= 0.01 && p[2] <= 0.0111, "from {z}: {p:?}");
        }
        // Already clear: unchanged.
        assert_eq!(
            plane.raise([0.0, 0.0, 0.5], [0.0, 0.0, 1.0], 0.01),
            Some([0.0, 0.0, 0.5])
        );
        // Straight through the middle of a sphere and out of the far side.
        let sphere = Clearance::new(&sphere_mesh(0.1, 32)).unwrap();
        let p = sphere
            .raise([0.0, 0.0, -0.05], [0.0, 0.0, 1.0], 0.01)
            .unwrap();
        assert!(p[2] > 0.109 && sphere.signed(p) >= 0.01, "{p:?}");
    }
}
