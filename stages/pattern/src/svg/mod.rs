//! SVG → polylines in the pattern plane.
//!
//! Design: roxmltree reads the source for positions and the page size
//! ([`size`]); the text is lightly edited ([`source`]) and handed to usvg,
//! which resolves CSS, `<use>`, nested `<svg>`, `<switch>` and transforms;
//! every usvg path is traced back to its source element by id, its geometry
//! taken exactly (own path-data parser for `<path>`, exact ellipses for
//! `<circle>`/`<ellipse>`/rounded `<rect>`), mapped through its absolute
//! transform and flattened (module [`mod@flatten`]).
//!
//! What is drawn (a plotter draws outlines):
//! - every rendered shape's outline, filled or stroked alike (as vpype
//!   does); a fill is not hatched;
//! - not drawn: `display: none`, `visibility: hidden`, shapes with neither
//!   fill nor stroke (invisible in every viewer, often construction lines),
//!   anything only inside `<defs>`/`<clipPath>`/`<mask>`; clip paths and
//!   masks are not applied, dashes are drawn solid, markers are drawn;
//! - `<image>`: not drawn, with a warning; `<text>`: an error (the words
//!   would silently go missing) with the hint to convert text to paths.
//!
//! Tolerance budget: arcs become cubics within 10 % of the tolerance (in the
//! element's units, scaled by the largest stretch of its transform), the
//! flattening takes the other 90 %.

pub mod flatten;
pub mod pathdata;
pub mod size;
pub mod source;

use crate::error::{ElementRef, PatternError};
use crate::strokes::PatternInfo;
use kurbo::{Affine, BezPath, PathEl, Point, Rect, Shape as _};
use source::{Shape, ShapeKind, Source};
use std::collections::BTreeMap;

/// A flattened subpath before smoothing, in metres, pattern plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    /// Points, metres, +y up. A closed polyline does not repeat its start.
    pub points: Vec<[f64; 2]>,
    /// Returns to its first point.
    pub closed: bool,
    /// Source label for messages.
    pub source: String,
}

/// The flattened drawing and its page.
#[derive(Clone, Debug, PartialEq)]
pub struct Flattened {
    /// Subpaths in document order.
    pub polylines: Vec<Polyline>,
    /// Page size and how it was decided (bounds are filled in later).
    pub info: PatternInfo,
}

/// Reads an SVG (plain or gzip-compressed) and flattens it: within
/// `tolerance` metres of every curve, vertices on the curves at most
/// `max_step` metres apart (straight segments stay whole).
pub fn flatten(
    bytes: &[u8],
    tolerance: f64,
    max_step: f64,
    px_per_inch: f64,
) -> Result<Flattened, PatternError> {
    let unzipped;
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        unzipped = usvg::decompress_svgz(bytes)
            .map_err(|e| PatternError::Svg(format!("cannot decompress .svgz: {e}")))?;
        &unzipped[..]
    } else {
        bytes
    };
    let text = std::str::from_utf8(bytes).map_err(|e| PatternError::NotText {
        what: "SVG",
        offset: e.valid_up_to(),
    })?;
    let xml_opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, xml_opts).map_err(xml_error)?;
    let root = doc.root_element();
    let root_ref = source::element_ref(&source::LineIndex::new(doc.input_text()), root);
    if root.tag_name().name() != "svg" {
        return Err(PatternError::Element {
            element: root_ref,
            message: "the root element is not <svg>".into(),
            hint: "give an SVG file".into(),
        });
    }
    let page = size::resolve(root, &root_ref, px_per_inch)?;
    let mut src = source::scan(&doc);
    let parsed = check_path_data(&src, &doc)?;
    let (size_edits, px_per_unit) = size_edits(&doc, &page);
    src.edits.extend(size_edits);
    let m_per_unit = page.metres_per_px() * px_per_unit;
    let edited = source::apply_edits(text, &mut src.edits);
    let tree = usvg::Tree::from_str(&edited, &usvg_options(px_per_inch))
        .map_err(|e| PatternError::Svg(e.to_string()))?;

    let mut walk = Walk {
        src: &src,
        parsed: &parsed,
        doc: &doc,
        tol_units: 0.9 * tolerance / m_per_unit,
        max_step_units: max_step / m_per_unit,
        arc_tol_m: 0.1 * tolerance,
        m_per_unit,
        out: Vec::new(),
        invisible: 0,
    };
    walk.group(tree.root(), None)?;
    let Walk { out, invisible, .. } = walk;
    if out.is_empty() {
        return Err(PatternError::NoDrawable {
            found: nothing_found(&src, invisible),
        });
    }
    if let Some(text) = src.texts.first() {
        return Err(PatternError::Element {
            element: text.clone(),
            message: "<text> is not supported (robodraw has no fonts)".into(),
            hint: CONVERT_TEXT.into(),
        });
    }
    Ok(to_pattern_plane(out, &page, px_per_unit, &src))
}

