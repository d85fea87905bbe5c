//! Patterns for robodraw: SVG files and JSON stroke lists become strokes in
//! the pattern plane, resampled at a set spacing and smoothed by cubic
//! splines (thesis 5.2.1: "as a pre-processing step, the input 2D pattern is
//! interpolated by cubic splines").
//!
//! Design: [`load`] = read ([`svg`] flattens curves to the tolerance;
//! [`json`] reads the stroke list) → [`smooth`] each polyline (thin, split at
//! corners, C2 spline, equal arc-length resampling) → [`Strokes`]. No I/O:
//! bytes in, artifact out. [`to_svg`] and [`to_json`] export.
//!
//! Frame: the pattern plane has +x to the right and +y **up** (an SVG's y
//! axis points down and is flipped on load, about the page height, so the
//! page's bottom-left corner is the origin). Units inside: metres.

pub mod error;
mod export;
pub mod json;
pub mod smooth;
pub mod spline;
pub mod strokes;
pub mod svg;

pub use error::{ElementRef, PatternError};
pub use export::{to_json, to_svg};
pub use strokes::{PatternInfo, Stroke, Strokes};

/// Bumped whenever the same input and options give different output bytes
/// (part of the engine's cache key).
pub const VERSION: u32 = 1;

/// Refuse to produce more points than this (a spacing typo such as 1e-6 m
/// on a large drawing would otherwise exhaust memory).
pub const MAX_POINTS: usize = 5_000_000;

/// Input format of a pattern file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PatternFormat {
    /// SVG, plain or gzip-compressed (`.svgz`).
    Svg,
    /// The JSON stroke list ([`json`]).
    Json,
}

impl PatternFormat {
    /// From a file extension without the dot, case-insensitive: `svg`,
    /// `svgz`, `json`.
    pub fn from_extension(ext: &str) -> Option<PatternFormat> {
        match ext.to_ascii_lowercase().as_str() {
            "svg" | "svgz" => Some(PatternFormat::Svg),
            "json" => Some(PatternFormat::Json),
            _ => None,
        }
    }
}

/// How a pattern is read and smoothed. SI units; the engine converts the
/// job's `pattern.*_mm` keys.
#[derive(Clone, Debug, PartialEq)]
pub struct PatternOptions {
    /// Curve flattening tolerance, m (job `pattern.tolerance_mm`, default
    /// 0.05 mm): largest distance of the polyline from an SVG curve or arc.
    pub tolerance: f64,
    /// Resampling spacing, m (job `pattern.spacing_mm`, default 1 mm):
    /// consecutive output points are at most this far apart along the curve.
    pub spacing: f64,
    /// Pixels per inch for px and unitless SVG lengths and `"units": "px"`
    /// lists (job `pattern.px_per_inch`); `None` is CSS's 96.
    pub px_per_inch: Option<f64>,
    /// A vertex turning by more than this (degrees) is a corner: the spline
    /// is split there and the corner kept exactly (default 35°: a letter's
    /// or a polygon's corners, not the facets of a flattened curve).
    pub corner_angle_deg: f64,
    /// Strokes shorter than this (m, after smoothing) are dropped. Default 0
    /// keeps everything, including dots (single-point strokes), which
    /// matter: a smiley's eyes may be dots.
    pub min_stroke_length: f64,
}

impl Default for PatternOptions {
    fn default() -> Self {
        PatternOptions {
            tolerance: 0.05e-3,
            spacing: 1e-3,
            px_per_inch: None,
            corner_angle_deg: 35.0,
            min_stroke_length: 0.0,
        }
    }
}

impl PatternOptions {
    fn px_per_inch(&self) -> f64 {
        self.px_per_inch.unwrap_or(96.0)
    }

    fn validate(&self) -> Result<(), PatternError> {
        let positive_mm = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(PatternError::Options(format!(
                    "pattern.{key}_mm must be > 0 (got {} mm)",
                    v * 1e3
                )))
            }
        };
        positive_mm("tolerance", self.tolerance)?;
        positive_mm("spacing", self.spacing)?;
        if let Some(ppi) = self.px_per_inch
            && !(ppi.is_finite() && ppi > 0.0)
        {
            return Err(PatternError::Options(format!(
                "pattern.px_per_inch must be > 0 (got {ppi})"
            )));
        }
        if !(self.corner_angle_deg > 0.0 && self.corner_angle_deg <= 180.0) {
            return Err(PatternError::Options(format!(
                "corner angle must be in (0, 180] degrees (got {})",
                self.corner_angle_deg
            )));
        }
        if !(self.min_stroke_length.is_finite() && self.min_stroke_length >= 0.0) {
            return Err(PatternError::Options(format!(
                "minimum stroke length must be >= 0 (got {} mm)",
                self.min_stroke_length * 1e3
            )));
        }
        Ok(())
    }
}

