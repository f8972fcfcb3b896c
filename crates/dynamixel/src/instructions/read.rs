//! READ: a block of a motor's control table.

use super::{max_reply_data, too_long};
use crate::bus::{Bus, BusError, Protocol1, Protocol2, ReplyClass};
use crate::control_table::Register;
use crate::transport::Transport;
use crate::{protocol1, protocol2};

impl<T: Transport> Bus<T, Protocol1> {
    /// READ of `out.len()` bytes from `address` of motor `id` into `out`.
    ///
    /// On [`BusError::Servo`] the reply was valid and `out` holds its data.
    pub fn read(&mut self, id: u8, address: u8, out: &mut [u8]) -> Result<(), BusError> {
        use protocol1::instruction::READ;
        let len = u8::try_from(out.len())
            .map_err(|_| Self::encode_error(READ, too_long(out.len(), usize::from(u8::MAX))))?;
        let n = self.encode(READ, |b| protocol1::read(b, id, address, len))?;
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
}

impl<T: Transport> Bus<T, Protocol2> {
    /// READ of `out.len()` bytes (at most ~1000, the receive buffer) from
    /// `address` into `out`. Replies with stuffed data are unstuffed.
    ///
    /// On [`BusError::Servo`] the reply was valid and `out` holds its data.
    pub fn read(&mut self, id: u8, address: u16, out: &mut [u8]) -> Result<(), BusError> {
        use protocol2::instruction::READ;
        let max = max_reply_data(protocol2::OVERHEAD);
        let len = u16::try_from(out.len())
            .ok()
            .filter(|&len| usize::from(len) <= max)
            .ok_or_else(|| Self::encode_error(READ, too_long(out.len(), max)))?;
        let n = self.encode(READ, |b| protocol2::read(b, id, address, len))?;
        self.request(n, id, READ, ReplyClass::Read, out)
    }
}
