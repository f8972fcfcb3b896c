//! The gripper a run drives, as far as its limits go: the MAGPIE's built-in calibration,
//! or one read from a file and checked as a whole before anything is planned or any port
//! is opened. Configuration may narrow its limits, never widen them
//! ([`crate::config::Config::discover_for`]).

use std::path::{Path, PathBuf};

use deligrasp_core::magpie::Calibration;
use deligrasp_core::GripperLimits;

use crate::Error;

/// A gripper's calibration and where it came from.
///
/// ```
/// use deligrasp::gripper_model::GripperModel;
/// let magpie = GripperModel::magpie();
/// assert_eq!(magpie.limits().max_force_n, 16.0);
/// assert_eq!(magpie.range(), "the MAGPIE's range");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GripperModel {
    /// The calibration: IDs, linkage, force curve, `[limits]`, safe state.
    pub calibration: Calibration,
    /// The file it was read from; `None` for the MAGPIE's built-in values.
    pub file: Option<PathBuf>,
}

impl GripperModel {
    /// The MAGPIE, as built in.
    pub fn magpie() -> Self {
        Self {
            calibration: Calibration::default(),
            file: None,
        }
    }

    /// Reads and checks the calibration in `file`, or the MAGPIE's without one.
    pub fn load(file: Option<&Path>) -> Result<Self, Error> {
        let Some(path) = file else {
            return Ok(Self::magpie());
        };
        let refused = |message: String, read: Option<std::io::Error>| Error::Calibration {
            path: path.display().to_string(),
            message,
            read,
        };
        use deligrasp_core::capped::{read_text_capped, ReadTextError, MAX_SETTINGS_FILE_BYTES};
        let text = read_text_capped(path, MAX_SETTINGS_FILE_BYTES).map_err(|e| match e {
            ReadTextError::Io(io) => refused(io.to_string(), Some(io)),
            other => refused(other.to_string(), None),
        })?;
        let calibration = Calibration::from_toml(&text).map_err(|m| refused(m, None))?;
        Ok(Self {
            calibration,
            file: Some(path.to_path_buf()),
        })
    }

    /// The same gripper at another serial speed (`--baud`), checked again.
    pub fn with_baud(mut self, baud: Option<u32>) -> Result<Self, Error> {
        if let Some(baud) = baud {
            self.calibration.baud = baud;
            self.calibration.validate().map_err(|e| Error::Invalid {
                field: "--baud",
                hint: e.to_string(),
            })?;
        }
        Ok(self)
    }

    /// The gripper's physical limits (the calibration's `[limits]`).
    pub fn limits(&self) -> &GripperLimits {
        &self.calibration.limits
    }

    /// Whose range the limits are, for messages.
    pub fn range(&self) -> String {
        match &self.file {
            None => "the MAGPIE's range".to_string(),
            Some(path) => format!("the range calibration {} declares", path.display()),
        }
    }
}
