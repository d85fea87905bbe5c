//! The length-scale colouring of the chart pictures and its legend.
//!
//! Per triangle, σ1 ≥ σ2 are the singular values of the Jacobian from the
//! surface to UV ([`singular_values`]). A pattern segment of length ℓ is ℓ·s
//! long in UV (s: the placement's UV scale) and between ℓ·s/σ1 and ℓ·s/σ2
//! on the surface, against the ℓ·s_surface asked for: so the triangle draws
//! lengths between k/σ1 and k/σ2 of what was asked, k = s/s_surface (1 for a
//! chart without a pattern, by the UV area = 3D area contract). The colour
//! is the one of those two that is farther from 1 — the worst direction —
//! on a diverging scale: red where the drawing comes out long, blue where
//! it comes out short, white where it is true. The scale's range is the
//! smallest of ±2, 5, 10, 20, 50 % that holds 99 % of the chart's area, so
//! a nearly true chart is not all white and a distorted one not all red.

use std::fmt::Write;

use robodraw_mesh::Mesh;
use robodraw_mesh::mesh::{cross, norm, sub};

use crate::atlas::ChartUv;
use crate::flatten::metrics::{singular_values, weighted_percentile};
use crate::surface::UvPlacement;

/// Ranges the legend may take, as fractions.
const RANGES: [f64; 5] = [0.02, 0.05, 0.1, 0.2, 0.5];

/// Each triangle's worst length error (`None` without area) and the range
/// of the colour scale.
pub(super) struct LengthScale {
    pub error: Vec<Option<f64>>,
    pub range: f64,
}

/// The worst-direction length error of every triangle of `chart` under
/// `placement` (see the module docs).
pub(super) fn length_scale(mesh: &Mesh, chart: &ChartUv, placement: &UvPlacement) -> LengthScale {
    let k = if placement.surface_scale > 0.0 {
        placement.scale / placement.surface_scale
    } else {
        1.0
    };
    let mut weighted = Vec::with_capacity(chart.triangles.len());
    let error: Vec<Option<f64>> = chart
        .triangles
        .iter()
        .map(|t| {
            let p = t.map(|v| mesh.positions[chart.vertices[v as usize] as usize]);
            let uv = t.map(|v| chart.uv[v as usize]);
            let (s1, s2, _) = singular_values(p, uv)?;
            if s2 <= 0.0 {
                return None;
            }
            let (short, long) = (k / s1 - 1.0, k / s2 - 1.0);
            let e = if (1.0 + short).ln().abs() > (1.0 + long).ln().abs() {
                short
            } else {
                long
            };
            let area = norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
            weighted.push((e.abs(), area));
            Some(e)
        })
        .collect();
    let p99 = weighted_percentile(&mut weighted, 0.99);
    let range = RANGES
        .iter()
        .copied()
        .find(|&r| p99 <= r)
        .unwrap_or(RANGES[RANGES.len() - 1]);
    LengthScale { error, range }
}

/// sRGB of a length error on the scale of `range` (grey without one).
pub(super) fn colour(error: Option<f64>, range: f64) -> [u8; 3] {
    const WHITE: [f64; 3] = [247.0, 247.0, 247.0];
    const RED: [f64; 3] = [215.0, 48.0, 39.0];
    const BLUE: [f64; 3] = [69.0, 117.0, 180.0];
    let Some(e) = error else {
        return [160, 160, 160];
    };
    let t = (e.abs() / range).min(1.0);
    let end = if e > 0.0 { RED } else { BLUE };
    [0, 1, 2].map(|i| (WHITE[i] + t * (end[i] - WHITE[i])).round() as u8)
}

/// Hex colour for SVG.
pub(super) fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The legend's three labels: −range, 0, +range in percent.
fn labels(range: f64) -> [String; 3] {
    let r = (range * 100.0).round() as u32;
    [format!("-{r}%"), "0".to_string(), format!("+{r}%")]
}

