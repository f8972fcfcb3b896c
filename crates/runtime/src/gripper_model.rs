//! The gripper a run drives, as far as its limits go: the MAGPIE's built-in calibration,
//! or one read from a file and checked as a whole before anything is planned or any port
//! is opened. Configuration may narrow its limits, never widen them
//! ([`crate::config::Config::discover_for`]).

use std::path::{Path, PathBuf};

use deligrasp_core::bounds;
use deligrasp_core::magpie::Calibration;
use deligrasp_core::GripperLimits;

use crate::Error;

/// Raises the calibration's smallest closing step to what one servo tick moves its
/// linkage's fingers ([`bounds::min_dx_mm`]): a `[limits] min_dx_mm` may be coarser, never
/// finer than the servos resolve. (A linkage that cannot reach its limits was refused by
/// the calibration's own check.)
fn resolve_steps(calibration: &mut Calibration) {
    let limits = &mut calibration.limits;
    let range_mm = [limits.min_aperture_mm, limits.max_aperture_mm];
    if let Some(tick_mm) = bounds::min_dx_mm(&calibration.linkage, range_mm) {
        limits.min_dx_mm = limits.min_dx_mm.max(tick_mm);
    }
}

/// A gripper's calibration and where it came from.
///
/// ```
/// use deligrasp_runtime::gripper_model::GripperModel;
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
        let mut calibration = Calibration::from_toml(&text).map_err(|m| refused(m, None))?;
        resolve_steps(&mut calibration);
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
                field: "<baud>",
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_finest_step_follows_the_calibration_linkage() {
        assert_eq!(GripperModel::magpie().limits().min_dx_mm, 0.47);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cal.toml");
        // A longer crank moves the fingers further per servo tick.
        std::fs::write(&path, "[linkage]\ncrank_mm = 50.0\n").unwrap();
        let model = GripperModel::load(Some(&path)).unwrap();
        assert_eq!(model.limits().min_dx_mm, 0.52);
        // [limits] may ask for a coarser step, not a finer one.
        std::fs::write(
            &path,
            "[linkage]\ncrank_mm = 50.0\n[limits]\nmin_dx_mm = 1.0\n",
        )
        .unwrap();
        assert_eq!(
            GripperModel::load(Some(&path)).unwrap().limits().min_dx_mm,
            1.0
        );
        std::fs::write(&path, "[limits]\nmin_dx_mm = 0.01\n").unwrap();
        assert_eq!(
            GripperModel::load(Some(&path)).unwrap().limits().min_dx_mm,
            0.47
        );
    }
}
