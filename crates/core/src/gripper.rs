//! The seam between control and hardware: [`Gripper`].
//!
//! A controller written against this trait runs unchanged on the simulated MAGPIE, on
//! the real one over a serial bus, and on anything else that can set an aperture and a
//! force limit and report a contact force.

use serde::{Deserialize, Serialize};

/// One command: where the fingers should go and how hard they may push getting there.
///
/// Both travel together because on the MAGPIE they are one bus write for both motors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripperCommand {
    /// Goal distance between the fingers, mm.
    pub aperture_mm: f64,
    /// Total force limit of both fingers together, N (each finger gets half).
    pub force_limit_n: f64,
}

/// What the gripper senses at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripperState {
    /// Time on the gripper's clock, s since it was created.
    pub t_s: f64,
    /// Measured distance between the fingers, mm.
    pub aperture_mm: f64,
    /// Contact force each finger senses (left, right), N.
    pub finger_force_n: [f64; 2],
    /// Total contact force, the sum of both fingers, N.
    pub contact_force_n: f64,
    /// Force limit in effect, N.
    pub force_limit_n: f64,
    /// Whether the fingers are still moving.
    pub moving: bool,
}

/// How the arm lifts the grasped object: accelerate, travel, stop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LiftProfile {
    /// Upward acceleration (and deceleration) of the arm, m/s².
    pub accel_m_per_s2: f64,
    /// Cruise speed, mm/s.
    pub speed_mm_per_s: f64,
    /// Total lift height, mm.
    pub height_mm: f64,
}

impl Default for LiftProfile {
    fn default() -> Self {
        Self {
            accel_m_per_s2: 1.0,
            speed_mm_per_s: 100.0,
            height_mm: 50.0,
        }
    }
}

impl LiftProfile {
    /// Time from the start of the lift until the arm is at rest again, s.
    pub fn duration_s(&self) -> f64 {
        let v = self.speed_mm_per_s / 1000.0;
        let h = self.height_mm / 1000.0;
        if self.accel_m_per_s2 <= 0.0 || v <= 0.0 || h <= 0.0 {
            return 0.0;
        }
        let ramp_s = v / self.accel_m_per_s2;
        let ramp_m = v * ramp_s; // accelerate + decelerate together
        if ramp_m >= h {
            2.0 * (h / self.accel_m_per_s2).sqrt()
        } else {
            2.0 * ramp_s + (h - ramp_m) / v
        }
    }

    /// How far the arm has moved `t_s` seconds into the lift, mm: the height once it is
    /// at rest.
    ///
    /// ```
    /// use deligrasp_core::LiftProfile;
    /// let lift = LiftProfile::default(); // 50 mm at 100 mm/s, 1 m/s²: 0.6 s
    /// assert_eq!(lift.travelled_mm_at(0.0), 0.0);
    /// assert!((lift.travelled_mm_at(0.1) - 5.0).abs() < 1e-9); // half a ramp: a t² / 2
    /// assert!((lift.travelled_mm_at(0.3) - 25.0).abs() < 1e-9);
    /// assert_eq!(lift.travelled_mm_at(9.0), 50.0);
    /// ```
    pub fn travelled_mm_at(&self, t_s: f64) -> f64 {
        let total_s = self.duration_s();
        if total_s <= 0.0 || t_s >= total_s {
            return if total_s > 0.0 { self.height_mm } else { 0.0 };
        }
        let t_s = t_s.max(0.0);
        let a = self.accel_m_per_s2;
        let ramp_s = (self.speed_mm_per_s / 1000.0 / a).min(total_s / 2.0);
        let ramp_m = |t: f64| 0.5 * a * t * t;
        let m = if t_s < ramp_s {
            ramp_m(t_s)
        } else if t_s < total_s - ramp_s {
            ramp_m(ramp_s) + a * ramp_s * (t_s - ramp_s)
        } else {
            self.height_mm / 1000.0 - ramp_m(total_s - t_s)
        };
        m * 1000.0
    }

    /// The arm's upward acceleration `t_s` seconds into the lift, m/s².
    pub fn accel_at(&self, t_s: f64) -> f64 {
        let total_s = self.duration_s();
        if t_s < 0.0 || t_s >= total_s {
            return 0.0;
        }
        let v = self.speed_mm_per_s / 1000.0;
        let ramp_s = (v / self.accel_m_per_s2).min(total_s / 2.0);
        if t_s < ramp_s {
            self.accel_m_per_s2
        } else if t_s >= total_s - ramp_s {
            -self.accel_m_per_s2
        } else {
            0.0
        }
    }
}

/// What only a simulator knows: whether the object was really damaged or dropped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct GroundTruth {
    /// The contact force passed the object's damage threshold at some point.
    pub damaged: bool,
    /// The damage first happened after the lift began, in the hold, rather than while
    /// closing. (Logs written before this field read as `false`.)
    #[serde(default)]
    pub damaged_in_hold: bool,
    /// The object has left the fingers.
    pub dropped: bool,
    /// How far the object slid down through the fingers in total, mm.
    pub slip_mm: f64,
    /// Largest contact force the object felt, N.
    pub peak_contact_force_n: f64,
}

