//! Helpers shared by the integration tests.
#![allow(dead_code)]

use robodraw_pattern::{PatternFormat, PatternOptions, Strokes, load};

pub const MM: f64 = 1e-3;

/// Loads an SVG string with default options.
pub fn svg(text: &str) -> Strokes {
    load(
        text.as_bytes(),
        PatternFormat::Svg,
        &PatternOptions::default(),
    )
    .unwrap()
}

/// Flattens an SVG string without smoothing (default tolerance, 96 px/in),
/// chords limited only by the tolerance (a 1 m step limit never binds).
pub fn flat(text: &str) -> robodraw_pattern::svg::Flattened {
    robodraw_pattern::svg::flatten(
        text.as_bytes(),
        PatternOptions::default().tolerance,
        1.0,
        96.0,
    )
    .unwrap()
}

/// A page of `w` x `h` mm with viewBox in mm around `body`.
pub fn page_mm(w: f64, h: f64, body: &str) -> String {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}mm" height="{h}mm" viewBox="0 0 {w} {h}">{body}</svg>"#
    )
}

pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Distance from `p` to segment `ab`.
pub fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * dx, a[1] + t * dy])
}

/// Largest distance from any of `curve` to the polyline `line` (closed adds
/// the closing segment) and from any vertex of `line` to the sampled curve.
pub fn hausdorff(curve: &[[f64; 2]], line: &[[f64; 2]], closed: bool) -> f64 {
    let mut segs: Vec<([f64; 2], [f64; 2])> = line.windows(2).map(|w| (w[0], w[1])).collect();
    if closed {
        segs.push((line[line.len() - 1], line[0]));
    }
    let to_line = |p: [f64; 2]| {
        segs.iter()
            .map(|(a, b)| seg_dist(p, *a, *b))
            .fold(f64::MAX, f64::min)
    };
    let mut csegs: Vec<([f64; 2], [f64; 2])> = curve.windows(2).map(|w| (w[0], w[1])).collect();
    if closed {
        csegs.push((curve[curve.len() - 1], curve[0]));
    }
    let to_curve = |p: [f64; 2]| {
        csegs
            .iter()
            .map(|(a, b)| seg_dist(p, *a, *b))
            .fold(f64::MAX, f64::min)
    };
    let a = curve.iter().map(|&p| to_line(p)).fold(0.0, f64::max);
    let b = line.iter().map(|&p| to_curve(p)).fold(0.0, f64::max);
    a.max(b)
}

/// Steps between consecutive points.
pub fn steps(points: &[[f64; 2]]) -> Vec<f64> {
    points.windows(2).map(|w| dist(w[0], w[1])).collect()
}
