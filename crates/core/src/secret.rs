//! Secrets the process must never let out (API keys): a process-wide registry, and the one
//! redaction every output path applies to what it writes (messages, JSON documents, log
//! records, attachments).
//!
//! Whoever reads a secret [`register`]s it; [`redact`] then replaces, in any text:
//! - the secret itself, and any run of at least [`MIN_FRAGMENT_BYTES`] bytes of it
//!   (servers often echo a truncated key: `sk-proj-abcd...wxyz`); a secret shorter than
//!   that only whole;
//! - the same where the text holds it escaped, as JSON or Rust's `{:?}` write strings
//!   (`\/`, `\"`, `\\`, `\u0073`, `\u{73}`, `\x73`, also escaped twice over, as a JSON
//!   body quoted inside an error message is), so an echo is caught whether or not it was
//!   decoded first.
//!
//! Each match becomes [`REDACTED`]; a match inside an escape replaces the whole escape.
//!
//! ```
//! use deligrasp_core::secret;
//! secret::register("sk-test-0123456789abcdef");
//! assert_eq!(secret::redact("bad key sk-test-0123456789abcdef"), "bad key <redacted>");
//! // A truncated echo, and one JSON-escaped character by character:
//! assert_eq!(secret::redact("key sk-test-0123..."), "key <redacted>...");
//! assert_eq!(secret::redact(r"\u0073\u006b-test-01234"), "<redacted>");
//! ```

use std::borrow::Cow;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{PoisonError, RwLock};

/// What a redacted secret is replaced by. Safe inside a JSON string and on a terminal.
pub const REDACTED: &str = "<redacted>";

/// The shortest part of a secret that is redacted on its own, bytes (characters, for the
/// ASCII keys APIs issue): long enough that ordinary text does not hold one by chance,
/// short enough to catch a key echoed with its middle cut out.
pub const MIN_FRAGMENT_BYTES: usize = 8;

/// How many escape layers are looked through (an escaped body inside an escaped message
/// is two).
const MAX_ESCAPE_DEPTH: usize = 3;

static SECRETS: RwLock<Vec<Secret>> = RwLock::new(Vec::new());
/// Whether any secret is registered: the common case (none) costs one load.
static ANY: AtomicBool = AtomicBool::new(false);

/// One registered secret and its windows, sorted, for lookup.
struct Secret {
    bytes: Vec<u8>,
    /// The secret's length, or [`MIN_FRAGMENT_BYTES`] if it is longer.
    window: usize,
    /// Every window of the secret as `(window bytes, start)`, sorted.
    windows: Vec<(Vec<u8>, usize)>,
}

impl Secret {
    fn new(bytes: &[u8]) -> Self {
        let window = bytes.len().min(MIN_FRAGMENT_BYTES);
        let mut windows: Vec<(Vec<u8>, usize)> = bytes
            .windows(window)
            .enumerate()
            .map(|(start, w)| (w.to_vec(), start))
            .collect();
        windows.sort();
        Secret {
            bytes: bytes.to_vec(),
            window,
            windows,
        }
    }

    /// The longest run of the secret that `text` starts with, if it is at least one
    /// window long.
    fn match_at(&self, text: &[u8]) -> Option<usize> {
        let head = text.get(..self.window)?;
        let first = self.windows.partition_point(|(w, _)| w.as_slice() < head);
        self.windows
            .get(first..)?
            .iter()
            .take_while(|(w, _)| w.as_slice() == head)
            .map(|&(_, start)| {
                let rest = self.bytes.get(start..).unwrap_or_default();
                rest.iter().zip(text).take_while(|(a, b)| a == b).count()
            })
            .max()
    }
}

/// Registers `secret` (e.g. an API key read from the environment) so that [`redact`]
/// removes it from everything written from now on. Empty secrets are ignored;
/// registering one twice is harmless.
pub fn register(secret: &str) {
    let secret = secret.trim();
    if secret.is_empty() {
        return;
    }
    let mut all = SECRETS.write().unwrap_or_else(PoisonError::into_inner);
    if !all.iter().any(|s| s.bytes == secret.as_bytes()) {
        all.push(Secret::new(secret.as_bytes()));
        ANY.store(true, Ordering::Release);
    }
}

/// `text` with every registered secret, fragment of one, or escaped form of either
/// replaced by [`REDACTED`] (see the [module docs](self)). Borrows when nothing matched.
pub fn redact(text: &str) -> Cow<'_, str> {
    let ranges = secret_ranges(text.as_bytes());
    if ranges.is_empty() {
        return Cow::Borrowed(text);
    }
    // Whole characters only: a match may start or end inside a multi-byte one.
    let widened = ranges.into_iter().map(|r| {
        let start = (0..=r.start)
            .rev()
            .find(|&i| text.is_char_boundary(i))
            .unwrap_or(0);
        let end = (r.end..=text.len())
            .find(|&i| text.is_char_boundary(i))
            .unwrap_or(text.len());
        start..end
    });
    let bytes = splice(text.as_bytes(), &merge(widened.collect()));
    // Whole characters were replaced by ASCII, so the result is UTF-8.
    Cow::Owned(String::from_utf8_lossy(&bytes).into_owned())
}

