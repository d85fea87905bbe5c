//! SVG shapes, curves, arcs, transforms and flattening accuracy.

mod common;
use common::*;
use kurbo::ParamCurve;

const TOL: f64 = 0.05 * MM;
/// usvg stores shapes and transforms in f32: positions agree to ~1e-7
/// relative, 10 nm on a 100 mm page.
const F32: f64 = 1e-8;

fn only(strokes: &robodraw_pattern::Strokes) -> &robodraw_pattern::Stroke {
    assert_eq!(
        strokes.strokes.len(),
        1,
        "{:#?}",
        strokes
            .strokes
            .iter()
            .map(|s| &s.source)
            .collect::<Vec<_>>()
    );
    &strokes.strokes[0]
}

/// Largest distance of a closed polyline from a circle: at vertices, and
/// along each chord where it comes closest to the centre (the sagitta).
fn circle_error(points: &[[f64; 2]], c: [f64; 2], r: f64) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            (dist(a, c) - r).abs().max(r - seg_dist(c, a, b))
        })
        .fold(0.0, f64::max)
}

#[test]
fn line_is_resampled_and_y_is_flipped() {
    let s = svg(&page_mm(
        100.0,
        100.0,
        r#"<line x1="10" y1="10" x2="50" y2="10" stroke="black"/>"#,
    ));
    let line = only(&s);
    assert!(!line.closed);
    assert_eq!(line.points.len(), 41);
    assert!(dist(line.points[0], [10.0 * MM, 90.0 * MM]) < F32);
    assert!(dist(line.points[40], [50.0 * MM, 90.0 * MM]) < F32);
    assert!(line.source.starts_with("line ("), "{}", line.source);
}

#[test]
fn polyline_keeps_its_corner_and_polygon_closes() {
    let s = svg(&page_mm(
        100.0,
        100.0,
        r#"<polyline points="10,20 30,20 30,40" fill="none" stroke="black"/>
           <polygon points="50,50 70,50 60,60" stroke="black"/>"#,
    ));
    let (pl, pg) = (&s.strokes[0], &s.strokes[1]);
    assert_eq!(pl.corners.len(), 1);
    assert!(dist(pl.points[pl.corners[0] as usize], [30.0 * MM, 80.0 * MM]) < F32);
    assert!(pg.closed);
    assert_eq!(pg.points.first(), pg.points.last());
    assert_eq!(
        pg.corners.len(),
        4,
        "three corners, the seam listed twice: {:?}",
        pg.corners
    );
    for c in &pg.corners {
        let p = pg.points[*c as usize];
        let vertices = [[50.0, 50.0], [70.0, 50.0], [60.0, 40.0]];
        assert!(
            vertices
                .iter()
                .any(|v| dist([v[0] * MM, v[1] * MM], p) < F32),
            "{p:?}"
        );
    }
}

#[test]
fn rect_has_four_exact_corners() {
    let s = svg(&page_mm(
        100.0,
        100.0,
        r#"<rect x="10" y="10" width="20" height="10" stroke="black" fill="none"/>"#,
    ));
    let r = only(&s);
    assert!(r.closed);
    assert_eq!(r.points.len(), 61);
    assert_eq!(r.corners.len(), 5);
    for p in &r.points {
        let (x, y) = (p[0] / MM, p[1] / MM);
        let e = F32 / MM;
        let on_edge = (x - 10.0).abs() < e
            || (x - 30.0).abs() < e
            || (y - 80.0).abs() < e
            || (y - 90.0).abs() < e;
        assert!(on_edge, "({x}, {y}) is off the rectangle");
    }
}

/// Samples the exact outline of a rounded rect (SVG coordinates, mm).
fn rounded_rect_outline(x: f64, y: f64, w: f64, h: f64, rx: f64, ry: f64) -> Vec<[f64; 2]> {
    use std::f64::consts::FRAC_PI_2;
    let mut pts = Vec::new();
    let corners = [
        (x + w - rx, y + ry, -FRAC_PI_2),
        (x + w - rx, y + h - ry, 0.0),
        (x + rx, y + h - ry, FRAC_PI_2),
        (x + rx, y + ry, 2.0 * FRAC_PI_2),
    ];
    for (cx, cy, a0) in corners {
        for k in 0..=200 {
            let a = a0 + FRAC_PI_2 * k as f64 / 200.0;
            pts.push([cx + rx * a.cos(), cy + ry * a.sin()]);
        }
    }
    pts
}

