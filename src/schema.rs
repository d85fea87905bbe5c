//! JSON Schemas (draft-07) generated from the Rust types: the job file's,
//! for editors (`#:schema ../schemas/job.schema.json` in a job file), and
//! each stage's artifact, documenting the cached formats. `schemas/` holds
//! the committed copies; a test fails when they are stale.

use schemars::JsonSchema;
use schemars::generate::SchemaSettings;
use serde_json::Value;

/// The job file's schema.
pub fn job_schema() -> Value {
    schema_for::<crate::job::Job>()
}

/// The schema of stage `stage`'s artifact.
pub fn artifact_schema(stage: &str) -> Option<Value> {
    crate::stages::artifact_schema(stage)
}

/// Draft-07 schema of `T`.
pub fn schema_for<T: JsonSchema>() -> Value {
    let generator = SchemaSettings::draft07().into_generator();
    serde_json::to_value(generator.into_root_schema_for::<T>()).expect("schemas are JSON")
}

/// Every committed schema file: `(file name, schema)`.
pub fn all_schemas() -> Vec<(String, Value)> {
    let mut out = vec![("job.schema.json".to_string(), job_schema())];
    for stage in crate::stages::PIPELINE.stages {
        if let Some(s) = artifact_schema(stage.name) {
            out.push((format!("{}.artifact.schema.json", stage.name), s));
        }
    }
    out
}
