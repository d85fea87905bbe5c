//! Loading an existing pattern into the pad's canvas: an SVG or JSON
//! stroke list is read by robodraw's own pattern reader (so the canvas
//! shows the strokes `robodraw run` would draw, curves flattened to the
//! job's tolerance), then turned to page millimetres with y down. A file
//! the pad saved is read back exactly, pressure included, from its
//! `data-robodraw-pressure` attributes.

use robodraw::job::JobFile;
use robodraw_pattern::PatternFormat;

use super::edit::{PadPattern, PadStroke};

/// Pressure given to points of a file that has none (a mouse's value).
const DEFAULT_PRESSURE: f64 = 0.5;

/// Reads `bytes` (a pattern file called `name`, for its format and for
/// messages) with the job's pattern options.
pub fn import(job: &JobFile, name: &str, bytes: &[u8]) -> Result<PadPattern, String> {
    let ext = name.rsplit('.').next().unwrap_or("");
    let format = PatternFormat::from_extension(ext).ok_or_else(|| {
        format!("error: {name}: not a pattern file; give an .svg, .svgz or .json stroke list")
    })?;
    if format == PatternFormat::Svg
        && let Some(p) = pad_svg(bytes)
    {
        return Ok(p);
    }
    let p = &job.job.pattern;
    let ppi = p.px_per_inch.unwrap_or(96.0);
    let (page, lines) = match format {
        PatternFormat::Svg => {
            let f = robodraw_pattern::svg::flatten(
                bytes,
                p.tolerance_mm * 1e-3,
                p.spacing_mm * 1e-3,
                ppi,
            )
            .map_err(|e| format!("error: {name}: {e}"))?;
            let lines = f
                .polylines
                .into_iter()
                .map(|l| (l.points, l.closed))
                .collect();
            (f.info.size, lines)
        }
        PatternFormat::Json => {
            let j = robodraw_pattern::json::parse(bytes, ppi)
                .map_err(|e| format!("error: {name}: {e}"))?;
            let page = j.size.unwrap_or_else(|| extent(&j.strokes));
            (page, j.strokes)
        }
    };
    Ok(to_page(page, lines))
}

/// Pattern plane (m, y up, origin bottom-left) → page (mm, y down).
fn to_page(page_m: [f64; 2], lines: Vec<(Vec<[f64; 2]>, bool)>) -> PadPattern {
    let h = page_m[1] * 1e3;
    let strokes = lines
        .into_iter()
        .filter(|(pts, _)| !pts.is_empty())
        .map(|(mut pts, closed)| {
            if closed && pts.len() > 1 {
                pts.push(pts[0]);
            }
            let points: Vec<[f64; 2]> = pts
                .iter()
                .map(|p| [um(p[0] * 1e3), um(h - p[1] * 1e3)])
                .collect();
            PadStroke {
                pressure: vec![DEFAULT_PRESSURE; points.len()],
                points,
            }
        })
        .collect();
    PadPattern {
        page_mm: [page_m[0] * 1e3, h],
        strokes,
    }
}

/// Millimetres rounded to 1 µm (what the saved SVG keeps).
fn um(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}

/// The extent of the points from the origin (a JSON list without `size`).
fn extent(lines: &[(Vec<[f64; 2]>, bool)]) -> [f64; 2] {
    let mut e: [f64; 2] = [1e-3, 1e-3];
    for p in lines.iter().flat_map(|(pts, _)| pts) {
        e = [e[0].max(p[0]), e[1].max(p[1])];
    }
    e
}

/// A file the pad wrote (see `edit::pattern_svg`): page size from the
/// viewBox, each `<path>` with `M x y L x y ...` and its pressure list.
/// `None` for any other SVG, which goes through the full reader.
fn pad_svg(bytes: &[u8]) -> Option<PadPattern> {
    let text = std::str::from_utf8(bytes).ok()?;
    if !text.contains("<!-- drawn in robodraw pad -->") {
        return None;
    }
    let doc = roxmltree::Document::parse(text).ok()?;
    let vb: Vec<f64> = doc
        .root_element()
        .attribute("viewBox")?
        .split_whitespace()
        .map(|v| v.parse().ok())
        .collect::<Option<_>>()?;
    let [0.0, 0.0, w, h] = vb[..] else {
        return None;
    };
    let mut strokes = Vec::new();
    for node in doc.descendants().filter(|n| n.has_tag_name("path")) {
        let nums: Vec<f64> = node
            .attribute("d")?
            .split_whitespace()
            .filter(|t| !matches!(*t, "M" | "L" | "Z"))
            .map(|v| v.parse().ok())
            .collect::<Option<_>>()?;
        let points: Vec<[f64; 2]> = nums.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let pressure: Vec<f64> = node
            .attribute("data-robodraw-pressure")?
            .split_whitespace()
            .map(|v| v.parse().ok())
            .collect::<Option<_>>()?;
        if points.is_empty() || pressure.len() != points.len() {
            return None;
        }
        strokes.push(PadStroke { points, pressure });
    }
    Some(PadPattern {
        page_mm: [w, h],
        strokes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pad::edit::pattern_svg;

    #[test]
    fn a_pad_svg_reads_back_exactly() {
        let p = PadPattern {
            page_mm: [120.0, 90.0],
            strokes: vec![
                PadStroke {
                    points: vec![[1.5, 2.0], [3.0, 4.25], [5.0, 6.0]],
                    pressure: vec![0.1, 0.6, 0.9],
                },
                PadStroke {
                    points: vec![[7.0, 8.0]],
                    pressure: vec![0.5],
                },
            ],
        };
        assert_eq!(pad_svg(pattern_svg(&p).as_bytes()), Some(p));
    }

    #[test]
    fn pattern_plane_turns_to_page_millimetres_y_down() {
        let p = to_page([0.1, 0.05], vec![(vec![[0.01, 0.0], [0.02, 0.05]], true)]);
        assert_eq!(p.page_mm, [100.0, 50.0]);
        assert_eq!(
            p.strokes[0].points,
            vec![[10.0, 50.0], [20.0, 0.0], [10.0, 50.0]]
        );
        assert_eq!(p.strokes[0].pressure.len(), 3);
    }
}
