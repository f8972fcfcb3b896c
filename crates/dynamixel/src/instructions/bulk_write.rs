//! BULK_WRITE (Protocol 2.0 only): different registers of several motors in one
//! broadcast packet.

use crate::bus::{Bus, BusError, Protocol2, ReplyClass};
use crate::protocol2::{self, BulkWriteEntry};
use crate::transport::Transport;
use crate::BROADCAST_ID;

impl<T: Transport> Bus<T, Protocol2> {
    /// BULK_WRITE (broadcast, no reply): each entry's data at its own address.
    ///
    /// ```
    /// use deligrasp_dynamixel::{bus::Bus2, mock::MockTransport, protocol2::BulkWriteEntry, BusConfig};
    /// let mut bus = Bus2::with_protocol(MockTransport::new("mock0"), BusConfig::default());
    /// // Torque on for motor 1 (address 64), a goal position for motor 2 (address 116).
    /// bus.bulk_write(&[
    ///     BulkWriteEntry { id: 1, address: 64, data: &[1] },
    ///     BulkWriteEntry { id: 2, address: 116, data: &2048u32.to_le_bytes() },
    /// ]).unwrap();
    /// assert_eq!(bus.counters().sent, 1);
    /// ```
    pub fn bulk_write(&mut self, entries: &[BulkWriteEntry<'_>]) -> Result<(), BusError> {
        use protocol2::instruction::BULK_WRITE;
        let n = self.encode(BULK_WRITE, |b| protocol2::bulk_write(b, entries))?;
        self.request(n, BROADCAST_ID, BULK_WRITE, ReplyClass::Write, &mut [])
    }
}
