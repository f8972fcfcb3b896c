//! Errors for bad perception input, each naming the array or field that was wrong.

/// Bad input to a perception function: the message names the array or field (`points`,
/// `depth`, `mask`, `intrinsics.fx`, `approach`, ...) and what was wrong with it.
///
/// ```
/// use deligrasp_perception::{grasp_from_points, GraspOptions, PerceptionError};
/// let err = grasp_from_points(&[], &GraspOptions::default()).unwrap_err();
/// assert_eq!(err.field(), "points");
/// assert!(err.to_string().starts_with("points: "));
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    /// An array of the wrong shape or size.
    #[error("{field}: expected {expected}, got {found}")]
    Shape {
        /// The array's name.
        field: &'static str,
        /// The shape it must have, in words (`(N, 3)`, `(480, 640) like depth`).
        expected: String,
        /// The shape it has.
        found: String,
    },
    /// A value that is NaN or infinite.
    #[error("{field}: {value} at {at} is not a finite number{hint}")]
    NotFinite {
        /// The array's name.
        field: &'static str,
        /// Where (`row 12, column 1`).
        at: String,
        /// The value (NaN or +-inf).
        value: f64,
        /// How to fix it, with a leading separator, or empty.
        hint: &'static str,
    },
    /// Too few usable values.
    #[error("{field}: {detail}")]
    Empty {
        /// The array's name.
        field: &'static str,
        /// What was missing.
        detail: String,
    },
    /// A value out of range.
    #[error("{field}: invalid value {value} (expected {expected})")]
    Invalid {
        /// The field's name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What a valid value looks like.
        expected: String,
    },
    /// A file that cannot be used: missing or unreadable, truncated (less data than its
    /// header declares), of the wrong shape or format, holding NaN or infinite values,
    /// or holding no usable points. The message starts with the file's path.
    #[error("{path}: {detail}")]
    File {
        /// The file, as given.
        path: String,
        /// What is wrong with it, and where (`row 12`, `line 14`).
        detail: String,
    },
}

impl PerceptionError {
    /// The name of the array or field that was wrong (`file` for a file; its path starts
    /// the message).
    pub fn field(&self) -> &'static str {
        match self {
            Self::Shape { field, .. }
            | Self::NotFinite { field, .. }
            | Self::Empty { field, .. }
            | Self::Invalid { field, .. } => field,
            Self::File { .. } => "file",
        }
    }
}

/// `Ok(v)` when `v` is finite and `v > lo` (or `>= lo` when `!open`), else an error.
pub(crate) fn check_above(
    field: &'static str,
    v: f64,
    lo: f64,
    open: bool,
    unit: &str,
) -> Result<f64, PerceptionError> {
    let ok = v.is_finite() && if open { v > lo } else { v >= lo };
    if ok {
        Ok(v)
    } else {
        let op = if open { ">" } else { ">=" };
        Err(PerceptionError::Invalid {
            field,
            value: v,
            expected: format!("a finite number {op} {lo}{unit}"),
        })
    }
}
