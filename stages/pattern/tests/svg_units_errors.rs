//! Physical size rules and SVG error messages.

mod common;
use common::*;
use robodraw_pattern::{PatternError, PatternFormat, PatternOptions, load};

fn load_svg(text: &str, opts: &PatternOptions) -> Result<robodraw_pattern::Strokes, PatternError> {
    load(text.as_bytes(), PatternFormat::Svg, opts)
}

/// A horizontal line across the user-unit range `0..len` at y = 0, in a root
/// with the given attributes. Returns (line length m, page size m, rule, px/in).
fn measure(
    root_attrs: &str,
    len: f64,
    opts: &PatternOptions,
) -> (f64, [f64; 2], String, Option<f64>) {
    let text = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" {root_attrs}><line x1="0" y1="0" x2="{len}" y2="0" stroke="black"/></svg>"#
    );
    let s = load_svg(&text, opts).unwrap();
    let p = &s.strokes[0].points;
    (
        dist(p[0], p[p.len() - 1]),
        s.info.size,
        s.info.size_rule.clone(),
        s.info.px_per_inch,
    )
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn millimetre_page_with_view_box() {
    let (len, size, rule, ppi) = measure(
        r#"width="60mm" height="40mm" viewBox="0 0 60 40""#,
        60.0,
        &Default::default(),
    );
    assert!(
        close(len, 0.060) && close(size[0], 0.060) && close(size[1], 0.040),
        "{len} {size:?}"
    );
    assert_eq!(ppi, None, "px do not matter here");
    assert!(
        rule.starts_with("width/height: 60 mm x 40 mm; viewBox 0 0 60 40"),
        "{rule}"
    );
}

#[test]
fn inch_page_scales_the_view_box() {
    let (len, size, ..) = measure(
        r#"width="2in" height="1in" viewBox="0 0 200 100""#,
        100.0,
        &Default::default(),
    );
    assert!(
        close(len, 0.0254) && close(size[0], 0.0508),
        "{len} {size:?}"
    );
}

