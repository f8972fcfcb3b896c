//! Dynamixel Protocol 1.0 codec (AX-12A, the MAGPIE gripper's servos).
//!
//! Instruction: `FF FF ID LEN INST P1..PN CHK`; status: `FF FF ID LEN ERR P1..PN CHK`,
//! with `LEN = N + 2` and `CHK = !(ID + LEN + INST/ERR + ΣP)`.
//!
//! Encoders write into a caller buffer and return the packet length; nothing is
//! allocated. Decoders skip garbage up to the next header and never panic.
//!
//! ```
//! use deligrasp_dynamixel::protocol1;
//! let mut buf = [0u8; protocol1::MAX_PACKET_LEN];
//! let n = protocol1::read(&mut buf, 1, 0x2B, 1).unwrap();
//! assert_eq!(&buf[..n], &[0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC]);
//!
//! let reply = [0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB];
//! let status = protocol1::decode_status(&reply).result.unwrap();
//! assert_eq!((status.id, status.params), (1, &[32u8][..]));
//! assert!(status.error.is_empty());
//! ```

use std::fmt;
use std::ops::Range;

use super::checksum::checksum;
use super::codec::{DecodeError, Decoded, EncodeError, SyncEntries, Writer};
use super::BROADCAST_ID;

/// Packet header.
pub const HEADER: [u8; 2] = [0xFF, 0xFF];
/// Highest ID a motor may have (0xFE is broadcast, 0xFF is invalid).
pub const MAX_ID: u8 = 253;
/// Most parameter bytes a packet can carry (`LEN = N + 2` is one byte).
pub const MAX_PARAMS: usize = 253;
/// Bytes of framing around the parameters: header, ID, LEN, INST/ERR, checksum.
pub const OVERHEAD: usize = 6;
/// Longest possible packet.
pub const MAX_PACKET_LEN: usize = MAX_PARAMS + OVERHEAD;

/// Instruction codes.
pub mod instruction {
    /// PING: is the motor there?
    pub const PING: u8 = 0x01;
    /// READ: `address, length`.
    pub const READ: u8 = 0x02;
    /// WRITE: `address, data..`.
    pub const WRITE: u8 = 0x03;
    /// REG_WRITE: like WRITE, applied on ACTION.
    pub const REG_WRITE: u8 = 0x04;
    /// ACTION: apply registered writes.
    pub const ACTION: u8 = 0x05;
    /// FACTORY_RESET: restore the control table defaults (ID becomes 1!).
    pub const FACTORY_RESET: u8 = 0x06;
    /// SYNC_WRITE: `address, length, (id, data..)*` to broadcast.
    pub const SYNC_WRITE: u8 = 0x83;
    /// BULK_READ: `0x00, (length, id, address)*` (MX series; unreliable on AX).
    pub const BULK_READ: u8 = 0x92;
}

/// Human-readable name of an instruction code, for error messages.
pub fn instruction_name(code: u8) -> &'static str {
    match code {
        instruction::PING => "PING",
        instruction::READ => "READ",
        instruction::WRITE => "WRITE",
        instruction::REG_WRITE => "REG_WRITE",
        instruction::ACTION => "ACTION",
        instruction::FACTORY_RESET => "FACTORY_RESET",
        instruction::SYNC_WRITE => "SYNC_WRITE",
        instruction::BULK_READ => "BULK_READ",
        _ => "UNKNOWN",
    }
}

/// Status packet error byte: a set of flags.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ErrorFlags(u8);

impl ErrorFlags {
    /// Supply voltage outside the configured limits.
    pub const INPUT_VOLTAGE: Self = Self(1 << 0);
    /// Goal position outside the CW/CCW angle limits.
    pub const ANGLE_LIMIT: Self = Self(1 << 1);
    /// Internal temperature above the limit.
    pub const OVERHEATING: Self = Self(1 << 2);
    /// Instruction parameter out of range.
    pub const RANGE: Self = Self(1 << 3);
    /// The motor saw a bad checksum in our instruction.
    pub const CHECKSUM: Self = Self(1 << 4);
    /// Load exceeds the maximum torque.
    pub const OVERLOAD: Self = Self(1 << 5);
    /// Undefined instruction, or ACTION without REG_WRITE.
    pub const INSTRUCTION: Self = Self(1 << 6);

