//! Stanford PLY reader: ASCII, binary little-endian and binary big-endian.
//! A small own parser rather than `ply-rs-bw`, so that errors name the header
//! line, the element and the byte offset or body line (`ply-rs-bw` is used in
//! the tests as an independent writer and reader).
//!
//! Used: the `vertex` element's scalar `x`, `y`, `z` (any numeric type), the
//! `face` element's `vertex_indices` (or `vertex_index`) list, and a
//! `tristrips` element's `vertex_indices` list (strips separated by `-1`;
//! every other strip triangle is reversed to keep one winding, and the
//! zero-area triangles strips use to turn corners are skipped, not counted).
//! Every other element and property is read and ignored.

use crate::error::{MeshError, Place};
use crate::raw::RawMesh;
use crate::report::{Encoding, MeshFormat};
use crate::text::{Token, Tokens, line_tokens, lines};

const HEADER_HINT: &str = "a PLY header is `ply`, `format ascii|binary_little_endian|binary_big_endian 1.0`, \
                           `element NAME COUNT`, `property TYPE NAME` or `property list TYPE TYPE NAME`, `end_header`";
const BODY_HINT: &str = "the data must match the header's elements and property types";

/// PLY scalar types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &[u8]) -> Option<Scalar> {
        Some(match name {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Property {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<(String, Property)>,
    /// Header line that declared it.
    line: usize,
}

impl Element {
    fn find(&self, names: &[&str]) -> Option<usize> {
        self.properties
            .iter()
            .position(|(n, _)| names.contains(&n.as_str()))
    }
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    /// Byte offset of the body.
    body: usize,
    /// Line number of the body's first line (for ASCII).
    body_line: usize,
}

/// Parses PLY bytes.
pub(crate) fn parse(bytes: &[u8]) -> Result<RawMesh, MeshError> {
    let header = parse_header(bytes)?;
    let mut raw = RawMesh::new(Some(MeshFormat::Ply), Some(header.encoding));
    let mut body = Body::new(bytes, &header);
    let vertex_count = header
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .map_or(0, |e| e.count);
    // Polygons are split once all positions are known (a face element may
    // come before the vertex element).
    let mut polygons = Polygons::default();
    for el in &header.elements {
        match el.name.as_str() {
            "vertex" => read_vertices(&mut body, el, &mut raw)?,
            "face" => read_faces(&mut body, el, vertex_count, &mut polygons)?,
            "tristrips" => read_strips(&mut body, el, vertex_count, &mut polygons)?,
            _ => skip_element(&mut body, el)?,
        }
    }
    body.finish()?;
    for p in polygons.offsets.windows(2) {
        raw.add_polygon(&polygons.indices[p[0]..p[1]]);
    }
    Ok(raw.finish())
}

#[derive(Default)]
struct Polygons {
    indices: Vec<u32>,
    offsets: Vec<usize>,
}

impl Polygons {
    fn push(&mut self, poly: &[u32]) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.indices.extend_from_slice(poly);
        self.offsets.push(self.indices.len());
    }

    fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
}

fn parse_header(bytes: &[u8]) -> Result<Header, MeshError> {
    let err = |line: usize, text: &[u8], problem: &str| MeshError::Header {
        line,
        text: String::from_utf8_lossy(text).trim_end().to_string(),
        problem: problem.to_string(),
        hint: HEADER_HINT,
    };
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut offset = 0;
    for (n, line) in lines(bytes) {
        offset += line.len() + 1;
        let toks: Vec<Token<'_>> = line_tokens(line, n).collect();
        let words: Vec<&[u8]> = toks.iter().map(|t| t.text).collect();
        if n == 1 {
            if words != [b"ply"] {
                return Err(err(1, line, "a PLY file starts with the line `ply`"));
            }
            continue;
        }
        match words.as_slice() {
            [] => {}
            [b"comment", ..] | [b"obj_info", ..] => {}
            [b"format", f, b"1.0"] => {
                encoding = Some(match *f {
                    b"ascii" => Encoding::Text,
                    b"binary_little_endian" => Encoding::BinaryLittleEndian,
                    b"binary_big_endian" => Encoding::BinaryBigEndian,
                    _ => return Err(err(n, line, "unknown format")),
                });
            }
            [b"element", name, count] => {
                let count = std::str::from_utf8(count)
                    .ok()
                    .and_then(|c| c.parse().ok())
                    .ok_or_else(|| err(n, line, "the element count is not a number"))?;
                let name = String::from_utf8_lossy(name).into_owned();
                elements.push(Element {
                    name,
                    count,
                    properties: Vec::new(),
                    line: n,
                });
            }
            [b"property", rest @ ..] => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| err(n, line, "a property before any element"))?;
                let (prop, name) = match rest {
                    [b"list", c, i, name] => match (Scalar::parse(c), Scalar::parse(i)) {
                        (Some(count), Some(item)) if !count.is_float() => {
                            (Property::List { count, item }, name)
                        }
                        _ => return Err(err(n, line, "unknown or non-integer list type")),
                    },
                    [ty, name] => (
                        Property::Scalar(
                            Scalar::parse(ty).ok_or_else(|| err(n, line, "unknown type"))?,
                        ),
                        name,
                    ),
                    _ => return Err(err(n, line, "malformed property")),
                };
                el.properties
                    .push((String::from_utf8_lossy(name).into_owned(), prop));
            }
            [b"end_header"] => {
                let encoding =
                    encoding.ok_or_else(|| err(n, line, "no `format` line before `end_header`"))?;
                return Ok(Header {
                    encoding,
                    elements,
                    body: offset.min(bytes.len()),
                    body_line: n + 1,
                });
            }
            _ => return Err(err(n, line, "unknown header line")),
        }
    }
    let last = bytes.split(|&b| b == b'\n').count();
    Err(err(
        last,
        b"",
        "the header has no `end_header` line (file truncated?)",
    ))
}

