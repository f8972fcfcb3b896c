//! SYNC_WRITE: the same registers of several motors in one broadcast packet.

use crate::bus::{Bus, BusError, Protocol1, Protocol2, ReplyClass};
use crate::transport::Transport;
use crate::{protocol1, protocol2, BROADCAST_ID};

impl<T: Transport> Bus<T, Protocol1> {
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
        let n = self.encode(SYNC_WRITE, |b| {
            protocol1::sync_write(b, address, data_len, entries)
        })?;
        self.request(n, BROADCAST_ID, SYNC_WRITE, ReplyClass::Write, &mut [])
    }
}

impl<T: Transport> Bus<T, Protocol2> {
    /// SYNC_WRITE (broadcast, no reply).
    pub fn sync_write(
        &mut self,
        address: u16,
        data_len: u16,
        entries: &[(u8, &[u8])],
    ) -> Result<(), BusError> {
        use protocol2::instruction::SYNC_WRITE;
        let n = self.encode(SYNC_WRITE, |b| {
            protocol2::sync_write(b, address, data_len, entries)
        })?;
        self.request(n, BROADCAST_ID, SYNC_WRITE, ReplyClass::Write, &mut [])
    }
}