/// Every `<path>`'s data must parse, drawn or not: usvg silently drops a path
/// that breaks before its first segment and cuts others short. Paths without
/// arcs are kept by id (their geometry does not depend on the arc tolerance,
/// which is known only with the transform).
fn check_path_data(
    src: &Source,
    doc: &roxmltree::Document,
) -> Result<BTreeMap<String, BezPath>, PatternError> {
    let mut parsed = BTreeMap::new();
    for (id, shape) in &src.shapes {
        if let Some((d, offset)) = &shape.d {
            let path = pathdata::parse(d, f64::INFINITY)
                .map_err(|e| path_data_error(shape, doc, *offset, e))?;
            if !d.bytes().any(|b| b == b'A' || b == b'a') {
                parsed.insert(id.clone(), path);
            }
        }
    }
    Ok(parsed)
}

fn path_data_error(
    shape: &Shape,
    doc: &roxmltree::Document,
    offset: usize,
    e: pathdata::PathDataError,
) -> PatternError {
    let pos = doc.text_pos_at(offset + e.offset);
    PatternError::Element {
        element: shape.element.clone(),
        message: format!("bad path data at {}:{}: {}", pos.row, pos.col, e.message),
        hint: "fix the `d` attribute (SVG path syntax)".into(),
    }
}

const CONVERT_TEXT: &str = "convert text to paths (Inkscape: Path > Object to Path; Illustrator: Type > Create Outlines), \
     or draw the letters as single-stroke paths";

fn xml_error(e: roxmltree::Error) -> PatternError {
    let pos = e.pos();
    PatternError::Xml {
        line: pos.row,
        column: pos.col,
        message: e.to_string(),
    }
}

/// usvg without file access: images are never loaded (they are not drawn).
fn usvg_options(px_per_inch: f64) -> usvg::Options<'static> {
    let mut opt = usvg::Options {
        dpi: px_per_inch as f32,
        ..Default::default()
    };
    opt.image_href_resolver = usvg::ImageHrefResolver {
        resolve_data: Box::new(|_, _, _| None),
        resolve_string: Box::new(|_, _| None),
    };
    opt
}

/// Root `width`/`height` rewritten so usvg maps the page as decided, and the
/// pixels per usvg unit. When the page and the `viewBox` have the same aspect
/// ratio, the root is set to the `viewBox` size (usvg's root transform is then
/// a translation at most) and the scale is applied here in f64: usvg's
/// transforms are f32, and a 3.78 px/mm scale in f32 moves points by 1e-7.
/// Otherwise usvg applies `preserveAspectRatio` in pixels.
fn size_edits(doc: &roxmltree::Document, page: &size::Page) -> (Vec<(usize, usize, String)>, f64) {
    let [Some(w), Some(h)] = page.size_px else {
        return (Vec::new(), 1.0);
    };
    let root = doc.root_element();
    let (set, px_per_unit) = match page.view_box {
        Some([_, _, vw, vh]) if ((w / h) / (vw / vh) - 1.0).abs() < 1e-9 => ([vw, vh], w / vw),
        _ => ([w, h], 1.0),
    };
    let edits = [("width", set[0]), ("height", set[1])]
        .into_iter()
        .map(|(name, v)| match root.attribute_node(name) {
            Some(a) => (a.range_value().start, a.range_value().len(), format!("{v}")),
            None => (
                source::tag_name_end(doc, root),
                0,
                format!(" {name}=\"{v}\""),
            ),
        })
        .collect();
    (edits, px_per_unit)
}

