//! Distance of the pen tip to the mesh, for keeping transitions clear
//! (5.2.1: the pen is lifted between segments; the issue asks for at least
//! `lift / 2` between tip and surface during the travel).
//!
//! Design: a query projects the point onto its nearest face and says
//! whether the point is behind the surface by the angle-weighted
//! pseudo-normal of the feature (face, edge or vertex) it projects onto:
//! exactly parry's `TriMesh` query with `TriMeshFlags::ORIENTED`, which this
//! crate used before. That test is local, so it also works on meshes with
//! holes as long as the faces around the query are oriented outward (the
//! mesh stage's invariant).
//!
//! What is different is the search structure, so that a re-plan costs in
//! proportion to the region the pen reaches, not to the mesh (a rotation-
//! only re-plan must take milliseconds, DESIGN.md §1). parry builds a BVH
//! and all pseudo-normals over the whole mesh, ~16 ms for robodraw's rabbit
//! and ~52 ms for the Stanford bunny, on every `spline` run. Instead,
//! [`Clearance::near`] keeps only the faces whose box meets a box around
//! the strokes (the *reach*), in a flat grid built without sorting
//! ([`crate::grid`]), and computes a pseudo-normal only for the one feature
//! a query lands on, from the faces listed in that feature's grid cell.
//!
//! **The same answers as for the whole mesh.** A query's answer is defined
//! by the whole mesh: the nearest candidate face, ties to the lowest face
//! index ([`crate::grid`] says exactly what a candidate is). The grid of
//! the reach answers only when it can prove that no face outside the reach
//! could be that face (the best face it found is nearer than the outside of
//! the reach); otherwise the query goes to a grid of the whole mesh, built
//! on first need. The pseudo-normal sums, in face order as parry does, the
//! faces around the feature; they all contain a vertex of the feature, so
//! they all meet the reach when that vertex lies in it, and are all listed
//! in that vertex's cell (otherwise the whole-mesh grid answers).
//! Inside/outside is thus decided from the whole mesh's topology around the
//! nearest feature, never from a cropped mesh, and a point lift above a
//! stroke end gets the same verdict as from the whole mesh. (A ray or
//! winding-number test would not survive cropping: the faces left out
//! change the count. The pseudo-normal test needs only the faces at the
//! nearest feature, which a grid that answers provably holds.) So no query
//! of the stage needs the whole mesh as such; one whose nearest surface
//! point may lie outside the reach — a point deep inside the object while
//! raising, a travel line high above a hollow — is answered from it. Which grid
//! answered leaves no trace in the result, so results do not depend on
//! the order of queries either.
//!
//! **Against parry's answers.** Each face's projection, cost, normal and
//! angle are computed by the same parry and glam functions, summed in the
//! same order, so the answer is parry's bit for bit except (a) when two
//! faces are at exactly the same distance and project differently, where
//! parry takes the first its BVH happens to visit and this takes the lower
//! face index, and (b) on a needle of a face whose projection cancellation
//! throws off the face (not a candidate here). The tests compare whole
//! artifacts against parry's `TriMesh` on the project's meshes and the real
//! ones.

use std::cell::OnceCell;

use parry3d_f64::math::{Vector, VectorExt};
use parry3d_f64::shape::TrianglePointLocation;
use robodraw_mesh::Mesh;

use crate::PathError;
use crate::around::Hull;
use crate::geom::{add_scaled, dist, finite3, norm, sub};
use crate::grid::{self, Aabb, FaceGrid, Lookup, Projection};

/// What `spline` asks of the object: the nearest surface point of a point
/// and whether the point is inside. [`Clearance`] is the implementation;
/// the trait lets the tests run `spline` against other exact ones
/// (parry's `TriMesh`) and compare.
pub trait SignedDistance {
    /// Projects `p` onto the surface.
    fn probe(&self, p: [f64; 3]) -> Probe;

    /// Diagonal of the object's bounding box: the farthest a point ever
    /// needs to be raised.
    fn diagonal(&self) -> f64;

    /// The object's bounding polytope, for travels round it
    /// ([`crate::around`]); `None` if this distance has none (then a travel
    /// that cannot be raised clear is refused).
    fn hull(&self) -> Option<&Hull> {
        None
    }

    /// A cheap lower bound of the distance from `p` to the object (0 when
    /// nothing cheap is known): for points far out, where an exact query
    /// costs the most and the answer matters the least.
    fn far_bound(&self, p: [f64; 3]) -> f64 {
        let _ = p;
        0.0
    }

