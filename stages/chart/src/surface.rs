//! Artifact of the `map` stage, consumed by the `spline` stage.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::atlas::FlattenMethod;

/// Artifact of `map` (3.3): the pattern on the surface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SurfaceStrokes {
    /// The atlas chart the pattern was placed on.
    pub chart: u32,
    /// How the pattern was placed on that chart's UV plane.
    pub placement: UvPlacement,
    /// Strokes on the surface, in drawing order. With `placement.clip`, one
    /// pattern stroke may become several.
    pub strokes: Vec<SurfaceStroke>,
    /// Why the pattern has this place and size.
    pub fit: FitReport,
    /// The flattening of the chart the pattern was placed on (the chart's
    /// `method`).
    pub method: FlattenMethod,
    /// Every pattern stroke's distortion under both flattening methods
    /// (index = pattern stroke), so that the choice of `flatten.method` is
    /// visible.
    pub distortion: Vec<StrokeDistortion>,
    /// The 99th percentile of the corner angle error over every corner of
    /// every stroke together, under both flattening methods (issue 11):
    /// `distortion` has each stroke's worst corner, which one bad corner
    /// sets; this says how the pattern's corners fare as a whole.
    #[serde(default)]
    pub corner_angle_error_p99: CornerAngleP99,
}

/// The 99th percentile (nearest rank: the smallest error that at least
/// 99 % of the corners do not exceed) of the change of the turning angle
/// over all the pattern's corners on the surface, degrees, per flattening
/// method; corners measured as for [`SurfaceStroke::max_corner_angle_error_deg`].
/// `None` where that method's map of the chart is not available (ARAP
/// folded the chart) or the pattern did not fit on it; 0 when no stroke has
/// a corner (every stroke shorter than 3 points).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CornerAngleP99 {
    /// Under least-squares conformal maps, degrees.
    pub lscm: Option<f64>,
    /// Under the ARAP refinement, degrees.
    pub arap: Option<f64>,
}

/// How the placement was chosen (issue 11): the rule, the scale against the
/// thesis's γ fit (3.25), and the margin kept from the chart's boundary.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FitReport {
    /// Which rule placed the pattern.
    pub rule: FitRule,
    /// The UV scale over the chart's γ-fit scale (3.25) at the same angle.
    pub of_gamma_fit: f64,
    /// Least distance kept from the chart's boundary in UV, metres (0 when
    /// the pattern was placed where the job put it).
    pub margin: f64,
    /// Width of the placed pattern on the surface, metres (the dimension
    /// `placement.size_mm` sets).
    pub width: f64,
    /// `placement.size_mm` in metres when the placed width differs from it
    /// (it did not fit and `placement.fit = "shrink"`).
    pub requested: Option<f64>,
}

impl FitReport {
    /// For strokes made without `map` (test fixtures): placed as given.
    pub const AS_GIVEN: FitReport = FitReport {
        rule: FitRule::AtAnchor,
        of_gamma_fit: 1.0,
        margin: 0.0,
        width: 0.0,
        requested: None,
    };
}

/// The rule that placed the pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub enum FitRule {
    /// No anchor, no size: the largest pattern that fits inside a chart with
    /// the margin, at most the γ fit.
    Largest,
    /// No anchor: `size_mm`, placed where it has the most room.
    Sized,
    /// An anchor, no size: the largest pattern that fits around the anchor,
    /// at most the γ fit.
    LargestAtAnchor,
    /// An anchor and a size, as given.
    AtAnchor,
    /// `size_mm` did not fit and `placement.fit = "shrink"` made it the
    /// largest that does.
    Shrunk,
    /// `placement.clip`: strokes are cut where they leave the chart.
    Clipped,
}

/// One pattern stroke's distortion under each flattening method: the
/// pattern placed by the same `placement.*` keys on the chart's LSCM and
/// on its ARAP map. `None` where that method's map of the chart is not
/// available (ARAP folded the chart) or the stroke did not land on it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct StrokeDistortion {
    /// Under least-squares conformal maps.
    pub lscm: Option<MethodDistortion>,
    /// Under the ARAP refinement.
    pub arap: Option<MethodDistortion>,
}

/// A stroke's distortion under one flattening.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MethodDistortion {
    /// (surface length / drawn length − 1) · 100, over all of the stroke's
    /// pieces: + is drawn longer than asked.
    pub length_error_pct: f64,
    /// Largest change of a corner's turning angle, degrees.
    pub max_corner_angle_error_deg: f64,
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

/// The similarity that put the pattern on the chart's UV plane (3.27):
/// uv = F·s·R(θ)·(p − `pattern_centre`) + `uv_centre`, F = diag(1, −1)
/// when `mirrored`. Recorded so that a user can see which scale and angle
/// `placement.size_mm` and `placement.up` produced, and so that pictures
/// can show the chart turned with the pattern upright.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct UvPlacement {
    /// s: UV metres per pattern metre.
    pub scale: f64,
    /// Surface metres per pattern metre at the pattern centre (s times the
    /// chart's local length scale there).
    pub surface_scale: f64,
    /// θ (3.26): `placement.rotation_deg` plus the angle that turns the
    /// pattern's +y onto `placement.up`, degrees.
    pub rotation_deg: f64,
    /// Whether the chart's UV is mirrored (its triangles clockwise), so that
    /// F flips the pattern back and it reads right from outside the object.
    pub mirrored: bool,
    /// p_cent (3.23): the pattern's bounding-box centre, pattern metres.
    pub pattern_centre: [f64; 2],
    /// c (3.22) or the anchor's UV point, metres.
    pub uv_centre: [f64; 2],
}

impl UvPlacement {
    /// The identity: pattern coordinates are UV coordinates (for strokes
    /// made without `map`, e.g. test fixtures).
    pub const IDENTITY: UvPlacement = UvPlacement {
        scale: 1.0,
        surface_scale: 1.0,
        rotation_deg: 0.0,
        mirrored: false,
        pattern_centre: [0.0; 2],
        uv_centre: [0.0; 2],
    };

    /// R(−θ)·F: turns a UV point so that the placed pattern reads upright
    /// and unmirrored (the inverse of the placement's rotation and
    /// reflection, without its scale).
    pub fn upright(&self, uv: [f64; 2]) -> [f64; 2] {
        let v = if self.mirrored { -uv[1] } else { uv[1] };
        let (s, c) = self.rotation_deg.to_radians().sin_cos();
        [c * uv[0] + s * v, -s * uv[0] + c * v]
    }
}
