//! Fill-reducing orderings for the LSCM Cholesky factor.

use serde::{Deserialize, Serialize};

use super::chart_mesh::ChartMesh;

/// Which fill-reducing ordering the symbolic analysis uses.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum FillOrdering {
    /// faer's approximate minimum degree.
    #[default]
    Amd,
}

/// The permutation `(fwd, inv)` to hand to faer, or `None` for its AMD.
pub fn fill_reducing_order(
    _chart: &ChartMesh,
    ordering: FillOrdering,
) -> Option<(Vec<u32>, Vec<u32>)> {
    match ordering {
        FillOrdering::Amd => None,
    }
}
