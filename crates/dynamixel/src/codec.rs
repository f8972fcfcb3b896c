//! Types shared by the Protocol 1.0 and 2.0 codecs: encode/decode errors, the
//! decoder result, and borrowed views of multi-motor parameter blocks.

/// Why a packet could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// The caller's buffer cannot hold the packet.
    #[error("buffer too small: {needed} bytes needed, {capacity} available")]
    BufferTooSmall {
        /// Bytes the packet needs (a lower bound for Protocol 2.0, where stuffing may add more).
        needed: usize,
        /// Bytes the buffer has.
        capacity: usize,
    },
    /// The parameters do not fit the protocol's LEN field.
    #[error("packet too long: {params_len} parameter bytes, at most {max} allowed")]
    TooLong {
        /// Parameter bytes requested.
        params_len: usize,
        /// Protocol limit.
        max: usize,
    },
    /// The motor ID is outside the protocol's range.
    #[error("invalid motor ID {id}")]
    InvalidId {
        /// The rejected ID.
        id: u8,
    },
    /// A SYNC_WRITE entry's data length differs from the declared one.
    #[error("sync write entry for motor {id} has {actual} data bytes, expected {expected}")]
    SyncDataLength {
        /// Motor of the offending entry.
        id: u8,
        /// Declared data length.
        expected: usize,
        /// Length of the entry's data.
        actual: usize,
    },
}

/// Why a received byte sequence is not a valid packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The packet is not complete yet: read at least `needed` more bytes.
    #[error("incomplete packet: at least {needed} more bytes needed")]
    Incomplete {
        /// Lower bound on the bytes still missing.
        needed: usize,
    },
    /// Protocol 1.0 checksum mismatch.
    #[error("bad checksum: computed {expected:#04x}, packet has {actual:#04x}")]
    BadChecksum {
        /// Checksum computed over the received bytes.
        expected: u8,
        /// Checksum byte in the packet.
        actual: u8,
    },
    /// Protocol 2.0 CRC mismatch.
    #[error("bad CRC: computed {expected:#06x}, packet has {actual:#06x}")]
    BadCrc {
        /// CRC computed over the received bytes.
        expected: u16,
        /// CRC in the packet.
        actual: u16,
    },
    /// The LEN field is too small for the packet kind.
    #[error("bad length field {length}")]
    BadLength {
        /// The LEN field as received.
        length: u16,
    },
    /// The packet carries an ID that no motor may use (e.g. 0xFF).
    #[error("invalid ID {id:#04x} in packet")]
    InvalidId {
        /// The ID byte as received.
        id: u8,
    },
    /// A valid status packet, but from another motor.
    #[error("wrong motor ID: expected {expected}, got {actual}")]
    WrongId {
        /// ID the request was addressed to.
        expected: u8,
        /// ID in the status packet.
        actual: u8,
    },
    /// A Protocol 2.0 packet whose instruction is not STATUS (0x55).
    #[error("not a status packet (instruction {instruction:#04x})")]
    NotStatus {
        /// Instruction byte found.
        instruction: u8,
    },
    /// A known instruction with a parameter block of the wrong shape.
    #[error("bad parameters for instruction {instruction:#04x}: {params_len} bytes")]
    BadParameters {
        /// Instruction byte.
        instruction: u8,
        /// Parameter bytes received.
        params_len: usize,
    },
    /// A status packet whose parameter count differs from what was requested.
    #[error("unexpected reply length: expected {expected} data bytes, got {actual}")]
    UnexpectedDataLength {
        /// Data bytes requested.
        expected: usize,
        /// Data bytes received.
        actual: usize,
    },
}

/// Result of one decode attempt over a receive buffer.
///
/// `consumed` is how many leading bytes the caller should drop before the next
/// attempt, whatever the outcome: garbage before a header, the whole packet on
/// success, or one byte past a rejected header so the next attempt resynchronises.
/// On [`DecodeError::Incomplete`] it only covers the garbage: keep the rest and
/// append more bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
#[must_use]
pub struct Decoded<T> {
    /// Leading bytes to drop.
    pub consumed: usize,
    /// The packet, or why there is none.
    pub result: Result<T, DecodeError>,
}

