//! The bus's methods, one module per instruction, each with the instruction for
//! both protocols where both have it. The packets themselves are encoded by the
//! pure functions of [`crate::protocol1`] and [`crate::protocol2`]; the
//! transaction (deadlines, retries, resync) is [`crate::bus`]'s.

mod action;
mod bulk_read;
mod bulk_write;
mod factory_reset;
pub(crate) mod ping;
mod read;
mod reboot;
mod reg_write;
mod sync_read;
mod sync_write;
mod write;

use crate::bus::{Bus, BusError, Protocol, Reply, ReplyClass, RX_CAPACITY};
use crate::codec::EncodeError;
use crate::transport::Transport;

/// Checks that `out` has room for exactly `needed` bytes of replies.
fn check_output(instruction: &'static str, needed: usize, out: &[u8]) -> Result<(), BusError> {
    if out.len() == needed {
        Ok(())
    } else {
        Err(BusError::OutputLength {
            instruction,
            needed,
            actual: out.len(),
        })
    }
}

/// The most data bytes one status can carry and still fit the receive buffer,
/// given the protocol's framing and the error byte.
const fn max_reply_data(overhead: usize) -> usize {
    RX_CAPACITY - overhead - 1
}

/// An [`EncodeError::TooLong`] for a read of `len` bytes where `max` fit.
fn too_long(len: usize, max: usize) -> EncodeError {
    EncodeError::TooLong {
        params_len: len,
        max,
    }
}

impl<T: Transport, P: Protocol> Bus<T, P> {
    /// Sends the broadcast read in `tx[..tx_len]` (SYNC_READ or BULK_READ) and
    /// collects the status of each of its `count` motors in turn, motor `i` being
    /// `entry(i) = (id, data length)`, their data one after another into `out`.
    fn read_each(
        &mut self,
        tx_len: usize,
        instruction: u8,
        count: usize,
        entry: impl Fn(usize) -> Option<(u8, usize)>,
        out: &mut [u8],
    ) -> Result<(), BusError> {
        let count = match entry(0) {
            Some((first, _)) => {
                count * usize::from(self.reply_expected(first, instruction, ReplyClass::Read)?)
            }
            None => 0,
        };
        let nth = |i: usize| {
            let (id, len) = entry(i).unwrap_or_default();
            Reply {
                id,
                data_len: Some(len),
            }
        };
        self.exchange(tx_len, instruction, count, nth, out)
    }
}
