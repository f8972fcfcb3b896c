//! Dynamixel Protocol 2.0 codec (X series: XL330, XM430, ...).
//!
//! Packet: `FF FF FD 00 ID LEN_L LEN_H INST P.. CRC_L CRC_H`, `LEN = params + 3`
//! counted after byte stuffing; the CRC-16 covers header to last stuffed
//! parameter. A status packet has INST `0x55` followed by an error byte.
//!
//! Encoders stuff on the fly into the caller's buffer (no allocation).
//! Decoders work in place: on success they unstuff the packet's parameters
//! inside the given buffer, so they take `&mut [u8]`.
//!
//! ```
//! use deligrasp_dynamixel::protocol2;
//! let mut buf = [0u8; 32];
//! let n = protocol2::ping(&mut buf, 1).unwrap();
//! assert_eq!(&buf[..n], &[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]);
//!
//! let mut reply = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D];
//! let status = protocol2::decode_status(&mut reply).result.unwrap();
//! assert_eq!(status.params, &[0x06, 0x04, 0x26]); // model 1030 (XM430-W210), firmware 38
//! ```

use std::fmt;
use std::ops::Range;

use super::codec::{le_u16, DecodeError, Decoded, EncodeError, SyncEntries, Writer};
use super::crc::crc16;
use super::stuffing::{unstuff_in_place, Matcher};
use super::BROADCAST_ID;

/// Packet header including the reserved byte.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// Highest ID a motor may have (0xFD and 0xFF are invalid, 0xFE is broadcast).
pub const MAX_ID: u8 = 252;
/// Bytes before the instruction: header, ID, LEN.
pub const PREFIX_LEN: usize = 7;
/// Framing bytes around the parameters: prefix, INST, CRC.
pub const OVERHEAD: usize = 10;
/// Largest LEN value.
pub const MAX_LEN_FIELD: usize = u16::MAX as usize;

/// Instruction codes.
pub mod instruction {
    /// PING.
    pub const PING: u8 = 0x01;
    /// READ: `address(2), length(2)`.
    pub const READ: u8 = 0x02;
    /// WRITE: `address(2), data..`.
    pub const WRITE: u8 = 0x03;
    /// REG_WRITE: like WRITE, applied on ACTION.
    pub const REG_WRITE: u8 = 0x04;
    /// ACTION.
    pub const ACTION: u8 = 0x05;
    /// FACTORY_RESET: `mode` (0xFF all, 0x01 all but ID, 0x02 all but ID and baud).
    pub const FACTORY_RESET: u8 = 0x06;
    /// REBOOT.
    pub const REBOOT: u8 = 0x08;
    /// CLEAR (multi-turn / error clear).
    pub const CLEAR: u8 = 0x10;
    /// STATUS (the reply).
    pub const STATUS: u8 = 0x55;
    /// SYNC_READ: `address(2), length(2), ids..`.
    pub const SYNC_READ: u8 = 0x82;
    /// SYNC_WRITE: `address(2), length(2), (id, data..)*`.
    pub const SYNC_WRITE: u8 = 0x83;
    /// BULK_READ: `(id, address(2), length(2))*`.
    pub const BULK_READ: u8 = 0x92;
    /// BULK_WRITE: `(id, address(2), length(2), data..)*`.
    pub const BULK_WRITE: u8 = 0x93;
}

/// Human-readable name of an instruction code, for error messages.
pub fn instruction_name(code: u8) -> &'static str {
    use instruction as i;
    match code {
        i::PING => "PING",
        i::READ => "READ",
        i::WRITE => "WRITE",
        i::REG_WRITE => "REG_WRITE",
        i::ACTION => "ACTION",
        i::FACTORY_RESET => "FACTORY_RESET",
        i::REBOOT => "REBOOT",
        i::CLEAR => "CLEAR",
        i::STATUS => "STATUS",
        i::SYNC_READ => "SYNC_READ",
        i::SYNC_WRITE => "SYNC_WRITE",
        i::BULK_READ => "BULK_READ",
        i::BULK_WRITE => "BULK_WRITE",
        _ => "UNKNOWN",
    }
}

