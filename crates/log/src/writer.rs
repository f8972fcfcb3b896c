//! The MCAP writer the recorder writes with: messages go into a chunk built in memory,
//! which is compressed in one zstd call and written whole with its message indexes when
//! it is full or flushed; [`McapWriter::finish`] writes the summary (schemas, channels,
//! statistics, chunk, attachment and metadata indexes, summary offsets), the footer and
//! the closing magic. Every CRC the format has is filled in.
//!
//! Written front to back, never seeking, so a pipe or a device takes a log as well as a
//! file. It does the per-message work of a general MCAP writer in a few appends to one
//! buffer, and encodes each message straight into the chunk (see
//! [`McapWriter::message`]): a grasp logs over a thousand small messages.
//!
//! ```
//! use deligrasp_log::writer::{McapWriter, MessageHeader, WriterOptions};
//! let mut w = McapWriter::new(Vec::new(), WriterOptions::default()).unwrap();
//! let schema = w.add_schema("deligrasp.Note", "jsonschema", br#"{"type":"object"}"#).unwrap();
//! let channel = w.add_channel(schema, "/note", "json").unwrap();
//! let header = MessageHeader { channel_id: channel, sequence: 1, log_time_ns: 5 };
//! w.message(&header, |out| { out.extend_from_slice(br#"{"text":"hi"}"#); true }).unwrap();
//! w.finish().unwrap();
//! let run = deligrasp_log::Recording::from_bytes(&w.into_inner(), "note.mcap".as_ref()).unwrap();
//! assert_eq!(run.messages[0].data, br#"{"text":"hi"}"#);
//! ```

use std::collections::BTreeMap;
use std::io::{self, Write};

use crate::fields::op;
use crate::records::{self, ChunkHead, ChunkIndex, Statistics};
pub use crate::records::{Attachment, MessageHeader};

/// How a [`McapWriter`] writes.
#[derive(Debug, Clone)]
pub struct WriterOptions {
    /// Records past which a chunk is finished, bytes (uncompressed).
    pub chunk_size_bytes: usize,
    /// zstd level (1 fastest .. 19 smallest).
    pub compression_level: i32,
    /// The header's library field.
    pub library: String,
}

