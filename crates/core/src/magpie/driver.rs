//! The real MAGPIE over a Dynamixel Protocol 1.0 bus: start-up checks, one SYNC_WRITE per
//! command, one block READ per motor per sample, servo faults as typed errors, and a safe
//! state on any fault or interruption.

use std::time::Duration;

use super::calibration::{Calibration, SafeAction};
use super::clock::{Clock, WallClock};
use super::registers::RegisterRanges;
use crate::dynamixel::ax12::{self, PresentState};
use crate::dynamixel::bus::{BusConfig, BusCounters, BusError};
use crate::dynamixel::protocol1::ErrorFlags;
use crate::dynamixel::transport::{ftdi_latency_timer_ms, open_serial};
use crate::dynamixel::{Bus, StatusReturnLevel, Transport};
use crate::gripper::{Gripper, GripperCommand, GripperError, GripperState};
use crate::limits::GripperLimits;

/// Bytes per motor in the goal SYNC_WRITE: goal position, moving speed, torque limit.
const GOAL_BLOCK_BYTES: u8 = 6;

/// A servo fault seen during the run, for logs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServoFault {
    /// Motor ID.
    pub id: u8,
    /// The instruction it answered.
    pub instruction: &'static str,
    /// The decoded error flags.
    pub flags: String,
    /// The raw error byte (Protocol 1.0 flags, or the 2.0 error byte).
    pub bits: u8,
}

/// The MAGPIE gripper driven over transport `T` (a serial port, or the virtual bus),
/// timed by clock `C`.
///
/// ```no_run
/// use deligrasp_core::magpie::{Calibration, Magpie};
/// use deligrasp_core::{Gripper, GripperCommand, GripperLimits};
/// let mut magpie = Magpie::open("/dev/ttyUSB0", Calibration::default(), GripperLimits::magpie())?;
/// for warning in magpie.warnings() {
///     eprintln!("warning: {warning}");
/// }
/// magpie.command(GripperCommand { aperture_mm: 60.0, force_limit_n: 2.0 })?;
/// println!("{:?}", magpie.read_state()?);
/// # Ok::<(), deligrasp_core::GripperError>(())
/// ```
pub struct Magpie<T: Transport, C: Clock = WallClock> {
    bus: Bus<T>,
    calibration: Calibration,
    limits: GripperLimits,
    ranges: RegisterRanges,
    clock: C,
    port: String,
    last_command: Option<GripperCommand>,
    last_state: Option<GripperState>,
    warnings: Vec<String>,
    faults: Vec<ServoFault>,
}

impl<T: Transport, C: Clock> std::fmt::Debug for Magpie<T, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Magpie")
            .field("port", &self.port)
            .field("ids", &self.calibration.ids)
            .field("counters", &self.bus.counters())
            .finish_non_exhaustive()
    }
}

impl Magpie<Box<dyn serialport::SerialPort>, WallClock> {
    /// Opens the serial port `path` and starts the gripper (see [`Magpie::connect`]).
    /// Warns when an FTDI adapter's latency timer is at its 16 ms default.
    pub fn open(
        path: &str,
        calibration: Calibration,
        limits: GripperLimits,
    ) -> Result<Self, GripperError> {
        let port = open_serial(path, calibration.baud).map_err(|e| GripperError::Connection {
            device: path.to_string(),
            detail: format!(
                "{e}; is the gripper plugged in and powered? (ls /dev/ttyUSB* /dev/ttyACM*)"
            ),
        })?;
        let mut magpie = Self::connect(port, calibration, limits, WallClock::new())?;
        magpie.port = path.to_string();
        if ftdi_latency_timer_ms(path) == Some(16) {
            magpie.warnings.push(format!(
                "{path}: the USB adapter's latency timer is 16 ms, which slows every read; \
                 set it to 1 ms: echo 1 | sudo tee /sys/bus/usb-serial/devices/{}/latency_timer",
                path.rsplit('/').next().unwrap_or(path)
            ));
        }
        Ok(magpie)
    }
}

