//! The one error type of every parser in this crate.

use std::fmt;

use deligrasp_core::printable::number;

/// A field of a plan, named as in the JSON format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Field {
    /// `grasp_description`: what the grasp is for, in words.
    GraspDescription,
    /// `complete_grasp`: hold the object (true) or only probe it (false).
    CompleteGrasp,
    /// `weight`: high / medium / low weight class.
    Weight,
    /// `mass_g`: estimated mass in grams.
    MassG,
    /// `compliance`: high / medium / low compliance class.
    Compliance,
    /// `k_n_per_m`: estimated stiffness in N/m.
    KNPerM,
    /// `friction_coefficient`: gripper-object Coulomb friction (unitless).
    FrictionCoefficient,
    /// `goal_aperture_mm`: where the fingers should stop, in mm.
    GoalApertureMm,
    /// `dx_mm`: the closing step, and the extra closing on slip, in mm.
    DxMm,
    /// `df_n`: the force step, and the extra force on slip, in N.
    DfN,
    /// `force_deviation`: the optional deviation from the default force.
    ForceDeviation,
    /// `mass_bounds`: CoT lighter/heavier example objects.
    MassBounds,
    /// `typical_mass_g`: CoT typical mass in grams.
    TypicalMassG,
    /// `user_mass`: CoT mass of the object as the user described it.
    UserMass,
    /// `f_min_n`: DG-D minimum grasp force in N.
    FMinN,
    /// `ranking`: ripeness order of the items.
    Ranking,
    /// `days_until_eating`: ripeness estimate per item.
    DaysUntilEating,
}

impl Field {
    /// The field's name in JSON and in error messages.
    pub fn name(self) -> &'static str {
        match self {
            Field::GraspDescription => "grasp_description",
            Field::CompleteGrasp => "complete_grasp",
            Field::Weight => "weight",
            Field::MassG => "mass_g",
            Field::Compliance => "compliance",
            Field::KNPerM => "k_n_per_m",
            Field::FrictionCoefficient => "friction_coefficient",
            Field::GoalApertureMm => "goal_aperture_mm",
            Field::DxMm => "dx_mm",
            Field::DfN => "df_n",
            Field::ForceDeviation => "force_deviation",
            Field::MassBounds => "mass_bounds",
            Field::TypicalMassG => "typical_mass_g",
            Field::UserMass => "user_mass",
            Field::FMinN => "f_min_n",
            Field::Ranking => "ranking",
            Field::DaysUntilEating => "days_until_eating",
        }
    }
}

/// The JSON keys fields had before they took the project-wide names: LLM responses
/// that use them still parse.
pub(crate) const FORMER_NAMES: [(Field, &str); 3] = [
    (Field::KNPerM, "spring_constant_n_per_m"),
    (Field::DxMm, "slip_closure_mm"),
    (Field::DfN, "slip_force_increase_n"),
];