/// [`redact`] for bytes that need not be UTF-8 (an attachment).
pub fn redact_bytes(data: &[u8]) -> Cow<'_, [u8]> {
    let ranges = secret_ranges(data);
    if ranges.is_empty() {
        Cow::Borrowed(data)
    } else {
        Cow::Owned(splice(data, &ranges))
    }
}

/// `data` with each of the (sorted, disjoint) `ranges` replaced by [`REDACTED`].
fn splice(data: &[u8], ranges: &[Range<usize>]) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len());
    let mut at = 0;
    for r in ranges {
        out.extend_from_slice(data.get(at..r.start).unwrap_or_default());
        out.extend_from_slice(REDACTED.as_bytes());
        at = r.end;
    }
    out.extend_from_slice(data.get(at..).unwrap_or_default());
    out
}

/// Where in `data` a registered secret (or fragment, or escaped form) is: sorted,
/// disjoint byte ranges.
fn secret_ranges(data: &[u8]) -> Vec<Range<usize>> {
    if !ANY.load(Ordering::Acquire) {
        return Vec::new();
    }
    let secrets = SECRETS.read().unwrap_or_else(PoisonError::into_inner);
    let mut found: Vec<Range<usize>> = secrets.iter().flat_map(|s| matches(data, s)).collect();
    if data.contains(&b'\\') {
        // Look through the escapes, one layer more each round; `origin` maps each byte of
        // the decoded view back to the bytes of `data` it came from.
        let identity: Vec<Range<usize>> = (0..data.len()).map(|i| i..i + 1).collect();
        let mut layer = unescape(data, &identity);
        for _ in 0..MAX_ESCAPE_DEPTH {
            let Some((view, origin)) = layer else { break };
            for r in secrets.iter().flat_map(|s| matches(&view, s)) {
                if let (Some(first), Some(last)) = (origin.get(r.start), origin.get(r.end - 1)) {
                    found.push(first.start..last.end);
                }
            }
            layer = unescape(&view, &origin);
        }
    }
    merge(found)
}

/// The ranges of `view` that are runs of `secret` at least one window long.
fn matches(view: &[u8], secret: &Secret) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut covered = 0;
    for start in 0..view.len() {
        if let Some(len) = view.get(start..).and_then(|t| secret.match_at(t)) {
            // Every match is kept, so that overlapping runs are covered end to end.
            if start + len > covered {
                out.push(start..start + len);
                covered = start + len;
            }
        }
    }
    out
}

/// Sorts and joins overlapping or touching ranges.
fn merge(mut ranges: Vec<Range<usize>>) -> Vec<Range<usize>> {
    ranges.sort_by_key(|r| r.start);
    let mut out: Vec<Range<usize>> = Vec::with_capacity(ranges.len());
    for r in ranges {
        match out.last_mut() {
            Some(last) if r.start <= last.end => last.end = last.end.max(r.end),
            _ => out.push(r),
        }
    }
    out
}

/// One layer of backslash escapes decoded, each output byte mapped to the input bytes of
/// the escape it came from; `None` when `view` has no escape to decode.
fn unescape(view: &[u8], origin: &[Range<usize>]) -> Option<(Vec<u8>, Vec<Range<usize>>)> {
    if !view.contains(&b'\\') {
        return None;
    }
    let mut out = Vec::with_capacity(view.len());
    let mut map = Vec::with_capacity(view.len());
    let mut i = 0;
    let mut decoded_any = false;
    while i < view.len() {
        let (bytes, used) = match view.get(i) {
            Some(b'\\') => escape_at(view.get(i..).unwrap_or_default()),
            _ => (None, 1),
        };
        let span = match (origin.get(i), origin.get(i + used - 1)) {
            (Some(a), Some(b)) => a.start..b.end,
            _ => break,
        };
        match bytes {
            Some(decoded) => {
                decoded_any = true;
                for b in decoded {
                    out.push(b);
                    map.push(span.clone());
                }
            }
            None => {
                out.extend_from_slice(view.get(i..i + used).unwrap_or_default());
                map.extend(origin.get(i..i + used).unwrap_or_default().iter().cloned());
            }
        }
        i += used;
    }
    decoded_any.then_some((out, map))
}

/// The escape at the start of `s` (which starts with a backslash): its decoded bytes and
/// its length, or `(None, 1)` when it is not one.
fn escape_at(s: &[u8]) -> (Option<Vec<u8>>, usize) {
    let simple = |b: u8| (Some(vec![b]), 2);
    match s.get(1) {
        Some(b'"') => simple(b'"'),
        Some(b'\\') => simple(b'\\'),
        Some(b'/') => simple(b'/'),
        Some(b'\'') => simple(b'\''),
        Some(b'n') => simple(b'\n'),
        Some(b't') => simple(b'\t'),
        Some(b'r') => simple(b'\r'),
        Some(b'b') => simple(0x08),
        Some(b'f') => simple(0x0c),
        Some(b'0') => simple(0),
        Some(b'x') => match hex(s.get(2..4)) {
            Some(v) if v < 0x80 => (Some(vec![v as u8]), 4),
            _ => (None, 1),
        },
        Some(b'u') if s.get(2) == Some(&b'{') => braced_unicode(s),
        Some(b'u') => json_unicode(s),
        _ => (None, 1),
    }
}

