//! The `map` stage (thesis 3.3): place the 2D pattern on a flattened chart
//! and lift every pattern point onto the object surface.
//!
//! 1. Choose the chart: the atlas chart that holds the anchor's face, or,
//!    without an anchor, the chart of largest area (the thesis flattens one
//!    chart; this is the natural reading for an atlas).
//! 2. Place (`placement`): a similarity from the pattern plane into the
//!    chart's UV plane, (3.22)–(3.27), with the anchor, size, rotation and
//!    up direction users need on top.
//! 3. Locate every placed point in a UV triangle (`locate`, 3.3.1) and lift
//!    it by barycentric interpolation (`lift`, (3.29)–(3.31)), with the face
//!    normal (thesis) or interpolated vertex normals (default: the pen's
//!    orientation does not jump at triangle edges).
//! 4. Points outside the chart are an error naming stroke, point and
//!    distance, or with `clip` the stroke is cut where it leaves the chart.
//! 5. Report the distortion of every stroke (`distortion`).
//!
//! UV is in metres with UV area = 3D area (flatten's contract), so a size in
//! the pattern plane is a size on the surface.

mod distortion;
mod lift;
mod locate;
mod placement;
#[cfg(test)]
mod tests;

use robodraw_mesh::Mesh;
use robodraw_mesh::mesh::{dot, norm};
use robodraw_pattern::Strokes;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::anchor::{Anchor, AnchorError, snap};
use crate::atlas::Atlas;
use crate::surface::{SurfacePoint, SurfaceStroke, SurfaceStrokes, UvPlacement};
use lift::ChartView;
use locate::{Hit, bbox};
use placement::{Similarity, fit_scale, rotated_extent};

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

/// Where and how the pattern goes on the surface (job keys `placement.*`,
/// converted to SI by the engine).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Placement {
    /// Where the pattern's bounding-box centre goes; `None`: the centre of
    /// the largest chart's UV bounding box (3.22).
    pub anchor: Option<Anchor>,
    /// Width of the pattern's bounding box on the surface, metres; `None`:
    /// the γ-fit (3.25). The UV scale is corrected by the chart's local
    /// length scale under the pattern (a conformal map's scale varies over a
    /// curved chart), so this is the width on the surface, not in UV.
    pub size: Option<f64>,
    /// γ of (3.25), used when `size` is `None`. Default 0.8.
    pub gamma: f64,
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
}

impl Default for Placement {
    fn default() -> Self {
        Placement {
            anchor: None,
            size: None,
            gamma: 0.8,
            rotation: 0.0,
            up: None,
            clip: false,
            normals: NormalMode::Interpolated,
        }
    }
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
    /// The placed pattern does not fit the chart.
    #[error(
        "the pattern ({:.1} × {:.1} mm as placed) is larger than chart {chart} ({:.1} × {:.1} mm); \
         {}make the pattern smaller (placement.size_mm), move the anchor, or set placement.clip = true",
        .pattern[0] * 1e3, .pattern[1] * 1e3, .chart_size[0] * 1e3, .chart_size[1] * 1e3,
        largest_elsewhere(*.chart, *.largest, *.largest_size)
    )]
    PatternLargerThanChart {
        /// The chart chosen.
        chart: u32,
        /// Its UV bounding box, m.
        chart_size: [f64; 2],
        /// The placed pattern's bounding box in the chart's axes, m.
        pattern: [f64; 2],
        /// The atlas chart of largest area.
        largest: u32,
        /// Its UV bounding box, m.
        largest_size: [f64; 2],
    },
    /// A pattern point falls outside the chart.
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
    let other_atlas = distortion::swapped(atlas);
    let (main, other) = rayon::join(
        || map_on(mesh, atlas, strokes, p),
        || other_atlas.as_ref().map(|a| map_on(mesh, a, strokes, p)),
    );
    let mut main = main?;
    // The other method may not fit where this one does: then it has no figures.
    let other = other.and_then(Result::ok);
    distortion::compare(&mut main, other.as_ref(), strokes.strokes.len());
    Ok(main)
}

