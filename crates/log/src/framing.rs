//! Walking an MCAP file's records over its bytes, bounded and checked.
//!
//! [`walk`] hands every record the reader uses to a visitor, checks every CRC the file
//! has (see [`crate::integrity`]) and tells a file that was cut short from a corrupt one:
//! a file that ends in the MCAP magic, or whose data section reached its DataEnd record,
//! was finished, so anything out of place in it is corruption. Only a file without
//! either may end early, where a record is unfinished (a killed recorder stops mid-write
//! after its last complete chunk) or the rest is zeros (blocks never written).
//!
//! It goes over the file twice. The first pass reads only the records' frames: the
//! layout, the data section's CRC, the summary, the footer and the magic. The second
//! decompresses and checks each chunk and attachment and decodes the records, unless the
//! data section's CRC failed: then it only looks for the chunk or attachment whose CRC
//! fails too, to name it, and decodes nothing (decoding is most of a read's time).

use crate::bounded::{decompressed_budget_bytes, size_text};
use crate::chunk;
use crate::fields::{self, kind, op, Fields, Record, FOOTER_BODY_BYTES, HEAD_BYTES};
use crate::integrity::{CrcStatus, Integrity};

/// The MCAP magic, at both ends of a file.
pub(crate) const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A footer record: its head and three fields.
const FOOTER_BYTES: usize = HEAD_BYTES + FOOTER_BODY_BYTES;

/// One record in a sequence of them.
struct Framed<'a> {
    opcode: u8,
    body: &'a [u8],
    next: usize,
}

/// The record at `at` of `bytes`, or why there is none there (the sequence was cut).
fn framed(bytes: &[u8], at: usize) -> Result<Framed<'_>, String> {
    let left = bytes.len() - at;
    if left < HEAD_BYTES {
        return Err(format!(
            "only {} left at byte {at}, less than a record's opcode and length",
            size_text(left as u64)
        ));
    }
    let opcode = bytes[at];
    let mut len_bytes = [0; 8];
    len_bytes.copy_from_slice(&bytes[at + 1..at + HEAD_BYTES]);
    let len = u64::from_le_bytes(len_bytes);
    if opcode == 0 {
        return Err(format!("byte {at} holds opcode 0, which starts no record"));
    }
    match usize::try_from(len) {
        Ok(n) if n <= left - HEAD_BYTES => Ok(Framed {
            opcode,
            body: &bytes[at + HEAD_BYTES..at + HEAD_BYTES + n],
            next: at + HEAD_BYTES + n,
        }),
        _ => Err(format!(
            "the {} record at byte {at} declares {}, but only {} remain",
            kind(opcode),
            size_text(len),
            size_text((left - HEAD_BYTES) as u64)
        )),
    }
}

/// What the first pass found.
#[derive(Debug, Default)]
struct Layout {
    /// Where the data section's records end: at DataEnd, or where the file was cut.
    data_end: usize,
    /// The CRCs and structure it checked.
    integrity: Integrity,
    /// The data section's CRC failed: this error, unless a record names it better.
    data_crc_error: Option<String>,
}

/// The first pass: the frames of the data section, DataEnd and what follows it.
fn layout(bytes: &[u8]) -> Result<Layout, String> {
    let ends_in_magic = bytes.len() >= 2 * MAGIC.len() && bytes.ends_with(MAGIC);
    let cut = |at: usize| Layout {
        data_end: at,
        integrity: Integrity {
            cut_at_byte: Some(at as u64),
            ..Default::default()
        },
        data_crc_error: None,
    };
    let mut at = MAGIC.len();
    loop {
        if at == bytes.len() && !ends_in_magic {
            return Ok(cut(at));
        }
        let record = match framed(bytes, at) {
            Ok(record) => record,
            Err(why) if ends_in_magic || is_garbage(&bytes[at..]) => return Err(why),
            Err(_) => return Ok(cut(at)),
        };
        match (at == MAGIC.len(), record.opcode) {
            (true, op::HEADER) => {}
            (true, other) => {
                return Err(format!(
                    "the first record is a {}, not a header",
                    kind(other)
                ))
            }
            (false, op::HEADER) => return Err(format!("a second header record at byte {at}")),
            (false, op::DATA_END) => return data_end(bytes, at, &record, ends_in_magic),
            (false, op::FOOTER) => {
                return Err(format!("a footer at byte {at}, before any DataEnd record"))
            }
            _ => {}
        }
        at = record.next;
    }
}

