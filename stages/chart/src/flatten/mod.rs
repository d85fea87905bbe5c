//! The `flatten` stage (thesis 3.1): every chart of the segmentation is
//! flattened by least-squares conformal maps, refined as rigid as possible,
//! into a [`ChartUv`], and every flattened chart is valid — no flipped or
//! collapsed triangle, no overlap.
//!
//! Design, per chart:
//! 1. Split the face set into edge-connected components (two pins fix only
//!    one component; a segment chart in several pieces gives several
//!    [`ChartUv`] with the same `source_chart`).
//! 2. Pin the farthest pair of boundary vertices ([`pins`]); a closed chart
//!    is an error.
//! 3. Assemble C = N*N (3.14–3.16) straight into a lower-triangular CSC and
//!    solve it by sparse LLᴴ in c64 — or, when the chart's boundary is
//!    short against its size (the bunny as one chart), by a real sparse
//!    LLᵀ of Re C and a dense complex Schur complement on the boundary
//!    vertices, which is the same elimination ([`lscm`]).
//! 4. Normalise: reflect if the total signed UV area is negative (a mirror
//!    is as conformal as the original, see notes/mesh.md §1.9), scale so the
//!    UV area equals the 3D area — millimetres in the pattern are
//!    millimetres on the surface —, put the area centroid at the origin. The
//!    pins stay on the +u axis, which fixes the rotation.
//! 5. Measure ([`metrics`], [`overlap`]). If the chart is invalid (or more
//!    distorted than the configured limits) bisect it ([`split`]) and
//!    flatten both halves again, recursively: `map` never receives a folded
//!    chart.
//! 6. Refine the valid chart as rigid as possible ([`arap`]) and keep both
//!    maps: `uv` holds the one `flatten.method` names, `alternative` the
//!    other, so `map` can report every stroke under both. *Every* chart is
//!    refined, not only the anchor's: `flatten` runs before `map` knows
//!    where the pattern goes (without an anchor `map`'s placement may
//!    choose any chart), and re-planning after a placement change must not
//!    rerun `flatten`; ARAP costs about as much as the LSCM it starts from
//!    (one more factorisation on the same symbolic analysis, then cheap
//!    iterations), which the stage can afford for the whole atlas. An ARAP
//!    map that folds is dropped and the chart keeps its LSCM.
//!
//! Charts run in parallel on rayon; each solve is sequential and results
//! are gathered in chart order, so the [`Atlas`] bytes do not depend on the
//! thread count.
//!
//! Cost of one [`solve_chart`] on the Stanford bunny as one chart (34,834
//! vertices, 69,451 faces, 5 holes), single thread, 2-core x86_64 VM:
//! `ROBODRAW_EXTRA_MESHES=… cargo bench -p robodraw-chart --bench
//! flatten`, the two builds run back to back at load average ≈ 1. Phases
//! are the medians of 15 cold runs the bench prints first:
//!
//! | phase | before (complex LLᴴ, commit d542292) | now (real–complex split) |
//! |---|---|---|
//! | chart mesh | 3.7 ms | 3.7 ms |
//! | pins | 0.4 ms | 0.3 ms |
//! | assemble (+ pin, before) | 1.9 ms | 1.5 + 0.3 ms |
//! | ordering (AMD) + symbolic | 22.3 ms | 22.4 ms |
//! | numeric | 51.9 ms (c64, nnz(L) 1.79 M) | 36.8 ms (f64, nnz(L) 2.06 M, + dense 223² Schur) |
//! | solve | 9.7 ms | 3.9 ms |
//! | normalise + metrics | 7.1 ms | 3.8 ms |
//! | sum | 97.0 ms | 72.8 ms |
//! | criterion `solve_chart` | 98.5 ms | 69.1 ms |
//!
//! The solve was never doing extra work (one right-hand side, supernodal,
//! one scratch allocation): it reads the factor twice and is bound by
//! memory, so the f64 factor halves it, and the forward sweep now skips
//! the supernodes the pinned right-hand side never reaches. Metrics went
//! from nine divisions per triangle to two. What was tried and did not
//! help is listed in [`lscm`].

