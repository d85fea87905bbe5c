//! The example bodies robodraw makes with its own code, so tests and example
//! jobs need no third-party meshes. They stand in for the two objects of the
//! thesis's experiments (chapter 5): a whiteboard (§5.2.3) and a 3D-printed
//! rabbit (Fig. 1.1, 5.1; its segmentation in Fig. 3.2). Both are in metres, z up, standing on
//! `z = 0`; `examples/rabbit.obj` and `examples/whiteboard.obj` are these
//! meshes written by [`crate::write_obj`] in millimetres.
//!
//! Both generators use only `+ − × ÷` and `sqrt` (correctly rounded
//! everywhere), never `sin`, `exp` or other library functions whose last bit
//! differs between platforms, and round positions to whole micrometres, so
//! the committed files are reproducible bit for bit.

use fast_surface_nets::ndshape::{RuntimeShape, Shape};
use fast_surface_nets::{SurfaceNetsBuffer, surface_nets};

use crate::mesh::{Mesh, cross, dot, norm, sub};

/// A sitting rabbit about 150 mm tall: body, head, snout, two ears and a
/// tail, each an ellipsoid, joined by smooth unions and cut flat at `z = 0`
/// so it stands on a table (the ears are flattened capsules). Closed, genus 0, manifold, outward-oriented
/// (all checked by the crate's tests).
///
/// The implicit body is polygonised by Naive Surface Nets
/// (`fast-surface-nets`) on a [`RABBIT_GRID`] grid: dual contouring keeps
/// triangles well shaped, and at this spacing every part (the ears are the
/// thinnest, 9 mm) spans several cells, which is what keeps surface nets
/// from joining two sheets in one cell (the way it makes non-manifold
/// vertices). The result is cleaned by [`crate::clean`], which also turns
/// its normals outward.
pub fn rabbit() -> Mesh {
    let body = Rabbit::new();
    let mut raw = polygonise(&body, RABBIT_GRID);
    relax_onto(&body, &mut raw, RELAX_ROUNDS);
    for p in &mut raw.positions {
        *p = p.map(|c| (c * 1e6).round() / 1000.0 * 0.001);
    }
    crate::clean(&raw)
        .expect("the rabbit polygonises to a valid mesh")
        .mesh
}

/// Rounds of [`relax_onto`] applied to the rabbit.
const RELAX_ROUNDS: usize = 3;

/// Grid spacing used to polygonise the rabbit, m.
pub const RABBIT_GRID: f64 = 0.002;

/// A whiteboard: a flat plate `WHITEBOARD_SIZE` (600 × 400 × 20 mm), centred
/// on the z axis with its bottom on `z = 0`. The top face, the one to draw
/// on, is a regular grid of 5 mm squares split along one diagonal; the
/// bottom is a 20 mm grid and each side a strip that joins the two
/// spacings, so the box is closed and manifold with sharp 90° edges for
/// segmentation to cut along.
pub fn whiteboard() -> Mesh {
    Plate {
        size_mm: [600, 400, 20],
        top_mm: 5,
        bottom_mm: 20,
    }
    .mesh()
}

/// Outer size of [`whiteboard`], m.
pub const WHITEBOARD_SIZE: [f64; 3] = [0.6, 0.4, 0.02];

/// A closed box whose top and bottom are grids of different spacing.
struct Plate {
    size_mm: [i64; 3],
    /// Grid spacing of the top face; divides the bottom spacing.
    top_mm: i64,
    /// Grid spacing of the bottom face; divides the plate's length and width.
    bottom_mm: i64,
}

