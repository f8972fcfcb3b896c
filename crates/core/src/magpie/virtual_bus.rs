//! The simulated MAGPIE behind the real byte protocol: two emulated AX-12A servos whose
//! positions and loads come from a [`SimGripper`], so the real driver (or any Dynamixel
//! client) can run a grasp without hardware. In memory for tests ([`VirtualBus`] with
//! [`VirtualClock`]), or on a pseudo-terminal (`deligrasp sim-bus --pty`).

use std::io;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::calibration::Calibration;
use super::linkage::{FingerServo, Linkage};
use super::{Clock, ForceCurve};
use crate::dynamixel::ax12::{self, Direction, Directional};
use crate::dynamixel::protocol1::{self, Instruction};
use crate::dynamixel::virtual_ax12::VirtualAx12;
use crate::dynamixel::Transport;
use crate::gripper::{Gripper, GripperCommand};
use crate::sim::{BusTiming, SimGripper};

mod inject;

use inject::{Fate, Schedule};
pub use inject::{FaultKind, Injection, InjectionError, Trigger, SYNTAX as INJECTION_SYNTAX};

/// Faults to inject into the emulated bus.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Faults {
    /// Drop every n-th reply (0: never).
    pub drop_every: u32,
    /// Corrupt the checksum of every n-th reply (0: never).
    pub corrupt_every: u32,
    /// Drop the next n replies.
    pub drop_next: u32,
    /// Simulated time after which the port is gone (every write fails), s.
    pub unplug_at_s: Option<f64>,
}

/// Two emulated AX-12A servos coupled to a simulated gripper.
#[derive(Debug)]
pub struct VirtualMagpie {
    motors: [VirtualAx12; 2],
    sim: SimGripper,
    linkage: Linkage,
    force_curve: ForceCurve,
    timing: BusTiming,
    /// Faults to inject.
    pub faults: Faults,
    replies: u64,
    schedule: Schedule,
}

impl VirtualMagpie {
    /// Servos with the calibration's IDs in front of `sim`.
    pub fn new(sim: SimGripper, calibration: &Calibration) -> Self {
        let timing = sim.config().bus;
        let mut magpie = Self {
            motors: calibration.ids.map(VirtualAx12::new),
            sim,
            linkage: calibration.linkage,
            force_curve: calibration.force_curve,
            timing,
            faults: Faults::default(),
            replies: 0,
            schedule: Schedule::default(),
        };
        magpie.sync_present();
        magpie
    }

    /// The simulated gripper and object.
    pub fn sim(&self) -> &SimGripper {
        &self.sim
    }

    /// The simulated gripper, to advance time or inspect the object.
    pub fn sim_mut(&mut self) -> &mut SimGripper {
        &mut self.sim
    }

    /// One of the two servos (0: left, 1: right).
    pub fn motor_mut(&mut self, finger: usize) -> Option<&mut VirtualAx12> {
        self.motors.get_mut(finger)
    }

    /// Injects a fault on one motor from its trigger on. While it lasts it sets the
    /// motor's [`VirtualAx12::injected_error`] (which this replaces); Alarm Shutdown acts
    /// on it as a real AX-12A does.
    ///
    /// # Errors
    /// [`InjectionError`] when `injection.id` is not one of the two motors.
    pub fn inject(&mut self, injection: Injection) -> Result<(), InjectionError> {
        let ids = self.motors.each_ref().map(VirtualAx12::id);
        if !ids.contains(&injection.id) {
            return Err(InjectionError {
                spec: injection.to_string(),
                problem: format!(
                    "motor {} is not on this bus (motors {} and {})",
                    injection.id, ids[0], ids[1]
                ),
            });
        }
        if self.schedule.add(injection) {
            self.sync_conditions();
        }
        Ok(())
    }

    /// Ends every injected fault on motor `id`, or every fault of any kind (the periodic
    /// [`Faults`] too) for `None`. Torque a fault shut down stays off until a client
    /// enables it, as on a real servo.
    pub fn clear_faults(&mut self, id: Option<u8>) {
        self.schedule.clear(id);
        if id.is_none() {
            self.faults = Faults::default();
        }
        self.sync_conditions();
    }

