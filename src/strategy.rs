//! The grasp strategies by name: DeliGrasp, its Direct ablation and the baselines.

use std::fmt;
use std::str::FromStr;

use deligrasp_core::baselines::Baseline;

/// A grasp strategy, named as in the benchmark (`dg`, `in_place_2n`, ...).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Strategy {
    /// DeliGrasp: the adaptive controller from physical estimates.
    Dg,
    /// DeliGrasp-Direct: the adaptive controller from directly stated forces.
    DgDirect,
    /// One of the paper's baselines.
    Baseline(Baseline),
}

impl Strategy {
    /// Every strategy, in the paper's column order.
    pub const ALL: [Strategy; 8] = [
        Strategy::Dg,
        Strategy::DgDirect,
        Strategy::Baseline(Baseline::IN_PLACE_10N),
        Strategy::Baseline(Baseline::IN_PLACE_2N),
        Strategy::Baseline(Baseline::IN_MOTION_1_5N),
        Strategy::Baseline(Baseline::IN_MOTION_0_5N),
        Strategy::Baseline(Baseline::Visual),
        Strategy::Baseline(Baseline::ForceLimited),
    ];

    /// The strategy's name.
    pub fn name(&self) -> String {
        match self {
            Self::Dg => "dg".into(),
            Self::DgDirect => "dg_direct".into(),
            Self::Baseline(b) => b.name(),
        }
    }

    /// All names, comma-separated, for help and error messages.
    pub fn names() -> String {
        Self::ALL
            .iter()
            .map(Self::name)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl fmt::Display for Strategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl FromStr for Strategy {
    type Err = String;

    /// ```
    /// use deligrasp::strategy::Strategy;
    /// assert_eq!("in_motion_0_5n".parse::<Strategy>().unwrap().name(), "in_motion_0_5n");
    /// assert!("yolo".parse::<Strategy>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let wanted = s.trim().to_lowercase().replace('-', "_");
        Self::ALL
            .into_iter()
            .find(|st| st.name() == wanted)
            .ok_or_else(|| format!("unknown strategy {s:?} (one of: {})", Self::names()))
    }
}