impl Default for WriterOptions {
    /// 512 KiB chunks at zstd level 1, the library named `deligrasp-log <version>`.
    fn default() -> Self {
        Self {
            chunk_size_bytes: 512 * 1024,
            compression_level: 1,
            library: format!("deligrasp-log {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// An MCAP file being written to `out`, front to back.
pub struct McapWriter<W: Write> {
    out: W,
    /// Bytes written to `out`.
    position: u64,
    /// CRC of the data section so far (every byte written before DataEnd).
    data_crc: crc32fast::Hasher,
    chunk: OpenChunk,
    compressor: Option<zstd::bulk::Compressor<'static>>,
    compressed: Vec<u8>,
    /// Scratch for records written outside chunks.
    scratch: Vec<u8>,
    options: WriterOptions,
    summary: SummaryGroups,
    stats: Statistics,
    /// Messages per channel id (index 0 unused: ids start at 1).
    message_counts: Vec<u64>,
    /// Earliest and latest log time of all messages, ns.
    span_ns: Option<(u64, u64)>,
    /// Why nothing more may be written: a write failed (the file's offsets and CRCs no
    /// longer match what this writer counted), or the file is finished.
    closed: Option<&'static str>,
}

/// Most bytes a chunk's buffer is sized for up front, whatever the chunk size asked:
/// a bigger chunk grows its buffer as it fills.
const MAX_CHUNK_RESERVE_BYTES: usize = 1 << 20;

/// The chunk being filled.
#[derive(Default)]
struct OpenChunk {
    records: Vec<u8>,
    /// Earliest and latest log time of its messages, ns.
    span_ns: Option<(u64, u64)>,
    /// Each channel id's (log time ns, offset) entries, by channel id.
    index: Vec<Vec<(u64, u64)>>,
}

/// The summary's records, kept encoded as they are made.
#[derive(Default)]
struct SummaryGroups {
    schemas: Vec<u8>,
    channels: Vec<u8>,
    chunk_indexes: Vec<u8>,
    attachment_indexes: Vec<u8>,
    metadata_indexes: Vec<u8>,
}

impl<W: Write> McapWriter<W> {
    /// Writes the magic and the header to `out`.
    pub fn new(out: W, options: WriterOptions) -> io::Result<Self> {
        let mut writer = Self {
            out,
            position: 0,
            data_crc: crc32fast::Hasher::new(),
            chunk: OpenChunk {
                records: Vec::with_capacity(
                    options
                        .chunk_size_bytes
                        .min(MAX_CHUNK_RESERVE_BYTES)
                        .saturating_add(64 * 1024),
                ),
                ..OpenChunk::default()
            },
            compressor: None,
            compressed: Vec::new(),
            scratch: Vec::new(),
            options,
            summary: SummaryGroups::default(),
            stats: Statistics::default(),
            message_counts: vec![0],
            span_ns: None,
            closed: None,
        };
        let mut head = crate::framing::MAGIC.to_vec();
        records::header(&mut head, "", &writer.options.library);
        writer.emit(&head)?;
        Ok(writer)
    }

    /// `Err` once nothing more may be written (see `closed`).
    fn check_open(&self) -> io::Result<()> {
        match self.closed {
            None => Ok(()),
            Some(why) => Err(io::Error::other(format!(
                "the MCAP writer is closed: {why}"
            ))),
        }
    }

    /// Writes `bytes` to the data section; a failure closes the writer.
    fn emit(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.check_open()?;
        if let Err(e) = self.out.write_all(bytes) {
            self.closed = Some("an earlier write failed");
            return Err(e);
        }
        self.data_crc.update(bytes);
        self.position += bytes.len() as u64;
        Ok(())
    }

    /// Adds a schema (written into the current chunk, and repeated in the summary);
    /// returns its id. `Err` past 65,535 schemas (ids are 16 bits).
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> io::Result<u16> {
        self.check_open()?;
        let id = next_id(u32::from(self.stats.schema_count), "schemas")?;
        self.stats.schema_count = id;
        declare(&mut self.summary.schemas, &mut self.chunk.records, |buf| {
            records::schema(buf, id, name, encoding, data)
        });
        Ok(id)
    }

    /// Adds a channel of `schema_id` on `topic` (into the current chunk, and the
    /// summary); returns its id. `Err` past 65,535 channels (ids are 16 bits).
    pub fn add_channel(&mut self, schema_id: u16, topic: &str, encoding: &str) -> io::Result<u16> {
        self.check_open()?;
        let id = next_id(self.stats.channel_count, "channels")?;
        self.stats.channel_count = u32::from(id);
        declare(&mut self.summary.channels, &mut self.chunk.records, |buf| {
            records::channel(buf, id, schema_id, topic, encoding)
        });
        self.message_counts.push(0);
        Ok(id)
    }

    /// A message whose data `encode` appends to the buffer it is given, straight into
    /// the chunk; if `encode` returns false nothing is written and this returns
    /// `Ok(false)`. Finishes the chunk once it is full.
    pub fn message(
        &mut self,
        header: &MessageHeader,
        encode: impl FnOnce(&mut Vec<u8>) -> bool,
    ) -> io::Result<bool> {
        self.check_open()?;
        let channel = usize::from(header.channel_id);
        if channel == 0 || channel >= self.message_counts.len() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("message on channel {channel}, which was never added"),
            ));
        }
        let records = &mut self.chunk.records;
        let at = records::begin_message(records, header);
        if !encode(records) {
            records.truncate(at);
            return Ok(false);
        }
        records::end(records, at);
        let t = header.log_time_ns;
        if self.chunk.index.len() <= channel {
            self.chunk.index.resize_with(channel + 1, Vec::new);
        }
        self.chunk.index[channel].push((t, at as u64));
        self.chunk.span_ns = Some(widen(self.chunk.span_ns, t));
        self.span_ns = Some(widen(self.span_ns, t));
        self.message_counts[channel] += 1;
        if self.chunk.records.len() >= self.options.chunk_size_bytes {
            self.finish_chunk()?;
        }
        Ok(true)
    }

    /// A metadata record (written at once, beside the open chunk).
    pub fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> io::Result<()> {
        let (offset, length) = self.emit_record(|buf| records::metadata(buf, name, map))?;
        records::metadata_index(&mut self.summary.metadata_indexes, offset, length, name);
        self.stats.metadata_count += 1;
        Ok(())
    }

    /// An attachment (written at once, beside the open chunk).
    pub fn attachment(&mut self, attachment: &Attachment<'_>) -> io::Result<()> {
        let (offset, length) = self.emit_record(|buf| records::attachment(buf, attachment))?;
        let indexes = &mut self.summary.attachment_indexes;
        records::attachment_index(indexes, offset, length, attachment);
        self.stats.attachment_count += 1;
        Ok(())
    }

    /// Writes the record `encode` makes (in the scratch buffer) to the data section;
    /// returns where it starts and its length, for its index.
    fn emit_record(&mut self, encode: impl FnOnce(&mut Vec<u8>)) -> io::Result<(u64, u64)> {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        encode(&mut buf);
        let offset = self.position;
        let result = self.emit(&buf);
        let length = buf.len() as u64;
        self.scratch = buf;
        result.map(|()| (offset, length))
    }

    /// Finishes the open chunk, if it holds anything, and flushes `out`: everything
    /// written so far is then readable, should the process die.
    pub fn flush(&mut self) -> io::Result<()> {
        self.check_open()?;
        self.finish_chunk()?;
        self.out.flush()
    }

    /// Compresses the open chunk and writes it, then its message indexes.
    fn finish_chunk(&mut self) -> io::Result<()> {
        if self.chunk.records.is_empty() {
            return Ok(());
        }
        let level = self.options.compression_level;
        let compressor = match &mut self.compressor {
            Some(c) => c,
            none => none.insert(zstd::bulk::Compressor::new(level)?),
        };
        let records = &self.chunk.records;
        self.compressed.clear();
        self.compressed
            .reserve(zstd::zstd_safe::compress_bound(records.len()));
        compressor.compress_to_buffer(records, &mut self.compressed)?;
        let (message_start_ns, message_end_ns) = self.chunk.span_ns.unwrap_or((0, 0));
        let head = ChunkHead {
            message_start_ns,
            message_end_ns,
            uncompressed_bytes: records.len() as u64,
            uncompressed_crc: crc32fast::hash(records),
            compression: "zstd",
            compressed_bytes: self.compressed.len() as u64,
        };
        let chunk_start = self.position;
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        records::chunk_head(&mut buf, &head);
        let result = self.write_chunk(&buf, head, chunk_start);
        self.scratch = buf;
        self.chunk.records.clear();
        self.chunk.span_ns = None;
        self.chunk.index.iter_mut().for_each(Vec::clear);
        result
    }

    /// Writes a chunk (its `head`, encoded in `head_bytes`, then the compressed records)
    /// and its message indexes, and indexes it for the summary.
    fn write_chunk(
        &mut self,
        head_bytes: &[u8],
        head: ChunkHead,
        chunk_start: u64,
    ) -> io::Result<()> {
        self.emit(head_bytes)?;
        let compressed = std::mem::take(&mut self.compressed);
        let written = self.emit(&compressed);
        self.compressed = compressed;
        written?;
        let chunk_length = self.position - chunk_start;
        let mut indexes = Vec::new();
        let mut message_index_offsets = Vec::new();
        for (channel_id, entries) in self.chunk.index.iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            let channel_id = u16::try_from(channel_id).unwrap_or(u16::MAX);
            message_index_offsets.push((channel_id, self.position + indexes.len() as u64));
            records::message_index(&mut indexes, channel_id, entries);
        }
        self.emit(&indexes)?;
        let index = ChunkIndex {
            head,
            chunk_start,
            chunk_length,
            message_index_offsets,
            message_index_length: indexes.len() as u64,
        };
        records::chunk_index(&mut self.summary.chunk_indexes, &index);
        self.stats.chunk_count += 1;
        Ok(())
    }

