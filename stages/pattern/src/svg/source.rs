//! The SVG source text as the user wrote it: element positions for messages,
//! and the small edits that let usvg's tree be mapped back to it.
//!
//! usvg keeps an element's `id` but no source position, so every shape and
//! `<use>` element without an `id` gets a synthetic one (`robodraw-src-N`)
//! before usvg sees the text; a usvg path is then traced to its element by
//! id. Shapes instanced by `<use>` lose their ids in usvg (it strips them to
//! avoid duplicates), so those are traced to the `<use>` group instead. The
//! root's `width`/`height` are rewritten to the resolved page size in pixels
//! (see [`super::size`]), and a missing SVG namespace is added, since usvg
//! ignores elements outside it and a hand-written `<svg>` often lacks it.

use crate::error::ElementRef;
use std::collections::BTreeMap;

/// The SVG namespace.
const SVG_NS: &str = "http://www.w3.org/2000/svg";

/// Shape kinds usvg turns into paths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeKind {
    /// `<path>`
    Path,
    /// `<rect>`
    Rect,
    /// `<circle>`
    Circle,
    /// `<ellipse>`
    Ellipse,
    /// `<line>`, `<polyline>`, `<polygon>`: straight segments only.
    Straight,
}

/// A shape element in the source.
#[derive(Clone, Debug)]
pub struct Shape {
    /// For messages and stroke sources.
    pub element: ElementRef,
    /// What usvg made of it.
    pub kind: ShapeKind,
    /// `d` of a `<path>` and the byte offset of its value in the source.
    pub d: Option<(String, usize)>,
    /// Why it draws nothing, when its attributes say so (a zero-size
    /// `<rect>`, `r = 0`, an empty `d`…): usvg drops such shapes silently.
    pub empty: Option<&'static str>,
}

/// Everything read from the source text.
pub struct Source {
    /// Shapes by the id usvg will report (real or synthetic).
    pub shapes: BTreeMap<String, Shape>,
    /// `<use>` elements by id (real or synthetic).
    pub uses: BTreeMap<String, ElementRef>,
    /// Rendered `<text>` elements, document order.
    pub texts: Vec<ElementRef>,
    /// Rendered `<image>` elements, document order.
    pub images: Vec<ElementRef>,
    /// Shapes inside `<defs>`, `<symbol>`, `<clipPath>`… (drawn only if used).
    pub shapes_in_defs: usize,
    /// Text edits for usvg: (byte offset, bytes to delete, text to insert).
    pub edits: Vec<(usize, usize, String)>,
}

/// Elements whose content is never rendered in place.
const NON_RENDERED: [&str; 7] = [
    "defs", "symbol", "clipPath", "mask", "marker", "pattern", "metadata",
];

/// Scans the document; `synthetic_prefix` must not start any id in it.
pub fn scan(doc: &roxmltree::Document) -> Source {
    let prefix = synthetic_prefix(doc);
    let lines = LineIndex::new(doc.input_text());
    let mut source = Source {
        shapes: BTreeMap::new(),
        uses: BTreeMap::new(),
        texts: Vec::new(),
        images: Vec::new(),
        shapes_in_defs: 0,
        edits: Vec::new(),
    };
    let root = doc.root_element();
    if root.tag_name().namespace().is_none() {
        source
            .edits
            .push((tag_name_end(doc, root), 0, format!(" xmlns=\"{SVG_NS}\"")));
    }
    for (n, node) in doc
        .descendants()
        .filter(|n| n.is_element() && in_svg_ns(*n))
        .enumerate()
    {
        let tag = node.tag_name().name();
        let kind = match tag {
            "path" => ShapeKind::Path,
            "rect" => ShapeKind::Rect,
            "circle" => ShapeKind::Circle,
            "ellipse" => ShapeKind::Ellipse,
            "line" | "polyline" | "polygon" => ShapeKind::Straight,
            "use" => {
                if let Some(id) = traced_id(doc, node, &prefix, n, &mut source.edits) {
                    source
                        .uses
                        .entry(id)
                        .or_insert_with(|| element_ref(&lines, node));
                }
                continue;
            }
            "text" | "image" => {
                if is_rendered(node) {
                    let list = if tag == "text" {
                        &mut source.texts
                    } else {
                        &mut source.images
                    };
                    list.push(element_ref(&lines, node));
                }
                continue;
            }
            _ => continue,
        };
        if node
            .ancestors()
            .any(|a| NON_RENDERED.contains(&a.tag_name().name()))
        {
            source.shapes_in_defs += 1;
        }
        let element = element_ref(&lines, node);
        let Some(key) = traced_id(doc, node, &prefix, n, &mut source.edits) else {
            continue;
        };
        let d = node
            .attribute_node("d")
            .filter(|_| kind == ShapeKind::Path)
            .map(|a| (a.value().to_string(), a.range_value().start));
        let empty = empty_reason(node, kind);
        // Duplicate ids: the first one wins, as in usvg.
        source.shapes.entry(key).or_insert(Shape {
            element,
            kind,
            d,
            empty,
        });
    }
    source
}

