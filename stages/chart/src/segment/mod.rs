//! The `segment` stage (thesis 3.2, after Lévy et al. 2002): cut the surface
//! into charts whose boundaries run along sharp features, each of them fit
//! for least-squares conformal flattening.
//!
//! Pipeline:
//! 1. `features`: sharpness (3.21) of every edge, feature curves grown from
//!    the sharpest edges, short curves dropped (3.2.1).
//! 2. `growth`: distance to features per face, seeds at its local maxima,
//!    multi-source heap growth with Lévy's merge rule (3.2.2).
//!    Charts smaller than `min_chart_faces` then join a neighbour.
//! 3. `footprint`: the charts the pattern's footprint overlaps are merged
//!    into one (3.2.2, last paragraph).
//! 4. `constraints`: every chart is made connected, manifold, open and
//!    within the caps, by splitting; then the slivers left by the footprint
//!    merge and the splits join a neighbour where the union keeps the
//!    rules.
//!
//! Everything is sequential and ordered by indices, so the artifact is the
//! same on every run.

mod constraints;
mod features;
mod footprint;
mod geodesic;
mod growth;
#[cfg(test)]
pub(crate) mod testmesh;
#[cfg(test)]
mod tests;

use robodraw_mesh::mesh::{dot, norm, normalize, sub};
use robodraw_mesh::topology::NONE;
use robodraw_mesh::{Mesh, Topology};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::anchor::{Anchor, AnchorError, snap};
use crate::charts::Charts;
use geodesic::{FaceGraph, Geodesic};

/// The pattern's footprint on the surface: a disc around the anchor.
///
/// The engine passes the placement anchor and half the diagonal of the
/// placed pattern, so the disc covers the pattern whatever its rotation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Footprint {
    /// Where the pattern centre goes.
    pub anchor: Anchor,
    /// Radius of the disc, metres (≥ 0).
    pub radius: f64,
}

/// Settings of `segment` (job keys `segment.*`). Angles in degrees as in the
/// job file; lengths relative, so one configuration fits meshes of any size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SegmentConfig {
    /// An edge whose dihedral angle (3.21) exceeds this starts a feature
    /// curve. Default 40°: above the noise of a scan such as the bunny
    /// (where most dihedral angles are below 20°), below the creases of CAD
    /// parts such as the fandisk.
    pub feature_angle_deg: f64,
    /// Longest string of edges looked at when a feature curve chooses its
    /// continuation (Lévy 2002 `max_string_length`). Default 5.
    pub search_depth: u32,
    /// A feature curve continues while its best string has a mean sharpness
    /// of at least this fraction of `feature_angle_deg`. Default 0.5.
    pub continuation_ratio: f64,
    /// Feature curves shorter than this fraction of the bounding-box
    /// diagonal are dropped as noise. Default 0.05.
    pub min_feature_length_ratio: f64,
    /// Lévy's merge rule made relative: two charts merge when they meet at a
    /// distance-to-features within this fraction of both seeds' own distance.
    /// Also the plateau radius of the seed selection. Default 0.3.
    pub merge_distance_ratio: f64,
    /// Face normals of a chart (smoothed over their vertices' one-rings, so
    /// scan noise does not count) stay within this angle of the chart's
    /// area-weighted mean normal (degrees), except for at most
    /// 1 % of its area (`CAP_AREA_SLACK`). Keeps LSCM distortion low: such a
    /// chart flattens with an area-weighted σ1/σ2 of a few percent (≤ 1.03
    /// on the bunny, spot and fandisk), while 60° already lets footprint
    /// charts on the fandisk fold. The anchor chart's footprint disc is
    /// exempt. Default 50°.
    pub max_normal_deviation_deg: f64,
    /// Most faces in one chart (bounds the LSCM solve). Default 30,000.
    pub max_chart_faces: u32,
    /// Charts with fewer faces join a neighbour when the union respects the
    /// caps (slivers between charts are useless to draw on). Default 50.
    pub min_chart_faces: u32,
    /// The pattern's footprint; charts it overlaps are merged.
    pub footprint: Option<Footprint>,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        SegmentConfig {
            feature_angle_deg: 40.0,
            search_depth: 5,
            continuation_ratio: 0.5,
            min_feature_length_ratio: 0.05,
            merge_distance_ratio: 0.3,
            max_normal_deviation_deg: 50.0,
            max_chart_faces: 30_000,
            min_chart_faces: 50,
            footprint: None,
        }
    }
}