pub mod arap;
pub mod chart_mesh;
pub mod lscm;
pub mod metrics;
pub mod overlap;
pub mod pins;
pub mod split;

#[cfg(test)]
mod test_meshes;
#[cfg(test)]
mod tests;

use faer::c64;
use rayon::prelude::*;
use robodraw_mesh::Mesh;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::atlas::{
    AlternativeUv, ArapOutcome, ArapReport, Atlas, ChartMetrics, ChartUv, FlattenMethod,
};
use crate::charts::Charts;
use chart_mesh::ChartMesh;

/// Settings of the `flatten` stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct FlattenConfig {
    /// Which flattening every chart's `uv` holds (see [`FlattenMethod`] and
    /// [`arap`]); both are computed for every chart, so `map` can report
    /// the distortion under each.
    pub method: FlattenMethod,
    /// When the ARAP refinement stops.
    #[serde(skip)]
    #[schemars(skip)]
    pub arap: arap::ArapStop,
    /// Split a chart whose area-weighted mean σ1/σ2 exceeds this. Default
    /// `None` (off): flips, collapse and overlap always split, but how much
    /// angle distortion is acceptable is the segmentation's call (3.2), and
    /// splitting here would shrink the chart the pattern lands on.
    pub max_qc_mean: Option<f64>,
    /// Split a chart whose 99th-percentile area distortion max(r, 1/r)
    /// exceeds this (geogram uses 20 for the 99th/1st percentile ratio).
    /// Default `None` (off), for the same reason.
    pub max_area_p99: Option<f64>,
    /// Deepest bisection of one segment chart before giving up (2³² parts is
    /// more than any mesh has faces, so the default only stops runaway
    /// recursion). Default 32.
    pub max_split_depth: u32,
    /// d_T clamp for near-degenerate triangles, relative to Σ|W|²
    /// (see [`lscm::DEGENERATE_CLAMP`]). Default 1e-10.
    pub degenerate_clamp: f64,
}

impl Default for FlattenConfig {
    fn default() -> Self {
        FlattenConfig {
            method: FlattenMethod::default(),
            arap: arap::ArapStop::default(),
            max_qc_mean: None,
            max_area_p99: None,
            max_split_depth: 32,
            degenerate_clamp: lscm::DEGENERATE_CLAMP,
        }
    }
}