    /// Signed distance of `p` (negative inside).
    fn signed(&self, p: [f64; 3]) -> f64 {
        self.probe(p).signed()
    }

    /// Moves `p` along unit `up` until it lies outside the object at least
    /// `target` from the surface. `None` if no such point is within the
    /// object's size.
    ///
    /// First guess: a point `d < target` outside, with `up` close to the
    /// surface normal, needs about `target − d`; 10 % more is tried. If that
    /// is not clear, march in steps of `target / 2` and bisect the last step
    /// to 1/256 of it, so the raise is at most 0.2 % of `target` more than
    /// needed.
    fn raise(&self, p: [f64; 3], up: [f64; 3], target: f64) -> Option<[f64; 3]> {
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
        let limit = self.diagonal() + 4.0 * target;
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

/// Where a point lies relative to the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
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

    /// What parry answers for a point it finds no face for (not finite, or
    /// no candidate): the point itself, outside.
    fn nothing(p: [f64; 3]) -> Self {
        Self {
            distance: dist(p, p),
            inside: false,
            closest: p,
        }
    }
}

/// The mesh prepared for distance queries (see the module documentation).
pub struct Clearance<'m> {
    mesh: &'m Mesh,
    /// The faces the pen can come near, if a reach was given.
    near: Option<FaceGrid>,
    /// All faces, built when first needed.
    whole: OnceCell<FaceGrid>,
    /// The bounding polytope, built when a travel first needs it.
    hull: OnceCell<Option<Hull>>,
    /// Largest coordinate magnitude, for the slack of [`grid::slack`].
    scale: f64,
    /// The mesh's bounding box.
    bounds: ([f64; 3], [f64; 3]),
    diagonal: f64,
}

impl<'m> Clearance<'m> {
    /// Prepares queries anywhere, from a grid of the whole mesh. Fails on a
    /// mesh without faces or with a face index out of range.
    pub fn whole(mesh: &'m Mesh) -> Result<Self, PathError> {
        let mut c = Self::bare(mesh)?;
        c.whole = OnceCell::from(FaceGrid::new(mesh, None)?);
        Ok(c)
    }

    /// Prepares queries that are cheap within `reach` (those whose nearest
    /// surface point is nearer than the outside of `reach`) and exact
    /// everywhere. Checks every face like [`Clearance::whole`].
    pub fn near(mesh: &'m Mesh, reach: Aabb) -> Result<Self, PathError> {
        let mut c = Self::bare(mesh)?;
        c.near = Some(FaceGrid::new(mesh, Some(reach))?);
        Ok(c)
    }

    fn bare(mesh: &'m Mesh) -> Result<Self, PathError> {
        if mesh.faces.is_empty() {
            return Err(PathError::EmptyMesh);
        }
        let (lo, hi) = mesh.bounds().ok_or(PathError::EmptyMesh)?;
        let scale = lo.iter().chain(&hi).fold(0.0f64, |m, c| m.max(c.abs()));
        Ok(Self {
            mesh,
            near: None,
            whole: OnceCell::new(),
            hull: OnceCell::new(),
            scale,
            bounds: (lo, hi),
            diagonal: dist(lo, hi),
        })
    }

    /// Whether a query has needed the grid of the whole mesh (for tests and
    /// benchmarks: with a good reach it is not built).
    pub fn used_whole_mesh(&self) -> bool {
        self.near.is_none() || self.whole.get().is_some()
    }

    fn whole_grid(&self) -> &FaceGrid {
        self.whole.get_or_init(|| {
            FaceGrid::new(self.mesh, None).expect("the faces were checked when the reach was built")
        })
    }

    /// The probe from `grid`, or `None` if `grid` cannot answer for `p`.
    fn probe_in(&self, grid: &FaceGrid, p: [f64; 3], slack: f64) -> Option<Probe> {
        match grid.nearest(self.mesh, p, slack) {
            Lookup::Nearest(proj) => {
                let normal = self.pseudo_normal(grid, &proj)?;
                let q = Vector::new(p[0], p[1], p[2]);
                let closest = [proj.point.x, proj.point.y, proj.point.z];
                Some(Probe {
                    distance: dist(p, closest),
                    inside: (q - proj.point).dot(normal) <= 0.0,
                    closest,
                })
            }
            Lookup::NoCandidate => Some(Probe::nothing(p)),
            Lookup::Beyond => None,
        }
    }

