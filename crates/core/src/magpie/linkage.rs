//! Aperture <-> servo position through the MAGPIE's four-bar linkage.

use serde::{Deserialize, Serialize};

use crate::dynamixel::ax12::Direction;
use crate::error::{check_range, InputError};

use crate::dynamixel::ax12::TICKS_PER_DEGREE as TICKS_PER_DEG;

/// One finger's servo: its position at crank angle 0 and its rotation sense.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerServo {
    /// Servo angle at which the crank angle is zero, degrees.
    pub zero_deg: f64,
    /// +1 or -1: the fingers close in opposite rotation directions.
    pub sign: f64,
}

impl FingerServo {
    /// The rotation a finger's servo turns (and shows its load in) while closing: the
    /// left finger (sign -1) closes with rising ticks, counter-clockwise; the right the
    /// other way.
    pub fn closing_direction(&self) -> Direction {
        if self.sign < 0.0 {
            Direction::Ccw
        } else {
            Direction::Cw
        }
    }
}

/// Geometry of the parallel linkage of both fingers.
///
/// ```
/// use deligrasp_core::magpie::Linkage;
/// let linkage = Linkage::default();
/// let [left, right] = linkage.ticks_for_aperture_mm(50.0).unwrap();
/// assert!((left - 461.82).abs() < 0.01 && (right - 578.23).abs() < 0.01);
/// assert!((linkage.aperture_mm_for_ticks([left, right]) - 50.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Linkage {
    /// Crank length, mm.
    pub crank_mm: f64,
    /// Finger length, mm.
    pub finger_mm: f64,
    /// Servo axis x offset from the gripper centre, mm.
    pub servo_x_offset_mm: f64,
    /// Finger pad x offset from the crank tip, mm.
    pub finger_x_offset_mm: f64,
    /// Servo axis y offset, mm.
    pub servo_y_offset_mm: f64,
    /// Finger pad y offset, mm.
    pub finger_y_offset_mm: f64,
    /// Left finger (first motor) and right finger (second motor).
    #[serde(deserialize_with = "super::arrays::fingers")]
    pub fingers: [FingerServo; 2],
}

impl Default for Linkage {
    fn default() -> Self {
        Self {
            crank_mm: 45.0,
            finger_mm: 80.0,
            servo_x_offset_mm: 38.0,
            finger_x_offset_mm: -24.32,
            servo_y_offset_mm: -21.0,
            finger_y_offset_mm: 1.32,
            fingers: [
                FingerServo {
                    zero_deg: 150.0,
                    sign: -1.0,
                },
                FingerServo {
                    zero_deg: 155.0,
                    sign: 1.0,
                },
            ],
        }
    }
}

impl Linkage {
    /// Checks the geometry and the finger servos, naming the field at fault: lengths
    /// and offsets finite (the crank longer than zero), each finger's `zero_deg` on the
    /// servo's 0-300 degree dial and its `sign` exactly +1 or -1, the two signs opposite.
    ///
    /// ```
    /// use deligrasp_core::magpie::Linkage;
    /// let mut l = Linkage::default();
    /// assert!(l.validate().is_ok());
    /// l.fingers[1].sign = f64::NAN;
    /// assert_eq!(l.validate().unwrap_err().field, "linkage.fingers.sign");
    /// ```
    pub fn validate(&self) -> Result<(), InputError> {
        check_range("linkage.crank_mm", self.crank_mm, 0.0, true, 1000.0, " mm")?;
        for (field, value) in [
            ("linkage.finger_mm", self.finger_mm),
            ("linkage.servo_x_offset_mm", self.servo_x_offset_mm),
            ("linkage.finger_x_offset_mm", self.finger_x_offset_mm),
            ("linkage.servo_y_offset_mm", self.servo_y_offset_mm),
            ("linkage.finger_y_offset_mm", self.finger_y_offset_mm),
        ] {
            check_range(field, value, -1000.0, false, 1000.0, " mm")?;
        }
        for finger in &self.fingers {
            check_range(
                "linkage.fingers.zero_deg",
                finger.zero_deg,
                0.0,
                false,
                300.0,
                " degrees",
            )?;
            if finger.sign.abs() != 1.0 {
                return Err(InputError::new(
                    "linkage.fingers.sign",
                    finger.sign,
                    "+1 or -1",
                ));
            }
        }
        let [left, right] = self.fingers;
        if left.sign == right.sign {
            return Err(InputError::new(
                "linkage.fingers.sign",
                right.sign,
                "opposite signs (+1 and -1) for the two fingers: they close in opposite \
                 rotation directions",
            ));
        }
        Ok(())
    }

    /// Crank angle for one finger's half-aperture, degrees; `None` outside the linkage's reach.
    pub fn crank_deg_for_half_aperture_mm(&self, half_mm: f64) -> Option<f64> {
        let s = (half_mm - self.finger_x_offset_mm - self.servo_x_offset_mm) / self.crank_mm;
        (s.is_finite() && (-1.0..=1.0).contains(&s)).then(|| s.asin().to_degrees())
    }

