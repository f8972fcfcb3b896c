//! REBOOT (Protocol 2.0 only).

use crate::bus::{Bus, BusError, Protocol2, ReplyClass};
use crate::protocol2;
use crate::transport::Transport;

impl<T: Transport> Bus<T, Protocol2> {
    /// REBOOT.
    pub fn reboot(&mut self, id: u8) -> Result<(), BusError> {
        use protocol2::instruction::REBOOT;
        let n = self.encode(REBOOT, |b| protocol2::reboot(b, id))?;
        self.request(n, id, REBOOT, ReplyClass::Write, &mut [])
    }
}
