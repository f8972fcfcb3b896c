//! AX-12A control table and unit conversions.
//!
//! Multi-byte registers are little endian. EEPROM entries persist and are
//! normally written once at set-up (they are locked while `LOCK` is 1); RAM
//! entries are the live control interface.
//!
//! ```
//! use deligrasp_dynamixel::ax12::{self, PresentState};
//! assert_eq!(ax12::GOAL_POSITION.address, 30);
//! assert_eq!(ax12::degrees_to_position_ticks(150.0), 512);
//! // Present position 512, speed 100 CW, load 300 CCW.
//! let state = PresentState::from_bytes(&[0x00, 0x02, 0x64, 0x04, 0x2C, 0x01]).unwrap();
//! assert_eq!(state.position_ticks, 512);
//! assert_eq!(state.speed.signed(), -100);
//! assert_eq!(state.load.magnitude, 300);
//! ```

use std::time::Duration;

use crate::bus::{Bus, BusError, Protocol1};
use crate::transport::Transport;

/// Model number the AX-12A reports at address 0.
pub const MODEL_NUMBER: u16 = 12;

pub use crate::control_table::{Access, Area, Register};

use Access::{Read as R, ReadWrite as RW};
use Area::{Eeprom as E, Ram as M};

/// Model number (2 bytes, reads 12).
pub const MODEL_NUMBER_REG: Register = Register::new(0, 2, "Model Number", E, R);
/// Firmware version.
pub const FIRMWARE_VERSION: Register = Register::new(2, 1, "Firmware Version", E, R);
/// Motor ID (0..253).
pub const ID: Register = Register::new(3, 1, "ID", E, RW);
/// Baud rate register; see [`baud_from_register`].
pub const BAUD_RATE: Register = Register::new(4, 1, "Baud Rate", E, RW);
/// Return delay time, units of 2 us (default 250 = 500 us).
pub const RETURN_DELAY_TIME: Register = Register::new(5, 1, "Return Delay Time", E, RW);
/// CW angle limit, position ticks.
pub const CW_ANGLE_LIMIT: Register = Register::new(6, 2, "CW Angle Limit", E, RW);
/// CCW angle limit, position ticks.
pub const CCW_ANGLE_LIMIT: Register = Register::new(8, 2, "CCW Angle Limit", E, RW);
/// Temperature limit, degrees Celsius.
pub const TEMPERATURE_LIMIT: Register = Register::new(11, 1, "Temperature Limit", E, RW);
/// Minimum voltage limit, 0.1 V.
pub const MIN_VOLTAGE_LIMIT: Register = Register::new(12, 1, "Min Voltage Limit", E, RW);
/// Maximum voltage limit, 0.1 V.
pub const MAX_VOLTAGE_LIMIT: Register = Register::new(13, 1, "Max Voltage Limit", E, RW);
/// Maximum torque, 0..1023 (fraction of stall torque).
pub const MAX_TORQUE: Register = Register::new(14, 2, "Max Torque", E, RW);
/// Status return level: 0 ping only, 1 ping and read, 2 all.
pub const STATUS_RETURN_LEVEL: Register = Register::new(16, 1, "Status Return Level", E, RW);
/// Error bits that light the LED.
pub const ALARM_LED: Register = Register::new(17, 1, "Alarm LED", E, RW);
/// Error bits that switch the torque off.
pub const SHUTDOWN: Register = Register::new(18, 1, "Shutdown", E, RW);
/// Torque enable (0/1).
pub const TORQUE_ENABLE: Register = Register::new(24, 1, "Torque Enable", M, RW);
/// LED (0/1).
pub const LED: Register = Register::new(25, 1, "LED", M, RW);
/// CW compliance margin, position ticks.
pub const CW_COMPLIANCE_MARGIN: Register = Register::new(26, 1, "CW Compliance Margin", M, RW);
/// CCW compliance margin, position ticks.
pub const CCW_COMPLIANCE_MARGIN: Register = Register::new(27, 1, "CCW Compliance Margin", M, RW);
/// CW compliance slope (power of two steps).
pub const CW_COMPLIANCE_SLOPE: Register = Register::new(28, 1, "CW Compliance Slope", M, RW);
/// CCW compliance slope (power of two steps).
pub const CCW_COMPLIANCE_SLOPE: Register = Register::new(29, 1, "CCW Compliance Slope", M, RW);

