//! Analytic bodies and patterns with exact normals, for this crate's tests,
//! benchmarks and the engine's smoke tests while the `map` stage is being
//! written.
//!
//! Each body is a mapping from pattern coordinates `(u, v)` (metres) to a
//! surface point and its outward unit normal, plus a triangle mesh of the
//! same body (vertices on the analytic surface, so the faces lie at or
//! inside it). Surface points carry `face = 0`, `bary = [1, 0, 0]`: the
//! `spline` stage reads only positions and normals.

use std::f64::consts::{PI, TAU};

use parry3d_f64::math::Vector;
use parry3d_f64::query::{PointQueryWithLocation, Ray, RayCast};
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use robodraw_chart::{SurfacePoint, SurfaceStroke, SurfaceStrokes, UvPlacement};
use robodraw_mesh::Mesh;

use crate::clearance::{Probe, SignedDistance};
use crate::geom::{dist, dot};

/// An analytic body the pattern is wrapped onto.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Body {
    /// The plane `z = 0`, normal `+z`.
    Plane,
    /// Sphere of this radius about the origin; the pattern is centred on the
    /// north pole (azimuthal equidistant wrap).
    Sphere(f64),
    /// Cylinder of this radius about the `y` axis; the pattern's `u` wraps
    /// around it, centred on `+z`.
    Cylinder(f64),
}

impl Body {
    /// Surface point and outward unit normal at pattern coordinates `(u, v)`.
    pub fn map(&self, u: f64, v: f64) -> ([f64; 3], [f64; 3]) {
        match *self {
            Body::Plane => ([u, v, 0.0], [0.0, 0.0, 1.0]),
            Body::Sphere(r) => {
                let rho = u.hypot(v);
                let (theta, phi) = (rho / r, v.atan2(u));
                let n = [
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ];
                ([n[0] * r, n[1] * r, n[2] * r], n)
            }
            Body::Cylinder(r) => {
                let a = u / r;
                let n = [a.sin(), 0.0, a.cos()];
                ([r * n[0], v, r * n[2]], n)
            }
        }
    }

    /// A triangle mesh of the body, outward-oriented. `size` is the side of
    /// the plane patch or the length of the cylinder; `res` the resolution.
    pub fn mesh(&self, size: f64, res: usize) -> Mesh {
        match *self {
            Body::Plane => plane_mesh(size, res),
            Body::Sphere(r) => sphere_mesh(r, res),
            Body::Cylinder(r) => cylinder_mesh(r, size, res),
        }
    }

    /// Wraps 2D strokes (pattern metres) onto the body.
    pub fn wrap(&self, strokes: &[Vec<[f64; 2]>]) -> SurfaceStrokes {
        let strokes = strokes
            .iter()
            .enumerate()
            .map(|(i, s)| SurfaceStroke {
                pattern_stroke: i as u32,
                points: s
                    .iter()
                    .map(|&[u, v]| {
                        let (position, normal) = self.map(u, v);
                        SurfacePoint {
                            position,
                            normal,
                            face: 0,
                            bary: [1.0, 0.0, 0.0],
                            uv: [u, v],
                        }
                    })
                    .collect(),
                length_ratio: 1.0,
                max_corner_angle_error_deg: 0.0,
            })
            .collect();
        as_given(strokes)
    }
}

/// Where [`cast`] puts a pattern: the pattern's square of side 0.08 m
/// (as [`pattern`] makes it) is scaled to `size` and centred on `centre`
/// in the plane across object axis `axis`, then cast along `−axis`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cast {
    /// Centre of the pattern, m (object frame).
    pub centre: [f64; 3],
    /// The object axis (0, 1, 2) the mesh is seen from (from `+axis`).
    pub axis: usize,
    /// Side of the pattern's square on the mesh, m.
    pub size: f64,
}

