//! Resampling, corners, closed strokes, JSON input, export round trips and
//! determinism.

mod common;
use common::*;
use proptest::prelude::*;
use robodraw_pattern::{
    PatternError, PatternFormat, PatternOptions, Strokes, load, to_json, to_svg,
};

fn json(text: &str) -> Result<Strokes, PatternError> {
    load(
        text.as_bytes(),
        PatternFormat::Json,
        &PatternOptions::default(),
    )
}

/// Consecutive points within one run between corners are equal arcs apart,
/// never more than the spacing. Measured as chords: on a curve of curvature
/// at most `kappa` a chord of an arc `s` is `s (1 - (s kappa)^2 / 24)`, so
/// chords may differ by that much plus 0.2 % for the resampling table.
fn assert_even_spacing(s: &robodraw_pattern::Stroke, spacing: f64, kappa: f64) {
    let mut bounds: Vec<usize> = s.corners.iter().map(|&c| c as usize).collect();
    bounds.insert(0, 0);
    bounds.push(s.points.len() - 1);
    bounds.dedup();
    for w in bounds.windows(2) {
        let st = steps(&s.points[w[0]..=w[1]]);
        let (lo, hi) = st
            .iter()
            .fold((f64::MAX, 0.0_f64), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(
            hi <= spacing * (1.0 + 1e-6),
            "{}: step {hi} > spacing",
            s.source
        );
        let slack = (hi * kappa).powi(2) / 24.0 + 2e-3;
        assert!(
            lo >= hi * (1.0 - slack),
            "{}: steps {lo}..{hi} in run {w:?}",
            s.source
        );
    }
}

#[test]
fn resampling_spacing_is_even_and_bounded() {
    for spacing_mm in [0.5, 1.0, 2.5] {
        let opts = PatternOptions {
            spacing: spacing_mm * MM,
            ..Default::default()
        };
        // Largest curvature: the ellipse's ends, rx / ry^2 = 0.3 / mm.
        let text = page_mm(
            100.0,
            100.0,
            r#"<ellipse cx="50" cy="50" rx="30" ry="10" fill="black"/>
               <path d="M 10 90 A 40 40 0 0 1 90 90" stroke="black" fill="none"/>
               <rect x="5" y="5" width="17.3" height="9.1" stroke="black" fill="none"/>
               <path d="M10 10 L 40 10 L 40 30 Q 70 40 90 30" stroke="black" fill="none"/>"#,
        );
        let s = load(text.as_bytes(), PatternFormat::Svg, &opts).unwrap();
        for stroke in &s.strokes[..3] {
            assert_even_spacing(stroke, opts.spacing, 0.3 / MM);
        }
        // The straight segments and the quadratic meet at sharp corners.
        assert_eq!(
            s.strokes[3].corners.len(),
            2,
            "spacing {spacing_mm}: {:?}",
            s.strokes[3].corners
        );
        assert!(
            steps(&s.strokes[3].points)
                .iter()
                .all(|&d| d <= opts.spacing * (1.0 + 1e-6))
        );
    }
}

#[test]
fn json_strokes_load_in_metres_with_sources() {
    let s = json(
        r#"{"units": "mm", "size": [50, 30], "strokes": [
        {"points": [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]], "closed": true},
        [[20, 20], [30, 25]],
        [[40, 5]]
    ]}"#,
    )
    .unwrap();
    assert_eq!(s.info.size, [0.05, 0.03]);
    assert_eq!(s.strokes.len(), 3);
    let sq = &s.strokes[0];
    assert!(sq.closed && sq.points.len() == 41 && sq.points[0] == sq.points[40]);
    assert_eq!(sq.corners, vec![0, 10, 20, 30, 40]);
    assert_eq!(s.strokes[1].source, "strokes[1]");
    assert_eq!(
        s.strokes[2].points,
        vec![[0.04, 0.005]],
        "a single point is a dot"
    );
    assert_eq!(s.info.bounds, [[0.0, 0.0], [0.04, 0.025]]);
}