/// Why a chart could not be flattened. Face numbers are mesh face indices.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FlattenError {
    /// `Charts` does not belong to this mesh.
    #[error(
        "the segmentation labels {labels} faces but the mesh has {faces}: segment this mesh again"
    )]
    ChartsMismatch {
        /// Length of `face_chart`.
        labels: usize,
        /// Faces of the mesh.
        faces: usize,
    },
    /// A face label outside `0..chart_count`.
    #[error("face {face} is in chart {chart}, but there are only {chart_count} charts")]
    ChartOutOfRange {
        /// The face.
        face: u32,
        /// Its label.
        chart: u32,
        /// `Charts::chart_count`.
        chart_count: u32,
    },
    /// A chart id no face uses.
    #[error(
        "chart {chart} has no faces: segment must number its charts 0..chart_count without gaps"
    )]
    EmptyChart {
        /// The chart.
        chart: u32,
    },
    /// Nothing to flatten.
    #[error("the face set to flatten is empty")]
    NoFaces,
    /// A face index past the end of the mesh.
    #[error(
        "entry {position} of the face set is face {face}, but the mesh has only {face_count} faces"
    )]
    FaceOutOfRange {
        /// Position in the given face list.
        position: usize,
        /// The index given.
        face: u32,
        /// Faces of the mesh.
        face_count: usize,
    },
    /// A face listed twice.
    #[error("face {face} is listed twice in the face set")]
    DuplicateFace {
        /// The face.
        face: u32,
    },
    /// A closed chart: LSCM needs boundary vertices to pin.
    #[error(
        "the chart of {faces} faces containing face {first_face} is closed (no boundary edge), so LSCM has \
         nothing to pin: cut it into charts with a boundary first (segment does)"
    )]
    NoBoundary {
        /// Faces of the chart.
        faces: usize,
        /// Its smallest face.
        first_face: u32,
    },
    /// All boundary vertices at one point.
    #[error(
        "all boundary vertices of the chart of {faces} faces containing face {first_face} are at one point, so \
         two distinct pins do not exist: weld or remove the faces there"
    )]
    DegeneratePins {
        /// Faces of the chart.
        faces: usize,
        /// Its smallest face.
        first_face: u32,
    },
    /// The pinned LSCM matrix is not numerically positive definite.
    #[error(
        "the LSCM system of the chart of {faces} faces containing face {first_face} is singular ({detail}): \
         look for faces whose corners coincide"
    )]
    Singular {
        /// Faces of the chart.
        faces: usize,
        /// Its smallest face.
        first_face: u32,
        /// Solver diagnostic.
        detail: String,
    },
    /// The sparse solver failed for a reason other than the matrix.
    #[error("the sparse solver failed on a chart of {faces} faces: {detail}")]
    Solver {
        /// Faces of the chart.
        faces: usize,
        /// Solver diagnostic.
        detail: String,
    },
    /// Splitting did not make a part valid.
    #[error(
        "the chart part of {faces} faces containing face {first_face} still has {flipped} flipped, {collapsed} \
         collapsed triangles, {overlaps} boundary crossings and mean σ1/σ2 {qc_mean:.3} after {depth} \
         bisections (faces {listed:?}…): repair the mesh there (sliver or folded triangles) or relax \
         flatten.max_qc_mean / max_area_p99"
    )]
    Unflattenable {
        /// Faces of the part.
        faces: usize,
        /// Its smallest face.
        first_face: u32,
        /// Flipped triangles.
        flipped: u32,
        /// Collapsed triangles.
        collapsed: u32,
        /// Boundary crossings.
        overlaps: u32,
        /// Area-weighted mean σ1/σ2.
        qc_mean: f64,
        /// Bisections so far.
        depth: u32,
        /// Up to 16 faces of the part.
        listed: Vec<u32>,
    },
    /// Context: the segment chart an error happened in.
    #[error("segment chart {chart}: {source}")]
    InChart {
        /// The segment chart.
        chart: u32,
        /// What went wrong.
        source: Box<FlattenError>,
    },
}

/// Flattens every chart of `charts` (3.1). Output charts are in order of
/// `source_chart`, and within one segment chart in order of the bisection
/// tree (first half first); `id` is the position in [`Atlas::charts`].
pub fn flatten(mesh: &Mesh, charts: &Charts, cfg: &FlattenConfig) -> Result<Atlas, FlattenError> {
    let per_chart = faces_per_chart(mesh, charts)?;
    let results: Vec<Result<Vec<ChartUv>, FlattenError>> = per_chart
        .par_iter()
        .enumerate()
        .map(|(c, faces)| {
            flatten_sorted(mesh, faces, cfg, 0).map_err(|e| FlattenError::InChart {
                chart: c as u32,
                source: Box::new(e),
            })
        })
        .collect();
    let mut out = Vec::new();
    for (c, r) in results.into_iter().enumerate() {
        for mut chart in r? {
            chart.id = out.len() as u32;
            chart.source_chart = c as u32;
            out.push(chart);
        }
    }
    Ok(Atlas { charts: out })
}

/// Flattens one face set (any order, no repeats) into one or more valid
/// charts: one per edge-connected component, each split further if it
/// folded. `id` is the position in the returned list and `source_chart` is
/// 0; [`flatten`] renumbers both.
pub fn flatten_faces(
    mesh: &Mesh,
    faces: &[u32],
    cfg: &FlattenConfig,
) -> Result<Vec<ChartUv>, FlattenError> {
    if faces.is_empty() {
        return Err(FlattenError::NoFaces);
    }
    for (position, &face) in faces.iter().enumerate() {
        if face as usize >= mesh.faces.len() {
            return Err(FlattenError::FaceOutOfRange {
                position,
                face,
                face_count: mesh.faces.len(),
            });
        }
    }
    let mut sorted = faces.to_vec();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(FlattenError::DuplicateFace { face: w[0] });
    }
    let mut out = flatten_sorted(mesh, &sorted, cfg, 0)?;
    for (i, c) in out.iter_mut().enumerate() {
        c.id = i as u32;
    }
    Ok(out)
}