/// What the user is told when nothing can be drawn.
fn nothing_found(src: &Source, invisible: usize) -> String {
    let mut parts = Vec::new();
    let count = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
    if !src.texts.is_empty() {
        parts.push(format!(
            "{} ({CONVERT_TEXT})",
            count(src.texts.len(), "<text> element")
        ));
    }
    if !src.images.is_empty() {
        parts.push(format!(
            "{} (raster images cannot be plotted)",
            count(src.images.len(), "<image> element")
        ));
    }
    if invisible > 0 {
        parts.push(format!(
            "{} hidden or with neither fill nor stroke (give them a stroke to draw them)",
            count(invisible, "shape")
        ));
    }
    if src.shapes_in_defs > 0 {
        parts.push(format!(
            "{} only inside <defs>/<symbol>/<clipPath>/<mask>",
            count(src.shapes_in_defs, "shape")
        ));
    }
    let mut shapes: Vec<&Shape> = src.shapes.values().collect();
    shapes.sort_by_key(|s| (s.element.line, s.element.column));
    let dropped: Vec<String> = shapes
        .iter()
        .take(3)
        .map(|s| {
            let why = s.empty.unwrap_or("nothing of it was rendered");
            format!("{} ({why})", s.element)
        })
        .collect();
    if parts.is_empty() && !dropped.is_empty() {
        // Shapes usvg dropped as empty leave no node in its tree.
        let more = src.shapes.len() - dropped.len();
        let more = if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        };
        format!(
            "found only shapes that draw nothing: {}{more}",
            dropped.join(", ")
        )
    } else if parts.is_empty() {
        "the document has no shapes; draw paths, lines, polylines, polygons, rects, circles or ellipses".into()
    } else {
        format!("found only {}", parts.join(", "))
    }
}

/// usvg tree walker; output in usvg's root units (y down).
struct Walk<'a, 'input> {
    src: &'a Source,
    /// Arc-free `<path>` geometry parsed during the syntax check, by id.
    parsed: &'a BTreeMap<String, BezPath>,
    doc: &'a roxmltree::Document<'input>,
    /// Flattening tolerance in root units.
    tol_units: f64,
    /// Longest chord on a curve, root units.
    max_step_units: f64,
    /// Arc-to-cubic tolerance, metres.
    arc_tol_m: f64,
    /// Metres per root unit.
    m_per_unit: f64,
    out: Vec<Polyline>,
    invisible: usize,
}

impl Walk<'_, '_> {
    /// `instance` is the innermost `<use>` the group belongs to.
    fn group(
        &mut self,
        g: &usvg::Group,
        instance: Option<&ElementRef>,
    ) -> Result<(), PatternError> {
        let src = self.src;
        let instance = src.uses.get(g.id()).or(instance);
        for node in g.children() {
            match node {
                usvg::Node::Group(child) => self.group(child, instance)?,
                usvg::Node::Path(p) if p.is_visible() => self.path(p, instance)?,
                usvg::Node::Path(_) => self.invisible += 1,
                usvg::Node::Image(_) | usvg::Node::Text(_) => {}
            }
        }
        Ok(())
    }

