//! The bus: one request / one status transactions over a [`Transport`], with
//! stale-input flushing, echo removal, an overall reply deadline, garbage
//! resynchronisation, bounded retries and counters.

use std::fmt;
use std::io;
use std::marker::PhantomData;
use std::time::{Duration, Instant};

use super::ax12::{self, PresentState, Register};
use super::codec::{DecodeError, EncodeError};
use super::transport::Transport;
use super::{protocol1, protocol2, StatusReturnLevel, BROADCAST_ID};

/// Transmit buffer size; protocol 1.0 packets are at most 259 bytes.
pub const TX_CAPACITY: usize = 1024;
/// Receive buffer size; a header claiming more is treated as garbage.
pub const RX_CAPACITY: usize = 1024;

/// Marker for Dynamixel Protocol 1.0 (AX-12A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Protocol1;
/// Marker for Dynamixel Protocol 2.0 (X series).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Protocol2;

/// A protocol the [`Bus`] can speak ([`Protocol1`] or [`Protocol2`]).
pub trait Protocol: sealed::Sealed {}
impl Protocol for Protocol1 {}
impl Protocol for Protocol2 {}

mod sealed {
    use std::ops::Range;

    use super::super::codec::Decoded;
    use super::ServoError;

    /// A validated status packet located in the receive buffer.
    #[derive(Debug, Clone)]
    pub struct RawStatus {
        pub start: usize,
        pub id: u8,
        pub error: u8,
        pub data: Range<usize>,
    }

    pub trait Sealed {
        fn decode_status_raw(buf: &mut [u8]) -> Decoded<RawStatus>;
        fn instruction_name(code: u8) -> &'static str;
        fn servo_error(byte: u8) -> ServoError;
    }
}

use sealed::{RawStatus, Sealed};

impl Sealed for Protocol1 {
    fn decode_status_raw(buf: &mut [u8]) -> super::codec::Decoded<RawStatus> {
        protocol1::decode_frame(buf).map(|f| RawStatus {
            start: f.start,
            id: f.id,
            error: f.code,
            data: f.params,
        })
    }
    fn instruction_name(code: u8) -> &'static str {
        protocol1::instruction_name(code)
    }
    fn servo_error(byte: u8) -> ServoError {
        ServoError::Protocol1(protocol1::ErrorFlags::from_bits(byte))
    }
}

impl Sealed for Protocol2 {
    fn decode_status_raw(buf: &mut [u8]) -> super::codec::Decoded<RawStatus> {
        let decoded = protocol2::decode_frame(buf);
        let buf: &[u8] = buf;
        decoded.and_then(|f| {
            let data = protocol2::status_data(&f)?;
            Ok(RawStatus {
                start: f.start,
                id: f.id,
                error: buf.get(f.params.start).copied().unwrap_or_default(),
                data,
            })
        })
    }
    fn instruction_name(code: u8) -> &'static str {
        protocol2::instruction_name(code)
    }
    fn servo_error(byte: u8) -> ServoError {
        ServoError::Protocol2(protocol2::StatusError::from_byte(byte))
    }
}

/// Error reported by a motor in its status packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoError {
    /// Protocol 1.0 error flags.
    Protocol1(protocol1::ErrorFlags),
    /// Protocol 2.0 alert bit and error code.
    Protocol2(protocol2::StatusError),
}

impl fmt::Display for ServoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Protocol1(flags) => write!(f, "{flags}"),
            Self::Protocol2(error) => write!(f, "{error}"),
        }
    }
}

fn describe_problem(problem: &Option<DecodeError>) -> String {
    match problem {
        None => " (silence)".to_owned(),
        Some(e) => format!(" (last problem: {e})"),
    }
}

