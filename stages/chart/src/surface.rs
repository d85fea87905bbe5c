//! Artifact of the `map` stage, consumed by the `spline` stage.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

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