    /// What the file was written to.
    pub fn into_inner(self) -> W {
        self.out
    }

    /// Finishes the open chunk, writes DataEnd, the summary, the footer and the magic,
    /// and flushes: the file is complete, and the writer closed (a second `finish`, or
    /// anything else, is an error).
    pub fn finish(&mut self) -> io::Result<()> {
        self.check_open()?;
        self.finish_chunk()?;
        let mut end = Vec::new();
        records::data_end(&mut end, self.data_crc.clone().finalize());
        self.emit(&end)?;
        let summary = self.summary_and_footer();
        self.closed = Some("the file is finished");
        self.out.write_all(&summary)?;
        self.position += summary.len() as u64;
        self.out.flush()
    }

    /// The summary section, the footer and the closing magic, for a summary starting at
    /// the current position.
    fn summary_and_footer(&mut self) -> Vec<u8> {
        let start = self.position;
        self.stats.channel_message_counts = (1..self.message_counts.len())
            .filter(|&id| self.message_counts[id] > 0)
            .map(|id| {
                (
                    u16::try_from(id).unwrap_or(u16::MAX),
                    self.message_counts[id],
                )
            })
            .collect();
        self.stats.message_count = self.message_counts.iter().sum();
        (self.stats.message_start_ns, self.stats.message_end_ns) = self.span_ns.unwrap_or((0, 0));
        let mut statistics = Vec::new();
        records::statistics(&mut statistics, &self.stats);
        let groups: [(u8, &[u8]); 6] = [
            (op::SCHEMA, &self.summary.schemas),
            (op::CHANNEL, &self.summary.channels),
            (op::STATISTICS, &statistics),
            (op::CHUNK_INDEX, &self.summary.chunk_indexes),
            (op::ATTACHMENT_INDEX, &self.summary.attachment_indexes),
            (op::METADATA_INDEX, &self.summary.metadata_indexes),
        ];
        let mut summary = Vec::new();
        let mut offsets = Vec::new();
        for (opcode, group) in groups.into_iter().filter(|(_, g)| !g.is_empty()) {
            let group_start = start + summary.len() as u64;
            summary.extend_from_slice(group);
            records::summary_offset(&mut offsets, opcode, group_start, group.len() as u64);
        }
        let offsets_start = start + summary.len() as u64;
        summary.extend_from_slice(&offsets);
        records::footer_before_crc(&mut summary, start, offsets_start);
        let crc = crc32fast::hash(&summary);
        records::u32(&mut summary, crc);
        summary.extend_from_slice(crate::framing::MAGIC);
        summary
    }
}

