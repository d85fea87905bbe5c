//! Trajectory stages of robodraw (thesis 3.4, 3.4.1, 5.2.1, 5.2.3): from
//! surface strokes to a time-parameterised pen trajectory in the robot base
//! frame.
//!
//! Design: three pure stages with plain-data artifacts.
//! - [`spline()`] → [`Curves`]: per segment (approach, stroke, transition,
//!   retreat) a C2 cubic spline for position and for the orientation
//!   quaternion, pen lifts that clear the mesh, and an optional
//!   shortest-travel stroke order.
//! - [`timing()`] → [`TimedPath`]: a C2 rest-to-rest time law per segment
//!   (Fig 3.4) within the speed, angular speed and acceleration limits, and
//!   the contact-mode / desired-force schedule (5.2.3).
//! - [`transform()`] → [`Trajectory`]: the path mapped by `T_0^j` (3.38),
//!   with the measured pose read by [`pose`].
//!
//! A plan longer than the check accepts ([`MAX_DURATION_S`]) is refused as
//! soon as that is known, with one message ([`TooLong`], see [`budget`]):
//! by a lower bound before `spline` runs, by the exact duration in
//! `timing`.
//!
//! Both timed artifacts are a [`Timeline`]: a flat list of polynomial
//! pieces that [`Timeline::sample`] (binary search) or a [`Sampler`]
//! (cursor, O(1) for increasing times) evaluate without allocating.

/// Version of the output of `spline`, `timing` and `transform`: bumped
/// whenever the same inputs and settings would give different artifact
/// bytes (part of the engine's cache key for all three stages). 2: travel
/// knots raised by a first guess, clearance reported as a proven bound.
/// 3: distances from [`clearance::Clearance`] instead of parry's `TriMesh`:
/// the same answers except where two faces are exactly as near and parry's
/// pick depended on its BVH (then the last bits of a closest point may
/// differ); identical curves on every mesh the tests try.
/// 4: the timelines of `timing` and `transform` no longer store their
/// derived `start` times and search index (rebuilt on reading, to the same
/// bits); `spline`'s bytes are unchanged.
/// 5: travels keep the whole pen clear (`path.pen_length_mm`) and go round
/// the object where no raised travel clears it (`around`); segments and
/// report say so.
pub const VERSION: u32 = 5;

pub mod around;
pub mod budget;
pub mod clearance;
pub mod cubic;
pub mod export;
pub mod fixtures;
pub mod geom;
pub mod grid;
pub mod order;
pub mod pose;
pub mod retime;
pub mod spline;
pub mod timeline;
pub mod timing;
pub mod transform;

pub use budget::{MAX_DURATION_S, TooLong};
pub use retime::{Motion, MotionLaw, Rates, motions, retime};
pub use spline::{
    CurvePiece, CurveSegment, Curves, Parameterization, SegmentKind, SplineConfig, SplineReport,
    StrokeOrder, spline, spline_on,
};
pub use timeline::{Sample, Sampler, TimePiece, Timeline};
pub use timing::{TimedPath, TimedSegment, TimingConfig, TimingReport, timing};
pub use transform::{Trajectory, transform};

