//! The JSON stroke list: robodraw's plain pattern format, read by
//! [`crate::load`] and written by [`crate::to_json`].
//!
//! ```json
//! {
//!   "units": "mm",
//!   "size": [60, 40],
//!   "strokes": [
//!     { "points": [[0, 0], [10, 0], [10, 10]], "closed": true },
//!     [[20, 5], [30, 5]]
//!   ]
//! }
//! ```
//!
//! - `units`: `mm` (default), `cm`, `m`, `in`, or `px` (at the job's px per
//!   inch, 96 by default);
//! - `size`: optional page `[width, height]` in those units, recorded in
//!   [`crate::PatternInfo::size`]; without it the page is the points' extent
//!   from the origin;
//! - `strokes`: pen-down polylines in drawing order, each `{"points": …,
//!   "closed": …}` or just its point list; `closed` defaults to false; a
//!   closed stroke may or may not repeat its first point at the end; one
//!   point is a dot;
//! - points are `[x, y]`, +y **up** (not SVG's y-down);
//! - the whole file may also be a bare list of point lists, in mm.
//!
//! Parsing goes through serde visitors that know which stroke and point they
//! are in, so an error names `strokes[i].points[j]` together with serde_json's
//! line and column. Unknown keys are errors (a typo like `"point"` would
//! otherwise silently drop a stroke).

use crate::error::PatternError;
use schemars::JsonSchema;
use serde::Serialize;
use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use std::cell::Cell;
use std::fmt;

/// The JSON stroke list file (schema and writer; see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum StrokeFile {
    /// The documented object form.
    Document(StrokeDocument),
    /// A bare list of point lists, millimetres.
    Bare(Vec<Vec<[f64; 2]>>),
}

/// The object form of a JSON stroke list.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct StrokeDocument {
    /// Length unit of `size` and all points (default `mm`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub units: Option<Units>,
    /// Page `[width, height]`, optional.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 2]>,
    /// Pen-down polylines, in drawing order.
    pub strokes: Vec<StrokeEntry>,
}

/// One stroke: an object or just its points.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum StrokeEntry {
    /// `{"points": [[x, y], …], "closed": false}`
    Object(StrokeObject),
    /// `[[x, y], …]`, open.
    Points(Vec<[f64; 2]>),
}

/// A stroke with its flags.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct StrokeObject {
    /// `[x, y]` points, +y up; at least one (one point is a dot).
    pub points: Vec<[f64; 2]>,
    /// The stroke returns to its first point (default false).
    #[serde(default)]
    pub closed: bool,
}

/// Length units of a JSON stroke list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Millimetres.
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    M,
    /// Inches.
    In,
    /// Pixels at the job's px per inch.
    Px,
}

impl Units {
    fn parse(s: &str) -> Option<Units> {
        Some(match s {
            "mm" => Units::Mm,
            "cm" => Units::Cm,
            "m" => Units::M,
            "in" => Units::In,
            "px" => Units::Px,
            _ => return None,
        })
    }

    fn metres(self, px_per_inch: f64) -> f64 {
        match self {
            Units::Mm => 1e-3,
            Units::Cm => 1e-2,
            Units::M => 1.0,
            Units::In => 0.0254,
            Units::Px => 0.0254 / px_per_inch,
        }
    }
}

/// A parsed stroke list in metres.
#[derive(Clone, Debug, PartialEq)]
pub struct Parsed {
    /// Strokes: points (metres, a closed one without the repeated start) and
    /// the closed flag.
    pub strokes: Vec<(Vec<[f64; 2]>, bool)>,
    /// Page size in metres, if given.
    pub size: Option<[f64; 2]>,
    /// Unit of the file.
    pub units: Units,
}

/// Reads a JSON stroke list.
pub fn parse(bytes: &[u8], px_per_inch: f64) -> Result<Parsed, PatternError> {
    let text = std::str::from_utf8(bytes).map_err(|e| PatternError::NotText {
        what: "JSON stroke list",
        offset: e.valid_up_to(),
    })?;
    let place = Cell::new(Place::Top);
    let mut de = serde_json::Deserializer::from_str(text);
    let raw = FileSeed { place: &place }
        .deserialize(&mut de)
        .and_then(|raw| de.end().map(|_| raw))
        .map_err(|e| json_error(&e, place.get()))?;
    if raw.strokes.is_empty() {
        return Err(PatternError::Empty(
            "the JSON stroke list has no strokes; add at least one".into(),
        ));
    }
    let k = raw.units.metres(px_per_inch);
    let strokes = raw
        .strokes
        .into_iter()
        .map(|(mut pts, closed)| {
            if closed && pts.len() > 1 && pts.first() == pts.last() {
                pts.pop();
            }
            (
                pts.into_iter().map(|p| [p[0] * k, p[1] * k]).collect(),
                closed,
            )
        })
        .collect();
    Ok(Parsed {
        strokes,
        size: raw.size.map(|s| [s[0] * k, s[1] * k]),
        units: raw.units,
    })
}