/// Sequential reader of the body, ASCII or binary.
enum Body<'a> {
    Text(Tokens<'a>),
    Binary {
        bytes: &'a [u8],
        pos: usize,
        big_endian: bool,
    },
}

/// A value read from the body and where it was.
#[derive(Clone, Copy)]
struct Value {
    v: f64,
    place: Place,
}

impl<'a> Body<'a> {
    fn new(bytes: &'a [u8], h: &Header) -> Body<'a> {
        match h.encoding {
            Encoding::Text => Body::Text(Tokens::new(&bytes[h.body..], h.body_line)),
            e => Body::Binary {
                bytes,
                pos: h.body,
                big_endian: e == Encoding::BinaryBigEndian,
            },
        }
    }

    /// Reads one value of type `ty`; `what` names it for errors
    /// (e.g. "element `face` 12").
    fn read(&mut self, ty: Scalar, what: &dyn Fn() -> String) -> Result<Value, MeshError> {
        match self {
            Body::Text(toks) => {
                let t = toks.expect(&what(), BODY_HINT)?;
                let v = if ty.is_float() {
                    t.f64(BODY_HINT)?
                } else {
                    t.i64(BODY_HINT)? as f64
                };
                Ok(Value {
                    v,
                    place: Place::Line(t.line),
                })
            }
            Body::Binary {
                bytes,
                pos,
                big_endian,
            } => {
                let at = *pos;
                let n = ty.size();
                let Some(b) = bytes.get(at..at + n) else {
                    return Err(MeshError::Truncated {
                        what: format!("binary PLY {}", what()),
                        offset: at,
                        needed: at + n,
                        size: bytes.len(),
                    });
                };
                *pos += n;
                Ok(Value {
                    v: decode(ty, b, *big_endian),
                    place: Place::Byte(at),
                })
            }
        }
    }

    /// Bytes in the whole file (a bound on what any count can mean).
    fn len(&self) -> usize {
        match self {
            Body::Text(toks) => toks.len(),
            Body::Binary { bytes, .. } => bytes.len(),
        }
    }

    /// Errors if data is left after the last element.
    fn finish(&mut self) -> Result<(), MeshError> {
        match self {
            Body::Text(toks) => match toks.next_token() {
                Some(t) => {
                    Err(t.error("data after the last element the header declares", BODY_HINT))
                }
                None => Ok(()),
            },
            Body::Binary { bytes, pos, .. } if *pos != bytes.len() => {
                Err(MeshError::SizeMismatch {
                    what: "binary PLY".into(),
                    expected: *pos,
                    size: bytes.len(),
                })
            }
            Body::Binary { .. } => Ok(()),
        }
    }
}

fn decode(ty: Scalar, b: &[u8], big: bool) -> f64 {
    macro_rules! num {
        ($t:ty) => {{
            let a = b.try_into().expect("size checked");
            f64::from(if big {
                <$t>::from_be_bytes(a)
            } else {
                <$t>::from_le_bytes(a)
            })
        }};
    }
    match ty {
        Scalar::I8 => f64::from(b[0] as i8),
        Scalar::U8 => f64::from(b[0]),
        Scalar::I16 => num!(i16),
        Scalar::U16 => num!(u16),
        Scalar::I32 => num!(i32),
        Scalar::U32 => num!(u32),
        Scalar::F32 => num!(f32),
        Scalar::F64 => num!(f64),
    }
}

fn instance(el: &Element, i: usize) -> impl Fn() -> String + '_ {
    move || format!("element `{}` {i} of {}", el.name, el.count)
}