fn to_svg_mm(points: &[[f64; 2]], page_h_mm: f64) -> Vec<[f64; 2]> {
    points
        .iter()
        .map(|p| [p[0] / MM, page_h_mm - p[1] / MM])
        .collect()
}

#[test]
fn rounded_rect_is_flattened_within_tolerance() {
    let f = flat(&page_mm(
        300.0,
        300.0,
        r#"<rect x="10" y="10" width="250" height="200" rx="80" ry="50" stroke="black"/>"#,
    ));
    let line = to_svg_mm(&f.polylines[0].points, 300.0);
    let exact = rounded_rect_outline(10.0, 10.0, 250.0, 200.0, 80.0, 50.0);
    let err = hausdorff(&exact, &line, true);
    assert!(err <= 0.05, "deviation {err} mm");
}

#[test]
fn circles_and_ellipses_are_flattened_within_tolerance() {
    // r = 400 mm: usvg's own arc approximation (0.1 user units) would be off
    // by about 0.1 mm here; the exact rebuild keeps 0.05 mm.
    for (r, page) in [(20.0, 100.0), (2.0, 10.0), (400.0, 1000.0)] {
        let c = page / 2.0;
        let f = flat(&page_mm(
            page,
            page,
            &format!(r#"<circle cx="{c}" cy="{c}" r="{r}" fill="red"/>"#),
        ));
        let line = &f.polylines[0];
        assert!(line.closed);
        let err = circle_error(&line.points, [c * MM, c * MM], r * MM);
        assert!(err <= TOL, "r = {r} mm: deviation {} mm", err / MM);
        assert!(
            err > 0.2 * TOL,
            "r = {r} mm: suspiciously fine ({} mm), tolerance unused",
            err / MM
        );
    }
    let f = flat(&page_mm(
        100.0,
        100.0,
        r#"<ellipse cx="50" cy="40" rx="40" ry="15" stroke="black"/>"#,
    ));
    let exact: Vec<[f64; 2]> = (0..2000)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 2000.0;
            [50.0 + 40.0 * a.cos(), 40.0 + 15.0 * a.sin()]
        })
        .collect();
    let err = hausdorff(&exact, &to_svg_mm(&f.polylines[0].points, 100.0), true);
    assert!(err <= 0.05, "ellipse deviation {err} mm");
}

#[test]
fn path_arcs_are_exact_within_tolerance() {
    // Two half circles of r = 300 mm in a mm document, and a rotated
    // elliptical arc.
    let f = flat(&page_mm(
        1000.0,
        1000.0,
        r#"<path d="M 200 500 A 300 300 0 1 1 800 500 A 300 300 0 1 1 200 500 Z" stroke="black"/>"#,
    ));
    let err = circle_error(&f.polylines[0].points, [500.0 * MM, 500.0 * MM], 300.0 * MM);
    assert!(err <= TOL, "deviation {} mm", err / MM);

    let f = flat(&page_mm(
        100.0,
        100.0,
        r#"<path d="M 20 50 a 30 10 30 0 0 50 20" stroke="black" fill="none"/>"#,
    ));
    let arc = kurbo::Arc::from_svg_arc(&kurbo::SvgArc {
        from: kurbo::Point::new(20.0, 50.0),
        to: kurbo::Point::new(70.0, 70.0),
        radii: kurbo::Vec2::new(30.0, 10.0),
        x_rotation: 30f64.to_radians(),
        large_arc: false,
        sweep: false,
    })
    .unwrap();
    let exact: Vec<[f64; 2]> = (0..=2000)
        .map(|k| {
            let a = arc.start_angle + arc.sweep_angle * k as f64 / 2000.0;
            let (s, c) = arc.x_rotation.sin_cos();
            let (x, y) = (arc.radii.x * a.cos(), arc.radii.y * a.sin());
            [arc.center.x + c * x - s * y, arc.center.y + s * x + c * y]
        })
        .collect();
    let err = hausdorff(&exact, &to_svg_mm(&f.polylines[0].points, 100.0), false);
    assert!(err <= 0.05, "elliptical arc deviation {err} mm");
}

