//! What the cache stores beside the bytes: per entry a [`Manifest`] (the
//! key's components, so `plan` can say what changed, and the output
//! digest), per job a [`RunRecord`] (the components of its last run).
//!
//! Which inputs go into a stage key, and why (see `pipeline::key`):
//!
//! | component | why |
//! |---|---|
//! | stage name and `VERSION` | a code change that alters output bumps VERSION |
//! | cache epoch | disowns every entry at once if a format changes |
//! | canonical JSON of the job keys the stage reads | only those keys, so unrelated edits keep the entry |
//! | digests of source files (mesh, pattern, pose) | content, not path or mtime: renaming a file keeps the entry |
//! | digests of input artifacts | not upstream keys: an upstream rerun that yields the same bytes stops there (early cutoff) |
//!
//! Not in the key: absolute paths, mtimes, thread counts, log levels, the
//! position of a key in the job file.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::Digest;

/// Version of the manifest file format.
pub const MANIFEST_FORMAT: u32 = 1;

/// The parts a stage key is computed from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeyComponents {
    /// The stage's `VERSION`.
    pub version: u32,
    /// Canonical JSON of the job keys the stage reads.
    pub params: serde_json::Value,
    /// Digest of each input artifact, by upstream stage name.
    pub inputs: BTreeMap<String, Digest>,
    /// Source files read, by job key (e.g. `object.mesh`).
    pub sources: BTreeMap<String, SourceRecord>,
}

/// A source file a stage read.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SourceRecord {
    /// The path as written in the job (relative to the job file).
    pub path: String,
    /// Digest of its bytes.
    pub digest: Digest,
}

/// The stage's output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputRecord {
    /// Digest of the artifact bytes (the blob's name).
    pub digest: Digest,
    /// Size in bytes.
    pub bytes: u64,
    /// Artifact type and encoding, e.g. `MeshArtifact (postcard)`.
    pub artifact: String,
}

/// A cache entry's manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: u32,
    /// Stage name.
    pub stage: String,
    /// The stage key.
    pub key: Digest,
    /// What the key was computed from.
    pub components: KeyComponents,
    /// The output.
    pub output: OutputRecord,
    /// Wall time of the stage run, s.
    pub seconds: f64,
    /// Messages the stage printed (repair report, warnings), replayed on a hit.
    pub notes: Vec<String>,
    /// robodraw version that wrote the entry.
    pub robodraw: String,
    /// Figures measured while the stage ran (wall time, real-time factor):
    /// kept beside the artifact, not in its hashed bytes, because they
    /// depend on the machine.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured: Option<serde_json::Value>,
}

/// The last run of one job file: per stage, its key and components.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The job file (absolute), so `cache gc` can tell live jobs.
    pub job: String,
    /// Per stage, in pipeline order.
    pub stages: BTreeMap<String, StageRecord>,
}

/// One stage in a [`RunRecord`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// The key it had.
    pub key: Digest,
    /// What it was computed from.
    pub components: KeyComponents,
    /// Whether it failed (so no entry was written); absent in records of
    /// older versions, which recorded only stages that did not fail.
    #[serde(default)]
    pub failed: bool,
}
