//! Reading under a size cap: no file, pipe or device (`/dev/zero`) makes the process hold
//! more than the cap plus one byte, so every text file the runtime reads (configuration,
//! calibration, a saved LLM answer, the property cache) has a documented most it may be.
//!
//! ```
//! use deligrasp_core::capped::{read_capped, size_text};
//! let mut buf = Vec::new();
//! assert!(!read_capped(&mut std::io::repeat(0), &mut buf, 1024).unwrap());
//! assert_eq!(buf.len(), 1025); // one byte over, then it stops
//! assert_eq!(size_text(64 * 1024 * 1024), "64 MiB");
//! ```

use std::io::Read;
use std::path::Path;

/// Largest configuration or calibration file read: 1 MiB (they are a few hundred bytes).
pub const MAX_SETTINGS_FILE_BYTES: u64 = 1 << 20;

/// Appends what `reader` gives to `buf` until its end, or until `buf` holds one byte more
/// than `max_bytes`; returns whether it ended within `max_bytes`. Never reads further.
pub fn read_capped(
    reader: &mut impl Read,
    buf: &mut Vec<u8>,
    max_bytes: u64,
) -> std::io::Result<bool> {
    let room = max_bytes.saturating_sub(buf.len() as u64).saturating_add(1);
    reader.take(room).read_to_end(buf)?;
    Ok(buf.len() as u64 <= max_bytes)
}

/// A size in words: `900 bytes`, `12.5 KiB`, `511 MiB`, `1 GiB`.
pub fn size_text(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes < 1024 {
        return format!("{bytes} bytes");
    }
    let mut value = bytes as f64 / 1024.0;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    let text = format!("{value:.1}");
    let text = text.strip_suffix(".0").unwrap_or(&text);
    format!("{text} {}", UNITS[unit])
}

/// Why a text file could not be read under its cap.
#[derive(Debug, thiserror::Error)]
pub enum ReadTextError {
    /// The operating system's error (a missing file is [`std::io::ErrorKind::NotFound`]).
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The file is larger than its cap.
    #[error("larger than {}, the most it may be", size_text(*max_bytes))]
    TooLarge {
        /// The cap, bytes.
        max_bytes: u64,
    },
    /// The file is not UTF-8 text.
    #[error("not UTF-8 text: {0}")]
    NotUtf8(#[from] std::string::FromUtf8Error),
}

/// Reads the UTF-8 text file at `path`, refusing one over `max_bytes`.
///
/// ```
/// use deligrasp_core::capped::{read_text_capped, ReadTextError};
/// let err = read_text_capped("/dev/zero".as_ref(), 1024).unwrap_err();
/// assert!(matches!(err, ReadTextError::TooLarge { max_bytes: 1024 }));
/// ```
pub fn read_text_capped(path: &Path, max_bytes: u64) -> Result<String, ReadTextError> {
    let mut file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    if !read_capped(&mut file, &mut bytes, max_bytes)? {
        return Err(ReadTextError::TooLarge { max_bytes });
    }
    Ok(String::from_utf8(bytes)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_as_people_write_them() {
        assert_eq!(size_text(0), "0 bytes");
        assert_eq!(size_text(1023), "1023 bytes");
        assert_eq!(size_text(1024), "1 KiB");
        assert_eq!(size_text(12_900), "12.6 KiB");
        assert_eq!(size_text(511 << 20), "511 MiB");
        assert_eq!(size_text(1 << 30), "1 GiB");
        assert_eq!(size_text(u64::MAX), "16777216 TiB");
    }

    #[test]
    fn read_capped_stops_one_byte_past_the_cap() {
        let mut buf = b"ab".to_vec();
        assert!(read_capped(&mut &b"cd"[..], &mut buf, 4).unwrap());
        assert_eq!(buf, b"abcd");
        let mut buf = Vec::new();
        assert!(!read_capped(&mut std::io::repeat(7), &mut buf, 10).unwrap());
        assert_eq!(buf.len(), 11);
    }
}