impl Field {
    /// The JSON key the field had before it took the project-wide name
    /// (`slip_closure_mm` is now `dx_mm`, ...).
    pub fn former_name(self) -> Option<&'static str> {
        FORMER_NAMES
            .iter()
            .find(|(field, _)| *field == self)
            .map(|(_, name)| *name)
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why an LLM response could not be turned into a plan.
///
/// Every variant about a field names it, and quotes the offending line (for
/// JSON, the offending `"key": value` pair), so that a log shows what the
/// model actually wrote.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParseError {
    /// No `[start of description]` marker anywhere outside think blocks.
    #[error("no `[start of description]` ... `[end of description]` block found in the response")]
    NoDescriptionBlock,
    /// No `[start of ranking]` marker in a ripeness response.
    #[error("no `[start of ranking]` ... `[end of ranking]` block found in the response")]
    NoRankingBlock,
    /// No JSON object with plan fields in a JSON-format response.
    #[error("no JSON object with plan fields found in the response")]
    NoJsonObject,
    /// A JSON object was found but does not parse.
    #[error("invalid JSON in the response: {message}")]
    InvalidJson {
        /// The JSON parser's message, with line and column.
        message: String,
    },
    /// A required field is absent.
    #[error("missing required field `{field}`: expected {expected}")]
    MissingField {
        /// The absent field.
        field: Field,
        /// What a correct line looks like.
        expected: &'static str,
    },
    /// The model left a template placeholder in a field.
    #[error("field `{field}` still contains a template placeholder: {}", shown(.line))]
    PlaceholderLeft {
        /// The field.
        field: Field,
        /// The offending line.
        line: String,
    },
    /// No number could be read where one is required.
    #[error("field `{field}`: no number found in {}", shown(.line))]
    InvalidNumber {
        /// The field.
        field: Field,
        /// The offending line.
        line: String,
    },
    /// A value is NaN or infinite.
    #[error("field `{field}`: value is not finite (NaN or infinity) in {}", shown(.line))]
    NonFinite {
        /// The field.
        field: Field,
        /// The offending line.
        line: String,
    },
    /// None, or more than one, of the allowed choices was given.
    #[error("field `{field}`: expected exactly one of {expected} in {}", shown(.line))]
    InvalidChoice {
        /// The field.
        field: Field,
        /// The allowed choices.
        expected: &'static str,
        /// The offending line.
        line: String,
    },
    /// A JSON value has the wrong type.
    #[error("field `{field}`: expected {expected} in {}", shown(.line))]
    WrongType {
        /// The field.
        field: Field,
        /// The expected JSON type.
        expected: &'static str,
        /// The offending `"key": value` pair.
        line: String,
    },
    /// A value lies outside its physical or gripper range.
    #[error(
        "field `{field}`: {}{} is outside the allowed range {range}{} in {}",
        number(*.value), unit_suffix(.unit), unit_suffix(.unit), shown(.line)
    )]
    OutOfRange {
        /// The field.
        field: Field,
        /// The value read (after unit conversion).
        value: f64,
        /// The value's unit.
        unit: &'static str,
        /// The allowed range, e.g. `(0, 100000]`.
        range: String,
        /// The offending line.
        line: String,
    },
    /// The same field appears twice with different values.
    #[error(
        "field `{field}` is given twice with different values: {} and {}",
        shown(.first), shown(.second)
    )]
    Conflict {
        /// The field.
        field: Field,
        /// The first line.
        first: String,
        /// The conflicting line.
        second: String,
    },
    /// The aperture range handed to the parser is itself invalid.
    #[error(
        "invalid aperture range: min {} mm, max {} mm, finest step {} mm (need 0 <= min < max, \
         finite, and 0 < step < max)",
        number(*.min_mm), number(*.max_mm), number(*.min_dx_mm)
    )]
    InvalidApertureRange {
        /// The given minimum, mm.
        min_mm: f64,
        /// The given maximum, mm.
        max_mm: f64,
        /// The given finest closing step, mm.
        min_dx_mm: f64,
    },
}

/// A quoted line as a message shows it: a JSON `"key": value` pair (or a line the model
/// put in quotes) as it stands, any other line in double quotes, so that no quote is
/// doubled.
fn shown(line: &str) -> String {
    if line.starts_with('"') {
        line.to_string()
    } else {
        format!("\"{line}\"")
    }
}

/// " unit", or nothing for unitless values.
fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

impl ParseError {
    /// The field the error is about, if it is about one.
    pub fn field(&self) -> Option<Field> {
        match self {
            ParseError::MissingField { field, .. }
            | ParseError::PlaceholderLeft { field, .. }
            | ParseError::InvalidNumber { field, .. }
            | ParseError::NonFinite { field, .. }
            | ParseError::InvalidChoice { field, .. }
            | ParseError::WrongType { field, .. }
            | ParseError::OutOfRange { field, .. }
            | ParseError::Conflict { field, .. } => Some(*field),
            _ => None,
        }
    }
}
