//! The typed results of parsing: plans, their parts and the parser's limits.

use crate::ParseError;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A coarse class for weight or compliance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// High.
    High,
    /// Medium.
    Medium,
    /// Low.
    Low,
}

/// Which way the model wants the grasp force moved from `m*g/mu`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum DeviationDirection {
    /// Softer than the default minimum grasp force.
    Lower,
    /// Firmer than the default minimum grasp force.
    Higher,
}

/// The optional deviation from the default minimum grasp force.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ForceDeviation {
    /// Lower or higher than the default minimum grasp force.
    pub direction: DeviationDirection,
    /// The force the model asks for, in Newtons, or null when it gave none.
    pub force_n: Option<f64>,
    /// Why the model deviates, in its own words.
    pub reason: String,
}

/// An example object with its mass, from the chain-of-thought prompt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExampleMass {
    /// The example object, e.g. "a strawberry".
    pub object: String,
    /// Its mass in grams.
    pub mass_g: f64,
}

/// How the described object's mass compares to a typical one of its kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MassRelation {
    /// Heavier than typical.
    Greater,
    /// Lighter than typical.
    Lesser,
    /// About typical.
    Similar,
}

/// The chain-of-thought mass comparisons (`descriptor_cot` prompt).
///
/// They are the model's reasoning, not control inputs, so each part is
/// optional and an unreadable part is a warning rather than an error.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MassComparisons {
    /// A lighter example object and its mass.
    pub lighter: Option<ExampleMass>,
    /// A heavier example object and its mass.
    pub heavier: Option<ExampleMass>,
    /// Mass of a typical object of this kind, in grams.
    pub typical_mass_g: Option<f64>,
    /// What the user said about the object that moves its mass from typical.
    pub user_specification: Option<String>,
    /// Greater, lesser or similar mass than typical.
    pub relation_to_typical: Option<MassRelation>,
}

/// A grasp plan read from a `descriptor`, `descriptor_cot` or JSON response.
///
/// All numbers are range-checked; units are in the field names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParsedPlan {
    /// What the grasp is for, in the model's words.
    pub grasp_description: String,
    /// True to hold and lift the object; false to only squeeze and release it.
    pub complete_grasp: bool,
    /// Weight class, when given (the CoT prompt does not ask for it).
    pub weight: Option<Level>,
    /// Estimated mass in grams, in (0, 100000].
    pub mass_g: f64,
    /// Compliance class, when given.
    pub compliance: Option<Level>,
    /// Estimated spring constant in N/m, in [1, 1e6].
    #[serde(alias = "spring_constant_n_per_m")]
    // the old name: files written with it still load
    pub k_n_per_m: f64,
    /// Estimated gripper-object friction coefficient, in (0, 2].
    pub friction_coefficient: f64,
    /// Aperture where the fingers should stop, in mm, within the gripper's range.
    pub goal_aperture_mm: f64,
    /// The closing step dx: how far to close per step and again on slip, mm, in
    /// (0, max aperture).
    #[serde(alias = "slip_closure_mm")] // the old name: files written with it still load
    pub dx_mm: f64,
    /// The force step the model stated (extra output force on slip), N, >= 0; DeliGrasp
    /// derives its own from k and dx.
    #[serde(alias = "slip_force_increase_n")] // the old name: files written with it still load
    pub df_n: f64,
    /// Optional deviation from the default minimum grasp force.
    pub force_deviation: Option<ForceDeviation>,
    /// CoT mass comparisons, when the response has them.
    pub mass_comparisons: Option<MassComparisons>,
    /// Liberties the parser took (range midpoints, unit conversions, ...).
    pub warnings: Vec<String>,
}

impl ParsedPlan {
    /// The plan's estimates: its width the goal aperture, its force override the force a
    /// deviation asks for (its stated `df_n` is not one: DeliGrasp derives its own).
    pub fn estimates(&self) -> deligrasp_core::params::Estimates {
        deligrasp_core::params::Estimates {
            mass_g: self.mass_g,
            friction_coefficient: self.friction_coefficient,
            k_n_per_m: self.k_n_per_m,
            width_mm: self.goal_aperture_mm,
            width_uncertainty_mm: 0.0,
            dx_mm: self.dx_mm,
            complete_grasp: self.complete_grasp,
            target_force_override_n: self.force_deviation.as_ref().and_then(|d| d.force_n),
        }
    }
}

