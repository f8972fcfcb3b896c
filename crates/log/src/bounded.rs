//! How much a file may make a reader allocate, and reading a file under a size cap.
//!
//! A run log's length fields are never trusted: every length is checked against the
//! bytes actually left before anything is allocated for it, and what chunks decompress
//! to is bounded twice, per chunk by [`MAX_CHUNK_UNCOMPRESSED_BYTES`] and per file by
//! [`decompressed_budget_bytes`]. [`read_capped`] (from
//! [`deligrasp_core::capped`]) reads anything (a file, a pipe, `/dev/zero`) without ever
//! holding more than its cap plus one byte.
//!
//! ```
//! use deligrasp_log::bounded::{read_capped, size_text};
//! let mut buf = Vec::new();
//! assert!(!read_capped(&mut std::io::repeat(0), &mut buf, 1024).unwrap());
//! assert_eq!(buf.len(), 1025); // one byte over, then it stops
//! assert_eq!(size_text(64 * 1024 * 1024), "64 MiB");
//! ```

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

pub use deligrasp_core::capped::{read_capped, size_text};
