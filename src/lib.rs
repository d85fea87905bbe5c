//! The robodraw engine: job files, the content-hashed stage DAG, the
//! artifact cache, and the glue that turns each stage library into a
//! pipeline stage. The `robodraw` binary (src/main.rs) is a thin CLI over
//! this library.

pub mod cache;
pub mod diag;
pub mod job;
pub mod live;
pub mod pipeline;
pub mod schema;
pub mod stages;
pub mod telemetry;
