//! Errors for bad input: a value that cannot describe a real object or grasp.

use std::borrow::Cow;
use std::fmt;

/// A value rejected before anything moves, naming the field it came from.
///
/// ```
/// use deligrasp_core::params::Estimates;
/// let err = Estimates { mass_g: -5.0, friction_coefficient: 0.5, k_n_per_m: 100.0, width_mm: 20.0, dx_mm: 2.0, ..Estimates::PICK }.validate(&Default::default()).unwrap_err();
/// assert_eq!(err.field, "mass_g");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The field's name, as used in the CLI, config and JSON (`mass_g`, `friction_coefficient`, ...).
    pub field: Cow<'static, str>,
    /// The rejected value, as given.
    pub value: f64,
    /// What a valid value looks like.
    pub expected: String,
}

impl InputError {
    /// Builds an error for `field` holding `value`, with the valid range in words.
    pub fn new(field: &'static str, value: f64, expected: impl Into<String>) -> Self {
        Self {
            field: Cow::Borrowed(field),
            value,
            expected: expected.into(),
        }
    }

    /// The same error for a field inside `section`: `force_curve.high` checked as part of
    /// `[sim]` is `sim.force_curve.high`.
    ///
    /// ```
    /// use deligrasp_core::InputError;
    /// let e = InputError::new("max_force_n", -1.0, "a number > 0").within("limits");
    /// assert_eq!(e.field, "limits.max_force_n");
    /// ```
    pub fn within(self, section: &str) -> Self {
        Self {
            field: Cow::Owned(format!("{section}.{}", self.field)),
            ..self
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid {}: {} (expected {})",
            self.field,
            crate::printable::number(self.value),
            self.expected
        )
    }
}

impl std::error::Error for InputError {}

/// Checks that `value` is finite and inside `lo..=hi` (or `lo < value` when `lo_open`).
pub(crate) fn check_range(
    field: &'static str,
    value: f64,
    lo: f64,
    lo_open: bool,
    hi: f64,
    unit: &str,
) -> Result<f64, InputError> {
    let above = if lo_open { value > lo } else { value >= lo };
    if value.is_finite() && above && value <= hi {
        Ok(value)
    } else {
        let open = if lo_open { "(" } else { "[" };
        Err(InputError::new(
            field,
            value,
            format!(
                "a number in {open}{}, {}]{unit}",
                crate::printable::number(lo),
                crate::printable::number(hi)
            ),
        ))
    }
}
