//! Physical size of an SVG page, decided from the root's `width`, `height`
//! and `viewBox` the way plotter users expect (notes/ecosystem.md §5.2, the
//! "unit trap"):
//!
//! 1. `width`/`height` in mm, cm, in, pt, pc or Q: that physical size;
//! 2. unitless or `px`: pixels at 96 px/in (CSS), or the job's
//!    `pattern.px_per_inch`;
//! 3. percentage or missing: the `viewBox` size read as pixels at that rate;
//!    when only one of the two is missing, it follows from the other and the
//!    `viewBox` aspect ratio;
//! 4. nothing usable: user units are pixels and the page is the drawing's
//!    extent from the origin (what usvg and browsers do).
//!
//! The resolved size is handed to usvg by rewriting the root's `width` and
//! `height` to plain pixel numbers, so usvg's own viewBox mapping (including
//! `preserveAspectRatio`) produces coordinates in pixels of exactly
//! `0.0254 / px_per_inch` m.

use crate::error::ElementRef;

/// A length attribute of the root element, parsed.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Length {
    /// Metres (an absolute unit was given).
    Absolute(f64),
    /// Pixels (unitless or `px`).
    Px(f64),
    /// Percentage, or the attribute is missing: no physical meaning.
    Relative,
}

/// The page as decided by the rules in the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct Page {
    /// Width and height in pixels at `px_per_inch`; `None` where rule 4
    /// applies (taken from the drawing's extent later).
    pub size_px: [Option<f64>; 2],
    /// Pixels per inch in force.
    pub px_per_inch: f64,
    /// Whether px lengths were involved (so the rate matters).
    pub uses_px: bool,
    /// Human sentence; rule 4 completes it once the extent is known.
    pub rule: String,
    /// The root's `viewBox` `[min-x, min-y, width, height]`, if any.
    pub view_box: Option<[f64; 4]>,
}

impl Page {
    /// Metres per pixel.
    pub fn metres_per_px(&self) -> f64 {
        0.0254 / self.px_per_inch
    }
}

/// Reads the root element's size attributes.
pub fn resolve(
    root: roxmltree::Node,
    root_ref: &ElementRef,
    px_per_inch: f64,
) -> Result<Page, crate::PatternError> {
    let bad = |attr: &str, value: &str, hint: &str| crate::PatternError::Element {
        element: root_ref.clone(),
        message: format!("cannot read {attr}=\"{value}\""),
        hint: hint.to_string(),
    };
    let length_hint = "use a number with mm, cm, in, pt, pc, px, % or no unit";
    let mut lengths = [Length::Relative; 2];
    for (slot, attr) in lengths.iter_mut().zip(["width", "height"]) {
        if let Some(value) = root.attribute(attr) {
            *slot = parse_length(value).ok_or_else(|| bad(attr, value, length_hint))?;
        }
    }
    let view_box = match root.attribute("viewBox") {
        Some(v) => Some(parse_view_box(v).ok_or_else(|| {
            bad(
                "viewBox",
                v,
                "give four numbers `min-x min-y width height` with width and height > 0",
            )
        })?),
        None => None,
    };
    Ok(decide(lengths, view_box, px_per_inch))
}

fn decide(lengths: [Length; 2], view_box: Option<[f64; 4]>, ppi: f64) -> Page {
    let m_per_px = 0.0254 / ppi;
    let px = |l: Length| match l {
        Length::Absolute(m) => Some(m / m_per_px),
        Length::Px(p) => Some(p),
        Length::Relative => None,
    };
    let mut size_px = [px(lengths[0]), px(lengths[1])];
    let uses_px = lengths.iter().any(|l| matches!(l, Length::Px(_)));
    let vb_text = view_box
        .map(|[x, y, w, h]| format!("; viewBox {x} {y} {w} {h}"))
        .unwrap_or_default();
    let rate = format!("{ppi} px/in");
    let rule = match (size_px, view_box) {
        ([Some(_), Some(_)], _) => {
            let how = if uses_px {
                format!("width/height in px or unitless at {rate}")
            } else {
                "width/height".to_string()
            };
            format!("{how}{}{vb_text}", mm_size(size_px, m_per_px))
        }
        ([Some(w), None], Some(vb)) => {
            size_px[1] = Some(w * vb[3] / vb[2]);
            format!(
                "width given, height from the viewBox aspect{}{vb_text}",
                mm_size(size_px, m_per_px)
            )
        }
        ([None, Some(h)], Some(vb)) => {
            size_px[0] = Some(h * vb[2] / vb[3]);
            format!(
                "height given, width from the viewBox aspect{}{vb_text}",
                mm_size(size_px, m_per_px)
            )
        }
        ([None, None], Some(vb)) => {
            size_px = [Some(vb[2]), Some(vb[3])];
            format!(
                "no absolute width/height: viewBox size at {rate}{}{vb_text}",
                mm_size(size_px, m_per_px)
            )
        }
        _ => format!("no viewBox: user units are px at {rate}"),
    };
    let uses_px = uses_px || view_box.is_none() || lengths.iter().all(|l| *l == Length::Relative);
    Page {
        size_px,
        px_per_inch: ppi,
        uses_px,
        rule,
        view_box,
    }
}

