//! Diagnostics for bad input: `file:line:column`, the offending text with a
//! caret underline, and a hint on what to do.
//!
//! ```text
//! error: unknown key `spacing` in [pattern]
//!   --> jobs/rabbit.toml:7:1
//!    |
//!  7 | spacing = 1.0
//!    | ^^^^^^^
//!    = hint: did you mean `spacing_mm`?
//! ```

use std::fmt;
use std::ops::Range;
use std::sync::Arc;

/// A problem with an input file, located as precisely as we can.
#[derive(Clone, Debug)]
pub struct Diagnostic {
    /// The file, as the user named it (relative paths stay relative).
    pub file: String,
    /// The file's text, when the place is a byte range in it.
    pub text: Option<Arc<str>>,
    /// Byte range of the offending text.
    pub span: Option<Range<usize>>,
    /// What is wrong.
    pub message: String,
    /// What to do about it.
    pub hint: Option<String>,
}

impl Diagnostic {
    /// A diagnostic about a whole file (no position).
    pub fn file(file: impl Into<String>, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            file: file.into(),
            text: None,
            span: None,
            message: message.into(),
            hint: None,
        }
    }

    /// A diagnostic at `span` of `text`.
    pub fn at(
        file: impl Into<String>,
        text: Arc<str>,
        span: Option<Range<usize>>,
        message: impl Into<String>,
    ) -> Diagnostic {
        Diagnostic {
            file: file.into(),
            text: Some(text),
            span,
            message: message.into(),
            hint: None,
        }
    }

    /// Adds a hint.
    pub fn with_hint(mut self, hint: impl Into<String>) -> Diagnostic {
        self.hint = Some(hint.into());
        self
    }

    /// 1-based line and column (in characters) of the span's start.
    pub fn line_col(&self) -> Option<(usize, usize)> {
        let text = self.text.as_deref()?;
        let start = self.span.as_ref()?.start.min(text.len());
        Some(line_col(text, start))
    }
}

/// 1-based line and column of byte offset `at` in `text`.
pub fn line_col(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..floor_char_boundary(text, at)];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

fn floor_char_boundary(text: &str, mut at: usize) -> usize {
    at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "error: {}", self.message)?;
        match (self.text.as_deref(), self.span.clone()) {
            (Some(text), Some(span)) => write_snippet(f, &self.file, text, span)?,
            _ => writeln!(f, "  --> {}", self.file)?,
        }
        if let Some(hint) = &self.hint {
            writeln!(f, "   = hint: {hint}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostic {}

fn write_snippet(
    f: &mut fmt::Formatter<'_>,
    file: &str,
    text: &str,
    span: Range<usize>,
) -> fmt::Result {
    let start = floor_char_boundary(text, span.start);
    let (line, col) = line_col(text, start);
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let source_line = text[line_start..line_end].trim_end_matches('\r');
    let end = floor_char_boundary(text, span.end.max(start)).min(line_end);
    let width = text[start..end].chars().count().max(1);
    let gutter = line.to_string().len();
    writeln!(f, "{:gutter$}--> {file}:{line}:{col}", "")?;
    writeln!(f, "{:gutter$} |", "")?;
    writeln!(f, "{line} | {source_line}")?;
    let pad: String = source_line
        .chars()
        .take(col - 1)
        .map(|c| if c == '\t' { '\t' } else { ' ' })
        .collect();
    writeln!(f, "{:gutter$} | {pad}{}", "", "^".repeat(width))
}

/// The candidate closest to `word` by edit distance, if it is close enough
/// to be a plausible typo.
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (strsim::damerau_levenshtein(word, c), c))
        .filter(|&(d, c)| {
            d <= (c.len().max(word.len()) / 2).max(2) || c.starts_with(word) || word.starts_with(c)
        })
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_location_snippet_and_hint() {
        let text: Arc<str> = "[pattern]\nfile = \"a.svg\"\nspacing = 1.0\n".into();
        let d = Diagnostic::at(
            "jobs/x.toml",
            text,
            Some(25..32),
            "unknown key `spacing` in [pattern]",
        )
        .with_hint("did you mean `spacing_mm`?");
        let s = d.to_string();
        assert_eq!(d.line_col(), Some((3, 1)));
        assert!(s.contains("--> jobs/x.toml:3:1"), "{s}");
        assert!(s.contains("3 | spacing = 1.0"), "{s}");
        assert!(s.contains("  | ^^^^^^^\n"), "{s}");
        assert!(s.contains("hint: did you mean `spacing_mm`?"), "{s}");
    }

    #[test]
    fn columns_count_characters_not_bytes() {
        assert_eq!(line_col("a = \"ä\" x", 9), (1, 9));
    }

    #[test]
    fn nearest_finds_typos_and_rejects_strangers() {
        let keys = ["file", "spacing_mm", "tolerance_mm"];
        assert_eq!(nearest("spacing", keys), Some("spacing_mm"));
        assert_eq!(nearest("tolerence_mm", keys), Some("tolerance_mm"));
        assert_eq!(nearest("zebra", keys), None);
    }
}