    const NAMED: [(Self, &'static str); 7] = [
        (Self::INPUT_VOLTAGE, "input voltage"),
        (Self::ANGLE_LIMIT, "angle limit"),
        (Self::OVERHEATING, "overheating"),
        (Self::RANGE, "range"),
        (Self::CHECKSUM, "checksum"),
        (Self::OVERLOAD, "overload"),
        (Self::INSTRUCTION, "instruction"),
    ];

    /// Wraps a raw error byte (unknown bits are kept).
    pub const fn from_bits(bits: u8) -> Self {
        Self(bits)
    }

    /// The raw error byte.
    pub const fn bits(self) -> u8 {
        self.0
    }

    /// No flag set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Every flag of `other` is set in `self`.
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// Union of two flag sets.
    pub const fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }

    /// The flags set in both.
    pub const fn intersection(self, other: Self) -> Self {
        Self(self.0 & other.0)
    }

    /// The flags of `self` not set in `other`.
    pub const fn difference(self, other: Self) -> Self {
        Self(self.0 & !other.0)
    }

    /// The flag named `name` (`"overload"`, `"input voltage"`; `_` or `-` may stand for
    /// the space), if any.
    ///
    /// ```
    /// use deligrasp_dynamixel::protocol1::ErrorFlags;
    /// assert_eq!(ErrorFlags::from_name("angle_limit"), Some(ErrorFlags::ANGLE_LIMIT));
    /// assert_eq!(ErrorFlags::from_name("tired"), None);
    /// ```
    pub fn from_name(name: &str) -> Option<Self> {
        let wanted = name.trim().to_lowercase().replace(['_', '-'], " ");
        Self::NAMED
            .into_iter()
            .find(|(_, n)| *n == wanted)
            .map(|(flag, _)| flag)
    }

    /// The names [`ErrorFlags::from_name`] knows, lowest bit first.
    pub fn known_names() -> impl Iterator<Item = &'static str> {
        Self::NAMED.into_iter().map(|(_, name)| name)
    }

    /// Names of the set flags, lowest bit first (bit 7, reserved, is named "reserved bit 7").
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        let reserved = (self.0 & 0x80 != 0).then_some("reserved bit 7");
        Self::NAMED
            .into_iter()
            .filter(move |(flag, _)| self.contains(*flag))
            .map(|(_, name)| name)
            .chain(reserved)
    }
}

impl std::ops::BitOr for ErrorFlags {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        self.union(rhs)
    }
}

impl fmt::Debug for ErrorFlags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ErrorFlags({:#04x}: {self})", self.0)
    }
}

impl fmt::Display for ErrorFlags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("no error");
        }
        for (i, name) in self.names().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            f.write_str(name)?;
        }
        Ok(())
    }
}

/// One motor's slot in a [`bulk_read`] request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkReadEntry {
    /// Motor ID.
    pub id: u8,
    /// First control-table address.
    pub address: u8,
    /// Bytes to read.
    pub length: u8,
}

fn check_target_id(id: u8) -> Result<(), EncodeError> {
    if id <= MAX_ID || id == BROADCAST_ID {
        Ok(())
    } else {
        Err(EncodeError::InvalidId { id })
    }
}

/// Writes a complete frame; `body` must push exactly `params_len` bytes.
fn encode_frame(
    buf: &mut [u8],
    id: u8,
    code: u8,
    params_len: usize,
    body: impl FnOnce(&mut Writer<'_>) -> Result<(), EncodeError>,
) -> Result<usize, EncodeError> {
    if params_len > MAX_PARAMS {
        return Err(EncodeError::TooLong {
            params_len,
            max: MAX_PARAMS,
        });
    }
    let needed = params_len + OVERHEAD;
    if buf.len() < needed {
        return Err(EncodeError::BufferTooSmall {
            needed,
            capacity: buf.len(),
        });
    }
    let mut w = Writer::new(buf);
    w.extend(&HEADER)?;
    w.push(id)?;
    // params_len <= 253 was checked, so this cannot truncate.
    w.push((params_len + 2) as u8)?;
    w.push(code)?;
    body(&mut w)?;
    let sum = checksum(w.written().get(2..).unwrap_or_default());
    w.push(sum)?;
    Ok(w.pos())
}

/// Encodes PING to `id`. Returns the packet length.
pub fn ping(buf: &mut [u8], id: u8) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_frame(buf, id, instruction::PING, 0, |_| Ok(()))
}

