//! Reading a job file: TOML → [`Job`], with every syntax and semantic error
//! reported as a [`Diagnostic`] at `file:line:column`.
//!
//! Two passes over the text: serde builds the typed [`Job`] (syntax errors,
//! unknown keys, wrong types come from here, with toml's span), then
//! `validate` checks values (signs, ranges, files that must exist) and
//! finds each offending key's span in a second, span-preserving parse
//! (`toml::de::DeTable`). Keeping spans out of the typed model keeps the
//! model plain, its JSON Schema clean, and the canonical bytes that go into
//! cache keys free of positions (moving a line must not invalidate a cache).

mod model;
mod validate;

use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use model::*;
pub use validate::{mesh_format_from_name, pattern_format_from_name};

use crate::diag::{Diagnostic, nearest};

/// A job file as read from disk, with what is needed to report errors in it
/// and to resolve the paths it names.
#[derive(Clone, Debug)]
pub struct JobFile {
    /// The path as the user gave it, for messages.
    pub display: String,
    /// The folder paths in the job are relative to.
    pub dir: PathBuf,
    /// The file's text.
    pub text: Arc<str>,
    /// The typed job.
    pub job: Job,
}

impl JobFile {
    /// Reads and validates the job at `path`.
    pub fn load(path: &Path) -> Result<JobFile, Diagnostic> {
        let display = path.display().to_string();
        if path.exists() && !path.is_file() {
            // Reading /dev/zero or a FIFO would never end.
            return Err(Diagnostic::file(
                &display,
                "cannot read the job file: it is not a regular file (a folder, device, FIFO or socket)",
            )
            .with_hint("name a job file saved on disk, e.g. jobs/rabbit.toml"));
        }
        let bytes = std::fs::read(path).map_err(|e| {
            Diagnostic::file(&display, format!("cannot read the job file: {e}"))
                .with_hint("check the path; job files are TOML, e.g. jobs/rabbit.toml")
        })?;
        let text: Arc<str> = match String::from_utf8(bytes) {
            Ok(text) => text.into(),
            Err(e) => return Err(not_utf8(&display, e.as_bytes(), e.utf8_error())),
        };
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let dir = if dir.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            dir
        };
        JobFile::parse(display, dir, text)
    }

    /// Parses and validates job text; `dir` resolves relative paths.
    pub fn parse(display: String, dir: PathBuf, text: Arc<str>) -> Result<JobFile, Diagnostic> {
        let job: Job = toml::from_str(&text).map_err(|e| toml_error(&display, &text, &e))?;
        let file = JobFile {
            display,
            dir,
            text,
            job,
        };
        validate::validate(&file)?;
        Ok(file)
    }

    /// A path named in the job, resolved against the job file's folder.
    pub fn resolve(&self, relative: &str) -> PathBuf {
        let p = Path::new(relative);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.dir.join(p)
        }
    }

    /// Whether the job file itself sets the key `key_path` (rather than
    /// leaving it to its default).
    pub fn has_key(&self, key_path: &[&str]) -> bool {
        span_of(&self.text, key_path).is_some()
    }

    /// A diagnostic pointing at the value of the key `path` (e.g.
    /// `["placement", "size_mm"]`), or at the file when the key is absent.
    pub fn error_at(&self, key_path: &[&str], message: impl Into<String>) -> Diagnostic {
        Diagnostic::at(
            &self.display,
            self.text.clone(),
            span_of(&self.text, key_path),
            message,
        )
    }
}

/// The job file is not UTF-8 (TOML must be): the line and byte offset of
/// the first bad byte, shown in the line with the bad bytes replaced.
fn not_utf8(display: &str, bytes: &[u8], e: std::str::Utf8Error) -> Diagnostic {
    let at = e.valid_up_to();
    // The lossy text is byte-identical up to `at`, so the span stays true.
    let text: Arc<str> = String::from_utf8_lossy(bytes).into();
    let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
    let bad = e.error_len().unwrap_or(bytes.len() - at);
    Diagnostic::at(
        display,
        text,
        Some(at..at + '\u{fffd}'.len_utf8()),
        format!(
            "the job file is not UTF-8: line {line}, byte offset {at} (0x{:02x})",
            bytes[at.min(bytes.len() - 1)]
        ),
    )
    .with_hint(format!(
        "TOML files are UTF-8; re-save the file as UTF-8 (the {bad} bad byte(s) are shown as \u{fffd})"
    ))
}

/// Byte range of the value at `key_path` in TOML `text`.
pub fn span_of(text: &str, key_path: &[&str]) -> Option<std::ops::Range<usize>> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut span = None;
    let mut keys = key_path.iter().peekable();
    while let Some(key) = keys.next() {
        let (_, mut value) = table.iter().find(|(k, _)| k.get_ref().as_ref() == *key)?;
        span = Some(value.span());
        // A number after an array's key is an element index, so an error can
        // point at the one bad component (`position_mm`, "1").
        while let (DeValue::Array(items), Some(i)) = (
            value.get_ref(),
            keys.peek().and_then(|k| k.parse::<usize>().ok()),
        ) {
            let Some(item) = items.get(i) else {
                return span;
            };
            keys.next();
            value = item;
            span = Some(value.span());
        }
        if keys.peek().is_some() {
            match value.get_ref() {
                DeValue::Table(t) => table = t,
                _ => return span,
            }
        }
    }
    span
}

/// Turns a toml/serde error into a diagnostic with a hint.
fn toml_error(file: &str, text: &Arc<str>, e: &toml::de::Error) -> Diagnostic {
    let message = e.message().trim().to_string();
    let mut d = Diagnostic::at(file, text.clone(), e.span(), first_line(&message));
    if let Some(hint) = hint_for(&message) {
        d = d.with_hint(hint);
    }
    d
}

fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or(s).to_string()
}

/// Hints for serde's standard messages: unknown keys get the nearest valid
/// key, missing keys say what to add.
fn hint_for(message: &str) -> Option<String> {
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (word, tail) = rest.split_once('`')?;
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        return Some(match nearest(word, expected.iter().copied()) {
            Some(best) => format!("did you mean `{best}`?"),
            None => format!("valid keys here: {}", expected.join(", ")),
        });
    }
    if let Some(rest) = message.strip_prefix("unknown variant `") {
        let (word, tail) = rest.split_once('`')?;
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        return Some(match nearest(word, expected.iter().copied()) {
            Some(best) => format!("did you mean `{best}`?"),
            None => format!("expected one of: {}", expected.join(", ")),
        });
    }
    if let Some(rest) = message.strip_prefix("missing field `") {
        let (word, _) = rest.split_once('`')?;
        return Some(match word {
            "mesh" => "add `mesh = \"path/to/object.obj\"` under [object]".into(),
            "file" => "add `file = \"path/to/pattern.svg\"` under [pattern]".into(),
            "object" => "add an [object] table with `mesh = \"…\"`".into(),
            "pattern" => "add a [pattern] table with `file = \"…\"`".into(),
            other => format!("add the key `{other}`"),
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses `text` as a job in `<tmp>/jobs/`, next to `<tmp>/examples/`
    /// holding the files MINIMAL names.
    fn parse(text: &str) -> Result<JobFile, Diagnostic> {
        let root = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(root.path().join("jobs")).unwrap();
        std::fs::create_dir_all(root.path().join("examples")).unwrap();
        std::fs::write(root.path().join("examples/rabbit.obj"), "v 0 0 0\n").unwrap();
        std::fs::write(root.path().join("examples/smiley.svg"), "<svg/>").unwrap();
        JobFile::parse("job.toml".into(), root.path().join("jobs"), text.into())
    }

    const MINIMAL: &str = "[object]\nmesh = \"../examples/rabbit.obj\"\n[pattern]\nfile = \"../examples/smiley.svg\"\n";

    #[test]
    fn unknown_key_names_nearest_valid_key_and_line() {
        let text = format!("{MINIMAL}spacing = 2.0\n");
        let d = parse(&text).unwrap_err();
        assert_eq!(d.line_col(), Some((5, 1)), "{d}");
        assert_eq!(d.hint.as_deref(), Some("did you mean `spacing_mm`?"), "{d}");
        assert!(d.message.contains("unknown field `spacing`"), "{d}");
    }

    #[test]
    fn syntax_error_has_line_and_column() {
        let d = parse("[object]\nmesh = \"x.obj\n").unwrap_err();
        assert_eq!(d.line_col().map(|p| p.0), Some(2), "{d}");
    }

    #[test]
    fn missing_key_says_what_to_add() {
        let d = parse("[object]\n[pattern]\nfile = \"a.svg\"\n").unwrap_err();
        assert!(d.hint.unwrap().contains("mesh ="));
    }

    #[test]
    fn unknown_enum_value_suggests_variant() {
        let text = format!("{MINIMAL}[path]\norder = \"shortst\"\n");
        let d = parse(&text).unwrap_err();
        assert_eq!(d.hint.as_deref(), Some("did you mean `shortest`?"), "{d}");
        assert_eq!(d.line_col(), Some((6, 9)), "{d}");
    }

    #[test]
    fn span_of_finds_nested_values() {
        let text = "[placement]\nsize_mm = -3\nanchor = { point_mm = [1, 2, 3] }\n";
        assert_eq!(
            &text[span_of(text, &["placement", "size_mm"]).unwrap()],
            "-3"
        );
        assert_eq!(
            &text[span_of(text, &["placement", "anchor", "point_mm"]).unwrap()],
            "[1, 2, 3]"
        );
    }

    #[test]
    fn missing_file_names_the_resolved_path() {
        let text = MINIMAL.replace("smiley.svg", "nope.svg");
        let d = parse(&text).unwrap_err();
        assert!(
            d.message.contains("file not found: `../examples/nope.svg`"),
            "{d}"
        );
        assert!(d.message.contains("examples/nope.svg)"), "{d}");
        assert_eq!(d.line_col(), Some((4, 8)), "{d}");
    }

    #[test]
    fn negative_size_points_at_the_value() {
        let text = format!("{MINIMAL}[placement]\nsize_mm = -40\n");
        let d = parse(&text).unwrap_err();
        assert!(
            d.message.contains("`placement.size_mm` is negative (-40)"),
            "{d}"
        );
        assert_eq!(d.line_col(), Some((6, 11)), "{d}");
    }

    #[test]
    fn execute_range_error_points_at_the_nested_value() {
        let text = format!("{MINIMAL}[execute.sim.pen]\nstiffness_n_mm = -1\n");
        let d = parse(&text).unwrap_err();
        assert!(
            d.message
                .contains("execute.sim.pen.stiffness_n_mm must be finite and > 0"),
            "{d}"
        );
        assert_eq!(d.line_col(), Some((6, 18)), "{d}");
    }

    #[test]
    fn two_pose_sources_are_refused() {
        let text = format!(
            "{MINIMAL}[pose.fixed]\nposition_mm = [0, 0, 0]\nquaternion = [1, 0, 0, 0]\n[pose.inline]\nposition_mm = [0, 0, 0]\nquaternion = [1, 0, 0, 0]\n"
        );
        let d = parse(&text).unwrap_err();
        assert!(d.message.contains("given twice"), "{d}");
    }

    #[test]
    fn schema_directive_comment_is_accepted() {
        let text = format!("#:schema ../schemas/job.schema.json\n{MINIMAL}");
        parse(&text).unwrap();
    }
}
