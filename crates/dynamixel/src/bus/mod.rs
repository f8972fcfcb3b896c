//! The bus: transactions over a [`Transport`], one request and then the status
//! packets it asks for, with stale-input flushing, echo removal, a deadline per
//! status, garbage resynchronisation, bounded retries and counters.
//!
//! This module holds the machinery shared by every instruction; the methods that
//! send each instruction live in one module per instruction (`src/instructions/`),
//! and the AX-12A's own conveniences in [`crate::ax12`].

mod config;
mod error;
mod exchange;
mod receive;

use std::fmt;
use std::marker::PhantomData;

use super::codec::EncodeError;
use super::transport::Transport;
use super::{protocol1, protocol2, StatusReturnLevel};

pub use config::{BusConfig, BusCounters};
pub use error::{BusError, ServoError};
pub(crate) use exchange::{Reply, ReplyClass};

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
    fn decode_status_raw(buf: &mut [u8]) -> crate::codec::Decoded<RawStatus> {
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
    fn decode_status_raw(buf: &mut [u8]) -> crate::codec::Decoded<RawStatus> {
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

/// A Protocol 2.0 bus.
pub type Bus2<T> = Bus<T, Protocol2>;

/// A Dynamixel bus over transport `T`, speaking protocol `P` (default 1.0).
///
/// One call = one transaction: flush stale input, write the request, drop the
/// echo if configured, then read each status it asks for (one, or one per motor
/// for SYNC_READ and BULK_READ) against a deadline of its own, skipping garbage
/// and bad packets; retry the whole transaction a bounded number of times.
/// Broadcast writes never wait for a reply. Nothing is allocated per packet.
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

    /// Encodes a request into the transmit buffer with `encoder`; returns its length.
    pub(crate) fn encode(
        &mut self,
        instruction: u8,
        encoder: impl FnOnce(&mut [u8]) -> Result<usize, EncodeError>,
    ) -> Result<usize, BusError> {
        encoder(&mut self.tx).map_err(|e| Self::encode_error(instruction, e))
    }

    pub(crate) fn encode_error(instruction: u8, source: EncodeError) -> BusError {
        BusError::Encode {
            instruction: P::instruction_name(instruction),
            source,
        }
    }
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
}
