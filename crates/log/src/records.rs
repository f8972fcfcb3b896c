//! MCAP records encoded into a buffer: one function per record the recorder writes, each
//! appending the opcode, the length and the fields, little-endian, as the MCAP spec lays
//! them out (the reader's side of the same layout is [`crate::fields`]). Pure: no I/O,
//! no state but the buffer.

use std::collections::BTreeMap;

use crate::fields::{op, FOOTER_BODY_BYTES, HEAD_BYTES};

/// Starts a record of `opcode` whose length [`end`] fills in; returns where it starts.
pub(crate) fn begin(buf: &mut Vec<u8>, opcode: u8) -> usize {
    let at = buf.len();
    buf.push(opcode);
    buf.extend_from_slice(&[0; 8]);
    at
}

/// Ends the record [`begin`] started at `at`: its length is what was appended since.
pub(crate) fn end(buf: &mut [u8], at: usize) {
    let len = (buf.len() - at - HEAD_BYTES) as u64;
    buf[at + 1..at + HEAD_BYTES].copy_from_slice(&len.to_le_bytes());
}

pub(crate) fn u16(buf: &mut Vec<u8>, v: u16) {
    buf.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn u32(buf: &mut Vec<u8>, v: u32) {
    buf.extend_from_slice(&v.to_le_bytes());
}

pub(crate) fn u64(buf: &mut Vec<u8>, v: u64) {
    buf.extend_from_slice(&v.to_le_bytes());
}

/// A length that must fit the u32 of its field (strings, maps, schema data): the
/// recorder's own names and a schema are far below 4 GiB, so this never truncates.
fn len_u32(len: usize) -> u32 {
    u32::try_from(len).unwrap_or(u32::MAX)
}

/// A string: u32 length, then UTF-8.
pub(crate) fn string(buf: &mut Vec<u8>, s: &str) {
    u32(buf, len_u32(s.len()));
    buf.extend_from_slice(s.as_bytes());
}

/// A map of strings: u32 length of the entries in bytes, then key, value, key, ...
fn string_map(buf: &mut Vec<u8>, map: &BTreeMap<String, String>) {
    let len: usize = map.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
    u32(buf, len_u32(len));
    for (key, value) in map {
        string(buf, key);
        string(buf, value);
    }
}

/// The header: profile and library.
pub(crate) fn header(buf: &mut Vec<u8>, profile: &str, library: &str) {
    let at = begin(buf, op::HEADER);
    string(buf, profile);
    string(buf, library);
    end(buf, at);
}

/// A schema: id, name, encoding, data.
pub(crate) fn schema(buf: &mut Vec<u8>, id: u16, name: &str, encoding: &str, data: &[u8]) {
    let at = begin(buf, op::SCHEMA);
    u16(buf, id);
    string(buf, name);
    string(buf, encoding);
    u32(buf, len_u32(data.len()));
    buf.extend_from_slice(data);
    end(buf, at);
}

/// A channel with no metadata: id, schema id, topic, message encoding.
pub(crate) fn channel(buf: &mut Vec<u8>, id: u16, schema_id: u16, topic: &str, encoding: &str) {
    let at = begin(buf, op::CHANNEL);
    u16(buf, id);
    u16(buf, schema_id);
    string(buf, topic);
    string(buf, encoding);
    string_map(buf, &BTreeMap::new());
    end(buf, at);
}

/// Where a message goes and when: the fields before its data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageHeader {
    /// The channel, as [`crate::writer::McapWriter::add_channel`] numbered it.
    pub channel_id: u16,
    /// The message's number on its channel.
    pub sequence: u32,
    /// ns since the Unix epoch (the publish time is the same).
    pub log_time_ns: u64,
}

/// Starts a message record: its fields up to the data, which the caller appends before
/// [`end`]ing it at the returned offset.
pub(crate) fn begin_message(buf: &mut Vec<u8>, header: &MessageHeader) -> usize {
    let at = begin(buf, op::MESSAGE);
    u16(buf, header.channel_id);
    u32(buf, header.sequence);
    u64(buf, header.log_time_ns);
    u64(buf, header.log_time_ns);
    at
}

