//! The `pattern` stage's artifact.
//!
//! Conventions every consumer can rely on:
//! - metres, pattern plane, +x right, +y **up**; for an SVG the origin is the
//!   page's bottom-left corner (SVG's y axis points down and is flipped);
//! - a closed stroke repeats its first point as its last point, so a consumer
//!   that walks `points` in order draws the whole outline;
//! - a stroke with a single point is a dot (pen down, pen up), e.g. a
//!   zero-length SVG subpath drawn with round caps;
//! - consecutive points of one stroke are equally spaced along the smoothed
//!   curve between two corners, at most the job's spacing apart.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Artifact of the `pattern` stage: the drawing as strokes (pen-down
/// polylines) in the pattern plane, in drawing order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Strokes {
    /// Pen-down polylines, in the order the file gives them (SVG document
    /// order, JSON list order).
    pub strokes: Vec<Stroke>,
    /// Physical size and how it was decided, plus warnings for the user.
    #[serde(default)]
    pub info: PatternInfo,
}

/// One pen-down polyline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Stroke {
    /// Points in the pattern plane, metres, +y up; consecutive points are
    /// equally spaced along the curve between corners, at most the job's
    /// spacing apart. A closed stroke ends with a copy of its first point;
    /// a single point is a dot.
    pub points: Vec<[f64; 2]>,
    /// The polyline returns to its first point (and `points` says so by
    /// repeating it at the end).
    pub closed: bool,
    /// Indices into `points` of the sharp corners that smoothing kept
    /// (turning angle above `corner_angle_deg`), ascending. A later spline
    /// should break its continuity there instead of rounding them off. For a
    /// closed stroke whose seam is a corner, both `0` and the last index are
    /// listed.
    #[serde(default)]
    pub corners: Vec<u32>,
    /// Where it came from, for messages: e.g. `path#mouth (7:5)`,
    /// `circle (12:3)`, or `strokes[3]`.
    pub source: String,
}

/// How the pattern's physical size was decided, and what the user should
/// know about the file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PatternInfo {
    /// Page size `[width, height]`, metres: for an SVG the viewport its
    /// `width`/`height`/`viewBox` give; for a JSON list its `size_mm` or, when
    /// absent, the extent of its points from the origin. The pattern plane's
    /// origin is the page's bottom-left corner.
    pub size: [f64; 2],
    /// Axis-aligned bounds of all stroke points, `[[x_min, y_min], [x_max,
    /// y_max]]`, metres (all zeros when there are no strokes).
    pub bounds: [[f64; 2]; 2],
    /// Which rule set the size, one short human sentence, e.g. `width/height
    /// in mm (60 mm x 60 mm); viewBox 0 0 60 60`.
    pub size_rule: String,
    /// Pixels per inch used for px and unitless lengths (96 unless the job
    /// overrides it); `None` when no length needed it.
    pub px_per_inch: Option<f64>,
    /// Things the file contained that were not drawn, e.g. `1 <image> not
    /// drawn (image (4:3))`. In document order.
    pub warnings: Vec<String>,
}

impl Strokes {
    /// Total number of points over all strokes.
    pub fn point_count(&self) -> usize {
        self.strokes.iter().map(|s| s.points.len()).sum()
    }
}
