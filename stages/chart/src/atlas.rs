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
    /// Distortion figures of `uv`.
    pub metrics: ChartMetrics,
    /// The flattening `uv` holds: `flatten.method`, or LSCM where the ARAP
    /// refinement folded the chart (see `arap`).
    pub method: FlattenMethod,
    /// The other method's flattening of the same triangles, when it is a
    /// valid map: `map` reports every stroke's distortion under both.
    pub alternative: Option<AlternativeUv>,
    /// What the ARAP refinement did on this chart.
    pub arap: ArapReport,
}

/// How a chart is flattened (job key `flatten.method`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum FlattenMethod {
    /// Least-squares conformal maps (thesis 3.1): angles kept, lengths
    /// drift where the chart curves.
    Lscm,
    /// LSCM refined as-rigid-as-possible (Liu et al. 2008): lengths kept
    /// as well as the surface allows, angles close.
    #[default]
    Arap,
}

impl FlattenMethod {
    /// The job file's name of the method.
    pub fn name(self) -> &'static str {
        match self {
            FlattenMethod::Lscm => "lscm",
            FlattenMethod::Arap => "arap",
        }
    }

    /// The other method.
    pub fn other(self) -> FlattenMethod {
        match self {
            FlattenMethod::Lscm => FlattenMethod::Arap,
            FlattenMethod::Arap => FlattenMethod::Lscm,
        }
    }
}

/// A second flattening of a chart's triangles (same vertices, same order).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AlternativeUv {
    /// The method that made it.
    pub method: FlattenMethod,
    /// UV of each local vertex, metres, normalised as `ChartUv::uv`.
    pub uv: Vec<[f64; 2]>,
    /// Its distortion figures.
    pub metrics: ChartMetrics,
}

/// How the ARAP refinement of a chart went.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ArapReport {
    /// Local/global iterations run.
    pub iterations: u32,
    /// ARAP energy per unit area of the LSCM start.
    pub energy_start: f64,
    /// ARAP energy per unit area at the end.
    pub energy_end: f64,
    /// How it ended.
    pub outcome: ArapOutcome,
}

/// How an ARAP refinement ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ArapOutcome {
    /// Not run: the chart's LSCM itself is not a valid map (a chart that
    /// `flatten` splits, seen by `solve_chart` alone).
    #[default]
    NotRun,
    /// The relative energy change fell below the tolerance.
    Converged,
    /// The iteration cap stopped it first; the result is used all the same
    /// (every iteration lowers the energy).
    IterationCap,
    /// The refined map had a flipped or collapsed triangle or a boundary
    /// crossing, so the chart keeps its LSCM map and has no ARAP one.
    Folded,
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
