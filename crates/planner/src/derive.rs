//! From a parsed LLM answer to what the controller executes.
//!
//! The derivation is the paper's: `f_min_n = m g / mu` (plus the configured lift
//! acceleration, 0 by default), or the force the model states when it deviates from
//! that, and `df_n = max(0.01 N, 0.1 k dx)`. Clamping to the gripper
//! and the feasibility decision are not repeated here: they happen in
//! [`GraspParams::from_estimates`] / [`GraspParams::from_direct`], the one place that
//! does them. The model's own stated force step is kept alongside for comparison.

use deligrasp_core::params::{DirectEstimates, Estimates, GraspParams, PlanConstants};
use deligrasp_core::{physics, GripperLimits, InputError};
use serde::{Deserialize, Serialize};

use crate::{DirectPlan, ForceDeviation, Level, ParsedPlan};

/// Which planning prompt produced a plan: the paper's DG, DG with chain-of-thought mass
/// comparisons, or the DG-D ablation that states the controller inputs directly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// `dg`: the descriptor prompt (mass, friction, stiffness).
    Dg,
    /// `cot`: the descriptor prompt with chain-of-thought mass comparisons.
    Cot,
    /// `direct`: DG-D, minimum force, force step and closure asked for directly.
    Direct,
}

impl Variant {
    /// The short name used on the command line, in config, JSON and cache keys.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Dg => "dg",
            Variant::Cot => "cot",
            Variant::Direct => "direct",
        }
    }

    /// The prompt this variant sends.
    pub fn prompt(self) -> crate::PromptVariant {
        match self {
            Variant::Dg => crate::PromptVariant::Descriptor,
            Variant::Cot => crate::PromptVariant::DescriptorCot,
            Variant::Direct => crate::PromptVariant::Direct,
        }
    }
}

impl std::str::FromStr for Variant {
    type Err = String;

    /// `dg`, `cot` or `direct` (also `descriptor`, `descriptor_cot`, `dg_direct`).
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_lowercase().as_str() {
            "dg" | "descriptor" => Ok(Variant::Dg),
            "cot" | "descriptor_cot" | "dg_cot" => Ok(Variant::Cot),
            "direct" | "dg_direct" | "dg-d" => Ok(Variant::Direct),
            other => Err(format!(
                "unknown variant {other:?}: expected dg, cot or direct"
            )),
        }
    }
}

/// What the model answered, before derivation: a descriptor plan (DG, CoT) or a DG-D
/// plan. This is what the property cache stores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LlmPlan {
    /// Mass, friction and stiffness estimates with apertures and slip response.
    Descriptor(ParsedPlan),
    /// Controller inputs stated directly.
    Direct(DirectPlan),
}

impl LlmPlan {
    /// The parser's warnings.
    pub fn warnings(&self) -> &[String] {
        match self {
            LlmPlan::Descriptor(p) => &p.warnings,
            LlmPlan::Direct(p) => &p.warnings,
        }
    }

    /// Mutable access to the parser's warnings.
    pub fn warnings_mut(&mut self) -> &mut Vec<String> {
        match self {
            LlmPlan::Descriptor(p) => &mut p.warnings,
            LlmPlan::Direct(p) => &mut p.warnings,
        }
    }
}

