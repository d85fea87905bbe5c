//! Wavefront OBJ reader: a dedicated line parser rather than `tobj`, because
//! every bad input must name its line and column, and `tobj`'s errors carry
//! neither (it is used in the tests as an independent cross-check).
//!
//! Read: `v x y z [w]` (also the `v x y z r g b` colour extension; only x, y,
//! z are used) and `f`/`fo` with `v`, `v/vt`, `v//vn`, `v/vt/vn` corners,
//! positive (1-based) and negative (relative) indices. Faces may only refer to
//! vertices defined on earlier lines, as the format specifies. Skipped:
//! comments, `vt`/`vn`/`vp`, grouping and material statements, and
//! geometry without surface (`l`, `p`, free-form curves and surfaces, which
//! are counted in the report). Any other statement is an error, so a corrupt
//! file is not silently read as a partial mesh. Not supported: lines
//! continued with a trailing `\` (rare; the `\` is reported as a bad token).
//! Polygons are split as described in the `raw` module: fans for convex
//! ones, ear clipping otherwise.

use crate::error::{MeshError, Place};
use crate::raw::RawMesh;
use crate::report::{Encoding, MeshFormat};
use crate::text::{Token, line_tokens, lines, parse_i64};

const NUMBER_HINT: &str = "a vertex line is `v x y z` with decimal numbers";
const FACE_HINT: &str = "a face corner is `v`, `v/vt`, `v//vn` or `v/vt/vn` with integer indices";

/// Statements without surface geometry: skipped and counted.
const IGNORED_ELEMENTS: &[&[u8]] = &[b"l", b"p", b"curv", b"curv2", b"surf"];

/// Statements that carry nothing robodraw uses.
const SKIPPED: &[&[u8]] = &[
    b"vt",
    b"vn",
    b"vp",
    b"o",
    b"g",
    b"s",
    b"mg",
    b"usemtl",
    b"mtllib",
    b"usemap",
    b"maplib",
    b"lod",
    b"bevel",
    b"c_interp",
    b"d_interp",
    b"shadow_obj",
    b"trace_obj",
    b"cstype",
    b"deg",
    b"bmat",
    b"step",
    b"parm",
    b"trim",
    b"hole",
    b"scrv",
    b"sp",
    b"end",
    b"con",
    b"ctech",
    b"stech",
    b"call",
    b"csh",
];

/// Parses OBJ bytes into positions (file units) and triangles.
pub(crate) fn parse(bytes: &[u8]) -> Result<RawMesh, MeshError> {
    let mut raw = RawMesh::new(Some(MeshFormat::Obj), Some(Encoding::Text));
    let mut poly: Vec<u32> = Vec::with_capacity(8);
    for (line_no, line) in lines(bytes) {
        // A comment runs from `#` to the end of the line.
        let line = match line.iter().position(|&b| b == b'#') {
            Some(h) => &line[..h],
            None => line,
        };
        let mut toks = line_tokens(line, line_no);
        let Some(kw) = toks.next() else { continue };
        match kw.text {
            b"v" => vertex(&mut raw, kw, toks)?,
            b"f" | b"fo" => {
                face(&raw, kw, toks, &mut poly)?;
                raw.add_polygon(&poly);
            }
            t if IGNORED_ELEMENTS.contains(&t) => raw.input.ignored_elements += 1,
            t if SKIPPED.contains(&t) => {}
            _ => {
                return Err(kw.error(
                    "unknown OBJ statement",
                    "lines start with `v`, `f`, `vt`, `vn`, `o`, `g`, `usemtl`, … or `#`; is this an OBJ file?",
                ));
            }
        }
    }
    Ok(raw.finish())
}

/// `v x y z [w | r g b]`.
fn vertex<'a>(
    raw: &mut RawMesh,
    kw: Token<'a>,
    mut toks: impl Iterator<Item = Token<'a>>,
) -> Result<(), MeshError> {
    let vertex = raw.positions.len();
    let mut p = [0.0; 3];
    for (k, c) in p.iter_mut().enumerate() {
        let t = toks
            .next()
            .ok_or_else(|| kw.error("a vertex needs three coordinates", NUMBER_HINT))?;
        *c = t.f64(NUMBER_HINT)?;
        if !c.is_finite() {
            return Err(MeshError::NonFiniteCoordinate {
                vertex,
                place: Place::Line(kw.line),
                axis: ['x', 'y', 'z'][k],
                value: *c,
            });
        }
    }
    // Optional w or colour: must still be numbers, or the line is corrupt.
    for (i, t) in toks.enumerate() {
        if i >= 4 {
            return Err(t.error("too many numbers on a vertex line", NUMBER_HINT));
        }
        t.f64(NUMBER_HINT)?;
    }
    raw.positions.push(p);
    Ok(())
}