/// Failure of a bus call.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The port failed.
    #[error("I/O error on {port}: {source}")]
    Io {
        /// Port name.
        port: String,
        /// Underlying error.
        #[source]
        source: io::Error,
    },
    /// No valid status arrived within the deadline, on any attempt.
    #[error("no valid reply from motor {id} to {instruction} on {port} after {attempts} attempt(s){}", describe_problem(.last_problem))]
    NoReply {
        /// Motor addressed.
        id: u8,
        /// Instruction name.
        instruction: &'static str,
        /// Port name.
        port: String,
        /// Requests sent (1 + retries).
        attempts: u32,
        /// Last bad packet seen, `None` if the line stayed silent.
        last_problem: Option<DecodeError>,
    },
    /// The motor answered, with its error byte set. The reply was otherwise
    /// valid: for reads, the output buffer holds the returned data.
    #[error("motor {id} reported {error} in reply to {instruction}")]
    Servo {
        /// Motor that answered.
        id: u8,
        /// Instruction name.
        instruction: &'static str,
        /// Decoded error byte.
        error: ServoError,
    },
    /// The request could not be encoded (bad ID, too long, ...).
    #[error("cannot encode {instruction}: {source}")]
    Encode {
        /// Instruction name.
        instruction: &'static str,
        /// Why.
        #[source]
        source: EncodeError,
    },
    /// A request that needs an answer was addressed to the broadcast ID.
    #[error("{instruction} needs a reply, but broadcast is never answered")]
    BroadcastNeedsReply {
        /// Instruction name.
        instruction: &'static str,
    },
    /// The configured status return level means the motor will not answer.
    #[error("motor {id} does not answer {instruction} at status return level {level:?}")]
    NoStatusReturn {
        /// Motor addressed.
        id: u8,
        /// Instruction name.
        instruction: &'static str,
        /// Configured level.
        level: StatusReturnLevel,
    },
    /// A register value does not fit the register.
    #[error("value {value} does not fit register {register}")]
    ValueOutOfRange {
        /// Register name.
        register: &'static str,
        /// Rejected value.
        value: u16,
    },
}

/// Timing and robustness settings of a [`Bus`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusConfig {
    /// Overall deadline for one status packet, counted from the end of the
    /// write (covers USB latency + return delay + transfer).
    pub reply_timeout: Duration,
    /// Extra attempts after the first when a reply is missing or corrupt.
    pub retries: u32,
    /// Drop an echo of the request before reading the status (half-duplex
    /// adapters without echo suppression).
    pub discard_echo: bool,
    /// Which instructions the motors answer (their Status Return Level register).
    pub status_return_level: StatusReturnLevel,
}

impl Default for BusConfig {
    /// 50 ms deadline (enough for a 16 ms FTDI latency timer), 2 retries, no
    /// echo, level 2 (the AX-12A default).
    fn default() -> Self {
        Self {
            reply_timeout: Duration::from_millis(50),
            retries: 2,
            discard_echo: false,
            status_return_level: StatusReturnLevel::All,
        }
    }
}

/// Transaction statistics, cumulative since creation or [`Bus::reset_counters`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default)
)]
pub struct BusCounters {
    /// Requests written (retries included).
    pub sent: u64,
    /// Valid status packets accepted.
    pub received: u64,
    /// Requests re-sent after a missing or bad reply.
    pub retried: u64,
    /// Attempts that hit the reply deadline.
    pub timed_out: u64,
    /// Packets rejected for a bad checksum or CRC.
    pub bad_checksum: u64,
    /// Packets with an impossible LEN or an unexpected data length.
    pub bad_length: u64,
    /// Valid packets from a motor other than the addressed one (skipped).
    pub wrong_id: u64,
    /// Other malformed packets (invalid ID, not a status packet).
    pub malformed: u64,
    /// Bytes skipped before a header.
    pub garbage_bytes: u64,
    /// Echoes of our own request removed.
    pub echo_discarded: u64,
    /// Echo expected but the input differed from the request.
    pub echo_mismatch: u64,
    /// Replies whose error byte was set.
    pub servo_errors: u64,
    /// Calls that failed with [`BusError::NoReply`].
    pub failed: u64,
}