/// Error code in the low 7 bits of a status error byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorCode {
    /// 1: the instruction failed.
    ResultFail,
    /// 2: undefined instruction, or ACTION without REG_WRITE.
    Instruction,
    /// 3: the motor saw a bad CRC.
    Crc,
    /// 4: value out of range.
    DataRange,
    /// 5: data shorter than the register.
    DataLength,
    /// 6: value outside the configured limit.
    DataLimit,
    /// 7: read-only or EEPROM-locked (torque on) address, or undefined address.
    Access,
    /// Any other code.
    Other(u8),
}

impl ErrorCode {
    /// Maps a 7-bit code (non-zero) to its name.
    pub fn from_code(code: u8) -> Self {
        match code {
            1 => Self::ResultFail,
            2 => Self::Instruction,
            3 => Self::Crc,
            4 => Self::DataRange,
            5 => Self::DataLength,
            6 => Self::DataLimit,
            7 => Self::Access,
            other => Self::Other(other),
        }
    }

    /// The numeric code.
    pub fn code(self) -> u8 {
        match self {
            Self::ResultFail => 1,
            Self::Instruction => 2,
            Self::Crc => 3,
            Self::DataRange => 4,
            Self::DataLength => 5,
            Self::DataLimit => 6,
            Self::Access => 7,
            Self::Other(c) => c & 0x7F,
        }
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ResultFail => f.write_str("result fail"),
            Self::Instruction => f.write_str("instruction error"),
            Self::Crc => f.write_str("CRC error"),
            Self::DataRange => f.write_str("data range error"),
            Self::DataLength => f.write_str("data length error"),
            Self::DataLimit => f.write_str("data limit error"),
            Self::Access => f.write_str("access error"),
            Self::Other(c) => write!(f, "error code {c}"),
        }
    }
}

/// Status packet error byte: alert bit 7 plus a 7-bit error code.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StatusError(u8);

impl StatusError {
    /// No error, no alert.
    pub const NONE: Self = Self(0);
    /// Alert bit: a hardware error is latched; read Hardware Error Status.
    pub const ALERT_BIT: u8 = 0x80;

    /// Wraps the raw error byte.
    pub const fn from_byte(byte: u8) -> Self {
        Self(byte)
    }

    /// Builds an error byte from its parts.
    pub fn new(alert: bool, code: Option<ErrorCode>) -> Self {
        let alert = if alert { Self::ALERT_BIT } else { 0 };
        Self(alert | code.map_or(0, ErrorCode::code))
    }

    /// The raw byte.
    pub const fn byte(self) -> u8 {
        self.0
    }

    /// Hardware alert latched (the instruction itself may have succeeded).
    pub const fn alert(self) -> bool {
        self.0 & Self::ALERT_BIT != 0
    }

    /// The error code, `None` when the instruction succeeded.
    pub fn code(self) -> Option<ErrorCode> {
        let code = self.0 & 0x7F;
        (code != 0).then(|| ErrorCode::from_code(code))
    }

    /// Neither alert nor error code.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl fmt::Debug for StatusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StatusError({:#04x}: {self})", self.0)
    }
}

impl fmt::Display for StatusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.code(), self.alert()) {
            (None, false) => f.write_str("no error"),
            (None, true) => f.write_str("hardware alert"),
            (Some(code), false) => write!(f, "{code}"),
            (Some(code), true) => write!(f, "{code}, hardware alert"),
        }
    }
}

/// FACTORY_RESET scope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactoryResetMode {
    /// Reset everything (ID becomes 1).
    All,
    /// Keep the ID.
    ExceptId,
    /// Keep the ID and baud rate.
    ExceptIdAndBaud,
}

impl FactoryResetMode {
    /// Parameter byte.
    pub fn byte(self) -> u8 {
        match self {
            Self::All => 0xFF,
            Self::ExceptId => 0x01,
            Self::ExceptIdAndBaud => 0x02,
        }
    }