/// A chunk's fields before its records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ChunkHead {
    /// Earliest and latest log time of its messages, ns (0, 0 without messages).
    pub message_start_ns: u64,
    pub message_end_ns: u64,
    pub uncompressed_bytes: u64,
    pub uncompressed_crc: u32,
    pub compression: &'static str,
    pub compressed_bytes: u64,
}

/// A chunk's opcode, length and fields, up to the records the caller writes after it.
pub(crate) fn chunk_head(buf: &mut Vec<u8>, head: &ChunkHead) {
    let fields = 8 + 8 + 8 + 4 + 4 + head.compression.len() as u64 + 8;
    buf.push(op::CHUNK);
    u64(buf, fields + head.compressed_bytes);
    u64(buf, head.message_start_ns);
    u64(buf, head.message_end_ns);
    u64(buf, head.uncompressed_bytes);
    u32(buf, head.uncompressed_crc);
    string(buf, head.compression);
    u64(buf, head.compressed_bytes);
}

/// The index of one channel's messages in a chunk: (log time ns, offset of the message
/// record in the chunk's uncompressed records).
pub(crate) fn message_index(buf: &mut Vec<u8>, channel_id: u16, entries: &[(u64, u64)]) {
    let at = begin(buf, op::MESSAGE_INDEX);
    u16(buf, channel_id);
    u32(buf, len_u32(entries.len() * 16));
    for &(log_time_ns, offset) in entries {
        u64(buf, log_time_ns);
        u64(buf, offset);
    }
    end(buf, at);
}

/// Where a chunk is and what it holds, for the summary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ChunkIndex {
    pub head: ChunkHead,
    /// Where the chunk record starts in the file and its whole length, bytes.
    pub chunk_start: u64,
    pub chunk_length: u64,
    /// Each channel's message index record: channel id and file offset.
    pub message_index_offsets: Vec<(u16, u64)>,
    /// All the chunk's message index records, bytes.
    pub message_index_length: u64,
}

pub(crate) fn chunk_index(buf: &mut Vec<u8>, index: &ChunkIndex) {
    let at = begin(buf, op::CHUNK_INDEX);
    u64(buf, index.head.message_start_ns);
    u64(buf, index.head.message_end_ns);
    u64(buf, index.chunk_start);
    u64(buf, index.chunk_length);
    u32(buf, len_u32(index.message_index_offsets.len() * 10));
    for &(channel_id, offset) in &index.message_index_offsets {
        u16(buf, channel_id);
        u64(buf, offset);
    }
    u64(buf, index.message_index_length);
    string(buf, index.head.compression);
    u64(buf, index.head.compressed_bytes);
    u64(buf, index.head.uncompressed_bytes);
    end(buf, at);
}

/// A file attached to a log (the prompt, the LLM's response).
#[derive(Debug, Clone, Copy)]
pub struct Attachment<'a> {
    /// When it belongs in the run, ns since the Unix epoch.
    pub log_time_ns: u64,
    /// When it was made, ns since the Unix epoch.
    pub create_time_ns: u64,
    /// Its file name (`prompt.txt`).
    pub name: &'a str,
    /// Its media type (`text/plain`).
    pub media_type: &'a str,
    /// Its bytes.
    pub data: &'a [u8],
}

pub(crate) fn attachment(buf: &mut Vec<u8>, a: &Attachment<'_>) {
    let at = begin(buf, op::ATTACHMENT);
    u64(buf, a.log_time_ns);
    u64(buf, a.create_time_ns);
    string(buf, a.name);
    string(buf, a.media_type);
    u64(buf, a.data.len() as u64);
    buf.extend_from_slice(a.data);
    let crc = crc32fast::hash(&buf[at + HEAD_BYTES..]);
    u32(buf, crc);
    end(buf, at);
}

