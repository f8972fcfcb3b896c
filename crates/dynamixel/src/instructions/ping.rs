//! PING: is a motor there (and, in Protocol 2.0, which model).

use crate::bus::{Bus, BusError, Protocol1, Protocol2, Reply, ReplyClass};
use crate::transport::Transport;
use crate::{protocol1, protocol2};

impl<T: Transport> Bus<T, Protocol1> {
    /// PING: checks that motor `id` answers.
    pub fn ping(&mut self, id: u8) -> Result<(), BusError> {
        use protocol1::instruction::PING;
        let n = self.encode(PING, |b| protocol1::ping(b, id))?;
        self.request(n, id, PING, ReplyClass::Always, &mut [])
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
    /// PING: returns the motor's model number and firmware version.
    pub fn ping(&mut self, id: u8) -> Result<PingInfo, BusError> {
        use protocol2::instruction::PING;
        let n = self.encode(PING, |b| protocol2::ping(b, id))?;
        let mut info = [0u8; 3];
        let count = usize::from(self.reply_expected(id, PING, ReplyClass::Always)?);
        // The 3 data bytes are required, so check them like a READ's.
        let reply = Reply {
            id,
            data_len: Some(info.len()),
        };
        self.exchange(n, PING, count, |_| reply, &mut info)?;
        let [m0, m1, firmware_version] = info;
        Ok(PingInfo {
            model_number: u16::from_le_bytes([m0, m1]),
            firmware_version,
        })
    }
}
