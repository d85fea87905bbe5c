//! Travels around the object (issue 13, part 2): where a transition raised
//! along the normals cannot be kept clear of the mesh (a long hop over a
//! ridge, across a thin wall, out of a deep concave region), the pen goes
//! out of the object's convex bound and along its outside instead.
//!
//! Design:
//! - **The bound.** [`Hull`] is the object's discrete-orientation polytope:
//!   for each of [`DIRECTIONS`] fixed unit directions `nᵢ` (the six axes and
//!   a Fibonacci sphere) the support `hᵢ = max nᵢ·v` over the vertices the
//!   faces use. It contains the convex hull of the mesh, so a point `x` is
//!   at least `max(nᵢ·x − hᵢ)` from every face: outside the polytope grown
//!   by `c` (every plane moved out by `c`), the mesh is at least `c` away.
//!   Unlike an exact convex hull it is never degenerate (a flat mesh gives a
//!   slab), costs `O(DIRECTIONS · vertices)` and is the same on every run.
//! - **The way round.** From the stroke end `P` the pen rises along its
//!   normal `n` until it leaves the polytope grown by `lift` (a ray from
//!   inside a convex set leaves it once and never comes back), goes along
//!   the grown polytope's boundary — points `c₀ + ρ(r)·r` for directions `r`
//!   on the great circle between the two exit points as seen from the
//!   vertex mean `c₀`, `ρ(r)` the distance from `c₀` to the boundary along
//!   `r` (a convex set is star-shaped about an inner point) — and comes
//!   down to the next start along its normal.
//! - **Which way.** The great circle is the one through the exit points
//!   that passes on the side the two strokes face (`n + m`), so the pen goes
//!   over the object as seen from where it draws rather than under it; when
//!   the strokes face opposite ways that side is unknown and the shorter
//!   arc is taken.
//! - **The pen.** On the boundary the pen axis points away from `c₀`, so
//!   the whole pen lies outside the grown polytope (the ray from `c₀`
//!   through the tip leaves it once); next to the exit points it turns from
//!   the stroke's normal to that direction over the first and last quarter
//!   of the arc. The spline through these keys is then checked as every
//!   travel is (tip and pen, see `spline`), so the construction needs no
//!   proof of its own.

use robodraw_mesh::Mesh;

use crate::geom::{
    add_scaled, dist, dot, norm, normalize, reference_perpendicular, scale, slerp_dir,
};

/// Directions of the bounding polytope: the six axes and a Fibonacci
/// sphere of the rest. 128 planes bound a smooth convex shape to within
/// about 0.3 % of its size.
pub const DIRECTIONS: usize = 128;

/// The object's bounding polytope (see the module documentation).
#[derive(Clone, Debug)]
pub struct Hull {
    /// Unit plane normals and supports: the mesh lies in `n·x ≤ h` for each.
    planes: Vec<([f64; 3], f64)>,
    /// Mean of the vertices the faces use: inside the polytope.
    center: [f64; 3],
}

impl Hull {
    /// The polytope of the vertices the faces use (unreferenced vertices are
    /// not part of the object); `None` without faces.
    pub fn of(mesh: &Mesh) -> Option<Self> {
        let mut used = vec![false; mesh.positions.len()];
        for f in &mesh.faces {
            for &v in f {
                if let Some(u) = used.get_mut(v as usize) {
                    *u = true;
                }
            }
        }
        let vertices: Vec<[f64; 3]> = mesh
            .positions
            .iter()
            .zip(&used)
            .filter(|&(p, &u)| u && p.iter().all(|c| c.is_finite()))
            .map(|(&p, _)| p)
            .collect();
        if vertices.is_empty() {
            return None;
        }
        let k = 1.0 / vertices.len() as f64;
        let center = vertices.iter().fold([0.0; 3], |c, &v| add_scaled(c, v, k));
        let planes = directions()
            .into_iter()
            .map(|n| {
                let h = vertices
                    .iter()
                    .map(|&v| dot(n, v))
                    .fold(f64::NEG_INFINITY, f64::max);
                (n, h)
            })
            .collect();
        Some(Self { planes, center })
    }

