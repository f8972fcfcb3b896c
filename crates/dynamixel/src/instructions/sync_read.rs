//! SYNC_READ (Protocol 2.0 only): the same registers of several motors, one
//! broadcast request and a status from each motor in turn.

use super::{check_output, max_reply_data, too_long};
use crate::bus::{Bus, BusError, Protocol2};
use crate::protocol2;
use crate::transport::Transport;

impl<T: Transport> Bus<T, Protocol2> {
    /// SYNC_READ of `data_len` bytes at `address` from each motor of `ids`, into
    /// `out` (`ids.len() * data_len` bytes: motor `ids[i]`'s data at `i * data_len`).
    /// Each status has its own deadline; a missing or damaged one re-sends the
    /// request. On [`BusError::Servo`] (the first motor that reported an error)
    /// every status was valid and `out` holds all their data.
    ///
    /// ```
    /// use deligrasp_dynamixel::{bus::Bus2, mock::MockTransport, protocol2::{self, StatusError}, BusConfig};
    /// // Both motors answer their present position (address 132, 4 bytes), in order.
    /// let mut replies = Vec::new();
    /// for (id, position) in [(1u8, 2048u32), (2, 1024)] {
    ///     let mut status = [0u8; 32];
    ///     let n = protocol2::encode_status(&mut status, id, StatusError::NONE, &position.to_le_bytes()).unwrap();
    ///     replies.extend_from_slice(&status[..n]);
    /// }
    /// let mut mock = MockTransport::new("mock0");
    /// mock.push_reply(replies);
    /// let mut bus = Bus2::with_protocol(mock, BusConfig::default());
    /// let mut positions = [0u8; 8];
    /// bus.sync_read(132, 4, &[1, 2], &mut positions).unwrap();
    /// assert_eq!(positions, [0x00, 0x08, 0, 0, 0x00, 0x04, 0, 0]);
    /// ```
    pub fn sync_read(
        &mut self,
        address: u16,
        data_len: u16,
        ids: &[u8],
        out: &mut [u8],
    ) -> Result<(), BusError> {
        use protocol2::instruction::SYNC_READ;
        let len = usize::from(data_len);
        let max = max_reply_data(protocol2::OVERHEAD);
        if len > max {
            return Err(Self::encode_error(SYNC_READ, too_long(len, max)));
        }
        let name = protocol2::instruction_name(SYNC_READ);
        check_output(name, ids.len() * len, out)?;
        let n = self.encode(SYNC_READ, |b| {
            protocol2::sync_read(b, address, data_len, ids)
        })?;
        let entry = |i: usize| ids.get(i).map(|&id| (id, len));
        self.read_each(n, SYNC_READ, ids.len(), entry, out)
    }
}