#[test]
fn px_and_unitless_are_96_per_inch_unless_overridden() {
    for attrs in [r#"width="96px" height="48px""#, r#"width="96" height="48""#] {
        let (len, size, rule, ppi) = measure(attrs, 96.0, &Default::default());
        assert!(
            close(len, 0.0254) && close(size[1], 0.0127),
            "{attrs}: {len}"
        );
        assert_eq!(ppi, Some(96.0));
        assert!(rule.contains("px or unitless at 96 px/in"), "{rule}");
    }
    let opts = PatternOptions {
        px_per_inch: Some(72.0),
        ..Default::default()
    };
    let (len, _, rule, ppi) = measure(r#"width="72" height="72""#, 72.0, &opts);
    assert!(close(len, 0.0254), "{len}");
    assert_eq!(ppi, Some(72.0));
    assert!(rule.contains("72 px/in"), "{rule}");
    // mm inside the content stay millimetres whatever the px rate.
    let text = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100"><line x1="0" y1="0" x2="10mm" y2="0" stroke="black"/></svg>"#;
    let s = load_svg(text, &opts).unwrap();
    let p = &s.strokes[0].points;
    assert!((dist(p[0], p[p.len() - 1]) - 0.010).abs() < 1e-8);
}

#[test]
fn view_box_only_and_percent_use_the_view_box_at_96() {
    for attrs in [
        r#"viewBox="0 0 96 48""#,
        r#"width="100%" height="100%" viewBox="0 0 96 48""#,
        r#"width="50%" height="50%" viewBox="0 0 96 48""#,
    ] {
        let (len, size, rule, ppi) = measure(attrs, 96.0, &Default::default());
        assert!(
            close(len, 0.0254) && close(size[0], 0.0254) && close(size[1], 0.0127),
            "{attrs}: {len} {size:?}"
        );
        assert!(rule.contains("viewBox size at 96 px/in"), "{rule}");
        assert_eq!(ppi, Some(96.0));
    }
}

#[test]
fn one_missing_dimension_follows_the_view_box_aspect() {
    let (len, size, rule, _) = measure(
        r#"width="100mm" viewBox="0 0 200 100""#,
        200.0,
        &Default::default(),
    );
    assert!(close(len, 0.1) && close(size[1], 0.05), "{len} {size:?}");
    assert!(rule.contains("height from the viewBox aspect"), "{rule}");
}

#[test]
fn no_size_at_all_reads_user_units_as_px() {
    let (len, size, rule, ppi) = measure("", 96.0, &Default::default());
    assert!(
        close(len, 0.0254) && close(size[0], 0.0254),
        "{len} {size:?}"
    );
    assert!(
        rule.contains("no viewBox") && rule.contains("drawing extent"),
        "{rule}"
    );
    assert_eq!(ppi, Some(96.0));
}

#[test]
fn mismatched_aspect_is_letterboxed_like_a_viewer() {
    // viewBox 100x100 in a 200x100 mm page: xMidYMid meet scales by 1 mm per
    // unit and centres (50 mm offset).
    let text = r#"<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="100mm" viewBox="0 0 100 100"><line x1="0" y1="50" x2="100" y2="50" stroke="black"/></svg>"#;
    let s = load_svg(text, &Default::default()).unwrap();
    let p = &s.strokes[0].points;
    assert!(
        dist(p[0], [0.050, 0.050]) < 1e-8 && dist(p[p.len() - 1], [0.150, 0.050]) < 1e-8,
        "{:?}",
        [p[0], p[p.len() - 1]]
    );
}

fn element_error(text: &str) -> (String, String) {
    match load_svg(text, &Default::default()).unwrap_err() {
        e @ PatternError::Element { .. } => {
            let PatternError::Element { ref element, .. } = e else {
                unreachable!()
            };
            (element.to_string(), e.to_string())
        }
        other => panic!("expected an element error, got {other:?}"),
    }
}

#[test]
fn no_drawable_element_says_what_was_found() {
    let cases = [
        (
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm"/>"#,
            "the document has no shapes",
        ),
        (
            r#"<svg xmlns="http://www.w3.org/2000/svg"><text x="1" y="1">hi</text><text>there</text></svg>"#,
            "found only 2 <text> elements (convert text to paths",
        ),
        (
            r#"<svg xmlns="http://www.w3.org/2000/svg"><image width="1" height="1" href="a.png"/></svg>"#,
            "1 <image> element (raster images cannot be plotted)",
        ),
        (
            r#"<svg xmlns="http://www.w3.org/2000/svg"><rect width="5" height="5" fill="none"/></svg>"#,
            "1 shape hidden or with neither fill nor stroke",
        ),
        (
            r#"<svg xmlns="http://www.w3.org/2000/svg"><defs><circle id="c" r="4"/></defs></svg>"#,
            "1 shape only inside <defs>",
        ),
        // Issue 9: usvg drops empty shapes silently; the message names them.
        (
            "<svg xmlns=\"http://www.w3.org/2000/svg\">\n  <rect id=\"r\" x=\"1\" width=\"0\" height=\"4\" stroke=\"black\"/></svg>",
            "found only shapes that draw nothing: <rect id=\"r\"> at 2:3 (its width or height is zero or missing)",
        ),
        (
            r#"<svg xmlns="http://www.w3.org/2000/svg"><circle cx="1" cy="1" stroke="black"/></svg>"#,
            "(its radius `r` is zero or missing)",
        ),
    ];
    for (text, expected) in cases {
        match load_svg(text, &Default::default()) {
            Err(e @ PatternError::NoDrawable { .. }) => {
                let msg = e.to_string();
                assert!(
                    msg.starts_with("the SVG has no drawable element: "),
                    "{msg}"
                );
                assert!(msg.contains(expected), "{msg}\n  expected: {expected}");
            }
            other => panic!("{text}: expected NoDrawable, got {other:?}"),
        }
    }
}

#[test]
fn malformed_xml_gives_line_and_column() {
    let text =
        "<svg xmlns=\"http://www.w3.org/2000/svg\">\n  <path d=\"M0 0 L1 1\"\n  <line/>\n</svg>";
    match load_svg(text, &Default::default()).unwrap_err() {
        PatternError::Xml {
            line,
            column,
            message,
        } => {
            assert_eq!((line, column), (3, 3), "{message}");
        }
        other => panic!("{other:?}"),
    }
    let e = load_svg("<svg><g></svg>", &Default::default()).unwrap_err();
    assert!(e.to_string().starts_with("1:"), "{e}");
}

#[test]
fn text_next_to_drawable_shapes_is_an_error_naming_it() {
    let text = "<svg xmlns=\"http://www.w3.org/2000/svg\">\n  <line x2=\"5\" stroke=\"black\"/>\n  <text id=\"title\" x=\"1\">robodraw</text>\n</svg>";
    let (element, msg) = element_error(text);
    assert_eq!(element, "<text id=\"title\"> at 3:3");
    assert!(
        msg.contains("is not supported") && msg.contains("Object to Path"),
        "{msg}"
    );
    // Hidden text is fine.
    let hidden = text.replace("<text id", "<text display=\"none\" id");
    assert!(load_svg(&hidden, &Default::default()).is_ok());
}

#[test]
fn bad_path_data_points_into_the_attribute() {
    let text = "<svg xmlns=\"http://www.w3.org/2000/svg\">\n  <path id=\"p\" stroke=\"black\"\n        d=\"M 0 0 L 10 x\"/>\n</svg>";
    let (element, msg) = element_error(text);
    assert_eq!(element, "<path id=\"p\"> at 2:3");
    assert!(
        msg.contains("bad path data at 3:23: expected a number"),
        "{msg}"
    );
}

#[test]
fn bad_root_size_and_root_element() {
    let (element, msg) = element_error(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="5em"><line x2="1" stroke="black"/></svg>"#,
    );
    assert_eq!(element, "<svg> at 1:1");
    assert!(
        msg.contains("cannot read width=\"5em\"") && msg.contains("mm, cm, in"),
        "{msg}"
    );
    let (_, msg) = element_error(
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10"><line x2="1" stroke="black"/></svg>"#,
    );
    assert!(msg.contains("viewBox"), "{msg}");
    let (element, _) = element_error("<html/>");
    assert_eq!(element, "<html> at 1:1");
}

#[test]
fn missing_namespace_is_tolerated() {
    let s = svg(
        r#"<svg width="10mm" height="10mm" viewBox="0 0 10 10"><line x1="1" y1="1" x2="9" y2="1" stroke="black"/></svg>"#,
    );
    assert_eq!(s.strokes.len(), 1);
}

#[test]
fn options_are_validated() {
    let text = page_mm(10.0, 10.0, r#"<line x2="5" stroke="black"/>"#);
    for (opts, key) in [
        (
            PatternOptions {
                spacing: 0.0,
                ..Default::default()
            },
            "pattern.spacing_mm",
        ),
        (
            PatternOptions {
                tolerance: f64::NAN,
                ..Default::default()
            },
            "pattern.tolerance_mm",
        ),
        (
            PatternOptions {
                px_per_inch: Some(-1.0),
                ..Default::default()
            },
            "pattern.px_per_inch",
        ),
        (
            PatternOptions {
                spacing: 1e-10,
                ..Default::default()
            },
            "use a larger spacing",
        ),
    ] {
        let Err(e) = load_svg(&text, &opts) else {
            panic!("{key}: accepted")
        };
        assert!(
            matches!(e, PatternError::Options(_)) && e.to_string().contains(key),
            "{e}"
        );
    }
}

#[test]
fn not_utf8_is_reported() {
    let e = load(b"<svg>\xff</svg>", PatternFormat::Svg, &Default::default()).unwrap_err();
    assert_eq!(
        e,
        PatternError::NotText {
            what: "SVG",
            offset: 5
        }
    );
}

/// CRC-32 (IEEE) for the hand-made gzip below.
fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

#[test]
fn svgz_is_read() {
    let text = page_mm(
        10.0,
        10.0,
        r#"<line x1="1" y1="1" x2="9" y2="1" stroke="black"/>"#,
    );
    let data = text.as_bytes();
    // gzip with one stored (uncompressed) deflate block.
    let mut gz = vec![0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 255, 1];
    let len = data.len() as u16;
    gz.extend_from_slice(&len.to_le_bytes());
    gz.extend_from_slice(&(!len).to_le_bytes());
    gz.extend_from_slice(data);
    gz.extend_from_slice(&crc32(data).to_le_bytes());
    gz.extend_from_slice(&(data.len() as u32).to_le_bytes());
    let s = load(&gz, PatternFormat::Svg, &Default::default()).unwrap();
    assert_eq!(s, svg(&text));
}

/// A point light-years away (a unit or transform mistake) is named, not
/// smoothed: the spline's rounding noise at 10²⁶ m would ask for billions
/// of points.
#[test]
fn a_point_kilometres_away_is_named() {
    let text = r#"<svg xmlns="http://www.w3.org/2000/svg"><path id="far" d="M 1e30 0 L 1e30 10 L 1e30 20" stroke="black"/></svg>"#;
    match load_svg(text, &Default::default()) {
        Err(e @ PatternError::FarPoint { point: 0, .. }) => {
            let m = e.to_string();
            assert!(
                m.contains("path#far") && m.contains("farther than 1 km"),
                "{m}"
            );
        }
        other => panic!("expected FarPoint, got {other:?}"),
    }
    let json = br#"[[[0, 0], [1e30, 5]]]"#;
    assert!(matches!(
        load(json, PatternFormat::Json, &Default::default()),
        Err(PatternError::FarPoint { point: 1, .. })
    ));
}