    /// Puts the schedule's conditions into the servos and lets them act on them.
    fn sync_conditions(&mut self) {
        let mut limp = false;
        for motor in &mut self.motors {
            motor.injected_error = self.schedule.conditions(motor.id());
            limp |= motor.update_alarms();
        }
        if limp {
            self.apply_goals();
        }
    }

    /// The bus timing used to charge simulated time per transaction.
    pub fn timing(&self) -> BusTiming {
        self.timing
    }

    /// Writes the simulator's state into the present registers.
    fn sync_present(&mut self) {
        let aperture = self.sim.true_aperture_mm();
        let ticks = self
            .linkage
            .ticks_for_aperture_mm(aperture)
            .unwrap_or([512.0, 512.0]);
        let loads = self.sim.sense_loads();
        let moving = self.sim.is_moving();
        let closing = self.sim.goal_aperture_mm() < aperture;
        for (i, motor) in self.motors.iter_mut().enumerate() {
            let finger = self.linkage.fingers.get(i).copied().unwrap_or(FingerServo {
                zero_deg: 150.0,
                sign: 1.0,
            });
            let toward = finger.closing_direction();
            let speed = Directional {
                magnitude: if moving {
                    motor.get(ax12::MOVING_SPEED).clamp(1, 1023)
                } else {
                    0
                },
                direction: if closing { toward } else { opposite(toward) },
            };
            let load = Directional {
                magnitude: loads.get(i).copied().unwrap_or(0),
                direction: toward,
            };
            let position = ticks
                .get(i)
                .copied()
                .unwrap_or(512.0)
                .round()
                .clamp(0.0, 1023.0) as u16;
            motor.set_present(position, speed.to_raw(), load.to_raw());
        }
    }

    /// Sends the servos' goal and torque registers to the simulator.
    fn apply_goals(&mut self) {
        let ticks = self
            .motors
            .each_ref()
            .map(|m| f64::from(m.get(ax12::GOAL_POSITION)));
        let aperture_mm = self.linkage.aperture_mm_for_ticks(ticks);
        let force_limit_n: f64 = self
            .motors
            .iter()
            .filter(|m| m.has_torque())
            .map(|m| {
                self.force_curve
                    .force_n_for_load(f64::from(m.get(ax12::TORQUE_LIMIT)))
            })
            .sum();
        // Finite by construction: both come from bounded register values.
        let _ = self.sim.apply(GripperCommand {
            aperture_mm,
            force_limit_n,
        });
    }

    /// Handles one instruction packet and returns the bytes the servos send back.
    pub fn handle_packet(&mut self, request: &[u8]) -> Vec<u8> {
        let decoded = protocol1::decode_instruction(request);
        let Ok(packet) = decoded.result else {
            return Vec::new();
        };
        let sync_write = matches!(packet.instruction, Instruction::SyncWrite { .. });
        if self.schedule.count_packet(sync_write) {
            self.sync_conditions();
        }
        if matches!(packet.instruction, Instruction::Read { .. }) {
            self.sync_present();
        }
        let mut out = Vec::new();
        let mut motion = false;
        let mut ended = false;
        for motor in &mut self.motors {
            let handled = motor.handle(&packet);
            motion |= handled.changed.motion;
            let Some(mut reply) = handled.reply else {
                continue;
            };
            let (fate, condition_ended) = self.schedule.reply_from(motor.id());
            ended |= condition_ended;
            match fate {
                Fate::Deliver => out.extend(reply),
                Fate::Corrupt => {
                    corrupt(&mut reply);
                    out.extend(reply);
                }
                Fate::Drop => {}
            }
        }
        if ended {
            self.sync_conditions();
        }
        if motion {
            self.apply_goals();
        }
        if out.is_empty() {
            return out;
        }
        self.replies += 1;
        let f = &mut self.faults;
        if f.drop_next > 0 {
            f.drop_next -= 1;
            return Vec::new();
        }
        if f.drop_every > 0 && self.replies.is_multiple_of(u64::from(f.drop_every)) {
            return Vec::new();
        }
        if f.corrupt_every > 0 && self.replies.is_multiple_of(u64::from(f.corrupt_every)) {
            corrupt(&mut out);
        }
        out
    }

    /// Processes every complete packet in `input` (a byte stream from a client), leaving
    /// an incomplete tail, and returns the replies.
    pub fn serve_stream(&mut self, input: &mut Vec<u8>) -> Vec<u8> {
        crate::dynamixel::virtual_chain::serve_stream(input, |packet| self.handle_packet(packet))
    }