/// A schema or channel record, which `encode` appends: into the summary's `group`
/// and, the same bytes, into the open `chunk`, so its messages' readers meet it first.
fn declare(group: &mut Vec<u8>, chunk: &mut Vec<u8>, encode: impl FnOnce(&mut Vec<u8>)) {
    let at = group.len();
    encode(group);
    chunk.extend_from_slice(&group[at..]);
}

/// The id after `count` ids given out (they start at 1), or `Err` past 16 bits.
fn next_id(count: u32, what: &str) -> io::Result<u16> {
    u16::try_from(count + 1).map_err(|_| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("more than 65,535 {what}: MCAP ids are 16 bits"),
        )
    })
}

/// The span `span` (earliest, latest) widened to take in `t`.
fn widen(span: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    match span {
        Some((start, end)) => (start.min(t), end.max(t)),
        None => (t, t),
    }
}

/// Takes `room` bytes, then fails as a full disk does (for tests here and in the
/// recorder).
#[cfg(test)]
pub(crate) struct FillsUp {
    pub(crate) room: usize,
}

#[cfg(test)]
impl Write for FillsUp {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if buf.len() > self.room {
            return Err(io::Error::from_raw_os_error(28));
        }
        self.room -= buf.len();
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::Record;

    const TOPICS: [&str; 3] = ["/a", "/b", "/c"];