    /// A path traced to its element by id; an id-less one (inside a `<use>`
    /// instance, or a marker) keeps usvg's geometry, whose arcs are within
    /// 0.1 user units.
    fn path(&mut self, p: &usvg::Path, instance: Option<&ElementRef>) -> Result<(), PatternError> {
        let transform = affine(p.abs_transform());
        let stretch = max_stretch(transform);
        if stretch <= 0.0 {
            return Ok(()); // a zero scale collapses the shape: nothing is rendered
        }
        let arc_tol_local = self.arc_tol_m / (self.m_per_unit * stretch);
        let shape = self.src.shapes.get(p.id());
        let local = match shape {
            Some(s) => self.exact_geometry(p.id(), s, p.data(), arc_tol_local)?,
            None => from_skia(p.data()),
        };
        let label = match (shape, instance) {
            (Some(s), _) => s.element.label(),
            (None, Some(u)) => u.label(),
            (None, None) => "marker".to_string(),
        };
        let first = self.out.len();
        let subpaths = flatten::flatten(&(transform * local), self.tol_units, self.max_step_units);
        self.out
            .extend(subpaths.into_iter().map(|(points, closed)| Polyline {
                points,
                closed,
                source: label.clone(),
            }));
        let parts = self.out.len() - first;
        if parts > 1 {
            for (k, line) in self.out[first..].iter_mut().enumerate() {
                line.source = format!("{label} subpath {}", k + 1);
            }
        }
        Ok(())
    }

    /// The element's own geometry in its user units, arcs exact to
    /// `arc_tol` (usvg's are approximated at a fixed 0.1 user units).
    fn exact_geometry(
        &self,
        id: &str,
        shape: &Shape,
        data: &usvg::tiny_skia_path::Path,
        arc_tol: f64,
    ) -> Result<BezPath, PatternError> {
        let usvg_path = from_skia(data);
        Ok(match shape.kind {
            ShapeKind::Path => match &shape.d {
                Some(_) if self.parsed.contains_key(id) => self.parsed[id].clone(),
                Some((d, offset)) => pathdata::parse(d, arc_tol)
                    .map_err(|e| path_data_error(shape, self.doc, *offset, e))?,
                None => usvg_path,
            },
            ShapeKind::Circle | ShapeKind::Ellipse => {
                let r = on_curve_bounds(&usvg_path);
                let mut e: BezPath = kurbo::Ellipse::from_rect(r)
                    .path_elements(arc_tol)
                    .collect();
                e.close_path();
                e
            }
            ShapeKind::Rect if has_curves(&usvg_path) => rounded_rect(&usvg_path, arc_tol),
            ShapeKind::Rect | ShapeKind::Straight => usvg_path,
        })
    }
}

fn affine(t: usvg::Transform) -> Affine {
    Affine::new([t.sx, t.ky, t.kx, t.sy, t.tx, t.ty].map(f64::from))
}

/// Largest singular value of the linear part: how much a local length can
/// grow.
fn max_stretch(a: Affine) -> f64 {
    let [a, b, c, d, _, _] = a.as_coeffs();
    let s = a * a + b * b + c * c + d * d;
    let det = a * d - b * c;
    ((s + (s * s - 4.0 * det * det).max(0.0).sqrt()) / 2.0).sqrt()
}

fn from_skia(data: &usvg::tiny_skia_path::Path) -> BezPath {
    use usvg::tiny_skia_path::PathSegment as S;
    let p = |q: usvg::tiny_skia_path::Point| Point::new(f64::from(q.x), f64::from(q.y));
    let mut out = BezPath::new();
    for seg in data.segments() {
        match seg {
            S::MoveTo(a) => out.move_to(p(a)),
            S::LineTo(a) => out.line_to(p(a)),
            S::QuadTo(a, b) => out.quad_to(p(a), p(b)),
            S::CubicTo(a, b, c) => out.curve_to(p(a), p(b), p(c)),
            S::Close => out.close_path(),
        }
    }
    out
}

fn has_curves(path: &BezPath) -> bool {
    path.elements()
        .iter()
        .any(|e| matches!(e, PathEl::CurveTo(..) | PathEl::QuadTo(..)))
}