/// A plan ready for the controller: the model's estimates, the derived forces and the
/// clamped, feasibility-checked [`GraspParams`]. Units are in the field names.
///
/// ```
/// use deligrasp_planner::{derive, parse_descriptor, ApertureRange};
/// let reply = "[start of description]
/// * This is a new grasp.
/// * In accordance with the user instruction, this grasp should be [a gentle pick of a mandarin].
/// * This is a complete grasp.
/// * This grasp does not contain multiple grasps.
/// * This grasp is for an object with medium weight.
/// * The object has an approximate mass of 150 grams
/// * This grasp is for an object with low compliance.
/// * The object has an approximate spring constant of 500 Newtons per meter.
/// * The gripper and object have an approximate friction coefficient of 0.8
/// * This grasp should set the goal aperture to 45 mm.
/// * If the gripper slips, this grasp should close an additional 2 mm.
/// * If the gripper slips, this grasp should increase the output force by 0.5 Newtons.
/// [end of description]";
/// let parsed = parse_descriptor(reply, &ApertureRange::default())?;
/// let plan = derive(&parsed, &Default::default(), &Default::default())?;
/// assert!((plan.f_min_n.unwrap() - 0.15 * 9.81 / 0.8).abs() < 1e-9);
/// assert!((plan.df_n - 0.1).abs() < 1e-12); // 0.1 * 500 N/m * 2 mm
/// assert_eq!(plan.llm_df_n, Some(0.5));    // what the model said
/// assert!(plan.feasible);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspPlan {
    /// Which prompt produced the estimates.
    pub variant: Variant,
    /// What the grasp is for, in the model's words (empty for DG-D).
    pub grasp_description: String,
    /// Lift and hold (`true`) or squeeze and release (`false`).
    pub complete_grasp: bool,
    /// Weight class, when given.
    pub weight: Option<Level>,
    /// Compliance class, when given.
    pub compliance: Option<Level>,
    /// Estimated mass, g (`None` for DG-D, which states forces instead).
    pub mass_g: Option<f64>,
    /// Estimated friction coefficient (`None` for DG-D).
    pub friction_coefficient: Option<f64>,
    /// Estimated spring constant, N/m (`None` for DG-D).
    #[serde(alias = "spring_constant_n_per_m")]
    // the old name: files written with it still load
    pub k_n_per_m: Option<f64>,
    /// Where the fingers should come to rest, mm: the controller's `w`.
    pub goal_aperture_mm: f64,
    /// Closing per step and on slip, mm: the controller's `dx`.
    #[serde(alias = "slip_closure_mm")] // the old name: files written with it still load
    pub dx_mm: f64,
    /// Force added per step and on slip as the controller uses it, N:
    /// `max(min_df_n, damping k dx)` (DG-D: the stated step, floored likewise).
    #[serde(alias = "slip_force_increase_n")] // the old name: files written with it still load
    pub df_n: f64,
    /// The force step the model itself stated, N (kept for comparison, not used).
    #[serde(alias = "llm_slip_force_increase_n")]
    // the old name: files written with it still load
    pub llm_df_n: Option<f64>,
    /// `m (g + a_lift) / mu`, N, before clamping (DG-D: the stated minimum force).
    #[serde(alias = "min_force_n")] // the old name: files written with it still load
    pub f_min_n: Option<f64>,
    /// The contact force the controller closes until it exceeds, N: `f_min_n` or
    /// the deviation's stated force, clamped to the gripper.
    pub target_force_n: f64,
    /// The model's deviation from `m g / mu`, when it made one.
    pub force_deviation: Option<ForceDeviation>,
    /// `false` when the required force exceeds the gripper's maximum: nothing may move.
    pub feasible: bool,
    /// The controller's inputs, with every clamp reported.
    pub params: GraspParams,
    /// Liberties the parser and the derivation took.
    pub warnings: Vec<String>,
}

/// Derives a [`GraspPlan`] from a descriptor answer (DG or CoT).
///
/// # Errors
/// [`InputError`] naming the field when an estimate, the limits or the constants are
/// out of range (the parser already range-checks, so this is rare).
pub fn derive(
    parsed: &ParsedPlan,
    limits: &GripperLimits,
    constants: &PlanConstants,
) -> Result<GraspPlan, InputError> {
    derive_as(Variant::Dg, parsed, limits, constants)
}

