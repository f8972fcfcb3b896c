//! FACTORY_RESET: the control table back to the factory's values.

use crate::bus::{Bus, BusError, Protocol1, Protocol2, ReplyClass};
use crate::transport::Transport;
use crate::{protocol1, protocol2};

impl<T: Transport> Bus<T, Protocol1> {
    /// FACTORY_RESET: the motor comes back as ID 1 at 1 Mbps.
    pub fn factory_reset(&mut self, id: u8) -> Result<(), BusError> {
        use protocol1::instruction::FACTORY_RESET;
        let n = self.encode(FACTORY_RESET, |b| protocol1::factory_reset(b, id))?;
        self.request(n, id, FACTORY_RESET, ReplyClass::Write, &mut [])
    }
}

impl<T: Transport> Bus<T, Protocol2> {
    /// FACTORY_RESET with the given scope.
    pub fn factory_reset(
        &mut self,
        id: u8,
        mode: protocol2::FactoryResetMode,
    ) -> Result<(), BusError> {
        use protocol2::instruction::FACTORY_RESET;
        let n = self.encode(FACTORY_RESET, |b| protocol2::factory_reset(b, id, mode))?;
        self.request(n, id, FACTORY_RESET, ReplyClass::Write, &mut [])
    }
}
