//! Triangle meshes for robodraw: the [`Mesh`] type every stage shares, its
//! adjacency ([`topology::Topology`]), the `mesh` stage (loading OBJ, STL and
//! PLY, cleaning with a [`RepairReport`]), OBJ export, and the example bodies
//! robodraw generates itself ([`examples`]).
//!
//! Design: a parser per format turns bytes into positions in file units and
//! triangles, checking every value where it can still name the line or byte
//! (see [`MeshError`]); one cleaning pipeline ([`clean`], steps in [`cleaning`]
//! docs) then scales to metres, welds, drops degenerate, duplicate and
//! unreferenced elements, orients, and reports topology. Problems a real mesh
//! may have and later stages can live with (holes, non-manifold edges,
//! non-orientable parts) are reported, not fatal.
//!
//! Invariant: this crate does no I/O beyond what its callers hand it (bytes
//! in, bytes out), so the engine controls files, caching and error context.

pub mod cleaning;
mod error;
pub mod examples;
mod export;
pub mod mesh;
mod obj;
mod ply;
mod raw;
mod report;
mod stl;
mod text;
pub mod topology;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use cleaning::clean;
pub use error::{MeshError, Place};
pub use export::write_obj;
pub use mesh::Mesh;
pub use report::{
    Encoding, InputSummary, MeshFormat, OrientationReport, OutputSummary, RepairReport,
};
pub use topology::Topology;

/// Version of the stage's output: bump when the same bytes would load into
/// a different artifact (the engine puts it in the cache key).
pub const VERSION: u32 = 1;

/// How to read a mesh file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadOptions {
    /// Metres per file unit: the job's `object.units` (mm → 0.001, m → 1).
    pub metres_per_unit: f64,
}

/// The `mesh` stage's artifact: the cleaned mesh and what cleaning did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MeshArtifact {
    /// The cleaned mesh, metres; invariants in [`Mesh`].
    pub mesh: Mesh,
    /// Every repair with its count, and the topology of `mesh`.
    pub report: RepairReport,
}

/// Loads and cleans a mesh file's bytes. Errors name the line, vertex, face
/// or byte offset; the caller adds the file name.
pub fn load(
    bytes: &[u8],
    format: MeshFormat,
    opts: &LoadOptions,
) -> Result<MeshArtifact, MeshError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(MeshError::Empty {
            detail: ": the file is empty".into(),
        });
    }
    let raw = match format {
        MeshFormat::Obj => obj::parse(bytes)?,
        MeshFormat::Stl => stl::parse(bytes)?,
        MeshFormat::Ply => ply::parse(bytes)?,
    };
    cleaning::clean_raw(raw, opts.metres_per_unit)
}
