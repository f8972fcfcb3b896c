//! REG_WRITE: a write held by the motor until ACTION.

use crate::bus::{Bus, BusError, Protocol1, Protocol2, ReplyClass};
use crate::transport::Transport;
use crate::{protocol1, protocol2};

impl<T: Transport> Bus<T, Protocol1> {
    /// REG_WRITE: like [`Bus::write`], applied at the next [`Bus::action`].
    pub fn reg_write(&mut self, id: u8, address: u8, data: &[u8]) -> Result<(), BusError> {
        use protocol1::instruction::REG_WRITE;
        let n = self.encode(REG_WRITE, |b| protocol1::reg_write(b, id, address, data))?;
        self.request(n, id, REG_WRITE, ReplyClass::Write, &mut [])
    }
}

impl<T: Transport> Bus<T, Protocol2> {
    /// REG_WRITE of `data` at `address` (applied at ACTION).
    pub fn reg_write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), BusError> {
        use protocol2::instruction::REG_WRITE;
        let n = self.encode(REG_WRITE, |b| protocol2::reg_write(b, id, address, data))?;
        self.request(n, id, REG_WRITE, ReplyClass::Write, &mut [])
    }
}
