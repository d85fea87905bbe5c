//! Artifact of the `flatten` stage.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Artifact of `flatten` (3.1): a UV parameterisation of every chart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Atlas {
    /// Flattened charts. A segment chart that folded was split, so there may
    /// be more of these than segment charts; none has a flipped triangle.
    pub charts: Vec<ChartUv>,
}

/// One flattened chart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ChartUv {
    /// Index of this chart in [`Atlas::charts`].
    pub id: u32,
    /// The segment chart it came from.
    pub source_chart: u32,
    /// Mesh faces of the chart, ascending.
    pub faces: Vec<u32>,
    /// Mesh vertex of each local vertex.
    pub vertices: Vec<u32>,
    /// Triangles in local vertex indices, in the order of `faces`.
    pub triangles: Vec<[u32; 3]>,
    /// UV of each local vertex, metres: the chart's UV area equals its 3D
    /// area, so lengths in the pattern are lengths on the surface.
    pub uv: Vec<[f64; 2]>,
    /// The two pinned local vertices (farthest boundary pair).
    pub pins: [u32; 2],
    /// Distortion figures.
    pub metrics: ChartMetrics,
}

/// Distortion of a flattened chart (notes/mesh.md §2).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ChartMetrics {
    /// Triangles whose UV orientation is opposite to the chart's.
    pub flipped: u32,
    /// Area-weighted mean quasi-conformal error σ1/σ2 (1 is conformal).
    pub qc_mean: f64,
    /// 99th percentile (by area) of σ1/σ2.
    pub qc_p99: f64,
    /// Area distortion: 99th percentile of max(r, 1/r) with
    /// r = (A_uv/ΣA_uv)/(A_3d/ΣA_3d).
    pub area_p99: f64,
    /// 3D area of the chart, m².
    pub area: f64,
}
