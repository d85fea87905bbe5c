//! Patterns for robodraw: SVG files and JSON stroke lists become strokes in
//! the pattern plane, resampled at a set spacing and smoothed by cubic
//! splines (thesis 5.2.1).
//!
//! Frame: the pattern plane has +x to the right and +y **up** (an SVG's y
//! axis points down and is flipped on load). Units inside: metres.

pub mod strokes;

pub use strokes::{Stroke, Strokes};
