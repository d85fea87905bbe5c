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
        let file = printable(&self.file);
        writeln!(f, "error: {}", printable(&self.message))?;
        match (self.text.as_deref(), self.span.clone()) {
            (Some(text), Some(span)) => write_snippet(f, &file, text, span)?,
            _ => writeln!(f, "  --> {file}")?,
        }
        if let Some(hint) = &self.hint {
            writeln!(f, "   = hint: {}", printable(hint))?;
        }
        Ok(())
    }
}

/// Longest word (run without spaces, e.g. a quoted value) shown in a message.
const MAX_WORD: usize = 200;
/// Longest line shown in a message: well above the longest robodraw
/// writes (map's refusal with the largest size, the nearest anchor and the
/// split, ≈ 700 characters), so only a line of many short words a file
/// brought in is cut.
const MAX_LINE: usize = 2000;

/// `message` safe for a terminal: control characters (a binary file's bytes
/// quoted by a parser) escaped as `\xNN`, and long words and lines cut in
/// the middle with the count of what was cut. A job can hold a 50 MB
/// string, and messages quote values, so every message goes through this.
pub fn printable(message: &str) -> String {
    let lines: Vec<String> = message
        .split('\n')
        .map(|line| {
            let words: Vec<String> = escape(line).split(' ').map(|w| cut(w, MAX_WORD)).collect();
            cut(&words.join(" "), MAX_LINE)
        })
        .collect();
    lines.join("\n")
}

fn escape(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    for c in line.chars() {
        if c.is_control() && c != '\t' {
            out.push_str(&format!("\\x{:02x}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// `s` if it has at most `max` characters, else its start and end around
/// `…[N characters cut]…`.
fn cut(s: &str, max: usize) -> String {
    let n = s.chars().count();
    if n <= max {
        return s.to_string();
    }
    let (head, tail) = (max * 2 / 3, max / 4);
    let start: String = s.chars().take(head).collect();
    let end: String = s.chars().skip(n - tail).collect();
    format!("{start}…[{} characters cut]…{end}", n - head - tail)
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
    // Capped: past the cut in the shown line a caret has nothing to align to.
    let width = text[start..end].chars().take(MAX_WORD).count().max(1);
    let gutter = line.to_string().len();
    writeln!(f, "{:gutter$}--> {file}:{line}:{col}", "")?;
    writeln!(f, "{:gutter$} |", "")?;
    writeln!(f, "{line} | {}", printable(source_line))?;
    let pad: String = source_line
        .chars()
        .take((col - 1).min(MAX_LINE))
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
    fn binary_bytes_in_messages_are_escaped_and_long_values_cut() {
        let m = printable("header: `\u{0}\u{1b}[2Jply`\nnext");
        assert_eq!(m, "header: `\\x00\\x1b[2Jply`\nnext");
        let long = printable(&format!("units `{}` (expected mm)", "m".repeat(50_000_000)));
        assert!(long.len() < 300, "{long}");
        assert!(long.starts_with("units `mmm"), "{long}");
        assert!(long.ends_with("mmm` (expected mm)"), "{long}");
        assert!(long.contains("…[49999819 characters cut]…"), "{long}");
        let refusal =
            "at placement.size_mm = 120.0 pattern stroke 0 falls 4.10 mm outside chart 1; \
                       the largest size that fits at this anchor is placement.size_mm = 99.4; "
                .repeat(5);
        assert_eq!(
            printable(&refusal),
            refusal,
            "a long message of words is whole"
        );
        let spaced = printable(&"ab ".repeat(1000));
        assert!(spaced.chars().count() < MAX_LINE + 40, "{spaced}");
    }

    #[test]
    fn a_huge_value_is_shown_once_and_cut() {
        let text: Arc<str> = format!("units = \"{}\"\n", "m".repeat(1_000_000)).into();
        let d = Diagnostic::at("job.toml", text, Some(8..1_000_010), "unknown variant")
            .with_hint(format!("not `{}`", "m".repeat(1_000_000)));
        let s = d.to_string();
        assert!(s.len() < 2000, "{} bytes: {s}", s.len());
        assert!(s.contains("--> job.toml:1:9"), "{s}");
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