/// Encodes READ of `length` bytes from `address` of motor `id`.
pub fn read(buf: &mut [u8], id: u8, address: u8, length: u8) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_frame(buf, id, instruction::READ, 2, |w| {
        w.extend(&[address, length])
    })
}

fn write_like(
    buf: &mut [u8],
    code: u8,
    id: u8,
    address: u8,
    data: &[u8],
) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_frame(buf, id, code, data.len() + 1, |w| {
        w.push(address)?;
        w.extend(data)
    })
}

/// Encodes WRITE of `data` starting at `address`.
pub fn write(buf: &mut [u8], id: u8, address: u8, data: &[u8]) -> Result<usize, EncodeError> {
    write_like(buf, instruction::WRITE, id, address, data)
}

/// Encodes REG_WRITE (held until [`action`]).
pub fn reg_write(buf: &mut [u8], id: u8, address: u8, data: &[u8]) -> Result<usize, EncodeError> {
    write_like(buf, instruction::REG_WRITE, id, address, data)
}

/// Encodes ACTION (usually to [`BROADCAST_ID`]).
pub fn action(buf: &mut [u8], id: u8) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_frame(buf, id, instruction::ACTION, 0, |_| Ok(()))
}

/// Encodes FACTORY_RESET. The motor comes back with ID 1 and 1 Mbps.
pub fn factory_reset(buf: &mut [u8], id: u8) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_frame(buf, id, instruction::FACTORY_RESET, 0, |_| Ok(()))
}

/// Encodes SYNC_WRITE (always broadcast): `data_len` bytes at `address` for each
/// `(id, data)` entry. Every `data` must be exactly `data_len` long.
pub fn sync_write(
    buf: &mut [u8],
    address: u8,
    data_len: u8,
    entries: &[(u8, &[u8])],
) -> Result<usize, EncodeError> {
    for &(id, data) in entries {
        if id > MAX_ID {
            return Err(EncodeError::InvalidId { id });
        }
        if data.len() != usize::from(data_len) {
            return Err(EncodeError::SyncDataLength {
                id,
                expected: usize::from(data_len),
                actual: data.len(),
            });
        }
    }
    let params_len = 2 + entries.len() * (usize::from(data_len) + 1);
    encode_frame(
        buf,
        BROADCAST_ID,
        instruction::SYNC_WRITE,
        params_len,
        |w| {
            w.extend(&[address, data_len])?;
            entries.iter().try_for_each(|&(id, data)| {
                w.push(id)?;
                w.extend(data)
            })
        },
    )
}

/// Encodes BULK_READ (broadcast). Each motor answers in request order.
///
/// Defined for MX-series firmware; AX-12A firmware does not implement it
/// reliably, so the MAGPIE driver reads each motor with [`read`] instead.
pub fn bulk_read(buf: &mut [u8], entries: &[BulkReadEntry]) -> Result<usize, EncodeError> {
    if let Some(e) = entries.iter().find(|e| e.id > MAX_ID) {
        return Err(EncodeError::InvalidId { id: e.id });
    }
    let params_len = 1 + entries.len() * 3;
    encode_frame(buf, BROADCAST_ID, instruction::BULK_READ, params_len, |w| {
        w.push(0x00)?;
        entries
            .iter()
            .try_for_each(|e| w.extend(&[e.length, e.id, e.address]))
    })
}

/// Encodes any frame: `code` (instruction or error byte) and `params` as given, for tests
/// that re-encode what a decoder accepted.
#[cfg(test)]
pub(crate) fn encode_raw(
    buf: &mut [u8],
    id: u8,
    code: u8,
    params: &[u8],
) -> Result<usize, EncodeError> {
    encode_frame(buf, id, code, params.len(), |w| w.extend(params))
}