fn mm_size(size_px: [Option<f64>; 2], m_per_px: f64) -> String {
    match size_px {
        [Some(w), Some(h)] => format!(
            ": {} mm x {} mm",
            round3(w * m_per_px * 1e3),
            round3(h * m_per_px * 1e3)
        ),
        _ => String::new(),
    }
}

/// Rounds to 3 decimals for messages.
pub fn round3(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}

fn parse_length(text: &str) -> Option<Length> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(t.len());
    // `5em` splits as `5e` + `m` and fails to parse: rejected, as it should be.
    let (number, unit) = t.split_at(split);
    let v: f64 = number.parse().ok()?;
    if !v.is_finite() || v <= 0.0 {
        return None;
    }
    let inch = 0.0254;
    let metres = match unit.trim() {
        "" | "px" => return Some(Length::Px(v)),
        "%" => return Some(Length::Relative),
        "mm" => v * 1e-3,
        "cm" => v * 1e-2,
        "Q" => v * 0.25e-3,
        "in" => v * inch,
        "pt" => v * inch / 72.0,
        "pc" => v * inch / 6.0,
        _ => return None,
    };
    Some(Length::Absolute(metres))
}

fn parse_view_box(text: &str) -> Option<[f64; 4]> {
    let numbers: Vec<f64> = text
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()?;
    match numbers[..] {
        [x, y, w, h] if w > 0.0 && h > 0.0 => Some([x, y, w, h]),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn page(width: Option<&str>, height: Option<&str>, vb: Option<&str>) -> Page {
        let l = |v: Option<&str>| {
            v.map(|s| parse_length(s).unwrap())
                .unwrap_or(Length::Relative)
        };
        decide(
            [l(width), l(height)],
            vb.map(|v| parse_view_box(v).unwrap()),
            96.0,
        )
    }

    fn near(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9
    }

    fn mm(p: &Page) -> [f64; 2] {
        let k = p.metres_per_px() * 1e3;
        [p.size_px[0].unwrap() * k, p.size_px[1].unwrap() * k]
    }

    #[test]
    fn absolute_units() {
        let p = page(Some("60mm"), Some("2in"), Some("0 0 60 60"));
        let [w, h] = mm(&p);
        assert!((w - 60.0).abs() < 1e-9 && (h - 50.8).abs() < 1e-9);
        assert!(!p.uses_px);
        assert!(
            p.rule.starts_with("width/height: 60 mm x 50.8 mm"),
            "{}",
            p.rule
        );
        assert!((mm(&page(Some("72pt"), Some("6pc"), Some("0 0 1 1")))[0] - 25.4).abs() < 1e-9);
        assert!((mm(&page(Some("4Q"), Some("1cm"), Some("0 0 1 1")))[1] - 10.0).abs() < 1e-9);
    }

    #[test]
    fn px_and_unitless_use_the_rate() {
        let p = page(Some("96"), Some("96px"), None);
        assert!(near(mm(&p), [25.4, 25.4]));
        assert!(p.uses_px && p.rule.contains("96 px/in"), "{}", p.rule);
        let p72 = decide([Length::Px(72.0), Length::Px(72.0)], None, 72.0);
        assert!((mm(&p72)[0] - 25.4).abs() < 1e-12);
    }

    #[test]
    fn percent_or_missing_falls_back_to_the_view_box() {
        for (w, h) in [(None, None), (Some("100%"), Some("50%"))] {
            let p = page(w, h, Some("0 0 96 48"));
            assert!(near(mm(&p), [25.4, 12.7]));
            assert!(p.rule.contains("viewBox size"), "{}", p.rule);
        }
        let p = page(Some("100mm"), None, Some("0 0 200 100"));
        assert!((mm(&p)[1] - 50.0).abs() < 1e-9, "{}", p.rule);
        let p = page(None, None, None);
        assert_eq!(p.size_px, [None, None]);
    }

    #[test]
    fn bad_lengths_are_rejected() {
        assert_eq!(parse_length("5em"), None);
        assert_eq!(parse_length("-3mm"), None);
        assert_eq!(parse_length("mm"), None);
        assert_eq!(parse_view_box("0 0 10"), None);
        assert_eq!(parse_view_box("0 0 0 10"), None);
        assert_eq!(parse_length(" 12.5 mm "), Some(Length::Absolute(0.0125)));
    }
}