/// Why `segment` failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SegmentError {
    /// The mesh has no faces.
    #[error("the mesh has no faces: nothing to segment")]
    EmptyMesh,
    /// A face refers to a vertex the mesh does not have.
    #[error("face {face} refers to vertex {vertex}, but the mesh has {count} vertices")]
    FaceIndex {
        /// The face.
        face: u32,
        /// The vertex index it uses.
        vertex: u32,
        /// Number of vertices.
        count: usize,
    },
    /// A vertex position is NaN or infinite.
    #[error("vertex {vertex} has a position that is not finite: {position:?}")]
    NonFinite {
        /// The vertex.
        vertex: u32,
        /// Its position.
        position: [f64; 3],
    },
    /// A setting is outside its range.
    #[error("segment.{key} = {value} is invalid: {expected}")]
    Config {
        /// Job key below `segment.`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// The footprint anchor could not be placed on the surface.
    #[error("placement anchor: {0}")]
    Anchor(#[from] AnchorError),
    /// The footprint radius is negative or not finite.
    #[error("the pattern footprint radius {radius} m is invalid: it must be a finite number ≥ 0")]
    Radius {
        /// The radius given.
        radius: f64,
    },
}

/// What the chart-building steps share.
pub(crate) struct Context<'a> {
    mesh: &'a Mesh,
    topo: &'a Topology,
    graph: FaceGraph<'a>,
    normals: &'a [[f64; 3]],
    areas: &'a [f64],
    /// Feature flag per edge of `topo.edges`.
    feature: &'a [bool],
    /// cos of `max_normal_deviation_deg`.
    cos_cap: f64,
    max_faces: usize,
    merge_ratio: f64,
}

impl Context<'_> {
    /// Whether growth may cross half-edge `(f, k)`: a manifold, non-feature edge.
    #[inline]
    fn crossable(&self, f: u32, k: usize) -> bool {
        self.topo.face_neighbors[f as usize][k] != NONE
            && !self.feature[self.topo.face_edges[f as usize][k] as usize]
    }

    /// Area-weighted mean normal of `faces`.
    fn mean_normal<'f>(&self, faces: impl IntoIterator<Item = &'f u32>) -> [f64; 3] {
        let mut sum = [0.0; 3];
        for &f in faces {
            add_scaled(&mut sum, self.areas[f as usize], self.normals[f as usize]);
        }
        normalize(sum)
    }

    /// Fraction of the area of `faces` whose normal deviates from `mean` by
    /// more than the cap.
    fn off_cap_fraction<'f>(
        &self,
        faces: impl IntoIterator<Item = &'f u32> + Clone,
        mean: [f64; 3],
    ) -> f64 {
        let (mut off, mut total) = (0.0, 0.0);
        for &f in faces {
            let a = self.areas[f as usize];
            total += a;
            if dot(self.normals[f as usize], mean) < self.cos_cap {
                off += a;
            }
        }
        if total > 0.0 { off / total } else { 0.0 }
    }

    /// Charts sharing an edge with `faces` (chart `c` of `labels`), most
    /// shared edges first, ties by label. Feature edges count: a pocket
    /// between feature curves is as useless as any other sliver.
    fn neighbours_by_shared_edges(&self, labels: &[u32], faces: &[u32], c: u32) -> Vec<u32> {
        let mut shared: Vec<u32> = faces
            .iter()
            .flat_map(|&f| self.topo.face_neighbors[f as usize])
            .filter(|&g| g != NONE && labels[g as usize] != c)
            .map(|g| labels[g as usize])
            .collect();
        shared.sort_unstable();
        let mut runs: Vec<(usize, u32)> = shared
            .chunk_by(|a, b| a == b)
            .map(|r| (r.len(), r[0]))
            .collect();
        runs.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        runs.into_iter().map(|(_, d)| d).collect()
    }

    /// Whether `faces` respect the normal cap (see [`CAP_AREA_SLACK`]).
    fn within_cap(&self, faces: &[u32]) -> bool {
        self.off_cap_fraction(faces, self.mean_normal(faces)) <= CAP_AREA_SLACK
    }
}