/// Errors of the `spline`, `timing` and `transform` stages and the exports.
/// Each names the place (stroke and point, segment, transition) and what to
/// do.
#[derive(Debug, thiserror::Error)]
pub enum PathError {
    /// Nothing to draw.
    #[error(
        "the surface strokes are empty: nothing to draw; check that the pattern has strokes and lies on the chart"
    )]
    NoStrokes,
    /// A stroke without points.
    #[error("stroke {stroke} has no points; the map stage should drop empty strokes")]
    EmptyStroke {
        /// Stroke index.
        stroke: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("stroke {stroke}, point {point}: {what} is not finite ({value:?})")]
    NonFinite {
        /// Stroke index.
        stroke: usize,
        /// Point index in the stroke.
        point: usize,
        /// Which value.
        what: &'static str,
        /// The value.
        value: [f64; 3],
    },
    /// A normal that is not (close to) unit length.
    #[error(
        "stroke {stroke}, point {point}: normal {normal:?} has length {length:.3}, not 1; \
         the surface normal must be a unit vector pointing out of the object"
    )]
    BadNormal {
        /// Stroke index.
        stroke: usize,
        /// Point index in the stroke.
        point: usize,
        /// The normal as given.
        normal: [f64; 3],
        /// Its length.
        length: f64,
    },
    /// A setting out of range.
    #[error("{key} must be {requirement}, got {value}")]
    BadConfig {
        /// The job key (in job units).
        key: &'static str,
        /// The value in job units.
        value: f64,
        /// What is allowed.
        requirement: &'static str,
    },
    /// A face refers to a vertex that does not exist.
    #[error(
        "the mesh is corrupt: face {face} refers to vertex {vertex}, but there are only \
         {vertices} vertices; load the mesh through the mesh stage"
    )]
    BadFace {
        /// Face index.
        face: usize,
        /// The vertex index it gives.
        vertex: u32,
        /// Number of vertices.
        vertices: usize,
    },
    /// The mesh has no faces, so clearance cannot be checked.
    #[error("the mesh has no faces: transitions between strokes cannot be checked for clearance")]
    EmptyMesh,
    /// A transition could not be kept clear of the mesh.
    #[error(
        "the transition from the end of stroke {from} to the start of stroke {to} brings the pen \
         (its tip or, up to path.pen_length_mm above it, its body) within {clearance_mm:.2} mm \
         of the mesh with the tip at {at_mm:.1?} mm (object frame), less than lift/2 = \
         {required_mm:.2} mm, even raised and on the way round the object; increase \
         path.lift_mm, set path.pen_length_mm to the pen's real length if it is shorter, or \
         check that the mesh faces point outward"
    )]
    Clearance {
        /// Stroke the pen leaves.
        from: usize,
        /// Stroke the pen goes to.
        to: usize,
        /// Smallest signed clearance found, mm (negative: inside the object).
        clearance_mm: f64,
        /// Required clearance, mm.
        required_mm: f64,
        /// Where, mm, object frame.
        at_mm: [f64; 3],
    },
    /// While a stroke is drawn the pen's body comes too near the object.
    #[error(
        "while stroke {stroke} is drawn the pen's body (from twice path.lift_mm to path.pen_length_mm \
         above the tip) comes within {clearance_mm:.2} mm of the mesh with the tip at \
         {at_mm:.1?} mm (object frame), less than lift/2 = {required_mm:.2} mm: the pen would \
         touch the object there; move or shrink the pattern (placement.*), or set \
         path.pen_length_mm to the pen's real length if it is shorter"
    )]
    PenTouches {
        /// The stroke being drawn.
        stroke: usize,
        /// Smallest signed clearance found, mm (negative: inside the object).
        clearance_mm: f64,
        /// Required clearance, mm.
        required_mm: f64,
        /// Where the tip is, mm, object frame.
        at_mm: [f64; 3],
    },
    /// Lifting off a stroke end along its normal goes into the object.
    #[error(
        "stroke {stroke}, point {point}: the point path.lift_mm = {lift_mm} mm along the normal is \
         {depth_mm:.2} mm inside the object; the surface normals must point out of the object \
         (check the mesh orientation), or the lift must fit above the surface there"
    )]
    LiftInside {
        /// Stroke index.
        stroke: usize,
        /// Point index in the stroke (its first or last point).
        point: usize,
        /// How far inside, mm.
        depth_mm: f64,
        /// The lift, mm.
        lift_mm: f64,
    },
    /// The curves artifact has no segments.
    #[error("the curves have no segments; run the spline stage on non-empty strokes")]
    EmptyCurves,
    /// A segment whose piece range is empty or outside the pieces.
    #[error(
        "curves segment {segment} refers to pieces that do not exist; the curves artifact is corrupt"
    )]
    BadSegment {
        /// Segment index.
        segment: usize,
    },
    /// The plan lasts (or would last at least) longer than robodraw checks.
    #[error("{0}")]
    TooLong(TooLong),
    /// A re-timing's laws do not fit the trajectory (a bug in the caller).
    #[error("re-timing the trajectory: {reason}")]
    Retime {
        /// What did not fit.
        reason: String,
    },
    /// Making a picture failed.
    #[error("picture: {message}")]
    Image {
        /// What failed.
        message: String,
    },
}