impl BusCounters {
    /// What happened since `earlier` was read from the same bus (field by field; a
    /// reset in between counts from zero).
    ///
    /// ```
    /// use deligrasp_dynamixel::BusCounters;
    /// let before = BusCounters { sent: 10, retried: 1, ..Default::default() };
    /// let after = BusCounters { sent: 25, retried: 1, ..Default::default() };
    /// assert_eq!(after.since(&before), BusCounters { sent: 15, ..Default::default() });
    /// ```
    pub fn since(&self, earlier: &BusCounters) -> BusCounters {
        let d = |now: u64, then: u64| now.checked_sub(then).unwrap_or(now);
        BusCounters {
            sent: d(self.sent, earlier.sent),
            received: d(self.received, earlier.received),
            retried: d(self.retried, earlier.retried),
            timed_out: d(self.timed_out, earlier.timed_out),
            bad_checksum: d(self.bad_checksum, earlier.bad_checksum),
            bad_length: d(self.bad_length, earlier.bad_length),
            wrong_id: d(self.wrong_id, earlier.wrong_id),
            malformed: d(self.malformed, earlier.malformed),
            garbage_bytes: d(self.garbage_bytes, earlier.garbage_bytes),
            echo_discarded: d(self.echo_discarded, earlier.echo_discarded),
            echo_mismatch: d(self.echo_mismatch, earlier.echo_mismatch),
            servo_errors: d(self.servo_errors, earlier.servo_errors),
            failed: d(self.failed, earlier.failed),
        }
    }
}

enum Outcome {
    Reply(RawStatus),
    Failed {
        timed_out: bool,
        problem: Option<DecodeError>,
    },
}

/// A Protocol 2.0 bus.
pub type Bus2<T> = Bus<T, Protocol2>;

/// A Dynamixel bus over transport `T`, speaking protocol `P` (default 1.0).
///
/// One call = one transaction: flush stale input, write the request, drop the
/// echo if configured, then read the status against one overall deadline,
/// skipping garbage and bad packets; retry a bounded number of times.
/// Broadcast requests never wait for a reply. Nothing is allocated per packet.
///
/// ```
/// use deligrasp_dynamixel::{ax12, Bus, mock::MockTransport, protocol1};
/// let mut mock = MockTransport::new("mock0");
/// // Temperature read of motor 1: the motor answers 32 C.
/// mock.push_reply([0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB]);
/// let mut bus = Bus::new(mock);
/// let mut temperature = [0u8; 1];
/// bus.read(1, ax12::PRESENT_TEMPERATURE.address, &mut temperature).unwrap();
/// assert_eq!(temperature, [32]);
/// assert_eq!(bus.counters().sent, 1);
/// ```
pub struct Bus<T: Transport, P: Protocol = Protocol1> {
    transport: T,
    config: BusConfig,
    counters: BusCounters,
    tx: [u8; TX_CAPACITY],
    rx: [u8; RX_CAPACITY],
    rx_len: usize,
    protocol: PhantomData<P>,
}

impl<T: Transport, P: Protocol> fmt::Debug for Bus<T, P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Bus")
            .field("port", &self.transport.name())
            .field("config", &self.config)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

impl<T: Transport, P: Protocol> Bus<T, P> {
    /// A bus speaking protocol `P` (named by the annotation or [`Bus2`]) with
    /// the given settings. For Protocol 1.0, [`Bus::new`] is shorter.
    ///
    /// ```
    /// use deligrasp_dynamixel::{bus::Bus2, mock::MockTransport, BusConfig};
    /// let bus = Bus2::with_protocol(MockTransport::new("mock0"), BusConfig::default());
    /// # let _ = bus;
    /// ```
    pub fn with_protocol(transport: T, config: BusConfig) -> Self {
        Self {
            transport,
            config,
            counters: BusCounters::default(),
            tx: [0; TX_CAPACITY],
            rx: [0; RX_CAPACITY],
            rx_len: 0,
            protocol: PhantomData,
        }
    }

    /// Current settings.
    pub fn config(&self) -> &BusConfig {
        &self.config
    }

    /// Changes the settings.
    pub fn set_config(&mut self, config: BusConfig) {
        self.config = config;
    }

    /// Tells the bus which instructions the motors answer. Call after writing
    /// the Status Return Level register.
    pub fn set_status_return_level(&mut self, level: StatusReturnLevel) {
        self.config.status_return_level = level;
    }