    /// Parses the parameter byte.
    pub fn from_byte(byte: u8) -> Option<Self> {
        match byte {
            0xFF => Some(Self::All),
            0x01 => Some(Self::ExceptId),
            0x02 => Some(Self::ExceptIdAndBaud),
            _ => None,
        }
    }
}

/// One motor's slot in a [`bulk_read`] request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkReadEntry {
    /// Motor ID.
    pub id: u8,
    /// First control-table address.
    pub address: u16,
    /// Bytes to read.
    pub length: u16,
}

/// One motor's slot in a [`bulk_write`] request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkWriteEntry<'a> {
    /// Motor ID.
    pub id: u8,
    /// First control-table address.
    pub address: u16,
    /// Bytes to write (at most 65535).
    pub data: &'a [u8],
}

/// Writer that stuffs the instruction and parameter bytes as it goes.
struct Body<'w, 'b> {
    w: &'w mut Writer<'b>,
    matcher: Matcher,
}

impl Body<'_, '_> {
    fn push(&mut self, byte: u8) -> Result<(), EncodeError> {
        self.w.push(byte)?;
        if self.matcher.feed(byte) {
            self.w.push(0xFD)?;
        }
        Ok(())
    }

    fn extend(&mut self, bytes: &[u8]) -> Result<(), EncodeError> {
        bytes.iter().try_for_each(|&b| self.push(b))
    }

    fn u16(&mut self, value: u16) -> Result<(), EncodeError> {
        self.extend(&value.to_le_bytes())
    }
}

fn check_target_id(id: u8) -> Result<(), EncodeError> {
    if id <= MAX_ID || id == BROADCAST_ID {
        Ok(())
    } else {
        Err(EncodeError::InvalidId { id })
    }
}

fn check_motor_id(id: u8) -> Result<(), EncodeError> {
    if id <= MAX_ID {
        Ok(())
    } else {
        Err(EncodeError::InvalidId { id })
    }
}

fn to_u16(len: usize) -> Result<u16, EncodeError> {
    u16::try_from(len).map_err(|_| EncodeError::TooLong {
        params_len: len,
        max: usize::from(u16::MAX),
    })
}

/// Writes a complete packet: header, ID, LEN (patched), stuffed INST + body, CRC.
fn encode_packet(
    buf: &mut [u8],
    id: u8,
    code: u8,
    body: impl FnOnce(&mut Body<'_, '_>) -> Result<(), EncodeError>,
) -> Result<usize, EncodeError> {
    let capacity = buf.len();
    if capacity < OVERHEAD {
        return Err(EncodeError::BufferTooSmall {
            needed: OVERHEAD,
            capacity,
        });
    }
    let mut w = Writer::new(buf);
    w.extend(&HEADER)?;
    w.push(id)?;
    w.extend(&[0, 0])?;
    {
        let mut b = Body {
            w: &mut w,
            matcher: Matcher::default(),
        };
        b.push(code)?;
        body(&mut b)?;
    }
    let len_field = w.pos() - PREFIX_LEN + 2;
    if len_field > MAX_LEN_FIELD {
        return Err(EncodeError::TooLong {
            params_len: len_field - 3,
            max: MAX_LEN_FIELD - 3,
        });
    }
    let [len_lo, len_hi] = (len_field as u16).to_le_bytes();
    w.set(5, len_lo);
    w.set(6, len_hi);
    let crc = crc16(w.written());
    w.extend(&crc.to_le_bytes())?;
    Ok(w.pos())
}

/// Encodes PING (broadcast PING makes every motor answer in ID order).
pub fn ping(buf: &mut [u8], id: u8) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_packet(buf, id, instruction::PING, |_| Ok(()))
}

/// Encodes READ of `length` bytes from `address`.
pub fn read(buf: &mut [u8], id: u8, address: u16, length: u16) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_packet(buf, id, instruction::READ, |b| {
        b.u16(address)?;
        b.u16(length)
    })
}

fn write_like(
    buf: &mut [u8],
    code: u8,
    id: u8,
    address: u16,
    data: &[u8],
) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_packet(buf, id, code, |b| {
        b.u16(address)?;
        b.extend(data)
    })
}

