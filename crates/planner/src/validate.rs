//! Physical range checks shared by the template and JSON parsers.

use crate::{ApertureRange, Field, ParseError};

/// Largest plausible mass: 100 kg, in grams.
pub(crate) const MAX_MASS_G: f64 = 100_000.0;
/// Largest plausible friction coefficient.
pub(crate) const MAX_MU: f64 = 2.0;
/// Stiffness range in N/m.
pub(crate) const K_RANGE_N_PER_M: (f64, f64) = (1.0, 1.0e6);

fn out_of_range(
    field: Field,
    value: f64,
    unit: &'static str,
    range: String,
    line: &str,
) -> ParseError {
    ParseError::OutOfRange {
        field,
        value,
        unit,
        range,
        line: crate::text::quote(line),
    }
}

fn finite(field: Field, value: f64, line: &str) -> Result<f64, ParseError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ParseError::NonFinite {
            field,
            line: crate::text::quote(line),
        })
    }
}

/// Mass in grams: (0, 100000].
pub(crate) fn mass_g(field: Field, v: f64, line: &str) -> Result<f64, ParseError> {
    let v = finite(field, v, line)?;
    if v > 0.0 && v <= MAX_MASS_G {
        Ok(v)
    } else {
        Err(out_of_range(
            field,
            v,
            "g",
            format!("(0, {MAX_MASS_G}]"),
            line,
        ))
    }
}

/// Friction coefficient: (0, 2].
pub(crate) fn friction(v: f64, line: &str) -> Result<f64, ParseError> {
    let f = Field::FrictionCoefficient;
    let v = finite(f, v, line)?;
    if v > 0.0 && v <= MAX_MU {
        Ok(v)
    } else {
        Err(out_of_range(f, v, "", format!("(0, {MAX_MU}]"), line))
    }
}

/// Spring constant in N/m: [1, 1e6].
pub(crate) fn spring(v: f64, line: &str) -> Result<f64, ParseError> {
    let f = Field::KNPerM;
    let v = finite(f, v, line)?;
    let (lo, hi) = K_RANGE_N_PER_M;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(out_of_range(f, v, "N/m", format!("[{lo}, {hi}]"), line))
    }
}

/// Goal aperture in mm: within the gripper's range.
pub(crate) fn goal_aperture(v: f64, r: &ApertureRange, line: &str) -> Result<f64, ParseError> {
    let f = Field::GoalApertureMm;
    let v = finite(f, v, line)?;
    if (r.min_mm..=r.max_mm).contains(&v) {
        Ok(v)
    } else {
        Err(out_of_range(
            f,
            v,
            "mm",
            format!("[{}, {}]", r.min_mm, r.max_mm),
            line,
        ))
    }
}

/// Closure step in mm: (0, max aperture).
pub(crate) fn closure(
    field: Field,
    v: f64,
    r: &ApertureRange,
    line: &str,
) -> Result<f64, ParseError> {
    let v = finite(field, v, line)?;
    if v > 0.0 && v < r.max_mm {
        Ok(v)
    } else {
        Err(out_of_range(
            field,
            v,
            "mm",
            format!("(0, {})", r.max_mm),
            line,
        ))
    }
}

/// Force step in N: [0, inf).
pub(crate) fn force_step(field: Field, v: f64, line: &str) -> Result<f64, ParseError> {
    let v = finite(field, v, line)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(out_of_range(field, v, "N", "[0, inf)".to_string(), line))
    }
}

/// A force in N that must be positive: (0, inf).
pub(crate) fn positive_force(field: Field, v: f64, line: &str) -> Result<f64, ParseError> {
    let v = finite(field, v, line)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(out_of_range(field, v, "N", "(0, inf)".to_string(), line))
    }
}