/// Where an attachment is (its record's offset and length), for the summary.
pub(crate) fn attachment_index(buf: &mut Vec<u8>, offset: u64, length: u64, a: &Attachment<'_>) {
    let at = begin(buf, op::ATTACHMENT_INDEX);
    u64(buf, offset);
    u64(buf, length);
    u64(buf, a.log_time_ns);
    u64(buf, a.create_time_ns);
    u64(buf, a.data.len() as u64);
    string(buf, a.name);
    string(buf, a.media_type);
    end(buf, at);
}

pub(crate) fn metadata(buf: &mut Vec<u8>, name: &str, map: &BTreeMap<String, String>) {
    let at = begin(buf, op::METADATA);
    string(buf, name);
    string_map(buf, map);
    end(buf, at);
}

/// Where a metadata record is (offset and length), for the summary.
pub(crate) fn metadata_index(buf: &mut Vec<u8>, offset: u64, length: u64, name: &str) {
    let at = begin(buf, op::METADATA_INDEX);
    u64(buf, offset);
    u64(buf, length);
    string(buf, name);
    end(buf, at);
}

/// What the file holds, in numbers.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct Statistics {
    pub message_count: u64,
    pub schema_count: u16,
    pub channel_count: u32,
    pub attachment_count: u32,
    pub metadata_count: u32,
    pub chunk_count: u32,
    /// Earliest and latest message log time, ns (0, 0 without messages).
    pub message_start_ns: u64,
    pub message_end_ns: u64,
    /// Messages per channel id, for the channels that have any.
    pub channel_message_counts: Vec<(u16, u64)>,
}

pub(crate) fn statistics(buf: &mut Vec<u8>, s: &Statistics) {
    let at = begin(buf, op::STATISTICS);
    u64(buf, s.message_count);
    u16(buf, s.schema_count);
    u32(buf, s.channel_count);
    u32(buf, s.attachment_count);
    u32(buf, s.metadata_count);
    u32(buf, s.chunk_count);
    u64(buf, s.message_start_ns);
    u64(buf, s.message_end_ns);
    u32(buf, len_u32(s.channel_message_counts.len() * 10));
    for &(channel_id, count) in &s.channel_message_counts {
        u16(buf, channel_id);
        u64(buf, count);
    }
    end(buf, at);
}

/// Where a group of summary records of one opcode is.
pub(crate) fn summary_offset(buf: &mut Vec<u8>, group_opcode: u8, start: u64, length: u64) {
    let at = begin(buf, op::SUMMARY_OFFSET);
    buf.push(group_opcode);
    u64(buf, start);
    u64(buf, length);
    end(buf, at);
}

pub(crate) fn data_end(buf: &mut Vec<u8>, data_section_crc: u32) {
    let at = begin(buf, op::DATA_END);
    u32(buf, data_section_crc);
    end(buf, at);
}

