//! Locating the answer inside an LLM response: think blocks, marker blocks,
//! markdown clean-up of single lines.

use crate::re;
use regex::Regex;

/// Longest excerpt of a line quoted in an error or warning.
const QUOTE_CHARS: usize = 200;

/// Shortens `line` for quoting, on a char boundary.
///
/// Control characters become spaces so a quoted line cannot break a log line
/// or send terminal escapes.
pub(crate) fn quote(line: &str) -> String {
    let line = line.trim();
    let mut s: String = line
        .chars()
        .take(QUOTE_CHARS)
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    if line.chars().count() > QUOTE_CHARS {
        s.push('…');
    }
    s
}

/// Removes `<think>…</think>` (and `<thinking>`, `<reasoning>`) blocks.
///
/// Reasoning models often echo the template while thinking, so nothing inside
/// a think block may be taken as the answer. An orphan closing tag (servers
/// that strip the opening tag) hides everything before it; an unclosed
/// opening tag hides everything after it.
pub(crate) fn strip_think(text: &str) -> String {
    let mut kept: Vec<(usize, usize)> = Vec::new();
    let mut inside = false;
    let mut last = 0;
    for c in re::THINK_TAG.captures_iter(text) {
        let (Some(tag), closing) = (c.get(0), c.get(1).is_some_and(|m| !m.as_str().is_empty()))
        else {
            continue;
        };
        if closing {
            if !inside {
                kept.clear();
            }
            inside = false;
            last = tag.end();
        } else if !inside {
            kept.push((last, tag.start()));
            inside = true;
        }
    }
    if !inside {
        kept.push((last, text.len()));
    }
    kept.iter()
        .filter_map(|&(a, b)| text.get(a..b))
        .collect::<Vec<_>>()
        .join("\n")
}

/// One marker-delimited block of the response.
#[derive(Debug, Clone)]
pub(crate) struct Block<'a> {
    /// Text between the start marker and the end marker (or what ends it).
    pub body: &'a str,
    /// Whether an end marker closed the block.
    pub terminated: bool,
}

/// Finds every block opened by `start`, closed by the next `end` or cut short
/// by the next `start` or the end of the text.
pub(crate) fn blocks<'a>(text: &'a str, start: &Regex, end: &Regex) -> Vec<Block<'a>> {
    let starts: Vec<(usize, usize)> = start
        .find_iter(text)
        .map(|m| (m.start(), m.end()))
        .collect();
    let mut out = Vec::new();
    for (i, &(_, body_start)) in starts.iter().enumerate() {
        let next_start = starts.get(i + 1).map_or(text.len(), |s| s.0);
        let rest = text.get(body_start..next_start).unwrap_or("");
        match end.find(rest) {
            Some(m) => out.push(Block {
                body: rest.get(..m.start()).unwrap_or(""),
                terminated: true,
            }),
            None => out.push(Block {
                body: rest,
                terminated: false,
            }),
        }
    }
    out
}

/// A line of a block with markdown removed.
#[derive(Debug, Clone)]
pub(crate) struct Line {
    /// The line as the model wrote it, for quoting in errors.
    pub raw: String,
    /// Bullets, emphasis, code marks and `[optional]` removed; spaces collapsed.
    pub text: String,
}

/// Cleans one line; `None` for blank lines and code-fence lines.
pub(crate) fn clean_line(raw: &str) -> Option<Line> {
    let trimmed = raw.trim();
    if trimmed.is_empty() || trimmed.starts_with("```") || trimmed.starts_with("~~~") {
        return None;
    }
    let mut s: String = trimmed
        .replace("**", "")
        .replace("__", "")
        .chars()
        .filter(|&c| c != '`')
        .map(|c| match c {
            '\u{2018}' | '\u{2019}' | '\u{02BC}' => '\'',
            '\u{201C}' | '\u{201D}' => '"',
            '\u{00A0}' | '\u{2009}' | '\u{202F}' => ' ',
            _ => c,
        })
        .collect();
    // Bullets can nest ("- * text") and italics can wrap the whole line.
    loop {
        let t = s.trim_start();
        let next = if let Some(m) = re::BULLET.find(t) {
            t.get(m.end()..).unwrap_or("").to_string()
        } else if let Some(m) = re::OPTIONAL_TAG.find(t) {
            t.get(m.end()..).unwrap_or("").to_string()
        } else {
            t.trim_matches(|c| c == '*' || c == '_').to_string()
        };
        if next == s {
            break;
        }
        s = next;
    }
    let text = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if text.is_empty() {
        return None;
    }
    Some(Line {
        raw: trimmed.to_string(),
        text,
    })
}

/// The cleaned, non-blank lines of a block.
pub(crate) fn lines(body: &str) -> Vec<Line> {
    body.lines().filter_map(clean_line).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn think_blocks() {
        assert_eq!(strip_think("a<think>b</think>c").replace('\n', ""), "ac");
        assert_eq!(strip_think("hidden</think>shown").trim(), "shown");
        assert_eq!(strip_think("shown<think>never closed").trim(), "shown");
        assert_eq!(
            strip_think("x<THINKING>y</thinking>z").replace('\n', ""),
            "xz"
        );
    }

    #[test]
    fn cleaning() {
        let c = |s: &str| clean_line(s).map(|l| l.text);
        assert_eq!(
            c("* **This is a complete grasp.**").as_deref(),
            Some("This is a complete grasp.")
        );
        assert_eq!(c("• This is").as_deref(), Some("This is"));
        assert_eq!(c("  - `5` mm").as_deref(), Some("5 mm"));
        assert_eq!(c("1. *italic*").as_deref(), Some("italic"));
        assert_eq!(
            c("* [optional] Because of x").as_deref(),
            Some("Because of x")
        );
        assert_eq!(c("```text"), None);
        assert_eq!(c("   "), None);
    }
}
