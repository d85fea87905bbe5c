//! Lifting UV points onto the surface (thesis 3.3.2) and the per-chart
//! geometry `map` needs: orientation, vertex normals, UV of a surface point,
//! the chart Jacobian, and the distance of a UV point outside the chart.

use std::cell::OnceCell;

use robodraw_mesh::Mesh;
use robodraw_mesh::mesh::{cross, dot, normalize, sub};
use robodraw_mesh::topology::NONE;

use super::NormalMode;
use super::locate::{Hit, Locator, area2};
use crate::atlas::ChartUv;
use crate::surface::SurfacePoint;

/// One chart of the atlas, ready for point location and lifting.
pub(crate) struct ChartView<'a> {
    mesh: &'a Mesh,
    chart: &'a ChartUv,
    /// Point location over the chart's UV.
    pub loc: Locator<'a>,
    /// Vertex normals per local vertex (interpolated mode only).
    normals: Option<Vec<[f64; 3]>>,
    boundary: OnceCell<Vec<[u32; 2]>>,
}

impl<'a> ChartView<'a> {
    /// Prepares `chart` of `mesh` for lifting with normals of `mode`.
    pub fn new(mesh: &'a Mesh, chart: &'a ChartUv, mode: NormalMode) -> ChartView<'a> {
        let normals = match mode {
            NormalMode::Interpolated => Some(vertex_normals(mesh, chart)),
            NormalMode::Face => None,
        };
        ChartView {
            mesh,
            chart,
            loc: Locator::new(&chart.uv, &chart.triangles),
            normals,
            boundary: OnceCell::new(),
        }
    }

    /// +1 when the chart's UV triangles (in mesh corner order) are
    /// counter-clockwise, −1 when the chart is mirrored.
    pub fn orientation(&self) -> f64 {
        let total: f64 = (0..self.chart.triangles.len() as u32)
            .map(|t| {
                let map = self.corner_map(t);
                let c = self.loc.corners(t);
                area2(c[map[0]], c[map[1]], c[map[2]])
            })
            .sum();
        if total < 0.0 { -1.0 } else { 1.0 }
    }

    /// Local triangle of mesh face `face`, if the chart has it.
    pub fn local_triangle(&self, face: u32) -> Option<u32> {
        self.chart.faces.binary_search(&face).ok().map(|t| t as u32)
    }

    /// Local corner j that holds corner k of the mesh face, for each k.
    fn corner_map(&self, tri: u32) -> [usize; 3] {
        let face = self.mesh.faces[self.chart.faces[tri as usize] as usize];
        let local = self.chart.triangles[tri as usize].map(|v| self.chart.vertices[v as usize]);
        face.map(|v| local.iter().position(|&w| w == v).unwrap_or(0))
    }

    /// UV of the point with barycentric `bary` (mesh corner order) in local
    /// triangle `tri`.
    pub fn uv_at(&self, tri: u32, bary: [f64; 3]) -> [f64; 2] {
        let map = self.corner_map(tri);
        let c = self.loc.corners(tri);
        let mut uv = [0.0; 2];
        for k in 0..3 {
            for i in 0..2 {
                uv[i] += bary[k] * c[map[k]][i];
            }
        }
        uv
    }

    /// The UV direction of the 3D tangent vector `t` in local triangle
    /// `tri`: t is written in the triangle's edge basis (least squares, so
    /// its normal component drops out) and mapped by the UV edges.
    pub fn uv_direction(&self, tri: u32, t: [f64; 3]) -> [f64; 2] {
        let lv = self.chart.triangles[tri as usize];
        let p = lv.map(|v| self.mesh.positions[self.chart.vertices[v as usize] as usize]);
        let g = lv.map(|v| self.chart.uv[v as usize]);
        let (e1, e2) = (sub(p[1], p[0]), sub(p[2], p[0]));
        let (a11, a12, a22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let (b1, b2) = (dot(e1, t), dot(e2, t));
        let det = a11 * a22 - a12 * a12;
        let x = (a22 * b1 - a12 * b2) / det;
        let y = (a11 * b2 - a12 * b1) / det;
        std::array::from_fn(|i| x * (g[1][i] - g[0][i]) + y * (g[2][i] - g[0][i]))
    }

    /// Lifts the UV point `h` located in `hit` onto the surface (3.31).
    pub fn lift(&self, h: [f64; 2], hit: Hit) -> SurfacePoint {
        let tri = hit.tri as usize;
        let face = self.chart.faces[tri];
        let lv = self.chart.triangles[tri];
        let map = self.corner_map(hit.tri);
        let bary = map.map(|j| hit.bary[j]);
        let corners = self.mesh.corners(face as usize);
        let position = crate::anchor::interpolate(corners, bary);
        let face_normal = self.mesh.face_normal(face as usize);
        let normal = match &self.normals {
            None => face_normal,
            Some(vn) => {
                let n = normalize(std::array::from_fn(|i| {
                    (0..3)
                        .map(|j| hit.bary[j] * vn[lv[j] as usize][i])
                        .sum::<f64>()
                }));
                if dot(n, n) > 0.5 { n } else { face_normal }
            }
        };
        SurfacePoint {
            position,
            normal,
            face,
            bary,
            uv: h,
        }
    }

    /// √(3D area / UV area) of the triangles whose UV centroid lies within
    /// `radius` of `centre` (the triangle `tri` when none does): the length
    /// on the surface of a unit length in UV around `centre`. Flatten makes
    /// the *total* UV area equal the 3D area, but a conformal map's scale
    /// varies over a curved chart, so a size given in metres must be
    /// corrected locally.
    pub fn local_length_scale(&self, centre: [f64; 2], radius: f64, tri: u32) -> f64 {
        let (mut a3, mut auv) = (0.0, 0.0);
        for t in 0..self.chart.triangles.len() as u32 {
            let c = self.loc.corners(t);
            let g = [
                (c[0][0] + c[1][0] + c[2][0]) / 3.0,
                (c[0][1] + c[1][1] + c[2][1]) / 3.0,
            ];
            if (g[0] - centre[0]).powi(2) + (g[1] - centre[1]).powi(2) <= radius * radius {
                a3 += self.mesh.face_area(self.chart.faces[t as usize] as usize);
                auv += 0.5 * area2(c[0], c[1], c[2]).abs();
            }
        }
        if auv <= 0.0 {
            let c = self.loc.corners(tri);
            a3 = self.mesh.face_area(self.chart.faces[tri as usize] as usize);
            auv = 0.5 * area2(c[0], c[1], c[2]).abs();
        }
        if auv > 0.0 { (a3 / auv).sqrt() } else { 1.0 }
    }

    /// How far (m) the UV point `h` is from the chart.
    pub fn distance_outside(&self, h: [f64; 2]) -> f64 {
        let edges = self
            .boundary
            .get_or_init(|| boundary_edges(&self.chart.triangles));
        edges
            .iter()
            .map(|&[a, b]| {
                super::field::segment_distance(
                    h,
                    self.chart.uv[a as usize],
                    self.chart.uv[b as usize],
                )
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// Area-weighted vertex normals over *all* mesh faces around each chart
/// vertex, so that normals do not depend on where the chart ends.
fn vertex_normals(mesh: &Mesh, chart: &ChartUv) -> Vec<[f64; 3]> {
    let mut local = vec![NONE; mesh.positions.len()];
    for (i, &v) in chart.vertices.iter().enumerate() {
        local[v as usize] = i as u32;
    }
    let mut acc = vec![[0.0; 3]; chart.vertices.len()];
    for face in &mesh.faces {
        if face.iter().all(|&v| local[v as usize] == NONE) {
            continue;
        }
        let [a, b, c] = face.map(|v| mesh.positions[v as usize]);
        let n = cross(sub(b, a), sub(c, a));
        for &v in face {
            let l = local[v as usize];
            if l != NONE {
                for k in 0..3 {
                    acc[l as usize][k] += n[k];
                }
            }
        }
    }
    acc.into_iter().map(normalize).collect()
}

/// Edges of exactly one triangle, as local vertex pairs.
pub(crate) fn boundary_edges(tris: &[[u32; 3]]) -> Vec<[u32; 2]> {
    // Each edge as one u64 (smaller vertex in the high half), so that the
    // sort compares integers: the same order as sorting the pairs.
    let mut all: Vec<u64> = tris
        .iter()
        .flat_map(|t| {
            (0..3).map(move |k| {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                (u64::from(a.min(b)) << 32) | u64::from(a.max(b))
            })
        })
        .collect();
    all.sort_unstable();
    all.chunk_by(|a, b| a == b)
        .filter(|run| run.len() == 1)
        .map(|run| [(run[0] >> 32) as u32, run[0] as u32])
        .collect()
}