/// Puts 2D strokes onto a real mesh by casting rays along `−cast.axis`: a
/// stand-in for the `map` stage on meshes without an analytic surface.
/// Normals are face normals (turned towards the ray's origin), so they jump
/// at every edge as they do on real input. Points whose ray misses the mesh
/// are dropped, then strokes with fewer than two points.
pub fn cast(mesh: &Mesh, strokes: &[Vec<[f64; 2]>], cast: Cast) -> SurfaceStrokes {
    let tri = TriMesh::new(
        mesh.positions
            .iter()
            .map(|p| Vector::new(p[0], p[1], p[2]))
            .collect(),
        mesh.faces.clone(),
    )
    .expect("a mesh with faces");
    let (a, b) = ((cast.axis + 1) % 3, (cast.axis + 2) % 3);
    let mut d = [0.0; 3];
    d[cast.axis] = -1.0;
    let hit = |u: f64, v: f64| {
        let mut o = cast.centre;
        o[a] += u / 0.08 * cast.size;
        o[b] += v / 0.08 * cast.size;
        o[cast.axis] += 10.0;
        let ray = Ray::new(Vector::new(o[0], o[1], o[2]), Vector::new(d[0], d[1], d[2]));
        let hit = tri.cast_local_ray_and_get_normal(&ray, 20.0, true)?;
        let t = hit.time_of_impact;
        let mut n = [hit.normal.x, hit.normal.y, hit.normal.z];
        if dot(n, d) > 0.0 {
            n = n.map(|c| -c);
        }
        Some(SurfacePoint {
            position: [o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t],
            normal: n,
            face: 0,
            bary: [1.0, 0.0, 0.0],
            uv: [u, v],
        })
    };
    let strokes = strokes
        .iter()
        .enumerate()
        .map(|(i, s)| SurfaceStroke {
            pattern_stroke: i as u32,
            points: s.iter().filter_map(|&[u, v]| hit(u, v)).collect(),
            length_ratio: 1.0,
            max_corner_angle_error_deg: 0.0,
        })
        .filter(|s| s.points.len() > 1)
        .collect();
    as_given(strokes)
}

/// Surface strokes of `(position, normal)` points, as a fixture places
/// them by hand (stroke `i` from pattern stroke `i`).
pub fn by_hand(strokes: &[Vec<([f64; 3], [f64; 3])>]) -> SurfaceStrokes {
    let strokes = strokes
        .iter()
        .enumerate()
        .map(|(i, s)| SurfaceStroke {
            pattern_stroke: i as u32,
            points: s
                .iter()
                .map(|&(position, normal)| SurfacePoint {
                    position,
                    normal,
                    face: 0,
                    bary: [1.0, 0.0, 0.0],
                    uv: [0.0, 0.0],
                })
                .collect(),
            length_ratio: 1.0,
            max_corner_angle_error_deg: 0.0,
        })
        .collect();
    as_given(strokes)
}

/// Surface strokes placed as given on chart 0.
fn as_given(strokes: Vec<SurfaceStroke>) -> SurfaceStrokes {
    SurfaceStrokes {
        chart: 0,
        placement: UvPlacement::IDENTITY,
        strokes,
        fit: robodraw_chart::FitReport::AS_GIVEN,
        method: robodraw_chart::FlattenMethod::Lscm,
        distortion: Vec::new(),
        corner_angle_error_p99: Default::default(),
    }
}

/// Distances from parry's `TriMesh` with pseudo-normals (a BVH over the
/// whole mesh), as `spline` computed them before [`crate::clearance`]: the
/// reference the tests and benchmarks compare against.
pub struct ParryDistance {
    tri: TriMesh,
    diagonal: f64,
}

impl ParryDistance {
    /// Builds the BVH and the pseudo-normals of the whole mesh.
    pub fn new(mesh: &Mesh) -> Self {
        let v = mesh
            .positions
            .iter()
            .map(|p| Vector::new(p[0], p[1], p[2]))
            .collect();
        let tri = TriMesh::with_flags(v, mesh.faces.clone(), TriMeshFlags::ORIENTED)
            .expect("a mesh with faces");
        let (lo, hi) = mesh.bounds().expect("a mesh with vertices");
        Self {
            tri,
            diagonal: dist(lo, hi),
        }
    }

    /// The probe and the index of the face parry answered with.
    pub fn probe_face(&self, p: [f64; 3]) -> (Probe, u32) {
        let q = Vector::new(p[0], p[1], p[2]);
        let (proj, (face, _)) = self.tri.project_local_point_and_get_location(q, false);
        let closest = [proj.point.x, proj.point.y, proj.point.z];
        let probe = Probe {
            distance: dist(p, closest),
            inside: proj.is_inside,
            closest,
        };
        (probe, face)
    }
}