    /// The pseudo-normal of the feature `proj` lies on, as parry's
    /// `TriMesh::compute_pseudo_normals` makes it for the whole mesh: the
    /// face's scaled normal; for an edge the sum of the unit normals of the
    /// faces that have both its vertices; for a vertex the sum of the unit
    /// normals of the faces around it times their angle there; faces
    /// without a normal (zero area) are left out; sums in face order. `None`
    /// if `grid` does not list all the faces needed.
    fn pseudo_normal(&self, grid: &FaceGrid, proj: &Projection) -> Option<Vector> {
        let idx = self.mesh.faces[proj.face as usize];
        match proj.location {
            TrianglePointLocation::OnFace(..) | TrianglePointLocation::OnSolid => {
                Some(self.triangle(proj.face).scaled_normal())
            }
            TrianglePointLocation::OnEdge(i, _) => {
                let (a, b) = [(idx[0], idx[1]), (idx[1], idx[2]), (idx[2], idx[0])][i as usize];
                if a == b {
                    // parry keys edges by their vertex pair; no face with a
                    // normal has a repeated vertex, so this key has no sum.
                    return Some(Vector::ZERO);
                }
                let at = [a, b]
                    .map(|v| self.mesh.positions[v as usize])
                    .into_iter()
                    .find(|&p| grid.covers(p))?;
                let mut sum = Vector::ZERO;
                for h in grid.faces_at(at) {
                    let f = self.mesh.faces[h as usize];
                    if f.contains(&a)
                        && f.contains(&b)
                        && let Some(n) = self.triangle(h).normal()
                    {
                        sum += n;
                    }
                }
                Some(sum)
            }
            TrianglePointLocation::OnVertex(i) => {
                let v = idx[i as usize];
                let at = self.mesh.positions[v as usize];
                if !grid.covers(at) {
                    return None;
                }
                let mut sum = Vector::ZERO;
                for h in grid.faces_at(at) {
                    let f = self.mesh.faces[h as usize];
                    if !f.contains(&v) {
                        continue;
                    }
                    let tri = self.triangle(h);
                    let Some(n) = tri.normal() else { continue };
                    let angles = [
                        (tri.b - tri.a).angle(tri.c - tri.a),
                        (tri.a - tri.b).angle(tri.c - tri.b),
                        (tri.b - tri.c).angle(tri.a - tri.c),
                    ];
                    for (corner, angle) in f.iter().zip(angles) {
                        if *corner == v {
                            sum += n * angle;
                        }
                    }
                }
                Some(sum)
            }
        }
    }

    fn triangle(&self, f: u32) -> parry3d_f64::shape::Triangle {
        grid::parry_triangle(&self.mesh.corners(f as usize))
    }
}

