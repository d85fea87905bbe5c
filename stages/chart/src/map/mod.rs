//! The `map` stage (thesis 3.3): place the 2D pattern on a flattened chart
//! and lift every pattern point onto the object surface.
//!
//! 1. Place (`placement`, `search`): a similarity from the pattern plane
//!    into a chart's UV plane, (3.22)–(3.27), with the anchor, size,
//!    rotation and up direction users need on top. Which chart and where:
//!    - no anchor, no size: over every chart that can be drawn on, the
//!      largest pattern whose every point lies inside the chart with
//!      `placement.margin`, never larger than the γ fit of (3.25) — the
//!      thesis's bounding-box centre (3.22) and fit (3.25) assume a
//!      rectangular chart, and real charts are not (issue 11);
//!    - no anchor, a size: the same search decides which chart has room,
//!      and the pattern goes where it has the most; a size that fits
//!      nowhere is refused naming the largest that does (or shrunk to it
//!      with `placement.fit = "shrink"`);
//!    - an anchor, no size: the largest pattern that fits around the
//!      anchor, at most the γ fit;
//!    - an anchor and a size: placed as given; when a point falls outside,
//!      the refusal names the largest `size_mm` that fits at the anchor and
//!      the nearest anchor at which the size fits (or, with `fit =
//!      "shrink"`, the pattern is shrunk to that size).
//! 2. Locate every placed point in a UV triangle (`locate`, 3.3.1) and lift
//!    it by barycentric interpolation (`lift`, (3.29)–(3.31)), with the face
//!    normal (thesis) or interpolated vertex normals (default: the pen's
//!    orientation does not jump at triangle edges). With `clip` a stroke is
//!    cut where it leaves the chart.
//! 3. Report the distortion of every stroke (`distortion`).
//!
//! UV is in metres with UV area = 3D area (flatten's contract), but a
//! conformal map's scale varies over a curved chart: a UV scale s is s·ℓ on
//! the surface, ℓ the chart's local length scale under the pattern
//! (`lift::ChartView::local_length_scale`). Searches run in UV; sizes the
//! user gives or is told are surface sizes (ℓ at the pattern's centre).

mod densify;
mod distortion;
pub(crate) mod field;
mod lift;
mod locate;
mod placement;
mod search;
#[cfg(test)]
mod tests;

use robodraw_mesh::Mesh;
use robodraw_mesh::mesh::{dot, norm};
use robodraw_pattern::Strokes;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::anchor::{Anchor, AnchorError, SnappedAnchor, snap};
use crate::atlas::{ArapOutcome, Atlas, ChartUv, FlattenMethod};
use crate::surface::{
    CornerAngleP99, FitReport, FitRule, SurfacePoint, SurfaceStroke, SurfaceStrokes, UvPlacement,
};
use field::boundary_segments;
use lift::ChartView;
use locate::{Hit, bbox};
use placement::{Similarity, fit_scale, rotated_extent};
use search::{Fit, Fitter, Shape, Turned};

/// Which normal a surface point carries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub enum NormalMode {
    /// Barycentric blend of area-weighted vertex normals, renormalised:
    /// continuous across triangle edges, so the pen does not jump.
    #[default]
    Interpolated,
    /// The normal of the face that holds the point (thesis 3.3.2).
    Face,
}

/// What to do when the pattern does not fit at the size asked for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub enum FitMode {
    /// Refuse, naming the largest size that fits and where the size fits.
    #[default]
    Refuse,
    /// Shrink the pattern to the largest size that fits, with a warning.
    Shrink,
}

/// Where and how the pattern goes on the surface (job keys `placement.*`,
/// converted to SI by the engine).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Placement {
    /// Where the pattern's bounding-box centre goes; `None`: where the
    /// search finds the most room.
    pub anchor: Option<Anchor>,
    /// Width of the pattern's bounding box on the surface, metres; `None`:
    /// the largest that fits, at most the γ fit (3.25). The UV scale is
    /// corrected by the chart's local length scale under the pattern, so
    /// this is the width on the surface, not in UV.
    pub size: Option<f64>,
    /// γ of (3.25): the largest size chosen without `size` is at most γ
    /// times the fit of the pattern's box into the chart's. Default 0.8.
    pub gamma: f64,
    /// Least distance from every placed point to the chart's boundary, as
    /// a fraction of the placed pattern's larger side (rotated bounding
    /// box), where robodraw chooses the size or the place. Default 0.02.
    pub margin: f64,
    /// What to do when `size` does not fit.
    pub fit: FitMode,
    /// Rotation of the pattern about the surface normal, radians,
    /// counter-clockwise seen from outside (3.26).
    pub rotation: f64,
    /// Object-frame direction the pattern's +y follows (projected into the
    /// tangent plane at the pattern centre); `None`: the chart's +v.
    pub up: Option<[f64; 3]>,
    /// Cut strokes where they leave the chart instead of failing.
    pub clip: bool,
    /// Normal carried by every point.
    pub normals: NormalMode,
    /// Largest distance between consecutive points on the surface, metres
    /// (`pattern.spacing_mm`): where the placed pattern is larger than
    /// drawn, points are inserted between the pattern's own
    /// (module `densify`). `None`: the pattern's points only.
    pub spacing: Option<f64>,
}