/// Reads one property of an instance; lists are read and, with `keep`,
/// returned in `list`.
fn read_property(
    body: &mut Body<'_>,
    prop: Property,
    what: &dyn Fn() -> String,
    list: &mut Vec<Value>,
) -> Result<Value, MeshError> {
    match prop {
        Property::Scalar(ty) => body.read(ty, what),
        Property::List { count, item } => {
            let n = body.read(count, what)?;
            if n.v < 0.0 {
                return Err(list_error(n, what));
            }
            list.clear();
            for _ in 0..n.v as usize {
                list.push(body.read(item, what)?);
            }
            Ok(n)
        }
    }
}

fn list_error(n: Value, what: &dyn Fn() -> String) -> MeshError {
    MeshError::BadValue {
        what: what(),
        place: n.place,
        problem: format!("negative list length {}", n.v),
    }
}

fn read_vertices(body: &mut Body<'_>, el: &Element, raw: &mut RawMesh) -> Result<(), MeshError> {
    let mut axes = [0usize; 3];
    for (k, name) in ["x", "y", "z"].into_iter().enumerate() {
        axes[k] = match el.find(&[name]) {
            Some(i) if matches!(el.properties[i].1, Property::Scalar(_)) => i,
            _ => {
                return Err(MeshError::Header {
                    line: el.line,
                    text: format!("element vertex {}", el.count),
                    problem: format!("the vertex element has no scalar property `{name}`"),
                    hint: HEADER_HINT,
                });
            }
        };
    }
    // The count comes from the header; a corrupt one must not allocate more
    // than the file could hold (every vertex takes at least one byte).
    raw.positions.reserve(el.count.min(body.len()));
    let mut list = Vec::new();
    for i in 0..el.count {
        let what = instance(el, i);
        let mut p = [0.0; 3];
        for (j, &(_, prop)) in el.properties.iter().enumerate() {
            let value = read_property(body, prop, &what, &mut list)?;
            if let Some(k) = axes.iter().position(|&a| a == j) {
                if !value.v.is_finite() {
                    return Err(MeshError::NonFiniteCoordinate {
                        vertex: i,
                        place: value.place,
                        axis: ['x', 'y', 'z'][k],
                        value: value.v,
                    });
                }
                p[k] = value.v;
            }
        }
        raw.positions.push(p);
    }
    Ok(())
}

/// The index list of a face-like element, or a header error.
fn index_list(el: &Element) -> Result<usize, MeshError> {
    match el.find(&["vertex_indices", "vertex_index"]) {
        Some(i) if matches!(el.properties[i].1, Property::List { .. }) => Ok(i),
        _ => Err(MeshError::Header {
            line: el.line,
            text: format!("element {} {}", el.name, el.count),
            problem: format!(
                "the {} element has no list property `vertex_indices`",
                el.name
            ),
            hint: HEADER_HINT,
        }),
    }
}