/// The compliance slope an AX-12A actually uses for a register value, ticks: the servo
/// works in seven steps and takes each step's power of two (0-3 act as 2, 4-7 as 4,
/// ..., 128-254 as 128).
///
/// ```
/// use deligrasp_dynamixel::ax12::compliance_slope_in_use;
/// assert_eq!(compliance_slope_in_use(32), 32);
/// assert_eq!(compliance_slope_in_use(25), 16);
/// assert_eq!(compliance_slope_in_use(0), 2);
/// assert_eq!(compliance_slope_in_use(255), 128);
/// ```
pub fn compliance_slope_in_use(value: u8) -> u8 {
    let v = value.max(2);
    // The highest power of two not above the value, capped at the seventh step.
    (1u8 << (7 - v.leading_zeros())).min(128)
}

/// Goal position, ticks 0..1023.
pub const GOAL_POSITION: Register = Register::new(30, 2, "Goal Position", M, RW);
/// Moving speed, 0..1023 at ~0.111 rpm per unit (0 = maximum, uncontrolled).
pub const MOVING_SPEED: Register = Register::new(32, 2, "Moving Speed", M, RW);
/// Torque limit, 0..1023.
pub const TORQUE_LIMIT: Register = Register::new(34, 2, "Torque Limit", M, RW);
/// Present position, ticks.
pub const PRESENT_POSITION: Register = Register::new(36, 2, "Present Position", M, R);
/// Present speed: bit 10 direction, low 10 bits magnitude.
pub const PRESENT_SPEED: Register = Register::new(38, 2, "Present Speed", M, R);
/// Present load: bit 10 direction, low 10 bits magnitude.
pub const PRESENT_LOAD: Register = Register::new(40, 2, "Present Load", M, R);
/// Present voltage, 0.1 V.
pub const PRESENT_VOLTAGE: Register = Register::new(42, 1, "Present Voltage", M, R);
/// Present temperature, degrees Celsius.
pub const PRESENT_TEMPERATURE: Register = Register::new(43, 1, "Present Temperature", M, R);
/// 1 while a REG_WRITE is pending.
pub const REGISTERED: Register = Register::new(44, 1, "Registered", M, R);
/// 1 while moving.
pub const MOVING: Register = Register::new(46, 1, "Moving", M, R);
/// EEPROM lock (once 1, stays until power cycle).
pub const LOCK: Register = Register::new(47, 1, "Lock", M, RW);
/// Punch (minimum current), 0x20..0x3FF.
pub const PUNCH: Register = Register::new(48, 2, "Punch", M, RW);

/// Every documented register, in address order.
pub const ALL_REGISTERS: &[Register] = &[
    MODEL_NUMBER_REG,
    FIRMWARE_VERSION,
    ID,
    BAUD_RATE,
    RETURN_DELAY_TIME,
    CW_ANGLE_LIMIT,
    CCW_ANGLE_LIMIT,
    TEMPERATURE_LIMIT,
    MIN_VOLTAGE_LIMIT,
    MAX_VOLTAGE_LIMIT,
    MAX_TORQUE,
    STATUS_RETURN_LEVEL,
    ALARM_LED,
    SHUTDOWN,
    TORQUE_ENABLE,
    LED,
    CW_COMPLIANCE_MARGIN,
    CCW_COMPLIANCE_MARGIN,
    CW_COMPLIANCE_SLOPE,
    CCW_COMPLIANCE_SLOPE,
    GOAL_POSITION,
    MOVING_SPEED,
    TORQUE_LIMIT,
    PRESENT_POSITION,
    PRESENT_SPEED,
    PRESENT_LOAD,
    PRESENT_VOLTAGE,
    PRESENT_TEMPERATURE,
    REGISTERED,
    MOVING,
    LOCK,
    PUNCH,
];

/// Looks up the register starting at `address`.
pub fn register_at(address: u8) -> Option<Register> {
    ALL_REGISTERS.iter().copied().find(|r| r.address == address)
}

/// Start of the contiguous present position / speed / load block.
pub const PRESENT_STATE_ADDRESS: u8 = 36;
/// Length of that block in bytes.
pub const PRESENT_STATE_LEN: u8 = 6;

/// Highest position value.
pub const POSITION_MAX_TICKS: u16 = 1023;
/// Angle covered by `0..=POSITION_MAX_TICKS`.
pub const POSITION_RANGE_DEGREES: f64 = 300.0;
/// Position ticks per degree: 1023 ticks over 300 degrees.
pub const TICKS_PER_DEGREE: f64 = POSITION_MAX_TICKS as f64 / POSITION_RANGE_DEGREES;
/// Moving/present speed resolution.
pub const SPEED_RPM_PER_UNIT: f64 = 0.111;
/// Mask of the 10-bit magnitude in speed and load values.
pub const MAGNITUDE_MASK: u16 = 0x03FF;
/// Direction bit in speed and load values (set = clockwise).
pub const DIRECTION_BIT: u16 = 0x0400;