/// Faces of each chart, ascending, after checking `charts` against `mesh`.
fn faces_per_chart(mesh: &Mesh, charts: &Charts) -> Result<Vec<Vec<u32>>, FlattenError> {
    if charts.face_chart.len() != mesh.faces.len() {
        return Err(FlattenError::ChartsMismatch {
            labels: charts.face_chart.len(),
            faces: mesh.faces.len(),
        });
    }
    let mut per = vec![Vec::new(); charts.chart_count as usize];
    for (f, &c) in charts.face_chart.iter().enumerate() {
        let list = per
            .get_mut(c as usize)
            .ok_or(FlattenError::ChartOutOfRange {
                face: f as u32,
                chart: c,
                chart_count: charts.chart_count,
            })?;
        list.push(f as u32);
    }
    if let Some(c) = per.iter().position(Vec::is_empty) {
        return Err(FlattenError::EmptyChart { chart: c as u32 });
    }
    Ok(per)
}

/// Flattens ascending `faces`, component by component.
fn flatten_sorted(
    mesh: &Mesh,
    faces: &[u32],
    cfg: &FlattenConfig,
    depth: u32,
) -> Result<Vec<ChartUv>, FlattenError> {
    let chart = ChartMesh::new(mesh, faces);
    let (label, count) = chart.components();
    if count == 1 {
        return flatten_component(mesh, chart, cfg, depth);
    }
    let mut parts = vec![Vec::new(); count as usize];
    for (t, &f) in faces.iter().enumerate() {
        parts[label[t] as usize].push(f);
    }
    let results: Vec<_> = parts
        .par_iter()
        .map(|p| flatten_sorted(mesh, p, cfg, depth))
        .collect();
    let mut out = Vec::new();
    for r in results {
        out.extend(r?);
    }
    Ok(out)
}

/// Flattens one edge-connected chart, bisecting it while its LSCM is
/// invalid, then refines it by ARAP.
///
/// Whether to split is decided on both flattenings together (the LSCM must
/// be a valid map, and both must keep `max_qc_mean` / `max_area_p99`), for
/// either method: the atlas's charts are then the same triangles whichever
/// method the job names, so
/// `map` can compare the two on the very chart it draws on, and a change of
/// `flatten.method` never moves a chart boundary. An ARAP map that folds
/// (possible: local/global steps do not guarantee injectivity) is not used;
/// the chart keeps its valid LSCM ([`ArapOutcome::Folded`]).
fn flatten_component(
    mesh: &Mesh,
    chart: ChartMesh,
    cfg: &FlattenConfig,
    depth: u32,
) -> Result<Vec<ChartUv>, FlattenError> {
    let lscm = solve_lscm(&chart, cfg)?;
    let metrics = metrics::chart_metrics(&chart, &lscm.uv);
    if acceptable(&metrics, cfg) {
        let flat = with_arap(&chart, cfg, lscm, metrics.clone())?;
        if flat
            .alternative
            .as_ref()
            .is_none_or(|a| acceptable(&a.metrics, cfg))
            && acceptable(&flat.metrics, cfg)
        {
            return Ok(vec![flat]);
        }
    }
    let m = &metrics;
    if chart.faces.len() < 2 || depth >= cfg.max_split_depth {
        return Err(FlattenError::Unflattenable {
            faces: chart.faces.len(),
            first_face: chart.faces[0],
            flipped: m.flipped,
            collapsed: m.collapsed,
            overlaps: m.overlaps,
            qc_mean: m.qc_mean,
            depth,
            listed: chart.faces.iter().copied().take(16).collect(),
        });
    }
    let [a, b] = split::bisect(&chart);
    drop(chart);
    let (ra, rb) = rayon::join(
        || flatten_sorted(mesh, &a, cfg, depth + 1),
        || flatten_sorted(mesh, &b, cfg, depth + 1),
    );
    let mut out = ra?;
    out.extend(rb?);
    Ok(out)
}

