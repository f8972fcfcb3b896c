//! Text made safe to show: control characters escaped, so that a description, an LLM's
//! answer or a file name cannot move the cursor, recolour or clear a terminal, or retitle
//! its window; and, in [`for_display`], secrets redacted.
//!
//! Escaped are the C0 controls (U+0000 to U+001F) except newline and tab, DEL (U+007F)
//! and the C1 controls (U+0080 to U+009F, which some terminals obey as ESC sequences),
//! so every escape sequence loses its ESC. Text gets Rust's notation, as `{:?}` writes
//! it: `\u{1b}`; JSON text gets JSON's: `\u001b`.
//!
//! ```
//! use deligrasp_core::printable::{escape_controls, escape_controls_json};
//! assert_eq!(escape_controls("\u{1b}[31mred\u{1b}[0m\n"), "\\u{1b}[31mred\\u{1b}[0m\n");
//! assert_eq!(escape_controls_json("\"\u{9b}2J\""), "\"\\u009b2J\"");
//! ```

use std::borrow::Cow;
use std::fmt::Write as _;

/// Whether `c` is escaped: C0 but newline and tab, DEL, C1.
fn is_escaped(c: char) -> bool {
    c.is_control() && c != '\n' && c != '\t'
}

/// `text` with each escaped character replaced by `notation(c)`.
fn escape_with(text: &str, escape: impl Fn(&mut String, char)) -> Cow<'_, str> {
    if !text.chars().any(is_escaped) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 16);
    for c in text.chars() {
        if is_escaped(c) {
            escape(&mut out, c);
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// `text` for a terminal or a message: each control character but newline and tab as
/// `\u{XX}`.
pub fn escape_controls(text: &str) -> Cow<'_, str> {
    escape_with(text, |out, c| {
        let _ = write!(out, "\\u{{{:x}}}", c as u32);
    })
}

/// Serialised JSON for a terminal: the control characters a JSON writer leaves raw (DEL
/// and C1; serde_json escapes only C0) as `\u00XX`. Outside strings, JSON has no control
/// characters but whitespace, so the document stays valid and decodes to the same text.
pub fn escape_controls_json(json: &str) -> Cow<'_, str> {
    escape_with(json, |out, c| {
        if c == '\r' {
            // Whitespace between tokens (serde_json escapes it inside strings).
            out.push(c);
        } else {
            let _ = write!(out, "\\u{:04x}", c as u32);
        }
    })
}

/// Text as the process shows it, on a terminal, in a message or an exception: secrets
/// redacted ([`crate::secret::redact`]), then control characters escaped
/// ([`escape_controls`]). Every printed line goes through here.
///
/// ```
/// use deligrasp_core::printable::for_display;
/// assert_eq!(for_display("bell\u{7}"), "bell\\u{7}");
/// ```
pub fn for_display(text: &str) -> Cow<'_, str> {
    match crate::secret::redact(text) {
        Cow::Borrowed(t) => escape_controls(t),
        Cow::Owned(t) => Cow::Owned(escape_controls(&t).into_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_text_is_borrowed() {
        assert!(matches!(
            escape_controls("a plain line\twith a tab\n"),
            Cow::Borrowed(_)
        ));
    }

    #[test]
    fn c0_del_and_c1_are_escaped() {
        assert_eq!(
            escape_controls("\u{0}\r\u{7}\u{1b}]0;title\u{7}\u{7f}\u{85}\u{9b}"),
            "\\u{0}\\u{d}\\u{7}\\u{1b}]0;title\\u{7}\\u{7f}\\u{85}\\u{9b}"
        );
        // Printable non-ASCII is kept.
        assert_eq!(escape_controls("café ✓"), "café ✓");
    }

    #[test]
    fn json_stays_valid_and_decodes_to_the_same_text() {
        let value = "red\u{1b}[31m del\u{7f} csi\u{9b}2J";
        let json = serde_json::to_string_pretty(&serde_json::json!({ "t": value })).unwrap();
        let shown = escape_controls_json(&json);
        assert!(
            !shown.chars().any(|c| is_escaped(c) && c != '\r'),
            "{shown}"
        );
        let back: serde_json::Value = serde_json::from_str(&shown).unwrap();
        assert_eq!(back["t"], value);
    }
}