/// Position ticks to degrees (0..1023 -> 0..300).
pub fn position_ticks_to_degrees(ticks: u16) -> f64 {
    f64::from(ticks) * POSITION_RANGE_DEGREES / f64::from(POSITION_MAX_TICKS)
}

/// Degrees to position ticks, rounded to nearest and clamped to 0..=1023
/// (NaN maps to 0).
pub fn degrees_to_position_ticks(degrees: f64) -> u16 {
    let ticks = (degrees * f64::from(POSITION_MAX_TICKS) / POSITION_RANGE_DEGREES).round();
    // `as` saturates and maps NaN to 0; the clamp keeps the 10-bit range.
    (ticks as u16).min(POSITION_MAX_TICKS)
}

/// Rotation direction of a speed or load value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Counter-clockwise (bit 10 clear).
    Ccw,
    /// Clockwise (bit 10 set).
    Cw,
}

/// A speed or load register value: 10-bit magnitude plus direction bit.
///
/// The original MAGPIE driver subtracts 1023 for the CW half, which is off by
/// one; the magnitude is simply the low 10 bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Directional {
    /// 0..=1023.
    pub magnitude: u16,
    /// Direction bit.
    pub direction: Direction,
}

impl Directional {
    /// Splits a raw register value (bits above 10 are ignored).
    pub fn from_raw(raw: u16) -> Self {
        Self {
            magnitude: raw & MAGNITUDE_MASK,
            direction: if raw & DIRECTION_BIT != 0 {
                Direction::Cw
            } else {
                Direction::Ccw
            },
        }
    }

    /// Raw register value (magnitude clamped to 10 bits).
    pub fn to_raw(self) -> u16 {
        let dir = match self.direction {
            Direction::Ccw => 0,
            Direction::Cw => DIRECTION_BIT,
        };
        self.magnitude.min(MAGNITUDE_MASK) | dir
    }

    /// Signed value: CCW positive, CW negative, range -1023..=1023.
    pub fn signed(self) -> i16 {
        // magnitude <= 1023 after masking, so it fits an i16.
        let m = self.magnitude.min(MAGNITUDE_MASK) as i16;
        match self.direction {
            Direction::Ccw => m,
            Direction::Cw => -m,
        }
    }

    /// Speed in rpm, signed like [`Directional::signed`].
    pub fn speed_rpm(self) -> f64 {
        f64::from(self.signed()) * SPEED_RPM_PER_UNIT
    }

    /// Load as a signed fraction of maximum torque, -1.0..=1.0.
    pub fn load_fraction(self) -> f64 {
        f64::from(self.signed()) / f64::from(MAGNITUDE_MASK)
    }
}

/// The AX-12A's own reads, on any Protocol 1.0 bus.
impl<T: Transport> Bus<T, Protocol1> {
    /// Reads the model number (address 0; [`MODEL_NUMBER`] for an AX-12A).
    pub fn read_model_number(&mut self, id: u8) -> Result<u16, BusError> {
        self.read_register(id, MODEL_NUMBER_REG)
    }

    /// Reads position, speed and load (addresses 36..41) in one READ.
    pub fn read_present_state(&mut self, id: u8) -> Result<PresentState, BusError> {
        let mut block = [0u8; PRESENT_STATE_LEN as usize];
        self.read(id, PRESENT_STATE_ADDRESS, &mut block)?;
        Ok(PresentState::from_block(block))
    }
}

/// Decoded present position / speed / load block (addresses 36..41).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PresentState {
    /// Present position, ticks 0..1023.
    pub position_ticks: u16,
    /// Present speed.
    pub speed: Directional,
    /// Present load.
    pub load: Directional,
}

impl PresentState {
    /// Decodes the 6-byte block read from [`PRESENT_STATE_ADDRESS`].
    pub fn from_block(block: [u8; PRESENT_STATE_LEN as usize]) -> Self {
        let [p0, p1, s0, s1, l0, l1] = block;
        Self {
            position_ticks: u16::from_le_bytes([p0, p1]),
            speed: Directional::from_raw(u16::from_le_bytes([s0, s1])),
            load: Directional::from_raw(u16::from_le_bytes([l0, l1])),
        }
    }