impl ChartMetrics {
    /// No flipped or collapsed triangle and no boundary crossing: the map is
    /// one-to-one, so `map` can look points up in it.
    pub fn is_valid_map(&self) -> bool {
        self.flipped == 0 && self.collapsed == 0 && self.overlaps == 0 && self.qc_mean.is_finite()
    }
}

fn acceptable(m: &ChartMetrics, cfg: &FlattenConfig) -> bool {
    m.is_valid_map()
        && cfg.max_qc_mean.is_none_or(|t| m.qc_mean <= t)
        && cfg.max_area_p99.is_none_or(|t| m.area_p99 <= t)
}

/// The LSCM of one chart and what the ARAP refinement reuses from it.
pub struct Lscm {
    /// Normalised UV of every local vertex.
    pub uv: Vec<[f64; 2]>,
    /// The two pins.
    pub pins: [u32; 2],
    /// The symbolic analysis of the chart's pattern.
    pub symbolic: lscm::LscmSymbolic,
}

/// LSCM of one edge-connected chart, normalised; no splitting, no ARAP.
pub fn solve_lscm(chart: &ChartMesh, cfg: &FlattenConfig) -> Result<Lscm, FlattenError> {
    let first_face = chart.faces[0];
    let faces = chart.faces.len();
    let boundary = chart.boundary_vertices();
    if boundary.is_empty() {
        return Err(FlattenError::NoBoundary { faces, first_face });
    }
    let pins = pins::farthest_pair(&chart.positions, &boundary)
        .ok_or(FlattenError::DegeneratePins { faces, first_face })?;
    let val = lscm::assemble(chart, cfg.degenerate_clamp);
    let symbolic = lscm::LscmSymbolic::analyse(chart, &val)?;
    let uv = solve_pinned(chart, &symbolic, val, pins)?;
    Ok(Lscm { uv, pins, symbolic })
}

/// The ARAP refinement of `lscm` ([`arap`]), normalised like it: turned to
/// its pins, area-scaled, centred.
pub fn solve_arap(
    chart: &ChartMesh,
    cfg: &FlattenConfig,
    lscm: &Lscm,
) -> Result<(Vec<[f64; 2]>, arap::Refined), FlattenError> {
    let refined = arap::refine(
        chart,
        &lscm.symbolic,
        cfg.degenerate_clamp,
        &lscm.uv,
        lscm.pins[0],
        cfg.arap,
    )?;
    let mut uv = refined.uv.clone();
    arap::align_to_pins(&mut uv, lscm.pins);
    normalise(chart, &mut uv);
    Ok((uv, refined))
}

/// The chart's [`ChartUv`] from its valid LSCM: refined by ARAP, measured,
/// with `uv` per `cfg.method` and the other method as the alternative.
fn with_arap(
    chart: &ChartMesh,
    cfg: &FlattenConfig,
    lscm: Lscm,
    lscm_metrics: ChartMetrics,
) -> Result<ChartUv, FlattenError> {
    let (arap_uv, refined) = solve_arap(chart, cfg, &lscm)?;
    let arap_metrics = metrics::chart_metrics(chart, &arap_uv);
    let folded = !arap_metrics.is_valid_map();
    let report = ArapReport {
        iterations: refined.energies.len() as u32 - 1,
        energy_start: refined.energies[0],
        energy_end: *refined.energies.last().expect("the start is recorded"),
        outcome: if folded {
            ArapOutcome::Folded
        } else if refined.converged {
            ArapOutcome::Converged
        } else {
            ArapOutcome::IterationCap
        },
    };
    let lscm_set = (FlattenMethod::Lscm, lscm.uv, lscm_metrics);
    let arap_set = (FlattenMethod::Arap, arap_uv, arap_metrics);
    let ((method, uv, metrics), alternative) = choose(cfg.method, lscm_set, arap_set);
    Ok(ChartUv {
        id: 0,
        source_chart: 0,
        faces: chart.faces.clone(),
        vertices: chart.vertices.clone(),
        triangles: chart.triangles.clone(),
        uv,
        pins: lscm.pins,
        metrics,
        method,
        alternative: alternative.map(|(method, uv, metrics)| AlternativeUv {
            method,
            uv,
            metrics,
        }),
        arap: report,
    })
}