impl<T: Transport, C: Clock> Magpie<T, C> {
    /// Starts the gripper on an open transport: pings both motors, checks their model
    /// number, sets Return Delay Time, writes both CW and CCW compliance registers and
    /// enables torque. `limits` may narrow the calibration's limits, not widen them;
    /// every register written stays within [`Calibration::register_ranges`] for them.
    pub fn connect(
        transport: T,
        calibration: Calibration,
        limits: GripperLimits,
        clock: C,
    ) -> Result<Self, GripperError> {
        calibration
            .validate()
            .map_err(|e| GripperError::InvalidCommand(format!("calibration: {e}")))?;
        let limits = limits
            .within(&calibration.limits, "the calibration's range")
            .map_err(|e| GripperError::InvalidCommand(format!("limits: {e}")))?;
        let ranges = calibration.register_ranges(&limits);
        let port = transport.name();
        let config = BusConfig {
            reply_timeout: Duration::from_millis(calibration.reply_timeout_ms),
            retries: calibration.retries,
            discard_echo: calibration.discard_echo,
            status_return_level: StatusReturnLevel::All,
        };
        let mut magpie = Self {
            bus: Bus::with_config(transport, config),
            calibration,
            limits,
            ranges,
            clock,
            port,
            last_command: None,
            last_state: None,
            warnings: Vec::new(),
            faults: Vec::new(),
        };
        magpie.start()?;
        Ok(magpie)
    }

    /// Checks and sets up both motors, and only then powers them: a second motor that
    /// fails its checks never leaves the first one holding. If powering fails part way,
    /// torque goes off on both again.
    fn start(&mut self) -> Result<(), GripperError> {
        let ids = self.calibration.ids;
        for id in ids {
            self.check_motor(id)?;
        }
        for id in ids {
            self.configure_motor(id)?;
        }
        let powered = ids
            .into_iter()
            .enumerate()
            .try_for_each(|(finger, id)| self.power_motor(finger, id));
        if powered.is_err() {
            // Best effort: the error that stopped the start is what the caller needs.
            let _ = self.torque_off(&ids);
        }
        powered
    }

    /// Pings `id` and checks its model number and status return level.
    fn check_motor(&mut self, id: u8) -> Result<(), GripperError> {
        let (baud, port) = (self.calibration.baud, self.port.clone());
        self.bus.ping(id).map_err(|e| match e {
            BusError::NoReply { .. } => GripperError::Timeout {
                device: format!("motor {id} on {port}"),
                detail: format!(
                    "no answer to PING at {baud} baud; check power, wiring, the baud rate and \
                     the motor IDs (a scan of {port} lists those that answer)"
                ),
            },
            other => self.error(other),
        })?;
        let model = self.bus.read_model_number(id).map_err(|e| self.error(e))?;
        if model != self.calibration.model_number {
            return Err(GripperError::WrongModel {
                device: format!("motor {id} on {port}"),
                found: model,
                expected: self.calibration.model_number,
            });
        }
        let level = self
            .bus
            .read_register(id, ax12::STATUS_RETURN_LEVEL)
            .map_err(|e| self.error(e))?;
        if let Some(level) = u8::try_from(level)
            .ok()
            .and_then(StatusReturnLevel::from_register_value)
        {
            self.bus.set_status_return_level(level);
        }
        Ok(())
    }

    /// Return Delay Time and both directions' compliance on `id` (torque still off).
    fn configure_motor(&mut self, id: u8) -> Result<(), GripperError> {
        let cal = &self.calibration;
        let delay = u16::from(ax12::register_from_return_delay_us(cal.return_delay_us));
        // Both rotation directions: the original driver set only CW.
        let compliance = [
            cal.compliance_margin,
            cal.compliance_margin,
            cal.compliance_slope,
            cal.compliance_slope,
        ];
        // EEPROM: write only when it differs, to spare its write cycles.
        let current = self
            .bus
            .read_register(id, ax12::RETURN_DELAY_TIME)
            .map_err(|e| self.error(e))?;
        if current != delay {
            self.bus
                .write_register(id, ax12::RETURN_DELAY_TIME, delay)
                .map_err(|e| self.error(e))?;
        }
        self.bus
            .write(id, ax12::CW_COMPLIANCE_MARGIN.address, &compliance)
            .map_err(|e| self.error(e))
    }

    /// Holds `id` still where it is at the default force, then enables its torque.
    fn power_motor(&mut self, finger: usize, id: u8) -> Result<(), GripperError> {
        self.hold_still(finger, id)?;
        self.bus
            .write_register(id, ax12::TORQUE_ENABLE, 1)
            .map_err(|e| self.error(e))
    }