/// Encodes a status packet (as a motor would send it; for emulators and tests).
pub fn encode_status(
    buf: &mut [u8],
    id: u8,
    error: ErrorFlags,
    params: &[u8],
) -> Result<usize, EncodeError> {
    if id > MAX_ID {
        return Err(EncodeError::InvalidId { id });
    }
    encode_frame(buf, id, error.bits(), params.len(), |w| w.extend(params))
}

/// Position of a packet found in a buffer (indices into that buffer).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Frame {
    /// Offset of the first header byte.
    pub start: usize,
    /// ID byte.
    pub id: u8,
    /// Instruction (instruction packet) or error (status packet) byte.
    pub code: u8,
    /// Parameter bytes.
    pub params: Range<usize>,
}

/// Finds the first plausible header: `FF FF` not followed by a third `FF`
/// (ID 0xFF is invalid, so in `FF FF FF` the header is the last pair).
fn find_header(input: &[u8]) -> Option<usize> {
    (0..input.len()).find(|&i| {
        input.get(i) == Some(&0xFF)
            && input.get(i + 1) == Some(&0xFF)
            && input.get(i + 2) != Some(&0xFF)
    })
}

/// Locates and validates one frame (framing is identical for instructions and status).
pub(crate) fn decode_frame(input: &[u8]) -> Decoded<Frame> {
    let Some(start) = find_header(input) else {
        // Keep a trailing FF: it may be the first half of a header.
        let keep = usize::from(input.last() == Some(&0xFF));
        return Decoded::err(
            input.len() - keep,
            DecodeError::Incomplete {
                needed: OVERHEAD.saturating_sub(keep),
            },
        );
    };
    let packet = input.get(start..).unwrap_or_default();
    let (id, len) = match packet {
        [_, _, id, len, ..] => (*id, *len),
        _ => {
            return Decoded::err(
                start,
                DecodeError::Incomplete {
                    needed: OVERHEAD - packet.len(),
                },
            )
        }
    };
    if len < 2 {
        return Decoded::err(
            start + 1,
            DecodeError::BadLength {
                length: u16::from(len),
            },
        );
    }
    let total = 4 + usize::from(len);
    let Some(frame) = packet.get(..total) else {
        return Decoded::err(
            start,
            DecodeError::Incomplete {
                needed: total - packet.len(),
            },
        );
    };
    let (actual, covered) = match frame.split_last() {
        Some((last, rest)) => (*last, rest.get(2..).unwrap_or_default()),
        None => (0, &[][..]),
    };
    let expected = checksum(covered);
    if expected != actual {
        return Decoded::err(start + 1, DecodeError::BadChecksum { expected, actual });
    }
    let code = frame.get(4).copied().unwrap_or_default();
    Decoded::ok(
        start + total,
        Frame {
            start,
            id,
            code,
            params: start + 5..start + total - 1,
        },
    )
}

/// A decoded status packet, borrowing its parameters from the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StatusPacket<'a> {
    /// Motor that answered.
    pub id: u8,
    /// Error flags reported by the motor.
    pub error: ErrorFlags,
    /// Returned data (for READ, the requested bytes).
    pub params: &'a [u8],
}

impl<'a> StatusPacket<'a> {
    /// Checks that the status comes from `expected`.
    pub fn expect_id(self, expected: u8) -> Result<Self, DecodeError> {
        if self.id == expected {
            Ok(self)
        } else {
            Err(DecodeError::WrongId {
                expected,
                actual: self.id,
            })
        }
    }
}

/// Decodes the first status packet in `input`, skipping garbage before it.
///
/// Protocol 1.0 status and instruction packets share one framing, so an echo
/// of an instruction decodes as a status too; the bus removes echoes first.
pub fn decode_status(input: &[u8]) -> Decoded<StatusPacket<'_>> {
    decode_frame(input).map(|frame| StatusPacket {
        id: frame.id,
        error: ErrorFlags::from_bits(frame.code),
        params: input.get(frame.params).unwrap_or_default(),
    })
}

/// A decoded instruction packet (for a virtual servo or a bus sniffer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InstructionPacket<'a> {
    /// Target ID (may be [`BROADCAST_ID`]).
    pub id: u8,
    /// The instruction and its parameters.
    pub instruction: Instruction<'a>,
}