#[test]
fn beziers_are_flattened_within_tolerance() {
    let f = flat(&page_mm(
        100.0,
        100.0,
        r#"<path d="M10 80 C 40 -10, 65 110, 95 20 Q 50 50 10 80" stroke="black"/>"#,
    ));
    let cubic = kurbo::CubicBez::new((10.0, 80.0), (40.0, -10.0), (65.0, 110.0), (95.0, 20.0));
    let quad = kurbo::QuadBez::new((95.0, 20.0), (50.0, 50.0), (10.0, 80.0));
    let mut exact: Vec<[f64; 2]> = (0..=4000)
        .map(|k| cubic.eval(k as f64 / 4000.0))
        .map(|p| [p.x, p.y])
        .collect();
    exact.extend(
        (1..=4000)
            .map(|k| quad.eval(k as f64 / 4000.0))
            .map(|p| [p.x, p.y]),
    );
    let line = to_svg_mm(&f.polylines[0].points, 100.0);
    let err = hausdorff(&exact, &line, false);
    assert!(err <= 0.05, "deviation {err} mm");
    // And with a coarser job tolerance the polyline gets coarser, not worse
    // than asked.
    let coarse = robodraw_pattern::svg::flatten(
        page_mm(
            100.0,
            100.0,
            r#"<path d="M10 80 C 40 -10, 65 110, 95 20" stroke="black"/>"#,
        )
        .as_bytes(),
        0.5 * MM,
        1.0,
        96.0,
    )
    .unwrap();
    let line = to_svg_mm(&coarse.polylines[0].points, 100.0);
    let err = hausdorff(&exact[..=4000], &line, false);
    assert!(err <= 0.5 && err > 0.1, "coarse deviation {err} mm");
}

#[test]
fn smoothed_circle_stays_within_tolerance_of_the_exact_circle() {
    // After spline smoothing and resampling at 1 mm the points still lie on
    // the circle (interpolating spline through points within tolerance).
    let s = svg(&page_mm(
        100.0,
        100.0,
        r#"<circle cx="50" cy="50" r="20" stroke="black" fill="none"/>"#,
    ));
    let c = only(&s);
    let worst = c
        .points
        .iter()
        .map(|p| (dist(*p, [50.0 * MM, 50.0 * MM]) - 20.0 * MM).abs())
        .fold(0.0, f64::max);
    assert!(worst <= TOL, "{} mm", worst / MM);
    assert!(c.corners.is_empty());
    let perimeter = std::f64::consts::TAU * 20.0;
    assert_eq!(c.points.len(), perimeter.ceil() as usize + 1);
}

#[test]
fn nested_transforms_rotate_scale_translate_matrix() {
    let s = svg(&page_mm(
        100.0,
        100.0,
        r#"<g transform="translate(50 50)"><g transform="rotate(90)">
             <line x1="0" y1="0" x2="5" y2="0" transform="scale(2)" stroke="black"/></g></g>
           <g transform="matrix(0 1 -1 0 20 10)"><line x1="0" y1="0" x2="10" y2="0" stroke="black"/></g>
           <line x1="0" y1="0" x2="10" y2="0" transform="translate(10 90) skewX(45) rotate(-90)" stroke="black"/>"#,
    ));
    let ends = |i: usize| {
        let p = &s.strokes[i].points;
        [p[0], p[p.len() - 1]].map(|q| [q[0] / MM, q[1] / MM])
    };
    // usvg keeps transforms in f32: about 1e-7 relative.
    let near = |a: [f64; 2], b: [f64; 2]| dist(a, b) < 1e-5;
    // (0,0)→(10,0) scaled, rotated +90° (clockwise on screen): down the page.
    let [a, b] = ends(0);
    assert!(
        near(a, [50.0, 50.0]) && near(b, [50.0, 40.0]),
        "{a:?} {b:?}"
    );
    // matrix(0 1 -1 0 20 10): x' = -y + 20, y' = x + 10.
    let [a, b] = ends(1);
    assert!(
        near(a, [20.0, 90.0]) && near(b, [20.0, 80.0]),
        "{a:?} {b:?}"
    );
    // rotate(-90): (10,0) → (0,-10); skewX(45): x += y → (-10,-10); translate.
    let [a, b] = ends(2);
    assert!(near(a, [10.0, 10.0]) && near(b, [0.0, 20.0]), "{a:?} {b:?}");
}

