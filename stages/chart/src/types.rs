//! Artifacts of the `segment`, `flatten` and `map` stages. These are the
//! contract between the three stages and with the `spline` stage downstream;
//! fields may be added, but the ones here are relied on.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Artifact of `segment` (3.2): a partition of the mesh faces into charts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Charts {
    /// Chart id of every mesh face; ids are `0..chart_count`.
    pub face_chart: Vec<u32>,
    /// Number of charts.
    pub chart_count: u32,
    /// Feature edges (3.21 above `segment.feature_angle_deg`, grown into
    /// curves) as vertex pairs `[a, b]`, `a < b`.
    pub feature_edges: Vec<[u32; 2]>,
    /// Chart that holds the placement anchor, when the job names one.
    pub anchor_chart: Option<u32>,
}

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

/// Artifact of `map` (3.3): the pattern on the surface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SurfaceStrokes {
    /// The atlas chart the pattern was placed on.
    pub chart: u32,
    /// Strokes on the surface, in drawing order. With `placement.clip`, one
    /// pattern stroke may become several.
    pub strokes: Vec<SurfaceStroke>,
}

/// One stroke lifted onto the surface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SurfaceStroke {
    /// Index of the pattern stroke it came from.
    pub pattern_stroke: u32,
    /// Points on the surface, in the object frame `j`.
    pub points: Vec<SurfacePoint>,
    /// Surface length / pattern length (1 is no stretch).
    pub length_ratio: f64,
    /// Largest change of the turning angle at the stroke's corners between
    /// pattern and surface, degrees.
    pub max_corner_angle_error_deg: f64,
}

/// A pattern point on the surface.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SurfacePoint {
    /// Position on the surface, metres, object frame (3.31).
    pub position: [f64; 3],
    /// Unit outward surface normal at the point (face or interpolated).
    pub normal: [f64; 3],
    /// Mesh face that holds the point.
    pub face: u32,
    /// Barycentric coordinates in that face (3.29), summing to 1.
    pub bary: [f64; 3],
    /// The point in the chart's UV plane, metres.
    pub uv: [f64; 2],
}
