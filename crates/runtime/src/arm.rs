//! The arm a grasp lifts with: which one (`ur:HOST`), its `[arm]` limits, and the
//! Universal Robots driver behind core's [`Arm`] seam.

use std::net::IpAddr;
use std::time::Duration;

use deligrasp_core::arm::{Arm, ArmMove, ArmState};
use deligrasp_core::{GripperError, InputError, LiftProfile};
use deligrasp_ur::arm::{ArmLimits, LinearMove, UrArm, UrArmConfig};
use serde::{Deserialize, Serialize};

/// Which arm carries the gripper.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmTarget {
    /// A Universal Robots arm (CB3 or e-Series) at this address: RTDE on 30004, the lift
    /// program sent to 30002 (`deligrasp sim-arm` serves both on loopback).
    Ur(IpAddr),
    /// A simulated arm: the simulated gripper's own (its default), or, for a real
    /// gripper, one that moves nothing, so the whole pick runs on the bench.
    Sim,
}

impl std::str::FromStr for ArmTarget {
    type Err = String;

    /// `ur:HOST`, HOST an IP address, or `sim`.
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "sim" {
            return Ok(Self::Sim);
        }
        match s.split_once(':') {
            Some(("ur", host)) => host.parse().map(Self::Ur).map_err(|_| {
                format!("{host:?} is not an IP address (expected ur:HOST, e.g. ur:192.168.1.10)")
            }),
            _ => Err(format!(
                "{s:?}: expected ur:HOST (e.g. ur:192.168.1.10) or sim"
            )),
        }
    }
}

impl std::fmt::Display for ArmTarget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Ur(host) => write!(f, "ur:{host}"),
            Self::Sim => f.write_str("sim"),
        }
    }
}

/// `[arm]`: how fast and far a lift may move the arm; each at most what the lift program
/// does ([`ArmLimits::LIFT_PROGRAM`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmConfig {
    /// Fastest tool speed, mm/s.
    pub max_speed_mm_per_s: f64,
    /// Largest acceleration, m/s².
    pub max_accel_m_per_s2: f64,
    /// Highest lift, mm.
    pub max_lift_mm: f64,
}

impl Default for ArmConfig {
    fn default() -> Self {
        let d = ArmLimits::default();
        Self {
            max_speed_mm_per_s: d.max_speed_mm_per_s,
            max_accel_m_per_s2: d.max_accel_m_per_s2,
            max_lift_mm: d.max_travel_mm,
        }
    }
}

impl ArmConfig {
    /// Checks each limit against the lift program's.
    pub fn validate(&self) -> Result<(), InputError> {
        let widest = ArmLimits::LIFT_PROGRAM;
        let checks = [
            (
                "arm.max_speed_mm_per_s",
                self.max_speed_mm_per_s,
                widest.max_speed_mm_per_s,
                " mm/s",
            ),
            (
                "arm.max_accel_m_per_s2",
                self.max_accel_m_per_s2,
                widest.max_accel_m_per_s2,
                " m/s²",
            ),
            (
                "arm.max_lift_mm",
                self.max_lift_mm,
                widest.max_travel_mm,
                " mm",
            ),
        ];
        within(checks, "")
    }

    /// Checks that `lift` (the controller's) stays within these limits, naming the
    /// lift's field: on an arm, nothing moves past them.
    pub fn check_lift(&self, lift: &LiftProfile) -> Result<(), InputError> {
        let checks = [
            (
                "controller.lift.speed_mm_per_s",
                lift.speed_mm_per_s,
                self.max_speed_mm_per_s,
                " mm/s",
            ),
            (
                "controller.lift.accel_m_per_s2",
                lift.accel_m_per_s2,
                self.max_accel_m_per_s2,
                " m/s²",
            ),
            (
                "controller.lift.height_mm",
                lift.height_mm,
                self.max_lift_mm,
                " mm",
            ),
        ];
        within(checks, ", the arm's limit in [arm]")
    }

    fn limits(&self) -> ArmLimits {
        ArmLimits {
            max_speed_mm_per_s: self.max_speed_mm_per_s,
            max_accel_m_per_s2: self.max_accel_m_per_s2,
            max_travel_mm: self.max_lift_mm,
        }
    }
}