/// A flattening of one chart: method, UV, metrics.
type UvSet = (FlattenMethod, Vec<[f64; 2]>, ChartMetrics);

/// The chart's UV and its alternative: `method`'s, unless it is ARAP's and
/// that is not a valid map — then the (valid) LSCM, with no alternative.
fn choose(method: FlattenMethod, lscm: UvSet, arap: UvSet) -> (UvSet, Option<UvSet>) {
    match (method, arap.2.is_valid_map()) {
        (_, false) => (lscm, None),
        (FlattenMethod::Lscm, true) => (lscm, Some(arap)),
        (FlattenMethod::Arap, true) => (arap, Some(lscm)),
    }
}

/// One edge-connected chart flattened and measured, no splitting: the LSCM
/// and, when it is a valid map, its ARAP refinement (`uv` per
/// `cfg.method`). An invalid LSCM comes back as it is, to be split.
pub fn solve_chart(chart: &ChartMesh, cfg: &FlattenConfig) -> Result<ChartUv, FlattenError> {
    let lscm = solve_lscm(chart, cfg)?;
    let metrics = metrics::chart_metrics(chart, &lscm.uv);
    if metrics.is_valid_map() {
        return with_arap(chart, cfg, lscm, metrics);
    }
    Ok(ChartUv {
        id: 0,
        source_chart: 0,
        faces: chart.faces.clone(),
        vertices: chart.vertices.clone(),
        triangles: chart.triangles.clone(),
        uv: lscm.uv,
        pins: lscm.pins,
        metrics,
        method: FlattenMethod::Lscm,
        alternative: None,
        arap: ArapReport::default(),
    })
}

/// Pin, factorise, solve and normalise the assembled values `val`
/// ([`lscm::assemble`]) on their analysed pattern.
pub fn solve_pinned(
    chart: &ChartMesh,
    symbolic: &lscm::LscmSymbolic,
    mut val: Vec<c64>,
    pins: [u32; 2],
) -> Result<Vec<[f64; 2]>, FlattenError> {
    let [p, q] = pins.map(|v| chart.positions[v as usize]);
    let dist = robodraw_mesh::mesh::norm(robodraw_mesh::mesh::sub(q, p));
    let rhs = lscm::pin(
        chart,
        &mut val,
        pins,
        [c64::new(0.0, 0.0), c64::new(dist, 0.0)],
    );
    let x = symbolic.factorize(chart, &val)?.solve(chart, rhs)?;
    if x.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
        return Err(FlattenError::Singular {
            faces: chart.faces.len(),
            first_face: chart.faces[0],
            detail: "the solution is not finite".into(),
        });
    }
    let mut uv: Vec<[f64; 2]> = x.iter().map(|z| [z.re, z.im]).collect();
    normalise(chart, &mut uv);
    Ok(uv)
}

/// Step 4 of the module design: orientation, area scale, centring.
pub fn normalise(chart: &ChartMesh, uv: &mut [[f64; 2]]) {
    let mut signed = 0.0;
    let mut area3 = 0.0;
    for (&t, &twice_area) in chart.triangles.iter().zip(&chart.twice_area) {
        signed += metrics::uv_area(uv, t);
        area3 += 0.5 * twice_area;
    }
    let flip = if signed < 0.0 { -1.0 } else { 1.0 };
    let scale = if signed != 0.0 && area3 > 0.0 {
        (area3 / signed.abs()).sqrt()
    } else {
        1.0
    };
    for p in uv.iter_mut() {
        *p = [scale * p[0], flip * scale * p[1]];
    }
    // Area-weighted centroid of the UV triangles.
    let (mut cu, mut cv, mut w) = (0.0, 0.0, 0.0);
    for &t in &chart.triangles {
        let a = metrics::uv_area(uv, t);
        let [p, q, r] = t.map(|v| uv[v as usize]);
        cu += a * (p[0] + q[0] + r[0]) / 3.0;
        cv += a * (p[1] + q[1] + r[1]) / 3.0;
        w += a;
    }
    if w != 0.0 {
        let (cu, cv) = (cu / w, cv / w);
        for p in uv.iter_mut() {
            *p = [p[0] - cu, p[1] - cv];
        }
    }
}
