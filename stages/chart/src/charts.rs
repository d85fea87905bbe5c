//! Artifact of the `segment` stage.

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
