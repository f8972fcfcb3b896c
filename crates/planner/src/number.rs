//! Lenient reading of the numbers that LLMs write.

use deligrasp_core::printable::number;

use crate::re;

/// A number read from free text.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Reading {
    /// The value (midpoint for a range).
    pub value: f64,
    /// The text after the number (and after a range's second number).
    pub rest: String,
    /// Notes about liberties taken (range midpoint, decimal comma).
    pub warnings: Vec<String>,
}

/// Why no number could be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NumberError {
    /// The text holds no number.
    NotFound,
    /// The text spells or overflows to NaN or infinity.
    NonFinite,
}

/// Unicode minus signs become ASCII `-` so that `−5` is read as negative
/// (and then rejected by range checks) instead of being silently read as 5.
fn normalise(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '\u{2212}' | '\u{FE63}' | '\u{FF0D}' => '-',
            _ => c,
        })
        .collect()
}

/// Reads one number starting at the first match of [`re::NUMBER`] in `text`.
fn read_one(text: &str) -> Option<(f64, usize, usize, Vec<String>)> {
    let m = re::NUMBER.find(text)?;
    let mut warnings = Vec::new();
    let mut digits: String = m.as_str().replace(',', "");
    let mut end = m.end();
    let after = text.get(end..).unwrap_or("");
    // A decimal comma ("0,5") cannot be a thousands separator with 1-2 digits.
    if !m.as_str().contains(',') && !m.as_str().contains('.') {
        if let Some(frac) = decimal_comma(after) {
            digits.push('.');
            digits.push_str(frac);
            end += frac.len() + 1;
            warnings.push(format!(
                "read decimal comma in {:?}",
                text.get(m.start()..end).unwrap_or("")
            ));
        }
    }
    let mut value: f64 = digits.parse().ok()?;
    if let Some(c) = re::TIMES_TEN.captures(text.get(end..).unwrap_or("")) {
        if let (Some(all), Some(exp)) = (c.get(0), c.get(1)) {
            if let Ok(e) = exp.as_str().parse::<i32>() {
                value *= 10f64.powi(e);
                end += all.end();
            }
        }
    }
    Some((value, m.start(), end, warnings))
}

/// Returns the fraction digits of a decimal comma at the start of `after`.
fn decimal_comma(after: &str) -> Option<&str> {
    let rest = after.strip_prefix(',')?;
    let n = rest.bytes().take_while(u8::is_ascii_digit).count();
    if (1..=2).contains(&n) {
        rest.get(..n)
    } else {
        None
    }
}

/// Reads the first number in `text`: `5`, `5.0 g`, `~5`, `≈ 5`,
/// `approximately 150 grams`, `1,000`, `5e2`, `5 x 10^2`, `200-300` and
/// `200 to 300` (midpoint, with a warning), and `−5` (negative).
pub(crate) fn read_number(text: &str) -> Result<Reading, NumberError> {
    let text = normalise(text);
    let Some((first, start, end, mut warnings)) = read_one(&text) else {
        return Err(if re::NON_FINITE.is_match(&text) {
            NumberError::NonFinite
        } else {
            NumberError::NotFound
        });
    };
    // A non-finite word before the number ("NaN (about 5)") still poisons it.
    if re::NON_FINITE.is_match(text.get(..start).unwrap_or("")) {
        return Err(NumberError::NonFinite);
    }
    let mut value = first;
    let mut end = end;
    let after = text.get(end..).unwrap_or("");
    if let Some(sep) = re::RANGE_SEP.find(after) {
        let sep_text = sep.as_str().trim().to_ascii_lowercase();
        let before = text.get(..start).unwrap_or("").to_ascii_lowercase();
        // "and" only forms a range after "between"; elsewhere it joins clauses.
        let and_ok = sep_text != "and" || before.trim_end().ends_with("between");
        let tail = after.get(sep.end()..).unwrap_or("");
        if and_ok {
            if let Some((second, s2, e2, w2)) = read_one(tail) {
                if s2 == 0 {
                    value = (first + second) / 2.0;
                    warnings.extend(w2);
                    warnings.push(format!(
                        "read range {}-{} as its midpoint {}",
                        number(first),
                        number(second),
                        number(value)
                    ));
                    end += sep.end() + e2;
                }
            }
        }
    }
    if !value.is_finite() {
        return Err(NumberError::NonFinite);
    }
    Ok(Reading {
        value,
        rest: text.get(end..).unwrap_or("").to_string(),
        warnings,
    })
}

/// Lowercased text right after a number, for unit detection.
pub(crate) fn unit_text(rest: &str) -> String {
    rest.trim_start()
        .chars()
        .take(24)
        .collect::<String>()
        .to_lowercase()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(s: &str) -> f64 {
        read_number(s).map(|r| r.value).unwrap_or(f64::NAN)
    }

    #[test]
    fn lenient_forms() {
        assert_eq!(v("5"), 5.0);
        assert_eq!(v(" of 5.0 g"), 5.0);
        assert_eq!(v("~5"), 5.0);
        assert_eq!(v("≈ 5"), 5.0);
        assert_eq!(v("approximately 150 grams"), 150.0);
        assert_eq!(v("1,000"), 1000.0);
        assert_eq!(v("5e2"), 500.0);
        assert_eq!(v("5 x 10^2"), 500.0);
        assert_eq!(v("200-300"), 250.0);
        assert_eq!(v("200 to 300"), 250.0);
        assert_eq!(v("200 – 300"), 250.0);
        assert_eq!(v("between 2 and 4 mm"), 3.0);
        assert_eq!(v("2 and 4"), 2.0);
        assert_eq!(v("\u{2212}5"), -5.0);
        assert_eq!(v("0,5"), 0.5);
        assert_eq!(v("5e-2"), 0.05);
        assert_eq!(read_number("none"), Err(NumberError::NotFound));
        assert_eq!(read_number("NaN"), Err(NumberError::NonFinite));
        assert_eq!(read_number("1e999"), Err(NumberError::NonFinite));
        assert_eq!(read_number("inf"), Err(NumberError::NonFinite));
    }
}
