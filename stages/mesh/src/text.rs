//! Byte-level helpers shared by the text parsers (OBJ, ASCII STL, ASCII PLY).
//! They work on bytes rather than `str` so that a stray non-UTF-8 byte in a
//! comment does not reject the file, and so that every token knows its line
//! and column for error messages.

use crate::error::MeshError;

/// One whitespace-separated token with its 1-based line and column.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Token<'a> {
    pub text: &'a [u8],
    pub line: usize,
    pub column: usize,
}

impl Token<'_> {
    /// The token as text for messages (lossy for non-UTF-8 bytes).
    pub fn show(&self) -> String {
        String::from_utf8_lossy(self.text).into_owned()
    }

    /// A syntax error at this token.
    pub fn error(&self, problem: impl Into<String>, hint: &'static str) -> MeshError {
        MeshError::Syntax {
            line: self.line,
            column: self.column,
            text: self.show(),
            problem: problem.into(),
            hint,
        }
    }

    /// The token as a floating-point number (any form Rust's `f64` parser
    /// accepts, including `nan` and `inf`, which callers reject with a
    /// vertex-specific message).
    pub fn f64(&self, hint: &'static str) -> Result<f64, MeshError> {
        parse_f64(self.text).ok_or_else(|| self.error("not a number", hint))
    }

    /// The token as a signed integer.
    pub fn i64(&self, hint: &'static str) -> Result<i64, MeshError> {
        parse_i64(self.text).ok_or_else(|| self.error("not an integer", hint))
    }
}

/// Parses a decimal floating-point number.
pub(crate) fn parse_f64(t: &[u8]) -> Option<f64> {
    std::str::from_utf8(t).ok()?.parse().ok()
}

/// Parses an optionally signed decimal integer that fits in `i64`.
pub(crate) fn parse_i64(t: &[u8]) -> Option<i64> {
    let (neg, digits) = match t {
        [b'-', rest @ ..] => (true, rest),
        [b'+', rest @ ..] => (false, rest),
        _ => (false, t),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut v: i64 = 0;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        v = v * 10 + i64::from(d - b'0');
    }
    Some(if neg { -v } else { v })
}

/// The tokens of one line (`line` is 1-based, `bytes` the line without its
/// newline).
pub(crate) fn line_tokens(bytes: &[u8], line: usize) -> impl Iterator<Item = Token<'_>> {
    let mut pos = 0;
    std::iter::from_fn(move || {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if pos == bytes.len() {
            return None;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        Some(Token {
            text: &bytes[start..pos],
            line,
            column: start + 1,
        })
    })
}

/// The lines of a file with their 1-based numbers (a trailing `\r` is kept
/// as whitespace, so CRLF files work).
pub(crate) fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    bytes.split(is_newline).enumerate().map(|(i, l)| (i + 1, l))
}

fn is_newline(b: &u8) -> bool {
    *b == b'\n'
}

/// All tokens of a text, across lines.
pub(crate) struct Tokens<'a> {
    len: usize,
    lines: std::slice::Split<'a, u8, fn(&u8) -> bool>,
    current: Vec<Token<'a>>,
    next: usize,
    /// Number of the line `current` came from.
    line: usize,
}

impl<'a> Tokens<'a> {
    /// Tokens of `bytes`, whose first line is numbered `first_line`.
    pub fn new(bytes: &'a [u8], first_line: usize) -> Tokens<'a> {
        let split: fn(&u8) -> bool = is_newline;
        Tokens {
            len: bytes.len(),
            lines: bytes.split(split),
            current: Vec::new(),
            next: 0,
            line: first_line - 1,
        }
    }

    /// Bytes of the whole text.
    pub fn len(&self) -> usize {
        self.len
    }

    /// The next token, or `None` at the end of the text.
    pub fn next_token(&mut self) -> Option<Token<'a>> {
        while self.next == self.current.len() {
            let l = self.lines.next()?;
            self.line += 1;
            self.current.clear();
            self.current.extend(line_tokens(l, self.line));
            self.next = 0;
        }
        self.next += 1;
        Some(self.current[self.next - 1])
    }

    /// The next token, or an error naming the last line when the text ends.
    pub fn expect(&mut self, what: &str, hint: &'static str) -> Result<Token<'a>, MeshError> {
        let last = self.line.max(1);
        self.next_token().ok_or_else(|| MeshError::Syntax {
            line: last,
            column: 1,
            text: String::new(),
            problem: format!("the file ends where {what} was expected"),
            hint,
        })
    }

    /// Drops the rest of the current line (e.g. an STL solid's name).
    pub fn skip_line(&mut self) {
        self.next = self.current.len();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_carry_line_and_column() {
        let mut t = Tokens::new(b"a bb\n\n  ccc\r\nd", 1);
        let got: Vec<(String, usize, usize)> = std::iter::from_fn(|| t.next_token())
            .map(|k| (k.show(), k.line, k.column))
            .collect();
        assert_eq!(
            got,
            vec![
                ("a".into(), 1, 1),
                ("bb".into(), 1, 3),
                ("ccc".into(), 3, 3),
                ("d".into(), 4, 1)
            ]
        );
    }

    #[test]
    fn integers_parse_strictly() {
        assert_eq!(parse_i64(b"-12"), Some(-12));
        assert_eq!(parse_i64(b"+7"), Some(7));
        assert_eq!(parse_i64(b"1.0"), None);
        assert_eq!(parse_i64(b"-"), None);
        assert_eq!(parse_i64(b"9999999999999999999"), None);
    }
}
