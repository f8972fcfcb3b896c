//! The range each estimate may take: one definition per field, against which every way a
//! value comes in is checked (a command-line flag, a Python argument, an LLM's answer, a
//! cached or logged plan), so all of them accept and refuse alike. Every field has a
//! lower bound as well as an upper one: a number no real object or servo has (a mass of
//! 5e-324 g, a closing step below one servo tick) is refused, not planned with.
//!
//! ```
//! use deligrasp_core::bounds;
//! assert!(bounds::MASS_G.check("mass_g", 5.0).is_ok());
//! let e = bounds::width_mm(1.0, 105.0).check("width_mm", f64::NAN).unwrap_err();
//! assert_eq!(e.to_string(), "invalid width_mm: NaN (expected a number in [1, 105] mm)");
//! ```

use std::fmt;

use crate::magpie::Linkage;
use crate::printable::number;
use crate::InputError;

/// Smallest mass a plan may claim, g (1 mg: a down feather weighs a few; anything less
/// is a slipped unit or a number the model did not mean).
pub const MIN_MASS_G: f64 = 0.001;
/// Largest mass a plan may claim, g (100 kg: far beyond any gripper, still physical).
pub const MAX_MASS_G: f64 = 100_000.0;
/// Smallest friction coefficient accepted: lubricated ice or PTFE on PTFE are about
/// 0.02-0.05.
pub const MIN_FRICTION_COEFFICIENT: f64 = 0.01;
/// Largest friction coefficient accepted: rubber on rubber is about 1-2.
pub const MAX_FRICTION_COEFFICIENT: f64 = 2.0;
/// Smallest force a plan may state, N (1 mN: a hundredth of the MAGPIE's least force,
/// 0.15 N, to which smaller stated forces are raised and the clamp reported; below this
/// the number is a slipped unit).
pub const MIN_FORCE_N: f64 = 0.001;
/// Largest force a plan may state, N (a tonne-force; the gripper's own maximum is a
/// clamp, reported, not a refusal).
pub const MAX_FORCE_N: f64 = 1e4;
/// Largest force step a plan may state, N.
pub const MAX_FORCE_STEP_N: f64 = 1e3;
/// Smallest spring constant accepted, N/m (softer than any object the fingers could
/// feel: 1 mm of squeeze would push back with 1 mN).
pub const MIN_SPRING_CONSTANT_N_PER_M: f64 = 1.0;
/// Largest spring constant accepted, N/m.
pub const MAX_SPRING_CONSTANT_N_PER_M: f64 = 1e6;

/// An interval of finite numbers, each end open or closed, with the unit it is in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// The lowest value.
    pub low: f64,
    /// Whether `low` itself is excluded.
    pub low_open: bool,
    /// The highest value.
    pub high: f64,
    /// Whether `high` itself is excluded.
    pub high_open: bool,
    /// The unit, for messages (`"g"`, `"mm"`; empty for a pure number).
    pub unit: &'static str,
}

impl Bounds {
    /// Whether `value` is finite and inside.
    pub fn contains(&self, value: f64) -> bool {
        let above = if self.low_open {
            value > self.low
        } else {
            value >= self.low
        };
        let below = if self.high_open {
            value < self.high
        } else {
            value <= self.high
        };
        value.is_finite() && above && below
    }

    /// `value` if it is inside, else an error naming `field`, the value and the range.
    pub fn check(&self, field: &'static str, value: f64) -> Result<f64, InputError> {
        if self.contains(value) {
            Ok(value)
        } else {
            Err(InputError::new(field, value, self.to_string()))
        }
    }

    /// The interval in the usual notation: `(0, 100000]`.
    pub fn interval(&self) -> String {
        format!(
            "{}{}, {}{}",
            if self.low_open { '(' } else { '[' },
            number(self.low),
            number(self.high),
            if self.high_open { ')' } else { ']' }
        )
    }
}

/// `a number in (0, 100000] g`.
impl fmt::Display for Bounds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a number in {}", self.interval())?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// Mass, g: [1 mg, 100 kg].
pub const MASS_G: Bounds = Bounds {
    low: MIN_MASS_G,
    low_open: false,
    high: MAX_MASS_G,
    high_open: false,
    unit: "g",
};

/// Coulomb friction coefficient between fingers and object: [0.01, 2].
pub const FRICTION_COEFFICIENT: Bounds = Bounds {
    low: MIN_FRICTION_COEFFICIENT,
    low_open: false,
    high: MAX_FRICTION_COEFFICIENT,
    high_open: false,
    unit: "",
};

/// Spring constant of the object between the fingers, N/m: [1, 1e6].
pub const K_N_PER_M: Bounds = Bounds {
    low: MIN_SPRING_CONSTANT_N_PER_M,
    low_open: false,
    high: MAX_SPRING_CONSTANT_N_PER_M,
    high_open: false,
    unit: "N/m",
};

/// A force a plan states, N: the DG-D minimum force, a deviation's force, a target to
/// use instead of `m g / mu`: [1 mN, 10 kN].
pub const FORCE_N: Bounds = Bounds {
    low: MIN_FORCE_N,
    low_open: false,
    high: MAX_FORCE_N,
    high_open: false,
    unit: "N",
};

