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
///
/// Per triangle, σ1 ≥ σ2 are the singular values of the Jacobian of the
/// linear map from the triangle (in its own plane) to UV; all averages and
/// percentiles are weighted by 3D triangle area.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ChartMetrics {
    /// Triangles whose UV orientation is opposite to the chart's.
    pub flipped: u32,
    /// Triangles whose UV area is not positive beyond rounding
    /// (|A_uv| ≤ ε·ΣA_uv): they would break barycentric lookup in `map`.
    pub collapsed: u32,
    /// Pairs of chart-boundary edges that cross in UV (a fold of the chart
    /// over itself that no single triangle shows as a flip).
    pub overlaps: u32,
    /// Area-weighted mean quasi-conformal error σ1/σ2 (1 is conformal).
    pub qc_mean: f64,
    /// 99th percentile (by area) of σ1/σ2.
    pub qc_p99: f64,
    /// Largest σ1/σ2 of any triangle.
    pub qc_max: f64,
    /// Area distortion: 99th percentile of max(r, 1/r) with
    /// r = (A_uv/ΣA_uv)/(A_3d/ΣA_3d).
    pub area_p99: f64,
    /// Sander et al. L2 stretch of the UV → surface map,
    /// sqrt(Σ A_3d·(1/σ1² + 1/σ2²)/2 / ΣA_3d); 1 for an isometry.
    pub l2_stretch: f64,
    /// 3D area of the chart, m².
    pub area: f64,
}
