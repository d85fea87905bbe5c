//! What the pad changes on disk, and the one function that decides it for
//! the preview and for "Save" alike.
//!
//! The preview and the saved job must give the same artifact keys, so both
//! are made by [`edit_job`] from the job file's current text: the pad's
//! [`Settings`] become `toml_edit` edits of only the keys whose value
//! differs (comments, order and layout of everything else are kept), and
//! the drawn pattern becomes SVG bytes by [`pattern_svg`] (a pure function
//! of the strokes, so the same drawing is the same `pattern` key). The
//! preview points `pattern.file` at a content-named draft inside the job's
//! folder; "Save" points it at a file beside the job. The pattern's path is
//! not part of any key (only its bytes are), so both hit the same entries.
//!
//! Files are written by [`write_atomic`] (a temporary file in the same
//! folder, then a rename), so a reader sees the old file or the new one,
//! never half of either; names from the page go through [`pattern_name`],
//! which refuses anything but a plain `.svg` file name in the job's folder.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use toml_edit::{Array, DocumentMut, InlineTable, Item, Value};

use robodraw::job::{Anchor, Job};

/// The keys the pad's controls set, in the job file's units (mm, deg, N).
/// An optional key's `None` is its absence from the job, with the meaning
/// the job file gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// `placement.anchor = { point_mm = [...] }`; `None`: no anchor (the
    /// largest chart's centre). A job's `face` anchor reads as `None` and
    /// is kept unless the page sets a point.
    pub anchor_mm: Option<[f64; 3]>,
    /// `placement.size_mm`; `None`: fit by gamma.
    pub size_mm: Option<f64>,
    /// `placement.rotation_deg`.
    pub rotation_deg: f64,
    /// `placement.up`; `None`: none.
    pub up: Option<[f64; 3]>,
    /// `placement.clip`.
    pub clip: bool,
    /// `path.speed_mm_s`.
    pub speed_mm_s: f64,
    /// `force.target_n`.
    pub force_n: f64,
}

impl Settings {
    /// The job's own values, which the page starts from.
    pub fn of(job: &Job) -> Settings {
        let p = &job.placement;
        Settings {
            anchor_mm: match &p.anchor {
                Some(Anchor::PointMm(a)) => Some(*a),
                _ => None,
            },
            size_mm: p.size_mm,
            rotation_deg: p.rotation_deg,
            up: p.up,
            clip: p.clip,
            speed_mm_s: job.path.speed_mm_s,
            force_n: job.force.target_n,
        }
    }
}

/// One drawn stroke: page points in mm with +y **down** (the canvas's and
/// SVG's convention), and the pen pressure at each point (0 to 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PadStroke {
    /// Points `[x, y]`, mm, y down.
    pub points: Vec<[f64; 2]>,
    /// Pressure per point, 0 to 1 (a mouse reports 0.5 while pressed).
    pub pressure: Vec<f64>,
}

/// A drawing on a page of `page_mm` (width, height).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PadPattern {
    /// Page size, mm.
    pub page_mm: [f64; 2],
    /// Strokes in drawing order.
    pub strokes: Vec<PadStroke>,
}

/// Most strokes and points a drawing may have (a page of handwriting has a
/// few hundred strokes; this bounds the work one request can ask for).
const MAX_STROKES: usize = 10_000;
const MAX_POINTS: usize = 500_000;

impl PadPattern {
    /// Refuses what the SVG could not represent or robodraw could not read,
    /// naming the stroke and point.
    pub fn validate(&self) -> Result<(), String> {
        let [w, h] = self.page_mm;
        if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0 && w <= 10_000.0 && h <= 10_000.0)
        {
            return Err(format!(
                "the page size must be positive and at most 10 m, got {w} x {h} mm"
            ));
        }
        if self.strokes.is_empty() {
            return Err("the drawing has no strokes: draw one, or load a pattern".into());
        }
        if self.strokes.len() > MAX_STROKES {
            return Err(format!(
                "the drawing has {} strokes; at most {MAX_STROKES} are accepted",
                self.strokes.len()
            ));
        }
        let total: usize = self.strokes.iter().map(|s| s.points.len()).sum();
        if total > MAX_POINTS {
            return Err(format!(
                "the drawing has {total} points; at most {MAX_POINTS} are accepted"
            ));
        }
        for (i, s) in self.strokes.iter().enumerate() {
            if s.points.is_empty() {
                return Err(format!("stroke {i} has no points"));
            }
            if s.pressure.len() != s.points.len() {
                return Err(format!(
                    "stroke {i} has {} points but {} pressure values; give one per point",
                    s.points.len(),
                    s.pressure.len()
                ));
            }
            if let Some(j) = s
                .points
                .iter()
                .position(|p| !p.iter().all(|v| v.is_finite()))
            {
                return Err(format!("stroke {i} point {j} is not a finite number"));
            }
            if let Some(j) = s.pressure.iter().position(|p| !(0.0..=1.0).contains(p)) {
                return Err(format!(
                    "stroke {i} point {j}: pressure {} is outside 0 to 1",
                    s.pressure[j]
                ));
            }
        }
        Ok(())
    }
}