/// The footer up to its CRC, which covers the summary and these bytes: the caller
/// appends it.
pub(crate) fn footer_before_crc(buf: &mut Vec<u8>, summary_start: u64, summary_offset_start: u64) {
    buf.push(op::FOOTER);
    u64(buf, FOOTER_BODY_BYTES as u64);
    u64(buf, summary_start);
    u64(buf, summary_offset_start);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::{self, Fields, Record};

    /// The body of the one record in `buf`, after checking its opcode and length.
    fn body(buf: &[u8], opcode: u8) -> &[u8] {
        assert_eq!(buf[0], opcode);
        let len = u64::from_le_bytes(buf[1..9].try_into().unwrap());
        assert_eq!(len as usize, buf.len() - HEAD_BYTES, "length field");
        &buf[HEAD_BYTES..]
    }

    #[test]
    fn a_schema_and_a_channel_read_back_with_the_readers_parser() {
        let mut buf = Vec::new();
        schema(&mut buf, 3, "deligrasp.Sample", "jsonschema", b"{}");
        match fields::parse(op::SCHEMA, body(&buf, op::SCHEMA)).unwrap() {
            Record::Schema {
                id,
                name,
                encoding,
                data,
            } => assert_eq!(
                (id, name, encoding, data),
                (3, "deligrasp.Sample", "jsonschema", &b"{}"[..])
            ),
            other => panic!("{other:?}"),
        }
        let mut buf = Vec::new();
        channel(&mut buf, 7, 3, "/gripper/sample", "json");
        match fields::parse(op::CHANNEL, body(&buf, op::CHANNEL)).unwrap() {
            Record::Channel {
                id,
                schema_id,
                topic,
                message_encoding,
            } => assert_eq!(
                (id, schema_id, topic, message_encoding),
                (7, 3, "/gripper/sample", "json")
            ),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_message_is_its_header_then_its_data() {
        let mut buf = Vec::new();
        let header = MessageHeader {
            channel_id: 2,
            sequence: 9,
            log_time_ns: 1_000_000_007,
        };
        let at = begin_message(&mut buf, &header);
        buf.extend_from_slice(b"{\"a\":1}");
        end(&mut buf, at);
        let mut f = Fields::new(body(&buf, op::MESSAGE));
        assert_eq!(f.u16("channel").unwrap(), 2);
        assert_eq!(f.u32("sequence").unwrap(), 9);
        assert_eq!(f.u64("log time").unwrap(), 1_000_000_007);
        assert_eq!(f.u64("publish time").unwrap(), 1_000_000_007);
        assert_eq!(f.bytes(f.left() as u64, "data").unwrap(), b"{\"a\":1}");
    }

    #[test]
    fn an_attachments_crc_covers_its_fields_as_the_reader_computes_it() {
        let mut buf = Vec::new();
        let a = Attachment {
            log_time_ns: 5,
            create_time_ns: 6,
            name: "prompt.txt",
            media_type: "text/plain",
            data: b"hello",
        };
        attachment(&mut buf, &a);
        let parsed = fields::attachment(body(&buf, op::ATTACHMENT)).unwrap();
        assert_eq!((parsed.name, parsed.data), ("prompt.txt", &b"hello"[..]));
        assert_eq!(parsed.crc.0, parsed.crc.1, "recorded and computed CRC");
        assert_ne!(parsed.crc.0, 0);
    }

    #[test]
    fn a_chunk_heads_length_covers_the_records_that_follow_it() {
        let mut buf = Vec::new();
        let head = ChunkHead {
            message_start_ns: 1,
            message_end_ns: 2,
            uncompressed_bytes: 3,
            uncompressed_crc: 4,
            compression: "zstd",
            compressed_bytes: 5,
        };
        chunk_head(&mut buf, &head);
        buf.extend_from_slice(&[0xAA; 5]);
        let body = body(&buf, op::CHUNK);
        let mut f = Fields::new(body);
        assert_eq!(f.u64("start").unwrap(), 1);
        assert_eq!(f.u64("end").unwrap(), 2);
        assert_eq!(f.u64("size").unwrap(), 3);
        assert_eq!(f.u32("crc").unwrap(), 4);
        assert_eq!(f.string("compression").unwrap(), "zstd");
        assert_eq!(f.bytes_u64("records").unwrap(), &[0xAA; 5]);
        assert_eq!(f.left(), 0);
    }

    #[test]
    fn map_and_array_lengths_count_bytes_not_entries() {
        let mut buf = Vec::new();
        let map = BTreeMap::from([("ab".to_string(), "cde".to_string())]);
        metadata(&mut buf, "m", &map);
        let mut f = Fields::new(body(&buf, op::METADATA));
        assert_eq!(f.string("name").unwrap(), "m");
        assert_eq!(f.u32("map length").unwrap(), 4 + 2 + 4 + 3);
        let mut buf = Vec::new();
        message_index(&mut buf, 1, &[(10, 0), (11, 40)]);
        let mut f = Fields::new(body(&buf, op::MESSAGE_INDEX));
        assert_eq!(f.u16("channel").unwrap(), 1);
        assert_eq!(f.u32("records length").unwrap(), 32);
    }
}