/// A fault the gripper reported; the caller must leave the gripper safe.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GripperError {
    /// The gripper did not answer in time.
    #[error("{device}: no reply ({detail})")]
    Timeout {
        /// Which device (motor or port).
        device: String,
        /// What was being attempted.
        detail: String,
    },
    /// A servo reported an error condition (overload, overheating, voltage, ...).
    #[error("{device}: servo fault: {detail}")]
    Servo {
        /// Which motor.
        device: String,
        /// The decoded error flags.
        detail: String,
    },
    /// The connection to the gripper was lost or could not be opened.
    #[error("{device}: connection failed: {detail}")]
    Connection {
        /// Which port.
        device: String,
        /// The operating system's message.
        detail: String,
    },
    /// A device answered, but is not the model the calibration expects.
    #[error("{device}: model number {found} found, expected {expected}; check the motor IDs in the calibration")]
    WrongModel {
        /// Which motor.
        device: String,
        /// The model number it reported.
        found: u16,
        /// The model number expected.
        expected: u16,
    },
    /// The user interrupted the grasp (Ctrl-C, or a SIGTERM or SIGHUP).
    #[error("interrupted")]
    Interrupted,
    /// Something outside the control loop stopped the grasp (the run log could no longer
    /// be written, ...); the text says what.
    #[error("stopped: {0}")]
    Stopped(String),
    /// The gripper refused a command it cannot execute.
    #[error("invalid command: {0}")]
    InvalidCommand(String),
    /// The arm carrying the gripper faulted (a protective stop, a lost connection) or
    /// could not be moved.
    #[error("arm {device}: {detail}")]
    Arm {
        /// Which arm.
        device: String,
        /// What happened.
        detail: String,
    },
}

/// A two-finger gripper with a position goal and a force limit.
///
/// Implementations own their clock: [`Gripper::now_s`] advances with real time on
/// hardware and with simulated (bus-timed) time in simulation, so controllers measure
/// durations the same way on both.
pub trait Gripper {
    /// Sends a goal aperture and force limit (one bus transaction on the MAGPIE).
    fn command(&mut self, command: GripperCommand) -> Result<(), GripperError>;

    /// Reads the current state.
    fn read_state(&mut self) -> Result<GripperState, GripperError>;

    /// Seconds since the gripper was created, on its own clock.
    fn now_s(&self) -> f64;

    /// Waits `duration_s` without talking to the gripper.
    fn wait(&mut self, duration_s: f64);

    /// Asks the arm carrying the gripper to lift. A gripper without an arm holds in place
    /// and returns `Ok(false)`.
    fn begin_lift(&mut self, _profile: &LiftProfile) -> Result<bool, GripperError> {
        Ok(false)
    }

    /// After a lift and hold: sets the object down again where it was picked up. `Ok(true)`
    /// when it did, so the fingers may open; a gripper whose lift cannot come down again
    /// (no arm, the simulator) returns `Ok(false)` and keeps holding.
    fn set_down(&mut self) -> Result<bool, GripperError> {
        Ok(false)
    }

    /// The simulator's knowledge of the object; `None` on real hardware.
    fn ground_truth(&self) -> Option<GroundTruth> {
        None
    }

    /// What the arm carrying the gripper reported since the last call, oldest first;
    /// none without an arm.
    fn take_arm_samples(&mut self) -> Vec<crate::arm::ArmSample> {
        Vec::new()
    }

    /// A short name for messages and logs (`sim`, `magpie:/dev/ttyUSB0`).
    fn name(&self) -> String;

    /// Leaves the gripper safe after a fault or an interruption (what "safe" means is
    /// the backend's configuration: hold or release). Best effort; called on error paths.
    fn make_safe(&mut self) -> Result<(), GripperError> {
        Ok(())
    }
}

impl<G: Gripper + ?Sized> Gripper for &mut G {
    fn command(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        (**self).command(command)
    }
    fn read_state(&mut self) -> Result<GripperState, GripperError> {
        (**self).read_state()
    }
    fn now_s(&self) -> f64 {
        (**self).now_s()
    }
    fn wait(&mut self, duration_s: f64) {
        (**self).wait(duration_s)
    }
    fn begin_lift(&mut self, profile: &LiftProfile) -> Result<bool, GripperError> {
        (**self).begin_lift(profile)
    }
    fn set_down(&mut self) -> Result<bool, GripperError> {
        (**self).set_down()
    }
    fn ground_truth(&self) -> Option<GroundTruth> {
        (**self).ground_truth()
    }
    fn take_arm_samples(&mut self) -> Vec<crate::arm::ArmSample> {
        (**self).take_arm_samples()
    }
    fn name(&self) -> String {
        (**self).name()
    }
    fn make_safe(&mut self) -> Result<(), GripperError> {
        (**self).make_safe()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lift_profile_timing() {
        let lift = LiftProfile {
            accel_m_per_s2: 1.0,
            speed_mm_per_s: 100.0,
            height_mm: 50.0,
        };
        // 0.1 s up to speed (5 mm), 0.1 s down (5 mm), 40 mm at 100 mm/s = 0.4 s.
        assert!((lift.duration_s() - 0.6).abs() < 1e-12);
        assert_eq!(lift.accel_at(0.05), 1.0);
        assert_eq!(lift.accel_at(0.3), 0.0);
        assert_eq!(lift.accel_at(0.55), -1.0);
        assert_eq!(lift.accel_at(0.7), 0.0);
    }

    #[test]
    fn short_lift_is_triangular() {
        let lift = LiftProfile {
            accel_m_per_s2: 1.0,
            speed_mm_per_s: 1000.0,
            height_mm: 10.0,
        };
        assert!((lift.duration_s() - 2.0 * 0.01f64.sqrt()).abs() < 1e-12);
        assert_eq!(lift.accel_at(0.05), 1.0);
        assert_eq!(lift.accel_at(0.15), -1.0);
    }
}