/// Checks a vertex index; `face` numbers the polygon for the message.
fn vertex_index(v: Value, face: usize, vertex_count: usize) -> Result<u32, MeshError> {
    if v.v < 0.0 || v.v >= vertex_count as f64 || v.v.fract() != 0.0 {
        return Err(MeshError::IndexOutOfRange {
            face,
            place: v.place,
            index: v.v as i64,
            available: vertex_count,
        });
    }
    Ok(v.v as u32)
}

fn read_faces(
    body: &mut Body<'_>,
    el: &Element,
    vertex_count: usize,
    out: &mut Polygons,
) -> Result<(), MeshError> {
    let li = index_list(el)?;
    let mut list = Vec::new();
    let mut poly = Vec::new();
    for i in 0..el.count {
        let what = instance(el, i);
        for (j, &(_, prop)) in el.properties.iter().enumerate() {
            let n = read_property(body, prop, &what, &mut list)?;
            if j != li {
                continue;
            }
            let face = out.len();
            if list.len() < 3 {
                return Err(MeshError::TooFewCorners {
                    face,
                    place: n.place,
                    corners: list.len(),
                });
            }
            poly.clear();
            for &v in &list {
                poly.push(vertex_index(v, face, vertex_count)?);
            }
            out.push(&poly);
        }
    }
    Ok(())
}

fn read_strips(
    body: &mut Body<'_>,
    el: &Element,
    vertex_count: usize,
    out: &mut Polygons,
) -> Result<(), MeshError> {
    let li = index_list(el)?;
    let mut list = Vec::new();
    for i in 0..el.count {
        let what = instance(el, i);
        for (j, &(_, prop)) in el.properties.iter().enumerate() {
            read_property(body, prop, &what, &mut list)?;
            if j != li {
                continue;
            }
            for strip in list.split(|v| v.v == -1.0) {
                for (k, w) in strip.windows(3).enumerate() {
                    let face = out.len();
                    let t = [
                        vertex_index(w[0], face, vertex_count)?,
                        vertex_index(w[1], face, vertex_count)?,
                        vertex_index(w[2], face, vertex_count)?,
                    ];
                    if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                        continue; // a strip's turn, not a face
                    }
                    out.push(&if k % 2 == 0 { t } else { [t[1], t[0], t[2]] });
                }
            }
        }
    }
    Ok(())
}

