//! The example patterns in `examples/` load and look as described.

mod common;
use common::*;
use robodraw_pattern::{PatternFormat, PatternOptions, load};

const SMILEY: &[u8] = include_bytes!("../../../examples/smiley.svg");
const TEXT: &[u8] = include_bytes!("../../../examples/text.svg");
const STROKES: &[u8] = include_bytes!("../../../examples/strokes.json");

fn width_mm(s: &robodraw_pattern::Strokes) -> f64 {
    (s.info.bounds[1][0] - s.info.bounds[0][0]) / MM
}

#[test]
fn smiley_is_a_face_two_eyes_and_a_mouth() {
    let s = load(SMILEY, PatternFormat::Svg, &PatternOptions::default()).unwrap();
    let sources: Vec<&str> = s
        .strokes
        .iter()
        .map(|s| s.source.split(' ').next().unwrap())
        .collect();
    assert_eq!(
        sources,
        [
            "circle#face",
            "ellipse#left-eye",
            "ellipse#right-eye",
            "path#mouth"
        ]
    );
    assert!(
        s.strokes[..3]
            .iter()
            .all(|s| s.closed && s.corners.is_empty())
    );
    assert!(!s.strokes[3].closed);
    assert!((width_mm(&s) - 56.0).abs() < 0.05, "{}", width_mm(&s));
    assert_eq!(s.info.size, [0.060, 0.060]);
    assert!(
        s.info.size_rule.starts_with("width/height: 60 mm x 60 mm"),
        "{}",
        s.info.size_rule
    );
    // The mouth smiles: its middle is below its ends (pattern y is up).
    let m = &s.strokes[3].points;
    assert!(m[m.len() / 2][1] < m[0][1] - 5.0 * MM);
}

#[test]
fn text_is_robodraw_in_single_strokes_80_mm_wide() {
    let s = load(TEXT, PatternFormat::Svg, &PatternOptions::default()).unwrap();
    assert!((width_mm(&s) - 80.0).abs() < 1.0, "{}", width_mm(&s));
    let letters: Vec<&str> = s
        .strokes
        .iter()
        .map(|s| s.source.split(' ').next().unwrap())
        .collect();
    assert_eq!(
        letters,
        [
            "path#r-1", "path#r-1", "path#o-1", "path#b", "path#b", "path#o-2", "path#d", "path#d",
            "path#r-2", "path#r-2", "path#a", "path#a", "path#w"
        ]
    );
    // The w has three sharp inner corners.
    assert_eq!(s.strokes[12].corners.len(), 3);
}

#[test]
fn json_example_is_a_house() {
    let s = load(STROKES, PatternFormat::Json, &PatternOptions::default()).unwrap();
    assert_eq!(s.strokes.len(), 5);
    assert_eq!(s.info.size, [0.060, 0.050]);
    assert_eq!(
        s.strokes[0].corners.len(),
        5,
        "square walls, seam listed twice"
    );
    assert_eq!(s.strokes[4].points.len(), 1, "the last stroke is a dot");
}