/// A plan read from a DG-D (`direct`) response: controller parameters
/// asked for directly instead of derived from mass, friction and stiffness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DirectPlan {
    /// Aperture where the fingers should stop, in mm, within the gripper's range.
    pub goal_aperture_mm: f64,
    /// True to hold and lift the object; false to only squeeze and release it.
    pub complete_grasp: bool,
    /// Minimum grasp force in N, > 0.
    #[serde(alias = "min_force_n")] // the old name: caches written with it still load
    pub f_min_n: f64,
    /// Output force added per step and on slip, in N, >= 0.
    #[serde(alias = "force_step_n")] // the old name: files written with it still load
    pub df_n: f64,
    /// Closing per step and on slip, in mm, in (0, max aperture).
    #[serde(alias = "closure_step_mm")] // the old name: files written with it still load
    pub dx_mm: f64,
    /// Liberties the parser took.
    pub warnings: Vec<String>,
}

/// One item's place in a ripeness answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RipenessItem {
    /// The item's label as given in the prompt.
    pub label: String,
    /// Days from now until it is best to eat (0 = now), when given.
    pub days_until_eating: Option<f64>,
}

/// A ripeness answer: items from ripest to least ripe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RipenessRanking {
    /// Items, ripest first.
    pub items: Vec<RipenessItem>,
    /// Liberties the parser took.
    pub warnings: Vec<String>,
}

/// The gripper's aperture range and the finest closing step it makes, used to check
/// apertures and steps in a plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApertureRange {
    /// Smallest commandable aperture, mm.
    pub min_mm: f64,
    /// Largest commandable aperture, mm.
    pub max_mm: f64,
    /// Smallest closing step that moves the fingers, mm
    /// ([`GripperLimits::min_dx_mm`](deligrasp_core::GripperLimits)).
    pub min_dx_mm: f64,
}

impl Default for ApertureRange {
    /// The MAGPIE gripper's range as the paper's prompt states it, 1 to 105 mm, and its
    /// finest step, 0.47 mm.
    fn default() -> Self {
        let magpie = deligrasp_core::GripperLimits::magpie();
        ApertureRange {
            min_mm: magpie.min_aperture_mm,
            max_mm: magpie.max_aperture_mm,
            min_dx_mm: magpie.min_dx_mm,
        }
    }
}

impl ApertureRange {
    /// A checked range with the MAGPIE's finest step.
    ///
    /// # Errors
    /// [`ParseError::InvalidApertureRange`] unless `0 <= min_mm < max_mm`, both finite,
    /// and the step lies in `(0, max_mm)`.
    ///
    /// ```
    /// use deligrasp_planner::ApertureRange;
    /// assert!(ApertureRange::new(1.0, 105.0).is_ok());
    /// assert!(ApertureRange::new(50.0, 10.0).is_err());
    /// ```
    pub fn new(min_mm: f64, max_mm: f64) -> Result<Self, ParseError> {
        let r = ApertureRange {
            min_mm,
            max_mm,
            ..ApertureRange::default()
        };
        r.check()?;
        Ok(r)
    }

    /// Checks the range; the fields are public, so parsers re-check.
    pub(crate) fn check(&self) -> Result<(), ParseError> {
        let ok = self.min_mm.is_finite()
            && self.max_mm.is_finite()
            && self.min_mm >= 0.0
            && self.min_mm < self.max_mm
            && self.min_dx_mm > 0.0
            && self.min_dx_mm < self.max_mm;
        if ok {
            Ok(())
        } else {
            Err(ParseError::InvalidApertureRange {
                min_mm: self.min_mm,
                max_mm: self.max_mm,
                min_dx_mm: self.min_dx_mm,
            })
        }
    }
}