impl SignedDistance for Clearance<'_> {
    fn probe(&self, p: [f64; 3]) -> Probe {
        if !finite3(p) {
            return Probe::nothing(p);
        }
        let slack = grid::slack(self.scale, p);
        if let Some(probe) = self.near.as_ref().and_then(|g| self.probe_in(g, p, slack)) {
            return probe;
        }
        self.probe_in(self.whole_grid(), p, slack)
            .expect("the whole-mesh grid lists every face")
    }

    fn diagonal(&self) -> f64 {
        self.diagonal
    }

    fn hull(&self) -> Option<&Hull> {
        self.hull.get_or_init(|| Hull::of(self.mesh)).as_ref()
    }

    /// The larger of the distances to the bounding box and to the bounding
    /// polytope's farthest plane (both contain the mesh; the polytope is
    /// built on the first call, ≈ 3 ms for the bunny, and is far tighter
    /// off the box's faces).
    fn far_bound(&self, p: [f64; 3]) -> f64 {
        let (lo, hi) = self.bounds;
        let out: [f64; 3] = std::array::from_fn(|k| (lo[k] - p[k]).max(p[k] - hi[k]).max(0.0));
        let plane = self.hull().map_or(0.0, |h| h.excess(p));
        norm(out).max(plane)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{ParryDistance, plane_mesh, sphere_mesh};
    use proptest::prelude::*;

    #[test]
    fn signed_distance_to_a_plane_and_a_sphere() {
        let mesh = plane_mesh(1.0, 4);
        let plane = Clearance::whole(&mesh).unwrap();
        assert!((plane.signed([0.1, 0.2, 0.03]) - 0.03).abs() < 1e-12);
        assert!((plane.signed([0.1, 0.2, -0.02]) + 0.02).abs() < 1e-12);
        let mesh = sphere_mesh(0.1, 32);
        let sphere = Clearance::whole(&mesh).unwrap();
        // The inscribed mesh is at most the sagitta inside the sphere.
        let d = sphere.signed([0.0, 0.0, 0.15]);
        assert!(d > 0.05 - 1e-12 && d < 0.0505, "{d}");
        assert!(sphere.signed([0.01, 0.0, 0.0]) < -0.08);
        let empty = Mesh::default();
        assert!(matches!(
            Clearance::whole(&empty),
            Err(PathError::EmptyMesh)
        ));
    }

    #[test]
    fn the_far_bound_never_exceeds_the_distance_and_beats_the_box_off_its_faces() {
        let mesh = sphere_mesh(0.1, 32);
        let sphere = Clearance::whole(&mesh).unwrap();
        let mut x = 0.37f64;
        let mut next = || {
            x = (x * 7.3 + 0.29).fract();
            x - 0.5
        };
        for _ in 0..500 {
            let p = [next(), next(), next()];
            let far = sphere.far_bound(p);
            assert!(far <= sphere.signed(p).max(0.0) + 1e-12, "{p:?}: {far}");
        }
        // off a corner of the box the polytope is the tighter bound: the
        // box is 0.2 · (√3 − 1) / 2 ≈ 0.073 nearer than the sphere there
        let p = [0.2, 0.2, 0.2];
        let (lo, hi) = sphere.bounds;
        let box_distance = norm(std::array::from_fn(|k| {
            (lo[k] - p[k]).max(p[k] - hi[k]).max(0.0)
        }));
        let exact = sphere.signed(p);
        assert!(
            sphere.far_bound(p) > box_distance + 0.05,
            "{} vs {box_distance}",
            sphere.far_bound(p)
        );
        assert!(
            sphere.far_bound(p) > 0.9 * exact,
            "{} vs {exact}",
            sphere.far_bound(p)
        );
    }

    #[test]
    fn a_face_out_of_range_is_named() {
        let mut mesh = plane_mesh(1.0, 2);
        mesh.faces[3][1] = 99;
        let err = Clearance::whole(&mesh).err().expect("refused");
        assert!(
            matches!(
                err,
                PathError::BadFace {
                    face: 3,
                    vertex: 99,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn raise_reaches_the_target_and_not_much_more() {
        let mesh = plane_mesh(1.0, 4);
        let plane = Clearance::whole(&mesh).unwrap();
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
        let mesh = sphere_mesh(0.1, 32);
        let sphere = Clearance::whole(&mesh).unwrap();
        let p = sphere
            .raise([0.0, 0.0, -0.05], [0.0, 0.0, 1.0], 0.01)
            .unwrap();
        assert!(p[2] > 0.109 && sphere.signed(p) >= 0.01, "{p:?}");
    }

    /// The definition of the answer ([`crate::grid`]), by looking at every
    /// face.
    fn brute_force(mesh: &Mesh, p: [f64; 3]) -> Option<Projection> {
        let (lo, hi) = mesh.bounds().unwrap();
        let scale = lo.iter().chain(&hi).fold(0.0f64, |m, c| m.max(c.abs()));
        let slack = grid::slack(scale, p);
        let mut best = None;
        for f in 0..mesh.faces.len() {
            let bx = Aabb::of(&mesh.corners(f));
            if let Some(q) = grid::project(mesh, f as u32, &bx, p, slack)
                && grid::better(&q, best.as_ref())
            {
                best = Some(q);
            }
        }
        best
    }

    /// Checks `probe` for `p` against parry: the same face gives the same
    /// probe to the bit; parry may pick another face only at exactly the
    /// same cost (a tie), and then a higher face index.
    fn like_parry(
        mesh: &Mesh,
        parry: &ParryDistance,
        p: [f64; 3],
        probe: Probe,
    ) -> Result<(), String> {
        let (theirs, face) = parry.probe_face(p);
        let ours = brute_force(mesh, p).ok_or("no candidate")?;
        if ours.face == face {
            return (probe == theirs)
                .then_some(())
                .ok_or(format!("face {face}: {probe:?} vs parry {theirs:?}"));
        }
        let q = Vector::new(p[0], p[1], p[2]);
        let closest = Vector::new(theirs.closest[0], theirs.closest[1], theirs.closest[2]);
        let cost = (closest - q).length();
        let same_verdict = probe.inside == theirs.inside || probe.distance < 1e-12;
        if cost == ours.cost && ours.face < face && same_verdict {
            Ok(())
        } else {
            Err(format!(
                "face {} at {} vs parry's {face} at {cost}: {probe:?} vs {theirs:?}",
                ours.face, ours.cost
            ))
        }
    }

    /// A bumpy closed body with faces of uneven size (a sphere with a
    /// dent), and a box around part of it.
    fn bumpy() -> Mesh {
        let mut mesh = sphere_mesh(0.1, 20);
        for p in &mut mesh.positions {
            let bump = 1.0 + 0.2 * (7.0 * p[0] / 0.1).sin() * (5.0 * p[1] / 0.1).cos();
            *p = p.map(|c| c * bump);
        }
        mesh
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// The grid of a reach answers like the whole-mesh grid, which
        /// answers like looking at every face, and like parry unless two
        /// faces tie; points anywhere from deep inside to far outside.
        #[test]
        fn reach_whole_brute_force_and_parry_agree(
            centre in prop::array::uniform3(-0.12f64..0.12),
            half in 0.0f64..0.08,
            points in prop::collection::vec(prop::array::uniform3(-0.2f64..0.2), 40),
        ) {
            let mesh = bumpy();
            let reach = Aabb::around([centre], half).unwrap();
            let near = Clearance::near(&mesh, reach).unwrap();
            let whole = Clearance::whole(&mesh).unwrap();
            let tri = ParryDistance::new(&mesh);
            for p in points {
                let a = near.probe(p);
                let b = whole.probe(p);
                prop_assert_eq!(a, b, "reach vs whole at {:?}", p);
                let brute = brute_force(&mesh, p).unwrap();
                let closest = [brute.point.x, brute.point.y, brute.point.z];
                prop_assert_eq!(b.closest, closest, "whole vs every face at {:?}", p);
                if let Err(e) = like_parry(&mesh, &tri, p, b) {
                    prop_assert!(false, "at {:?}: {}", p, e);
                }
            }
        }
    }

    #[test]
    fn vertices_and_edges_get_the_whole_mesh_pseudo_normal() {
        // Points straight off the vertices and edge midpoints, where the
        // pseudo-normal of a vertex or an edge decides inside/outside, with
        // reaches that cut through the faces around them.
        let mesh = bumpy();
        let tri = ParryDistance::new(&mesh);
        let whole = Clearance::whole(&mesh).unwrap();
        let normals = mesh.vertex_normals();
        for (v, (&p, n)) in mesh.positions.iter().zip(&normals).enumerate().step_by(7) {
            let reach = Aabb::around([p], 0.004 * (v % 5) as f64).unwrap();
            let near = Clearance::near(&mesh, reach).unwrap();
            for s in [-0.003, -1e-6, 1e-6, 0.003] {
                let x = add_scaled(p, *n, s);
                let probe = near.probe(x);
                assert_eq!(probe, whole.probe(x), "vertex {v}, {s}");
                like_parry(&mesh, &tri, x, probe)
                    .unwrap_or_else(|e| panic!("vertex {v}, {s}: {e}"));
            }
        }
        for f in mesh.faces.iter().step_by(11) {
            let (a, b) = (mesh.positions[f[0] as usize], mesh.positions[f[1] as usize]);
            let mid = crate::geom::lerp(a, b, 0.5);
            let reach = Aabb::around([a], 0.0).unwrap();
            let near = Clearance::near(&mesh, reach).unwrap();
            let n = crate::geom::normalize(crate::geom::add(
                normals[f[0] as usize],
                normals[f[1] as usize],
            ));
            for s in [-0.002, 1e-7, 0.002] {
                let x = add_scaled(mid, n, s);
                let probe = near.probe(x);
                assert_eq!(probe, whole.probe(x), "edge of {f:?}, {s}");
                like_parry(&mesh, &tri, x, probe).unwrap_or_else(|e| panic!("edge of {f:?}: {e}"));
            }
        }
    }

    #[test]
    fn a_reach_around_the_strokes_needs_no_whole_mesh_grid() {
        let mesh = sphere_mesh(0.1, 40);
        let top = [0.0, 0.0, 0.1];
        let near = Clearance::near(&mesh, Aabb::around([top], 0.03).unwrap()).unwrap();
        // A point 1 cm above the sphere, well inside the reach.
        let d = near.signed([0.0, 0.0, 0.11]);
        assert!((d - 0.01).abs() < 1e-9, "{d}");
        assert!(!near.used_whole_mesh());
        // Far from the reach: answered from the whole mesh, the same way.
        let x = [0.0, 0.0, -0.13];
        assert_eq!(near.probe(x), Clearance::whole(&mesh).unwrap().probe(x));
        assert!(near.used_whole_mesh());
    }
}