/// A force step a plan states, N: [0, 1 kN] (0: no extra force on slip; the derivation
/// raises any step to the smallest one, `min_df_n`).
pub const FORCE_STEP_N: Bounds = Bounds {
    low: 0.0,
    low_open: false,
    high: MAX_FORCE_STEP_N,
    high_open: false,
    unit: "N",
};

/// The object's width across the fingers (and the goal aperture), mm: what the gripper
/// can open to, `[min_aperture_mm, max_aperture_mm]`.
pub fn width_mm(min_aperture_mm: f64, max_aperture_mm: f64) -> Bounds {
    Bounds {
        low: min_aperture_mm,
        low_open: false,
        high: max_aperture_mm,
        high_open: false,
        unit: "mm",
    }
}

/// The closing step (and the slip closure), mm: at least what one servo tick moves the
/// fingers (`min_dx_mm`, [`GripperLimits::min_dx_mm`](crate::GripperLimits); a smaller
/// step cannot move them, so the controller's step guard would end the grasp), less
/// than the whole opening: `[min_dx_mm, max_aperture_mm)`.
pub fn dx_mm(min_dx_mm: f64, max_aperture_mm: f64) -> Bounds {
    Bounds {
        low: min_dx_mm,
        low_open: false,
        high: max_aperture_mm,
        high_open: true,
        unit: "mm",
    }
}

/// The smallest closing step a linkage can make everywhere in an aperture range, mm:
/// the most aperture one servo tick moves there (where the crank is square to the
/// fingers, or at an end of the range), rounded up to 0.01 mm so that the bound quoted
/// is one that is accepted; `None` when the linkage cannot reach the range. The MAGPIE's
/// is 0.47 mm over 1-105 mm.
///
/// ```
/// use deligrasp_core::{bounds, magpie::Linkage};
/// assert_eq!(bounds::min_dx_mm(&Linkage::default(), [1.0, 105.0]), Some(0.47));
/// ```
pub fn min_dx_mm(linkage: &Linkage, range_mm: [f64; 2]) -> Option<f64> {
    let worst_mm = linkage.worst_aperture_mm_per_tick(range_mm)?;
    Some((worst_mm * 100.0).ceil() / 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_are_open_or_closed_as_declared_and_non_finite_is_out() {
        assert!(MASS_G.contains(MIN_MASS_G) && MASS_G.contains(MAX_MASS_G));
        assert!(K_N_PER_M.contains(1.0) && !K_N_PER_M.contains(0.5));
        assert!(!dx_mm(0.47, 105.0).contains(105.0) && dx_mm(0.47, 105.0).contains(104.9));
        assert!(dx_mm(0.47, 105.0).contains(0.47));
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(!width_mm(1.0, 105.0).contains(v));
        }
    }

    #[test]
    fn refusals_name_the_field_the_value_and_the_range() {
        let e = MASS_G.check("mass_g", -1.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid mass_g: -1 (expected a number in [0.001, 100000] g)"
        );
        let e = FRICTION_COEFFICIENT.check("friction_coefficient", f64::NEG_INFINITY);
        assert_eq!(
            e.unwrap_err().to_string(),
            "invalid friction_coefficient: -inf (expected a number in [0.01, 2])"
        );
    }

    #[test]
    fn every_estimate_has_a_lower_bound_that_refuses_the_vanishingly_small() {
        for (field, range) in [
            ("mass_g", MASS_G),
            ("friction_coefficient", FRICTION_COEFFICIENT),
            ("k_n_per_m", K_N_PER_M),
            ("f_min_n", FORCE_N),
            ("dx_mm", dx_mm(0.47, 105.0)),
        ] {
            for tiny in [5e-324, 1e-30, 4.9e-38] {
                let e = range.check(field, tiny).unwrap_err().to_string();
                // Printed short: no 330-character line.
                assert!(e.len() < 100, "{e}");
                assert!(e.contains(field), "{e}");
            }
        }
        let e = MASS_G.check("mass_g", 5e-324).unwrap_err().to_string();
        assert_eq!(
            e,
            "invalid mass_g: 5e-324 (expected a number in [0.001, 100000] g)"
        );
    }

    #[test]
    fn a_step_below_one_servo_tick_is_refused_with_the_bound() {
        let magpie = Linkage::default();
        // The tick moves the aperture most where the crank is square (27.4 mm): 0.4606 mm.
        let per_tick_mm = magpie.aperture_mm_per_tick(27.36).unwrap();
        assert!((per_tick_mm - 0.4606).abs() < 1e-4, "{per_tick_mm}");
        let least_mm = min_dx_mm(&magpie, [1.0, 105.0]).unwrap();
        assert_eq!(least_mm, 0.47);
        assert_eq!(least_mm, crate::GripperLimits::magpie().min_dx_mm);
        let e = dx_mm(least_mm, 105.0).check("dx_mm", 0.3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid dx_mm: 0.3 (expected a number in [0.47, 105) mm)"
        );
        // A range that leaves out the square point: its ends decide.
        let wide_mm = min_dx_mm(&magpie, [80.0, 105.0]).unwrap();
        assert!(wide_mm < least_mm, "{wide_mm}");
        assert_eq!(min_dx_mm(&magpie, [1.0, 500.0]), None);
    }
}