    /// A lower bound of the distance from `x` to the mesh where positive:
    /// how far `x` lies beyond the farthest plane.
    pub fn excess(&self, x: [f64; 3]) -> f64 {
        self.planes
            .iter()
            .map(|&(n, h)| dot(n, x) - h)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Distance along unit `dir` from `from` (inside the polytope grown by
    /// `grow`) to that polytope's boundary.
    pub fn exit(&self, from: [f64; 3], dir: [f64; 3], grow: f64) -> f64 {
        self.planes
            .iter()
            .filter(|(n, _)| dot(*n, dir) > 1e-12)
            .map(|&(n, h)| (h + grow - dot(n, from)) / dot(n, dir))
            .fold(f64::INFINITY, f64::min)
            .max(0.0)
    }

    /// Keys of the way round from `p` (normal `n`) to `q` (normal `m`),
    /// the polytope grown by `lift`: the tip positions and pen-up
    /// directions from the first exit point to the last, both included.
    /// `spacing` bounds the distance and `max_turn` the turn of the pen
    /// between keys.
    pub fn way_round(&self, ends: WayEnds, lift: f64, spacing: f64, max_turn: f64) -> Vec<WayKey> {
        let WayEnds { p, n, q, m } = ends;
        let ep = add_scaled(p, n, self.exit(p, n, lift).max(lift));
        let eq = add_scaled(q, m, self.exit(q, m, lift).max(lift));
        let (a, b) = (self.direction(ep), self.direction(eq));
        let arc = Self::arc(a, b, add_scaled(n, m, 1.0));
        let at = |t: f64| {
            let r = arc.at(t);
            (
                add_scaled(self.center, r, self.exit(self.center, r, lift)),
                r,
            )
        };
        let turn = |u: [f64; 3], v: [f64; 3]| dot(u, v).clamp(-1.0, 1.0).acos();
        // Enough keys for the length of the way and for the pen's turn: in
        // the first quarter `up = slerp(n, r(t), 4t)` turns at most
        // 4·(∠(n, a) + t·|arc|) + |arc| ≤ 4∠(n, a) + 2|arc| per unit t
        // (likewise in the last), along the rest at |arc|.
        let length = (0..16)
            .map(|k| dist(at(k as f64 / 16.0).0, at((k + 1) as f64 / 16.0).0))
            .sum::<f64>();
        let turning = 4.0 * turn(n, a).max(turn(b, m)) + 2.0 * arc.angle.abs();
        let count = ((length / spacing).max(turning / max_turn).ceil() as usize).max(4);
        let mut keys = vec![WayKey { p: ep, up: n }];
        for k in 1..count {
            let t = k as f64 / count as f64;
            let (x, r) = at(t);
            // Turn from the stroke's normal to the outward direction over
            // the first quarter, and back to the next normal over the last.
            let up = if t < 0.5 {
                slerp_dir(n, r, (4.0 * t).min(1.0), reference_perpendicular(n))
            } else {
                slerp_dir(m, r, (4.0 * (1.0 - t)).min(1.0), reference_perpendicular(m))
            };
            keys.push(WayKey { p: x, up });
        }
        keys.push(WayKey { p: eq, up: m });
        keys
    }

    /// Unit direction from the centre to `x`.
    fn direction(&self, x: [f64; 3]) -> [f64; 3] {
        let d = add_scaled(x, self.center, -1.0);
        if norm(d) > 0.0 {
            normalize(d)
        } else {
            [0.0, 0.0, 1.0]
        }
    }

    /// The arc of a great circle from `a` to `b` that passes on the side
    /// of `facing`: the short arc unless it turns away from `facing` (then
    /// the long one); for opposite `a`, `b` the circle through `facing`.
    fn arc(a: [f64; 3], b: [f64; 3], facing: [f64; 3]) -> Arc {
        let c = dot(a, b).clamp(-1.0, 1.0);
        let theta = c.acos();
        let off = add_scaled(b, a, -c);
        if norm(off) < 1e-9 {
            let f = add_scaled(facing, a, -dot(facing, a));
            let perp = if norm(f) > 1e-6 && c < 0.0 {
                normalize(f)
            } else {
                reference_perpendicular(a)
            };
            return Arc {
                a,
                perp,
                angle: theta,
            };
        }
        let perp = normalize(off);
        let mid = add_scaled(a, b, 1.0);
        let angle = if norm(facing) < 0.2 || dot(mid, facing) >= 0.0 {
            theta
        } else {
            theta - 2.0 * std::f64::consts::PI
        };
        Arc { a, perp, angle }
    }
}

/// Part of a great circle: `a` turned towards `perp` by `angle · t`.
#[derive(Clone, Copy, Debug)]
struct Arc {
    a: [f64; 3],
    perp: [f64; 3],
    angle: f64,
}

impl Arc {
    fn at(&self, t: f64) -> [f64; 3] {
        let (s, c) = (self.angle * t).sin_cos();
        normalize(add_scaled(scale(self.a, c), self.perp, s))
    }
}

/// The two stroke ends a way round joins, with their unit normals.
#[derive(Clone, Copy, Debug)]
pub struct WayEnds {
    /// Where the pen leaves the surface.
    pub p: [f64; 3],
    /// Normal there.
    pub n: [f64; 3],
    /// Where the pen comes down.
    pub q: [f64; 3],
    /// Normal there.
    pub m: [f64; 3],
}

/// A key of the way round: tip position and the direction the pen points
/// away from the tip (its axis, up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WayKey {
    /// Tip position.
    pub p: [f64; 3],
    /// Unit direction from the tip up the pen.
    pub up: [f64; 3],
}

/// The six axes, then a Fibonacci sphere for the rest, as unit vectors.
fn directions() -> Vec<[f64; 3]> {
    let mut d = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let k = DIRECTIONS - d.len();
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for i in 0..k {
        let z = 1.0 - (2 * i + 1) as f64 / k as f64;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * i as f64;
        d.push([r * phi.cos(), r * phi.sin(), z]);
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{box_mesh, sphere_mesh};

    #[test]
    fn the_polytope_holds_every_vertex_the_faces_use_and_no_other() {
        let mut mesh = sphere_mesh(0.05, 12);
        // An unreferenced vertex far out is not part of the object.
        mesh.positions.push([1.0, 0.0, 0.0]);
        let hull = Hull::of(&mesh).unwrap();
        for v in &mesh.positions[..mesh.positions.len() - 1] {
            assert!(hull.excess(*v) <= 1e-15, "{v:?}: {}", hull.excess(*v));
        }
        // Its planes touch the sphere: a point 1 cm out along an axis is
        // about 1 cm beyond them.
        assert!((hull.excess([0.06, 0.0, 0.0]) - 0.01).abs() < 1e-9);
        assert!(hull.excess([1.0, 0.0, 0.0]) > 0.9);
        assert!(Hull::of(&crate::fixtures::plane_mesh(0.1, 2)).is_some());
    }

    #[test]
    fn the_way_round_lies_on_the_grown_polytope_with_the_pen_outside() {
        let mesh = box_mesh([-0.002, -0.03, 0.0], [0.002, 0.03, 0.06], 4);
        let hull = Hull::of(&mesh).unwrap();
        let (lift, pen) = (0.01, 0.15);
        let ends = WayEnds {
            p: [-0.002, 0.0, 0.045],
            n: [-1.0, 0.0, 0.0],
            q: [0.002, 0.0, 0.045],
            m: [1.0, 0.0, 0.0],
        };
        let way = hull.way_round(ends, lift, 0.005, 10f64.to_radians());
        assert!(way.len() > 10);
        for (k, w) in way.iter().enumerate() {
            assert!(
                (hull.excess(w.p) - lift).abs() < 1e-12,
                "key {k} at {:?}",
                w.p
            );
            assert!((norm(w.up) - 1.0).abs() < 1e-12);
            // The pen, up its axis, never comes back into the polytope.
            for j in 0..=30 {
                let x = add_scaled(w.p, w.up, pen * j as f64 / 30.0);
                assert!(hull.excess(x) >= lift - 1e-12, "key {k}, pen at {j}/30");
            }
        }
        // Over the top, and no key turns the pen by more than asked.
        assert!(way.iter().any(|w| w.p[2] > 0.06 + 0.99 * lift));
        for pair in way.windows(2) {
            let turn = dot(pair[0].up, pair[1].up).clamp(-1.0, 1.0).acos();
            assert!(turn <= 10f64.to_radians() + 1e-9, "turn {turn}");
            assert!(dist(pair[0].p, pair[1].p) <= 0.005 + 1e-9);
        }
    }

    #[test]
    fn the_way_round_passes_on_the_side_the_strokes_face() {
        // Two ends on the bottom half of a sphere, both facing down-ish and
        // sideways: the short arc between their exits goes under; with the
        // strokes facing up, the way goes over the top instead.
        let mesh = sphere_mesh(0.05, 16);
        let hull = Hull::of(&mesh).unwrap();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let way = |n: [f64; 3], m: [f64; 3]| {
            let ends = WayEnds {
                p: scale([-s, 0.0, -s], 0.05),
                n,
                q: scale([s, 0.0, -s], 0.05),
                m,
            };
            hull.way_round(ends, 0.01, 0.005, 0.2)
        };
        let lowest = |w: &[WayKey]| w.iter().map(|k| k.p[2]).fold(f64::INFINITY, f64::min);
        let highest = |w: &[WayKey]| w.iter().map(|k| k.p[2]).fold(f64::NEG_INFINITY, f64::max);
        let under = way([-s, 0.0, -s], [s, 0.0, -s]);
        assert!(lowest(&under) < -0.055, "the short way, under");
        let over = way([-s, 0.0, s], [s, 0.0, s]);
        assert!(highest(&over) > 0.055, "round the top");
        assert!(lowest(&over) > -0.05);
    }
}