impl Default for Placement {
    fn default() -> Self {
        Placement {
            anchor: None,
            size: None,
            gamma: 0.8,
            margin: 0.02,
            fit: FitMode::Refuse,
            rotation: 0.0,
            up: None,
            clip: false,
            normals: NormalMode::Interpolated,
            spacing: None,
        }
    }
}

/// The nearest anchor at which the requested size fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearestAnchor {
    /// The surface point, object frame, metres.
    pub point: [f64; 3],
    /// How far it is from the given anchor across the chart, metres.
    pub distance: f64,
}

/// The first pattern point that falls outside the chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Outside {
    /// Stroke index.
    pub stroke: usize,
    /// Where the stroke came from.
    pub source_name: String,
    /// Point index.
    pub point: usize,
    /// Distance from the chart in the UV plane (≈ on the surface), m.
    pub distance: f64,
}

/// Why `map` failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    /// The anchor could not be placed on the surface.
    #[error("placement.anchor: {0}")]
    Anchor(#[from] AnchorError),
    /// The atlas has no chart.
    #[error("the atlas has no chart: flatten produced nothing to draw on")]
    EmptyAtlas,
    /// The pattern has no point.
    #[error("the pattern has no points: nothing to map")]
    EmptyPattern,
    /// A pattern point with a NaN or infinite coordinate.
    #[error("pattern stroke {stroke} ({source_name}) point {point} is not finite: {value:?}")]
    PatternNotFinite {
        /// Stroke index.
        stroke: usize,
        /// Where the stroke came from.
        source_name: String,
        /// Point index.
        point: usize,
        /// The point.
        value: [f64; 2],
    },
    /// A placement setting is outside its range.
    #[error("placement.{key} = {value} is invalid: {expected}")]
    Config {
        /// Job key below `placement.`.
        key: &'static str,
        /// The value given (in SI units).
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// The anchor's face is in no atlas chart.
    #[error(
        "the anchor's face {face} is in no flattened chart; the atlas does not belong to this mesh"
    )]
    AnchorNotInAtlas {
        /// The face.
        face: u32,
    },
    /// The chart cannot be used: its UV is not a valid flattening.
    #[error("chart {chart} (segment chart {source_chart}) cannot be drawn on: {reason}")]
    ChartNotFlat {
        /// Atlas chart.
        chart: u32,
        /// Its segment chart.
        source_chart: u32,
        /// What is wrong.
        reason: String,
    },
    /// `placement.up` is (nearly) along the surface normal.
    #[error(
        "placement.up {up:?} is along the surface normal {normal:?} at the pattern centre, \
         so it gives no direction in the surface; choose a direction along the surface"
    )]
    UpAlongNormal {
        /// The up direction given.
        up: [f64; 3],
        /// The normal at the pattern centre.
        normal: [f64; 3],
    },
    /// With an anchor, the pattern does not fit the anchor's chart (boxed:
    /// the hints make it the largest error by far).
    #[error("{0}")]
    DoesNotFitAtAnchor(Box<NotFitAtAnchor>),
    /// Without an anchor, the requested size fits on no chart.
    #[error(
        "placement.size_mm = {:.1} fits on no chart: the largest size that fits anywhere \
         (inside chart {chart}, with the {:.0} % margin) is {:.1} mm; set placement.size_mm to at most that, \
         leave it out for the largest, or set placement.fit = \"shrink\"",
        .requested * 1e3, .margin * 100.0, floor_tenth_mm(*.largest)
    )]
    FitsNowhere {
        /// `placement.size_mm` in metres.
        requested: f64,
        /// The largest width (m) that fits anywhere.
        largest: f64,
        /// The chart where it does.
        chart: u32,
        /// `placement.margin`.
        margin: f64,
    },
    /// No chart can take even a small pattern (every chart is a sliver).
    #[error(
        "no chart has room for the pattern: every one of the {charts} charts is too thin or \
         cannot be drawn on; set placement.anchor and placement.size_mm with placement.clip = true"
    )]
    NoRoom {
        /// Charts of the atlas.
        charts: usize,
    },
    /// A pattern point falls outside the chart (after a placement that was
    /// checked to fit: the chart's point location disagrees with itself).
    #[error(
        "pattern stroke {stroke} ({source_name}) point {point} falls {:.2} mm outside chart {chart}; {hint}",
        .distance * 1e3
    )]
    PointOutside {
        /// Stroke index.
        stroke: usize,
        /// Where the stroke came from.
        source_name: String,
        /// Point index.
        point: usize,
        /// Distance from the chart in the UV plane (≈ on the surface), m.
        distance: f64,
        /// The chart.
        chart: u32,
        /// What to do.
        hint: String,
    },
}

/// A width in mm, rounded down to 0.1 mm: a size the user copies from a
/// message must fit.
fn floor_tenth_mm(metres: f64) -> f64 {
    (metres * 1e4).floor() / 10.0
}

