//! A chunk's records, decompressed within the caps of [`crate::bounded`] and checked
//! against the chunk's CRC.

use std::borrow::Cow;
use std::io::Read;

use crate::bounded::{size_text, MAX_CHUNK_UNCOMPRESSED_BYTES, ZSTD_WINDOW_LOG_MAX};
use crate::fields::Fields;

/// A chunk's records and what its CRC said.
#[derive(Debug)]
pub(crate) struct Chunk<'a> {
    /// The uncompressed records.
    pub records: Cow<'a, [u8]>,
    /// The CRC was recorded (not 0) and matched.
    pub crc_checked: bool,
}

/// Decompresses the chunk record `body` after charging its declared size to `budget`
/// (bytes left of the file's decompression budget, `budget_total` in all).
pub(crate) fn read<'a>(
    body: &'a [u8],
    budget: &mut u64,
    budget_total: u64,
) -> Result<Chunk<'a>, String> {
    let mut f = Fields::new(body);
    f.u64("the start time")?;
    f.u64("the end time")?;
    let declared = f.u64("the uncompressed size")?;
    let crc = f.u32("the uncompressed CRC")?;
    let compression = f.string("the compression")?;
    let compressed = f.bytes_u64("the records")?;
    charge(declared, budget, budget_total)?;
    let records: Cow<'a, [u8]> = match compression {
        "" if compressed.len() as u64 == declared => Cow::Borrowed(compressed),
        "" => {
            return Err(format!(
                "declares {} uncompressed but holds {} without compression",
                size_text(declared),
                size_text(compressed.len() as u64)
            ))
        }
        "zstd" => Cow::Owned(unzstd(compressed, declared)?),
        other => {
            return Err(format!(
                "uses compression {other:?}, which this reader lacks"
            ))
        }
    };
    let computed = crc32fast::hash(&records);
    if crc != 0 && crc != computed {
        return Err(format!(
            "uncompressed CRC mismatch: recorded {crc:#010x}, computed {computed:#010x}"
        ));
    }
    Ok(Chunk {
        records,
        crc_checked: crc != 0,
    })
}

/// Charges a chunk's declared size to what is left of the file's budget.
fn charge(declared: u64, budget: &mut u64, budget_total: u64) -> Result<(), String> {
    if declared > MAX_CHUNK_UNCOMPRESSED_BYTES {
        return Err(format!(
            "declares {} uncompressed, over the cap of {} per chunk",
            size_text(declared),
            size_text(MAX_CHUNK_UNCOMPRESSED_BYTES)
        ));
    }
    match budget.checked_sub(declared) {
        Some(left) => {
            *budget = left;
            Ok(())
        }
        None => Err(format!(
            "declares {} uncompressed: with the chunks before it, over the decompression \
             budget of {} for a file of this size (8 MiB plus 64 bytes per byte of file)",
            size_text(declared),
            size_text(budget_total)
        )),
    }
}

/// Decompresses `compressed`, which must give exactly `declared` bytes. The output grows
/// with what the decoder produces, never with what the chunk declares.
fn unzstd(compressed: &[u8], declared: u64) -> Result<Vec<u8>, String> {
    let failed = |e: std::io::Error| format!("cannot be decompressed (zstd): {e}");
    let mut decoder = zstd::stream::read::Decoder::with_buffer(compressed).map_err(failed)?;
    decoder
        .window_log_max(ZSTD_WINDOW_LOG_MAX)
        .map_err(failed)?;
    let mut out = Vec::new();
    let mut block = [0u8; 16 * 1024];
    loop {
        let n = decoder.read(&mut block).map_err(failed)?;
        if n == 0 {
            break;
        }
        if (out.len() + n) as u64 > declared {
            return Err(format!(
                "decompresses to more than the {} it declares",
                size_text(declared)
            ));
        }
        out.extend_from_slice(&block[..n]);
    }
    if out.len() as u64 != declared {
        return Err(format!(
            "decompresses to {}, not the {} it declares",
            size_text(out.len() as u64),
            size_text(declared)
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(records: &[u8], declared: u64, crc: u32) -> Vec<u8> {
        let compressed = zstd::bulk::compress(records, 3).unwrap();
        let mut b = vec![0; 16];
        b.extend(declared.to_le_bytes());
        b.extend(crc.to_le_bytes());
        b.extend(4u32.to_le_bytes());
        b.extend(b"zstd");
        b.extend((compressed.len() as u64).to_le_bytes());
        b.extend(compressed);
        b
    }

    #[test]
    fn a_chunk_is_decompressed_and_its_crc_checked() {
        let records = b"some records".repeat(100);
        let crc = crc32fast::hash(&records);
        let mut budget = 1 << 20;
        let with_crc = body(&records, 1200, crc);
        let chunk = read(&with_crc, &mut budget, 1 << 20).unwrap();
        assert_eq!(&chunk.records[..], &records[..]);
        assert!(chunk.crc_checked);
        assert_eq!(budget, (1 << 20) - 1200);
        let without = body(&records, 1200, 0);
        let chunk = read(&without, &mut budget, 1 << 20).unwrap();
        assert!(!chunk.crc_checked, "a zero CRC was not computed");
        let e = read(&body(&records, 1200, crc ^ 1), &mut budget, 1 << 20).unwrap_err();
        assert!(e.contains("CRC mismatch"), "{e}");
        let e = read(&body(&records, 1199, crc), &mut budget, 1 << 20).unwrap_err();
        assert!(e.contains("more than the 1.2 KiB it declares"), "{e}");
        let e = read(&body(&records, 1201, crc), &mut budget, 1 << 20).unwrap_err();
        assert!(e.contains("not the 1.2 KiB it declares"), "{e}");
    }

    #[test]
    fn the_budget_is_shared_by_the_chunks_of_a_file() {
        let records = vec![b'x'; 1000];
        let b = body(&records, 1000, 0);
        let mut budget = 1500;
        assert!(read(&b, &mut budget, 1500).is_ok());
        let e = read(&b, &mut budget, 1500).unwrap_err();
        assert!(e.contains("budget of 1.5 KiB"), "{e}");
    }
}
