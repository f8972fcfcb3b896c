//! The runtime's errors. Every one maps to exit code 1 in the CLI.

use deligrasp_core::{GripperError, InputError};

/// Something that stopped a run before or while it executed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value out of range, naming the field.
    #[error("{0}")]
    Input(#[from] InputError),
    /// No estimates are known for the description and none were given.
    #[error(
        "no estimates for {description:?}: it is not in the object catalog.\n  \
         Give them explicitly: <mass_g>=M <friction_coefficient>=MU <k_n_per_m>=K \
         [<dx_mm>=DX] <width_mm>=W,\n  or name a known object ({known})."
    )]
    UnknownObject {
        /// The description as given.
        description: String,
        /// The catalog's names, for the message.
        known: String,
    },
    /// A required value is missing.
    #[error("missing {field}: {hint}")]
    Missing {
        /// The field's name.
        field: &'static str,
        /// How to provide it.
        hint: String,
    },
    /// A value was given but cannot be used (an unknown name, a conflicting flag, a
    /// perception function that failed), naming the flag or field.
    #[error("{field}: {hint}")]
    Invalid {
        /// The flag's or field's name.
        field: &'static str,
        /// What was wrong and what to give instead.
        hint: String,
    },
    /// The configuration file could not be read or parsed.
    #[error("config {path}: {message}")]
    Config {
        /// The file.
        path: String,
        /// What was wrong, with the key's name and line where known.
        message: String,
    },
    /// A calibration file could not be read, or describes a gripper that cannot be (the
    /// message names the field and its allowed range).
    #[error("calibration {path}: {message}")]
    Calibration {
        /// The file.
        path: String,
        /// What was wrong.
        message: String,
        /// The operating system's error, when the file could not be read.
        #[source]
        read: Option<std::io::Error>,
    },
    /// The gripper reported a fault.
    #[error("gripper: {0}")]
    Gripper(#[from] GripperError),
    /// A fault stopped the grasp and the gripper could not be made safe afterwards.
    #[error("{cause}; and making the gripper safe failed too: {safe_state}")]
    Unsafe {
        /// What stopped the grasp.
        cause: Box<Error>,
        /// Why the safe state was not reached.
        safe_state: GripperError,
    },
    /// The grasp ended with a report, then leaving the gripper safe failed.
    #[error("the grasp ended ({}), but leaving the gripper safe failed: {safe_state}", report.outcome.name())]
    NotLeftSafe {
        /// How the grasp itself ended.
        report: Box<deligrasp_core::GraspReport>,
        /// Why the safe state was not reached.
        safe_state: GripperError,
    },
    /// A run log could not be read or does not hold what is asked of it (the message
    /// starts with the file).
    #[error("{0}")]
    Log(String),
    /// Writing output failed.
    #[error("output: {0}")]
    Io(#[from] std::io::Error),
    /// Points, a depth image or a perception setting that cannot be used (the message
    /// names the array or field).
    #[error("{0}")]
    Perception(#[from] deligrasp_perception::PerceptionError),
    /// A data file built into the benchmark is malformed.
    #[error("{0}")]
    Data(#[from] crate::bench::calibration::DataError),
}

impl Error {
    /// Whether leaving the gripper safe failed after this error (or after the grasp).
    pub fn left_unsafe(&self) -> bool {
        matches!(self, Error::Unsafe { .. } | Error::NotLeftSafe { .. })
    }

    /// Whether the run ended because the user interrupted it (a stop signal), also when
    /// making the gripper safe failed afterwards.
    pub fn is_interrupted(&self) -> bool {
        match self {
            Error::Gripper(GripperError::Interrupted) => true,
            Error::Unsafe { cause, .. } => cause.is_interrupted(),
            _ => false,
        }
    }
}
