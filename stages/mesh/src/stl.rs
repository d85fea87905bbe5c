//! STL reader, ASCII and binary.
//!
//! Binary and ASCII are told apart by content: a binary file is exactly
//! `84 + 50·n` bytes where `n` is the little-endian count at byte 80. Binary
//! files whose 80-byte header happens to start with `solid` are common, so
//! the size test comes first; a file that starts with `solid`, does not have
//! that size and whose first kilobyte is text is read as ASCII, anything
//! else as binary (whose size check then reports truncation or extra bytes).
//!
//! STL is a triangle soup: each triangle has its own three vertices
//! (vertex `3·t + c` for corner `c` of triangle `t`), which cleaning welds.
//! Facet normals are ignored: the winding defines the orientation, and
//! cleaning makes it consistent.

use crate::error::{MeshError, Place};
use crate::raw::RawMesh;
use crate::report::{Encoding, MeshFormat};
use crate::text::{Token, Tokens};

const HEADER: usize = 80;
const TRIANGLE: usize = 50;
const ASCII_HINT: &str = "ASCII STL is `solid`, then per triangle `facet normal nx ny nz`, `outer loop`, \
                          three `vertex x y z`, `endloop`, `endfacet`, and finally `endsolid`";

/// Parses STL bytes (either encoding).
pub(crate) fn parse(bytes: &[u8]) -> Result<RawMesh, MeshError> {
    if is_binary(bytes) {
        parse_binary(bytes)
    } else {
        parse_ascii(bytes)
    }
}

fn is_binary(bytes: &[u8]) -> bool {
    if triangle_count(bytes).is_some_and(|n| HEADER + 4 + TRIANGLE * n as usize == bytes.len()) {
        return true;
    }
    let start = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(bytes.len());
    // A cut-off binary file may still start with `solid`; its numbers hold
    // control bytes (NUL above all) that text does not, so it is reported as
    // a truncated binary file. Bytes ≥ 0x80 are allowed: UTF-8 names.
    let looks_like_text = bytes
        .iter()
        .take(1024)
        .all(|&b| !b.is_ascii_control() || b.is_ascii_whitespace());
    !(bytes[start..].starts_with(b"solid") && looks_like_text)
}