impl<T> Decoded<T> {
    /// A successful decode.
    pub(crate) fn ok(consumed: usize, value: T) -> Self {
        Self {
            consumed,
            result: Ok(value),
        }
    }

    /// A failed decode.
    pub(crate) fn err(consumed: usize, error: DecodeError) -> Self {
        Self {
            consumed,
            result: Err(error),
        }
    }

    /// Transforms the value, keeping `consumed`.
    pub fn map<U>(self, f: impl FnOnce(T) -> U) -> Decoded<U> {
        Decoded {
            consumed: self.consumed,
            result: self.result.map(f),
        }
    }

    /// Transforms the value with a fallible step, keeping `consumed`.
    pub fn and_then<U>(self, f: impl FnOnce(T) -> Result<U, DecodeError>) -> Decoded<U> {
        Decoded {
            consumed: self.consumed,
            result: self.result.and_then(f),
        }
    }
}

/// Borrowed view of a SYNC_WRITE parameter block: repeated `ID, data[data_len]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncEntries<'a> {
    raw: &'a [u8],
    data_len: usize,
}

impl<'a> SyncEntries<'a> {
    /// Wraps `raw` if its length is a whole number of `1 + data_len` entries.
    pub fn new(raw: &'a [u8], data_len: usize) -> Option<Self> {
        let stride = data_len.checked_add(1)?;
        raw.len()
            .is_multiple_of(stride)
            .then_some(Self { raw, data_len })
    }

    /// Data bytes per motor.
    pub fn data_len(&self) -> usize {
        self.data_len
    }

    /// Number of motors addressed.
    pub fn len(&self) -> usize {
        self.raw.len() / (self.data_len + 1)
    }

    /// `true` when no motor is addressed.
    pub fn is_empty(&self) -> bool {
        self.raw.is_empty()
    }

    /// The raw parameter bytes after the address/length prefix.
    pub fn raw(&self) -> &'a [u8] {
        self.raw
    }

    /// Iterates `(id, data)` pairs.
    pub fn iter(&self) -> impl Iterator<Item = (u8, &'a [u8])> + 'a {
        // stride >= 1, so chunks_exact cannot panic.
        self.raw
            .chunks_exact(self.data_len + 1)
            .filter_map(|chunk| chunk.split_first().map(|(&id, data)| (id, data)))
    }
}

/// Little-endian `u16` from the first two bytes of `bytes`, if present.
pub(crate) fn le_u16(bytes: &[u8]) -> Option<u16> {
    match bytes {
        [lo, hi, ..] => Some(u16::from_le_bytes([*lo, *hi])),
        _ => None,
    }
}

/// Bounded writer over a caller buffer; every push is checked.
pub(crate) struct Writer<'b> {
    buf: &'b mut [u8],
    pos: usize,
}

impl<'b> Writer<'b> {
    pub(crate) fn new(buf: &'b mut [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    pub(crate) fn push(&mut self, byte: u8) -> Result<(), EncodeError> {
        let capacity = self.buf.len();
        let slot = self
            .buf
            .get_mut(self.pos)
            .ok_or(EncodeError::BufferTooSmall {
                needed: self.pos + 1,
                capacity,
            })?;
        *slot = byte;
        self.pos += 1;
        Ok(())
    }

    pub(crate) fn extend(&mut self, bytes: &[u8]) -> Result<(), EncodeError> {
        bytes.iter().try_for_each(|&b| self.push(b))
    }

    /// Overwrites an already written byte (used to patch LEN fields).
    pub(crate) fn set(&mut self, index: usize, byte: u8) {
        if let Some(slot) = self.buf.get_mut(index) {
            *slot = byte;
        }
    }

    /// Bytes written so far.
    pub(crate) fn written(&self) -> &[u8] {
        self.buf.get(..self.pos).unwrap_or_default()
    }
}
