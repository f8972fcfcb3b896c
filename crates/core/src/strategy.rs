//! Every grasp strategy, in one table: its name (as `--strategy`, the benchmark, the
//! logs and Python spell it), a line of help, and how it grasps.
//!
//! Adding a strategy is one entry in [`STRATEGIES`] plus its controller: a [`Baseline`]
//! variant (with its `run`), or an [`Improvements`] switch the adaptive controller
//! honours. Everything that lists, parses or runs strategies reads this table.
//!
//! ```
//! use deligrasp_core::strategy::{Strategy, STRATEGIES};
//! let s: Strategy = "in_place_2n".parse().unwrap();
//! assert_eq!(s.name(), "in_place_2n");
//! assert!(STRATEGIES.iter().any(|e| e.name == "dg_plus"));
//! assert!("yolo".parse::<Strategy>().unwrap_err().to_string().contains("dg_direct"));
//! ```

use std::fmt;
use std::str::FromStr;

use crate::baselines::Baseline;
use crate::controller::ControllerConfig;
use crate::params::PlanConstants;

/// Our improvements over the paper's DeliGrasp, each switchable (`dg_plus` has all).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Improvements {
    /// The stiffness measured while closing replaces the LLM's k in the force step.
    pub measured_k: bool,
    /// The lift acceleration enters `F_min = m (g + a_lift) / mu`.
    pub lift_accel: bool,
    /// Slip during the lift triggers the bounded close-and-add-force response.
    pub slip_response: bool,
    /// Plans that need more than the gripper's maximum force are refused before moving.
    pub refuse_infeasible: bool,
}

impl Improvements {
    /// The paper's DeliGrasp: none of them.
    pub const NONE: Self = Self {
        measured_k: false,
        lift_accel: false,
        slip_response: false,
        refuse_infeasible: false,
    };
    /// `dg_plus`: all of them.
    pub const ALL: Self = Self {
        measured_k: true,
        lift_accel: true,
        slip_response: true,
        refuse_infeasible: true,
    };

    /// `controller` with these improvements turned on; the others stay as given.
    pub fn controller(self, controller: &ControllerConfig) -> ControllerConfig {
        ControllerConfig {
            respond_to_slip: controller.respond_to_slip || self.slip_response,
            refuse_infeasible: controller.refuse_infeasible || self.refuse_infeasible,
            measured_k_force_step: controller.measured_k_force_step || self.measured_k,
            ..*controller
        }
    }

    /// `constants` with the lift acceleration (m/s²) in `F_min` when that improvement
    /// is on; as given otherwise.
    pub fn constants(self, constants: &PlanConstants, lift_accel_m_per_s2: f64) -> PlanConstants {
        PlanConstants {
            lift_accel_m_per_s2: if self.lift_accel {
                lift_accel_m_per_s2
            } else {
                constants.lift_accel_m_per_s2
            },
            ..*constants
        }
    }
}

/// How a strategy grasps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Strategy {
    /// DeliGrasp: the adaptive controller from physical estimates, with any of our
    /// improvements turned on.
    Dg(Improvements),
    /// DeliGrasp-Direct: the adaptive controller from directly stated forces.
    DgDirect,
    /// One of the paper's baselines.
    Baseline(Baseline),
}

/// One row of [`STRATEGIES`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrategyEntry {
    /// The name everywhere: `--strategy`, the benchmark's tables, logs, Python.
    pub name: &'static str,
    /// One line for `--help`.
    pub help: &'static str,
    /// How it grasps.
    pub strategy: Strategy,
    /// Whether the paper ran it (a column of its Table 2 of this name).
    pub in_paper: bool,
}

const fn entry(
    name: &'static str,
    help: &'static str,
    strategy: Strategy,
    in_paper: bool,
) -> StrategyEntry {
    StrategyEntry {
        name,
        help,
        strategy,
        in_paper,
    }
}

const fn dg_plus(improvement: Improvements) -> Strategy {
    Strategy::Dg(improvement)
}

/// Every strategy: the paper's eight in its column order, then `dg_plus` and each of
/// its improvements alone.
pub const STRATEGIES: [StrategyEntry; 13] = [
    entry(
        "dg",
        "DeliGrasp: close until the contact force exceeds F_min from the estimates",
        Strategy::DG,
        true,
    ),
    entry(
        "dg_direct",
        "DeliGrasp-Direct: the same controller from forces stated directly",
        Strategy::DgDirect,
        true,
    ),
    entry(
        "in_place_10n",
        "baseline: close at full force until 10 N of contact",
        Strategy::Baseline(Baseline::IN_PLACE_10N),
        true,
    ),
    entry(
        "in_place_2n",
        "baseline: close at full force until 2 N of contact",
        Strategy::Baseline(Baseline::IN_PLACE_2N),
        true,
    ),
    entry(
        "in_motion_1_5n",
        "baseline: grasp at 1.5 N, then regulate the force while lifting",
        Strategy::Baseline(Baseline::IN_MOTION_1_5N),
        true,
    ),
    entry(
        "in_motion_0_5n",
        "baseline: grasp at 0.5 N, then regulate the force while lifting",
        Strategy::Baseline(Baseline::IN_MOTION_0_5N),
        true,
    ),
    entry(
        "visual",
        "baseline: close to the perceived width, no force sensing",
        Strategy::Baseline(Baseline::Visual),
        true,
    ),
    entry(
        "force_limited",
        "baseline: close at the lowest force limit until the fingers stall",
        Strategy::Baseline(Baseline::ForceLimited),
        true,
    ),
    entry(
        "dg_plus",
        "DeliGrasp with all four of our improvements",
        dg_plus(Improvements::ALL),
        false,
    ),
    entry(
        "dg_plus_measured_k",
        "DeliGrasp, the force step from the stiffness measured after contact",
        dg_plus(Improvements {
            measured_k: true,
            ..Improvements::NONE
        }),
        false,
    ),
    entry(
        "dg_plus_lift_accel",
        "DeliGrasp, the lift's acceleration added to F_min",
        dg_plus(Improvements {
            lift_accel: true,
            ..Improvements::NONE
        }),
        false,
    ),
    entry(
        "dg_plus_slip_response",
        "DeliGrasp, slip during the lift answered by closing dx and adding dF",
        dg_plus(Improvements {
            slip_response: true,
            ..Improvements::NONE
        }),
        false,
    ),
    entry(
        "dg_plus_refuse_infeasible",
        "DeliGrasp, plans needing more than the gripper's force refused",
        dg_plus(Improvements {
            refuse_infeasible: true,
            ..Improvements::NONE
        }),
        false,
    ),
];