fn skip_element(body: &mut Body<'_>, el: &Element) -> Result<(), MeshError> {
    let mut list = Vec::new();
    for i in 0..el.count {
        let what = instance(el, i);
        for &(_, prop) in &el.properties {
            read_property(body, prop, &what, &mut list)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUBE_HEADER: &str = "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\n\
        property float x\nproperty float y\nproperty float z\nproperty uchar red\n\
        element face 2\nproperty list uchar int vertex_indices\nproperty int flags\nend_header\n";

    fn ascii(body: &str) -> String {
        format!("{CUBE_HEADER}{body}")
    }

    const BODY: &str = "0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n3 0 1 2 7\n4 0 1 2 3 8\n";

    #[test]
    fn ascii_with_extra_properties_and_a_quad() {
        let raw = parse(ascii(BODY).as_bytes()).unwrap();
        assert_eq!(raw.positions[2], [1.0, 1.0, 0.0]);
        assert_eq!(raw.triangles, vec![[0, 1, 2], [0, 1, 2], [0, 2, 3]]);
        assert_eq!(raw.input.polygons, 2);
    }

    #[test]
    fn ascii_errors_name_body_lines() {
        let e = parse(ascii(&BODY.replace("1 1 0 3", "1 x 0 3")).as_bytes()).unwrap_err();
        assert!(
            matches!(
                e,
                MeshError::Syntax {
                    line: 15,
                    column: 3,
                    ..
                }
            ),
            "{e}"
        );
        let e = parse(ascii(&BODY.replace("3 0 1 2 7", "3 0 1 9 7")).as_bytes()).unwrap_err();
        assert_eq!(
            e,
            MeshError::IndexOutOfRange {
                face: 0,
                place: Place::Line(17),
                index: 9,
                available: 4
            }
        );
        let e = parse(ascii(&BODY.replace("1 0 0 2", "1 nan 0 2")).as_bytes()).unwrap_err();
        assert!(matches!(
            e,
            MeshError::NonFiniteCoordinate {
                vertex: 1,
                place: Place::Line(14),
                axis: 'y',
                ..
            }
        ));
        let e = parse(ascii(&BODY[..BODY.len() - 4]).as_bytes()).unwrap_err();
        assert!(e.to_string().contains("element `face` 1 of 2"), "{e}");
        let e = parse(ascii(&format!("{BODY}5\n")).as_bytes()).unwrap_err();
        assert!(e.to_string().contains("data after the last element"), "{e}");
        let e = parse(ascii(&BODY.replace("3 0 1 2 7", "2 0 1 7")).as_bytes()).unwrap_err();
        assert_eq!(
            e,
            MeshError::TooFewCorners {
                face: 0,
                place: Place::Line(17),
                corners: 2
            }
        );
    }

    #[test]
    fn header_errors_name_header_lines() {
        let e = parse(b"plx\n").unwrap_err();
        assert!(matches!(e, MeshError::Header { line: 1, .. }));
        let e = parse(CUBE_HEADER.replace("float y", "quad y").as_bytes()).unwrap_err();
        assert!(matches!(e, MeshError::Header { line: 6, .. }), "{e}");
        let e = parse(CUBE_HEADER.replace("property float z\n", "").as_bytes()).unwrap_err();
        assert!(e.to_string().contains("no scalar property `z`"), "{e}");
        let e = parse(b"ply\nformat ascii 1.0\nelement vertex 0\n").unwrap_err();
        assert!(e.to_string().contains("no `end_header`"), "{e}");
    }

    fn binary(big: bool, cut: usize) -> Vec<u8> {
        let fmt = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        let mut b = format!(
            "ply\nformat {fmt} 1.0\nelement vertex 3\nproperty double x\nproperty double y\n\
             property double z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n"
        )
        .into_bytes();
        for p in [[0.0f64, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 2.0]] {
            for c in p {
                b.extend_from_slice(&if big {
                    c.to_be_bytes()
                } else {
                    c.to_le_bytes()
                });
            }
        }
        b.push(3);
        for i in [0u32, 1, 2] {
            b.extend_from_slice(&if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
        b.truncate(b.len() - cut);
        b
    }

    #[test]
    fn binary_both_endians() {
        for big in [false, true] {
            let raw = parse(&binary(big, 0)).unwrap();
            assert_eq!(raw.positions[2], [0.0, 1.0, 2.0]);
            assert_eq!(raw.triangles, vec![[0, 1, 2]]);
            let enc = if big {
                Encoding::BinaryBigEndian
            } else {
                Encoding::BinaryLittleEndian
            };
            assert_eq!(raw.input.encoding, Some(enc));
        }
    }

    #[test]
    fn truncated_binary_names_element_and_offset() {
        let full = binary(false, 0);
        let e = parse(&binary(false, 2)).unwrap_err();
        assert_eq!(
            e,
            MeshError::Truncated {
                what: "binary PLY element `face` 0 of 1".into(),
                offset: full.len() - 4,
                needed: full.len(),
                size: full.len() - 2
            }
        );
    }

    #[test]
    fn a_huge_vertex_count_fails_as_truncated_instead_of_allocating() {
        let src = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000\nproperty float x\n\
                   property float y\nproperty float z\nend_header\n";
        assert!(matches!(
            parse(src.as_bytes()),
            Err(MeshError::Truncated { .. })
        ));
    }

    #[test]
    fn tristrips_alternate_winding_and_skip_turns() {
        let src = "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n\
                   element tristrips 1\nproperty list int int vertex_indices\nend_header\n\
                   0 0 0\n1 0 0\n0 1 0\n1 1 0\n2 1 0\n7 0 1 2 3 -1 3 3\n";
        let raw = parse(src.as_bytes()).unwrap();
        assert_eq!(raw.triangles, vec![[0, 1, 2], [2, 1, 3]]);
    }
}