    /// Statistics so far.
    pub fn counters(&self) -> BusCounters {
        self.counters
    }

    /// Zeroes the statistics.
    pub fn reset_counters(&mut self) {
        self.counters = BusCounters::default();
    }

    /// The transport.
    pub fn transport(&self) -> &T {
        &self.transport
    }

    /// The transport, mutably.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// Gives the transport back.
    pub fn into_transport(self) -> T {
        self.transport
    }

    fn io_error(&self, source: io::Error) -> BusError {
        BusError::Io {
            port: self.transport.name(),
            source,
        }
    }

    fn encode_error(instruction: u8, source: EncodeError) -> BusError {
        BusError::Encode {
            instruction: P::instruction_name(instruction),
            source,
        }
    }

    /// Whether `instruction` to `id` gets a status, given the return level.
    /// `needs_reply` instructions (PING, READ) fail instead of going unanswered.
    fn reply_expected(&self, id: u8, instruction: u8, class: ReplyClass) -> Result<bool, BusError> {
        let name = P::instruction_name(instruction);
        let level = self.config.status_return_level;
        match class {
            ReplyClass::Always | ReplyClass::Read if id == BROADCAST_ID => {
                Err(BusError::BroadcastNeedsReply { instruction: name })
            }
            _ if id == BROADCAST_ID => Ok(false),
            ReplyClass::Always => Ok(true),
            ReplyClass::Read if level >= StatusReturnLevel::PingAndRead => Ok(true),
            ReplyClass::Read => Err(BusError::NoStatusReturn {
                id,
                instruction: name,
                level,
            }),
            ReplyClass::Write => Ok(level == StatusReturnLevel::All),
        }
    }

    fn drain(&mut self, n: usize) {
        let n = n.min(self.rx_len);
        self.rx.copy_within(n..self.rx_len, 0);
        self.rx_len -= n;
    }

    /// Reads into the receive buffer until `deadline`; returns bytes added.
    fn fill(&mut self, deadline: Instant) -> Result<Option<usize>, io::Error> {
        let remaining = deadline.saturating_duration_since(self.transport.now());
        if remaining.is_zero() {
            return Ok(None);
        }
        let Some(free) = self.rx.get_mut(self.rx_len..) else {
            return Ok(Some(0));
        };
        let n = self.transport.read(free, remaining)?.min(free.len());
        self.rx_len += n;
        Ok(Some(n))
    }

    /// After a request that gets no reply, waits for its echo so it cannot be
    /// mistaken for the next transaction's status.
    fn swallow_echo(&mut self, tx_len: usize) -> Result<(), io::Error> {
        let deadline = deadline_after(self.transport.now(), self.config.reply_timeout);
        self.rx_len = 0;
        while self.rx_len < tx_len {
            if self.fill(deadline)?.is_none() {
                break;
            }
        }
        if self.rx.get(..tx_len) == self.tx.get(..tx_len) {
            self.counters.echo_discarded += 1;
        } else {
            self.counters.echo_mismatch += 1;
        }
        self.rx_len = 0;
        Ok(())
    }

