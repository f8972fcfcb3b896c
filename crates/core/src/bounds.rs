//! The range each estimate may take: one definition per field, against which every way a
//! value comes in is checked (a command-line flag, a Python argument, an LLM's answer, a
//! cached or logged plan), so all of them accept and refuse alike. A bound that changes
//! (a smallest `dx_mm` the servos can resolve, say) changes here.
//!
//! ```
//! use deligrasp_core::bounds;
//! assert!(bounds::MASS_G.check("mass_g", 5.0).is_ok());
//! let e = bounds::width_mm(1.0, 105.0).check("width_mm", f64::NAN).unwrap_err();
//! assert_eq!(e.to_string(), "invalid width_mm: NaN (expected a number in [1, 105] mm)");
//! ```

use std::fmt;

use crate::InputError;

/// Largest mass a plan may claim, g (100 kg: far beyond any gripper, still physical).
pub const MAX_MASS_G: f64 = 100_000.0;
/// Largest friction coefficient accepted: rubber on rubber is about 1-2.
pub const MAX_FRICTION_COEFFICIENT: f64 = 2.0;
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
            self.low,
            self.high,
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

/// Mass, g: (0, 100 kg].
pub const MASS_G: Bounds = Bounds {
    low: 0.0,
    low_open: true,
    high: MAX_MASS_G,
    high_open: false,
    unit: "g",
};

/// Coulomb friction coefficient between fingers and object: (0, 2].
pub const FRICTION_COEFFICIENT: Bounds = Bounds {
    low: 0.0,
    low_open: true,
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

/// The closing step (and the slip closure), mm: more than nothing, less than the whole
/// opening, `(0, max_aperture_mm)`.
pub fn dx_mm(max_aperture_mm: f64) -> Bounds {
    Bounds {
        low: 0.0,
        low_open: true,
        high: max_aperture_mm,
        high_open: true,
        unit: "mm",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_are_open_or_closed_as_declared_and_non_finite_is_out() {
        assert!(!MASS_G.contains(0.0) && MASS_G.contains(MAX_MASS_G));
        assert!(K_N_PER_M.contains(1.0) && !K_N_PER_M.contains(0.5));
        assert!(!dx_mm(105.0).contains(105.0) && dx_mm(105.0).contains(104.9));
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(!width_mm(1.0, 105.0).contains(v));
        }
    }

    #[test]
    fn refusals_name_the_field_the_value_and_the_range() {
        let e = MASS_G.check("mass_g", -1.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid mass_g: -1 (expected a number in (0, 100000] g)"
        );
        let e = FRICTION_COEFFICIENT.check("friction_coefficient", f64::NEG_INFINITY);
        assert_eq!(
            e.unwrap_err().to_string(),
            "invalid friction_coefficient: -inf (expected a number in (0, 2])"
        );
    }
}