#[test]
fn json_errors_name_the_point_and_position() {
    let e = json("{\"strokes\": [\n  [[0, 0], [1, 1]],\n  [[0, 0], [NaN, 1]]\n]}").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("3:13: JSON stroke list: strokes[1].points[1]: "),
        "{e}"
    );
    let e = json(r#"{"strokes": []}"#).unwrap_err();
    assert!(matches!(e, PatternError::Empty(_)), "{e}");
    assert!(e.to_string().contains("no strokes"), "{e}");
    let e = json(r#"[[[0, 0], [1, "a"]]]"#).unwrap_err();
    assert!(
        e.to_string()
            .contains("strokes[0].points[1]: invalid type: string"),
        "{e}"
    );
}

#[test]
fn min_stroke_length_drops_short_strokes_and_dots() {
    let text = r#"[[[0, 0], [10, 0]], [[5, 5]], [[0, 20], [0.5, 20]]]"#;
    let keep_all = json(text).unwrap();
    assert_eq!(keep_all.strokes.len(), 3);
    let opts = PatternOptions {
        min_stroke_length: 1.0 * MM,
        ..Default::default()
    };
    let s = load(text.as_bytes(), PatternFormat::Json, &opts).unwrap();
    assert_eq!(s.strokes.len(), 1);
    let opts = PatternOptions {
        min_stroke_length: 100.0 * MM,
        ..Default::default()
    };
    let e = load(text.as_bytes(), PatternFormat::Json, &opts).unwrap_err();
    assert!(matches!(e, PatternError::Empty(_)), "{e}");
}

fn assert_same(a: &Strokes, b: &Strokes, tol: f64) {
    assert_eq!(a.strokes.len(), b.strokes.len());
    for (x, y) in a.strokes.iter().zip(&b.strokes) {
        assert_eq!(x.closed, y.closed, "{}", x.source);
        assert_eq!(x.points.len(), y.points.len(), "{}", x.source);
        assert_eq!(x.corners, y.corners, "{}", x.source);
        let worst = x
            .points
            .iter()
            .zip(&y.points)
            .map(|(p, q)| dist(*p, *q))
            .fold(0.0, f64::max);
        assert!(worst <= tol, "{}: moved by {} mm", x.source, worst / MM);
    }
}

fn sample() -> Strokes {
    svg(&page_mm(
        80.0,
        60.0,
        r#"<circle cx="40" cy="30" r="20" stroke="black" fill="none"/>
           <path d="M 30 40 Q 40 48 50 40" stroke="black" fill="none"/>
           <rect x="5" y="5" width="10" height="8" stroke="black" fill="none"/>
           <path d="M 70 10 l 0 0" stroke="black"/>"#,
    ))
}

#[test]
fn export_then_load_reproduces_the_strokes() {
    let original = sample();
    let tol = PatternOptions::default().tolerance;
    let from_json = json(&to_json(&original)).unwrap();
    assert_same(&original, &from_json, tol);
    assert_eq!(from_json.info.size, original.info.size);
    let from_svg = load(
        to_svg(&original).as_bytes(),
        PatternFormat::Svg,
        &PatternOptions::default(),
    )
    .unwrap();
    assert_same(&original, &from_svg, tol);
    assert!(
        (from_svg.info.size[0] - 0.080).abs() < 1e-12
            && (from_svg.info.size[1] - 0.060).abs() < 1e-12
    );
}

#[test]
fn exported_svg_is_in_millimetres_with_y_down() {
    let s = json(r#"{"size": [20, 10], "strokes": [[[1, 1], [5, 1]]]}"#).unwrap();
    let text = to_svg(&s);
    assert!(
        text.contains(r#"width="20mm" height="10mm" viewBox="0 0 20 10""#),
        "{text}"
    );
    assert!(text.contains(r#"d="M1 9 L2 9 L3 9 L4 9 L5 9""#), "{text}");
}

#[test]
fn loading_is_deterministic() {
    let a = sample();
    let b = sample();
    assert_eq!(a, b);
    assert_eq!(to_json(&a), to_json(&b));
    assert_eq!(to_svg(&a), to_svg(&b));
}

/// Issue 9: proptest found this open three-point bend (seed-dependent, so
/// CI passed or failed at random) where one step came out 1e-5 longer than
/// the spacing; kept as a fixed case.
#[test]
fn a_tight_bend_keeps_steps_within_the_spacing() {
    let pts = [
        [23.431396159795224, 46.56240266764069],
        [23.754382160598645, 38.28739500395975],
        [41.25760211067168, 14.275483971131544],
    ];
    let spacing = 0.4418786333254999 * MM;
    let file = format!(
        r#"{{"strokes": [{{"points": {}, "closed": false}}]}}"#,
        serde_json::to_string(&pts).unwrap()
    );
    let opts = PatternOptions {
        spacing,
        ..Default::default()
    };
    let s = load(file.as_bytes(), PatternFormat::Json, &opts).unwrap();
    let worst = steps(&s.strokes[0].points).into_iter().fold(0.0, f64::max);
    assert!(
        worst <= spacing * (1.0 + 1e-6),
        "step {worst} > spacing {spacing}"
    );
}

fn polyline() -> impl Strategy<Value = (Vec<[f64; 2]>, bool)> {
    (
        prop::collection::vec((0.0..50.0f64, 0.0..50.0f64), 1..40),
        any::<bool>(),
    )
        .prop_map(|(pts, closed)| (pts.into_iter().map(|(x, y)| [x, y]).collect(), closed))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Whatever the input: steps never exceed the spacing, open ends stay
    /// put, closed strokes repeat their start, corners index real points,
    /// and the same input gives the same output.
    #[test]
    fn smoothing_invariants((pts, closed) in polyline(), spacing_mm in 0.3..5.0f64) {
        let file = format!(r#"{{"strokes": [{{"points": {}, "closed": {closed}}}]}}"#,
            serde_json::to_string(&pts).unwrap());
        let opts = PatternOptions { spacing: spacing_mm * MM, ..Default::default() };
        let a = load(file.as_bytes(), PatternFormat::Json, &opts).unwrap();
        let b = load(file.as_bytes(), PatternFormat::Json, &opts).unwrap();
        prop_assert_eq!(&a, &b);
        let s = &a.strokes[0];
        for st in steps(&s.points) {
            prop_assert!(st <= opts.spacing * (1.0 + 1e-6), "step {} > spacing", st);
        }
        prop_assert!(s.points.iter().all(|p| p[0].is_finite() && p[1].is_finite()));
        if s.points.len() > 1 && !s.closed {
            prop_assert!(dist(s.points[0], [pts[0][0] * MM, pts[0][1] * MM]) < 1e-12);
            let last = pts[pts.len() - 1];
            prop_assert!(dist(s.points[s.points.len() - 1], [last[0] * MM, last[1] * MM]) < 1e-12);
        }
        if s.closed {
            prop_assert_eq!(s.points.first(), s.points.last());
        }
        prop_assert!(s.corners.windows(2).all(|w| w[0] < w[1]));
        prop_assert!(s.corners.iter().all(|&c| (c as usize) < s.points.len()));
    }
}