    /// Reads one status from `id` against one deadline.
    fn receive(
        &mut self,
        id: u8,
        tx_len: usize,
        expected_data: Option<usize>,
    ) -> Result<Outcome, io::Error> {
        let deadline = deadline_after(self.transport.now(), self.config.reply_timeout);
        self.rx_len = 0;
        let mut echo_pending = self.config.discard_echo;
        let mut problem = None;
        let mut corrupt_seen = false;
        loop {
            if echo_pending {
                let have = self.rx_len.min(tx_len);
                if self.rx.get(..have) != self.tx.get(..have) {
                    // Not an echo after all: treat the bytes as the reply.
                    echo_pending = false;
                    self.counters.echo_mismatch += 1;
                } else if have == tx_len {
                    self.drain(tx_len);
                    echo_pending = false;
                    self.counters.echo_discarded += 1;
                }
            }
            while !echo_pending && self.rx_len > 0 {
                let filled = self.rx.get_mut(..self.rx_len).unwrap_or_default();
                let decoded = P::decode_status_raw(filled);
                match decoded.result {
                    Ok(raw) => {
                        self.counters.garbage_bytes += raw.start as u64;
                        if raw.id != id {
                            // Probably a late reply to an earlier request: skip it.
                            self.counters.wrong_id += 1;
                            problem = Some(DecodeError::WrongId {
                                expected: id,
                                actual: raw.id,
                            });
                            self.drain(decoded.consumed);
                            continue;
                        }
                        if let Some(expected) = expected_data {
                            if raw.data.len() != expected {
                                self.counters.bad_length += 1;
                                return Ok(Outcome::Failed {
                                    timed_out: false,
                                    problem: Some(DecodeError::UnexpectedDataLength {
                                        expected,
                                        actual: raw.data.len(),
                                    }),
                                });
                            }
                        }
                        return Ok(Outcome::Reply(raw));
                    }
                    Err(DecodeError::Incomplete { .. }) => {
                        self.counters.garbage_bytes += decoded.consumed as u64;
                        self.drain(decoded.consumed);
                        if corrupt_seen && self.rx_len == 0 {
                            // The reply itself was damaged and nothing else is
                            // pending: re-ask now rather than wait out the deadline.
                            return Ok(Outcome::Failed {
                                timed_out: false,
                                problem,
                            });
                        }
                        if self.rx_len == RX_CAPACITY {
                            // A "header" claiming more than we can hold is noise.
                            self.counters.bad_length += 1;
                            self.drain(1);
                            continue;
                        }
                        break;
                    }
                    Err(e) => {
                        let corrupt = matches!(
                            e,
                            DecodeError::BadChecksum { .. } | DecodeError::BadCrc { .. }
                        );
                        match e {
                            _ if corrupt => self.counters.bad_checksum += 1,
                            DecodeError::BadLength { .. } => self.counters.bad_length += 1,
                            _ => self.counters.malformed += 1,
                        }
                        self.counters.garbage_bytes += decoded.consumed.saturating_sub(1) as u64;
                        problem = Some(e);
                        corrupt_seen |= corrupt;
                        self.drain(decoded.consumed);
                    }
                }
            }
            if self.fill(deadline)?.is_none() {
                return Ok(Outcome::Failed {
                    timed_out: true,
                    problem,
                });
            }
        }
    }

    /// Runs one transaction for the request in `tx[..tx_len]`.
    fn transact(
        &mut self,
        tx_len: usize,
        id: u8,
        instruction: u8,
        reply: bool,
        expected_data: Option<usize>,
    ) -> Result<Option<RawStatus>, BusError> {
        let attempts = self.config.retries.saturating_add(1);
        let mut last_problem = None;
        for attempt in 0..attempts {
            if attempt > 0 {
                self.counters.retried += 1;
            }
            self.transport.clear_input().map_err(|e| self.io_error(e))?;
            let request = self.tx.get(..tx_len).unwrap_or_default();
            self.transport
                .write_all(request)
                .map_err(|e| self.io_error(e))?;
            self.counters.sent += 1;
            if !reply {
                if self.config.discard_echo {
                    self.swallow_echo(tx_len).map_err(|e| self.io_error(e))?;
                }
                return Ok(None);
            }
            match self
                .receive(id, tx_len, expected_data)
                .map_err(|e| self.io_error(e))?
            {
                Outcome::Reply(raw) => {
                    self.counters.received += 1;
                    return Ok(Some(raw));
                }
                Outcome::Failed { timed_out, problem } => {
                    if timed_out {
                        self.counters.timed_out += 1;
                    }
                    last_problem = problem.or(last_problem);
                }
            }
        }
        self.counters.failed += 1;
        Err(BusError::NoReply {
            id,
            instruction: P::instruction_name(instruction),
            port: self.transport.name(),
            attempts,
            last_problem,
        })
    }