impl SignedDistance for ParryDistance {
    fn probe(&self, p: [f64; 3]) -> Probe {
        self.probe_face(p).0
    }

    fn diagonal(&self) -> f64 {
        self.diagonal
    }
}

/// Square grid `size × size` in `z = 0` centred on the origin, `res × res`
/// cells, faces counter-clockwise seen from `+z`.
pub fn plane_mesh(size: f64, res: usize) -> Mesh {
    grid(res, res, |i, j| {
        let (u, v) = (i as f64 / res as f64 - 0.5, j as f64 / res as f64 - 0.5);
        [u * size, v * size, 0.0]
    })
}

/// UV sphere of radius `r` with `res` rings and `2 res` segments.
pub fn sphere_mesh(r: f64, res: usize) -> Mesh {
    let (rings, segs) = (res.max(3), 2 * res.max(3));
    let mut positions = vec![[0.0, 0.0, r]];
    for i in 1..rings {
        let theta = PI * i as f64 / rings as f64;
        for j in 0..segs {
            let phi = TAU * j as f64 / segs as f64;
            positions.push([
                r * theta.sin() * phi.cos(),
                r * theta.sin() * phi.sin(),
                r * theta.cos(),
            ]);
        }
    }
    positions.push([0.0, 0.0, -r]);
    let south = (positions.len() - 1) as u32;
    let at = |i: usize, j: usize| (1 + (i - 1) * segs + j % segs) as u32;
    let mut faces = Vec::new();
    for j in 0..segs {
        faces.push([0, at(1, j), at(1, j + 1)]);
        faces.push([south, at(rings - 1, j + 1), at(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segs {
            faces.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            faces.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    Mesh { positions, faces }
}

/// Open tube of radius `r` about the `y` axis, `length` long, centred on the
/// origin, `4 res` segments around and `res` rings along.
pub fn cylinder_mesh(r: f64, length: f64, res: usize) -> Mesh {
    let around = 4 * res;
    grid(around, res, |i, j| {
        let a = TAU * i as f64 / around as f64;
        [
            r * a.sin(),
            (j as f64 / res as f64 - 0.5) * length,
            r * a.cos(),
        ]
    })
}

/// Closed box from `lo` to `hi`, `res × res` cells a side, faces pointing
/// out.
pub fn box_mesh(lo: [f64; 3], hi: [f64; 3], res: usize) -> Mesh {
    let mut mesh = Mesh {
        positions: Vec::new(),
        faces: Vec::new(),
    };
    for k in 0..3 {
        for outward in [true, false] {
            // (u, v, k) right-handed for the + side, swapped for the − side.
            let (u, v) = if outward {
                ((k + 1) % 3, (k + 2) % 3)
            } else {
                ((k + 2) % 3, (k + 1) % 3)
            };
            let side = grid(res, res, |i, j| {
                let mut p = [0.0; 3];
                p[u] = lo[u] + (hi[u] - lo[u]) * i as f64 / res as f64;
                p[v] = lo[v] + (hi[v] - lo[v]) * j as f64 / res as f64;
                p[k] = if outward { hi[k] } else { lo[k] };
                p
            });
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(side.positions);
            mesh.faces
                .extend(side.faces.iter().map(|f| f.map(|i| i + base)));
        }
    }
    dedupe_seam(&mut mesh);
    mesh
}

/// A `nu × nv` grid of quads split in two, vertices from `at(i, j)`; the
/// orientation is counter-clockwise in `(i, j)`.
fn grid(nu: usize, nv: usize, at: impl Fn(usize, usize) -> [f64; 3]) -> Mesh {
    let mut positions = Vec::with_capacity((nu + 1) * (nv + 1));
    for j in 0..=nv {
        for i in 0..=nu {
            positions.push(at(i, j));
        }
    }
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let mut faces = Vec::with_capacity(2 * nu * nv);
    for j in 0..nv {
        for i in 0..nu {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mut mesh = Mesh { positions, faces };
    dedupe_seam(&mut mesh);
    mesh
}

/// Merges vertices at the same position (the seam of a closed grid) so the
/// mesh is watertight where the body is.
fn dedupe_seam(mesh: &mut Mesh) {
    let mut remap: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    let mut kept: Vec<[f64; 3]> = Vec::with_capacity(mesh.positions.len());
    let mut keys: Vec<(i64, i64, i64, u32)> = Vec::new();
    let key = |p: [f64; 3]| {
        (
            (p[0] * 1e9).round() as i64,
            (p[1] * 1e9).round() as i64,
            (p[2] * 1e9).round() as i64,
        )
    };
    let mut order: Vec<usize> = (0..mesh.positions.len()).collect();
    order.sort_by_key(|&i| key(mesh.positions[i]));
    for i in order {
        let k = key(mesh.positions[i]);
        match keys.last() {
            Some(&(a, b, c, id)) if (a, b, c) == k => remap[i] = id,
            _ => {
                let id = kept.len() as u32;
                kept.push(mesh.positions[i]);
                keys.push((k.0, k.1, k.2, id));
                remap[i] = id;
            }
        }
    }
    mesh.positions = kept;
    for f in &mut mesh.faces {
        *f = f.map(|v| remap[v as usize]);
    }
}

/// A mixed pattern inside a square of side about 0.08 m centred on the
/// origin: `strokes` strokes of `points` points each, alternately wavy lines,
/// circles and spirals, in a deliberately scattered order.
pub fn pattern(strokes: usize, points: usize) -> Vec<Vec<[f64; 2]>> {
    let points = points.max(2);
    (0..strokes)
        .map(|k| {
            let row = (k * 7) % strokes.max(1);
            let v0 = -0.04 + 0.08 * (row as f64 + 0.5) / strokes as f64;
            (0..points)
                .map(|i| {
                    let t = i as f64 / (points - 1) as f64;
                    match k % 3 {
                        0 => [-0.04 + 0.08 * t, v0 + 0.003 * (TAU * 3.0 * t).sin()],
                        1 => {
                            let r = 0.25 * 0.08 / strokes as f64 + 0.002;
                            [
                                0.02 * (k as f64 / strokes as f64 - 0.5) + r * (TAU * t).cos(),
                                v0 + r * (TAU * t).sin(),
                            ]
                        }
                        _ => {
                            let r = 0.001 + 0.004 * t;
                            [
                                -0.01 + r * (TAU * 2.0 * t).cos(),
                                v0 + r * (TAU * 2.0 * t).sin(),
                            ]
                        }
                    }
                })
                .collect()
        })
        .collect()
}

/// [`pattern`] on the plane.
pub fn plane_pattern(strokes: usize, points: usize) -> SurfaceStrokes {
    Body::Plane.wrap(&pattern(strokes, points))
}

/// `lines` parallel lines across a square of side `size`, all drawn left to
/// right, listed in a scattered order (a worst case for the given order).
pub fn hatching(lines: usize, size: f64, points: usize) -> SurfaceStrokes {
    let strokes: Vec<Vec<[f64; 2]>> = (0..lines)
        .map(|k| {
            let row = (k * 5) % lines;
            let v = size * (row as f64 / lines as f64 - 0.5);
            (0..points)
                .map(|i| [size * (i as f64 / (points - 1) as f64 - 0.5), v])
                .collect()
        })
        .collect();
    Body::Plane.wrap(&strokes)
}

/// The check bench's trajectory: [`plane_pattern`]`(3, 60)` on a 0.2 m
/// plane, timed with the defaults, 0.55 m in front of an iiwa's base and
/// 0.05 m above it (reachable, about 4,200 check samples at 5 ms).
pub fn plane_trajectory() -> crate::Trajectory {
    let mesh = Body::Plane.mesh(0.2, 20);
    let curves = crate::spline(
        &plane_pattern(3, 60),
        &mesh,
        &crate::SplineConfig::default(),
    )
    .expect("the plane pattern splines");
    let timed = crate::timing(&curves, &crate::TimingConfig::default()).expect("and is timed");
    let pose = nalgebra::Isometry3::translation(0.55, 0.0, 0.05);
    crate::transform(&timed, &pose)
}