impl Plate {
    fn mesh(&self) -> Mesh {
        let [sx, sy, sz] = self.size_mm;
        let (nt, nb) = (
            [sx / self.top_mm, sy / self.top_mm],
            [sx / self.bottom_mm, sy / self.bottom_mm],
        );
        let mm = |v: i64| v as f64 * 0.001;
        let mut positions = Vec::new();
        let mut grid = |n: [i64; 2], step: i64, z: i64| {
            let first = positions.len() as u32;
            for j in 0..=n[1] {
                for i in 0..=n[0] {
                    positions.push([mm(i * step - sx / 2), mm(j * step - sy / 2), mm(z)]);
                }
            }
            move |i: i64, j: i64| first + (j * (n[0] + 1) + i) as u32
        };
        let top = grid(nt, self.top_mm, sz);
        let bottom = grid(nb, self.bottom_mm, 0);

        let mut faces = Vec::new();
        for (n, at, up) in [
            (nt, &top as &dyn Fn(i64, i64) -> u32, true),
            (nb, &bottom, false),
        ] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                    // Counter-clockwise seen from outside: from above on top.
                    if up {
                        faces.extend([[a, b, c], [a, c, d]]);
                    } else {
                        faces.extend([[a, c, b], [a, d, c]]);
                    }
                }
            }
        }
        // Sides: walk the rim counter-clockwise seen from above; each bottom
        // segment b0 → b1 meets `ratio` top segments t0 → … → t_ratio.
        let ratio = (self.bottom_mm / self.top_mm) as usize;
        let rim_b = rim(nb, &bottom);
        let rim_t = rim(nt, &top);
        for s in 0..rim_b.len() {
            let (b0, b1) = (rim_b[s], rim_b[(s + 1) % rim_b.len()]);
            let t = |k: usize| rim_t[(ratio * s + k) % rim_t.len()];
            // Outward = walking direction × up, so (b0, t_k+1, t_k) faces out.
            let half = ratio / 2;
            for k in 0..half {
                faces.push([b0, t(k + 1), t(k)]);
            }
            faces.push([b0, b1, t(half)]);
            for k in half..ratio {
                faces.push([b1, t(k + 1), t(k)]);
            }
        }
        Mesh { positions, faces }
    }
}

/// Boundary vertices of an `n[0] × n[1]` grid, counter-clockwise from (0, 0).
fn rim(n: [i64; 2], at: &dyn Fn(i64, i64) -> u32) -> Vec<u32> {
    let mut out = Vec::new();
    out.extend((0..n[0]).map(|i| at(i, 0)));
    out.extend((0..n[1]).map(|j| at(n[0], j)));
    out.extend((1..=n[0]).rev().map(|i| at(i, n[1])));
    out.extend((1..=n[1]).rev().map(|j| at(0, j)));
    out
}

/// A field that is negative inside the body, zero on its surface and about
/// the distance to the surface near it, m.
trait Implicit {
    fn value(&self, p: [f64; 3]) -> f64;
    /// A box containing the body, `(min, max)`, m.
    fn bounds(&self) -> ([f64; 3], [f64; 3]);
}

/// Surface nets of `field` on a grid of spacing `h`; not yet cleaned.
fn polygonise(field: &dyn Implicit, h: f64) -> Mesh {
    let (lo, hi) = field.bounds();
    // Two empty cells of margin; the origin is offset by an odd fraction of a
    // cell so no sample lies exactly on the flat base or a symmetry plane.
    let origin = lo.map(|c| c - 2.37 * h);
    let dims = [0, 1, 2].map(|k| ((hi[k] - origin[k]) / h).ceil() as u32 + 3);
    let shape = RuntimeShape::<u32, 3>::new(dims);
    let mut sdf = vec![0f32; shape.usize()];
    for (i, s) in sdf.iter_mut().enumerate() {
        let [x, y, z] = shape.delinearize(i as u32);
        let p = [
            origin[0] + h * f64::from(x),
            origin[1] + h * f64::from(y),
            origin[2] + h * f64::from(z),
        ];
        // In cells, so f32 keeps its precision relative to the grid.
        *s = (field.value(p) / h) as f32;
    }
    let mut buf = SurfaceNetsBuffer::default();
    surface_nets(&sdf, &shape, [0; 3], dims.map(|d| d - 1), &mut buf);
    Mesh {
        positions: buf
            .positions
            .iter()
            .map(|q| [0, 1, 2].map(|k| origin[k] + h * f64::from(q[k])))
            .collect(),
        faces: buf
            .indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
    }
}

