//! Export of [`Strokes`] as SVG (for viewing and for other plotter tools) and
//! as the JSON stroke list [`crate::load`] reads. Both are in millimetres
//! and load back to the same strokes.

use crate::strokes::{Stroke, Strokes};
use std::fmt::Write as _;

/// Page `[width, height]` in metres to write: the recorded page, else the
/// strokes' extent from the origin, never zero.
fn page(strokes: &Strokes) -> [f64; 2] {
    let [w, h] = strokes.info.size;
    if w > 0.0 && h > 0.0 {
        return [w, h];
    }
    let extent = |axis: usize| {
        strokes
            .strokes
            .iter()
            .flat_map(|s| s.points.iter().map(move |p| p[axis]))
            .fold(1e-3_f64, f64::max)
    };
    [extent(0), extent(1)]
}

/// Millimetres rounded to the nanometre: clean numbers (no `9.000000000000002`
/// from the y flip), far below any tolerance.
fn mm(v: f64) -> f64 {
    (v * 1e9).round() / 1e6
}

/// SVG with `width`/`height` in mm and a `viewBox` in mm, y flipped back to
/// SVG's y-down about the page height, one `<path>` per stroke (closed ones
/// end in `Z` without repeating the start; a dot is `M p L p`, drawn with a
/// round cap).
pub fn to_svg(strokes: &Strokes) -> String {
    let [w, h] = page(strokes);
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}mm" height="{}mm" viewBox="0 0 {} {}">"#,
        mm(w),
        mm(h),
        mm(w),
        mm(h)
    );
    let _ = writeln!(
        out,
        r#"  <g fill="none" stroke="black" stroke-width="0.3" stroke-linecap="round" stroke-linejoin="round">"#
    );
    for (i, stroke) in strokes.strokes.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"    <path id="stroke-{i}" d="{}"/>"#,
            path_data(stroke, h)
        );
    }
    out.push_str("  </g>\n</svg>\n");
    out
}

fn path_data(stroke: &Stroke, page_h: f64) -> String {
    let mut pts: &[[f64; 2]] = &stroke.points;
    if stroke.closed && pts.len() > 1 && pts.first() == pts.last() {
        pts = &pts[..pts.len() - 1];
    }
    let mut d = String::new();
    for (j, p) in pts.iter().enumerate() {
        let _ = write!(
            d,
            "{}{} {}",
            if j == 0 { "M" } else { " L" },
            mm(p[0]),
            mm(page_h - p[1])
        );
    }
    if pts.len() == 1 {
        let p = pts[0];
        let _ = write!(d, " L{} {}", mm(p[0]), mm(page_h - p[1]));
    }
    if stroke.closed && pts.len() > 1 {
        d.push_str(" Z");
    }
    d
}

/// The JSON stroke list (object form, `units: mm`, `size` = the page, one
/// stroke per line). Closed strokes keep their repeated first point.
pub fn to_json(strokes: &Strokes) -> String {
    let [w, h] = page(strokes);
    let mut out = String::new();
    let _ = write!(
        out,
        "{{\n  \"units\": \"mm\",\n  \"size\": [{}, {}],\n  \"strokes\": [",
        mm(w),
        mm(h)
    );
    for (i, stroke) in strokes.strokes.iter().enumerate() {
        out.push_str(if i == 0 { "\n    " } else { ",\n    " });
        let _ = write!(out, "{{\"closed\": {}, \"points\": [", stroke.closed);
        for (j, p) in stroke.points.iter().enumerate() {
            let _ = write!(
                out,
                "{}[{}, {}]",
                if j == 0 { "" } else { ", " },
                mm(p[0]),
                mm(p[1])
            );
        }
        out.push_str("]}");
    }
    out.push_str("\n  ]\n}\n");
    out
}
