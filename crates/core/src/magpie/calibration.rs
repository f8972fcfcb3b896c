//! Everything the MAGPIE driver needs to know about one gripper, from TOML, with the
//! MAGPIE's values built in. Other Dynamixel grippers are described the same way.

use serde::{Deserialize, Serialize};

use super::{ForceCurve, Linkage};
use crate::error::{check_range, InputError};
use crate::limits::GripperLimits;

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

/// Calibration of a two-servo gripper: the model of the hardware, with its physical
/// limits (`[limits]`: the force and aperture range it can reach, the MAGPIE's 0.15-16 N
/// and 1-105 mm built in). Configuration may narrow these limits, never widen them; the
/// register ranges the driver may write follow from them ([`Calibration::register_ranges`]).
///
/// A calibration is checked as a whole when it is read ([`Calibration::validate`]):
/// two distinct motor IDs, fingers that close in opposite directions, a linkage that
/// reaches the whole aperture range within each finger's angle limits and resolves it
/// finely enough, and a force curve that reaches the maximum force.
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
    #[serde(deserialize_with = "super::arrays::ids")]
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
    #[serde(deserialize_with = "super::arrays::angle_limits")]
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
    /// Where [`SafeAction::Release`] opens to, mm (within the limits' apertures).
    pub release_aperture_mm: f64,
    /// What the hardware can do: force (both fingers, N) and aperture (mm) range.
    pub limits: GripperLimits,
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
            limits: GripperLimits::magpie(),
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

    /// Checks the calibration as a whole, naming the field at fault and its allowed
    /// range: each register value in range, two distinct motor IDs, the limits
    /// consistent, fingers that close in opposite directions, a force curve that
    /// reaches the maximum force, and a linkage that reaches and resolves every aperture
    /// in the limits within each finger's angle limits.
    ///
    /// ```
    /// use deligrasp_core::magpie::Calibration;
    /// let mut cal = Calibration::default();
    /// cal.linkage.crank_mm = 1000.0; // about 10 mm of aperture per servo tick
    /// assert_eq!(cal.validate().unwrap_err().field, "linkage.crank_mm");
    /// ```
    pub fn validate(&self) -> Result<(), InputError> {
        self.check_registers()?;
        self.limits.validate().map_err(|e| e.within("limits"))?;
        for [lo, hi] in self.finger_angle_limits_deg {
            check_range("finger_angle_limits_deg", lo, 0.0, false, 300.0, " degrees")?;
            check_range("finger_angle_limits_deg", hi, lo, true, 300.0, " degrees")?;
        }
        self.linkage.validate()?;
        self.force_curve.validate()?;
        // Two decimals, rounded down, so the bound quoted is one that is accepted.
        let most_n = (2.0 * self.force_curve.peak_force_n() * 100.0).floor() / 100.0;
        check_range(
            "limits.max_force_n",
            self.limits.max_force_n,
            self.limits.min_force_n,
            false,
            most_n,
            " N, the most the force curve gives with both fingers within the torque \
             register's 0-1023",
        )?;
        check_range(
            "release_aperture_mm",
            self.release_aperture_mm,
            self.limits.min_aperture_mm,
            false,
            self.limits.max_aperture_mm,
            " mm, the limits' apertures",
        )?;
        super::reach::check(self)
    }

    /// The register values on their own: IDs, baud, speed, compliance, timing.
    fn check_registers(&self) -> Result<(), InputError> {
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
        Ok(())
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

    /// The error of `text`, which must be refused.
    fn refused(text: &str) -> String {
        match Calibration::from_toml(text) {
            Ok(cal) => panic!("accepted {text:?}: {cal:?}"),
            Err(e) => e,
        }
    }

    #[test]
    fn exactly_two_distinct_ids() {
        for text in ["ids = [1, 2, 3]", "ids = [1]", "ids = [1, 1]"] {
            let err = refused(text);
            assert!(err.contains("ids"), "{text}: {err}");
        }
    }

    #[test]
    fn fixed_size_arrays_refuse_extra_values() {
        for (text, field) in [
            (
                "finger_angle_limits_deg = [[85.0, 176.0], [128.0, 218.0], [1.0, 2.0]]",
                "finger_angle_limits_deg",
            ),
            (
                "finger_angle_limits_deg = [[85.0, 176.0, 9.0], [128.0, 218.0]]",
                "finger_angle_limits_deg",
            ),
            (
                "[force_curve]\nlow = [-7e-7, 0.0025, 5.0]",
                "force_curve.low",
            ),
            (
                "[force_curve]\nhigh = [-1.889e-5, 0.038399, -3.4073, 1.0]",
                "force_curve.high",
            ),
        ] {
            let err = refused(text);
            assert!(err.contains(field), "{text}: {err}");
        }
    }

    #[test]
    fn the_fingers_close_in_opposite_directions() {
        let same = "[[linkage.fingers]]\nzero_deg = 150.0\nsign = 1.0\n\
                    [[linkage.fingers]]\nzero_deg = 155.0\nsign = 1.0\n";
        let err = refused(same);
        assert!(err.contains("linkage.fingers.sign"), "{err}");
        assert!(err.contains("opposite"), "{err}");
    }

    #[test]
    fn the_angle_limits_must_cover_the_aperture_range() {
        for text in [
            "finger_angle_limits_deg = [[150.0, 150.0], [155.0, 155.0]]",
            // Finger 1 closes only to about 58 mm.
            "finger_angle_limits_deg = [[85.0, 120.0], [128.0, 218.0]]",
        ] {
            let err = refused(text);
            assert!(err.contains("finger_angle_limits_deg"), "{text}: {err}");
            assert!(err.contains("degrees"), "{text}: {err}");
        }
    }

    #[test]
    fn a_long_crank_resolves_the_aperture_too_coarsely() {
        // 1000 mm: about 10 mm of aperture per servo tick, against the MAGPIE's 0.46.
        let err = refused("[linkage]\ncrank_mm = 1000.0");
        assert!(err.contains("linkage.crank_mm"), "{err}");
        assert!(err.contains("per servo tick"), "{err}");
    }

    #[test]
    fn a_linkage_that_cannot_reach_the_apertures_is_named() {
        for (text, field) in [
            ("[linkage]\ncrank_mm = 1e-9", "linkage.crank_mm"),
            (
                "[linkage]\nservo_x_offset_mm = 1000.0",
                "linkage.servo_x_offset_mm",
            ),
        ] {
            let err = refused(text);
            assert!(err.contains(field), "{text}: {err}");
            assert!(err.contains("1-105 mm"), "{text}: {err}");
        }
    }

    #[test]
    fn the_limits_table_declares_the_hardware() {
        let cal = Calibration::from_toml("[limits]\nmax_force_n = 10.0\n").unwrap();
        assert_eq!(cal.limits.max_force_n, 10.0);
        assert_eq!(Calibration::default().limits, GripperLimits::magpie());
        // The MAGPIE's force curve peaks at about 16.1 N per finger.
        let err = refused("[limits]\nmax_force_n = 40.0");
        assert!(err.contains("limits.max_force_n"), "{err}");
        assert!(err.contains("force curve"), "{err}");
        // Its linkage opens to about 117 mm and finger 1's angle limits to about 109.
        let err = refused("[limits]\nmax_aperture_mm = 150.0");
        assert!(err.contains("limits.max_aperture_mm"), "{err}");
        let err = refused("release_aperture_mm = 110.0");
        assert!(err.contains("release_aperture_mm"), "{err}");
    }
}
