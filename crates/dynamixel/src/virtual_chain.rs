//! Emulated AX-12A servos on one in-memory bus: a [`Transport`] that answers Protocol 1.0
//! instructions as a daisy chain of [`VirtualAx12`]s does, so any AX-12A client can be
//! tested without hardware. There is no physics: the present registers hold what the
//! caller sets ([`VirtualAx12::set_present`]); a motion simulator couples to the goal
//! registers itself (deligrasp-core's virtual MAGPIE does).
//!
//! Time is simulated: a read that finds nothing waits out its timeout at once, so a
//! silent ID costs the bus its deadline in simulated time, not in wall-clock time.

use std::io;
use std::time::{Duration, Instant};

use crate::codec::DecodeError;
use crate::protocol1;
use crate::transport::{take_queued, Transport};
use crate::virtual_ax12::VirtualAx12;

/// Emulated AX-12A servos sharing one in-memory bus.
///
/// ```
/// use deligrasp_dynamixel::{ax12, virtual_chain::VirtualChain, Bus};
/// let mut bus = Bus::new(VirtualChain::new([1, 2]));
/// bus.ping(2).unwrap();
/// bus.write(1, ax12::GOAL_POSITION.address, &512u16.to_le_bytes()).unwrap();
/// assert_eq!(bus.transport().motor(1).unwrap().get(ax12::GOAL_POSITION), 512);
/// assert!(bus.ping(3).is_err(), "no servo 3 on the chain");
/// ```
#[derive(Debug, Clone)]
pub struct VirtualChain {
    motors: Vec<VirtualAx12>,
    input: Vec<u8>,
    pending: Vec<u8>,
    origin: Instant,
    elapsed: Duration,
}

impl VirtualChain {
    /// Servos with these IDs, each in its factory state (1 Mbps, status return level 2).
    pub fn new(ids: impl IntoIterator<Item = u8>) -> Self {
        Self {
            motors: ids.into_iter().map(VirtualAx12::new).collect(),
            input: Vec::new(),
            pending: Vec::new(),
            origin: Instant::now(),
            elapsed: Duration::ZERO,
        }
    }

    /// The servo answering to `id`, to read its registers back.
    pub fn motor(&self, id: u8) -> Option<&VirtualAx12> {
        self.motors.iter().find(|m| m.id() == id)
    }

    /// The servo answering to `id`, to set its present state or inject a fault.
    pub fn motor_mut(&mut self, id: u8) -> Option<&mut VirtualAx12> {
        self.motors.iter_mut().find(|m| m.id() == id)
    }

    /// Every servo's answer to one instruction packet, in chain order.
    fn answer(&mut self, request: &[u8]) -> Vec<u8> {
        let Ok(packet) = protocol1::decode_instruction(request).result else {
            return Vec::new();
        };
        self.motors
            .iter_mut()
            .filter_map(|m| m.handle(&packet).reply)
            .flatten()
            .collect()
    }
}

/// Answers every complete instruction packet in `input` (a client's byte stream) with
/// `answer` (handed the packet's bytes, with any noise the decoder skipped before it),
/// leaving an incomplete tail for the next call and skipping garbage as a servo does;
/// returns the replies in order.
///
/// ```
/// use deligrasp_dynamixel::{protocol1, virtual_chain::serve_stream};
/// let mut input = vec![0x00, 0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB, 0xFF]; // noise, PING 1, a tail
/// let mut seen = Vec::new();
/// let out = serve_stream(&mut input, |packet| {
///     seen.push(protocol1::decode_instruction(packet).result.map(|p| p.id));
///     vec![0xAA]
/// });
/// assert_eq!((out, seen), (vec![0xAA], vec![Ok(1)]));
/// assert_eq!(input, [0xFF], "the tail waits for the rest of its packet");
/// ```
pub fn serve_stream(input: &mut Vec<u8>, mut answer: impl FnMut(&[u8]) -> Vec<u8>) -> Vec<u8> {
    let mut out = Vec::new();
    while !input.is_empty() {
        let decoded = protocol1::decode_instruction(input);
        let consumed = decoded.consumed.min(input.len());
        match decoded.result {
            Ok(_) => {
                let packet: Vec<u8> = input.drain(..consumed).collect();
                out.extend(answer(&packet));
            }
            Err(DecodeError::Incomplete { .. }) => {
                input.drain(..consumed);
                break;
            }
            // Garbage or a corrupt packet: skip what the decoder consumed.
            Err(_) => {
                input.drain(..consumed.max(1));
            }
        }
    }
    out
}

impl Transport for VirtualChain {
    fn write_all(&mut self, data: &[u8]) -> io::Result<()> {
        let mut input = std::mem::take(&mut self.input);
        input.extend_from_slice(data);
        let replies = serve_stream(&mut input, |packet| self.answer(packet));
        self.input = input;
        self.pending.extend(replies);
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if self.pending.is_empty() {
            self.elapsed = self.elapsed.saturating_add(timeout);
            return Ok(0);
        }
        Ok(take_queued(&mut self.pending, buf))
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.pending.clear();
        Ok(())
    }

    fn name(&self) -> String {
        "virtual-chain".to_string()
    }

    fn now(&self) -> Instant {
        self.origin.checked_add(self.elapsed).unwrap_or(self.origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ax12, Bus, BusError, BROADCAST_ID};

    #[test]
    fn a_sync_write_reaches_every_servo_and_reads_come_back() {
        let mut bus = Bus::new(VirtualChain::new([1, 2]));
        let goal = ax12::GOAL_POSITION.address;
        let (left, right) = (300u16.to_le_bytes(), 700u16.to_le_bytes());
        bus.sync_write(goal, 2, &[(1, &left), (2, &right)]).unwrap();
        let chain = bus.transport();
        assert_eq!(chain.motor(1).unwrap().get(ax12::GOAL_POSITION), 300);
        assert_eq!(chain.motor(2).unwrap().get(ax12::GOAL_POSITION), 700);
        bus.transport_mut()
            .motor_mut(2)
            .unwrap()
            .set_present(640, 0, 0);
        let mut present = [0u8; 2];
        bus.read(2, ax12::PRESENT_POSITION.address, &mut present)
            .unwrap();
        assert_eq!(u16::from_le_bytes(present), 640);
    }

    #[test]
    fn a_silent_id_times_out_in_simulated_time() {
        let mut bus = Bus::new(VirtualChain::new([1]));
        let err = bus.ping(9).unwrap_err();
        assert!(matches!(err, BusError::NoReply { id: 9, .. }), "{err:?}");
        // Each attempt waited out its deadline on the chain's own clock.
        let attempts = bus.config().retries + 1;
        assert!(bus.transport().elapsed >= bus.config().reply_timeout * attempts);
        // A broadcast is obeyed by all and answered by none.
        bus.write(BROADCAST_ID, ax12::TORQUE_ENABLE.address, &[1])
            .unwrap();
        assert!(bus.transport().motor(1).unwrap().torque_enabled());
    }
}