    /// Before torque comes on: the goal where the finger is (within its angle limits)
    /// and the torque limit of the default force, not the power-on Max Torque (1023).
    fn hold_still(&mut self, finger: usize, id: u8) -> Result<(), GripperError> {
        let present = self
            .bus
            .read_register(id, ax12::PRESENT_POSITION)
            .map_err(|e| self.error(e))?;
        let goal = self.ranges.goal_ticks(finger, f64::from(present));
        let block = self.goal_block(goal, self.limits.default_force_n);
        self.bus
            .write(id, ax12::GOAL_POSITION.address, &block)
            .map_err(|e| self.error(e))
    }

    /// Goal position, moving speed and torque limit of one motor, as written: each
    /// within the register ranges.
    fn goal_block(&self, goal_ticks: u16, force_limit_n: f64) -> [u8; GOAL_BLOCK_BYTES as usize] {
        let ranges = &self.ranges;
        let torque = self
            .calibration
            .torque_limit_for_force_n(force_limit_n)
            .min(ranges.max_torque_limit_register);
        let speed = self
            .calibration
            .moving_speed
            .min(ranges.max_moving_speed_register);
        let ([g0, g1], [s0, s1], [t0, t1]) = (
            goal_ticks.to_le_bytes(),
            speed.to_le_bytes(),
            torque.to_le_bytes(),
        );
        [g0, g1, s0, s1, t0, t1]
    }

    /// The serial port's name (`/dev/ttyUSB0`), as opened.
    pub fn port(&self) -> &str {
        &self.port
    }

    /// Start-up warnings for the user (latency timer, ...).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Bus statistics: requests sent, retried, timed out, bad checksums.
    pub fn counters(&self) -> BusCounters {
        self.bus.counters()
    }

    /// Servo faults reported during the run.
    pub fn servo_faults(&self) -> &[ServoFault] {
        &self.faults
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// The limits in effect: the calibration's, narrowed by the caller's.
    pub fn limits(&self) -> &GripperLimits {
        &self.limits
    }

    /// Turns a bus error into a gripper error, recording servo faults.
    fn error(&mut self, e: BusError) -> GripperError {
        match e {
            BusError::NoReply {
                id,
                instruction,
                port,
                attempts,
                ..
            } => GripperError::Timeout {
                device: format!("motor {id} on {port}"),
                detail: format!("no valid reply to {instruction} after {attempts} attempt(s)"),
            },
            BusError::Servo {
                id,
                instruction,
                error,
            } => {
                let flags = error.to_string();
                let bits = match error {
                    crate::dynamixel::bus::ServoError::Protocol1(f) => f.bits(),
                    crate::dynamixel::bus::ServoError::Protocol2(e) => e.byte(),
                };
                self.faults.push(ServoFault {
                    id,
                    instruction,
                    flags: flags.clone(),
                    bits,
                });
                GripperError::Servo {
                    device: format!("motor {id} on {}", self.port),
                    detail: format!("{flags} (in reply to {instruction})"),
                }
            }
            BusError::Io { port, source } => GripperError::Connection {
                device: port,
                detail: source.to_string(),
            },
            other => GripperError::InvalidCommand(other.to_string()),
        }
    }

    /// Sends goal positions and torque limits for both motors in one SYNC_WRITE, each
    /// register kept within the hardware's ranges and the limits in effect, whatever
    /// the command (defence in depth: callers clamp too).
    fn send(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        self.send_except(command, &[])
    }

    /// [`Magpie::send`] to every motor but those in `skip`.
    fn send_except(&mut self, command: GripperCommand, skip: &[u8]) -> Result<(), GripperError> {
        let aperture_mm = self.limits.clamp_aperture_mm(command.aperture_mm);
        let force_limit_n = command.force_limit_n.clamp(0.0, self.limits.max_force_n);
        let ticks = self
            .calibration
            .linkage
            .ticks_for_aperture_mm(aperture_mm)
            .ok_or_else(|| {
                GripperError::InvalidCommand(format!(
                    "aperture {aperture_mm} mm is out of the linkage's reach"
                ))
            })?;
        let [left, right] = ticks;
        let goals = [
            self.ranges.goal_ticks(0, left),
            self.ranges.goal_ticks(1, right),
        ];
        let blocks = goals.map(|goal| self.goal_block(goal, force_limit_n));
        let entries: Vec<(u8, &[u8])> = self
            .calibration
            .ids
            .iter()
            .zip(&blocks)
            .filter(|(id, _)| !skip.contains(id))
            .map(|(&id, block)| (id, &block[..]))
            .collect();
        if !entries.is_empty() {
            self.bus
                .sync_write(ax12::GOAL_POSITION.address, GOAL_BLOCK_BYTES, &entries)
                .map_err(|e| self.error(e))?;
        }
        self.last_command = Some(GripperCommand {
            aperture_mm,
            force_limit_n,
        });
        Ok(())
    }

    /// Torque Enable 0 on `ids` in one SYNC_WRITE (no reply to wait for, so it reaches
    /// the servos even when their replies are being lost).
    fn torque_off(&mut self, ids: &[u8]) -> Result<(), GripperError> {
        if ids.is_empty() {
            return Ok(());
        }
        let entries: Vec<(u8, &[u8])> = ids.iter().map(|&id| (id, &[0u8][..])).collect();
        self.bus
            .sync_write(ax12::TORQUE_ENABLE.address, 1, &entries)
            .map_err(|e| self.error(e))
    }

    /// The motors that reported a hardware condition this session, in ID order.
    fn motors_with_conditions(&self) -> Vec<u8> {
        let conditions = ErrorFlags::INPUT_VOLTAGE
            .union(ErrorFlags::OVERHEATING)
            .union(ErrorFlags::OVERLOAD);
        let mut ids: Vec<u8> = self
            .faults
            .iter()
            .filter(|f| {
                !ErrorFlags::from_bits(f.bits)
                    .intersection(conditions)
                    .is_empty()
            })
            .map(|f| f.id)
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }

    fn read_finger(&mut self, id: u8) -> Result<PresentState, GripperError> {
        self.bus.read_present_state(id).map_err(|e| self.error(e))
    }
}

impl<T: Transport, C: Clock> Gripper for Magpie<T, C> {
    fn command(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        if !command.aperture_mm.is_finite() || !command.force_limit_n.is_finite() {
            return Err(GripperError::InvalidCommand(format!(
                "aperture {} mm, force limit {} N",
                command.aperture_mm, command.force_limit_n
            )));
        }
        self.send(command)
    }

