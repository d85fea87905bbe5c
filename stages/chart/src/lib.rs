//! Surface charts (thesis 3.1–3.3): `segment` cuts the surface into charts,
//! `flatten` parameterises each chart by least-squares conformal maps, and
//! `map` places the 2D pattern on a chart and lifts it onto the surface.
//!
//! Artifacts: [`Charts`] (segment), [`Atlas`] (flatten), [`SurfaceStrokes`]
//! (map). They are the contract between these stages and `spline`.

pub mod anchor;
pub mod atlas;
pub mod charts;
pub mod export;
pub mod flatten;
pub mod map;
pub mod segment;
pub mod surface;

pub use anchor::{Anchor, AnchorError, SnappedAnchor};
pub use atlas::{
    AlternativeUv, ArapOutcome, ArapReport, Atlas, ChartMetrics, ChartUv, FlattenMethod,
};
pub use charts::Charts;
pub use flatten::{FlattenConfig, FlattenError, flatten, flatten_faces};
pub use map::{
    FitMode, MapError, NearestAnchor, NormalMode, NotFitAtAnchor, Outside, Placement, map,
};
pub use segment::{Footprint, SegmentConfig, SegmentError, segment};
pub use surface::{
    CornerAngleP99, FitReport, FitRule, MethodDistortion, StrokeDistortion, SurfacePoint,
    SurfaceStroke, SurfaceStrokes, UvPlacement,
};