/// Where the parser is, for messages.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Place {
    Top,
    Stroke(usize),
    Point(usize, usize),
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Top => Ok(()),
            Place::Stroke(i) => write!(f, "strokes[{i}]: "),
            Place::Point(i, j) => write!(f, "strokes[{i}].points[{j}]: "),
        }
    }
}

fn json_error(e: &serde_json::Error, place: Place) -> PatternError {
    let full = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    let message = full.strip_suffix(&suffix).unwrap_or(&full);
    let hint = if e.is_syntax() && matches!(place, Place::Point(..)) {
        " (coordinates must be finite JSON numbers; NaN and Infinity are not JSON)"
    } else {
        ""
    };
    PatternError::Json {
        line: e.line(),
        column: e.column(),
        message: format!("{place}{message}{hint}"),
    }
}

struct Raw {
    strokes: Vec<(Vec<[f64; 2]>, bool)>,
    size: Option<[f64; 2]>,
    units: Units,
}

struct FileSeed<'p> {
    place: &'p Cell<Place>,
}

impl<'de> DeserializeSeed<'de> for FileSeed<'_> {
    type Value = Raw;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Raw, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for FileSeed<'_> {
    type Value = Raw;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(r#"an object {"units": "mm", "strokes": [...]} or a list of point lists"#)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Raw, A::Error> {
        let strokes = StrokesSeed { place: self.place }.visit_seq(seq)?;
        Ok(Raw {
            strokes,
            size: None,
            units: Units::Mm,
        })
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Raw, A::Error> {
        let (mut strokes, mut size, mut units) = (None, None, Units::Mm);
        while let Some(key) = map.next_key::<String>()? {
            self.place.set(Place::Top);
            match key.as_str() {
                "units" => {
                    let u: String = map.next_value()?;
                    units = Units::parse(&u).ok_or_else(|| {
                        de::Error::custom(format!("units \"{u}\": use mm, cm, m, in or px"))
                    })?;
                }
                "size" => {
                    let s: [f64; 2] = map.next_value()?;
                    if !(s[0] > 0.0 && s[1] > 0.0 && s[0].is_finite() && s[1].is_finite()) {
                        return Err(de::Error::custom("size: give [width, height] > 0"));
                    }
                    size = Some(s);
                }
                "strokes" => {
                    strokes = Some(map.next_value_seed(StrokesSeed { place: self.place })?)
                }
                other => {
                    return Err(de::Error::custom(format!(
                        "unknown key \"{other}\"; expected units, size or strokes"
                    )));
                }
            }
        }
        self.place.set(Place::Top);
        let strokes = strokes.ok_or_else(|| de::Error::custom("missing \"strokes\""))?;
        Ok(Raw {
            strokes,
            size,
            units,
        })
    }
}

struct StrokesSeed<'p> {
    place: &'p Cell<Place>,
}

impl<'de> DeserializeSeed<'de> for StrokesSeed<'_> {
    type Value = Vec<(Vec<[f64; 2]>, bool)>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for StrokesSeed<'_> {
    type Value = Vec<(Vec<[f64; 2]>, bool)>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of strokes")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = Vec::new();
        loop {
            let index = out.len();
            self.place.set(Place::Stroke(index));
            match seq.next_element_seed(StrokeSeed {
                place: self.place,
                index,
            })? {
                Some(s) => out.push(s),
                None => break,
            }
        }
        Ok(out)
    }
}

struct StrokeSeed<'p> {
    place: &'p Cell<Place>,
    index: usize,
}

impl<'de> DeserializeSeed<'de> for StrokeSeed<'_> {
    type Value = (Vec<[f64; 2]>, bool);
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for StrokeSeed<'_> {
    type Value = (Vec<[f64; 2]>, bool);

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(r#"a stroke: {"points": [[x, y], ...], "closed": false} or [[x, y], ...]"#)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
        let points = PointsSeed {
            place: self.place,
            index: self.index,
        }
        .visit_seq(seq)?;
        Ok((points, false))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let (mut points, mut closed) = (None, false);
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "points" => {
                    points = Some(map.next_value_seed(PointsSeed {
                        place: self.place,
                        index: self.index,
                    })?)
                }
                "closed" => closed = map.next_value()?,
                other => {
                    return Err(de::Error::custom(format!(
                        "unknown key \"{other}\"; expected points or closed"
                    )));
                }
            }
            self.place.set(Place::Stroke(self.index));
        }
        let points = points.ok_or_else(|| de::Error::custom("missing \"points\""))?;
        Ok((points, closed))
    }
}

struct PointsSeed<'p> {
    place: &'p Cell<Place>,
    index: usize,
}

impl<'de> DeserializeSeed<'de> for PointsSeed<'_> {
    type Value = Vec<[f64; 2]>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for PointsSeed<'_> {
    type Value = Vec<[f64; 2]>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a list of [x, y] points")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = Vec::new();
        loop {
            self.place.set(Place::Point(self.index, out.len()));
            match seq.next_element_seed(PointSeed)? {
                Some(p) => out.push(p),
                None => break,
            }
        }
        self.place.set(Place::Stroke(self.index));
        if out.is_empty() {
            return Err(de::Error::custom(
                "points: empty; give at least one [x, y] (one point is a dot)",
            ));
        }
        Ok(out)
    }
}