/// The drawing as SVG: one `<path>` per stroke (a one-point stroke is a dot,
/// `M x y Z`), in mm on a page of `page_mm`, with the pressure per point in
/// `data-robodraw-pressure` (SVG readers ignore `data-*` attributes, so
/// robodraw and any viewer read the strokes, and the pad reads pressure
/// back). Coordinates are written to 1 µm, so the bytes are deterministic.
pub fn pattern_svg(pattern: &PadPattern) -> String {
    let [w, h] = pattern.page_mm;
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(s, "<!-- drawn in robodraw pad -->");
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}mm" height="{}mm" viewBox="0 0 {} {}">"#,
        num(w),
        num(h),
        num(w),
        num(h)
    );
    let _ = writeln!(
        s,
        r#"  <g fill="none" stroke="black" stroke-width="0.5" stroke-linecap="round" stroke-linejoin="round">"#
    );
    for (i, stroke) in pattern.strokes.iter().enumerate() {
        let mut d = String::new();
        for (j, [x, y]) in stroke.points.iter().enumerate() {
            let _ = write!(
                d,
                "{}{} {}",
                if j == 0 { "M " } else { " L " },
                num(*x),
                num(*y)
            );
        }
        if stroke.points.len() == 1 {
            d.push_str(" Z");
        }
        let pressure: Vec<String> = stroke.pressure.iter().map(|p| num(*p)).collect();
        let _ = writeln!(
            s,
            r#"    <path id="stroke-{i}" d="{d}" data-robodraw-pressure="{}"/>"#,
            pressure.join(" ")
        );
    }
    s.push_str("  </g>\n</svg>\n");
    s
}

/// A length in mm to 1 µm (a pressure to 0.001), without trailing zeros
/// (and never `-0`).
fn num(v: f64) -> String {
    trim(format!("{:.3}", v))
}

fn trim(s: String) -> String {
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// `text` (a job file) with `settings` applied and `pattern.file` set to
/// `pattern_file` when given: only the keys whose value changes are
/// written, everything else stays byte for byte.
pub fn edit_job(
    text: &str,
    job: &Job,
    settings: &Settings,
    pattern_file: Option<&str>,
) -> Result<String, String> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e| format!("the job file is not valid TOML: {e}"))?;
    let now = Settings::of(job);
    if let Some(file) = pattern_file
        && file != job.pattern.file
    {
        set(&mut doc, "pattern", "file", Value::from(file));
    }
    if settings.anchor_mm != now.anchor_mm {
        let anchor = settings.anchor_mm.map(|a| {
            let mut t = InlineTable::new();
            t.insert("point_mm", Value::Array(array(&a)));
            Value::InlineTable(t)
        });
        set_or_remove(&mut doc, "placement", "anchor", anchor);
    }
    if settings.size_mm != now.size_mm {
        set_or_remove(
            &mut doc,
            "placement",
            "size_mm",
            settings.size_mm.map(number),
        );
    }
    if settings.rotation_deg != now.rotation_deg {
        set(
            &mut doc,
            "placement",
            "rotation_deg",
            number(settings.rotation_deg),
        );
    }
    if settings.up != now.up {
        let up = settings.up.map(|u| Value::Array(array(&u)));
        set_or_remove(&mut doc, "placement", "up", up);
    }
    if settings.clip != now.clip {
        set(&mut doc, "placement", "clip", Value::from(settings.clip));
    }
    if settings.speed_mm_s != now.speed_mm_s {
        set(&mut doc, "path", "speed_mm_s", number(settings.speed_mm_s));
    }
    if settings.force_n != now.force_n {
        set(&mut doc, "force", "target_n", number(settings.force_n));
    }
    Ok(doc.to_string())
}

/// Sets `table.key`, creating `[table]` at the end when the job has none;
/// an existing value keeps its trailing comment.
fn set(doc: &mut DocumentMut, table: &str, key: &str, mut value: Value) {
    let t = doc
        .entry(table)
        .or_insert_with(|| {
            let mut t = toml_edit::Table::new();
            t.set_implicit(false);
            Item::Table(t)
        })
        .as_table_like_mut()
        .expect("job tables are tables (the job parsed)");
    if let Some(old) = t.get(key).and_then(Item::as_value) {
        *value.decor_mut() = old.decor().clone();
    }
    t.insert(key, Item::Value(value));
}

