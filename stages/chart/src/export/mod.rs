//! Exports for people and other tools: a flattened chart as OBJ with `vt`
//! (Blender, MeshLab and libigl open it), the chart's UV triangles with the
//! placed pattern as SVG and PNG, and the surface strokes as OBJ polylines.
//!
//! The chart pictures mark the margin the placement kept from the chart's
//! boundary (`margin`): the boundary inset by it, dashed orange.
//!
//! Units: OBJ `v` in metres (the mesh's frame); `vt` is the chart's UV in
//! metres, unnormalised, so distances measured in a UV editor are surface
//! distances. SVG and PNG show the chart with +v up, in millimetres (SVG
//! user units = mm), each triangle coloured by the length error it gives
//! the drawing (module `scale`), with a legend below.

mod scale;

mod margin;

use std::fmt::Write;

use robodraw_mesh::Mesh;

use crate::atlas::ChartUv;
use crate::surface::{SurfaceStrokes, UvPlacement};
use scale::{colour, hex, length_scale};

/// The chart as an OBJ: its vertices (`v`), their UV (`vt`, metres) and its
/// triangles as `f v/vt` (one local vertex = one `v` and one `vt`).
pub fn chart_obj(mesh: &Mesh, chart: &ChartUv) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# robodraw chart {} (segment chart {}), vt in metres",
        chart.id, chart.source_chart
    );
    let _ = writeln!(s, "o chart_{}", chart.id);
    for &v in &chart.vertices {
        let p = mesh.positions[v as usize];
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    for t in &chart.uv {
        let _ = writeln!(s, "vt {} {}", t[0], t[1]);
    }
    for t in &chart.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        let _ = writeln!(s, "f {a}/{a} {b}/{b} {c}/{c}");
    }
    s
}

/// The surface strokes as OBJ polylines (`v` in metres, one `l` per stroke).
pub fn strokes_obj(strokes: &SurfaceStrokes) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# robodraw surface strokes on chart {}", strokes.chart);
    let mut next = 1usize;
    for (i, st) in strokes.strokes.iter().enumerate() {
        let _ = writeln!(s, "o stroke_{i}_pattern_{}", st.pattern_stroke);
        for p in &st.points {
            let _ = writeln!(s, "v {} {} {}", p.position[0], p.position[1], p.position[2]);
        }
        let _ = write!(s, "l");
        for k in 0..st.points.len() {
            let _ = write!(s, " {}", next + k);
        }
        let _ = writeln!(s);
        next += st.points.len();
    }
    s
}

/// The chart's UV as a picture shows it: turned (and unmirrored) so that
/// the placed pattern reads upright when there are strokes, else as LSCM
/// left it.
fn view_uv(chart: &ChartUv, strokes: Option<&SurfaceStrokes>) -> (Vec<[f64; 2]>, UvPlacement) {
    let placement = strokes.map_or(UvPlacement::IDENTITY, |s| s.placement);
    let uv = chart.uv.iter().map(|&p| placement.upright(p)).collect();
    (uv, placement)
}

