//! Errors of loading and cleaning a mesh. Every variant names the place
//! (line and column for text formats, byte offset for binary ones, vertex or
//! face index for bad values) and says what to do; the engine prefixes the
//! file path.
//!
//! Vertex and face indices in messages count from 0, like the arrays of
//! [`crate::Mesh`]; line and column numbers count from 1, like editors do.

use std::fmt;

/// Where in the input something was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    /// A 1-based line number of a text file.
    Line(usize),
    /// A byte offset into a binary file.
    Byte(usize),
    /// An in-memory mesh handed to [`crate::clean`]: no file position.
    Memory,
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Line(l) => write!(f, " (line {l})"),
            Place::Byte(b) => write!(f, " (byte {b})"),
            Place::Memory => Ok(()),
        }
    }
}

/// Why a mesh could not be loaded. Non-manifold edges, holes and
/// non-orientable parts are not errors: cleaning reports them in the
/// [`crate::RepairReport`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A text line that does not parse (OBJ, ASCII STL, ASCII PLY body).
    #[error("line {line}, column {column}: {problem}: `{text}`; {hint}")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// 1-based byte column of the offending token.
        column: usize,
        /// The offending text (the token, or the line when no token is at fault).
        text: String,
        /// What is wrong.
        problem: String,
        /// What to do about it.
        hint: &'static str,
    },
    /// A PLY header that cannot be used.
    #[error("PLY header line {line}: {problem}: `{text}`; {hint}")]
    Header {
        /// 1-based line number in the header.
        line: usize,
        /// The header line.
        text: String,
        /// What is wrong.
        problem: String,
        /// What to do about it.
        hint: &'static str,
    },
    /// A vertex absurdly far from the origin (wrong units, or garbage).
    #[error(
        "vertex {vertex}: coordinate {axis} is {value_m:.3e} m, farther than {limit_m:.0} m from the \
         origin; an object the arm can reach is within a few metres: check the mesh's units"
    )]
    FarVertex {
        /// 0-based vertex index as read (for STL: 3 × triangle + corner).
        vertex: usize,
        /// `x`, `y` or `z`.
        axis: char,
        /// The coordinate, metres.
        value_m: f64,
        /// The limit, metres.
        limit_m: f64,
    },
    /// A vertex coordinate that is NaN or infinite.
    #[error(
        "vertex {vertex}{place}: coordinate {axis} is {value}; every coordinate must be a finite \
         number, so re-export the mesh or remove the broken vertex"
    )]
    NonFiniteCoordinate {
        /// 0-based vertex index (for STL: 3 × triangle + corner).
        vertex: usize,
        /// Where the vertex is in the file.
        place: Place,
        /// `x`, `y` or `z`.
        axis: char,
        /// The value read.
        value: f64,
    },
    /// A face corner that refers to a vertex that does not exist.
    #[error(
        "face {face}{place}: vertex index {index} is out of range, {available} vertices are \
         defined{}; the file is inconsistent: re-export it", defined_before(.place)
    )]
    IndexOutOfRange {
        /// 0-based face (polygon) index.
        face: usize,
        /// Where the face is in the file.
        place: Place,
        /// The index as written (1-based or negative for OBJ, 0-based otherwise).
        index: i64,
        /// How many vertices it could have referred to.
        available: usize,
    },
    /// A binary value that cannot be what the header says it is.
    #[error("{what}{place}: {problem}; the data does not match the header, re-export the mesh")]
    BadValue {
        /// Which element instance, e.g. "element `face` 12 of 100".
        what: String,
        /// Where it is.
        place: Place,
        /// What is wrong.
        problem: String,
    },
    /// A face with fewer than three corners.
    #[error(
        "face {face}{place}: it has {corners} corners, a face needs at least 3; re-export the mesh as triangles or polygons"
    )]
    TooFewCorners {
        /// 0-based face index.
        face: usize,
        /// Where the face is in the file.
        place: Place,
        /// Corners it has.
        corners: usize,
    },
    /// A binary file that ends before the data its header announces.
    #[error(
        "{what} is truncated: {needed} bytes are needed up to byte offset {offset}, but the file \
         has only {size} bytes; the file was cut short (interrupted download or export), get a \
         complete copy"
    )]
    Truncated {
        /// Which part was being read, e.g. "binary STL triangle 12".
        what: String,
        /// Byte offset where that part starts.
        offset: usize,
        /// Bytes the file would need to contain it.
        needed: usize,
        /// Bytes the file has.
        size: usize,
    },
    /// A binary file with bytes after the data its header announces.
    #[error(
        "{what}: the header announces {expected} bytes but the file has {size}; the triangle \
         count in the header does not match the data, re-export the mesh"
    )]
    SizeMismatch {
        /// Which format, e.g. "binary STL with 12 triangles".
        what: String,
        /// Size implied by the header.
        expected: usize,
        /// Actual size.
        size: usize,
    },
    /// Nothing left to draw on.
    #[error(
        "the mesh has no faces{detail}; check that the file holds a surface mesh (not only points or lines)"
    )]
    Empty {
        /// Why, e.g. " after cleaning: 12 zero-area faces were dropped".
        detail: String,
    },
    /// `metres_per_unit` that is not a positive finite number.
    #[error(
        "metres per mesh unit is {0}; it must be a positive finite number (object.units: mm, cm, m or in)"
    )]
    InvalidUnits(f64),
}

/// OBJ faces may only refer to vertices defined on earlier lines.
fn defined_before(place: &Place) -> &'static str {
    if matches!(place, Place::Line(_)) {
        " before it"
    } else {
        ""
    }
}