/// Why a pattern does not fit at its anchor, with the hints that help.
#[derive(Debug, Clone, PartialEq)]
pub struct NotFitAtAnchor {
    /// The anchor's chart.
    pub chart: u32,
    /// `placement.size_mm` in metres (`None`: the largest was asked for).
    pub requested: Option<f64>,
    /// The first point that falls outside at the requested size.
    pub outside: Option<Outside>,
    /// The largest width (m, on the surface) that fits at the anchor
    /// with the margin; 0 when none does (the anchor is on the boundary).
    pub largest: f64,
    /// `placement.margin`.
    pub margin: f64,
    /// The nearest anchor at which the requested size fits on this chart.
    pub nearest: Option<NearestAnchor>,
    /// A nearest anchor was found on this chart, but the caller, who cut
    /// the chart again around it as a job anchored there would, found that
    /// the size does not fit there either, and dropped it from `nearest`.
    pub nearest_refuted: bool,
    /// The segment chart the anchor's chart came from, and into how many
    /// charts flatten split it (> 1: it did not flatten in one piece).
    pub split: (u32, usize),
}

impl std::fmt::Display for NotFitAtAnchor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&does_not_fit(self))
    }
}

fn does_not_fit(e: &NotFitAtAnchor) -> String {
    let NotFitAtAnchor {
        chart,
        requested,
        outside,
        largest,
        margin,
        nearest,
        nearest_refuted,
        split: (source, parts),
    } = e;
    let mut s = match (requested, outside) {
        (Some(w), Some(o)) => format!(
            "at placement.size_mm = {:.1} pattern stroke {} ({}) point {} falls {:.2} mm outside chart {chart}",
            w * 1e3,
            o.stroke,
            o.source_name,
            o.point,
            o.distance * 1e3
        ),
        _ => format!("the pattern does not fit chart {chart} at the anchor"),
    };
    if *parts > 1 {
        s += &format!(
            " (segment chart {source} was split by flatten into {parts} parts: it did not flatten \
             in one piece, so the pattern straddles a chart boundary; a flatter area holds more)"
        );
    }
    if *largest > 0.0 {
        s += &format!(
            "; the largest size that fits at this anchor (with the {:.0} % margin) is placement.size_mm = {:.1}",
            margin * 100.0,
            floor_tenth_mm(*largest)
        );
    } else {
        s += "; the anchor lies on the chart's boundary, so nothing fits around it";
    }
    match (requested, nearest) {
        (Some(w), Some(n)) => {
            s += &format!(
                "; at size_mm = {:.1} it fits with the anchor at point_mm = [{:.1}, {:.1}, {:.1}] \
                 (object frame, {:.1} mm away)",
                w * 1e3,
                n.point[0] * 1e3,
                n.point[1] * 1e3,
                n.point[2] * 1e3,
                n.distance * 1e3
            )
        }
        (Some(w), None) if *nearest_refuted => {
            s += &format!(
                "; at size_mm = {:.1} it fits near this anchor only on this chart, not on the \
                 chart segment cuts around the nearest such anchor: move the anchor to a larger, flatter \
                 area or lower the size",
                w * 1e3
            )
        }
        (Some(w), None) => {
            s += &format!(
                "; at size_mm = {:.1} it fits nowhere on this chart",
                w * 1e3
            )
        }
        _ => {}
    }
    s + "; or set placement.fit = \"shrink\" or placement.clip = true"
}

/// The pattern's points and box.
struct PatternGeom {
    lo: [f64; 2],
    hi: [f64; 2],
    /// p_cent (3.23).
    centre: [f64; 2],
    /// The dimension `size` sets: the width, or the height of a pattern of
    /// no width (a vertical line's width is rounding noise, 1e-17 m for a
    /// line at x = 100 mm: widths below 1e-9 of the height count as 0).
    width: f64,
    /// The search's view of the points, built on first use (an anchor with
    /// a size that fits needs none).
    shape: std::sync::OnceLock<Shape>,
    points: Vec<[f64; 2]>,
}

impl PatternGeom {
    fn new(strokes: &Strokes) -> Result<PatternGeom, MapError> {
        let points = pattern_points(strokes)?;
        let (lo, hi) = bbox(&points);
        let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let (w0, h0) = (hi[0] - lo[0], hi[1] - lo[1]);
        Ok(PatternGeom {
            lo,
            hi,
            centre,
            width: if w0 > 1e-9 * h0 { w0 } else { h0 },
            shape: std::sync::OnceLock::new(),
            points,
        })
    }

    fn shape(&self) -> &Shape {
        self.shape
            .get_or_init(|| Shape::new(&self.points, self.centre))
    }

    /// Pattern scale that makes the pattern `w` wide (1 for a point).
    fn scale_for_width(&self, w: f64) -> f64 {
        if self.width > 0.0 {
            w / self.width
        } else {
            1.0
        }
    }
}

/// One chart turned for the pattern: the view, the angle and what follows.
struct Oriented<'a> {
    index: usize,
    view: ChartView<'a>,
    /// θ: rotation plus the angle that turns +y onto `up`.
    theta: f64,
    mirror: f64,
    /// Extent of the turned pattern box, pattern units.
    extent: [f64; 2],
    /// The chart's UV bounding box size.
    chart_size: [f64; 2],
}

