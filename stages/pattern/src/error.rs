//! Errors of the `pattern` stage. Every variant names the place in the input
//! (line:column, element, `strokes[i].points[j]`) and says what to do; the
//! engine prefixes the file name.

use std::fmt;

/// A pattern could not be loaded.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PatternError {
    /// The options themselves are unusable (e.g. a zero spacing).
    #[error("pattern options: {0}")]
    Options(String),
    /// The bytes are not UTF-8 text (and not gzip-compressed SVG).
    #[error("{what} is not UTF-8 text (byte {offset}); save it as UTF-8")]
    NotText {
        /// `SVG` or `JSON stroke list`.
        what: &'static str,
        /// First invalid byte.
        offset: usize,
    },
    /// The XML is malformed.
    #[error("{line}:{column}: malformed SVG/XML: {message}")]
    Xml {
        /// 1-based line.
        line: u32,
        /// 1-based column.
        column: u32,
        /// The XML parser's message.
        message: String,
    },
    /// An element cannot be used; `hint` says what to do.
    #[error("{element}: {message}; {hint}")]
    Element {
        /// The element with its id and position.
        element: ElementRef,
        /// What is wrong.
        message: String,
        /// What to do about it.
        hint: String,
    },
    /// A point lies absurdly far from the origin (a unit or transform
    /// mistake).
    #[error(
        "{stroke} point {point} is at ({:.3e}, {:.3e}) mm, farther than {:.0} km from the origin; \
         check the drawing's units and transforms",
        at_mm[0], at_mm[1], limit_m / 1e3
    )]
    FarPoint {
        /// The stroke's source (SVG element or `strokes[i]`).
        stroke: String,
        /// Index of the point in the flattened stroke.
        point: usize,
        /// Where it is, mm.
        at_mm: [f64; 2],
        /// The limit, metres.
        limit_m: f64,
    },
    /// The SVG parsed but has nothing a pen can draw.
    #[error("the SVG has no drawable element: {found}")]
    NoDrawable {
        /// What was found instead and what to do.
        found: String,
    },
    /// usvg rejected the document (no position is known for these).
    #[error("SVG rejected: {0}")]
    Svg(String),
    /// The JSON stroke list is not valid JSON or has the wrong shape.
    #[error("{line}:{column}: JSON stroke list: {message}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong, naming `strokes[i].points[j]` where it applies.
        message: String,
    },
    /// The pattern has no stroke at all (e.g. an empty JSON list, or every
    /// stroke shorter than `min_stroke_length`).
    #[error("the pattern has no stroke: {0}")]
    Empty(String),
}

/// An SVG element named for a message: tag, `id` if any, and the position
/// of its start tag in the source text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ElementRef {
    /// Tag name without prefix, e.g. `path`.
    pub tag: String,
    /// The `id` attribute, if the element has one.
    pub id: Option<String>,
    /// 1-based line of the start tag.
    pub line: u32,
    /// 1-based column of the start tag.
    pub column: u32,
}

impl fmt::Display for ElementRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "<{}", self.tag)?;
        if let Some(id) = &self.id {
            write!(f, " id=\"{id}\"")?;
        }
        write!(f, "> at {}:{}", self.line, self.column)
    }
}

impl ElementRef {
    /// Short label for [`crate::Stroke::source`]: `path#mouth (7:5)`.
    pub fn label(&self) -> String {
        match &self.id {
            Some(id) => format!("{}#{} ({}:{})", self.tag, id, self.line, self.column),
            None => format!("{} ({}:{})", self.tag, self.line, self.column),
        }
    }
}