#[test]
fn use_references_are_drawn_with_their_transform() {
    let s = svg(&page_mm(
        100.0,
        100.0,
        r##"<defs><path id="tick" d="M0 0 L0 10" stroke="black"/></defs>
           <use href="#tick" x="10" y="10"/><use href="#tick" x="30" y="10"/>"##,
    ));
    assert_eq!(s.strokes.len(), 2, "the path in <defs> itself is not drawn");
    assert!(dist(s.strokes[1].points[0], [30.0 * MM, 90.0 * MM]) < F32);
    assert!(
        s.strokes[0].source.starts_with("use (2:12)"),
        "{}",
        s.strokes[0].source
    );
}

#[test]
fn what_is_drawn_and_what_is_not() {
    let s = svg(&page_mm(
        100.0,
        100.0,
        r#"<rect id="filled" x="1" y="1" width="5" height="5" fill="blue"/>
           <rect id="stroked" x="10" y="1" width="5" height="5" fill="none" stroke="black"/>
           <rect id="invisible" x="20" y="1" width="5" height="5" fill="none" stroke="none"/>
           <rect id="hidden" x="30" y="1" width="5" height="5" visibility="hidden"/>
           <rect id="gone" x="40" y="1" width="5" height="5" style="display:none"/>
           <g display="none"><rect id="gone-too" x="50" y="1" width="5" height="5"/></g>
           <image x="0" y="50" width="10" height="10" href="data:image/png;base64,AAAA"/>"#,
    ));
    let ids: Vec<&str> = s
        .strokes
        .iter()
        .map(|s| s.source.split(' ').next().unwrap())
        .collect();
    assert_eq!(ids, ["rect#filled", "rect#stroked"]);
    assert_eq!(s.info.warnings.len(), 1);
    assert!(
        s.info.warnings[0].starts_with("<image> at 7:12: raster image not drawn"),
        "{:?}",
        s.info.warnings
    );
}

/// 1-based column of `needle` in a one-line text.
fn column(text: &str, needle: &str) -> usize {
    text.find(needle).unwrap() + 1
}

#[test]
fn subpaths_are_strokes_in_document_order() {
    let text = page_mm(
        100.0,
        100.0,
        r#"<path id="two" d="M10 10 H 20 M 30 30 V 40" stroke="black"/><line x1="0" y1="0" x2="1" y2="1" stroke="black"/>"#,
    );
    let s = svg(&text);
    let sources: Vec<&str> = s.strokes.iter().map(|s| s.source.as_str()).collect();
    let (p, l) = (column(&text, "<path"), column(&text, "<line"));
    assert_eq!(
        sources,
        [
            format!("path#two (1:{p}) subpath 1"),
            format!("path#two (1:{p}) subpath 2"),
            format!("line (1:{l})")
        ]
    );
}

#[test]
fn zero_length_subpaths_are_dots() {
    let s = svg(&page_mm(
        20.0,
        20.0,
        r#"<path d="M 5 5 L 5 5" stroke="black" stroke-linecap="round"/>
           <path d="M 10 5 l 0 0" stroke="black" stroke-linecap="round"/>
           <line x1="15" y1="5" x2="15" y2="5" stroke="black" stroke-linecap="round"/>"#,
    ));
    assert_eq!(s.strokes.len(), 3);
    for (stroke, x) in s.strokes.iter().zip([5.0, 10.0, 15.0]) {
        assert_eq!(stroke.points.len(), 1, "{}", stroke.source);
        assert!(dist(stroke.points[0], [x * MM, 15.0 * MM]) < F32);
    }
}

#[test]
fn css_styles_and_inheritance_are_resolved() {
    let text = page_mm(
        100.0,
        100.0,
        r#"<style>.ghost { display: none } .outline { fill: none; stroke: black }</style>
           <g class="outline"><circle class="ghost" cx="10" cy="10" r="5"/><circle cx="30" cy="10" r="5"/></g>"#,
    );
    let s = svg(&text);
    assert_eq!(s.strokes.len(), 1);
    let second = r#"<circle cx="30""#;
    let col = text.lines().nth(1).unwrap().find(second).unwrap() + 1;
    assert_eq!(s.strokes[0].source, format!("circle (2:{col})"));
}
