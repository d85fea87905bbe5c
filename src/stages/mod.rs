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

mod mesh;
mod pattern;

use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::pipeline::{Artifacts, CachePolicy, ExportFile, Pipeline, StageDef, StageError};

/// Every stage, in topological order.
pub static PIPELINE: Pipeline = Pipeline { stages: &STAGES };

static STAGES: [StageDef; 2] = [
    StageDef {
        name: "mesh",
        version: 1,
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
        version: 1,
        inputs: &[],
        summary: "load the pattern, resample and smooth its strokes",
        artifact: "Strokes",
        params: pattern::params,
        sources: pattern::sources,
        run: pattern::run,
        cache: CachePolicy::Cached,
        export: pattern::export,
    },
];

/// The JSON Schema of a stage's artifact.
pub fn artifact_schema(stage: &str) -> Option<Value> {
    use crate::schema::schema_for;
    Some(match stage {
        "mesh" => schema_for::<robodraw_mesh::MeshArtifact>(),
        "pattern" => schema_for::<robodraw_pattern::Strokes>(),
        _ => return None,
    })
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
    let m = message.to_string();
    if m.starts_with(|c: char| c.is_ascii_digit()) {
        format!("{path}:{m}")
    } else {
        format!("{path}: {m}")
    }
}
