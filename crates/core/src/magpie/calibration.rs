//! Everything the MAGPIE driver needs to know about one gripper, from TOML, with the
//! MAGPIE's values built in. Other Dynamixel grippers are described the same way.

use serde::{Deserialize, Serialize};

use super::{ForceCurve, Linkage};
use crate::error::{check_range, InputError};

/// What the driver does to leave the gripper safe after a fault or Ctrl-C.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafeAction {
    /// Keep holding where the fingers are, at the force limit in effect.
    Hold,
    /// Open to the release aperture at the minimum force.
    Release,
    /// Turn both servos' torque off: the fingers go limp (the object may fall).
    TorqueOff,
}

/// Calibration of a two-servo gripper.
///
/// ```
/// use deligrasp_core::magpie::Calibration;
/// let cal = Calibration::from_toml("ids = [3, 4]\n[linkage]\ncrank_mm = 46.0\n").unwrap();
/// assert_eq!(cal.ids, [3, 4]);
/// assert_eq!(cal.linkage.crank_mm, 46.0);
/// assert_eq!(cal.baud, 1_000_000); // the rest keeps the MAGPIE defaults
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Calibration {
    /// Motor IDs of the left and right finger.
    pub ids: [u8; 2],
    /// Serial speed, baud.
    pub baud: u32,
    /// Model number every motor must report (12: AX-12A).
    pub model_number: u16,
    /// Aperture <-> servo position.
    pub linkage: Linkage,
    /// Force <-> load register, per finger.
    pub force_curve: ForceCurve,
    /// Allowed servo angles of each finger, degrees (low, high).
    pub finger_angle_limits_deg: [[f64; 2]; 2],
    /// Moving Speed register value for both motors (100: about 11 rpm, ~100 mm/s).
    pub moving_speed: u16,
    /// Compliance margin register, both directions.
    pub compliance_margin: u8,
    /// Compliance slope register, both directions.
    pub compliance_slope: u8,
    /// Return Delay Time to set at start-up, µs (0: answer at once).
    pub return_delay_us: u32,
    /// Overall deadline for one reply, ms.
    pub reply_timeout_ms: u64,
    /// Extra attempts after a missing or corrupt reply.
    pub retries: u32,
    /// Drop the echo of each request (half-duplex adapters without echo suppression).
    pub discard_echo: bool,
    /// What to do on a fault or Ctrl-C.
    pub on_fault: SafeAction,
    /// Where [`SafeAction::Release`] opens to, mm.
    pub release_aperture_mm: f64,
}

impl Default for Calibration {
    fn default() -> Self {
        Self {
            ids: [1, 2],
            baud: 1_000_000,
            model_number: crate::dynamixel::ax12::MODEL_NUMBER,
            linkage: Linkage::default(),
            force_curve: ForceCurve::default(),
            finger_angle_limits_deg: [[85.0, 176.0], [128.0, 218.0]],
            moving_speed: 100,
            compliance_margin: 1,
            compliance_slope: 32,
            return_delay_us: 0,
            reply_timeout_ms: 50,
            retries: 2,
            discard_echo: false,
            on_fault: SafeAction::Release,
            release_aperture_mm: 105.0,
        }
    }
}

impl Calibration {
    /// Parses TOML; every field is optional and unknown keys are rejected by name.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let cal: Self = toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())?;
        cal.validate().map_err(|e| e.to_string())?;
        Ok(cal)
    }

    /// Checks the values, naming the field at fault.
    pub fn validate(&self) -> Result<(), InputError> {
        for id in self.ids {
            check_range("ids", f64::from(id), 0.0, false, 253.0, "")?;
        }
        if self.ids[0] == self.ids[1] {
            return Err(InputError::new(
                "ids",
                f64::from(self.ids[0]),
                "two different motor IDs",
            ));
        }
        check_range("baud", f64::from(self.baud), 1200.0, false, 4.5e6, " baud")?;
        check_range(
            "moving_speed",
            f64::from(self.moving_speed),
            0.0,
            false,
            1023.0,
            "",
        )?;
        check_range(
            "compliance_slope",
            f64::from(self.compliance_slope),
            1.0,
            false,
            254.0,
            "",
        )?;
        check_range(
            "return_delay_us",
            f64::from(self.return_delay_us),
            0.0,
            false,
            508.0,
            " us",
        )?;
        check_range(
            "reply_timeout_ms",
            self.reply_timeout_ms as f64,
            1.0,
            false,
            10_000.0,
            " ms",
        )?;
        check_range("retries", f64::from(self.retries), 0.0, false, 100.0, "")?;
        check_range(
            "release_aperture_mm",
            self.release_aperture_mm,
            0.0,
            false,
            200.0,
            " mm",
        )?;
        for [lo, hi] in self.finger_angle_limits_deg {
            check_range("finger_angle_limits_deg", lo, 0.0, false, 300.0, " degrees")?;
            check_range("finger_angle_limits_deg", hi, lo, false, 300.0, " degrees")?;
        }
        self.linkage.validate()?;
        self.force_curve.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_magpie() {
        let cal = Calibration::from_toml("").unwrap();
        assert_eq!(cal, Calibration::default());
        assert_eq!(cal.ids, [1, 2]);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        assert!(Calibration::from_toml("idz = [1, 2]")
            .unwrap_err()
            .contains("idz"));
        assert!(Calibration::from_toml("ids = [1, 1]")
            .unwrap_err()
            .contains("ids"));
        assert!(Calibration::from_toml("retries = -1").is_err());
        let nan_zero = "[[linkage.fingers]]\nzero_deg = nan\nsign = -1.0\n\
                        [[linkage.fingers]]\nzero_deg = 155.0\nsign = 1.0\n";
        assert!(Calibration::from_toml(nan_zero)
            .unwrap_err()
            .contains("linkage.fingers.zero_deg"));
        assert!(
            Calibration::from_toml("[force_curve]\nhigh = [-1.9e-5, -0.038, -3.4]")
                .unwrap_err()
                .contains("force_curve.high")
        );
    }
}