/// Bounding box of `uv` with a 2 % margin: (min, size), metres.
fn frame(uv: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in uv {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let margin = 0.02 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    (
        [lo[0] - margin, lo[1] - margin],
        [hi[0] - lo[0] + 2.0 * margin, hi[1] - lo[1] + 2.0 * margin],
    )
}

/// The chart's UV triangles, coloured by their length error
/// (module `scale`), with the placed strokes (black) and the colour legend
/// below, as SVG in millimetres with +v up; with strokes, turned so that
/// the pattern's +y is up (see [`UvPlacement::upright`]).
pub fn chart_svg(mesh: &Mesh, chart: &ChartUv, strokes: Option<&SurfaceStrokes>) -> String {
    let (uv, placement) = view_uv(chart, strokes);
    let scale = length_scale(mesh, chart, &placement);
    let (lo, size) = frame(&uv);
    let (w, h) = (size[0] * 1e3, size[1] * 1e3);
    let fs = 0.03 * w.max(h);
    let band = 4.0 * fs;
    let x = |u: f64| (u - lo[0]) * 1e3;
    let y = |v: f64| h - (v - lo[1]) * 1e3;
    let line = 0.002 * w.max(h);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3}mm" height="{:.3}mm" viewBox="0 0 {w:.3} {:.3}">"#,
        h + band,
        h + band
    );
    let _ = writeln!(
        s,
        r#"<title>robodraw chart {} (segment chart {}, {})</title>"#,
        chart.id,
        chart.source_chart,
        chart.method.name()
    );
    // One path per colour keeps the file small (colours are quantised to bytes).
    let mut by_colour: std::collections::BTreeMap<[u8; 3], String> = Default::default();
    for (t, e) in chart.triangles.iter().zip(&scale.error) {
        let [a, b, c] = t.map(|i| uv[i as usize]);
        let d = by_colour.entry(colour(*e, scale.range)).or_default();
        let _ = write!(
            d,
            "M{:.4} {:.4}L{:.4} {:.4}L{:.4} {:.4}Z",
            x(a[0]),
            y(a[1]),
            x(b[0]),
            y(b[1]),
            x(c[0]),
            y(c[1])
        );
    }
    for (c, d) in &by_colour {
        let _ = writeln!(
            s,
            r##"<path fill="{}" stroke="#aaaaaa" stroke-width="{:.4}" stroke-linejoin="round" d="{d}"/>"##,
            hex(*c),
            line * 0.25
        );
    }
    let inset = margin::inset_boundary(chart, strokes);
    if !inset.is_empty() {
        let _ = write!(
            s,
            r##"<path fill="none" stroke="#e07b00" stroke-width="{:.4}" stroke-dasharray="{:.4}" d=""##,
            line,
            line * 4.0
        );
        for [a, b] in &inset {
            let (a, b) = (placement.upright(*a), placement.upright(*b));
            let _ = write!(
                s,
                "M{:.4} {:.4}L{:.4} {:.4}",
                x(a[0]),
                y(a[1]),
                x(b[0]),
                y(b[1])
            );
        }
        let _ = writeln!(s, r#""><title>margin</title></path>"#);
    }
    for st in strokes.map(|s| s.strokes.as_slice()).unwrap_or(&[]) {
        let pts: Vec<String> = st
            .points
            .iter()
            .map(|p| placement.upright(p.uv))
            .map(|p| format!("{:.4},{:.4}", x(p[0]), y(p[1])))
            .collect();
        let _ = writeln!(
            s,
            r##"<polyline fill="none" stroke="#202020" stroke-width="{:.4}" stroke-linecap="round" stroke-linejoin="round" points="{}"/>"##,
            line * 2.0,
            pts.join(" ")
        );
    }
    scale::svg_legend(&mut s, 0.1 * w, h + 0.5 * fs, 0.8 * w, fs, scale.range);
    s.push_str("</svg>\n");
    s
}

