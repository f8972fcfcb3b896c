//! The register values the driver may write, from the calibration and the limits in
//! effect: whatever a caller asks for, the servos are sent nothing outside these.

use super::Calibration;
use crate::dynamixel::ax12;
use crate::limits::GripperLimits;

/// The ranges of the registers the MAGPIE driver writes, inclusive.
///
/// ```
/// use deligrasp_core::magpie::Calibration;
/// use deligrasp_core::GripperLimits;
/// let cal = Calibration::default();
/// let ranges = cal.register_ranges(&GripperLimits::magpie());
/// // 16 N in all is 8 N per finger: load 361 on the MAGPIE's force curve.
/// assert_eq!(ranges.max_torque_limit_register, 361);
/// // Finger 1 may turn 85-176 degrees: ticks 290-600.
/// assert_eq!(ranges.goal_position_ticks[0], [290, 600]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RegisterRanges {
    /// Goal Position of each finger's servo, ticks (lowest, highest): its angle limits.
    pub goal_position_ticks: [[u16; 2]; 2],
    /// Highest Torque Limit: the load the maximum force maps to (half per finger).
    pub max_torque_limit_register: u16,
    /// Highest Moving Speed (the register's 1023).
    pub max_moving_speed_register: u16,
}

impl RegisterRanges {
    /// A goal position for `finger` (0 or 1), rounded and kept within its range, ticks.
    pub fn goal_ticks(&self, finger: usize, ticks: f64) -> u16 {
        let [lo, hi] = self
            .goal_position_ticks
            .get(finger)
            .copied()
            .unwrap_or([0, 0]);
        // `as` saturates (NaN gives 0); max/min, unlike clamp, cannot panic on lo > hi.
        (ticks.round() as u16).max(lo).min(hi)
    }
}

impl Calibration {
    /// The register ranges the driver may write with `limits` in effect.
    pub fn register_ranges(&self, limits: &GripperLimits) -> RegisterRanges {
        let ticks_per_deg = ax12::TICKS_PER_DEGREE;
        // Inward rounding: a goal never lies past an angle limit.
        let goal_position_ticks = self.finger_angle_limits_deg.map(|[lo, hi]| {
            [
                (lo * ticks_per_deg).ceil() as u16,
                ((hi * ticks_per_deg).floor() as u16).min(ax12::POSITION_MAX_TICKS),
            ]
        });
        RegisterRanges {
            goal_position_ticks,
            max_torque_limit_register: self.torque_limit_for_force_n(limits.max_force_n),
            max_moving_speed_register: 1023,
        }
    }

    /// The Torque Limit register value for a total force of both fingers, N (half per
    /// finger, at least the force curve's smallest, at most the register's 1023).
    pub fn torque_limit_for_force_n(&self, force_n: f64) -> u16 {
        let curve = &self.force_curve;
        let finger_n = (force_n / 2.0).max(curve.min_finger_force_n);
        curve.load_for_force_n(finger_n).round().clamp(0.0, 1023.0) as u16
    }
}