impl<'a> Oriented<'a> {
    /// `chart`, turned by `p` with `up` taken at UV point `at` (in triangle
    /// `tri`, or the one holding `at`).
    fn new(
        mesh: &'a Mesh,
        atlas: &'a Atlas,
        index: usize,
        p: &Placement,
        normals: NormalMode,
        pat: &PatternGeom,
        at: impl FnOnce(&ChartView) -> ([f64; 2], u32),
    ) -> Result<Oriented<'a>, MapError> {
        let chart = &atlas.charts[index];
        let view = ChartView::new(mesh, chart, normals);
        let mirror = view.orientation();
        let (_, tri) = at(&view);
        let theta = p.rotation + up_angle(mesh, &view, chart, tri, p.up, mirror)?;
        let (clo, chi) = bbox(&chart.uv);
        Ok(Oriented {
            index,
            view,
            theta,
            mirror,
            extent: rotated_extent(pat.lo, pat.hi, theta),
            chart_size: [chi[0] - clo[0], chi[1] - clo[1]],
        })
    }

    fn half_diagonal(&self) -> f64 {
        0.5 * self.extent[0].hypot(self.extent[1])
    }

    /// The turned shape with the job's margin.
    fn turned(&self, pat: &PatternGeom, margin: f64) -> Turned {
        let m = Similarity::new(1.0, self.theta, self.mirror, [0.0; 2], [0.0; 2]).m;
        Turned::new(pat.shape(), m, margin * self.extent[0].max(self.extent[1]))
    }

    /// Surface metres per UV metre around `centre` for a pattern at UV
    /// scale `s`.
    fn length_scale(&self, centre: [f64; 2], s: f64) -> f64 {
        let tri = nearest_triangle(&self.view, centre);
        self.view
            .local_length_scale(centre, s * self.half_diagonal(), tri)
    }

    /// The γ-fit scale (3.25) with coefficient `gamma`.
    fn gamma_fit(&self, gamma: f64) -> f64 {
        fit_scale(gamma, self.chart_size, self.extent)
    }
}

/// A chosen placement.
struct Placed<'a> {
    chart: Oriented<'a>,
    centre: [f64; 2],
    scale: f64,
    surface_scale: f64,
    fit: FitReport,
}

/// Maps `strokes` onto the surface (thesis 3.3).
///
/// The result's points carry position, normal, face, barycentric
/// coordinates (in the mesh face's corner order) and UV; every stroke
/// carries its length ratio and largest corner angle error, and every
/// pattern stroke its distortion under both flattening methods
/// (`distortion::compare`: the same placement on the other flattening).
pub fn map(
    mesh: &Mesh,
    atlas: &Atlas,
    strokes: &Strokes,
    p: &Placement,
) -> Result<SurfaceStrokes, MapError> {
    // What does not depend on the flattening is prepared once for both.
    validate(p)?;
    if atlas.charts.is_empty() {
        return Err(MapError::EmptyAtlas);
    }
    let pat = PatternGeom::new(strokes)?;
    let snapped = p.anchor.as_ref().map(|a| snap(mesh, a)).transpose()?;
    let other_atlas = distortion::swapped(atlas);
    let (main, other) = rayon::join(
        || map_on(mesh, atlas, strokes, p, &pat, snapped.as_ref()),
        || {
            other_atlas
                .as_ref()
                .map(|a| map_on(mesh, a, strokes, p, &pat, snapped.as_ref()))
        },
    );
    let (mut main, main_corners) = main?;
    // The other method may not fit where this one does: then it has no figures.
    let other = other
        .and_then(Result::ok)
        .filter(|(o, _)| o.method != main.method);
    distortion::compare(
        &mut main,
        other.as_ref().map(|(o, _)| o),
        strokes.strokes.len(),
    );
    let mine = Some(distortion::percentile_99(main_corners));
    let theirs = other.map(|(_, corners)| distortion::percentile_99(corners));
    main.corner_angle_error_p99 = match main.method {
        FlattenMethod::Lscm => CornerAngleP99 {
            lscm: mine,
            arap: theirs,
        },
        FlattenMethod::Arap => CornerAngleP99 {
            lscm: theirs,
            arap: mine,
        },
    };
    Ok(main)
}

/// What [`Lifter`] makes of the strokes: the surface strokes, and the
/// corner angle error of every corner of them, degrees.
#[derive(Default)]
struct Lifted {
    strokes: Vec<SurfaceStroke>,
    corner_errors_deg: Vec<f64>,
}

/// [`map`] on one flattening, without the comparison (`p` validated,
/// `atlas` not empty, `pat` the pattern's and `snapped` its anchor's); with
/// the corner angle error of every corner, degrees.
fn map_on(
    mesh: &Mesh,
    atlas: &Atlas,
    strokes: &Strokes,
    p: &Placement,
    pat: &PatternGeom,
    snapped: Option<&SnappedAnchor>,
) -> Result<(SurfaceStrokes, Vec<f64>), MapError> {
    let placed = match snapped {
        Some(s) => at_anchor(mesh, atlas, strokes, pat, s, p)?,
        None => search_charts(mesh, atlas, pat, p)?,
    };
    let Placed {
        chart: o,
        centre,
        scale,
        surface_scale,
        fit,
    } = placed;
    // The search looks at charts with face normals (vertex normals cost a
    // pass over the mesh); the chart chosen is lifted with the job's.
    let view = if p.anchor.is_none() && p.normals != NormalMode::Face {
        ChartView::new(mesh, &atlas.charts[o.index], p.normals)
    } else {
        o.view
    };
    let sim = Similarity::new(scale, o.theta, o.mirror, pat.centre, centre);
    let lifter = Lifter {
        view: &view,
        sim,
        surface_scale,
        clip: p.clip,
        atlas,
        chart_index: o.index,
    };
    let mut out = Lifted::default();
    let max_step = p.spacing.map(|s| s / surface_scale);
    for (si, stroke) in strokes.strokes.iter().enumerate() {
        let dense = max_step.and_then(|m| densify::densify(stroke, m));
        lifter.stroke(si, dense.as_ref().unwrap_or(stroke), &mut out)?;
    }
    let surface = SurfaceStrokes {
        chart: atlas.charts[o.index].id,
        placement: UvPlacement {
            scale,
            surface_scale,
            rotation_deg: o.theta.to_degrees(),
            mirrored: o.mirror < 0.0,
            pattern_centre: pat.centre,
            uv_centre: centre,
        },
        strokes: out.strokes,
        fit,
        method: atlas.charts[o.index].method,
        distortion: Vec::new(),
        corner_angle_error_p99: CornerAngleP99::default(),
    };
    Ok((surface, out.corner_errors_deg))
}