    /// Like [`PresentState::from_block`], for a slice; `None` unless it is 6 bytes long.
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        bytes.try_into().ok().map(Self::from_block)
    }

    /// Present position in degrees.
    pub fn position_degrees(&self) -> f64 {
        position_ticks_to_degrees(self.position_ticks)
    }
}

/// Baud rate (bit/s) for a baud register value: 2,000,000 / (value + 1).
pub fn baud_from_register(value: u8) -> u32 {
    2_000_000 / (u32::from(value) + 1)
}

/// Register value whose baud rate is within 3 % of `baud` (the AX tolerance), if any.
pub fn register_from_baud(baud: u32) -> Option<u8> {
    if baud == 0 {
        return None;
    }
    let value = (2_000_000.0 / f64::from(baud)).round() - 1.0;
    if !(0.0..=254.0).contains(&value) {
        return None;
    }
    let value = value as u8;
    let actual = f64::from(baud_from_register(value));
    ((actual - f64::from(baud)).abs() / f64::from(baud) <= 0.03).then_some(value)
}

/// Return delay for a register value (2 us per unit).
pub fn return_delay_from_register(value: u8) -> Duration {
    Duration::from_micros(u64::from(value) * 2)
}

/// Register value for a return delay in microseconds (rounded down to 2 us, max 254).
pub fn register_from_return_delay_us(delay_us: u32) -> u8 {
    u8::try_from(delay_us / 2).unwrap_or(u8::MAX).min(254)
}

/// Voltage in volts for a voltage register value (0.1 V per unit).
pub fn voltage_volts_from_register(value: u8) -> f64 {
    f64::from(value) / 10.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_sorted_and_consistent() {
        for pair in ALL_REGISTERS.windows(2) {
            assert!(pair[0].address + pair[0].len <= pair[1].address, "{pair:?}");
        }
        assert_eq!(register_at(30), Some(GOAL_POSITION));
        assert_eq!(register_at(31), None);
    }

    #[test]
    fn position_conversions() {
        assert_eq!(position_ticks_to_degrees(0), 0.0);
        assert_eq!(position_ticks_to_degrees(1023), 300.0);
        assert_eq!(degrees_to_position_ticks(300.0), 1023);
        assert_eq!(degrees_to_position_ticks(-5.0), 0);
        assert_eq!(degrees_to_position_ticks(400.0), 1023);
        assert_eq!(degrees_to_position_ticks(f64::NAN), 0);
        for t in 0..=1023 {
            assert_eq!(degrees_to_position_ticks(position_ticks_to_degrees(t)), t);
        }
    }

    #[test]
    fn directional_uses_low_ten_bits() {
        let cw = Directional::from_raw(1024 + 100);
        assert_eq!(cw.magnitude, 100);
        assert_eq!(cw.direction, Direction::Cw);
        assert_eq!(cw.signed(), -100);
        // The original driver's `raw - 1023` would give 101 here.
        assert_eq!(Directional::from_raw(2047).magnitude, 1023);
        assert_eq!(Directional::from_raw(1024).signed(), 0);
        assert_eq!(Directional::from_raw(1023).signed(), 1023);
        for raw in 0..2048u16 {
            assert_eq!(Directional::from_raw(raw).to_raw(), raw);
        }
    }

    #[test]
    fn baud_and_delay() {
        assert_eq!(baud_from_register(1), 1_000_000);
        assert_eq!(baud_from_register(0), 2_000_000);
        assert_eq!(baud_from_register(207), 9615);
        assert_eq!(register_from_baud(1_000_000), Some(1));
        assert_eq!(register_from_baud(57_600), Some(34));
        assert_eq!(register_from_baud(115_200), Some(16));
        assert_eq!(register_from_baud(9_600), Some(207));
        assert_eq!(register_from_baud(0), None);
        assert_eq!(register_from_baud(5_000), None);
        assert_eq!(return_delay_from_register(250), Duration::from_micros(500));
        assert_eq!(register_from_return_delay_us(0), 0);
        assert_eq!(register_from_return_delay_us(500), 250);
        assert_eq!(register_from_return_delay_us(10_000), 254);
        assert_eq!(voltage_volts_from_register(120), 12.0);
    }

    #[test]
    fn register_encode_decode() {
        assert_eq!(GOAL_POSITION.encode(512), Some(([0x00, 0x02], 2)));
        assert_eq!(TORQUE_ENABLE.encode(1), Some(([1, 0], 1)));
        assert_eq!(TORQUE_ENABLE.encode(256), None);
        assert_eq!(GOAL_POSITION.decode(&[0x00, 0x02]), Some(512));
        assert_eq!(GOAL_POSITION.decode(&[0x00]), None);
    }
}