    fn unplugged(&self) -> bool {
        self.faults
            .unplug_at_s
            .is_some_and(|t| self.sim.now_s() >= t)
    }
}

/// Spoils a reply's checksum (its last byte).
fn corrupt(reply: &mut [u8]) {
    if let Some(last) = reply.last_mut() {
        *last ^= 0x5A;
    }
}

fn opposite(d: Direction) -> Direction {
    match d {
        Direction::Ccw => Direction::Cw,
        Direction::Cw => Direction::Ccw,
    }
}

/// A shared handle on a [`VirtualMagpie`].
pub type SharedMagpie = Arc<Mutex<VirtualMagpie>>;

fn lock(shared: &SharedMagpie) -> MutexGuard<'_, VirtualMagpie> {
    // A panic elsewhere must not take the emulation down with it.
    shared
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// An in-memory [`Transport`] to a [`VirtualMagpie`]: every transaction advances the
/// simulation by what it costs on the wire.
///
/// ```
/// use deligrasp_core::magpie::{virtual_bus, Calibration, Magpie};
/// use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
/// use deligrasp_core::{Gripper, GripperLimits};
/// let sim = SimGripper::new(SimObject { name: "box".to_string(), width_mm: 40.0, mass_g: 50.0, k_n_per_m: 1000.0, friction_coefficient: 0.5, ..SimObject::PLAIN }, SimConfig::default(), 1);
/// let (bus, clock, _shared) = virtual_bus::in_memory(sim, &Calibration::default());
/// let mut magpie = Magpie::connect(bus, Calibration::default(), GripperLimits::magpie(), clock).unwrap();
/// assert!(magpie.read_state().unwrap().aperture_mm > 100.0);
/// ```
#[derive(Debug)]
pub struct VirtualBus {
    shared: SharedMagpie,
    pending: Vec<u8>,
    /// The instant simulated time 0 stands for, for [`Transport::now`].
    origin: Instant,
}

/// The simulation's clock, for a driver talking to a [`VirtualBus`].
#[derive(Debug, Clone)]
pub struct VirtualClock {
    shared: SharedMagpie,
}

/// A virtual bus, its clock, and a shared handle for inspecting the simulation.
pub fn in_memory(
    sim: SimGripper,
    calibration: &Calibration,
) -> (VirtualBus, VirtualClock, SharedMagpie) {
    let shared = Arc::new(Mutex::new(VirtualMagpie::new(sim, calibration)));
    (
        VirtualBus {
            shared: shared.clone(),
            pending: Vec::new(),
            origin: Instant::now(),
        },
        VirtualClock {
            shared: shared.clone(),
        },
        shared,
    )
}

impl Transport for VirtualBus {
    fn write_all(&mut self, data: &[u8]) -> io::Result<()> {
        let mut vm = lock(&self.shared);
        if vm.unplugged() {
            return Err(io::Error::new(
                io::ErrorKind::BrokenPipe,
                "device disconnected",
            ));
        }
        let reply = vm.handle_packet(data);
        let cost_s = vm.timing.transaction_s(data.len(), reply.len());
        vm.sim.advance(cost_s);
        self.pending.extend(reply);
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if self.pending.is_empty() {
            // Nothing will come: the deadline passes in simulated time, which is the
            // time the bus measures it on (`now`).
            lock(&self.shared).sim.advance(timeout.as_secs_f64());
            return Ok(0);
        }
        Ok(crate::dynamixel::transport::take_queued(
            &mut self.pending,
            buf,
        ))
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.pending.clear();
        Ok(())
    }

    fn name(&self) -> String {
        "virtual-magpie".to_string()
    }

    /// Simulated time, so the bus's deadlines pass as the simulation does.
    fn now(&self) -> Instant {
        let sim_s = lock(&self.shared).sim.now_s();
        Duration::try_from_secs_f64(sim_s)
            .ok()
            .and_then(|t| self.origin.checked_add(t))
            .unwrap_or(self.origin)
    }
}

impl Clock for VirtualClock {
    fn now_s(&self) -> f64 {
        lock(&self.shared).sim.now_s()
    }

    fn sleep_s(&mut self, duration_s: f64) {
        lock(&self.shared).sim.advance(duration_s);
    }
}

#[cfg(test)]
mod tests;
