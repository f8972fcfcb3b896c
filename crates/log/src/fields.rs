//! The fields of MCAP records, read from a record's bytes with every length checked
//! against the bytes left in the record before it is used, so no length field can make
//! the reader allocate (or slice) beyond what the file holds.

use std::collections::BTreeMap;

use crate::bounded::size_text;

/// A position in one record's bytes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fields<'a> {
    bytes: &'a [u8],
    at: usize,
    /// What `bytes` are, for errors (`the record`).
    within: &'static str,
}

impl<'a> Fields<'a> {
    /// The fields of one record's body.
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self::within(bytes, "the record")
    }

    /// Fields of `bytes`, which errors call `within` (`the chunk`).
    pub(crate) fn within(bytes: &'a [u8], within: &'static str) -> Self {
        Self {
            bytes,
            at: 0,
            within,
        }
    }

    /// Bytes not read yet.
    pub(crate) fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// The next `len` bytes; `what` names the field in the error.
    pub(crate) fn bytes(&mut self, len: u64, what: &str) -> Result<&'a [u8], String> {
        let left = self.left();
        match usize::try_from(len) {
            Ok(n) if n <= left => {
                let out = &self.bytes[self.at..self.at + n];
                self.at += n;
                Ok(out)
            }
            _ => Err(format!(
                "{what} declares {}, but only {} are left in {}",
                size_text(len),
                size_text(left as u64),
                self.within
            )),
        }
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        let bytes = self.bytes(N as u64, what)?;
        let mut out = [0; N];
        out.copy_from_slice(bytes);
        Ok(out)
    }

    pub(crate) fn u16(&mut self, what: &str) -> Result<u16, String> {
        self.array(what).map(u16::from_le_bytes)
    }

    pub(crate) fn u32(&mut self, what: &str) -> Result<u32, String> {
        self.array(what).map(u32::from_le_bytes)
    }

    pub(crate) fn u64(&mut self, what: &str) -> Result<u64, String> {
        self.array(what).map(u64::from_le_bytes)
    }

    /// A string: u32 length, then UTF-8.
    pub(crate) fn string(&mut self, what: &str) -> Result<&'a str, String> {
        let len = self.u32(what)?;
        let bytes = self.bytes(u64::from(len), what)?;
        std::str::from_utf8(bytes).map_err(|e| format!("{what} is not UTF-8: {e}"))
    }

    /// Bytes with a u32 length.
    pub(crate) fn bytes_u32(&mut self, what: &str) -> Result<&'a [u8], String> {
        let len = self.u32(what)?;
        self.bytes(u64::from(len), what)
    }

    /// Bytes with a u64 length.
    pub(crate) fn bytes_u64(&mut self, what: &str) -> Result<&'a [u8], String> {
        let len = self.u64(what)?;
        self.bytes(len, what)
    }

    /// A `Map<string, string>`: u32 length in bytes, then key and value strings.
    pub(crate) fn string_map(&mut self, what: &str) -> Result<BTreeMap<String, String>, String> {
        let mut entries = Fields::new(self.bytes_u32(what)?);
        let mut map = BTreeMap::new();
        while entries.left() > 0 {
            let key = entries.string(&format!("a key of {what}"))?;
            let value = entries.string(&format!("the value of {what} {key:?}"))?;
            if map.insert(key.to_string(), value.to_string()).is_some() {
                return Err(format!("{what} has the key {key:?} twice"));
            }
        }
        Ok(map)
    }

    /// Everything not read yet.
    pub(crate) fn rest(&mut self) -> &'a [u8] {
        let out = &self.bytes[self.at..];
        self.at = self.bytes.len();
        out
    }
}

/// The records a run log's reader uses, parsed; anything else is `Other`.
#[derive(Debug)]
pub(crate) enum Record<'a> {
    Schema {
        id: u16,
        name: &'a str,
        encoding: &'a str,
        data: &'a [u8],
    },
    Channel {
        id: u16,
        schema_id: u16,
        topic: &'a str,
        message_encoding: &'a str,
    },
    Message {
        channel_id: u16,
        sequence: u32,
        log_time_ns: u64,
        data: &'a [u8],
    },
    Metadata {
        name: &'a str,
        map: BTreeMap<String, String>,
    },
    Attachment(Attachment<'a>),
    Other,
}

