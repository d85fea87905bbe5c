//! The margin in the chart picture (issue 11): the chart's boundary inset by
//! the clearance the placement kept, so one sees that the pattern lies
//! inside it and how much room is left.

use crate::atlas::ChartUv;
use crate::map::field::{DistanceField, boundary_segments};
use crate::surface::SurfaceStrokes;

/// The inset boundary as UV segments: empty when the placement kept no
/// margin (the pattern was placed where the job put it).
pub(crate) fn inset_boundary(
    chart: &ChartUv,
    strokes: Option<&SurfaceStrokes>,
) -> Vec<[[f64; 2]; 2]> {
    let Some(margin) = strokes.map(|s| s.fit.margin).filter(|&m| m > 0.0) else {
        return Vec::new();
    };
    let edges = boundary_segments(&chart.uv, &chart.triangles);
    DistanceField::new(&edges).contour(margin)
}
