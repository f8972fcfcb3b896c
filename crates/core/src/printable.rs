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

/// Significant digits [`number`] shows of a value that needs more than
/// [`EXACT_DIGITS`] to be written exactly.
const ROUNDED_DIGITS: usize = 6;
/// A value written exactly in at most this many significant digits is shown exactly.
const EXACT_DIGITS: usize = 10;

/// A number as messages and the command line show it: exactly when it takes at most 10
/// significant digits (as people and models write numbers), else rounded to 6 (the
/// leftovers of arithmetic); trailing zeros dropped; an exponent for the tiny (below
/// 1e-4) and the huge (1e6 and up), so that `5e-324` is `5e-324`, not its 330
/// characters. Non-finite values are `NaN`, `inf` and `-inf`.
///
/// ```
/// use deligrasp_core::printable::number;
/// assert_eq!(number(5e-324), "5e-324");
/// assert_eq!(number(0.1 + 0.2), "0.3");
/// assert_eq!(number(100_000.5), "100000.5");
/// assert_eq!(number(1e6), "1e6");
/// ```
pub fn number(value: f64) -> String {
    if value == 0.0 {
        return "0".to_string(); // -0.0 too
    }
    if !value.is_finite() {
        return value.to_string(); // NaN, inf, -inf
    }
    // The shortest text that reads back as `value`, in scientific form: "1.5e-3".
    let shortest = format!("{value:e}");
    let (mantissa, exponent) = shortest.split_once('e').unwrap_or((&shortest, "0"));
    let exponent: i32 = exponent.parse().unwrap_or(0);
    let exact = mantissa.chars().filter(char::is_ascii_digit).count();
    let digits = if exact <= EXACT_DIGITS {
        exact
    } else {
        ROUNDED_DIGITS
    };
    if (-4..6).contains(&exponent) {
        let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
        return trim_zeros(&format!("{value:.decimals$}")).to_string();
    }
    let decimals = digits.saturating_sub(1);
    let rounded = format!("{value:.decimals$e}");
    match rounded.split_once('e') {
        Some((mantissa, exponent)) => format!("{}e{exponent}", trim_zeros(mantissa)),
        None => rounded,
    }
}

/// `1.500` -> `1.5`, `2.000` -> `2`; text without a decimal point is kept.
fn trim_zeros(text: &str) -> &str {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_six_significant_digits_and_take_an_exponent_when_tiny_or_huge() {
        for (value, shown) in [
            (5e-324, "5e-324"),
            (4.9e-38, "4.9e-38"),
            (1e-30, "1e-30"),
            (-1e30, "-1e30"),
            (f64::MAX, "1.79769e308"),
            (1e6, "1e6"),
            (123_456.7, "123456.7"),
            (100_000.000_000_01, "100000"),
            (100_000.0, "100000"),
            (0.46063, "0.46063"),
            (1.0 / 3.0, "0.333333"),
            (0.0001, "0.0001"),
            (0.00009, "9e-5"),
            (-1.0, "-1"),
            (2.5, "2.5"),
            (-0.0, "0"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(number(value), shown, "{value:e}");
        }
        // Never long: the 330 characters of 5e-324 written out cannot come back.
        for exponent in -324..=308 {
            let value = 1.234_567_89 * 10f64.powi(exponent);
            assert!(number(value).len() <= 16, "{value:e}: {}", number(value));
        }
    }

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
