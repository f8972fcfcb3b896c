//! What a bus transaction costs in time: bytes at the baud rate, the servo's return
//! delay and the USB adapter's latency. Lets a simulated grasp take as long as a real one.

use serde::{Deserialize, Serialize};

/// Bytes of one Protocol 1.0 READ of the 6-byte position..load block (36..41):
/// `FF FF ID 04 02 24 06 CHK`.
pub const READ_BLOCK_TX_BYTES: usize = 8;
/// Bytes of its status reply: `FF FF ID 08 ERR` + 6 data bytes + `CHK`.
pub const READ_BLOCK_RX_BYTES: usize = 12;
/// Bytes of one Protocol 1.0 SYNC_WRITE of goal position, moving speed and torque limit
/// (30..35) to two motors: header 7 + 2 x (ID + 6 data) + checksum. Broadcast: no reply.
pub const SYNC_WRITE_GOAL_TX_BYTES: usize = 22;

/// Timing of a serial Dynamixel bus behind a USB adapter.
///
/// ```
/// use deligrasp_core::sim::BusTiming;
/// let bus = BusTiming { baud: 1_000_000, return_delay_us: 0.0, usb_latency_ms: 0.0 };
/// // A 2-byte read: 8 bytes out, 8 bytes back, 10 bits each at 1 Mbps = 160 us.
/// assert!((bus.transaction_s(8, 8) - 160e-6).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BusTiming {
    /// Serial speed, bits per second.
    pub baud: u32,
    /// The servo's Return Delay Time, µs (the AX-12A default is 500; drivers set 0).
    pub return_delay_us: f64,
    /// Latency the USB serial adapter adds to every reply, ms (FTDI default 16; 1 is usual).
    pub usb_latency_ms: f64,
}

impl Default for BusTiming {
    fn default() -> Self {
        Self {
            baud: 1_000_000,
            return_delay_us: 0.0,
            usb_latency_ms: 1.0,
        }
    }
}

impl BusTiming {
    /// Seconds one transaction takes: `tx_bytes` sent, `rx_bytes` received (0 for a
    /// broadcast, which has no reply and so no return delay or reply latency).
    pub fn transaction_s(&self, tx_bytes: usize, rx_bytes: usize) -> f64 {
        let bits_s = ((tx_bytes + rx_bytes) * 10) as f64 / f64::from(self.baud.max(1));
        if rx_bytes == 0 {
            bits_s
        } else {
            bits_s + self.return_delay_us * 1e-6 + self.usb_latency_ms * 1e-3
        }
    }

    /// Seconds to read both motors' state (two block READs).
    pub fn read_state_s(&self) -> f64 {
        2.0 * self.transaction_s(READ_BLOCK_TX_BYTES, READ_BLOCK_RX_BYTES)
    }

    /// Seconds to send one goal-and-force command to both motors (one SYNC_WRITE).
    pub fn command_s(&self) -> f64 {
        self.transaction_s(SYNC_WRITE_GOAL_TX_BYTES, 0)
    }
}
