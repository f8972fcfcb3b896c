//! How a message names a setting the user can give: by its name in angle brackets,
//! `<width_mm>`, the name it has as a Python keyword, a config key and a JSON field. No
//! library message spells a command-line flag; each front end spells the setting in its
//! own words when it shows the message: the CLI as its flag (`--width-mm`), Python as
//! the keyword (`width_mm`).
//!
//! ```
//! use deligrasp_core::settings::{as_named, spell};
//! let message = "the width is unknown; give <width_mm>=W (or <mass_g> too)";
//! let flags = |name: &str| (name == "width_mm").then(|| "--width-mm".to_string());
//! assert_eq!(spell(message, flags), "the width is unknown; give --width-mm=W (or <mass_g> too)");
//! assert_eq!(spell(message, as_named), "the width is unknown; give width_mm=W (or mass_g too)");
//! assert_eq!(spell("key <redacted>", as_named), "key <redacted>");
//! ```

/// `message` with every `<name>` (a name of lowercase letters, digits and `_`) for which
/// `words` gives `Some` replaced by those words; other text, and names it gives `None`
/// for, stay as they are.
pub fn spell(message: &str, words: impl Fn(&str) -> Option<String>) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(open) = rest.find('<') {
        let (before, from) = rest.split_at(open);
        out.push_str(before);
        let name_len = from[1..]
            .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'))
            .unwrap_or(from.len() - 1);
        let name = &from[1..1 + name_len];
        let closed = from[1 + name_len..].starts_with('>');
        match (closed && !name.is_empty()).then(|| words(name)).flatten() {
            Some(spelled) => {
                out.push_str(&spelled);
                rest = &from[name_len + 2..];
            }
            None => {
                out.push('<');
                rest = &from[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

/// Every setting a message may name. Other bracketed words (`<redacted>`, `<think>`)
/// are text, not settings.
pub const NAMES: [&str; 23] = [
    "mass_g",
    "friction_coefficient",
    "k_n_per_m",
    "dx_mm",
    "width_mm",
    "strategy",
    "llm_base_url",
    "model",
    "api_key_env",
    "temperature",
    "json_mode",
    "max_tokens",
    "llm_timeout_s",
    "format",
    "variant",
    "samples",
    "no_cache",
    "refresh",
    "log_failure",
    "baud",
    "link",
    "port",
    "arm",
];

/// The setting's name itself, as Python and the config spell it; `None` for a word
/// that is not a setting.
pub fn as_named(name: &str) -> Option<String> {
    NAMES.contains(&name).then(|| name.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_whole_known_names_in_brackets_are_spelled() {
        let flag = |name: &str| (name == "max_tokens").then(|| "--max-tokens".to_string());
        assert_eq!(spell("raise <max_tokens>", flag), "raise --max-tokens");
        for untouched in [
            "a < b > c",
            "<think>x</think>",
            "<redacted>",
            "<max_tokens",
            "<Max_tokens>",
            "<>",
            "ends with <",
            "naïve <é>",
        ] {
            assert_eq!(spell(untouched, flag), untouched);
        }
        assert_eq!(
            spell("<max_tokens><max_tokens>!", flag),
            "--max-tokens--max-tokens!"
        );
    }
}