/// Improves the triangles surface nets makes and puts the vertices on the
/// surface: each round moves every vertex halfway to the mean of its
/// neighbours (Laplacian relaxation, which evens out triangle shapes), then
/// projects it back onto the zero set of `field` by two Newton steps
/// `p ← p − f ∇f / |∇f|²` (surface nets vertices are averages of edge
/// crossings, so they lie up to a fraction of a cell off the surface).
fn relax_onto(field: &dyn Implicit, mesh: &mut Mesh, rounds: usize) {
    let topo = crate::Topology::new(mesh);
    for _ in 0..rounds {
        let mut sum = vec![[0.0; 3]; mesh.positions.len()];
        let mut count = vec![0u32; mesh.positions.len()];
        for &[a, b] in &topo.edges {
            let (a, b) = (a as usize, b as usize);
            let (pa, pb) = (mesh.positions[a], mesh.positions[b]);
            sum[a] = [0, 1, 2].map(|k| sum[a][k] + pb[k]);
            sum[b] = [0, 1, 2].map(|k| sum[b][k] + pa[k]);
            count[a] += 1;
            count[b] += 1;
        }
        for (v, p) in mesh.positions.iter_mut().enumerate() {
            let n = f64::from(count[v]);
            let mut q = [0, 1, 2].map(|k| 0.5 * (p[k] + sum[v][k] / n));
            for _ in 0..2 {
                q = newton_step(field, q);
            }
            *p = q;
        }
    }
}

/// One Newton step towards the zero set, gradient by central differences.
fn newton_step(field: &dyn Implicit, p: [f64; 3]) -> [f64; 3] {
    const H: f64 = 1e-6;
    let f = field.value(p);
    let g = [0, 1, 2].map(|k| {
        let (mut a, mut b) = (p, p);
        a[k] += H;
        b[k] -= H;
        (field.value(a) - field.value(b)) / (2.0 * H)
    });
    let g2 = dot(g, g);
    if g2 == 0.0 {
        p
    } else {
        [0, 1, 2].map(|k| p[k] - f * g[k] / g2)
    }
}

/// An ellipsoid with semi-axes `radii` along the orthonormal `axes`.
struct Ellipsoid {
    centre: [f64; 3],
    axes: [[f64; 3]; 3],
    radii: [f64; 3],
}

impl Ellipsoid {
    fn aligned(centre: [f64; 3], radii: [f64; 3]) -> Ellipsoid {
        Ellipsoid {
            centre,
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            radii,
        }
    }

    /// Quílez's distance bound `k0 (k0 − 1) / k1`, with `k0 = |p/r|` and
    /// `k1 = |p/r²|` in the ellipsoid's frame: exact on the surface, close to
    /// the distance near it, and cheap.
    /// Axis-aligned box around the ellipsoid.
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let half = [0, 1, 2].map(|k| norm([0, 1, 2].map(|i| self.radii[i] * self.axes[i][k])));
        (
            [0, 1, 2].map(|k| self.centre[k] - half[k]),
            [0, 1, 2].map(|k| self.centre[k] + half[k]),
        )
    }

    fn value(&self, p: [f64; 3]) -> f64 {
        let d = sub(p, self.centre);
        let local = self.axes.map(|a| dot(d, a));
        let k0 = norm([0, 1, 2].map(|k| local[k] / self.radii[k]));
        let k1 = norm([0, 1, 2].map(|k| local[k] / (self.radii[k] * self.radii[k])));
        if k1 == 0.0 {
            return -self.radii.iter().fold(f64::INFINITY, |m, &r| m.min(r));
        }
        k0 * (k0 - 1.0) / k1
    }
}

/// A capsule (segment of `length` along `axes[0]` from `base`, swept by a
/// disc) flattened to an elliptic cross-section with semi-axes `radii` along
/// `axes[1]` and `axes[2]`. Its rounded end keeps a curvature radius of
/// `radii[1]² / radii[0]`, well above the grid spacing, where an ellipsoid
/// of the same length would come to a point finer than the triangles.
struct FlatCapsule {
    base: [f64; 3],
    axes: [[f64; 3]; 3],
    length: f64,
    radii: [f64; 2],
}

impl FlatCapsule {
    /// Distance to a round capsule in coordinates where the thin axis is
    /// stretched to the wide one, scaled back by the thin/wide ratio: zero on
    /// the surface, a bound on the distance elsewhere.
    fn value(&self, p: [f64; 3]) -> f64 {
        let d = sub(p, self.base);
        let [l, w, t] = self.axes.map(|a| dot(d, a));
        let stretch = self.radii[0] / self.radii[1];
        let along = l.clamp(0.0, self.length);
        (norm([l - along, w, t * stretch]) - self.radii[0]) / stretch
    }