/// An attachment's fields and what its CRC says.
#[derive(Debug)]
pub(crate) struct Attachment<'a> {
    pub name: &'a str,
    pub media_type: &'a str,
    pub data: &'a [u8],
    /// The recorded CRC and the one computed over the fields before it.
    pub crc: (u32, u32),
}

/// Opcode and length of every record, bytes.
pub(crate) const HEAD_BYTES: usize = 1 + 8;

/// A footer's fields: summary start, summary offset start, summary CRC, bytes.
pub(crate) const FOOTER_BODY_BYTES: usize = 8 + 8 + 4;

/// MCAP opcodes (the spec's numbers).
pub(crate) mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// The kind of record an opcode names, in words.
pub(crate) fn kind(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}

/// Parses the body of a record the reader uses (trailing fields a later MCAP version may
/// add are ignored, as the spec asks).
pub(crate) fn parse(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    let mut f = Fields::new(body);
    Ok(match opcode {
        op::SCHEMA => Record::Schema {
            id: f.u16("the schema id")?,
            name: f.string("the schema name")?,
            encoding: f.string("the schema encoding")?,
            data: f.bytes_u32("the schema data")?,
        },
        op::CHANNEL => Record::Channel {
            id: f.u16("the channel id")?,
            schema_id: f.u16("the schema id")?,
            topic: f.string("the topic")?,
            message_encoding: f.string("the message encoding")?,
        },
        op::MESSAGE => {
            let channel_id = f.u16("the channel id")?;
            let sequence = f.u32("the sequence number")?;
            let log_time_ns = f.u64("the log time")?;
            f.u64("the publish time")?;
            Record::Message {
                channel_id,
                sequence,
                log_time_ns,
                data: f.rest(),
            }
        }
        op::METADATA => Record::Metadata {
            name: f.string("the name")?,
            map: f.string_map("the map")?,
        },
        op::ATTACHMENT => Record::Attachment(attachment(body)?),
        _ => Record::Other,
    })
}

/// Parses an attachment record's body, computing the CRC of its fields.
pub(crate) fn attachment(body: &[u8]) -> Result<Attachment<'_>, String> {
    let mut f = Fields::new(body);
    f.u64("the log time")?;
    f.u64("the create time")?;
    let name = f.string("the name")?;
    let media_type = f.string("the media type")?;
    let data = f.bytes_u64("the data")?;
    let covered = &body[..body.len() - f.left()];
    let recorded = f.u32("the CRC")?;
    Ok(Attachment {
        name,
        media_type,
        data,
        crc: (recorded, crc32fast::hash(covered)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_past_the_record_are_errors_naming_the_field() {
        let mut f = Fields::new(&[255, 255, 255, 255, b'a']);
        let e = f.string("the topic").unwrap_err();
        assert_eq!(
            e,
            "the topic declares 4 GiB, but only 1 bytes are left in the record"
        );
        let e = Fields::new(&[1]).u32("the CRC").unwrap_err();
        assert!(e.starts_with("the CRC declares 4 bytes"), "{e}");
    }

    #[test]
    fn a_map_is_read_entry_by_entry() {
        let mut body = 24u32.to_le_bytes().to_vec();
        for s in ["k", "v", "key", "val"] {
            body.extend((s.len() as u32).to_le_bytes());
            body.extend(s.as_bytes());
        }
        let map = Fields::new(&body).string_map("the map").unwrap();
        assert_eq!(map["k"], "v");
        assert_eq!(map["key"], "val");
        body[0] = 25;
        assert!(Fields::new(&body).string_map("the map").is_err());
    }

    #[test]
    fn an_attachment_without_room_for_its_crc_is_an_error_not_a_panic() {
        let mut body = vec![0; 16];
        body.extend(1u32.to_le_bytes());
        body.push(b'a');
        body.extend(0u32.to_le_bytes());
        body.extend(2u64.to_le_bytes());
        body.extend(b"hi\x00");
        let e = parse(op::ATTACHMENT, &body).unwrap_err();
        assert!(e.contains("the CRC"), "{e}");
    }
}