impl Strategy {
    /// The paper's DeliGrasp.
    pub const DG: Self = Self::Dg(Improvements::NONE);

    /// Its row of [`STRATEGIES`]; `None` for a mix of improvements (or a baseline's
    /// parameters) that the table does not list.
    pub fn entry(&self) -> Option<&'static StrategyEntry> {
        STRATEGIES.iter().find(|e| e.strategy == *self)
    }

    /// Its name (`dg`, `in_place_2n`, `dg_plus_measured_k`, ...): the table's, or for
    /// one it does not list `dg_custom` / `baseline_custom` (which no parser takes).
    pub fn name(&self) -> &'static str {
        match (self.entry(), self) {
            (Some(e), _) => e.name,
            (None, Self::Baseline(_)) => "baseline_custom",
            (None, _) => "dg_custom",
        }
    }

    /// Every strategy, in table order.
    pub fn all() -> impl Iterator<Item = Strategy> {
        STRATEGIES.iter().map(|e| e.strategy)
    }

    /// The paper's six baselines, in its column order: what the benchmark's simulator
    /// is calibrated against (a baseline the paper did not run is not among them).
    pub fn baselines() -> impl Iterator<Item = Strategy> {
        STRATEGIES
            .iter()
            .filter(|e| e.in_paper && matches!(e.strategy, Self::Baseline(_)))
            .map(|e| e.strategy)
    }

    /// The controller settings it runs with: `base` with its improvements turned on.
    pub fn controller(&self, base: &ControllerConfig) -> ControllerConfig {
        match self {
            Self::Dg(improvements) => improvements.controller(base),
            Self::DgDirect | Self::Baseline(_) => *base,
        }
    }

    /// Whether it runs the adaptive controller (DeliGrasp in any form).
    pub fn is_adaptive(&self) -> bool {
        !matches!(self, Self::Baseline(_))
    }
}

impl fmt::Display for Strategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not in [`STRATEGIES`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown strategy {given:?} (one of: {})", names())]
pub struct UnknownStrategy {
    /// The name as given.
    pub given: String,
}

/// Every name, comma-separated.
pub fn names() -> String {
    STRATEGIES
        .iter()
        .map(|e| e.name)
        .collect::<Vec<_>>()
        .join(", ")
}

impl FromStr for Strategy {
    type Err = UnknownStrategy;

    /// Case-insensitive; `-` may stand for `_`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let wanted = s.trim().to_lowercase().replace('-', "_");
        STRATEGIES
            .iter()
            .find(|e| e.name == wanted)
            .map(|e| e.strategy)
            .ok_or_else(|| UnknownStrategy {
                given: s.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_is_found_by_its_name_and_names_are_unique() {
        for e in &STRATEGIES {
            let parsed: Strategy = e.name.parse().unwrap();
            assert_eq!(parsed, e.strategy, "{}", e.name);
            assert_eq!(parsed.name(), e.name);
        }
        let mut names: Vec<_> = STRATEGIES.iter().map(|e| e.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), STRATEGIES.len());
        let mix = Strategy::Dg(Improvements {
            measured_k: true,
            lift_accel: true,
            ..Improvements::NONE
        });
        assert_eq!((mix.entry(), mix.name()), (None, "dg_custom"));
        assert!(mix.name().parse::<Strategy>().is_err());
    }

    #[test]
    fn baseline_entries_carry_the_baselines_own_names() {
        for s in Strategy::baselines() {
            let Strategy::Baseline(b) = s else {
                unreachable!()
            };
            assert_eq!(b.name(), s.name());
        }
        assert_eq!(Strategy::baselines().count(), 6);
        assert_eq!(STRATEGIES.iter().filter(|e| e.in_paper).count(), 8);
    }

    #[test]
    fn improvements_only_turn_switches_on() {
        let configured = ControllerConfig {
            respond_to_slip: true,
            refuse_infeasible: false,
            measured_k_force_step: false,
            ..ControllerConfig::default()
        };
        let c = Improvements::NONE.controller(&configured);
        assert!(c.respond_to_slip && !c.refuse_infeasible && !c.measured_k_force_step);
        let all = Improvements::ALL.controller(&ControllerConfig {
            respond_to_slip: false,
            ..configured
        });
        assert!(all.respond_to_slip && all.refuse_infeasible && all.measured_k_force_step);
        let k = PlanConstants::default();
        assert_eq!(Improvements::NONE.constants(&k, 2.0), k);
        assert_eq!(
            Improvements::ALL.constants(&k, 2.0).lift_accel_m_per_s2,
            2.0
        );
    }
}