/// At most this fraction of a chart's area may deviate from the chart's
/// mean normal by more than `max_normal_deviation_deg`. A strict per-face
/// rule leaves pockets of a few faces inside big charts wherever a scan is
/// bumpy near the edge of the chart's normal cone (the bunny had dozens);
/// a pocket that small cannot fold an LSCM (flatten splits the chart if it
/// does), so it may stay in the chart that surrounds it.
pub(crate) const CAP_AREA_SLACK: f64 = 0.01;

/// `acc += a · v`.
#[inline]
pub(crate) fn add_scaled(acc: &mut [f64; 3], a: f64, v: [f64; 3]) {
    for (x, y) in acc.iter_mut().zip(v) {
        *x += a * y;
    }
}

/// What [`Context`] borrows: per-face data and the feature edges.
pub(crate) struct Surface {
    topo: Topology,
    centroids: Vec<[f64; 3]>,
    /// Smoothed normals, for the cap ([`smoothed_normals`]).
    cap_normals: Vec<[f64; 3]>,
    areas: Vec<f64>,
    feature: Vec<bool>,
}

impl Surface {
    /// Topology, centroids, areas, cap normals and feature edges (3.21).
    pub(crate) fn new(mesh: &Mesh, cfg: &SegmentConfig) -> Surface {
        let topo = Topology::new(mesh);
        let nf = mesh.faces.len();
        let normals: Vec<[f64; 3]> = (0..nf).map(|f| mesh.face_normal(f)).collect();
        let sharp = features::sharpness(&topo, &normals);
        let feature = features::detect(mesh, &topo, &sharp, feature_params(mesh, cfg));
        Surface {
            centroids: (0..nf)
                .map(|f| {
                    let [a, b, c] = mesh.corners(f);
                    std::array::from_fn(|k| (a[k] + b[k] + c[k]) / 3.0)
                })
                .collect(),
            cap_normals: smoothed_normals(mesh),
            areas: (0..nf).map(|f| mesh.face_area(f)).collect(),
            topo,
            feature,
        }
    }

    /// The context the chart-building steps share.
    pub(crate) fn context<'a>(&'a self, mesh: &'a Mesh, cfg: &SegmentConfig) -> Context<'a> {
        Context {
            mesh,
            topo: &self.topo,
            graph: FaceGraph {
                neighbors: &self.topo.face_neighbors,
                centroids: &self.centroids,
            },
            normals: &self.cap_normals,
            areas: &self.areas,
            feature: &self.feature,
            cos_cap: cfg.max_normal_deviation_deg.to_radians().cos(),
            max_faces: cfg.max_chart_faces as usize,
            merge_ratio: cfg.merge_distance_ratio,
        }
    }
}

/// Segments `mesh` into charts (thesis 3.2).
///
/// Every chart of the result is connected, manifold and has a boundary;
/// charts other than the anchor chart respect `max_normal_deviation_deg` and
/// `max_chart_faces`. With a footprint, the charts it overlaps are one chart,
/// [`Charts::anchor_chart`].
pub fn segment(mesh: &Mesh, cfg: &SegmentConfig) -> Result<Charts, SegmentError> {
    validate(mesh, cfg)?;
    let nf = mesh.faces.len();
    let surface = Surface::new(mesh, cfg);
    let ctx = surface.context(mesh, cfg);
    let topo = &surface.topo;
    let feature = &surface.feature;
    let mut geo = Geodesic::new(nf);
    let heights = growth::heights(&ctx, &mut geo);
    let seeds = growth::seeds(&ctx, &heights, &mut geo);
    let mut labels = growth::grow(&ctx, &heights, &seeds);
    growth::absorb_small(&ctx, &mut labels, cfg.min_chart_faces as usize);

    let anchor_face = match &cfg.footprint {
        Some(fp) => {
            let snapped = snap(mesh, &fp.anchor)?;
            let disc = footprint::disc_faces(&ctx, &snapped, fp.radius, &mut geo);
            let fresh = labels.iter().copied().max().unwrap_or(0) + 1;
            footprint::merge(&ctx, &mut labels, &disc, snapped.face, fresh);
            Some(snapped.face)
        }
        None => None,
    };
    let charts = constraints::enforce(&ctx, &labels, anchor_face, &mut geo);
    let charts = constraints::absorb_small(&ctx, charts, cfg.min_chart_faces as usize);

    let mut face_chart = vec![0u32; nf];
    for (c, faces) in charts.iter().enumerate() {
        for &f in faces {
            face_chart[f as usize] = c as u32;
        }
    }
    let feature_edges = (0..topo.edges.len())
        .filter(|&e| feature[e])
        .map(|e| topo.edges[e])
        .collect();
    Ok(Charts {
        anchor_chart: anchor_face.map(|f| face_chart[f as usize]),
        face_chart,
        chart_count: charts.len() as u32,
        feature_edges,
    })
}