/// Encodes WRITE of `data` at `address`.
pub fn write(buf: &mut [u8], id: u8, address: u16, data: &[u8]) -> Result<usize, EncodeError> {
    write_like(buf, instruction::WRITE, id, address, data)
}

/// Encodes REG_WRITE of `data` at `address` (applied on ACTION).
pub fn reg_write(buf: &mut [u8], id: u8, address: u16, data: &[u8]) -> Result<usize, EncodeError> {
    write_like(buf, instruction::REG_WRITE, id, address, data)
}

/// Encodes ACTION.
pub fn action(buf: &mut [u8], id: u8) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_packet(buf, id, instruction::ACTION, |_| Ok(()))
}

/// Encodes FACTORY_RESET with the given scope.
pub fn factory_reset(buf: &mut [u8], id: u8, mode: FactoryResetMode) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_packet(buf, id, instruction::FACTORY_RESET, |b| b.push(mode.byte()))
}

/// Encodes REBOOT.
pub fn reboot(buf: &mut [u8], id: u8) -> Result<usize, EncodeError> {
    check_target_id(id)?;
    encode_packet(buf, id, instruction::REBOOT, |_| Ok(()))
}

/// Encodes SYNC_READ (broadcast) of `length` bytes at `address` from each of `ids`;
/// the motors answer one status each, in `ids` order.
pub fn sync_read(
    buf: &mut [u8],
    address: u16,
    length: u16,
    ids: &[u8],
) -> Result<usize, EncodeError> {
    ids.iter().try_for_each(|&id| check_motor_id(id))?;
    encode_packet(buf, BROADCAST_ID, instruction::SYNC_READ, |b| {
        b.u16(address)?;
        b.u16(length)?;
        b.extend(ids)
    })
}

/// Encodes SYNC_WRITE (broadcast): `data_len` bytes at `address` for each entry.
pub fn sync_write(
    buf: &mut [u8],
    address: u16,
    data_len: u16,
    entries: &[(u8, &[u8])],
) -> Result<usize, EncodeError> {
    for &(id, data) in entries {
        check_motor_id(id)?;
        if data.len() != usize::from(data_len) {
            return Err(EncodeError::SyncDataLength {
                id,
                expected: usize::from(data_len),
                actual: data.len(),
            });
        }
    }
    encode_packet(buf, BROADCAST_ID, instruction::SYNC_WRITE, |b| {
        b.u16(address)?;
        b.u16(data_len)?;
        entries.iter().try_for_each(|&(id, data)| {
            b.push(id)?;
            b.extend(data)
        })
    })
}

/// Encodes BULK_READ (broadcast): a different address/length per motor.
pub fn bulk_read(buf: &mut [u8], entries: &[BulkReadEntry]) -> Result<usize, EncodeError> {
    entries.iter().try_for_each(|e| check_motor_id(e.id))?;
    encode_packet(buf, BROADCAST_ID, instruction::BULK_READ, |b| {
        entries.iter().try_for_each(|e| {
            b.push(e.id)?;
            b.u16(e.address)?;
            b.u16(e.length)
        })
    })
}