/// Why a shape draws nothing, read from its attributes. usvg drops such
/// shapes without a trace, so without this a file whose only shape is a
/// zero-size `<rect>` would be told it "has no shapes".
fn empty_reason(node: roxmltree::Node, kind: ShapeKind) -> Option<&'static str> {
    let zero = |name: &str| {
        node.attribute(name)
            .is_none_or(|v| leading_number(v).is_none_or(|x| x <= 0.0))
    };
    let blank = |name: &str| node.attribute(name).is_none_or(|v| v.trim().is_empty());
    match kind {
        ShapeKind::Rect if zero("width") || zero("height") => {
            Some("its width or height is zero or missing")
        }
        ShapeKind::Circle if zero("r") => Some("its radius `r` is zero or missing"),
        ShapeKind::Ellipse if zero("rx") || zero("ry") => {
            Some("its `rx` or `ry` is zero or missing")
        }
        ShapeKind::Path if blank("d") => Some("it has no path data `d`"),
        ShapeKind::Straight if node.tag_name().name() != "line" && blank("points") => {
            Some("it has no `points`")
        }
        _ => None,
    }
}

/// The number a length attribute starts with (`"0mm"` → 0, `"50%"` → 50).
fn leading_number(v: &str) -> Option<f64> {
    let v = v.trim();
    let end = v
        .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
        .unwrap_or(v.len());
    v[..end].parse().ok()
}

/// The id usvg will report for `node`: its own, or a synthetic one added by
/// an edit. `None` for `id=""`, which cannot be traced.
fn traced_id(
    doc: &roxmltree::Document,
    node: roxmltree::Node,
    prefix: &str,
    n: usize,
    edits: &mut Vec<(usize, usize, String)>,
) -> Option<String> {
    match node.attribute("id") {
        Some("") => None,
        Some(id) => Some(id.to_string()),
        None => {
            let id = format!("{prefix}{n}");
            edits.push((tag_name_end(doc, node), 0, format!(" id=\"{id}\"")));
            Some(id)
        }
    }
}

fn in_svg_ns(node: roxmltree::Node) -> bool {
    matches!(node.tag_name().namespace(), None | Some(SVG_NS))
}

/// The element or an ancestor is `display: none`, `visibility: hidden`, or
/// inside a never-rendered container. CSS style sheets are not consulted.
fn is_rendered(node: roxmltree::Node) -> bool {
    let hidden = |n: &roxmltree::Node| {
        n.attribute("display") == Some("none")
            || n.attribute("style")
                .is_some_and(|s| style_has(s, "display", "none"))
    };
    let invisible = node.attribute("visibility") == Some("hidden")
        || node
            .attribute("style")
            .is_some_and(|s| style_has(s, "visibility", "hidden"));
    !invisible
        && !node
            .ancestors()
            .any(|a| hidden(&a) || NON_RENDERED.contains(&a.tag_name().name()))
}

fn style_has(style: &str, property: &str, value: &str) -> bool {
    style.split(';').any(|decl| {
        let mut kv = decl.splitn(2, ':');
        kv.next().map(str::trim) == Some(property) && kv.next().map(str::trim) == Some(value)
    })
}

/// Line starts of a text, for line:column of many offsets. roxmltree's
/// `text_pos_at` scans from the start of the document on every call, which
/// made a 20,000-path SVG take 8 s.
pub struct LineIndex<'t> {
    text: &'t str,
    starts: Vec<usize>,
}