/// SVG legend: a colour bar from −range to +range at (x, y), `w` wide, and
/// its caption; `fs` is the font size (all in SVG user units).
pub(super) fn svg_legend(s: &mut String, x: f64, y: f64, w: f64, fs: f64, range: f64) {
    let _ = writeln!(
        s,
        r##"<defs><linearGradient id="length-scale"><stop offset="0" stop-color="{}"/><stop offset="0.5" stop-color="{}"/><stop offset="1" stop-color="{}"/></linearGradient></defs>"##,
        hex(colour(Some(-range), range)),
        hex(colour(Some(0.0), range)),
        hex(colour(Some(range), range)),
    );
    let bar = 0.8 * fs;
    let _ = writeln!(
        s,
        r##"<rect x="{x:.3}" y="{y:.3}" width="{w:.3}" height="{bar:.3}" fill="url(#length-scale)" stroke="#888888" stroke-width="{:.3}"/>"##,
        0.05 * fs
    );
    let [lo, mid, hi] = labels(range);
    let ty = y + bar + fs;
    for (text, at, anchor) in [
        (lo, x, "start"),
        (mid, x + 0.5 * w, "middle"),
        (hi, x + w, "end"),
    ] {
        let _ = writeln!(
            s,
            r#"<text x="{at:.3}" y="{ty:.3}" font-family="sans-serif" font-size="{fs:.3}" text-anchor="{anchor}">{text}</text>"#
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.3}" y="{:.3}" font-family="sans-serif" font-size="{fs:.3}" text-anchor="middle">length on the surface against the drawing, worst direction per triangle (blue: short, red: long)</text>"#,
        x + 0.5 * w,
        ty + 1.3 * fs
    );
}

/// 3×5 glyphs of the legend's characters, rows top to bottom, bit 2 left.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '+' => [0, 2, 7, 2, 0],
        '-' => [0, 0, 7, 0, 0],
        '%' => [5, 1, 2, 4, 5],
        _ => [0; 5],
    }
}

/// PNG legend: a colour bar in the band from row `y` down, `w` pixels wide
/// at column `x`, with the three labels drawn in a pixel font (tiny-skia
/// has no text) of `cell` pixels per font pixel.
pub(super) fn png_legend(
    pixmap: &mut tiny_skia::Pixmap,
    x: f32,
    y: f32,
    w: f32,
    cell: f32,
    range: f64,
) {
    use tiny_skia::{Paint, Rect, Transform};
    let mut paint = Paint::default();
    let bar = 4.0 * cell;
    let steps = 64;
    for i in 0..steps {
        let e = range * (2.0 * (i as f64 + 0.5) / steps as f64 - 1.0);
        let [r, g, b] = colour(Some(e), range);
        paint.set_color_rgba8(r, g, b, 0xff);
        let x0 = x + w * i as f32 / steps as f32;
        if let Some(rect) = Rect::from_xywh(x0, y, w / steps as f32 + 0.5, bar) {
            pixmap.fill_rect(rect, &paint, Transform::identity(), None);
        }
    }
    paint.set_color_rgba8(0x20, 0x20, 0x20, 0xff);
    let [lo, mid, hi] = labels(range);
    let width = |t: &str| t.chars().count() as f32 * 4.0 * cell - cell;
    let ty = y + bar + cell;
    for (text, at) in [
        (lo.as_str(), x),
        (mid.as_str(), x + 0.5 * (w - width(&mid))),
        (hi.as_str(), x + w - width(&hi)),
    ] {
        for (i, c) in text.chars().enumerate() {
            let gx = at + i as f32 * 4.0 * cell;
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        let r = Rect::from_xywh(
                            gx + col as f32 * cell,
                            ty + row as f32 * cell,
                            cell,
                            cell,
                        );
                        if let Some(r) = r {
                            pixmap.fill_rect(r, &paint, Transform::identity(), None);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_run_blue_white_red() {
        assert_eq!(colour(Some(0.0), 0.1), [247, 247, 247]);
        assert_eq!(colour(Some(0.1), 0.1), [215, 48, 39]);
        assert_eq!(colour(Some(-0.5), 0.1), [69, 117, 180]);
        assert_eq!(colour(None, 0.1), [160, 160, 160]);
        let half = colour(Some(0.05), 0.1);
        assert!(half[0] > half[2] && half[1] < 247);
    }

    #[test]
    fn labels_name_the_range() {
        assert_eq!(labels(0.05), ["-5%", "0", "+5%"]);
        assert!("-5%0+".chars().all(|c| glyph(c) != [0; 5]));
    }
}