/// Bounds of the points a path passes through (not its control points).
fn on_curve_bounds(path: &BezPath) -> Rect {
    let mut r: Option<Rect> = None;
    for el in path.elements() {
        if let Some(p) = el.end_point() {
            r = Some(r.map_or(Rect::from_points(p, p), |r| r.union_pt(p)));
        }
    }
    r.unwrap_or_default()
}

/// usvg's rounded rect (`M x+rx,y` … four quarter arcs) rebuilt with exact
/// elliptical corners.
fn rounded_rect(path: &BezPath, arc_tol: f64) -> BezPath {
    use std::f64::consts::{FRAC_PI_2, PI};
    let r = on_curve_bounds(path);
    let start = path
        .elements()
        .first()
        .and_then(|e| e.end_point())
        .unwrap_or(r.origin());
    let rx = start.x - r.x0;
    let eps = 1e-5 * r.width().max(r.height());
    let ry = path
        .elements()
        .iter()
        .filter_map(|e| e.end_point())
        .find(|p| (p.x - r.x1).abs() <= eps)
        .map_or(rx, |p| p.y - r.y0);
    let corners = [
        (
            Point::new(r.x1 - rx, r.y0 + ry),
            -FRAC_PI_2,
            Point::new(r.x1, r.y1 - ry),
        ),
        (
            Point::new(r.x1 - rx, r.y1 - ry),
            0.0,
            Point::new(r.x0 + rx, r.y1),
        ),
        (
            Point::new(r.x0 + rx, r.y1 - ry),
            FRAC_PI_2,
            Point::new(r.x0, r.y0 + ry),
        ),
        (
            Point::new(r.x0 + rx, r.y0 + ry),
            PI,
            Point::new(r.x0 + rx, r.y0),
        ),
    ];
    let mut out = BezPath::new();
    out.move_to(Point::new(r.x0 + rx, r.y0));
    out.line_to(Point::new(r.x1 - rx, r.y0));
    for (center, start_angle, next) in corners {
        let arc = kurbo::Arc::new(center, (rx, ry), start_angle, FRAC_PI_2, 0.0);
        arc.to_cubic_beziers(arc_tol, |a, b, c| out.curve_to(a, b, c));
        out.line_to(next);
    }
    out.close_path();
    out
}

/// Root units (y down) → pattern plane metres (y up, origin bottom-left).
fn to_pattern_plane(
    mut lines: Vec<Polyline>,
    page: &size::Page,
    px_per_unit: f64,
    src: &Source,
) -> Flattened {
    let extent = |axis: usize| {
        lines
            .iter()
            .flat_map(|l| l.points.iter().map(move |p| p[axis]))
            .fold(0.0_f64, f64::max)
    };
    let mut rule = page.rule.clone();
    let w = page.size_px[0].map_or_else(|| extent(0), |px| px / px_per_unit);
    let h = page.size_px[1].map_or_else(|| extent(1), |px| px / px_per_unit);
    let k = page.metres_per_px() * px_per_unit;
    if page.size_px.contains(&None) {
        rule.push_str(&format!(
            "; page = drawing extent from the origin: {} mm x {} mm",
            size::round3(w * k * 1e3),
            size::round3(h * k * 1e3)
        ));
    }
    for line in &mut lines {
        for p in &mut line.points {
            *p = [p[0] * k, (h - p[1]) * k];
        }
        let n = line.points.len();
        if line.closed && n > 1 && line.points[0] == line.points[n - 1] {
            line.points.pop();
        }
    }
    let warnings = src
        .images
        .iter()
        .map(|e: &ElementRef| format!("{e}: raster image not drawn"))
        .collect();
    Flattened {
        polylines: lines,
        info: PatternInfo {
            size: [w * k, h * k],
            bounds: [[0.0; 2]; 2],
            size_rule: rule,
            px_per_inch: page.uses_px.then_some(page.px_per_inch),
            warnings,
        },
    }
}