struct PointSeed;

impl<'de> DeserializeSeed<'de> for PointSeed {
    type Value = [f64; 2];
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<[f64; 2], D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for PointSeed {
    type Value = [f64; 2];

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a point [x, y]")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; 2], A::Error> {
        let mut p = [0.0; 2];
        for (k, slot) in p.iter_mut().enumerate() {
            *slot = seq
                .next_element::<f64>()?
                .ok_or_else(|| de::Error::custom(format!("expected [x, y], got {k} number(s)")))?;
            if !slot.is_finite() {
                return Err(de::Error::custom("coordinates must be finite"));
            }
        }
        if seq.next_element::<IgnoredAny>()?.is_some() {
            return Err(de::Error::custom(
                "expected [x, y], got more than 2 numbers (3D points are not patterns)",
            ));
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> (usize, usize, String) {
        match parse(text.as_bytes(), 96.0).unwrap_err() {
            PatternError::Json {
                line,
                column,
                message,
            } => (line, column, message),
            other => panic!("expected a JSON error, got {other:?}"),
        }
    }

    #[test]
    fn object_form_with_units() {
        let p = parse(br#"{"units": "cm", "size": [6, 4], "strokes": [{"points": [[0, 0], [1, 0], [0, 0]], "closed": true}, [[2, 2]]]}"#, 96.0).unwrap();
        assert_eq!(p.units, Units::Cm);
        assert_eq!(p.size, Some([0.06, 0.04]));
        assert_eq!(p.strokes[0], (vec![[0.0, 0.0], [0.01, 0.0]], true));
        assert_eq!(p.strokes[1], (vec![[0.02, 0.02]], false));
    }

    #[test]
    fn bare_form_is_mm() {
        let p = parse(b"[[[0, 0], [10, 5]]]", 96.0).unwrap();
        assert_eq!(p.strokes, vec![(vec![[0.0, 0.0], [0.01, 0.005]], false)]);
    }

    #[test]
    fn nan_names_the_point_and_position() {
        let (line, column, message) =
            err("{\"strokes\": [\n  [[0, 0], [1, 1]],\n  [[0, 0], [NaN, 1]]\n]}");
        assert_eq!((line, column), (3, 13));
        assert!(message.starts_with("strokes[1].points[1]: "), "{message}");
        assert!(message.contains("NaN"), "{message}");
    }

    #[test]
    fn shape_errors_name_the_point() {
        let (line, _, message) = err("[[[0, 0]], [[1, 2, 3]]]");
        assert_eq!(line, 1);
        assert_eq!(
            message,
            "strokes[1].points[0]: expected [x, y], got more than 2 numbers (3D points are not patterns)"
        );
        let (_, _, message) = err("[[[0, 0], [1]]]");
        assert!(
            message.starts_with("strokes[0].points[1]: expected [x, y], got 1"),
            "{message}"
        );
        let (_, _, message) = err(r#"{"strokes": [{"points": []}]}"#);
        assert!(
            message.starts_with("strokes[0]: points: empty"),
            "{message}"
        );
        let (_, _, message) = err(r#"{"strokes": [{"point": [[0, 0]]}]}"#);
        assert!(message.contains("unknown key \"point\""), "{message}");
        let (_, _, message) = err("[[[0, 1e999]]]");
        assert!(message.starts_with("strokes[0].points[0]: "), "{message}");
        let (_, _, message) = err(r#"{"units": "furlong", "strokes": []}"#);
        assert!(message.contains("use mm"), "{message}");
    }

    #[test]
    fn schema_describes_both_forms() {
        let schema = serde_json::to_string(&schemars::schema_for!(StrokeFile)).unwrap();
        for word in ["\"strokes\"", "\"units\"", "\"closed\"", "anyOf"] {
            assert!(schema.contains(word), "{word} missing in {schema}");
        }
    }

    #[test]
    fn writer_output_reads_back() {
        let file = StrokeFile::Document(StrokeDocument {
            units: Some(Units::Mm),
            size: Some([10.0, 5.0]),
            strokes: vec![StrokeEntry::Object(StrokeObject {
                points: vec![[1.0, 2.0], [3.0, 4.0]],
                closed: false,
            })],
        });
        let p = parse(serde_json::to_string(&file).unwrap().as_bytes(), 96.0).unwrap();
        assert_eq!(
            p.strokes,
            vec![(vec![[0.001, 0.002], [0.003, 0.004]], false)]
        );
    }

    #[test]
    fn empty_list_is_an_error() {
        assert!(matches!(parse(b"[]", 96.0), Err(PatternError::Empty(_))));
        assert!(matches!(
            parse(br#"{"strokes": []}"#, 96.0),
            Err(PatternError::Empty(_))
        ));
    }
}
