//! ACTION: apply the writes registered with REG_WRITE.

use crate::bus::{Bus, BusError, Protocol1, Protocol2, ReplyClass};
use crate::transport::Transport;
use crate::{protocol1, protocol2};

impl<T: Transport> Bus<T, Protocol1> {
    /// ACTION: applies registered writes (use [`crate::BROADCAST_ID`] for all motors).
    pub fn action(&mut self, id: u8) -> Result<(), BusError> {
        use protocol1::instruction::ACTION;
        let n = self.encode(ACTION, |b| protocol1::action(b, id))?;
        self.request(n, id, ACTION, ReplyClass::Write, &mut [])
    }
}

impl<T: Transport> Bus<T, Protocol2> {
    /// ACTION.
    pub fn action(&mut self, id: u8) -> Result<(), BusError> {
        use protocol2::instruction::ACTION;
        let n = self.encode(ACTION, |b| protocol2::action(b, id))?;
        self.request(n, id, ACTION, ReplyClass::Write, &mut [])
    }
}
