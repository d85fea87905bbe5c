//! The `pattern` stage's artifact.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Artifact of the `pattern` stage: the drawing as strokes (pen-down
/// polylines) in the pattern plane, in drawing order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Strokes {
    /// Pen-down polylines, in the order the file gives them.
    pub strokes: Vec<Stroke>,
}

/// One pen-down polyline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Stroke {
    /// Points in the pattern plane, metres, +y up; consecutive points are
    /// about the job's spacing apart.
    pub points: Vec<[f64; 2]>,
    /// The polyline returns to its first point.
    pub closed: bool,
    /// Where it came from, for messages: e.g. `path#mouth` or `strokes[3]`.
    pub source: String,
}