/// [`derive()`], recording which variant the answer came from.
///
/// # Errors
/// As [`derive()`].
pub fn derive_as(
    variant: Variant,
    parsed: &ParsedPlan,
    limits: &GripperLimits,
    constants: &PlanConstants,
) -> Result<GraspPlan, InputError> {
    let mut warnings = parsed.warnings.clone();
    let stated_force_n = match &parsed.force_deviation {
        Some(d) => {
            if d.force_n.is_none() {
                warnings.push(format!(
                    "force_deviation: the model asked for a {} force without stating it; \
                     using m g / mu",
                    match d.direction {
                        crate::DeviationDirection::Lower => "lower",
                        crate::DeviationDirection::Higher => "higher",
                    }
                ));
            }
            d.force_n
        }
        None => None,
    };
    let estimates = Estimates {
        mass_g: parsed.mass_g,
        friction_coefficient: parsed.friction_coefficient,
        k_n_per_m: parsed.k_n_per_m,
        width_mm: parsed.goal_aperture_mm,
        width_uncertainty_mm: 0.0,
        dx_mm: parsed.dx_mm,
        complete_grasp: parsed.complete_grasp,
        target_force_override_n: stated_force_n,
    };
    let params = GraspParams::from_estimates(&estimates, limits, constants)?;
    let f_min_n = physics::f_min_n(
        parsed.mass_g,
        parsed.friction_coefficient,
        constants.lift_accel_m_per_s2,
    );
    Ok(GraspPlan {
        variant,
        grasp_description: parsed.grasp_description.clone(),
        complete_grasp: parsed.complete_grasp,
        weight: parsed.weight,
        compliance: parsed.compliance,
        mass_g: Some(parsed.mass_g),
        friction_coefficient: Some(parsed.friction_coefficient),
        k_n_per_m: Some(parsed.k_n_per_m),
        goal_aperture_mm: parsed.goal_aperture_mm,
        dx_mm: parsed.dx_mm,
        df_n: params.df_n,
        llm_df_n: Some(parsed.df_n),
        f_min_n: Some(f_min_n),
        target_force_n: params.target_force_n,
        force_deviation: parsed.force_deviation.clone(),
        feasible: params.feasible,
        params,
        warnings,
    })
}

/// Derives a [`GraspPlan`] from a DG-D answer: the stated forces go through
/// [`GraspParams::from_direct`] for the same clamping and feasibility.
///
/// # Errors
/// [`InputError`] naming the field when a value is out of range.
pub fn derive_direct(
    direct: &DirectPlan,
    limits: &GripperLimits,
    constants: &PlanConstants,
) -> Result<GraspPlan, InputError> {
    let params = GraspParams::from_direct(
        &DirectEstimates {
            f_min_n: direct.f_min_n,
            df_n: direct.df_n,
            dx_mm: direct.dx_mm,
            width_mm: direct.goal_aperture_mm,
            complete_grasp: direct.complete_grasp,
        },
        limits,
        constants,
    )?;
    Ok(GraspPlan {
        variant: Variant::Direct,
        grasp_description: String::new(),
        complete_grasp: direct.complete_grasp,
        weight: None,
        compliance: None,
        mass_g: None,
        friction_coefficient: None,
        k_n_per_m: None,
        goal_aperture_mm: direct.goal_aperture_mm,
        dx_mm: direct.dx_mm,
        df_n: params.df_n,
        llm_df_n: Some(direct.df_n),
        f_min_n: Some(direct.f_min_n),
        target_force_n: params.target_force_n,
        force_deviation: None,
        feasible: params.feasible,
        params,
        warnings: direct.warnings.clone(),
    })
}

/// Derives whichever kind of answer `plan` is.
///
/// # Errors
/// As [`derive()`].
pub fn derive_llm_plan(
    variant: Variant,
    plan: &LlmPlan,
    limits: &GripperLimits,
    constants: &PlanConstants,
) -> Result<GraspPlan, InputError> {
    match plan {
        LlmPlan::Descriptor(p) => derive_as(variant, p, limits, constants),
        LlmPlan::Direct(d) => derive_direct(d, limits, constants),
    }
}
