#![warn(missing_docs)]
#![doc = include_str!("../README.md")]

//! ## Layout, bottom up
//! - [`checksum`], [`crc`], [`stuffing`]: tiny pure integrity/framing helpers.
//! - [`protocol1`], [`protocol2`]: allocation-free encoders into caller buffers,
//!   panic-free decoders of status and instruction packets.
//! - [`control_table`], [`ax12`]: register descriptions; the AX-12A's table,
//!   unit conversions and reads.
//! - [`transport`], [`bus`], [`mock`]: I/O. The bus's methods live in one
//!   private module per instruction (`src/instructions/`), for both protocols.
//! - [`virtual_ax12`], [`virtual_chain`]: emulated servos.
//!
//! ```
//! use deligrasp_dynamixel::{ax12, Bus, BusConfig, mock::MockTransport};
//! use std::time::Duration;
//!
//! let mut mock = MockTransport::new("mock0");
//! mock.push_reply([0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]); // PING reply
//! let config = BusConfig { reply_timeout: Duration::from_millis(10), ..BusConfig::default() };
//! let mut bus = Bus::with_config(mock, config);
//! bus.ping(1).unwrap();
//! // A broadcast write never waits for a reply.
//! bus.write(deligrasp_dynamixel::BROADCAST_ID, ax12::TORQUE_ENABLE.address, &[1]).unwrap();
//! ```

pub mod ax12;
pub mod bus;
pub mod checksum;
pub mod codec;
pub mod control_table;
pub mod crc;
mod instructions;
pub mod mock;
pub mod protocol1;
pub mod protocol2;
pub mod stuffing;
pub mod transport;
pub mod virtual_ax12;
pub mod virtual_chain;

#[cfg(test)]
mod tests;

pub use bus::{Bus, Bus2, BusConfig, BusCounters, BusError, Protocol1, Protocol2, ServoError};
pub use codec::{DecodeError, Decoded, EncodeError};
pub use instructions::ping::PingInfo;
pub use transport::Transport;

/// ID that addresses every motor; never answered (except 2.0 broadcast PING).
pub const BROADCAST_ID: u8 = 0xFE;

/// Which instructions a motor answers with a status packet (Status Return
/// Level register: AX-12A address 16).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum StatusReturnLevel {
    /// 0: PING only.
    PingOnly,
    /// 1: PING and READ.
    PingAndRead,
    /// 2: every instruction (AX-12A default).
    All,
}

impl StatusReturnLevel {
    /// The register value.
    pub fn register_value(self) -> u8 {
        match self {
            Self::PingOnly => 0,
            Self::PingAndRead => 1,
            Self::All => 2,
        }
    }

    /// Parses the register value.
    pub fn from_register_value(value: u8) -> Option<Self> {
        match value {
            0 => Some(Self::PingOnly),
            1 => Some(Self::PingAndRead),
            2 => Some(Self::All),
            _ => None,
        }
    }
}