    /// Chunks of 1 KiB, so that a few dozen messages fill several.
    fn small_chunks() -> WriterOptions {
        WriterOptions {
            chunk_size_bytes: 1024,
            ..WriterOptions::default()
        }
    }

    /// A file with three channels, 60 messages over several small chunks, a metadata
    /// record in the middle, an attachment and a flush: everything a run log holds.
    fn written() -> Vec<u8> {
        let mut w = McapWriter::new(Vec::new(), small_chunks()).unwrap();
        let mut ids = Vec::new();
        for topic in TOPICS {
            let schema = w
                .add_schema(&format!("s{topic}"), "jsonschema", b"{}")
                .unwrap();
            ids.push(w.add_channel(schema, topic, "json").unwrap());
        }
        for i in 0..60u32 {
            let header = MessageHeader {
                channel_id: ids[i as usize % 3],
                sequence: i / 3 + 1,
                log_time_ns: 1_000 + u64::from(i) * 10,
            };
            let text = format!("{{\"i\":{i},\"pad\":\"{}\"}}", "x".repeat(40));
            assert!(w
                .message(&header, |out| {
                    out.extend_from_slice(text.as_bytes());
                    true
                })
                .unwrap());
            if i == 30 {
                let map = BTreeMap::from([("k".to_string(), "v".to_string())]);
                w.metadata("mid", &map).unwrap();
                w.flush().unwrap();
            }
        }
        let refused = MessageHeader {
            channel_id: ids[0],
            sequence: 99,
            log_time_ns: 5,
        };
        assert!(!w
            .message(&refused, |out| {
                out.extend_from_slice(b"half");
                false
            })
            .unwrap());
        w.attachment(&Attachment {
            log_time_ns: 2_000,
            create_time_ns: 3_000,
            name: "prompt.txt",
            media_type: "text/plain",
            data: b"pick the raspberry",
        })
        .unwrap();
        w.finish().unwrap();
        w.into_inner()
    }

    #[test]
    fn our_reader_finds_every_crc_and_every_message_in_order() {
        let bytes = written();
        let mut messages = Vec::new();
        let integrity = crate::framing::walk(&bytes, |record| {
            if let Record::Message { log_time_ns, .. } = record {
                messages.push(log_time_ns);
            }
            Ok(())
        })
        .unwrap();
        assert!(integrity.finished, "{integrity:?}");
        assert_eq!(integrity.data_section_crc, crate::CrcStatus::Matched);
        assert_eq!(integrity.summary_crc, crate::CrcStatus::Matched);
        assert!(integrity.chunks_checked > 2, "{integrity:?}");
        assert_eq!(integrity.chunks_without_crc, 0);
        assert_eq!(integrity.attachments_checked, 1);
        let expected: Vec<u64> = (0..60).map(|i| 1_000 + i * 10).collect();
        assert_eq!(
            messages, expected,
            "the refused message left nothing behind"
        );
    }

