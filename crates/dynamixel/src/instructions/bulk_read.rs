//! BULK_READ: a different block of each of several motors, one broadcast request
//! and a status from each motor in turn.

use super::{check_output, max_reply_data, too_long};
use crate::bus::{Bus, BusError, Protocol1, Protocol2};
use crate::transport::Transport;
use crate::{protocol1, protocol2};

impl<T: Transport> Bus<T, Protocol1> {
    /// BULK_READ: each entry's `length` bytes at its `address`, into `out` (the
    /// entries' data one after another, in entry order, `out.len()` the sum of the
    /// lengths). Each status has its own deadline; a missing or damaged one
    /// re-sends the request.
    ///
    /// MX-series firmware answers BULK_READ; AX-12A firmware does not implement
    /// it reliably, so the MAGPIE driver reads each motor with [`Bus::read`].
    pub fn bulk_read(
        &mut self,
        entries: &[protocol1::BulkReadEntry],
        out: &mut [u8],
    ) -> Result<(), BusError> {
        use protocol1::instruction::BULK_READ;
        let needed = entries.iter().map(|e| usize::from(e.length)).sum();
        check_output(protocol1::instruction_name(BULK_READ), needed, out)?;
        let n = self.encode(BULK_READ, |b| protocol1::bulk_read(b, entries))?;
        let lengths = |i: usize| entries.get(i).map(|e| (e.id, usize::from(e.length)));
        self.read_each(n, BULK_READ, entries.len(), lengths, out)
    }
}

impl<T: Transport> Bus<T, Protocol2> {
    /// BULK_READ: each entry's `length` bytes at its `address`, into `out` (the
    /// entries' data one after another, in entry order, `out.len()` the sum of the
    /// lengths). On [`BusError::Servo`] every status was valid and `out` is complete.
    ///
    /// ```
    /// use deligrasp_dynamixel::{bus::Bus2, mock::MockTransport, protocol2::{self, BulkReadEntry, StatusError}, BusConfig};
    /// // Motor 1's torque enable (address 64, 1 byte), motor 2's present load (126, 2 bytes).
    /// let mut replies = Vec::new();
    /// for (id, data) in [(1u8, &[1u8][..]), (2, &[0x2C, 0x01][..])] {
    ///     let mut status = [0u8; 32];
    ///     let n = protocol2::encode_status(&mut status, id, StatusError::NONE, data).unwrap();
    ///     replies.extend_from_slice(&status[..n]);
    /// }
    /// let mut mock = MockTransport::new("mock0");
    /// mock.push_reply(replies);
    /// let mut bus = Bus2::with_protocol(mock, BusConfig::default());
    /// let entries = [
    ///     BulkReadEntry { id: 1, address: 64, length: 1 },
    ///     BulkReadEntry { id: 2, address: 126, length: 2 },
    /// ];
    /// let mut out = [0u8; 3];
    /// bus.bulk_read(&entries, &mut out).unwrap();
    /// assert_eq!(out, [1, 0x2C, 0x01]);
    /// ```
    pub fn bulk_read(
        &mut self,
        entries: &[protocol2::BulkReadEntry],
        out: &mut [u8],
    ) -> Result<(), BusError> {
        use protocol2::instruction::BULK_READ;
        let max = max_reply_data(protocol2::OVERHEAD);
        if let Some(e) = entries.iter().find(|e| usize::from(e.length) > max) {
            return Err(Self::encode_error(
                BULK_READ,
                too_long(usize::from(e.length), max),
            ));
        }
        let needed = entries.iter().map(|e| usize::from(e.length)).sum();
        check_output(protocol2::instruction_name(BULK_READ), needed, out)?;
        let n = self.encode(BULK_READ, |b| protocol2::bulk_read(b, entries))?;
        let lengths = |i: usize| entries.get(i).map(|e| (e.id, usize::from(e.length)));
        self.read_each(n, BULK_READ, entries.len(), lengths, out)
    }
}
