//! The one error type of the language: where (file, line, column, the line itself), what went
//! wrong in a user's words, and how to fix it.
//!
//! Owns: locating a byte span in the text and rendering `file:line:col` with a caret. May not
//! touch: parsing or compiling (they build diagnostics, this module only shows them).

use super::ast::Span;
use serde::Serialize;
use std::fmt;

/// An error in a `.jam` file (or in a command-line override).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Diagnostic {
    /// The file as the user named it (or `--set`/`--sweep` for command-line values).
    pub file: String,
    /// The offending bytes.
    pub span: Span,
    /// Line of the span's start, 1-based.
    pub line: usize,
    /// Column of the span's start in characters, 1-based.
    pub column: usize,
    /// The text of that line, without its newline.
    pub line_text: String,
    /// What is wrong, in a user's words.
    pub message: String,
    /// How to fix it, if there is something to say.
    pub hint: Option<String>,
}

impl Diagnostic {
    /// A diagnostic at `span` of `source` (`span` is clamped to the text and to char
    /// boundaries, so any span is safe).
    pub fn new(file: &str, source: &str, span: Span, message: impl Into<String>) -> Self {
        let start = floor_char_boundary(source, span.start.min(source.len()));
        let end = floor_char_boundary(source, span.end.clamp(start, source.len()));
        let line_start = source[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = source[start..]
            .find('\n')
            .map_or(source.len(), |i| start + i);
        let line = source[..start].matches('\n').count() + 1;
        let column = source[line_start..start].chars().count() + 1;
        let line_text = source[line_start..line_end]
            .trim_end_matches('\r')
            .to_string();
        Diagnostic {
            file: file.to_string(),
            span: Span::new(start, end),
            line,
            column,
            line_text,
            message: message.into(),
            hint: None,
        }
    }

    /// The same diagnostic with a `help:` line.
    pub fn with_hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }

    /// Renders the diagnostic as the user sees it:
    ///
    /// ```text
    /// error: expected a stop condition such as 'phi = 0.63' or 'p < 1 Pa'
    ///  --> run.jam:3:28
    ///   |
    /// 3 |     compress rate 5/s until ;
    ///   |                             ^
    ///   = help: …
    /// ```
    pub fn render(&self) -> String {
        let number = self.line.to_string();
        let pad = " ".repeat(number.len());
        let shown: String = self
            .line_text
            .chars()
            .map(|c| if c.is_control() { ' ' } else { c })
            .collect();
        // The caret covers the span on its first line (at least one character).
        let span_chars = {
            let on_line = self
                .line_text
                .chars()
                .count()
                .saturating_sub(self.column - 1);
            let len = self.span.end.saturating_sub(self.span.start);
            len.min(on_line).max(1)
        };
        let mut out = format!(
            "error: {}\n{pad}--> {}:{}:{}\n{pad} |\n{number} | {shown}\n{pad} | {}{}\n",
            self.message,
            self.file,
            self.line,
            self.column,
            " ".repeat(self.column - 1),
            "^".repeat(span_chars)
        );
        if let Some(hint) = &self.hint {
            out.push_str(&format!("{pad} = help: {hint}\n"));
        }
        out
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

/// The largest char boundary at or below `i`.
fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The known name closest to `name` (Levenshtein distance at most 1/3 of its length, at
/// least 1), for "did you mean" hints.
pub fn closest<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    known
        .into_iter()
        .map(|k| (edit_distance(&name.to_lowercase(), &k.to_lowercase()), k))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, k)| (*d, *k)) // ties go to the alphabetically first: deterministic
        .map(|(_, k)| k)
}

/// Levenshtein distance in characters.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_line_and_column_and_draws_the_caret() {
        let src = "experiment \"x\"\npath {\n    compress rate 5/s until ;\n}\n";
        let at = src.find(";\n}").unwrap();
        let d = Diagnostic::new(
            "a.jam",
            src,
            Span::new(at, at + 1),
            "expected a stop condition",
        )
        .with_hint("write 'until jammed'");
        assert_eq!((d.line, d.column), (3, 29));
        let r = d.render();
        assert!(r.contains("--> a.jam:3:29"), "{r}");
        assert!(r.contains("3 |     compress rate 5/s until ;\n"), "{r}");
        assert!(r.contains(&format!("  | {}^\n", " ".repeat(28))), "{r}");
        assert!(r.contains("= help: write 'until jammed'"), "{r}");
    }

    #[test]
    fn out_of_range_and_mid_character_spans_are_safe() {
        let src = "µµµ";
        let d = Diagnostic::new("a", src, Span::new(1, 999), "m");
        assert_eq!((d.line, d.column), (1, 1));
        let d = Diagnostic::new("a", "", Span::new(5, 9), "m");
        assert_eq!((d.line, d.column), (1, 1));
        let _ = d.render();
    }

    #[test]
    fn suggests_the_closest_key() {
        let keys = ["friction", "kn", "ks", "damping", "density_scale"];
        assert_eq!(closest("frction", keys), Some("friction"));
        assert_eq!(closest("dampin", keys), Some("damping"));
        assert_eq!(closest("zzzzzz", keys), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