/// Reads a pattern and returns its strokes, flattened to `opts.tolerance`,
/// smoothed and resampled at `opts.spacing` (see [`smooth`]).
///
/// Errors name the place: the SVG element with id and line:column, or
/// `strokes[i].points[j]` with line:column for JSON.
pub fn load(
    bytes: &[u8],
    format: PatternFormat,
    opts: &PatternOptions,
) -> Result<Strokes, PatternError> {
    opts.validate()?;
    let (polylines, mut info) = match format {
        PatternFormat::Svg => {
            let flat = svg::flatten(bytes, opts.tolerance, opts.spacing, opts.px_per_inch())?;
            (flat.polylines, flat.info)
        }
        PatternFormat::Json => from_json(bytes, opts.px_per_inch())?,
    };
    far_point(&polylines)?;
    let length: f64 = polylines
        .iter()
        .map(|l| polyline_length(&l.points, l.closed))
        .sum();
    if length / opts.spacing > MAX_POINTS as f64 {
        return Err(PatternError::Options(format!(
            "pattern.spacing_mm = {} mm would give {:.0} points over {} mm of strokes (limit {MAX_POINTS}); use a larger spacing",
            opts.spacing * 1e3,
            length / opts.spacing,
            length * 1e3
        )));
    }
    let params = smooth::SmoothParams {
        spacing: opts.spacing,
        corner_angle: opts.corner_angle_deg.to_radians(),
    };
    let total = polylines.len();
    let strokes: Vec<Stroke> = polylines
        .into_iter()
        .map(|l| smooth::smooth(&l.points, l.closed, l.source, params))
        .filter(|s| {
            opts.min_stroke_length == 0.0
                || polyline_length(&s.points, false) >= opts.min_stroke_length
        })
        .collect();
    if strokes.is_empty() {
        return Err(PatternError::Empty(format!(
            "all {total} strokes are shorter than the minimum stroke length {} mm",
            opts.min_stroke_length * 1e3
        )));
    }
    info.bounds = bounds(&strokes);
    Ok(Strokes { strokes, info })
}

/// Largest pattern coordinate accepted, metres. The arm reaches 0.8 m; a
/// coordinate of kilometres is a unit mistake, and at 10²⁶ m the smoothing
/// spline's rounding noise alone would ask for billions of points.
pub const MAX_COORDINATE: f64 = 1e3;

/// Refuses a point farther than [`MAX_COORDINATE`] from the origin.
fn far_point(polylines: &[svg::Polyline]) -> Result<(), PatternError> {
    for l in polylines {
        if let Some((j, p)) =
            (l.points.iter().enumerate()).find(|(_, p)| p.iter().any(|c| c.abs() > MAX_COORDINATE))
        {
            return Err(PatternError::FarPoint {
                stroke: l.source.clone(),
                point: j,
                at_mm: [p[0] * 1e3, p[1] * 1e3],
                limit_m: MAX_COORDINATE,
            });
        }
    }
    Ok(())
}

fn from_json(bytes: &[u8], ppi: f64) -> Result<(Vec<svg::Polyline>, PatternInfo), PatternError> {
    let parsed = json::parse(bytes, ppi)?;
    let polylines: Vec<svg::Polyline> = parsed
        .strokes
        .into_iter()
        .enumerate()
        .map(|(i, (points, closed))| svg::Polyline {
            points,
            closed,
            source: format!("strokes[{i}]"),
        })
        .collect();
    let (size, size_rule) = match parsed.size {
        Some(s) => (
            s,
            format!("JSON size: {} mm x {} mm", s[0] * 1e3, s[1] * 1e3),
        ),
        None => {
            let extent = |axis: usize| {
                polylines
                    .iter()
                    .flat_map(|l| l.points.iter().map(move |p| p[axis]))
                    .fold(0.0_f64, f64::max)
            };
            let s = [extent(0), extent(1)];
            (
                s,
                format!(
                    "JSON without size: page = points' extent from the origin, {} mm x {} mm",
                    s[0] * 1e3,
                    s[1] * 1e3
                ),
            )
        }
    };
    let info = PatternInfo {
        size,
        bounds: [[0.0; 2]; 2],
        size_rule,
        px_per_inch: (parsed.units == json::Units::Px).then_some(ppi),
        warnings: Vec::new(),
    };
    Ok((polylines, info))
}

fn polyline_length(points: &[[f64; 2]], closed: bool) -> f64 {
    let open: f64 = points.windows(2).map(|w| smooth::dist(w[0], w[1])).sum();
    match (closed, points.first(), points.last()) {
        (true, Some(a), Some(b)) => open + smooth::dist(*a, *b),
        _ => open,
    }
}

fn bounds(strokes: &[Stroke]) -> [[f64; 2]; 2] {
    let mut b = [[f64::INFINITY; 2], [f64::NEG_INFINITY; 2]];
    for p in strokes.iter().flat_map(|s| &s.points) {
        for k in 0..2 {
            b[0][k] = b[0][k].min(p[k]);
            b[1][k] = b[1][k].max(p[k]);
        }
    }
    b
}