/// What follows the last complete record of a file cut short is neither an unfinished
/// record nor zeros (opcode 0 starts no record: only blocks never written hold it).
fn is_garbage(rest: &[u8]) -> bool {
    rest.first() == Some(&0) && rest.iter().any(|&b| b != 0)
}

/// DataEnd at `at`: its CRC covers every byte before it. Then the summary.
fn data_end(
    bytes: &[u8],
    at: usize,
    record: &Framed<'_>,
    ends_in_magic: bool,
) -> Result<Layout, String> {
    let recorded = Fields::new(record.body)
        .u32("the data section CRC")
        .map_err(|e| format!("the DataEnd record at byte {at}: {e}"))?;
    let computed = crc32fast::hash(&bytes[..at]);
    let data_crc_error = (recorded != 0 && recorded != computed).then(|| {
        format!(
            "data section CRC mismatch (DataEnd at byte {at}): recorded {recorded:#010x}, \
             computed {computed:#010x} over bytes 0..{at}: a byte before DataEnd changed"
        )
    });
    let mut integrity = Integrity {
        data_section_crc: CrcStatus::checked(recorded),
        ..Default::default()
    };
    summary(bytes, record.next, ends_in_magic, &mut integrity)?;
    Ok(Layout {
        data_end: at,
        integrity,
        data_crc_error,
    })
}

/// The summary section from `start` to the footer, the footer and the closing magic.
fn summary(
    bytes: &[u8],
    start: usize,
    ends_in_magic: bool,
    integrity: &mut Integrity,
) -> Result<(), String> {
    let mut at = start;
    loop {
        if at == bytes.len() && !ends_in_magic {
            integrity.cut_at_byte = Some(at as u64);
            return Ok(());
        }
        let record = match framed(bytes, at) {
            Ok(record) => record,
            Err(why) if ends_in_magic => return Err(format!("in the summary: {why}")),
            Err(_) => {
                integrity.cut_at_byte = Some(at as u64);
                return Ok(());
            }
        };
        if record.opcode == op::FOOTER {
            return footer(bytes, start, at, &record, integrity);
        }
        at = record.next;
    }
}

fn footer(
    bytes: &[u8],
    summary_start: usize,
    at: usize,
    record: &Framed<'_>,
    integrity: &mut Integrity,
) -> Result<(), String> {
    let place = |e: String| format!("the footer at byte {at}: {e}");
    if record.body.len() != FOOTER_BYTES - HEAD_BYTES {
        return Err(place(format!(
            "{} long, not 20 bytes",
            size_text(record.body.len() as u64)
        )));
    }
    let mut f = Fields::new(record.body);
    let start_field = f.u64("the summary start").map_err(place)?;
    let offsets_field = f.u64("the summary offset start").map_err(place)?;
    let recorded = f.u32("the summary CRC").map_err(place)?;
    let covered_end = at + FOOTER_BYTES - 4;
    let computed = crc32fast::hash(&bytes[summary_start..covered_end]);
    if recorded != 0 && recorded != computed {
        return Err(place(format!(
            "summary CRC mismatch: recorded {recorded:#010x}, computed {computed:#010x} \
             over bytes {summary_start}..{covered_end}"
        )));
    }
    let in_summary =
        |offset: u64| offset == 0 || (summary_start as u64..at as u64).contains(&offset);
    if !(start_field == 0 || start_field == summary_start as u64) || !in_summary(offsets_field) {
        return Err(place(format!(
            "its offsets ({start_field}, {offsets_field}) are not in the summary, bytes \
             {summary_start}..{at}"
        )));
    }
    integrity.summary_crc = CrcStatus::checked(recorded);
    let after = &bytes[record.next..];
    if after == MAGIC {
        integrity.finished = true;
    } else if MAGIC.starts_with(after) {
        // Cut short within the closing magic: everything before it was checked.
        integrity.cut_at_byte = Some(bytes.len() as u64);
    } else {
        return Err(format!(
            "after the footer at byte {at}: {} that are not the closing MCAP magic",
            size_text(after.len() as u64)
        ));
    }
    Ok(())
}