/// Encodes BULK_WRITE (broadcast): different address and data per motor.
pub fn bulk_write(buf: &mut [u8], entries: &[BulkWriteEntry<'_>]) -> Result<usize, EncodeError> {
    for e in entries {
        check_motor_id(e.id)?;
        to_u16(e.data.len())?;
    }
    encode_packet(buf, BROADCAST_ID, instruction::BULK_WRITE, |b| {
        entries.iter().try_for_each(|e| {
            b.push(e.id)?;
            b.u16(e.address)?;
            b.u16(to_u16(e.data.len())?)?;
            b.extend(e.data)
        })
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
    encode_packet(buf, id, code, |b| b.extend(params))
}

/// Encodes a status packet (as a motor would send it; for emulators and tests).
pub fn encode_status(
    buf: &mut [u8],
    id: u8,
    error: StatusError,
    params: &[u8],
) -> Result<usize, EncodeError> {
    check_motor_id(id)?;
    encode_packet(buf, id, instruction::STATUS, |b| {
        b.push(error.byte())?;
        b.extend(params)
    })
}

/// Position of a packet in a buffer, after in-place unstuffing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Frame {
    /// Offset of the first header byte.
    pub start: usize,
    /// ID byte.
    pub id: u8,
    /// Instruction byte.
    pub code: u8,
    /// Unstuffed parameter bytes.
    pub params: Range<usize>,
}

/// Finds `FF FF FD` followed by `00` (or by the end of the buffer).
fn find_header(input: &[u8]) -> Option<usize> {
    (0..input.len()).find(|&i| {
        input.get(i) == Some(&0xFF)
            && input.get(i + 1) == Some(&0xFF)
            && input.get(i + 2) == Some(&0xFD)
            && matches!(input.get(i + 3), Some(0x00) | None)
    })
}

/// Length of the longest suffix of `input` that could begin a header.
fn partial_header_suffix(input: &[u8]) -> usize {
    (1..HEADER.len())
        .rev()
        .find(|&n| {
            input
                .len()
                .checked_sub(n)
                .and_then(|from| input.get(from..))
                .is_some_and(|tail| HEADER.starts_with(tail))
        })
        .unwrap_or(0)
}

/// Locates, validates and unstuffs one packet.
pub(crate) fn decode_frame(buf: &mut [u8]) -> Decoded<Frame> {
    let Some(start) = find_header(buf) else {
        let keep = partial_header_suffix(buf);
        return Decoded::err(
            buf.len() - keep,
            DecodeError::Incomplete {
                needed: OVERHEAD - keep,
            },
        );
    };
    let have = buf.len() - start;
    let packet = buf.get(start..).unwrap_or_default();
    let (id, len_field) = match packet {
        [_, _, _, _, id, lo, hi, ..] => (*id, u16::from_le_bytes([*lo, *hi])),
        _ => {
            return Decoded::err(
                start,
                DecodeError::Incomplete {
                    needed: OVERHEAD - have,
                },
            )
        }
    };
    if id == 0xFF || id == 0xFD {
        return Decoded::err(start + 1, DecodeError::InvalidId { id });
    }
    if len_field < 3 {
        return Decoded::err(start + 1, DecodeError::BadLength { length: len_field });
    }
    let total = PREFIX_LEN + usize::from(len_field);
    let Some(frame) = packet.get(..total) else {
        return Decoded::err(
            start,
            DecodeError::Incomplete {
                needed: total - have,
            },
        );
    };
    let covered = frame.get(..total - 2).unwrap_or_default();
    let actual = frame.get(total - 2..).and_then(le_u16).unwrap_or_default();
    let expected = crc16(covered);
    if expected != actual {
        return Decoded::err(start + 1, DecodeError::BadCrc { expected, actual });
    }
    // Body = INST + params, still stuffed; unstuff in place (never grows).
    let body_range = start + PREFIX_LEN..start + total - 2;
    let Some(body) = buf.get_mut(body_range) else {
        return Decoded::err(start + 1, DecodeError::BadLength { length: len_field });
    };
    let body_len = unstuff_in_place(body);
    let code = body.first().copied().unwrap_or_default();
    let params_start = start + PREFIX_LEN + 1;
    Decoded::ok(
        start + total,
        Frame {
            start,
            id,
            code,
            params: params_start..start + PREFIX_LEN + body_len.max(1),
        },
    )
}

/// A decoded status packet; `params` points into the (unstuffed) input buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StatusPacket<'a> {
    /// Motor that answered.
    pub id: u8,
    /// Error byte.
    pub error: StatusError,
    /// Returned data.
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

/// Checks a frame is a status packet; returns the data range (after the error byte,
/// which sits at `frame.params.start`).
pub(crate) fn status_data(frame: &Frame) -> Result<Range<usize>, DecodeError> {
    if frame.code != instruction::STATUS {
        return Err(DecodeError::NotStatus {
            instruction: frame.code,
        });
    }
    if frame.params.is_empty() {
        return Err(DecodeError::BadLength { length: 3 });
    }
    Ok(frame.params.start + 1..frame.params.end)
}

/// Decodes the first status packet in `buf`, skipping garbage before it.
/// On success the packet's bytes in `buf` are unstuffed in place.
pub fn decode_status(buf: &mut [u8]) -> Decoded<StatusPacket<'_>> {
    let decoded = decode_frame(buf);
    let buf: &[u8] = buf;
    decoded.and_then(|frame| {
        let data = status_data(&frame)?;
        let error_byte = buf.get(frame.params.start).copied().unwrap_or_default();
        Ok(StatusPacket {
            id: frame.id,
            error: StatusError::from_byte(error_byte),
            params: buf.get(data).unwrap_or_default(),
        })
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

/// A Protocol 2.0 instruction with its (unstuffed) parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instruction<'a> {
    /// PING.
    Ping,
    /// READ.
    Read {
        /// First control-table address.
        address: u16,
        /// Bytes to read.
        length: u16,
    },
    /// WRITE.
    Write {
        /// First control-table address.
        address: u16,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// REG_WRITE.
    RegWrite {
        /// First control-table address.
        address: u16,
        /// Bytes to write on ACTION.
        data: &'a [u8],
    },
    /// ACTION.
    Action,
    /// FACTORY_RESET.
    FactoryReset {
        /// Reset scope.
        mode: FactoryResetMode,
    },
    /// REBOOT.
    Reboot,
    /// CLEAR, parameters undecoded.
    Clear {
        /// Raw parameters.
        params: &'a [u8],
    },
    /// SYNC_READ.
    SyncRead {
        /// First control-table address.
        address: u16,
        /// Bytes per motor.
        length: u16,
        /// Motors, in answer order.
        ids: &'a [u8],
    },
    /// SYNC_WRITE.
    SyncWrite {
        /// First control-table address.
        address: u16,
        /// Per-motor data.
        entries: SyncEntries<'a>,
    },
    /// BULK_READ.
    BulkRead {
        /// Requested reads.
        entries: BulkReadEntries<'a>,
    },
    /// BULK_WRITE.
    BulkWrite {
        /// Requested writes.
        entries: BulkWriteEntries<'a>,
    },
    /// Any other instruction code (including STATUS), undecoded.
    Unknown {
        /// Instruction byte.
        code: u8,
        /// Raw parameters.
        params: &'a [u8],
    },
}

/// Borrowed view of BULK_READ entries (5 bytes each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkReadEntries<'a> {
    raw: &'a [u8],
}

impl<'a> BulkReadEntries<'a> {
    /// Number of motors addressed.
    pub fn len(&self) -> usize {
        self.raw.len() / 5
    }

    /// `true` when no motor is addressed.
    pub fn is_empty(&self) -> bool {
        self.raw.is_empty()
    }

    /// Iterates the requested reads.
    pub fn iter(&self) -> impl Iterator<Item = BulkReadEntry> + 'a {
        self.raw.chunks_exact(5).filter_map(|c| match c {
            [id, a0, a1, l0, l1] => Some(BulkReadEntry {
                id: *id,
                address: u16::from_le_bytes([*a0, *a1]),
                length: u16::from_le_bytes([*l0, *l1]),
            }),
            _ => None,
        })
    }
}

/// Borrowed view of BULK_WRITE entries (validated: every entry is complete).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkWriteEntries<'a> {
    raw: &'a [u8],
}

/// Splits one BULK_WRITE entry off the front of `raw`.
fn split_bulk_write(raw: &[u8]) -> Option<(BulkWriteEntry<'_>, &[u8])> {
    let (head, rest) = raw.split_first_chunk::<5>()?;
    let [id, a0, a1, l0, l1] = *head;
    let len = usize::from(u16::from_le_bytes([l0, l1]));
    let data = rest.get(..len)?;
    let rest = rest.get(len..)?;
    Some((
        BulkWriteEntry {
            id,
            address: u16::from_le_bytes([a0, a1]),
            data,
        },
        rest,
    ))
}

impl<'a> BulkWriteEntries<'a> {
    fn new(raw: &'a [u8]) -> Option<Self> {
        let mut rest = raw;
        while !rest.is_empty() {
            rest = split_bulk_write(rest)?.1;
        }
        Some(Self { raw })
    }

    /// `true` when no motor is addressed.
    pub fn is_empty(&self) -> bool {
        self.raw.is_empty()
    }

    /// Iterates the requested writes.
    pub fn iter(&self) -> impl Iterator<Item = BulkWriteEntry<'a>> + 'a {
        let mut rest = self.raw;
        std::iter::from_fn(move || {
            let (entry, tail) = split_bulk_write(rest)?;
            rest = tail;
            Some(entry)
        })
    }
}

fn parse_instruction(code: u8, params: &[u8]) -> Result<Instruction<'_>, DecodeError> {
    use instruction as i;
    let bad = DecodeError::BadParameters {
        instruction: code,
        params_len: params.len(),
    };
    let u16_at = |lo: &u8, hi: &u8| u16::from_le_bytes([*lo, *hi]);
    Ok(match (code, params) {
        (i::PING, []) => Instruction::Ping,
        (i::READ, [a0, a1, l0, l1]) => Instruction::Read {
            address: u16_at(a0, a1),
            length: u16_at(l0, l1),
        },
        (i::WRITE, [a0, a1, data @ ..]) if !data.is_empty() => Instruction::Write {
            address: u16_at(a0, a1),
            data,
        },
        (i::REG_WRITE, [a0, a1, data @ ..]) if !data.is_empty() => Instruction::RegWrite {
            address: u16_at(a0, a1),
            data,
        },
        (i::ACTION, []) => Instruction::Action,
        (i::FACTORY_RESET, [mode]) => Instruction::FactoryReset {
            mode: FactoryResetMode::from_byte(*mode).ok_or(bad)?,
        },
        (i::REBOOT, []) => Instruction::Reboot,
        (i::CLEAR, params) => Instruction::Clear { params },
        (i::SYNC_READ, [a0, a1, l0, l1, ids @ ..]) => Instruction::SyncRead {
            address: u16_at(a0, a1),
            length: u16_at(l0, l1),
            ids,
        },
        (i::SYNC_WRITE, [a0, a1, l0, l1, rest @ ..]) => Instruction::SyncWrite {
            address: u16_at(a0, a1),
            entries: SyncEntries::new(rest, usize::from(u16_at(l0, l1))).ok_or(bad)?,
        },
        (i::BULK_READ, raw) if raw.len().is_multiple_of(5) => Instruction::BulkRead {
            entries: BulkReadEntries { raw },
        },
        (i::BULK_WRITE, raw) => Instruction::BulkWrite {
            entries: BulkWriteEntries::new(raw).ok_or(bad)?,
        },
        (i::PING | i::READ | i::WRITE | i::REG_WRITE | i::ACTION, _)
        | (i::FACTORY_RESET | i::REBOOT | i::SYNC_READ | i::SYNC_WRITE | i::BULK_READ, _) => {
            return Err(bad)
        }
        (code, params) => Instruction::Unknown { code, params },
    })
}

/// Decodes the first instruction packet in `buf`, skipping garbage before it.
/// On success the packet's bytes in `buf` are unstuffed in place.
///
/// ```
/// use deligrasp_dynamixel::protocol2::{decode_instruction, Instruction};
/// let mut packet = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E];
/// let decoded = decode_instruction(&mut packet).result.unwrap();
/// assert_eq!((decoded.id, decoded.instruction), (1, Instruction::Ping));
/// ```
pub fn decode_instruction(buf: &mut [u8]) -> Decoded<InstructionPacket<'_>> {
    let decoded = decode_frame(buf);
    let buf: &[u8] = buf;
    decoded.and_then(|frame| {
        let params = buf.get(frame.params).unwrap_or_default();
        Ok(InstructionPacket {
            id: frame.id,
            instruction: parse_instruction(frame.code, params)?,
        })
    })
}