/// The first of `checks` (field, value, max, unit) not a number in (0, max], named with
/// its range and `why`.
fn within(checks: [(&'static str, f64, f64, &str); 3], why: &str) -> Result<(), InputError> {
    for (field, value, max, unit) in checks {
        if !(value.is_finite() && value > 0.0 && value <= max) {
            let expected = format!("a number in (0, {max}]{unit}{why}");
            return Err(InputError::new(field, value, expected));
        }
    }
    Ok(())
}

/// Connects to the arm `target` names, within `config`'s limits (a simulated arm needs
/// no connecting).
///
/// # Errors
/// As [`UrLift::connect`].
pub fn connect(target: ArmTarget, config: &ArmConfig) -> Result<Box<dyn Arm + Send>, GripperError> {
    Ok(match target {
        ArmTarget::Ur(host) => Box::new(UrLift::connect(host, config)?),
        ArmTarget::Sim => Box::new(deligrasp_core::sim::SimArm::on_wall_clock()),
    })
}

/// A Universal Robots arm behind core's [`Arm`].
pub struct UrLift {
    arm: UrArm,
    name: String,
}

impl UrLift {
    /// Connects to the arm `target` names, within `config`'s limits: uploads the lift
    /// program and waits until it runs.
    ///
    /// # Errors
    /// The arm cannot be reached or is not ready (a protective stop, no program running),
    /// as [`GripperError::Arm`] naming it.
    pub fn connect(host: IpAddr, config: &ArmConfig) -> Result<Self, GripperError> {
        let name = ArmTarget::Ur(host).to_string();
        let ur = UrArmConfig {
            limits: config.limits(),
            ..UrArmConfig::default()
        };
        let arm = UrArm::connect(host, ur).map_err(|e| GripperError::Arm {
            device: name.clone(),
            detail: e.to_string(),
        })?;
        Ok(Self { arm, name })
    }

    fn err(&self, e: impl std::fmt::Display) -> GripperError {
        GripperError::Arm {
            device: self.name.clone(),
            detail: e.to_string(),
        }
    }
}

impl Arm for UrLift {
    fn start_move(&mut self, m: &ArmMove) -> Result<(), GripperError> {
        let m = LinearMove {
            delta_mm: m.delta_mm,
            speed_mm_per_s: m.speed_mm_per_s,
            accel_m_per_s2: m.accel_m_per_s2,
        };
        self.arm.move_by(m).map_err(|e| self.err(e))
    }

    fn state(&mut self) -> Result<ArmState, GripperError> {
        let s = self.arm.status().map_err(|e| self.err(e))?;
        Ok(ArmState {
            position_mm: [s.pose[0] * 1000.0, s.pose[1] * 1000.0, s.pose[2] * 1000.0],
            moving: s.moving,
        })
    }

    fn stop(&mut self) -> Result<(), GripperError> {
        self.arm.stop();
        // Stopping is done when the arm is at rest (or has faulted, which stopped it).
        match self.arm.wait_still(Duration::from_secs(2)) {
            Ok(_) | Err(deligrasp_ur::arm::ArmError::Fault { .. }) => Ok(()),
            Err(e) => Err(self.err(e)),
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_and_limits_name_what_is_wrong() {
        assert_eq!(
            "ur:127.0.0.1".parse::<ArmTarget>(),
            Ok(ArmTarget::Ur([127, 0, 0, 1].into()))
        );
        assert_eq!("sim".parse::<ArmTarget>(), Ok(ArmTarget::Sim));
        assert_eq!(ArmTarget::Sim.to_string(), "sim");
        assert!("ur:robot.local"
            .parse::<ArmTarget>()
            .unwrap_err()
            .contains("not an IP address"));
        assert!("franka:1.2.3.4"
            .parse::<ArmTarget>()
            .unwrap_err()
            .contains("expected ur:HOST"));
        let wide = ArmConfig {
            max_speed_mm_per_s: 1000.0,
            ..ArmConfig::default()
        };
        assert_eq!(wide.validate().unwrap_err().field, "arm.max_speed_mm_per_s");
        let config = ArmConfig::default();
        config.validate().unwrap();
        config.check_lift(&LiftProfile::default()).unwrap();
        let high = LiftProfile {
            height_mm: 150.0,
            ..LiftProfile::default()
        };
        assert_eq!(
            config.check_lift(&high).unwrap_err().field,
            "controller.lift.height_mm"
        );
    }
}