/// The state of the second pass.
struct Walk<'a, V> {
    bytes: &'a [u8],
    visit: V,
    /// Decode the records (the data section's CRC did not fail).
    decode: bool,
    integrity: Integrity,
    budget_total: u64,
    budget: u64,
}

/// Walks `bytes` (a whole MCAP file), passing each record the reader uses to `visit`;
/// an error (naming the record and where it is) on anything corrupt or over a cap.
pub(crate) fn walk<V>(bytes: &[u8], visit: V) -> Result<Integrity, String>
where
    V: FnMut(Record<'_>) -> Result<(), String>,
{
    if !bytes.starts_with(MAGIC) {
        return Err("not an MCAP file (no MCAP magic at the start)".into());
    }
    let layout = layout(bytes)?;
    let budget_total = decompressed_budget_bytes(bytes.len() as u64);
    let mut walk = Walk {
        bytes,
        visit,
        decode: layout.data_crc_error.is_none(),
        integrity: layout.integrity,
        budget_total,
        budget: budget_total,
    };
    walk.data_records(layout.data_end)?;
    match layout.data_crc_error {
        Some(e) => Err(e),
        None => Ok(walk.integrity),
    }
}

impl<V> Walk<'_, V>
where
    V: FnMut(Record<'_>) -> Result<(), String>,
{
    /// The data section's records after the header, up to `end` (framed by the first
    /// pass).
    fn data_records(&mut self, end: usize) -> Result<(), String> {
        let mut at = MAGIC.len();
        while at < end {
            let record = framed(self.bytes, at)?;
            match record.opcode {
                op::HEADER => {}
                op::CHUNK => self.chunk(at, record.body)?,
                op::ATTACHMENT => self.attachment(at, record.body)?,
                opcode => self
                    .record(opcode, record.body)
                    .map_err(|e| format!("the {} record at byte {at}: {e}", kind(opcode)))?,
            }
            at = record.next;
        }
        Ok(())
    }

    fn record(&mut self, opcode: u8, body: &[u8]) -> Result<(), String> {
        if !self.decode {
            return Ok(());
        }
        (self.visit)(fields::parse(opcode, body)?)
    }

    fn chunk(&mut self, at: usize, body: &[u8]) -> Result<(), String> {
        let n = self.integrity.chunks_checked + self.integrity.chunks_without_crc + 1;
        let place = |e: String| format!("chunk {n} at byte {at}: {e}");
        let chunk = chunk::read(body, &mut self.budget, self.budget_total).map_err(place)?;
        if chunk.crc_checked {
            self.integrity.chunks_checked += 1;
        } else {
            self.integrity.chunks_without_crc += 1;
        }
        if !self.decode {
            return Ok(());
        }
        self.chunk_records(&chunk.records).map_err(place)
    }

    /// The records inside a chunk (schemas, channels, messages).
    fn chunk_records(&mut self, records: &[u8]) -> Result<(), String> {
        let mut f = Fields::within(records, "the chunk");
        let mut n = 0;
        while f.left() > 0 {
            n += 1;
            let offset = records.len() - f.left();
            let place = |e: String| format!("record {n} at byte {offset} of its records: {e}");
            let opcode = f.bytes(1, "the opcode").map_err(place)?[0];
            let body = f
                .bytes_u64(&format!("the {} record", kind(opcode)))
                .map_err(place)?;
            self.record(opcode, body)
                .map_err(|e| format!("record {n} ({}): {e}", kind(opcode)))?;
        }
        Ok(())
    }

    fn attachment(&mut self, at: usize, body: &[u8]) -> Result<(), String> {
        let n = self.integrity.attachments_checked + self.integrity.attachments_without_crc + 1;
        let place = |e: String| format!("attachment {n} at byte {at}: {e}");
        let attachment = fields::attachment(body).map_err(place)?;
        let (recorded, computed) = attachment.crc;
        if recorded != 0 && recorded != computed {
            return Err(place(format!(
                "{:?}: CRC mismatch: recorded {recorded:#010x}, computed {computed:#010x}",
                attachment.name
            )));
        }
        if recorded == 0 {
            self.integrity.attachments_without_crc += 1;
        } else {
            self.integrity.attachments_checked += 1;
        }
        if !self.decode {
            return Ok(());
        }
        (self.visit)(Record::Attachment(attachment)).map_err(place)
    }
}