/// Of the candidates `(bound, chart)` in descending order of bound, the one
/// with the largest pattern that fits: `(width, chart, fit, margin unit)`.
/// Capped by γ without a size, by the box fit (nothing larger can fit)
/// with one.
fn largest_fit<'a>(
    atlas: &'a Atlas,
    pat: &PatternGeom,
    p: &Placement,
    order: Vec<(f64, Oriented<'a>)>,
) -> Option<(f64, Oriented<'a>, Fit, f64)> {
    let gamma = if p.size.is_some() { 1.0 } else { p.gamma };
    let mut best: Option<(f64, Oriented, Fit, f64)> = None;
    for (bound, o) in order {
        if best.as_ref().is_some_and(|b| bound <= b.0) {
            break;
        }
        let chart = &atlas.charts[o.index];
        let edges = boundary_segments(&chart.uv, &chart.triangles);
        let fitter = Fitter::new(&edges, &o.view.loc);
        let turned = o.turned(pat, p.margin);
        let Some(fit) = fitter.largest(&turned, o.gamma_fit(gamma)) else {
            continue;
        };
        let ell = o.length_scale(fit.centre, fit.scale);
        let width = fit.scale * ell * pat.width;
        if best.as_ref().is_none_or(|b| width > b.0) {
            best = Some((width, o, fit, turned.margin()));
        }
    }
    best
}

/// No anchor: the chart and placement with the largest pattern that fits
/// (at most the γ fit), or, with `size`, where that size has most room.
///
/// Candidates are every chart that can be drawn on (not only the largest:
/// a large chart can be a thin band, and a smaller, rounder one hold a
/// larger pattern). They are searched in order of their bound — the fit of
/// the pattern's box into the chart's box, in surface units at the chart's
/// mean length scale (1: flatten makes the UV area the surface area) — and
/// a chart whose bound is below the best width found is skipped. `up` is
/// taken at each chart's deepest point; a chart along which `up` gives no
/// direction is no candidate.
fn search_charts<'a>(
    mesh: &'a Mesh,
    atlas: &'a Atlas,
    pat: &PatternGeom,
    p: &Placement,
) -> Result<Placed<'a>, MapError> {
    let mut order = Vec::new();
    let mut first_err = None;
    for i in 0..atlas.charts.len() {
        if check_chart(&atlas.charts[i]).is_err() {
            continue;
        }
        let centre_of_box = |v: &ChartView| {
            let (lo, hi) = bbox(&atlas.charts[i].uv);
            let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
            (c, nearest_triangle(v, c))
        };
        match Oriented::new(mesh, atlas, i, p, NormalMode::Face, pat, centre_of_box) {
            Ok(o) => {
                let bound = o.gamma_fit(1.0) * pat.width;
                order.push((bound, o));
            }
            Err(e) => first_err = first_err.or(Some(e)),
        }
    }
    if order.is_empty() {
        return Err(first_err.unwrap_or(MapError::NoRoom {
            charts: atlas.charts.len(),
        }));
    }
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.index.cmp(&b.1.index)));
    // Charts whose ARAP refinement folded keep their LSCM map and its length
    // error: under `flatten.method = "arap"` they are searched only when no
    // other chart holds the pattern (a smaller length-true drawing is what
    // the method was asked for; under "lscm" no chart is set aside).
    let (kept, set_aside): (Vec<_>, Vec<_>) = order
        .into_iter()
        .partition(|(_, o)| atlas.charts[o.index].arap.outcome != ArapOutcome::Folded);
    let best = largest_fit(atlas, pat, p, kept).or_else(|| largest_fit(atlas, pat, p, set_aside));
    let Some((width, o, fit, margin_unit)) = best else {
        return Err(MapError::NoRoom {
            charts: atlas.charts.len(),
        });
    };
    let report = |rule, fit: Fit, requested| FitReport {
        rule,
        of_gamma_fit: fit.scale / o.gamma_fit(p.gamma),
        margin: fit.scale * margin_unit,
        width: fit.scale * o.length_scale(fit.centre, fit.scale) * pat.width,
        requested,
    };
    let Some(w) = p.size else {
        let fit_report = report(FitRule::Largest, fit, None);
        return Ok(placed(o, fit, fit_report));
    };
    if w > width {
        if p.fit == FitMode::Refuse {
            return Err(MapError::FitsNowhere {
                requested: w,
                largest: width,
                chart: atlas.charts[o.index].id,
                margin: p.margin,
            });
        }
        let fit_report = report(FitRule::Shrunk, fit, Some(w));
        return Ok(placed(o, fit, fit_report));
    }
    // The size fits on this chart: put it where it has most room, its UV
    // scale corrected by the length scale there.
    let chart = &atlas.charts[o.index];
    let edges = boundary_segments(&chart.uv, &chart.triangles);
    let fitter = Fitter::new(&edges, &o.view.loc);
    let turned = o.turned(pat, p.margin);
    let s_pattern = pat.scale_for_width(w);
    let mut at = Fit {
        centre: fit.centre,
        scale: s_pattern / o.length_scale(fit.centre, fit.scale),
    };
    for _ in 0..2 {
        let Some(f) = fitter.at_scale(&turned, at.scale) else {
            break;
        };
        let s = s_pattern / o.length_scale(f.centre, f.scale);
        let f = Fit { scale: s, ..f };
        if !fitter.fits_exactly(&turned, f) {
            break;
        }
        at = f;
    }
    let surface_scale = s_pattern;
    let fit_report = FitReport {
        width: w,
        ..report(FitRule::Sized, at, None)
    };
    drop(fitter);
    Ok(Placed {
        centre: at.centre,
        scale: at.scale,
        surface_scale,
        fit: fit_report,
        chart: o,
    })
}

