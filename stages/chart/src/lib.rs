//! Surface charts (thesis 3.1–3.3): `segment` cuts the surface into charts,
//! `flatten` parameterises each chart by least-squares conformal maps, and
//! `map` places the 2D pattern on a chart and lifts it onto the surface.

pub mod types;

pub use types::*;
