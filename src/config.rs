//! Configuration from `deligrasp.toml`: gripper limits, plan constants, controller
//! guards and simulator settings. Every field has a default; unknown keys are rejected
//! with their name.
//!
//! ```toml
//! [gripper]
//! max_force_n = 12.0
//!
//! [controller]
//! hold_s = 3.0
//!
//! [sim.bus]
//! usb_latency_ms = 16.0
//! ```

use std::path::{Path, PathBuf};

use deligrasp_core::controller::ControllerConfig;
use deligrasp_core::params::PlanConstants;
use deligrasp_core::sim::SimConfig;
use deligrasp_core::GripperLimits;
use serde::{Deserialize, Serialize};

use crate::Error;

/// The file looked for in the working directory when no `--config` is given.
pub const DEFAULT_CONFIG_FILE: &str = "deligrasp.toml";

/// Everything configurable, with the MAGPIE's and the paper's defaults.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Force and aperture range of the gripper.
    pub gripper: GripperLimits,
    /// Constants of the derivation from estimates to controller inputs.
    pub plan: PlanConstants,
    /// Guards, hold and slip handling of the controller.
    pub controller: ControllerConfig,
    /// The simulated gripper.
    pub sim: SimConfig,
    /// The LLM planner and the property cache.
    pub planner: crate::planning::PlannerConfig,
}

impl Config {
    /// Parses TOML text; `origin` names the source in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, Error> {
        let config: Self = toml::from_str(text).map_err(|e| Error::Config {
            path: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        config.validate().map_err(|e| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        Ok(config)
    }

    /// Reads `path`.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Config {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// `explicit` if given (it must exist), else `deligrasp.toml` in the working
    /// directory if present, else the defaults. Returns where the config came from.
    pub fn discover(explicit: Option<&Path>) -> Result<(Self, Option<PathBuf>), Error> {
        if let Some(path) = explicit {
            return Ok((Self::load(path)?, Some(path.to_path_buf())));
        }
        let local = PathBuf::from(DEFAULT_CONFIG_FILE);
        if local.is_file() {
            return Ok((Self::load(&local)?, Some(local)));
        }
        Ok((Self::default(), None))
    }

    /// Checks every section.
    pub fn validate(&self) -> Result<(), deligrasp_core::InputError> {
        self.gripper.validate()?;
        self.plan.validate()?;
        self.controller.validate()?;
        self.sim.validate()?;
        self.planner.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_gives_the_defaults() {
        assert_eq!(Config::from_toml("", "t").unwrap(), Config::default());
    }

    #[test]
    fn fields_override_one_by_one() {
        let c = Config::from_toml(
            "[gripper]\nmax_force_n = 12.0\n[sim.bus]\nusb_latency_ms = 16.0\n",
            "t",
        )
        .unwrap();
        assert_eq!(c.gripper.max_force_n, 12.0);
        assert_eq!(c.gripper.min_force_n, 0.15);
        assert_eq!(c.sim.bus.usb_latency_ms, 16.0);
    }

    #[test]
    fn unknown_keys_are_named() {
        let err = Config::from_toml("[controller]\nmax_stepz = 3\n", "deligrasp.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("max_stepz"), "{err}");
        assert!(err.contains("deligrasp.toml"), "{err}");
        let err = Config::from_toml("[grippr]\n", "t")
            .unwrap_err()
            .to_string();
        assert!(err.contains("grippr"), "{err}");
    }

    #[test]
    fn out_of_range_values_are_named() {
        let err = Config::from_toml("[gripper]\nmax_force_n = -1.0\n", "t")
            .unwrap_err()
            .to_string();
        assert!(err.contains("max_force_n"), "{err}");
    }
}
