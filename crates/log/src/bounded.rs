//! How much a file may make a reader allocate, and reading a file under a size cap.
//!
//! A run log's length fields are never trusted: every length is checked against the
//! bytes actually left before anything is allocated for it, and what chunks decompress
//! to is bounded twice, per chunk by [`MAX_CHUNK_UNCOMPRESSED_BYTES`] and per file by
//! [`decompressed_budget_bytes`]. [`read_capped`] reads anything (a file, a pipe,
//! `/dev/zero`) without ever holding more than its cap plus one byte.
//!
//! ```
//! use deligrasp_log::bounded::{read_capped, size_text};
//! let mut buf = Vec::new();
//! assert!(!read_capped(&mut std::io::repeat(0), &mut buf, 1024).unwrap());
//! assert_eq!(buf.len(), 1025); // one byte over, then it stops
//! assert_eq!(size_text(64 * 1024 * 1024), "64 MiB");
//! ```

use std::io::Read;

/// Largest run log [`crate::Run::read_file`] reads: 1 GiB (a run of minutes is a few MB).
pub const MAX_LOG_FILE_BYTES: u64 = 1 << 30;

/// Largest uncompressed size a chunk may declare: 64 MiB. The recorder finishes chunks
/// at 512 KiB; only a single large message (a point cloud) makes one bigger.
pub const MAX_CHUNK_UNCOMPRESSED_BYTES: u64 = 64 << 20;

/// Fixed part of a file's decompression budget: 8 MiB.
pub const DECOMPRESSED_BUDGET_BASE_BYTES: u64 = 8 << 20;

/// Per-byte part of a file's decompression budget: 64 bytes decompressed per file byte
/// (the recorder's JSON chunks shrink about 7 times).
pub const DECOMPRESSED_BUDGET_PER_FILE_BYTE: u64 = 64;

/// Largest window a zstd chunk may need, as a power of two: 2^24 = 16 MiB (level 19, the
/// recorder's highest, uses 8 MiB).
pub const ZSTD_WINDOW_LOG_MAX: u32 = 24;

/// What all the chunks of a file of `file_bytes` may decompress to together, bytes:
/// 8 MiB plus 64 times the file's size.
///
/// ```
/// use deligrasp_log::bounded::decompressed_budget_bytes;
/// assert_eq!(decompressed_budget_bytes(1 << 20), (8 << 20) + (64 << 20));
/// ```
pub fn decompressed_budget_bytes(file_bytes: u64) -> u64 {
    DECOMPRESSED_BUDGET_BASE_BYTES
        .saturating_add(file_bytes.saturating_mul(DECOMPRESSED_BUDGET_PER_FILE_BYTE))
}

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
