//! Triangle meshes for robodraw: the [`Mesh`] type every stage shares, its
//! adjacency ([`topology::Topology`]), loading (OBJ, STL, PLY), cleaning with a
//! repair report, export, and the example bodies robodraw generates itself.
//!
//! Invariant: this crate does no I/O beyond what its callers hand it (bytes
//! in, bytes out), so the engine controls files, caching and error context.

pub mod mesh;
pub mod topology;

pub use mesh::Mesh;
pub use topology::Topology;