    fn read_state(&mut self) -> Result<GripperState, GripperError> {
        let [id0, id1] = self.calibration.ids;
        let fingers = [self.read_finger(id0)?, self.read_finger(id1)?];
        let cal = &self.calibration;
        let ticks = fingers.map(|f| f64::from(f.position_ticks));
        let aperture_mm = cal.linkage.aperture_mm_for_ticks(ticks);
        let mut finger_force_n = [0.0; 2];
        for ((force, state), servo) in finger_force_n
            .iter_mut()
            .zip(&fingers)
            .zip(&cal.linkage.fingers)
        {
            // Load in the opening direction is the motor's own friction, not grip.
            if state.load.direction == servo.closing_direction() {
                *force = cal
                    .force_curve
                    .force_n_for_load(f64::from(state.load.magnitude));
            }
        }
        let state = GripperState {
            t_s: self.clock.now_s(),
            aperture_mm,
            finger_force_n,
            contact_force_n: finger_force_n[0] + finger_force_n[1],
            force_limit_n: self.last_command.map_or(0.0, |c| c.force_limit_n),
            moving: fingers.iter().any(|f| f.speed.magnitude > 0),
        };
        self.last_state = Some(state);
        Ok(state)
    }

    fn now_s(&self) -> f64 {
        self.clock.now_s()
    }

    fn wait(&mut self, duration_s: f64) {
        self.clock.sleep_s(duration_s);
    }

    fn name(&self) -> String {
        format!("magpie:{}", self.port)
    }

    /// Leaves the gripper as `on_fault` says. A motor that reported a hardware condition
    /// (overload, overheating, input voltage) is never powered again: its Alarm Shutdown
    /// may have set its Torque Limit to 0, and writing a non-zero one would give the
    /// torque back (ROBOTIS e-manual, Torque Limit); its torque goes off instead.
    fn make_safe(&mut self) -> Result<(), GripperError> {
        let faulted = self.motors_with_conditions();
        self.torque_off(&faulted)?;
        let command = match self.calibration.on_fault {
            SafeAction::Hold => {
                let Some(state) = self.last_state else {
                    return Ok(());
                };
                GripperCommand {
                    aperture_mm: state.aperture_mm,
                    force_limit_n: self
                        .last_command
                        .map_or(self.limits.min_force_n, |c| c.force_limit_n),
                }
            }
            SafeAction::Release => GripperCommand {
                aperture_mm: self.calibration.release_aperture_mm,
                force_limit_n: self.limits.min_force_n,
            },
            SafeAction::TorqueOff => return self.torque_off(&self.calibration.ids.clone()),
        };
        self.send_except(command, &faulted)
    }
}