    /// Transaction + servo error check; copies the reply data into `out`.
    fn request(
        &mut self,
        tx_len: usize,
        id: u8,
        instruction: u8,
        class: ReplyClass,
        out: &mut [u8],
    ) -> Result<(), BusError> {
        let reply = self.reply_expected(id, instruction, class)?;
        let expected = (class == ReplyClass::Read).then_some(out.len());
        let Some(raw) = self.transact(tx_len, id, instruction, reply, expected)? else {
            return Ok(());
        };
        let data = self.rx.get(raw.data.clone()).unwrap_or_default();
        out.iter_mut().zip(data).for_each(|(o, &d)| *o = d);
        if raw.error != 0 {
            self.counters.servo_errors += 1;
            return Err(BusError::Servo {
                id,
                instruction: P::instruction_name(instruction),
                error: P::servo_error(raw.error),
            });
        }
        Ok(())
    }
}

/// `now + timeout`, saturating instead of panicking on absurd timeouts.
fn deadline_after(now: Instant, timeout: Duration) -> Instant {
    now.checked_add(timeout)
        .or_else(|| now.checked_add(Duration::from_secs(86_400)))
        .unwrap_or(now)
}

/// Which status return level a request needs to be answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ReplyClass {
    /// PING: always answered (broadcast not allowed).
    Always,
    /// READ: level >= 1 (broadcast not allowed).
    Read,
    /// Everything else: level 2 only; broadcast never answered.
    Write,
}

impl<T: Transport> Bus<T, Protocol1> {
    /// A Protocol 1.0 bus with [`BusConfig::default`].
    pub fn new(transport: T) -> Self {
        Self::with_protocol(transport, BusConfig::default())
    }

    /// A Protocol 1.0 bus with the given settings.
    pub fn with_config(transport: T, config: BusConfig) -> Self {
        Self::with_protocol(transport, config)
    }

    fn encode1(
        &mut self,
        instruction: u8,
        f: impl FnOnce(&mut [u8]) -> Result<usize, EncodeError>,
    ) -> Result<usize, BusError> {
        f(&mut self.tx).map_err(|e| Self::encode_error(instruction, e))
    }

    /// PING: checks that motor `id` answers.
    pub fn ping(&mut self, id: u8) -> Result<(), BusError> {
        use protocol1::instruction::PING;
        let n = self.encode1(PING, |b| protocol1::ping(b, id))?;
        self.request(n, id, PING, ReplyClass::Always, &mut [])
    }

    /// Reads the model number (address 0; 12 for an AX-12A).
    pub fn read_model_number(&mut self, id: u8) -> Result<u16, BusError> {
        self.read_register(id, ax12::MODEL_NUMBER_REG)
    }

    /// READ of `out.len()` bytes from `address` of motor `id` into `out`.
    ///
    /// On [`BusError::Servo`] the reply was valid and `out` holds its data.
    pub fn read(&mut self, id: u8, address: u8, out: &mut [u8]) -> Result<(), BusError> {
        use protocol1::instruction::READ;
        let len = u8::try_from(out.len()).map_err(|_| {
            Self::encode_error(
                READ,
                EncodeError::TooLong {
                    params_len: out.len(),
                    max: usize::from(u8::MAX),
                },
            )
        })?;
        let n = self.encode1(READ, |b| protocol1::read(b, id, address, len))?;
        self.request(n, id, READ, ReplyClass::Read, out)
    }

    /// Reads a register (1 or 2 bytes, little endian).
    pub fn read_register(&mut self, id: u8, register: Register) -> Result<u16, BusError> {
        let mut bytes = [0u8; 2];
        let len = usize::from(register.len).min(2);
        let out = bytes.get_mut(..len).unwrap_or_default();
        self.read(id, register.address, out)?;
        Ok(u16::from_le_bytes(bytes))
    }

    /// Reads position, speed and load (addresses 36..41) in one READ.
    pub fn read_present_state(&mut self, id: u8) -> Result<PresentState, BusError> {
        let mut block = [0u8; ax12::PRESENT_STATE_LEN as usize];
        self.read(id, ax12::PRESENT_STATE_ADDRESS, &mut block)?;
        Ok(PresentState::from_block(block))
    }