/// Sets `table.key` to `value`, or removes the key for `None` (the
/// optional keys' absence means something: fit by gamma, the largest
/// chart's centre, no up direction).
fn set_or_remove(doc: &mut DocumentMut, table: &str, key: &str, value: Option<Value>) {
    match value {
        Some(v) => set(doc, table, key, v),
        None => {
            if let Some(t) = doc.get_mut(table).and_then(Item::as_table_like_mut) {
                t.remove(key);
            }
        }
    }
}

/// A number as the job files write them: integers without `.0`.
fn number(v: f64) -> Value {
    let r = (v * 1000.0).round() / 1000.0;
    if r.fract() == 0.0 && r.abs() < 1e15 {
        Value::from(r as i64)
    } else {
        Value::from(r)
    }
}

fn array(v: &[f64; 3]) -> Array {
    v.iter().map(|&x| number(x)).collect()
}

/// Checks a pattern file name sent by the page: a plain `.svg` file name,
/// resolved in the job's folder. Anything with a folder part, `..`, or an
/// absolute path is refused (the pad writes nowhere else).
pub fn pattern_name(job_dir: &Path, name: &str) -> Result<PathBuf, String> {
    let plain = !name.is_empty()
        && name.len() <= 200
        && name != "."
        && name != ".."
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !plain || !name.to_ascii_lowercase().ends_with(".svg") {
        return Err(format!(
            "refused pattern file name `{}`: give a plain file name ending in .svg \
             (letters, digits, - _ .), saved beside the job; folders and `..` are not allowed",
            robodraw::diag::printable(name)
        ));
    }
    Ok(job_dir.join(name))
}

/// Writes `bytes` to `path` through a temporary file in the same folder and
/// a rename, so a concurrent reader sees the old or the new file whole.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    const JOB: &str = "# a job\n[object]\nmesh = \"m.obj\"  # the mesh\n\n[pattern]\nfile = \"p.svg\"\n\n[placement]\nsize_mm = 40   # width\n";

    fn job() -> Job {
        toml::from_str(JOB).unwrap()
    }

    #[test]
    fn unchanged_settings_leave_the_text_byte_for_byte() {
        let j = job();
        let out = edit_job(JOB, &j, &Settings::of(&j), None).unwrap();
        assert_eq!(out, JOB);
    }

    #[test]
    fn changed_keys_keep_comments_and_new_tables_are_added() {
        let j = job();
        let mut s = Settings::of(&j);
        s.size_mm = Some(55.5);
        s.anchor_mm = Some([1.0, 2.5, -3.0]);
        s.force_n = 6.0;
        let out = edit_job(JOB, &j, &s, Some("drawn.svg")).unwrap();
        assert!(out.contains("size_mm = 55.5   # width"), "{out}");
        assert!(out.contains("mesh = \"m.obj\"  # the mesh"), "{out}");
        assert!(out.contains("file = \"drawn.svg\""), "{out}");
        assert!(
            out.contains("anchor = { point_mm = [1, 2.5, -3] }"),
            "{out}"
        );
        assert!(out.contains("[force]\ntarget_n = 6"), "{out}");
        let back: Job = toml::from_str(&out).unwrap();
        assert_eq!(back.placement.size_mm, Some(55.5));
        assert_eq!(back.force.target_n, 6.0);
    }

    #[test]
    fn svg_keeps_pressure_and_is_deterministic() {
        let p = PadPattern {
            page_mm: [100.0, 80.0],
            strokes: vec![PadStroke {
                points: vec![[10.0, 20.0], [30.25, 40.0001]],
                pressure: vec![0.25, 0.5],
            }],
        };
        let svg = pattern_svg(&p);
        assert!(svg.contains(r#"d="M 10 20 L 30.25 40""#), "{svg}");
        assert!(
            svg.contains(r#"data-robodraw-pressure="0.25 0.5""#),
            "{svg}"
        );
        assert_eq!(svg, pattern_svg(&p));
    }

    #[test]
    fn names_with_folders_are_refused() {
        let dir = Path::new("/j");
        for bad in [
            "../x.svg",
            "a/b.svg",
            "/etc/x.svg",
            "..",
            ".hidden.svg",
            "x.toml",
            "",
        ] {
            assert!(pattern_name(dir, bad).is_err(), "{bad}");
        }
        assert_eq!(pattern_name(dir, "ok-1.svg").unwrap(), dir.join("ok-1.svg"));
    }

    #[test]
    fn bad_drawings_name_the_stroke_and_point() {
        let mut p = PadPattern {
            page_mm: [100.0, 100.0],
            strokes: vec![PadStroke {
                points: vec![[0.0, 0.0], [1.0, f64::NAN]],
                pressure: vec![0.5, 0.5],
            }],
        };
        assert_eq!(
            p.validate().unwrap_err(),
            "stroke 0 point 1 is not a finite number"
        );
        p.strokes[0].points[1] = [1.0, 1.0];
        p.strokes[0].pressure[1] = 2.0;
        assert!(p.validate().unwrap_err().contains("pressure 2 is outside"));
    }
}