/// A searched placement as [`Placed`], its surface scale at its centre.
fn placed(o: Oriented<'_>, fit: Fit, report: FitReport) -> Placed<'_> {
    let surface_scale = fit.scale * o.length_scale(fit.centre, fit.scale);
    Placed {
        chart: o,
        centre: fit.centre,
        scale: fit.scale,
        surface_scale,
        fit: report,
    }
}

/// With an anchor: the anchor's chart, the pattern centred on the anchor;
/// the largest that fits without a size, the size checked with one.
fn at_anchor<'a>(
    mesh: &'a Mesh,
    atlas: &'a Atlas,
    strokes: &Strokes,
    pat: &PatternGeom,
    s: &SnappedAnchor,
    p: &Placement,
) -> Result<Placed<'a>, MapError> {
    let index = chart_of_face(atlas, s.face).ok_or(MapError::AnchorNotInAtlas { face: s.face })?;
    check_chart(&atlas.charts[index])?;
    let mut centre = [0.0; 2];
    let o = Oriented::new(mesh, atlas, index, p, p.normals, pat, |v| {
        let t = v
            .local_triangle(s.face)
            .expect("the chart holds the anchor face");
        centre = v.uv_at(t, s.bary);
        (centre, t)
    })?;
    let chart = &atlas.charts[index];
    let chart_id = chart.id;
    let parts = atlas
        .charts
        .iter()
        .filter(|c| c.source_chart == chart.source_chart)
        .count();
    let split = (chart.source_chart, parts);
    let report = |rule, scale: f64, margin: f64, width: f64, requested| FitReport {
        rule,
        of_gamma_fit: scale / o.gamma_fit(p.gamma),
        margin,
        width,
        requested,
    };
    if let Some(w) = p.size {
        let s_pattern = pat.scale_for_width(w);
        let scale = s_pattern / o.length_scale(centre, s_pattern);
        let sim = Similarity::new(scale, o.theta, o.mirror, pat.centre, centre);
        let outside = if p.clip {
            None
        } else {
            first_outside(&o.view, &sim, strokes)
        };
        let Some(outside) = outside else {
            let rule = if p.clip {
                FitRule::Clipped
            } else {
                FitRule::AtAnchor
            };
            let fit = report(rule, scale, 0.0, w, None);
            return Ok(Placed {
                chart: o,
                centre,
                scale,
                surface_scale: s_pattern,
                fit,
            });
        };
        let edges = boundary_segments(&chart.uv, &chart.triangles);
        let fitter = Fitter::new(&edges, &o.view.loc);
        let turned = o.turned(pat, p.margin);
        let largest = fitter.largest_at(&turned, centre, o.gamma_fit(1.0));
        let width_of = |f: &Fit| f.scale * o.length_scale(f.centre, f.scale) * pat.width;
        if p.fit == FitMode::Shrink
            && let Some(f) = largest
        {
            let fit = report(
                FitRule::Shrunk,
                f.scale,
                f.scale * turned.margin(),
                width_of(&f),
                Some(w),
            );
            let surface_scale = f.scale * o.length_scale(centre, f.scale);
            drop(fitter);
            return Ok(Placed {
                chart: o,
                centre,
                scale: f.scale,
                surface_scale,
                fit,
            });
        }
        let nearest = fitter.nearest(&turned, centre, scale).and_then(|f| {
            let hit = o.view.loc.locate(f.centre)?;
            let point = o.view.lift(f.centre, hit).position;
            let d = (f.centre[0] - centre[0]).hypot(f.centre[1] - centre[1]);
            Some(NearestAnchor {
                point,
                distance: d * o.length_scale(centre, d),
            })
        });
        return Err(MapError::DoesNotFitAtAnchor(Box::new(NotFitAtAnchor {
            chart: chart_id,
            requested: Some(w),
            outside: Some(outside),
            largest: largest.map_or(0.0, |f| width_of(&f)),
            margin: p.margin,
            nearest,
            nearest_refuted: false,
            split,
        })));
    }
    let edges = boundary_segments(&chart.uv, &chart.triangles);
    let fitter = Fitter::new(&edges, &o.view.loc);
    let turned = o.turned(pat, p.margin);
    let Some(f) = fitter.largest_at(&turned, centre, o.gamma_fit(p.gamma)) else {
        return Err(MapError::DoesNotFitAtAnchor(Box::new(NotFitAtAnchor {
            chart: chart_id,
            requested: None,
            outside: None,
            largest: 0.0,
            margin: p.margin,
            nearest: None,
            nearest_refuted: false,
            split,
        })));
    };
    let surface_scale = f.scale * o.length_scale(centre, f.scale);
    let fit = report(
        FitRule::LargestAtAnchor,
        f.scale,
        f.scale * turned.margin(),
        surface_scale * pat.width,
        None,
    );
    drop(fitter);
    Ok(Placed {
        chart: o,
        centre,
        scale: f.scale,
        surface_scale,
        fit,
    })
}