/// Face normals smoothed over the one-rings of the face's vertices: the
/// mean of the three area-weighted vertex normals. The normal cap is checked
/// on these, so a single noisy triangle of a scan (whose own normal may be
/// off by 60° or more) does not become a chart of its own.
pub(crate) fn smoothed_normals(mesh: &Mesh) -> Vec<[f64; 3]> {
    let vn = mesh.vertex_normals();
    mesh.faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| vn[v as usize]);
            normalize(std::array::from_fn(|k| a[k] + b[k] + c[k]))
        })
        .collect()
}

fn feature_params(mesh: &Mesh, cfg: &SegmentConfig) -> features::FeatureParams {
    let diagonal = mesh.bounds().map_or(0.0, |(lo, hi)| norm(sub(hi, lo)));
    let angle = cfg.feature_angle_deg.to_radians();
    features::FeatureParams {
        angle,
        tau: cfg.continuation_ratio * angle,
        depth: cfg.search_depth as usize,
        min_length: cfg.min_feature_length_ratio * diagonal,
    }
}

fn validate(mesh: &Mesh, cfg: &SegmentConfig) -> Result<(), SegmentError> {
    if mesh.faces.is_empty() {
        return Err(SegmentError::EmptyMesh);
    }
    let count = mesh.positions.len();
    for (f, face) in mesh.faces.iter().enumerate() {
        if let Some(&vertex) = face.iter().find(|&&v| v as usize >= count) {
            return Err(SegmentError::FaceIndex {
                face: f as u32,
                vertex,
                count,
            });
        }
    }
    if let Some((v, p)) = mesh
        .positions
        .iter()
        .enumerate()
        .find(|(_, p)| p.iter().any(|c| !c.is_finite()))
    {
        return Err(SegmentError::NonFinite {
            vertex: v as u32,
            position: *p,
        });
    }
    let checks: [(&'static str, f64, bool, &'static str); 7] = [
        (
            "feature_angle_deg",
            cfg.feature_angle_deg,
            (0.0..=180.0).contains(&cfg.feature_angle_deg),
            "in [0, 180]",
        ),
        (
            "search_depth",
            cfg.search_depth as f64,
            (1..=12).contains(&cfg.search_depth),
            "an integer in 1..=12",
        ),
        (
            "continuation_ratio",
            cfg.continuation_ratio,
            (0.0..=1.0).contains(&cfg.continuation_ratio),
            "in [0, 1]",
        ),
        (
            "min_feature_length_ratio",
            cfg.min_feature_length_ratio,
            cfg.min_feature_length_ratio >= 0.0 && cfg.min_feature_length_ratio.is_finite(),
            "a finite number ≥ 0",
        ),
        (
            "merge_distance_ratio",
            cfg.merge_distance_ratio,
            (0.0..=1.0).contains(&cfg.merge_distance_ratio),
            "in [0, 1]",
        ),
        (
            "max_normal_deviation_deg",
            cfg.max_normal_deviation_deg,
            cfg.max_normal_deviation_deg > 0.0 && cfg.max_normal_deviation_deg < 90.0,
            "in (0, 90): a chart must stay on one side of a plane to flatten",
        ),
        (
            "max_chart_faces",
            cfg.max_chart_faces as f64,
            cfg.max_chart_faces >= 1,
            "at least 1",
        ),
    ];
    for (key, value, ok, expected) in checks {
        if !ok {
            return Err(SegmentError::Config {
                key,
                value,
                expected,
            });
        }
    }
    if let Some(fp) = &cfg.footprint
        && !(fp.radius.is_finite() && fp.radius >= 0.0)
    {
        return Err(SegmentError::Radius { radius: fp.radius });
    }
    Ok(())
}