/// [`map`] on one flattening, without the comparison.
fn map_on(
    mesh: &Mesh,
    atlas: &Atlas,
    strokes: &Strokes,
    p: &Placement,
) -> Result<SurfaceStrokes, MapError> {
    validate(p)?;
    if atlas.charts.is_empty() {
        return Err(MapError::EmptyAtlas);
    }
    let (plo, phi) = pattern_bbox(strokes)?;
    let anchor = p.anchor.as_ref().map(|a| snap(mesh, a)).transpose()?;
    let chart_index = match &anchor {
        Some(s) => {
            chart_of_face(atlas, s.face).ok_or(MapError::AnchorNotInAtlas { face: s.face })?
        }
        None => largest_chart(mesh, atlas),
    };
    let chart = &atlas.charts[chart_index];
    check_chart(chart)?;
    let view = ChartView::new(mesh, chart, p.normals);
    let (clo, chi) = bbox(&chart.uv);
    let chart_size = [chi[0] - clo[0], chi[1] - clo[1]];

    // Centre and the triangle whose tangent plane defines `up`.
    let (centre, centre_tri) = match &anchor {
        Some(s) => {
            let t = view
                .local_triangle(s.face)
                .expect("the chart holds the anchor face");
            (view.uv_at(t, s.bary), t)
        }
        None => {
            let c = [(clo[0] + chi[0]) / 2.0, (clo[1] + chi[1]) / 2.0];
            (c, nearest_triangle(&view, c))
        }
    };
    let mirror = view.orientation();
    let theta = p.rotation + up_angle(mesh, &view, chart, centre_tri, p.up, mirror)?;
    let extent = rotated_extent(plo, phi, theta);
    let half_diagonal = 0.5 * (extent[0].powi(2) + extent[1].powi(2)).sqrt();
    // `surface_scale`: pattern metres → surface metres; `scale`: → UV metres.
    let (scale, surface_scale) = match p.size {
        Some(w) => {
            // A vertical line's width is rounding noise (1e-17 m for a line
            // at x = 100 mm): widths below 1e-9 of the height count as 0,
            // and the height is sized instead.
            let (w0, h0) = (phi[0] - plo[0], phi[1] - plo[1]);
            let width = if w0 > 1e-9 * h0 { w0 } else { h0 };
            let s = if width > 0.0 { w / width } else { 1.0 };
            (
                s / view.local_length_scale(centre, s * half_diagonal, centre_tri),
                s,
            )
        }
        None => {
            let s = fit_scale(p.gamma, chart_size, extent);
            (
                s,
                s * view.local_length_scale(centre, s * half_diagonal, centre_tri),
            )
        }
    };
    let pattern_centre = [(plo[0] + phi[0]) / 2.0, (plo[1] + phi[1]) / 2.0];
    let sim = Similarity::new(scale, theta, mirror, pattern_centre, centre);
    let placed = [extent[0] * scale, extent[1] * scale];
    let tolerance = 1e-9 * chart_size[0].max(chart_size[1]);
    if !p.clip && (placed[0] > chart_size[0] + tolerance || placed[1] > chart_size[1] + tolerance) {
        let largest = largest_chart(mesh, atlas);
        let (llo, lhi) = bbox(&atlas.charts[largest].uv);
        return Err(MapError::PatternLargerThanChart {
            chart: chart.id,
            chart_size,
            pattern: placed,
            largest: atlas.charts[largest].id,
            largest_size: [lhi[0] - llo[0], lhi[1] - llo[1]],
        });
    }

    let lifter = Lifter {
        view: &view,
        sim,
        surface_scale,
        clip: p.clip,
        anchored: p.anchor.is_some(),
        atlas,
        chart_index,
    };
    let mut out = Vec::new();
    for (si, stroke) in strokes.strokes.iter().enumerate() {
        lifter.stroke(si, stroke, &mut out)?;
    }
    Ok(SurfaceStrokes {
        chart: chart.id,
        placement: UvPlacement {
            scale,
            surface_scale,
            rotation_deg: theta.to_degrees(),
            mirrored: mirror < 0.0,
            pattern_centre,
            uv_centre: centre,
        },
        strokes: out,
        method: chart.method,
        distortion: Vec::new(),
    })
}

/// The clause naming the largest chart, when it is not the one chosen.
fn largest_elsewhere(chart: u32, largest: u32, size: [f64; 2]) -> String {
    if chart == largest {
        return String::new();
    }
    format!(
        "the largest chart, {largest}, is {:.1} × {:.1} mm: ",
        size[0] * 1e3,
        size[1] * 1e3
    )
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

/// Bounding box of all pattern points (3.23).
fn pattern_bbox(strokes: &Strokes) -> Result<([f64; 2], [f64; 2]), MapError> {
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
    Ok(bbox(&all))
}

/// Index of the atlas chart holding mesh face `face`.
fn chart_of_face(atlas: &Atlas, face: u32) -> Option<usize> {
    atlas
        .charts
        .iter()
        .position(|c| c.faces.binary_search(&face).is_ok())
}

/// Index of the chart of largest 3D area (ties to the lowest index).
fn largest_chart(mesh: &Mesh, atlas: &Atlas) -> usize {
    let area = |i: usize| {
        let c = &atlas.charts[i];
        if c.metrics.area > 0.0 {
            c.metrics.area
        } else {
            c.faces.iter().map(|&f| mesh.face_area(f as usize)).sum()
        }
    };
    (0..atlas.charts.len()).fold(0, |best, i| if area(i) > area(best) { i } else { best })
}

fn check_chart(chart: &crate::atlas::ChartUv) -> Result<(), MapError> {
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
    chart: &crate::atlas::ChartUv,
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
    /// Whether the job named an anchor (else the thesis's bounding-box fit).
    anchored: bool,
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
        out: &mut Vec<SurfaceStroke>,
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
        out: &mut Vec<SurfaceStroke>,
    ) {
        let keep =
            piece.surface.len() >= 2 || (piece.surface.len() == 1 && stroke.points.len() == 1);
        if !keep {
            return;
        }
        out.push(SurfaceStroke {
            pattern_stroke: si as u32,
            length_ratio: distortion::length_ratio(
                &piece.surface,
                &piece.pattern,
                self.surface_scale,
            ),
            max_corner_angle_error_deg: distortion::max_corner_error_deg(
                &piece.surface,
                &piece.pattern,
                closed,
            ),
            points: piece.surface,
        });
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
        let parts = self
            .atlas
            .charts
            .iter()
            .filter(|c| c.source_chart == chart.source_chart)
            .count();
        let hint = if parts > 1 {
            format!(
                "segment chart {} was split by flatten into {parts} parts (it did not flatten in one piece), \
                 so the pattern straddles a chart boundary: make the pattern smaller, move the anchor to a \
                 flatter area, or set placement.clip = true",
                chart.source_chart
            )
        } else if !self.anchored {
            format!(
                "without placement.anchor the pattern is fitted into the bounding box of chart {} \
                 (thesis 3.25), which this chart does not fill: set placement.anchor (a point on the \
                 object) and placement.size_mm, or set placement.clip = true",
                chart.id
            )
        } else {
            "make the pattern smaller (placement.size_mm), move the anchor, or set placement.clip = true".into()
        };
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