/// The first pattern point (stroke order) that `sim` puts outside the chart.
fn first_outside(view: &ChartView, sim: &Similarity, strokes: &Strokes) -> Option<Outside> {
    for (si, stroke) in strokes.strokes.iter().enumerate() {
        let mut hint = None;
        for (pi, &q) in stroke.points.iter().enumerate() {
            let h = sim.apply(q);
            match view.loc.locate_near(h, hint) {
                Some(hit) => hint = Some(hit.tri),
                None => {
                    return Some(Outside {
                        stroke: si,
                        source_name: stroke.source.clone(),
                        point: pi,
                        distance: view.distance_outside(h),
                    });
                }
            }
        }
    }
    None
}

fn validate(p: &Placement) -> Result<(), MapError> {
    let bad = |key, value, expected| {
        Err(MapError::Config {
            key,
            value,
            expected,
        })
    };
    if !(p.gamma.is_finite() && p.gamma > 0.0) {
        return bad(
            "gamma",
            p.gamma,
            "a number > 0 (the thesis uses values up to 1)",
        );
    }
    if let Some(s) = p.size
        && !(s.is_finite() && s > 0.0)
    {
        return bad("size_mm", s * 1e3, "a length > 0");
    }
    if !(p.margin.is_finite() && (0.0..0.5).contains(&p.margin)) {
        return bad(
            "margin",
            p.margin,
            "a fraction of the pattern's size in [0, 0.5), e.g. 0.02",
        );
    }
    if let Some(s) = p.spacing
        && !(s.is_finite() && s > 0.0)
    {
        return bad("spacing_mm", s * 1e3, "a length > 0");
    }
    if !p.rotation.is_finite() {
        return bad("rotation_deg", p.rotation.to_degrees(), "a finite angle");
    }
    if let Some(u) = p.up
        && !(u.iter().all(|c| c.is_finite()) && norm(u) > 0.0)
    {
        return bad("up", norm(u), "a non-zero, finite direction");
    }
    Ok(())
}

/// Every pattern point, checked finite.
fn pattern_points(strokes: &Strokes) -> Result<Vec<[f64; 2]>, MapError> {
    let mut all = Vec::new();
    for (si, s) in strokes.strokes.iter().enumerate() {
        for (pi, &q) in s.points.iter().enumerate() {
            if !(q[0].is_finite() && q[1].is_finite()) {
                return Err(MapError::PatternNotFinite {
                    stroke: si,
                    source_name: s.source.clone(),
                    point: pi,
                    value: q,
                });
            }
            all.push(q);
        }
    }
    if all.is_empty() {
        return Err(MapError::EmptyPattern);
    }
    Ok(all)
}

/// Index of the atlas chart holding mesh face `face`.
fn chart_of_face(atlas: &Atlas, face: u32) -> Option<usize> {
    atlas
        .charts
        .iter()
        .position(|c| c.faces.binary_search(&face).is_ok())
}

fn check_chart(chart: &ChartUv) -> Result<(), MapError> {
    let fail = |reason: String| {
        Err(MapError::ChartNotFlat {
            chart: chart.id,
            source_chart: chart.source_chart,
            reason,
        })
    };
    if chart.triangles.is_empty() {
        return fail("it has no triangles".into());
    }
    if chart
        .uv
        .iter()
        .any(|q| !(q[0].is_finite() && q[1].is_finite()))
    {
        return fail("its UV coordinates are not finite (the flattening failed)".into());
    }
    if chart.metrics.flipped > 0 {
        return fail(format!(
            "{} of its triangles are flipped (it folds over itself)",
            chart.metrics.flipped
        ));
    }
    Ok(())
}

/// The triangle holding `c`, or the first triangle around the nearest vertex.
fn nearest_triangle(view: &ChartView, c: [f64; 2]) -> u32 {
    if let Some(hit) = view.loc.locate(c) {
        return hit.tri;
    }
    view.loc
        .nearest_vertex(c)
        .and_then(|v| view.loc.ring(v).first().copied())
        .unwrap_or(0)
}