    #[test]
    fn the_mcap_crate_reads_messages_summary_and_indexes_alike() {
        let bytes = written();
        let options = mcap::read::Options::ValidateChunkCrcs.into();
        let streamed: Vec<_> = mcap::MessageStream::new_with_options(&bytes, options)
            .unwrap()
            .map(Result::unwrap)
            .collect();
        assert_eq!(streamed.len(), 60);
        for (i, m) in streamed.iter().enumerate() {
            assert_eq!(m.channel.topic, TOPICS[i % 3]);
            assert_eq!(m.log_time, 1_000 + i as u64 * 10);
            assert_eq!(m.sequence, i as u32 / 3 + 1);
            assert!(m.data.starts_with(format!("{{\"i\":{i},").as_bytes()));
        }
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, 60);
        assert_eq!((stats.schema_count, stats.channel_count), (3, 3));
        assert_eq!((stats.metadata_count, stats.attachment_count), (1, 1));
        assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
        assert_eq!(
            (stats.message_start_time, stats.message_end_time),
            (1_000, 1_590)
        );
        assert!(stats.channel_message_counts.values().all(|&n| n == 20));
        let mut indexed = 0;
        for chunk in &summary.chunk_indexes {
            for (channel, entries) in summary.read_message_indexes(&bytes, chunk).unwrap() {
                for entry in entries {
                    let m = summary.seek_message(&bytes, chunk, &entry).unwrap();
                    assert_eq!(
                        (m.log_time, &m.channel.topic),
                        (entry.log_time, &channel.topic)
                    );
                    indexed += 1;
                }
            }
            let in_chunk: Vec<_> = summary.stream_chunk(&bytes, chunk).unwrap().collect();
            let times: Vec<u64> = in_chunk.into_iter().map(|m| m.unwrap().log_time).collect();
            assert_eq!(
                (times.iter().min(), times.iter().max()),
                (
                    Some(&chunk.message_start_time),
                    Some(&chunk.message_end_time)
                )
            );
        }
        assert_eq!(indexed, 60, "every message is indexed once");
        let attachment = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).unwrap();
        assert_eq!(&attachment.data[..], b"pick the raspberry");
        let metadata = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
        assert_eq!(
            (metadata.name.as_str(), &metadata.metadata["k"][..]),
            ("mid", "v")
        );
    }

    #[test]
    fn a_file_without_messages_is_complete_and_says_so() {
        let mut w = McapWriter::new(Vec::new(), small_chunks()).unwrap();
        w.finish().unwrap();
        let summary = mcap::Summary::read(w.out.as_slice()).unwrap().unwrap();
        assert_eq!(summary.stats.unwrap().message_count, 0);
        let integrity = crate::framing::walk(w.out.as_slice(), |_| Ok(())).unwrap();
        assert!(integrity.finished);
    }

    #[test]
    fn after_a_failed_write_or_a_finish_nothing_more_is_written() {
        let mut w = McapWriter::new(FillsUp { room: 200 }, small_chunks()).unwrap();
        let schema = w.add_schema("s", "jsonschema", b"{}").unwrap();
        let channel = w.add_channel(schema, "/a", "json").unwrap();
        let big = BTreeMap::from([("k".to_string(), "v".repeat(400))]);
        let e = w.metadata("too big", &big).unwrap_err();
        assert_eq!(e.raw_os_error(), Some(28));
        // Its offsets would no longer be the file's: every call is refused, saying why.
        let header = MessageHeader {
            channel_id: channel,
            sequence: 1,
            log_time_ns: 1,
        };
        let refused = w.message(&header, |_| true).unwrap_err();
        assert!(
            refused.to_string().contains("an earlier write failed"),
            "{refused}"
        );
        assert!(w.flush().is_err() && w.finish().is_err());
        assert!(w.add_schema("t", "jsonschema", b"{}").is_err());
        assert_eq!(
            w.stats.metadata_count, 0,
            "the failed record is not indexed"
        );

        let mut w = McapWriter::new(Vec::new(), small_chunks()).unwrap();
        w.finish().unwrap();
        let again = w.finish().unwrap_err();
        assert!(again.to_string().contains("finished"), "{again}");
    }

    #[test]
    fn ids_past_sixteen_bits_are_refused_not_repeated() {
        let mut w = McapWriter::new(Vec::new(), WriterOptions::default()).unwrap();
        for i in 1..=u16::MAX {
            assert_eq!(w.add_schema("s", "", b"").unwrap(), i);
        }
        let e = w.add_schema("s", "", b"").unwrap_err();
        assert!(e.to_string().contains("65,535 schemas"), "{e}");
    }

    #[test]
    fn a_message_on_a_channel_never_added_is_an_error_not_a_panic() {
        let mut w = McapWriter::new(Vec::new(), small_chunks()).unwrap();
        let header = MessageHeader {
            channel_id: 4,
            sequence: 1,
            log_time_ns: 0,
        };
        let e = w.message(&header, |_| true).unwrap_err();
        assert!(e.to_string().contains("channel 4"), "{e}");
    }
}