/// A Protocol 1.0 instruction with its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instruction<'a> {
    /// PING.
    Ping,
    /// READ `length` bytes from `address`.
    Read {
        /// First control-table address.
        address: u8,
        /// Bytes to read.
        length: u8,
    },
    /// WRITE `data` at `address`.
    Write {
        /// First control-table address.
        address: u8,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// REG_WRITE `data` at `address`.
    RegWrite {
        /// First control-table address.
        address: u8,
        /// Bytes to write on ACTION.
        data: &'a [u8],
    },
    /// ACTION.
    Action,
    /// FACTORY_RESET.
    FactoryReset,
    /// SYNC_WRITE.
    SyncWrite {
        /// First control-table address.
        address: u8,
        /// Per-motor data.
        entries: SyncEntries<'a>,
    },
    /// BULK_READ; the raw `(length, id, address)` triplets.
    BulkRead {
        /// Requested reads, in answer order.
        entries: BulkReadEntries<'a>,
    },
    /// Any other instruction code, undecoded.
    Unknown {
        /// Instruction byte.
        code: u8,
        /// Raw parameters.
        params: &'a [u8],
    },
}

/// Borrowed view of BULK_READ triplets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkReadEntries<'a> {
    raw: &'a [u8],
}

impl<'a> BulkReadEntries<'a> {
    /// Number of motors addressed.
    pub fn len(&self) -> usize {
        self.raw.len() / 3
    }

    /// `true` when no motor is addressed.
    pub fn is_empty(&self) -> bool {
        self.raw.is_empty()
    }

    /// Iterates the requested reads.
    pub fn iter(&self) -> impl Iterator<Item = BulkReadEntry> + 'a {
        self.raw.chunks_exact(3).filter_map(|c| match c {
            [length, id, address] => Some(BulkReadEntry {
                id: *id,
                address: *address,
                length: *length,
            }),
            _ => None,
        })
    }
}

fn parse_instruction(code: u8, params: &[u8]) -> Result<Instruction<'_>, DecodeError> {
    use instruction as i;
    let bad = DecodeError::BadParameters {
        instruction: code,
        params_len: params.len(),
    };
    Ok(match (code, params) {
        (i::PING, []) => Instruction::Ping,
        (i::READ, [address, length]) => Instruction::Read {
            address: *address,
            length: *length,
        },
        (i::WRITE, [address, data @ ..]) if !data.is_empty() => Instruction::Write {
            address: *address,
            data,
        },
        (i::REG_WRITE, [address, data @ ..]) if !data.is_empty() => Instruction::RegWrite {
            address: *address,
            data,
        },
        (i::ACTION, []) => Instruction::Action,
        (i::FACTORY_RESET, []) => Instruction::FactoryReset,
        (i::SYNC_WRITE, [address, data_len, rest @ ..]) => Instruction::SyncWrite {
            address: *address,
            entries: SyncEntries::new(rest, usize::from(*data_len)).ok_or(bad)?,
        },
        (i::BULK_READ, [0x00, rest @ ..]) if rest.len().is_multiple_of(3) => {
            Instruction::BulkRead {
                entries: BulkReadEntries { raw: rest },
            }
        }
        (i::PING | i::READ | i::WRITE | i::REG_WRITE, _)
        | (i::ACTION | i::FACTORY_RESET | i::SYNC_WRITE | i::BULK_READ, _) => return Err(bad),
        (code, params) => Instruction::Unknown { code, params },
    })
}

/// Decodes the first instruction packet in `input`, skipping garbage before it.
///
/// ```
/// use deligrasp_dynamixel::protocol1::{decode_instruction, Instruction};
/// let packet = [0xFF, 0xFF, 0xFE, 0x04, 0x03, 0x03, 0x01, 0xF6];
/// let decoded = decode_instruction(&packet).result.unwrap();
/// assert_eq!(decoded.id, 0xFE);
/// assert_eq!(decoded.instruction, Instruction::Write { address: 3, data: &[1] });
/// ```
pub fn decode_instruction(input: &[u8]) -> Decoded<InstructionPacket<'_>> {
    decode_frame(input).and_then(|frame| {
        let params = input.get(frame.params).unwrap_or_default();
        Ok(InstructionPacket {
            id: frame.id,
            instruction: parse_instruction(frame.code, params)?,
        })
    })
}