impl<'t> LineIndex<'t> {
    /// Indexes `text`.
    pub fn new(text: &'t str) -> LineIndex<'t> {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        LineIndex { text, starts }
    }

    /// 1-based (line, column in characters) of byte `offset`, as
    /// roxmltree's `text_pos_at` counts them.
    pub fn pos(&self, offset: usize) -> (u32, u32) {
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let col = self.text[self.starts[line]..offset].chars().count();
        (line as u32 + 1, col as u32 + 1)
    }
}

/// The element's tag, id and start position.
pub fn element_ref(lines: &LineIndex, node: roxmltree::Node) -> ElementRef {
    let (line, column) = lines.pos(node.range().start);
    ElementRef {
        tag: node.tag_name().name().to_string(),
        id: node
            .attribute("id")
            .filter(|s| !s.is_empty())
            .map(str::to_string),
        line,
        column,
    }
}

/// Byte offset just past the qualified tag name of `node`'s start tag.
pub fn tag_name_end(doc: &roxmltree::Document, node: roxmltree::Node) -> usize {
    let text = doc.input_text();
    let start = node.range().start + 1;
    start
        + text[start..]
            .find(|c: char| c.is_whitespace() || c == '/' || c == '>')
            .unwrap_or(text.len() - start)
}

/// A prefix no id in the document starts with.
fn synthetic_prefix(doc: &roxmltree::Document) -> String {
    let mut prefix = "robodraw-src-".to_string();
    while doc
        .descendants()
        .filter_map(|n| n.attribute("id"))
        .any(|id| id.starts_with(&prefix))
    {
        prefix.insert(0, '_');
    }
    prefix
}

/// Applies edits (sorted by offset; several at one offset keep their order).
pub fn apply_edits(text: &str, edits: &mut [(usize, usize, String)]) -> String {
    edits.sort_by_key(|e| e.0);
    let mut out = String::with_capacity(text.len() + edits.len() * 24);
    let mut at = 0;
    for (offset, delete, insert) in edits.iter() {
        out.push_str(&text[at..*offset]);
        out.push_str(insert);
        at = offset + delete;
    }
    out.push_str(&text[at..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> roxmltree::Document<'_> {
        roxmltree::Document::parse(text).unwrap()
    }

    #[test]
    fn synthetic_ids_are_injected_only_where_missing() {
        let text = r#"<svg><path id="a" d="M0 0L1 1"/>
  <circle r="1"/><svg:rect xmlns:svg="http://www.w3.org/2000/svg" width="1" height="1"/></svg>"#;
        let doc = parse(text);
        let mut src = scan(&doc);
        assert_eq!(src.shapes["a"].d.as_ref().unwrap().0, "M0 0L1 1");
        let circle = src
            .shapes
            .values()
            .find(|s| s.kind == ShapeKind::Circle)
            .unwrap();
        assert_eq!((circle.element.line, circle.element.column), (2, 3));
        let edited = apply_edits(text, &mut src.edits);
        assert!(
            edited.starts_with(r#"<svg xmlns="http://www.w3.org/2000/svg"><path id="a""#),
            "{edited}"
        );
        assert!(
            edited.contains(r#"<circle id="robodraw-src-2" r="1"/>"#),
            "{edited}"
        );
        assert!(
            edited.contains(r#"<svg:rect id="robodraw-src-3" xmlns:svg"#),
            "{edited}"
        );
        parse(&edited);
    }

    #[test]
    fn prefix_avoids_existing_ids() {
        let doc = parse(r#"<svg><g id="robodraw-src-7"/></svg>"#);
        assert_eq!(synthetic_prefix(&doc), "_robodraw-src-");
    }

    #[test]
    fn hidden_text_is_not_rendered() {
        let doc = parse(
            r#"<svg><text>a</text><g style="fill:red; display : none"><text>b</text></g>
            <defs><text>c</text></defs><text visibility="hidden">d</text><image/></svg>"#,
        );
        let src = scan(&doc);
        assert_eq!(src.texts.len(), 1);
        assert_eq!(src.images.len(), 1);
    }

    /// Same line:column as roxmltree's own (slow) `text_pos_at`, multi-byte
    /// characters and CRLF included.
    #[test]
    fn positions_match_roxmltree() {
        let text = "<svg xmlns=\"http://www.w3.org/2000/svg\">\r\n  <!-- ü → ✓ -->\n<path d=\"M0 0L1 1\"/>\n\n  <circle r=\"1\"/></svg>";
        let doc = roxmltree::Document::parse(text).unwrap();
        let lines = LineIndex::new(text);
        for (offset, _) in text.char_indices() {
            let p = doc.text_pos_at(offset);
            assert_eq!(lines.pos(offset), (p.row, p.col), "offset {offset}");
        }
    }
}