/// `\u{1F600}`: one to six hex digits in braces.
fn braced_unicode(s: &[u8]) -> (Option<Vec<u8>>, usize) {
    let digits = s
        .get(3..)
        .unwrap_or_default()
        .iter()
        .take_while(|b| b.is_ascii_hexdigit())
        .count();
    let close = 3 + digits;
    match (digits, s.get(close)) {
        (1..=6, Some(b'}')) => match hex(s.get(3..close)).and_then(char::from_u32) {
            Some(c) => (Some(utf8(c)), close + 1),
            None => (None, 1),
        },
        _ => (None, 1),
    }
}

/// `\u0073`, or a surrogate pair `\ud83d\ude00`.
fn json_unicode(s: &[u8]) -> (Option<Vec<u8>>, usize) {
    let Some(unit) = hex(s.get(2..6)) else {
        return (None, 1);
    };
    if (0xD800..0xDC00).contains(&unit) && s.get(6..8) == Some(b"\\u") {
        if let Some(low @ 0xDC00..=0xDFFF) = hex(s.get(8..12)) {
            let c = 0x10000 + ((unit - 0xD800) << 10) + (low - 0xDC00);
            if let Some(c) = char::from_u32(c) {
                return (Some(utf8(c)), 12);
            }
        }
    }
    match char::from_u32(unit) {
        Some(c) => (Some(utf8(c)), 6),
        None => (None, 1),
    }
}

fn utf8(c: char) -> Vec<u8> {
    c.to_string().into_bytes()
}

fn hex(digits: Option<&[u8]>) -> Option<u32> {
    let digits = std::str::from_utf8(digits?).ok()?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    u32::from_str_radix(digits, 16).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    // Registration is process-wide: each test uses its own secret.

    #[test]
    fn nothing_registered_borrows_and_changes_nothing() {
        let text = "sk-nothing-registered-here";
        assert!(matches!(redact(text), Cow::Borrowed(_)));
    }

    #[test]
    fn the_secret_and_its_long_fragments_are_redacted_short_ones_kept() {
        register("sk-frag-ABCDEFGHIJKLMNOP");
        assert_eq!(redact("a sk-frag-ABCDEFGHIJKLMNOP b"), "a <redacted> b");
        // A truncated echo: the head and the tail, each 8+ bytes.
        assert_eq!(
            redact("key sk-frag-AB...IJKLMNOP used"),
            "key <redacted>...<redacted> used"
        );
        // 7 bytes of it are ordinary text.
        assert_eq!(redact("GHIJKLM"), "GHIJKLM");
        assert_eq!(redact("FGHIJKLM"), "<redacted>");
        // Twice, and next to each other.
        assert_eq!(
            redact("sk-frag-ABCDEFGHIJKLMNOPsk-frag-ABCDEFGHIJKLMNOP"),
            "<redacted>"
        );
    }

    #[test]
    fn escaped_echoes_are_redacted_with_their_escapes() {
        register("sk-esc/quo\"te-0123456789");
        for text in [
            r#"sk-esc\/quo\"te-0123456789"#,
            r#"sk-esc/quo\"te-0123456789"#,
            r"\u0073\u006b\u002d\u0065\u0073\u0063\u002f\u0071\u0075\u006f\u0022\u0074\u0065",
            r"\u{73}\u{6b}-esc/quo\u{22}te",
            r"\x73\x6b-esc/quo\x22te",
            // A JSON body quoted in a message: escaped twice.
            r#"sk-esc\\/quo\\\"te-0123456789"#,
            r"\\u0073\\u006b-esc\\/quo",
        ] {
            assert_eq!(redact(&format!("[{text}]")), "[<redacted>]", "{text}");
        }
        // Escapes that are not the secret stay as they are.
        assert_eq!(
            redact(r#"a \"quoted\" \u0041 \q"#),
            r#"a \"quoted\" \u0041 \q"#
        );
    }

    #[test]
    fn short_secrets_are_redacted_only_whole() {
        register("pw12");
        assert_eq!(redact("pw1 pw12 pw123"), "pw1 <redacted> <redacted>3");
    }

    #[test]
    fn multibyte_text_around_a_match_stays_utf8() {
        register("sk-ünïcødé-0123456789");
        assert_eq!(redact("→ ünïcødé-01 ←"), "→ <redacted> ←");
        assert_eq!(redact("→sk-ünïcødé-0123456789←"), "→<redacted>←");
    }

    #[test]
    fn bytes_are_redacted_too() {
        register("sk-bytes-0123456789");
        let data = b"\xff\xfe sk-bytes-0123456789 \x00";
        assert_eq!(&*redact_bytes(data), b"\xff\xfe <redacted> \x00");
    }
}
