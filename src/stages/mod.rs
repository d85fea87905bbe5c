//! The glue between the engine and the stage libraries: for each stage, the
//! job keys it reads, the files it reads, how it runs and what it exports.
//! Every stage module has the same shape:
//!
//! - `params(job)`: the job keys the stage reads, as JSON rooted at the job
//!   (only those keys go into its cache key);
//! - `sources(job)`: the files it reads;
//! - `run(ctx)`: job keys (mm, deg) → the library's config (SI), call the
//!   library, wrap errors with the file name;
//! - `export(artifacts, job)`: files other tools open.

mod chart;
mod check;
mod execute;
mod mesh;
mod path;
mod pattern;

pub use execute::{job_name, report_html};

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;

pub use execute::telemetry_messages;

use crate::pipeline::{Artifacts, CachePolicy, ExportFile, Pipeline, StageDef, StageError};

/// Every stage, in topological order.
pub static PIPELINE: Pipeline = Pipeline { stages: &STAGES };

static STAGES: [StageDef; 10] = [
    StageDef {
        name: "mesh",
        version: robodraw_mesh::VERSION,
        inputs: &[],
        summary: "load and clean the object's mesh",
        artifact: "MeshArtifact",
        params: mesh::params,
        sources: mesh::sources,
        run: mesh::run,
        cache: CachePolicy::Cached,
        export: mesh::export,
    },
    StageDef {
        name: "pattern",
        version: robodraw_pattern::VERSION,
        inputs: &[],
        summary: "load the pattern, resample and smooth its strokes (5.2.1)",
        artifact: "Strokes",
        params: pattern::params,
        sources: pattern::sources,
        run: pattern::run,
        cache: CachePolicy::Cached,
        export: pattern::export,
    },
    StageDef {
        name: "segment",
        // 2: slivers left by the footprint merge and the splits join a neighbour.
        // 3: the footprint disc is sized from `placement.size_mm` rounded up to
        //    a √2 ladder, and only that rung is in the key (issue 12).
        version: 3,
        inputs: &["mesh", "pattern"],
        summary: "cut the surface into charts along features (3.2)",
        artifact: "Charts",
        params: chart::segment_params,
        sources: no_sources,
        run: chart::segment_run,
        cache: CachePolicy::Cached,
        export: chart::segment_export,
    },
    StageDef {
        name: "flatten",
        // 2: real–complex split of the solve (same charts, last-bit differences).
        // 3: ARAP refinement (flatten.method, default arap); both flattenings in the atlas.
        version: 3,
        inputs: &["mesh", "segment"],
        summary: "flatten every chart by least-squares conformal maps (3.1), refined as rigid as possible",
        artifact: "Atlas",
        params: chart::flatten_params,
        sources: no_sources,
        run: chart::flatten_run,
        cache: CachePolicy::Cached,
        export: chart::flatten_export,
    },
    StageDef {
        name: "map",
        // 2: the artifact records the UV placement (scale, angle, mirror).
        // 3: the fit-inside placement (issue 11) and the artifact's `fit`.
        // 3: every stroke's distortion under both flattening methods.
        // 4: without an anchor, charts whose ARAP folded are searched last.
        // 5: the artifact's `corner_angle_error_p99` over every corner (issue 11).
        // 6: `pattern.spacing_mm` kept on the surface (points inserted where
        //    the placed pattern is larger than drawn); the exact-disc fallback.
        version: 6,
        inputs: &["mesh", "flatten", "pattern"],
        summary: "place the pattern on a chart and lift it onto the surface (3.3)",
        artifact: "SurfaceStrokes",
        params: chart::map_params,
        sources: no_sources,
        run: chart::map_run,
        cache: CachePolicy::Cached,
        export: chart::map_export,
    },
    StageDef {
        name: "spline",
        version: robodraw_path::VERSION,
        inputs: &["mesh", "map"],
        summary: "C2 splines of position and orientation with pen lifts (3.4, 5.2.1)",
        artifact: "Curves",
        params: path::spline_params,
        sources: no_sources,
        run: path::spline_run,
        cache: CachePolicy::Cached,
        export: path::spline_export,
    },
    StageDef {
        name: "timing",
        version: robodraw_path::VERSION,
        inputs: &["spline"],
        summary: "C2 time law within the limits, contact mode and force (Fig 3.4, 5.2.3)",
        artifact: "TimedPath",
        params: path::timing_params,
        sources: no_sources,
        run: path::timing_run,
        cache: CachePolicy::Cached,
        export: path::timing_export,
    },
    StageDef {
        name: "transform",
        version: robodraw_path::VERSION,
        inputs: &["timing"],
        summary: "the trajectory in the robot base frame by the object's pose (3.38)",
        artifact: "Trajectory",
        params: path::transform_params,
        sources: path::transform_sources,
        run: path::transform_run,
        cache: CachePolicy::Cached,
        export: path::transform_export,
    },
    StageDef {
        name: "check",
        version: robodraw_check::VERSION,
        inputs: &["transform"],
        summary: "joint-space plan by arm-angle IK; refused if it breaks a limit (2.1.2)",
        artifact: "JointPlan",
        params: check::params,
        sources: check::sources,
        run: check::run,
        cache: CachePolicy::Cached,
        export: check::export,
    },
    StageDef {
        name: "execute",
        version: robodraw_execute::VERSION,
        inputs: &["mesh", "transform", "check"],
        summary: "run the plan on the simulated cell: hybrid force/motion control, momentum observer, optical tracking (4, 5)",
        artifact: "Execution",
        params: execute::params,
        sources: execute::sources,
        run: execute::run,
        cache: CachePolicy::Cached,
        export: execute::export,
    },
];

/// The JSON Schema of a stage's artifact.
pub fn artifact_schema(stage: &str) -> Option<Value> {
    use crate::schema::schema_for;
    Some(match stage {
        "mesh" => schema_for::<robodraw_mesh::MeshArtifact>(),
        "pattern" => schema_for::<robodraw_pattern::Strokes>(),
        "segment" => schema_for::<robodraw_chart::Charts>(),
        "flatten" => schema_for::<robodraw_chart::Atlas>(),
        "map" => schema_for::<robodraw_chart::SurfaceStrokes>(),
        "spline" => schema_for::<robodraw_path::Curves>(),
        "timing" => schema_for::<robodraw_path::TimedPath>(),
        "transform" => schema_for::<robodraw_path::Trajectory>(),
        "check" => schema_for::<robodraw_check::JointPlan>(),
        "execute" => schema_for::<robodraw_execute::Execution>(),
        _ => return None,
    })
}

/// For stages that read no files.
fn no_sources(_: &crate::job::JobFile) -> Vec<crate::pipeline::SourceSpec> {
    Vec::new()
}

/// `stage`'s artifact as pretty JSON, the export every stage has.
fn artifact_json<T: Serialize + DeserializeOwned + Send + Sync + 'static>(
    artifacts: &Artifacts,
    stage: &str,
) -> Result<ExportFile, StageError> {
    let a = artifacts.get::<T>(stage)?;
    let text = serde_json::to_string_pretty(&*a)
        .map_err(|e| StageError::new(format!("cannot write JSON: {e}")))?;
    Ok(ExportFile::text(format!("{stage}.json"), text))
}

/// `path: message`, or `path:line:col: …` when the message starts with a position.
fn at_file(path: &str, message: impl std::fmt::Display) -> String {
    let m = crate::diag::printable(&message.to_string());
    if m.starts_with(|c: char| c.is_ascii_digit()) {
        format!("{path}:{m}")
    } else {
        format!("{path}: {m}")
    }
}