    /// WRITE of `data` at `address`. Waits for the status only at status
    /// return level 2 and for a non-broadcast `id`.
    pub fn write(&mut self, id: u8, address: u8, data: &[u8]) -> Result<(), BusError> {
        use protocol1::instruction::WRITE;
        let n = self.encode1(WRITE, |b| protocol1::write(b, id, address, data))?;
        self.request(n, id, WRITE, ReplyClass::Write, &mut [])
    }

    /// Writes a register (1 or 2 bytes, little endian).
    pub fn write_register(
        &mut self,
        id: u8,
        register: Register,
        value: u16,
    ) -> Result<(), BusError> {
        let (bytes, len) = register.encode(value).ok_or(BusError::ValueOutOfRange {
            register: register.name,
            value,
        })?;
        self.write(id, register.address, bytes.get(..len).unwrap_or_default())
    }

    /// REG_WRITE: like [`Bus::write`], applied at the next [`Bus::action`].
    pub fn reg_write(&mut self, id: u8, address: u8, data: &[u8]) -> Result<(), BusError> {
        use protocol1::instruction::REG_WRITE;
        let n = self.encode1(REG_WRITE, |b| protocol1::reg_write(b, id, address, data))?;
        self.request(n, id, REG_WRITE, ReplyClass::Write, &mut [])
    }

    /// ACTION: applies registered writes (use [`BROADCAST_ID`] for all motors).
    pub fn action(&mut self, id: u8) -> Result<(), BusError> {
        use protocol1::instruction::ACTION;
        let n = self.encode1(ACTION, |b| protocol1::action(b, id))?;
        self.request(n, id, ACTION, ReplyClass::Write, &mut [])
    }

    /// FACTORY_RESET: the motor comes back as ID 1 at 1 Mbps.
    pub fn factory_reset(&mut self, id: u8) -> Result<(), BusError> {
        use protocol1::instruction::FACTORY_RESET;
        let n = self.encode1(FACTORY_RESET, |b| protocol1::factory_reset(b, id))?;
        self.request(n, id, FACTORY_RESET, ReplyClass::Write, &mut [])
    }

    /// SYNC_WRITE (broadcast, no reply): `data_len` bytes at `address` per `(id, data)`.
    ///
    /// ```
    /// use deligrasp_dynamixel::{ax12, Bus, mock::MockTransport};
    /// let mut bus = Bus::new(MockTransport::new("mock0"));
    /// // Goal positions of both fingers in one packet.
    /// let left = 462u16.to_le_bytes();
    /// let right = 578u16.to_le_bytes();
    /// bus.sync_write(ax12::GOAL_POSITION.address, 2, &[(1, &left), (2, &right)]).unwrap();
    /// assert_eq!(bus.counters().sent, 1);
    /// ```
    pub fn sync_write(
        &mut self,
        address: u8,
        data_len: u8,
        entries: &[(u8, &[u8])],
    ) -> Result<(), BusError> {
        use protocol1::instruction::SYNC_WRITE;
        let n = self.encode1(SYNC_WRITE, |b| {
            protocol1::sync_write(b, address, data_len, entries)
        })?;
        self.request(n, BROADCAST_ID, SYNC_WRITE, ReplyClass::Write, &mut [])
    }
}

/// Model and firmware reported by a Protocol 2.0 PING.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PingInfo {
    /// Model number.
    pub model_number: u16,
    /// Firmware version.
    pub firmware_version: u8,
}

impl<T: Transport> Bus<T, Protocol2> {
    fn encode2(
        &mut self,
        instruction: u8,
        f: impl FnOnce(&mut [u8]) -> Result<usize, EncodeError>,
    ) -> Result<usize, BusError> {
        f(&mut self.tx).map_err(|e| Self::encode_error(instruction, e))
    }

