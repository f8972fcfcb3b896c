//! Physical range checks shared by the template and JSON parsers. The estimates' ranges
//! are the core's [`bounds`], the ones a user's values are checked against.

use deligrasp_core::bounds::{self, Bounds};

use crate::{ApertureRange, Field, ParseError};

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

/// `v` if finite and inside `range`, else the error naming `field` and quoting `line`.
fn within(field: Field, v: f64, range: &Bounds, line: &str) -> Result<f64, ParseError> {
    let v = finite(field, v, line)?;
    if range.contains(v) {
        Ok(v)
    } else {
        Err(out_of_range(field, v, range.unit, range.interval(), line))
    }
}

/// Mass in grams: [`bounds::MASS_G`].
pub(crate) fn mass_g(field: Field, v: f64, line: &str) -> Result<f64, ParseError> {
    within(field, v, &bounds::MASS_G, line)
}

/// Friction coefficient: [`bounds::FRICTION_COEFFICIENT`].
pub(crate) fn friction(v: f64, line: &str) -> Result<f64, ParseError> {
    within(
        Field::FrictionCoefficient,
        v,
        &bounds::FRICTION_COEFFICIENT,
        line,
    )
}

/// Spring constant in N/m: [`bounds::K_N_PER_M`].
pub(crate) fn spring(v: f64, line: &str) -> Result<f64, ParseError> {
    within(Field::KNPerM, v, &bounds::K_N_PER_M, line)
}

/// Goal aperture in mm: within the gripper's range ([`bounds::width_mm`]).
pub(crate) fn goal_aperture(v: f64, r: &ApertureRange, line: &str) -> Result<f64, ParseError> {
    within(
        Field::GoalApertureMm,
        v,
        &bounds::width_mm(r.min_mm, r.max_mm),
        line,
    )
}

/// Closure step in mm: [`bounds::dx_mm`], from one servo tick to the whole opening.
pub(crate) fn closure(
    field: Field,
    v: f64,
    r: &ApertureRange,
    line: &str,
) -> Result<f64, ParseError> {
    within(field, v, &bounds::dx_mm(r.min_dx_mm, r.max_mm), line)
}

/// A stated force step in N: [`bounds::FORCE_STEP_N`].
pub(crate) fn force_step(field: Field, v: f64, line: &str) -> Result<f64, ParseError> {
    within(field, v, &bounds::FORCE_STEP_N, line)
}

/// A stated force in N: [`bounds::FORCE_N`].
pub(crate) fn positive_force(field: Field, v: f64, line: &str) -> Result<f64, ParseError> {
    within(field, v, &bounds::FORCE_N, line)
}