/// The rotation that turns the pattern's +y onto `up` (0 without `up`).
fn up_angle(
    mesh: &Mesh,
    view: &ChartView,
    chart: &ChartUv,
    tri: u32,
    up: Option<[f64; 3]>,
    mirror: f64,
) -> Result<f64, MapError> {
    let Some(up) = up else { return Ok(0.0) };
    let normal = mesh.face_normal(chart.faces[tri as usize] as usize);
    let k = dot(up, normal);
    let t = [
        up[0] - k * normal[0],
        up[1] - k * normal[1],
        up[2] - k * normal[2],
    ];
    if norm(t) < 1e-6 * norm(up) {
        return Err(MapError::UpAlongNormal { up, normal });
    }
    let d = view.uv_direction(tri, t);
    Ok((mirror * d[1]).atan2(d[0]) - std::f64::consts::FRAC_PI_2)
}

/// Lifts strokes, cutting them at the chart boundary when clipping.
struct Lifter<'v, 'a> {
    view: &'v ChartView<'a>,
    sim: Similarity,
    surface_scale: f64,
    clip: bool,
    atlas: &'a Atlas,
    chart_index: usize,
}

/// A piece of a stroke being built: surface points and their pattern points.
#[derive(Default)]
struct Piece {
    surface: Vec<SurfacePoint>,
    pattern: Vec<[f64; 2]>,
}

impl Lifter<'_, '_> {
    fn stroke(
        &self,
        si: usize,
        stroke: &robodraw_pattern::Stroke,
        out: &mut Lifted,
    ) -> Result<(), MapError> {
        let mut piece = Piece::default();
        let mut cut = false;
        let mut prev: Option<([f64; 2], [f64; 2], Option<Hit>)> = None;
        for (pi, &q) in stroke.points.iter().enumerate() {
            let h = self.sim.apply(q);
            let hint = prev.and_then(|(_, _, hit)| hit).map(|hit| hit.tri);
            let hit = self.view.loc.locate_near(h, hint);
            match hit {
                Some(hit) => {
                    if let Some((pq, ph, None)) = prev {
                        let (t, ch, chit) = self.crossing(h, ph);
                        self.push(&mut piece, lerp(q, pq, t), ch, chit);
                    }
                    self.push(&mut piece, q, h, hit);
                }
                None if !self.clip => return Err(self.outside(si, stroke, pi, h)),
                None => {
                    cut = true;
                    if let Some((pq, ph, Some(_))) = prev {
                        let (t, ch, chit) = self.crossing(ph, h);
                        self.push(&mut piece, lerp(pq, q, t), ch, chit);
                    }
                    self.finish(si, std::mem::take(&mut piece), stroke, false, out);
                }
            }
            prev = Some((q, h, hit));
        }
        self.finish(si, piece, stroke, stroke.closed && !cut, out);
        Ok(())
    }

    fn push(&self, piece: &mut Piece, q: [f64; 2], h: [f64; 2], hit: Hit) {
        piece.surface.push(self.view.lift(h, hit));
        piece.pattern.push(q);
    }

    fn finish(
        &self,
        si: usize,
        piece: Piece,
        stroke: &robodraw_pattern::Stroke,
        closed: bool,
        out: &mut Lifted,
    ) {
        let keep =
            piece.surface.len() >= 2 || (piece.surface.len() == 1 && stroke.points.len() == 1);
        if !keep {
            return;
        }
        let corners = distortion::corner_errors_deg(&piece.surface, &piece.pattern, closed);
        out.strokes.push(SurfaceStroke {
            pattern_stroke: si as u32,
            length_ratio: distortion::length_ratio(
                &piece.surface,
                &piece.pattern,
                self.surface_scale,
            ),
            max_corner_angle_error_deg: corners.iter().copied().fold(0.0, f64::max),
            points: piece.surface,
        });
        out.corner_errors_deg.extend(corners);
    }

    /// Where the segment from UV point `inside` to `outside` leaves the
    /// chart: bisection to 2⁻⁴⁰ of the segment, returning the parameter
    /// from `inside`, the last inside point and its triangle. Crossings are
    /// looked for between consecutive points only, which the pattern
    /// stage's resampling keeps close together.
    fn crossing(&self, inside: [f64; 2], outside: [f64; 2]) -> (f64, [f64; 2], Hit) {
        let mut lo = 0.0;
        let mut hi = 1.0;
        let mut best = (
            0.0,
            inside,
            self.view.loc.locate(inside).expect("inside point"),
        );
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            let h = lerp(inside, outside, mid);
            match self.view.loc.locate(h) {
                Some(hit) => {
                    lo = mid;
                    best = (mid, h, hit);
                }
                None => hi = mid,
            }
        }
        best
    }

    fn outside(
        &self,
        si: usize,
        stroke: &robodraw_pattern::Stroke,
        pi: usize,
        h: [f64; 2],
    ) -> MapError {
        let chart = &self.atlas.charts[self.chart_index];
        let hint =
            "the placement was checked to fit, so this is a bug in robodraw's point location: \
                    please report it with the job; placement.clip = true draws what lies inside"
                .to_string();
        MapError::PointOutside {
            stroke: si,
            source_name: stroke.source.clone(),
            point: pi,
            distance: self.view.distance_outside(h),
            chart: chart.id,
            hint,
        }
    }
}

fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}