    /// Half-aperture one finger gives at a crank angle, mm.
    pub fn half_aperture_mm_for_crank_deg(&self, theta_deg: f64) -> f64 {
        self.crank_mm * theta_deg.to_radians().sin()
            + self.servo_x_offset_mm
            + self.finger_x_offset_mm
    }

    /// Servo positions (fractional ticks, left and right) for a total aperture, mm;
    /// `None` when the linkage cannot reach it.
    pub fn ticks_for_aperture_mm(&self, aperture_mm: f64) -> Option<[f64; 2]> {
        let theta = self.crank_deg_for_half_aperture_mm(aperture_mm / 2.0)?;
        Some(
            self.fingers
                .map(|f| (f.zero_deg + f.sign * theta) * TICKS_PER_DEG),
        )
    }

    /// How far the aperture moves when both servos turn one tick (in their closing or
    /// opening sense) at an aperture, mm per tick; `None` when the linkage cannot reach
    /// it. A finger's crank moves its pad by `crank cos(theta)` per radian, so a tick
    /// moves the fingers least when they are wide open.
    ///
    /// ```
    /// use deligrasp_core::magpie::Linkage;
    /// let l = Linkage::default();
    /// // 32 ticks (the MAGPIE's compliance slope) at 75 mm: about 12.5 mm of aperture.
    /// let mm = 32.0 * l.aperture_mm_per_tick(75.0).unwrap();
    /// assert!((mm - 12.5).abs() < 0.1);
    /// ```
    pub fn aperture_mm_per_tick(&self, aperture_mm: f64) -> Option<f64> {
        let theta = self.crank_deg_for_half_aperture_mm(aperture_mm / 2.0)?;
        let per_finger =
            self.crank_mm * theta.to_radians().cos() * (1.0 / TICKS_PER_DEG).to_radians();
        Some(2.0 * per_finger)
    }

    /// The total apertures the crank reaches from -90 to +90 degrees, mm (lowest,
    /// highest); the MAGPIE's: about -63 to 117 mm.
    pub fn reach_mm(&self) -> [f64; 2] {
        let centre_mm = self.servo_x_offset_mm + self.finger_x_offset_mm;
        [-1.0, 1.0].map(|side| 2.0 * (centre_mm + side * self.crank_mm))
    }

    /// The most one tick moves the aperture anywhere in `lo_mm..=hi_mm`, mm per tick:
    /// the servo's resolution through the linkage. A tick moves it most where the crank
    /// is square to the fingers (angle 0), else at an end of the range; `None` when the
    /// linkage cannot reach the range.
    ///
    /// ```
    /// use deligrasp_core::magpie::Linkage;
    /// let worst = Linkage::default().worst_aperture_mm_per_tick([1.0, 105.0]).unwrap();
    /// assert!((worst - 0.4606).abs() < 1e-4);
    /// ```
    pub fn worst_aperture_mm_per_tick(&self, [lo_mm, hi_mm]: [f64; 2]) -> Option<f64> {
        let square_mm = 2.0 * (self.servo_x_offset_mm + self.finger_x_offset_mm);
        let mut worst_mm: f64 = 0.0;
        for aperture_mm in [lo_mm, hi_mm, square_mm.clamp(lo_mm, hi_mm)] {
            worst_mm = worst_mm.max(self.aperture_mm_per_tick(aperture_mm)?);
        }
        Some(worst_mm)
    }

    /// Total aperture for measured servo positions (left, right), mm.
    pub fn aperture_mm_for_ticks(&self, ticks: [f64; 2]) -> f64 {
        self.fingers
            .iter()
            .zip(ticks)
            .map(|(f, t)| {
                let theta = (t / TICKS_PER_DEG - f.zero_deg) * f.sign;
                self.half_aperture_mm_for_crank_deg(theta)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worked_values_from_the_calibration() {
        let l = Linkage::default();
        for (aperture, left, right, theta) in [
            (0.0, 571.85, 468.20, -17.70),
            (50.0, 461.82, 578.23, 14.57),
            (106.0, 303.83, 736.22, 60.90),
        ] {
            let [tl, tr] = l.ticks_for_aperture_mm(aperture).unwrap();
            assert!((tl - left).abs() < 0.01, "{aperture}: left {tl}");
            assert!((tr - right).abs() < 0.01, "{aperture}: right {tr}");
            let th = l.crank_deg_for_half_aperture_mm(aperture / 2.0).unwrap();
            assert!((th - theta).abs() < 0.01);
            assert!((l.aperture_mm_for_ticks([tl, tr]) - aperture).abs() < 1e-9);
        }
    }

    #[test]
    fn out_of_reach_is_none() {
        let l = Linkage::default();
        assert!(l.ticks_for_aperture_mm(200.0).is_none());
        assert!(l.ticks_for_aperture_mm(f64::NAN).is_none());
    }
}