fn triangle_count(bytes: &[u8]) -> Option<u32> {
    let b = bytes.get(HEADER..HEADER + 4)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

fn parse_binary(bytes: &[u8]) -> Result<RawMesh, MeshError> {
    let n = triangle_count(bytes).ok_or_else(|| MeshError::Truncated {
        what: "binary STL header".into(),
        offset: 0,
        needed: HEADER + 4,
        size: bytes.len(),
    })? as usize;
    let expected = HEADER + 4 + TRIANGLE * n;
    if bytes.len() < expected {
        // Name the first triangle that does not fit.
        let t = (bytes.len() - HEADER - 4) / TRIANGLE;
        let offset = HEADER + 4 + TRIANGLE * t;
        return Err(MeshError::Truncated {
            what: format!("binary STL triangle {t} of {n}"),
            offset,
            needed: offset + TRIANGLE,
            size: bytes.len(),
        });
    }
    if bytes.len() > expected {
        return Err(MeshError::SizeMismatch {
            what: format!("binary STL with {n} triangles"),
            expected,
            size: bytes.len(),
        });
    }
    let mut raw = RawMesh::new(Some(MeshFormat::Stl), Some(Encoding::BinaryLittleEndian));
    raw.positions.reserve(3 * n);
    raw.triangles.reserve(n);
    for t in 0..n {
        let base = HEADER + 4 + TRIANGLE * t;
        for c in 0..3 {
            // 12 bytes of normal, then three corners of 12 bytes.
            let at = base + 12 + 12 * c;
            let mut p = [0.0; 3];
            for (k, v) in p.iter_mut().enumerate() {
                let o = at + 4 * k;
                let f = f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
                if !f.is_finite() {
                    return Err(MeshError::NonFiniteCoordinate {
                        vertex: 3 * t + c,
                        place: Place::Byte(o),
                        axis: ['x', 'y', 'z'][k],
                        value: f64::from(f),
                    });
                }
                *v = f64::from(f);
            }
            raw.positions.push(p);
        }
        let v = 3 * t as u32;
        raw.add_polygon(&[v, v + 1, v + 2]);
    }
    Ok(raw.finish())
}

fn parse_ascii(bytes: &[u8]) -> Result<RawMesh, MeshError> {
    let mut raw = RawMesh::new(Some(MeshFormat::Stl), Some(Encoding::Text));
    let mut toks = Tokens::new(bytes, 1);
    let mut solids = 0usize;
    while let Some(t) = toks.next_token() {
        keyword(t, "solid")?;
        toks.skip_line(); // the solid's name
        solids += 1;
        loop {
            let t = toks.expect("`facet` or `endsolid`", ASCII_HINT)?;
            match t.text {
                b"endsolid" => {
                    toks.skip_line();
                    break;
                }
                b"facet" => facet(&mut toks, &mut raw)?,
                _ => return Err(t.error("expected `facet` or `endsolid`", ASCII_HINT)),
            }
        }
    }
    if solids == 0 {
        return Err(MeshError::Empty {
            detail: ": the STL file is empty".into(),
        });
    }
    Ok(raw.finish())
}

/// The rest of a facet after its `facet` keyword.
fn facet(toks: &mut Tokens<'_>, raw: &mut RawMesh) -> Result<(), MeshError> {
    keyword(toks.expect("`normal`", ASCII_HINT)?, "normal")?;
    for _ in 0..3 {
        toks.expect("a normal component", ASCII_HINT)?
            .f64(ASCII_HINT)?;
    }
    keyword(toks.expect("`outer`", ASCII_HINT)?, "outer")?;
    keyword(toks.expect("`loop`", ASCII_HINT)?, "loop")?;
    let first = raw.positions.len() as u32;
    for _ in 0..3 {
        let kw = toks.expect("`vertex`", ASCII_HINT)?;
        keyword(kw, "vertex")?;
        let vertex = raw.positions.len();
        let mut p = [0.0; 3];
        for (k, c) in p.iter_mut().enumerate() {
            *c = toks.expect("a coordinate", ASCII_HINT)?.f64(ASCII_HINT)?;
            if !c.is_finite() {
                return Err(MeshError::NonFiniteCoordinate {
                    vertex,
                    place: Place::Line(kw.line),
                    axis: ['x', 'y', 'z'][k],
                    value: *c,
                });
            }
        }
        raw.positions.push(p);
    }
    let end = toks.expect("`endloop`", ASCII_HINT)?;
    if end.text == b"vertex" {
        return Err(end.error("a facet must have exactly 3 vertices", ASCII_HINT));
    }
    keyword(end, "endloop")?;
    keyword(toks.expect("`endfacet`", ASCII_HINT)?, "endfacet")?;
    raw.add_polygon(&[first, first + 1, first + 2]);
    Ok(())
}

fn keyword(t: Token<'_>, want: &str) -> Result<(), MeshError> {
    if t.text == want.as_bytes() {
        Ok(())
    } else {
        Err(t.error(format!("expected `{want}`"), ASCII_HINT))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "solid tri\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n\
                         \x20  vertex 0 1 0\n  endloop\n endfacet\nendsolid tri\n";

    fn binary(tris: &[[[f32; 3]; 3]], header: &[u8]) -> Vec<u8> {
        let mut b = header.to_vec();
        b.resize(HEADER, b' ');
        b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend_from_slice(&[0u8; 12]);
            for p in t {
                for c in p {
                    b.extend_from_slice(&c.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0u8; 2]);
        }
        b
    }

    #[test]
    fn ascii_triangle_is_read() {
        let raw = parse(ASCII.as_bytes()).unwrap();
        assert_eq!(raw.input.encoding, Some(Encoding::Text));
        assert_eq!(
            raw.positions,
            vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]]
        );
        assert_eq!(raw.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn ascii_with_a_utf8_name_is_ascii() {
        let raw = parse(ASCII.replace("solid tri", "solid Würfel").as_bytes()).unwrap();
        assert_eq!(raw.input.encoding, Some(Encoding::Text));
    }

    #[test]
    fn binary_whose_header_starts_with_solid_is_binary() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]];
        let raw = parse(&binary(&[tri, tri], b"solid exported by a CAD tool")).unwrap();
        assert_eq!(raw.input.encoding, Some(Encoding::BinaryLittleEndian));
        assert_eq!(raw.positions.len(), 6);
        assert_eq!(raw.positions[5], [0.0, 1.0, 0.5]);
        assert_eq!(raw.triangles, vec![[0, 1, 2], [3, 4, 5]]);
    }

    #[test]
    fn truncated_binary_names_offset_and_size() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let mut b = binary(&[tri, tri, tri], b"bin");
        b.truncate(84 + 50 + 20);
        let e = parse(&b).unwrap_err();
        assert_eq!(
            e,
            MeshError::Truncated {
                what: "binary STL triangle 1 of 3".into(),
                offset: 134,
                needed: 184,
                size: 154
            }
        );
        assert!(e.to_string().contains("byte offset 134"), "{e}");
        assert!(matches!(
            parse(&b[..40]),
            Err(MeshError::Truncated {
                needed: 84,
                size: 40,
                ..
            })
        ));
    }

    #[test]
    fn truncated_binary_starting_with_solid_is_reported_as_truncated() {
        let tri = [[0.5, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let mut b = binary(&[tri, tri], b"solid by some CAD");
        b.truncate(b.len() - 10);
        assert!(matches!(
            parse(&b),
            Err(MeshError::Truncated { offset: 134, .. })
        ));
    }

    #[test]
    fn extra_bytes_after_binary_are_an_error() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let mut b = binary(&[tri], b"bin");
        b.extend_from_slice(b"junk");
        assert_eq!(
            parse(&b).unwrap_err(),
            MeshError::SizeMismatch {
                what: "binary STL with 1 triangles".into(),
                expected: 134,
                size: 138
            }
        );
    }

    #[test]
    fn nan_in_binary_names_vertex_and_byte() {
        let tri = [[0.0, 0.0, 0.0], [1.0, f32::NAN, 0.0], [0.0, 1.0, 0.0]];
        let e = parse(&binary(&[tri], b"bin")).unwrap_err();
        assert!(matches!(
            e,
            MeshError::NonFiniteCoordinate {
                vertex: 1,
                place: Place::Byte(112),
                axis: 'y',
                ..
            }
        ));
    }

    #[test]
    fn ascii_errors_name_the_line() {
        let bad = ASCII.replace("vertex 1 0 0", "vertex 1 zero 0");
        assert!(matches!(
            parse(bad.as_bytes()),
            Err(MeshError::Syntax {
                line: 5,
                column: 13,
                ..
            })
        ));
        let four = ASCII.replace("  endloop", "   vertex 1 1 0\n  endloop");
        assert!(matches!(
            parse(four.as_bytes()),
            Err(MeshError::Syntax { line: 7, .. })
        ));
        let cut = &ASCII[..ASCII.find("endloop").unwrap()];
        let e = parse(cut.as_bytes()).unwrap_err();
        assert!(
            e.to_string()
                .contains("the file ends where `endloop` was expected"),
            "{e}"
        );
        let inf = ASCII.replace("vertex 0 1 0", "vertex 0 1 inf");
        assert!(matches!(
            parse(inf.as_bytes()),
            Err(MeshError::NonFiniteCoordinate {
                vertex: 2,
                place: Place::Line(6),
                axis: 'z',
                ..
            })
        ));
    }
}