    /// PING: returns the motor's model number and firmware version.
    pub fn ping(&mut self, id: u8) -> Result<PingInfo, BusError> {
        use protocol2::instruction::PING;
        let n = self.encode2(PING, |b| protocol2::ping(b, id))?;
        let mut info = [0u8; 3];
        // The 3 data bytes are required, so check them like a READ.
        let reply = self.reply_expected(id, PING, ReplyClass::Always)?;
        let raw = self.transact(n, id, PING, reply, Some(info.len()))?;
        if let Some(raw) = raw {
            let data = self.rx.get(raw.data.clone()).unwrap_or_default();
            info.iter_mut().zip(data).for_each(|(o, &d)| *o = d);
            if raw.error != 0 {
                self.counters.servo_errors += 1;
                return Err(BusError::Servo {
                    id,
                    instruction: "PING",
                    error: Protocol2::servo_error(raw.error),
                });
            }
        }
        let [m0, m1, firmware_version] = info;
        Ok(PingInfo {
            model_number: u16::from_le_bytes([m0, m1]),
            firmware_version,
        })
    }

    /// READ of `out.len()` bytes (at most ~1000, the receive buffer) from
    /// `address` into `out`. Replies with stuffed data are unstuffed.
    ///
    /// On [`BusError::Servo`] the reply was valid and `out` holds its data.
    pub fn read(&mut self, id: u8, address: u16, out: &mut [u8]) -> Result<(), BusError> {
        use protocol2::instruction::READ;
        // The reply must fit the receive buffer: framing + error byte + data.
        let max = RX_CAPACITY - protocol2::OVERHEAD - 1;
        let len = u16::try_from(out.len())
            .ok()
            .filter(|&len| usize::from(len) <= max)
            .ok_or_else(|| {
                Self::encode_error(
                    READ,
                    EncodeError::TooLong {
                        params_len: out.len(),
                        max,
                    },
                )
            })?;
        let n = self.encode2(READ, |b| protocol2::read(b, id, address, len))?;
        self.request(n, id, READ, ReplyClass::Read, out)
    }

    /// WRITE of `data` at `address`.
    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), BusError> {
        use protocol2::instruction::WRITE;
        let n = self.encode2(WRITE, |b| protocol2::write(b, id, address, data))?;
        self.request(n, id, WRITE, ReplyClass::Write, &mut [])
    }

    /// REG_WRITE of `data` at `address` (applied at ACTION).
    pub fn reg_write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), BusError> {
        use protocol2::instruction::REG_WRITE;
        let n = self.encode2(REG_WRITE, |b| protocol2::reg_write(b, id, address, data))?;
        self.request(n, id, REG_WRITE, ReplyClass::Write, &mut [])
    }

    /// ACTION.
    pub fn action(&mut self, id: u8) -> Result<(), BusError> {
        use protocol2::instruction::ACTION;
        let n = self.encode2(ACTION, |b| protocol2::action(b, id))?;
        self.request(n, id, ACTION, ReplyClass::Write, &mut [])
    }

    /// REBOOT.
    pub fn reboot(&mut self, id: u8) -> Result<(), BusError> {
        use protocol2::instruction::REBOOT;
        let n = self.encode2(REBOOT, |b| protocol2::reboot(b, id))?;
        self.request(n, id, REBOOT, ReplyClass::Write, &mut [])
    }

    /// FACTORY_RESET with the given scope.
    pub fn factory_reset(
        &mut self,
        id: u8,
        mode: protocol2::FactoryResetMode,
    ) -> Result<(), BusError> {
        use protocol2::instruction::FACTORY_RESET;
        let n = self.encode2(FACTORY_RESET, |b| protocol2::factory_reset(b, id, mode))?;
        self.request(n, id, FACTORY_RESET, ReplyClass::Write, &mut [])
    }

    /// SYNC_WRITE (broadcast, no reply).
    pub fn sync_write(
        &mut self,
        address: u16,
        data_len: u16,
        entries: &[(u8, &[u8])],
    ) -> Result<(), BusError> {
        use protocol2::instruction::SYNC_WRITE;
        let n = self.encode2(SYNC_WRITE, |b| {
            protocol2::sync_write(b, address, data_len, entries)
        })?;
        self.request(n, BROADCAST_ID, SYNC_WRITE, ReplyClass::Write, &mut [])
    }
}