    /// Axis-aligned box around the capsule.
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let tip = [0, 1, 2].map(|k| self.base[k] + self.length * self.axes[0][k]);
        let r = [0, 1, 2].map(|k| {
            norm([
                self.radii[0] * self.axes[0][k],
                self.radii[0] * self.axes[1][k],
                self.radii[1] * self.axes[2][k],
            ])
        });
        (
            [0, 1, 2].map(|k| self.base[k].min(tip[k]) - r[k]),
            [0, 1, 2].map(|k| self.base[k].max(tip[k]) + r[k]),
        )
    }
}

/// Polynomial smooth minimum with blend width `k` (Quílez): equal to `min`
/// where `a` and `b` differ by more than `k`, a rounded fillet otherwise.
fn smooth_min(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - 0.25 * h * h * k
}

fn smooth_max(a: f64, b: f64, k: f64) -> f64 {
    -smooth_min(-a, -b, k)
}

fn normalize3(v: [f64; 3]) -> [f64; 3] {
    let n = norm(v);
    v.map(|c| c / n)
}

/// The rabbit's parts (metres; x forward, y left, z up).
struct Rabbit {
    body: Ellipsoid,
    head: Ellipsoid,
    snout: Ellipsoid,
    ears: [FlatCapsule; 2],
    tail: Ellipsoid,
}

impl Rabbit {
    fn new() -> Rabbit {
        let ear = |side: f64| {
            // Leaning back and out, the flat side facing forward.
            let long = normalize3([-0.3, 0.28 * side, 1.0]);
            let width = normalize3(cross([1.0, 0.0, 0.0], long));
            let thick = cross(long, width);
            FlatCapsule {
                base: [0.032, 0.011 * side, 0.100],
                axes: [long, width, thick],
                length: 0.044,
                radii: [0.0095, 0.005],
            }
        };
        Rabbit {
            body: Ellipsoid::aligned([-0.005, 0.0, 0.040], [0.050, 0.038, 0.045]),
            head: Ellipsoid::aligned([0.040, 0.0, 0.088], [0.030, 0.025, 0.024]),
            snout: Ellipsoid::aligned([0.062, 0.0, 0.081], [0.013, 0.014, 0.012]),
            ears: [ear(1.0), ear(-1.0)],
            tail: Ellipsoid::aligned([-0.056, 0.0, 0.028], [0.012, 0.012, 0.012]),
        }
    }
}

impl Implicit for Rabbit {
    fn value(&self, p: [f64; 3]) -> f64 {
        let head = smooth_min(self.head.value(p), self.snout.value(p), 0.008);
        let ears = smooth_min(self.ears[0].value(p), self.ears[1].value(p), 0.004);
        let head = smooth_min(head, ears, 0.014);
        let body = smooth_min(self.body.value(p), head, 0.016);
        let body = smooth_min(body, self.tail.value(p), 0.008);
        // Flat base: cut by z = 0 with a small rounded edge.
        smooth_max(body, -p[2], 0.004)
    }

    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let parts = [&self.body, &self.head, &self.snout, &self.tail].map(Ellipsoid::bounds);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for (plo, phi) in parts
            .into_iter()
            .chain(self.ears.iter().map(FlatCapsule::bounds))
        {
            for k in 0..3 {
                lo[k] = lo[k].min(plo[k]);
                hi[k] = hi[k].max(phi[k]);
            }
        }
        // Fillets reach beyond the parts by at most a quarter of the widest
        // blend (0.016 m); nothing is below the cut.
        const FILLET: f64 = 0.004;
        lo = lo.map(|c| c - FILLET);
        hi = hi.map(|c| c + FILLET);
        lo[2] = lo[2].max(-FILLET);
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_min_is_min_far_apart_and_below_it_close() {
        assert_eq!(smooth_min(1.0, 3.0, 0.5), 1.0);
        assert!(smooth_min(1.0, 1.0, 0.5) < 1.0);
        assert_eq!(smooth_max(1.0, 3.0, 0.5), 3.0);
    }

    #[test]
    fn ellipsoid_value_is_zero_on_the_surface_and_signed() {
        let e = Ellipsoid::aligned([0.0; 3], [2.0, 1.0, 0.5]);
        assert!(e.value([2.0, 0.0, 0.0]).abs() < 1e-15);
        assert!(e.value([0.0, 0.0, 0.5]).abs() < 1e-15);
        assert!(e.value([0.0; 3]) < 0.0);
        assert!((e.value([3.0, 0.0, 0.0]) - 1.0).abs() < 1e-12);
    }
}