/// The same picture as [`chart_svg`] as a PNG whose longer side is `px`
/// pixels (at least 16).
pub fn chart_png(
    mesh: &Mesh,
    chart: &ChartUv,
    strokes: Option<&SurfaceStrokes>,
    px: u32,
) -> Vec<u8> {
    use tiny_skia::{
        Color, FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform,
    };
    let (uv, placement) = view_uv(chart, strokes);
    let scale = length_scale(mesh, chart, &placement);
    let (lo, size) = frame(&uv);
    let px = px.max(16);
    let k = px as f64 / size[0].max(size[1]);
    let (w, h) = (
        ((size[0] * k).ceil() as u32).max(1),
        ((size[1] * k).ceil() as u32).max(1),
    );
    let cell = (px as f32 / 200.0).max(1.0).round();
    let band = (12.0 * cell) as u32;
    let mut pixmap = Pixmap::new(w, h + band).expect("non-zero size");
    pixmap.fill(Color::WHITE);
    let to = |p: [f64; 2]| {
        (
            ((p[0] - lo[0]) * k) as f32,
            (h as f64 - (p[1] - lo[1]) * k) as f32,
        )
    };
    let mut paint = Paint {
        anti_alias: true,
        ..Paint::default()
    };
    let edge = Stroke {
        width: 0.5,
        ..Stroke::default()
    };
    let mut edges = PathBuilder::new();
    for (t, e) in chart.triangles.iter().zip(&scale.error) {
        let [a, b, c] = t.map(|i| to(uv[i as usize]));
        let mut tri = PathBuilder::new();
        for pb in [&mut tri, &mut edges] {
            pb.move_to(a.0, a.1);
            pb.line_to(b.0, b.1);
            pb.line_to(c.0, c.1);
            pb.close();
        }
        let [r, g, bl] = colour(*e, scale.range);
        paint.set_color_rgba8(r, g, bl, 0xff);
        if let Some(path) = tri.finish() {
            pixmap.fill_path(
                &path,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
            // The fill's own edge, so that anti-aliasing leaves no seams.
            pixmap.stroke_path(&path, &paint, &edge, Transform::identity(), None);
        }
    }
    if let Some(path) = edges.finish() {
        paint.set_color_rgba8(0xaa, 0xaa, 0xaa, 0x60);
        pixmap.stroke_path(&path, &paint, &edge, Transform::identity(), None);
    }
    let inset = margin::inset_boundary(chart, strokes);
    if !inset.is_empty() {
        let mut pb = PathBuilder::new();
        for [a, b] in &inset {
            let (a, b) = (to(placement.upright(*a)), to(placement.upright(*b)));
            pb.move_to(a.0, a.1);
            pb.line_to(b.0, b.1);
        }
        if let Some(path) = pb.finish() {
            paint.set_color_rgba8(0xe0, 0x7b, 0x00, 0xff);
            let dashed = Stroke {
                width: (px as f32 / 600.0).max(1.0),
                ..Stroke::default()
            };
            pixmap.stroke_path(&path, &paint, &dashed, Transform::identity(), None);
        }
    }
    let pen = Stroke {
        width: (px as f32 / 300.0).max(1.5),
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    };
    paint.set_color_rgba8(0x20, 0x20, 0x20, 0xff);
    for st in strokes.map(|s| s.strokes.as_slice()).unwrap_or(&[]) {
        let mut pb = PathBuilder::new();
        for (i, p) in st.points.iter().enumerate() {
            let (u, v) = to(placement.upright(p.uv));
            if i == 0 {
                pb.move_to(u, v)
            } else {
                pb.line_to(u, v)
            }
        }
        if st.points.len() == 1 {
            let (u, v) = to(placement.upright(st.points[0].uv));
            pb.line_to(u + 0.01, v);
        }
        if let Some(path) = pb.finish() {
            pixmap.stroke_path(&path, &paint, &pen, Transform::identity(), None);
        }
    }
    let wf = w as f32;
    scale::png_legend(
        &mut pixmap,
        0.1 * wf,
        h as f32 + cell,
        0.8 * wf,
        cell,
        scale.range,
    );
    pixmap
        .encode_png()
        .expect("PNG encoding of an in-memory pixmap")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atlas::ChartMetrics;
    use crate::surface::{SurfacePoint, SurfaceStroke};

    fn square() -> (Mesh, ChartUv, SurfaceStrokes) {
        let mesh = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [0.1, 0.0, 0.0],
                [0.1, 0.1, 0.0],
                [0.0, 0.1, 0.0],
            ],
            faces: vec![[0, 1, 2], [0, 2, 3]],
        };
        let chart = ChartUv {
            id: 0,
            source_chart: 0,
            faces: vec![0, 1],
            vertices: vec![0, 1, 2, 3],
            triangles: mesh.faces.clone(),
            uv: vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]],
            pins: [0, 2],
            metrics: ChartMetrics::default(),
            method: crate::atlas::FlattenMethod::Lscm,
            alternative: None,
            arap: Default::default(),
        };
        let pt = |x: f64, y: f64| SurfacePoint {
            position: [x, y, 0.0],
            normal: [0.0, 0.0, 1.0],
            face: 0,
            bary: [1.0, 0.0, 0.0],
            uv: [x, y],
        };
        let strokes = SurfaceStrokes {
            chart: 0,
            placement: UvPlacement::IDENTITY,
            strokes: vec![SurfaceStroke {
                pattern_stroke: 0,
                points: vec![pt(0.02, 0.02), pt(0.08, 0.05)],
                length_ratio: 1.0,
                max_corner_angle_error_deg: 0.0,
            }],
            fit: crate::surface::FitReport::AS_GIVEN,
            method: crate::atlas::FlattenMethod::Lscm,
            distortion: Vec::new(),
            corner_angle_error_p99: Default::default(),
        };
        (mesh, chart, strokes)
    }

    #[test]
    fn chart_obj_has_v_vt_and_faces() {
        let (mesh, chart, _) = square();
        let obj = chart_obj(&mesh, &chart);
        assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 4);
        assert_eq!(obj.lines().filter(|l| l.starts_with("vt ")).count(), 4);
        assert!(obj.contains("f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"), "{obj}");
    }

    #[test]
    fn strokes_obj_is_a_polyline_per_stroke() {
        let (_, _, strokes) = square();
        let obj = strokes_obj(&strokes);
        assert!(obj.contains("l 1 2\n"), "{obj}");
    }

    #[test]
    fn svg_and_png_show_the_chart_and_strokes() {
        let (mesh, chart, strokes) = square();
        let svg = chart_svg(&mesh, &chart, Some(&strokes));
        assert!(
            svg.starts_with("<svg")
                && svg.contains("<polyline")
                && svg.trim_end().ends_with("</svg>")
        );
        assert!(
            svg.contains("length-scale") && svg.contains("+2%"),
            "the legend"
        );
        let png = chart_png(&mesh, &chart, Some(&strokes), 200);
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let plain = chart_png(&mesh, &chart, None, 200);
        assert_ne!(png, plain, "the stroke is drawn");
        assert!(!svg.contains("<title>margin</title>"), "no margin was kept");
    }

    #[test]
    fn the_margin_is_drawn_inside_the_chart() {
        let (mesh, chart, mut strokes) = square();
        strokes.fit.margin = 0.01;
        let svg = chart_svg(&mesh, &chart, Some(&strokes));
        assert!(svg.contains("<title>margin</title>"), "{svg}");
        let png = chart_png(&mesh, &chart, Some(&strokes), 200);
        strokes.fit.margin = 0.0;
        assert_ne!(
            png,
            chart_png(&mesh, &chart, Some(&strokes), 200),
            "the margin is drawn"
        );
    }
}
