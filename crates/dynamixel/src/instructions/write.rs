//! WRITE: bytes into a motor's control table, applied at once.

use crate::bus::{Bus, BusError, Protocol1, Protocol2, ReplyClass};
use crate::control_table::Register;
use crate::transport::Transport;
use crate::{protocol1, protocol2};

impl<T: Transport> Bus<T, Protocol1> {
    /// WRITE of `data` at `address`. Waits for the status only at status
    /// return level 2 and for a non-broadcast `id`.
    pub fn write(&mut self, id: u8, address: u8, data: &[u8]) -> Result<(), BusError> {
        use protocol1::instruction::WRITE;
        let n = self.encode(WRITE, |b| protocol1::write(b, id, address, data))?;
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
}

impl<T: Transport> Bus<T, Protocol2> {
    /// WRITE of `data` at `address`.
    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), BusError> {
        use protocol2::instruction::WRITE;
        let n = self.encode(WRITE, |b| protocol2::write(b, id, address, data))?;
        self.request(n, id, WRITE, ReplyClass::Write, &mut [])
    }
}