/// `f c1 c2 c3 …` into `poly` (0-based vertex indices).
fn face<'a>(
    raw: &RawMesh,
    kw: Token<'a>,
    toks: impl Iterator<Item = Token<'a>>,
    poly: &mut Vec<u32>,
) -> Result<(), MeshError> {
    poly.clear();
    let defined = raw.positions.len();
    for t in toks {
        let mut parts = t.text.split(|&b| b == b'/');
        let v = parts
            .next()
            .and_then(parse_i64)
            .ok_or_else(|| t.error("not a vertex index", FACE_HINT))?;
        // vt and vn indices are not used, but must be well-formed.
        for (i, part) in parts.enumerate() {
            if i >= 2 || !(part.is_empty() || parse_i64(part).is_some()) {
                return Err(t.error("malformed face corner", FACE_HINT));
            }
        }
        let resolved = match v {
            0 => {
                return Err(t.error(
                    "vertex index 0",
                    "OBJ indices start at 1 (or are negative, counting back)",
                ));
            }
            v if v > 0 => v - 1,
            v => defined as i64 + v,
        };
        if resolved < 0 || resolved >= defined as i64 {
            return Err(MeshError::IndexOutOfRange {
                face: raw.input.polygons as usize,
                place: Place::Line(kw.line),
                index: v,
                available: defined,
            });
        }
        poly.push(resolved as u32);
    }
    if poly.len() < 3 {
        return Err(kw.error(
            format!(
                "a face needs at least 3 corners, this one has {}",
                poly.len()
            ),
            "write one face per line as `f a b c …`",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(src: &str) -> MeshError {
        parse(src.as_bytes()).expect_err("should fail")
    }

    #[test]
    fn reads_corner_forms_negative_indices_and_polygons() {
        let src = "# comment\no cube\nv 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv 0 1 0 0.5 0.5 0.5\n\
                   vt 0 0\nvn 0 0 1\ng side\nusemtl red\ns off\n\
                   f 1/1/1 2/1/1 3/1/1\nf -4//1 -2//1 -1//1 # tail comment\nf 1 2 3 4\nl 1 2\n";
        let raw = parse(src.as_bytes()).unwrap();
        assert_eq!(raw.positions.len(), 4);
        assert_eq!(
            raw.triangles,
            vec![[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3]]
        );
        assert_eq!(raw.input.polygons, 3);
        assert_eq!(raw.input.polygons_split, 1);
        assert_eq!(raw.input.ignored_elements, 1);
        assert_eq!(raw.input.triangles, 4);
    }

    #[test]
    fn crlf_lines_work() {
        let raw = parse(b"v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n").unwrap();
        assert_eq!(raw.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn garbage_token_names_line_and_column() {
        let e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\n\n# c\nf 1 2 3\nv 1 abc 3\n");
        assert_eq!(
            e,
            MeshError::Syntax {
                line: 7,
                column: 5,
                text: "abc".into(),
                problem: "not a number".into(),
                hint: NUMBER_HINT
            }
        );
        assert!(
            e.to_string()
                .starts_with("line 7, column 5: not a number: `abc`"),
            "{e}"
        );
    }

    #[test]
    fn nan_vertex_names_vertex_and_line() {
        let e = err("v 0 0 0\nv 1 nan 0\n");
        assert!(matches!(
            e,
            MeshError::NonFiniteCoordinate {
                vertex: 1,
                place: Place::Line(2),
                axis: 'y',
                ..
            }
        ));
        assert!(
            e.to_string()
                .contains("vertex 1 (line 2): coordinate y is NaN"),
            "{e}"
        );
        assert!(matches!(
            err("v inf 0 0\n"),
            MeshError::NonFiniteCoordinate {
                vertex: 0,
                axis: 'x',
                ..
            }
        ));
    }

    #[test]
    fn index_past_the_end_names_face_and_line() {
        let e = err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n");
        assert_eq!(
            e,
            MeshError::IndexOutOfRange {
                face: 1,
                place: Place::Line(5),
                index: 4,
                available: 3
            }
        );
        assert!(
            e.to_string()
                .contains("face 1 (line 5): vertex index 4 is out of range"),
            "{e}"
        );
        assert!(matches!(
            err("v 0 0 0\nf -2 1 1\n"),
            MeshError::IndexOutOfRange { index: -2, .. }
        ));
        assert!(matches!(
            err("v 0 0 0\nf 0 1 1\n"),
            MeshError::Syntax {
                line: 2,
                column: 3,
                ..
            }
        ));
    }

    #[test]
    fn malformed_statements_are_errors() {
        assert!(matches!(err("v 1 2\n"), MeshError::Syntax { line: 1, .. }));
        assert!(matches!(
            err("v 1 2 3 4 5 6 7 8\n"),
            MeshError::Syntax { column: 17, .. }
        ));
        assert!(matches!(
            err("v 0 0 0\nf 1 1\n"),
            MeshError::Syntax { line: 2, .. }
        ));
        assert!(matches!(
            err("v 0 0 0\nf 1/x 1 1\n"),
            MeshError::Syntax { column: 3, .. }
        ));
        assert!(matches!(
            err("v 0 0 0\nf 1/1/1/1 1 1\n"),
            MeshError::Syntax { column: 3, .. }
        ));
        let e = err("solid cube\n");
        assert!(
            e.to_string().contains("unknown OBJ statement: `solid`"),
            "{e}"
        );
    }
}
