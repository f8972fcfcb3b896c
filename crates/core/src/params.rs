//! From estimates to what the controller executes: [`GraspParams`], built through one
//! function that validates, clamps to the gripper's limits and reports every clamp.

use serde::{Deserialize, Serialize};

use crate::bounds;
use crate::error::{check_range, InputError};
use crate::limits::GripperLimits;
use crate::physics;

pub use crate::bounds::{MAX_FRICTION_COEFFICIENT, MAX_MASS_G, MAX_SPRING_CONSTANT_N_PER_M};

/// An object's physical properties as estimated (by an LLM, a cache or a user), and the
/// grasp geometry they come with.
///
/// ```
/// use deligrasp_core::params::Estimates;
/// let cup = Estimates { mass_g: 10.0, friction_coefficient: 0.4, k_n_per_m: 50.0, width_mm: 75.0, dx_mm: 5.0, ..Estimates::PICK };
/// assert!(cup.validate(&Default::default()).is_ok());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Estimates {
    /// Estimated mass, g.
    pub mass_g: f64,
    /// Estimated Coulomb friction coefficient between fingers and object.
    pub friction_coefficient: f64,
    /// Estimated spring constant of the object between the fingers, N/m.
    #[serde(alias = "spring_constant_n_per_m")]
    // the old name: files written with it still load
    pub k_n_per_m: f64,
    /// Perceived object width, where closing starts from, mm.
    pub width_mm: f64,
    /// How far the perceived width may be off, mm: the fingers start this much wider
    /// (0 for a width measured or given).
    #[serde(default)]
    pub width_uncertainty_mm: f64,
    /// Closing step (and slip closure), mm.
    pub dx_mm: f64,
    /// `true` for a grasp that lifts and holds; `false` for a check that opens again.
    pub complete_grasp: bool,
    /// A force to use instead of `m g / mu` (a deviation the planner justified, or a
    /// ripeness check's gentle force), N.
    pub target_force_override_n: Option<f64>,
}

impl Estimates {
    /// The base of a pick's estimates, to fill by name: a complete grasp with no stated
    /// force, every number NaN, which [`Estimates::validate`] refuses, so a field left
    /// out is caught before anything moves.
    ///
    /// ```
    /// use deligrasp_core::params::Estimates;
    /// let cup = Estimates { mass_g: 10.0, friction_coefficient: 0.4, k_n_per_m: 50.0,
    ///     width_mm: 75.0, dx_mm: 5.0, ..Estimates::PICK };
    /// assert!(cup.validate(&Default::default()).is_ok());
    /// let forgot_k = Estimates { k_n_per_m: f64::NAN, ..cup };
    /// assert!(forgot_k.validate(&Default::default()).is_err());
    /// ```
    pub const PICK: Self = Self {
        mass_g: f64::NAN,
        friction_coefficient: f64::NAN,
        k_n_per_m: f64::NAN,
        width_mm: f64::NAN,
        width_uncertainty_mm: 0.0,
        dx_mm: f64::NAN,
        complete_grasp: true,
        target_force_override_n: None,
    };

    /// Rejects values that cannot describe a real object or grasp, naming the field
    /// (the ranges are [`crate::bounds`]').
    pub fn validate(&self, limits: &GripperLimits) -> Result<(), InputError> {
        bounds::MASS_G.check("mass_g", self.mass_g)?;
        bounds::FRICTION_COEFFICIENT.check("friction_coefficient", self.friction_coefficient)?;
        bounds::K_N_PER_M.check("k_n_per_m", self.k_n_per_m)?;
        validate_geometry(self.width_mm, self.dx_mm, limits)?;
        check_range(
            "width_uncertainty_mm",
            self.width_uncertainty_mm,
            0.0,
            false,
            limits.max_aperture_mm,
            " mm",
        )?;
        if let Some(force_n) = self.target_force_override_n {
            bounds::FORCE_N.check("target_force_n", force_n)?;
        }
        Ok(())
    }
}

/// Estimates given over others, field by field: the user's numbers over the planner's.
/// A field left `None` keeps the value it is merged over.
///
/// ```
/// use deligrasp_core::params::{EstimateOverrides, Estimates};
/// let planned = Estimates { mass_g: 5.0, friction_coefficient: 0.8, k_n_per_m: 50.0,
///     width_mm: 20.0, dx_mm: 2.0, ..Estimates::PICK };
/// let heavier = EstimateOverrides { mass_g: Some(7.0), ..Default::default() };
/// let merged = planned.merge(&heavier);
/// assert_eq!((merged.mass_g, merged.friction_coefficient), (7.0, 0.8));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EstimateOverrides {
    /// Mass, g.
    pub mass_g: Option<f64>,
    /// Coulomb friction coefficient between fingers and object.
    pub friction_coefficient: Option<f64>,
    /// Spring constant of the object between the fingers, N/m.
    #[serde(alias = "spring_constant_n_per_m")]
    // the old name: logs written with it still load
    pub k_n_per_m: Option<f64>,
    /// Closing step (and slip closure), mm.
    pub dx_mm: Option<f64>,
}

impl EstimateOverrides {
    /// `true` when nothing is overridden.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// `true` when mass, friction and stiffness are all given: enough to grasp an object
    /// nothing else knows.
    pub fn gives_properties(&self) -> bool {
        self.mass_g.is_some() && self.friction_coefficient.is_some() && self.k_n_per_m.is_some()
    }

    /// The first of mass, friction and stiffness not given, as a message names the
    /// setting ([`crate::settings`]: `<mass_g>`).
    pub fn first_missing_property(&self) -> Option<&'static str> {
        [
            ("<mass_g>", self.mass_g),
            ("<friction_coefficient>", self.friction_coefficient),
            ("<k_n_per_m>", self.k_n_per_m),
        ]
        .into_iter()
        .find_map(|(name, v)| v.is_none().then_some(name))
    }

    /// Checks every given value against the range an estimate is held to
    /// ([`crate::bounds`]), naming the field.
    pub fn validate(&self, limits: &GripperLimits) -> Result<(), InputError> {
        let given = [
            ("mass_g", self.mass_g, bounds::MASS_G),
            (
                "friction_coefficient",
                self.friction_coefficient,
                bounds::FRICTION_COEFFICIENT,
            ),
            ("k_n_per_m", self.k_n_per_m, bounds::K_N_PER_M),
            (
                "dx_mm",
                self.dx_mm,
                bounds::dx_mm(limits.min_dx_mm, limits.max_aperture_mm),
            ),
        ];
        for (field, value, range) in given {
            if let Some(v) = value {
                range.check(field, v)?;
            }
        }
        Ok(())
    }
}

impl Estimates {
    /// These estimates with every value `overrides` gives in place of its own.
    pub fn merge(&self, overrides: &EstimateOverrides) -> Self {
        Self {
            mass_g: overrides.mass_g.unwrap_or(self.mass_g),
            friction_coefficient: overrides
                .friction_coefficient
                .unwrap_or(self.friction_coefficient),
            k_n_per_m: overrides.k_n_per_m.unwrap_or(self.k_n_per_m),
            dx_mm: overrides.dx_mm.unwrap_or(self.dx_mm),
            ..self.clone()
        }
    }
}

/// Controller inputs given directly rather than derived from physics: the paper's
/// DeliGrasp-Direct ablation (the LLM states `F_min`, `dF` and `dx` itself).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DirectEstimates {
    /// Minimum grip force to reach, N.
    #[serde(alias = "min_force_n")] // the old name: files written with it still load
    pub f_min_n: f64,
    /// Force increment per closing step, N.
    #[serde(alias = "force_step_n")] // the old name: files written with it still load
    pub df_n: f64,
    /// Closing step, mm.
    pub dx_mm: f64,
    /// Perceived object width, mm.
    pub width_mm: f64,
    /// `true` for a grasp that lifts and holds.
    pub complete_grasp: bool,
}

/// Constants of the derivation from physics to controller inputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanConstants {
    /// Damping constant `c` in `dF = c k dx` (the paper: 0.1).
    pub damping: f64,
    /// Smallest force step, N (the paper sets smaller steps to 0.01 N).
    #[serde(alias = "min_force_step_n")] // the old name: files written with it still load
    pub min_df_n: f64,
    /// Lift acceleration that `F_min` must also hold against, m/s² (the paper: 0).
    pub lift_accel_m_per_s2: f64,
}

impl Default for PlanConstants {
    fn default() -> Self {
        Self {
            damping: 0.1,
            min_df_n: 0.01,
            lift_accel_m_per_s2: 0.0,
        }
    }
}

impl PlanConstants {
    /// Checks the constants themselves.
    pub fn validate(&self) -> Result<(), InputError> {
        check_range("damping", self.damping, 0.0, true, 10.0, "")?;
        check_range("min_df_n", self.min_df_n, 0.0, true, 10.0, " N")?;
        check_range(
            "lift_accel_m_per_s2",
            self.lift_accel_m_per_s2,
            0.0,
            false,
            100.0,
            " m/s²",
        )?;
        Ok(())
    }
}

/// One value the derivation changed to fit the gripper, reported to the user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Clamp {
    /// Which value was changed (`target_force_n`, `df_n`, `start_aperture_mm`).
    #[serde(deserialize_with = "current_field_name")]
    pub field: String,
    /// The value before clamping.
    pub from: f64,
    /// The value used.
    pub to: f64,
    /// Why, in a few words.
    pub reason: String,
}

/// Reads a clamp's field under the name it has now (logs from before `force_step_n`
/// became `df_n` still compare equal to a fresh plan).
fn current_field_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let name = String::deserialize(d)?;
    Ok(match name.as_str() {
        "force_step_n" => "df_n".into(),
        _ => name,
    })
}

/// What the adaptive controller executes: validated, clamped, with feasibility decided.
///
/// ```
/// use deligrasp_core::params::{Estimates, GraspParams};
/// // The paper's bag of rice: 1000 g at mu 0.5 needs 19.6 N; the MAGPIE has 16 N.
/// let rice = Estimates { mass_g: 1000.0, friction_coefficient: 0.5, k_n_per_m: 200.0, width_mm: 80.0, dx_mm: 5.0, ..Estimates::PICK };
/// let p = GraspParams::from_estimates(&rice, &Default::default(), &Default::default()).unwrap();
/// assert!(!p.feasible);
/// assert!((p.required_force_n - 19.62).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct GraspParams {
    /// Perceived width `w`: the aperture where the object is expected, mm.
    pub goal_aperture_mm: f64,
    /// Where closing starts: `w + 2 dx`, clamped to the gripper, mm.
    pub start_aperture_mm: f64,
    /// The force the physics asks for before clamping (`F_min`, or the override), N.
    pub required_force_n: f64,
    /// The contact force the controller closes until it exceeds, N.
    pub target_force_n: f64,
    /// Closing step per iteration, mm.
    pub dx_mm: f64,
    /// Force-limit increment per iteration, N.
    pub df_n: f64,
    /// The damping constant `c` the force step was derived with (kept so a controller
    /// can re-derive `dF` from a measured `k`).
    pub damping: f64,
    /// The smallest force step, N.
    #[serde(alias = "min_force_step_n")] // the old name: files written with it still load
    pub min_df_n: f64,
    /// Lift and hold (`true`) or check and open again (`false`).
    pub complete_grasp: bool,
    /// The gripper limits the plan was clamped to.
    pub limits: GripperLimits,
    /// `false` when the required force exceeds the gripper's maximum: nothing may move.
    pub feasible: bool,
    /// Every value changed to fit the gripper.
    pub clamps: Vec<Clamp>,
}

impl GraspParams {
    /// Checks parameters that did not come from [`GraspParams::from_estimates`] or
    /// [`GraspParams::from_direct`] (a run log, a file): the limits make sense and every
    /// value the controller uses is finite and in range. Names the field at fault.
    ///
    /// ```
    /// use deligrasp_core::params::{Estimates, GraspParams};
    /// let e = Estimates { mass_g: 6.0, friction_coefficient: 0.6, k_n_per_m: 60.0, width_mm: 20.0, dx_mm: 1.0, ..Estimates::PICK };
    /// let mut p = GraspParams::from_estimates(&e, &Default::default(), &Default::default()).unwrap();
    /// assert!(p.validate().is_ok());
    /// p.dx_mm = f64::NAN;
    /// assert_eq!(p.validate().unwrap_err().field, "dx_mm");
    /// ```
    pub fn validate(&self) -> Result<(), InputError> {
        self.limits.validate().map_err(|e| e.within("limits"))?;
        let (lo, hi) = (self.limits.min_aperture_mm, self.limits.max_aperture_mm);
        // (field, value, lowest, lowest excluded, highest, unit)
        for (field, value, low, open, high, unit) in [
            (
                "goal_aperture_mm",
                self.goal_aperture_mm,
                0.0,
                false,
                1e3,
                " mm",
            ),
            (
                "start_aperture_mm",
                self.start_aperture_mm,
                lo,
                false,
                hi,
                " mm",
            ),
            ("damping", self.damping, 0.0, false, 10.0, ""),
            ("min_df_n", self.min_df_n, 0.0, false, 10.0, " N"),
        ] {
            check_range(field, value, low, open, high, unit)?;
        }
        bounds::dx_mm(self.limits.min_dx_mm, hi).check("dx_mm", self.dx_mm)?;
        // Forces are only required finite: the controller caps what it sends, an
        // infeasible plan may ask for any force, and a stiff object makes any step.
        for (field, value) in [
            ("df_n", self.df_n),
            ("required_force_n", self.required_force_n),
            ("target_force_n", self.target_force_n),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(InputError::new(field, value, "a finite force >= 0 N"));
            }
        }
        Ok(())
    }

    /// Derives the controller's inputs from physical estimates:
    /// `F_min = m (g + a_lift) / mu` (or the override) and `dF = max(floor, c k dx)`.
    pub fn from_estimates(
        estimates: &Estimates,
        limits: &GripperLimits,
        constants: &PlanConstants,
    ) -> Result<Self, InputError> {
        limits.validate()?;
        constants.validate()?;
        estimates.validate(limits)?;
        let required_force_n = estimates.target_force_override_n.unwrap_or_else(|| {
            physics::f_min_n(
                estimates.mass_g,
                estimates.friction_coefficient,
                constants.lift_accel_m_per_s2,
            )
        });
        let raw_df_n = physics::df_n(constants.damping, estimates.k_n_per_m, estimates.dx_mm);
        Ok(Self::finish(
            required_force_n,
            raw_df_n,
            Geometry {
                dx_mm: estimates.dx_mm,
                width_mm: estimates.width_mm,
                width_uncertainty_mm: estimates.width_uncertainty_mm,
            },
            estimates.complete_grasp,
            limits,
            constants,
        ))
    }

    /// Takes `F_min`, `dF` and `dx` as given (the DeliGrasp-Direct ablation), with the same
    /// validation, clamping and feasibility as [`GraspParams::from_estimates`].
    pub fn from_direct(
        direct: &DirectEstimates,
        limits: &GripperLimits,
        constants: &PlanConstants,
    ) -> Result<Self, InputError> {
        limits.validate()?;
        constants.validate()?;
        bounds::FORCE_N.check("f_min_n", direct.f_min_n)?;
        bounds::FORCE_STEP_N.check("df_n", direct.df_n)?;
        validate_geometry(direct.width_mm, direct.dx_mm, limits)?;
        Ok(Self::finish(
            direct.f_min_n,
            direct.df_n,
            Geometry {
                dx_mm: direct.dx_mm,
                width_mm: direct.width_mm,
                width_uncertainty_mm: 0.0,
            },
            direct.complete_grasp,
            limits,
            constants,
        ))
    }

    /// The one place where forces and apertures are fitted to the gripper.
    fn finish(
        required_force_n: f64,
        raw_df_n: f64,
        geometry: Geometry,
        complete_grasp: bool,
        limits: &GripperLimits,
        constants: &PlanConstants,
    ) -> Self {
        let mut clamps = Vec::new();
        let mut clamp = |field: &str, from: f64, to: f64, reason: &str| {
            if from != to {
                clamps.push(Clamp {
                    field: field.to_string(),
                    from,
                    to,
                    reason: reason.to_string(),
                });
            }
            to
        };
        let feasible = required_force_n <= limits.max_force_n;
        let target_force_n = if required_force_n < limits.min_force_n {
            clamp(
                "target_force_n",
                required_force_n,
                limits.min_force_n,
                "below the gripper's smallest sensable force",
            )
        } else if !feasible {
            clamp(
                "target_force_n",
                required_force_n,
                limits.max_force_n,
                "above the gripper's maximum force: plan infeasible",
            )
        } else {
            required_force_n
        };
        let df_n = if raw_df_n < constants.min_df_n {
            clamp(
                "df_n",
                raw_df_n,
                constants.min_df_n,
                "below the smallest force step",
            )
        } else {
            raw_df_n
        };
        let Geometry {
            dx_mm,
            width_mm,
            width_uncertainty_mm,
        } = geometry;
        // Two steps of room, and the perceived width's uncertainty on top.
        let wanted_start_mm = width_mm + width_uncertainty_mm + 2.0 * dx_mm;
        let start_aperture_mm = clamp(
            "start_aperture_mm",
            wanted_start_mm,
            wanted_start_mm.min(limits.max_aperture_mm),
            "wider than the gripper opens",
        );
        Self {
            goal_aperture_mm: width_mm,
            start_aperture_mm,
            required_force_n,
            target_force_n,
            dx_mm,
            df_n,
            damping: constants.damping,
            min_df_n: constants.min_df_n,
            complete_grasp,
            limits: *limits,
            feasible,
            clamps,
        }
    }
}

/// The grasp's geometry as [`GraspParams::finish`] fits it to the gripper, mm.
struct Geometry {
    dx_mm: f64,
    width_mm: f64,
    width_uncertainty_mm: f64,
}

fn validate_geometry(width_mm: f64, dx_mm: f64, limits: &GripperLimits) -> Result<(), InputError> {
    bounds::width_mm(limits.min_aperture_mm, limits.max_aperture_mm).check("width_mm", width_mm)?;
    bounds::dx_mm(limits.min_dx_mm, limits.max_aperture_mm).check("dx_mm", dx_mm)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_start_opens_by_the_width_uncertainty_within_the_gripper() {
        let cup = Estimates {
            mass_g: 10.0,
            friction_coefficient: 0.4,
            k_n_per_m: 50.0,
            width_mm: 75.0,
            dx_mm: 5.0,
            ..Estimates::PICK
        };
        let (limits, constants) = (GripperLimits::default(), PlanConstants::default());
        let exact = GraspParams::from_estimates(&cup, &limits, &constants).unwrap();
        assert_eq!(exact.start_aperture_mm, 85.0);
        let seen = Estimates {
            width_uncertainty_mm: 1.5,
            ..cup.clone()
        };
        let p = GraspParams::from_estimates(&seen, &limits, &constants).unwrap();
        assert_eq!((p.start_aperture_mm, p.goal_aperture_mm), (86.5, 75.0));
        let wide = Estimates {
            width_uncertainty_mm: 30.0,
            ..cup.clone()
        };
        let p = GraspParams::from_estimates(&wide, &limits, &constants).unwrap();
        assert_eq!(p.start_aperture_mm, limits.max_aperture_mm);
        let bad = Estimates {
            width_uncertainty_mm: -1.0,
            ..cup
        };
        let e = GraspParams::from_estimates(&bad, &limits, &constants).unwrap_err();
        assert!(e.to_string().contains("width_uncertainty_mm"), "{e}");
    }

    #[test]
    fn a_clamp_logged_under_the_former_field_name_reads_as_the_current_one() {
        let old = r#"{"field": "force_step_n", "from": 0.005, "to": 0.01, "reason": "r"}"#;
        let clamp: Clamp = serde_json::from_str(old).unwrap();
        assert_eq!(clamp.field, "df_n");
        let new = r#"{"field": "target_force_n", "from": 0.1, "to": 0.15, "reason": "r"}"#;
        assert_eq!(
            serde_json::from_str::<Clamp>(new).unwrap().field,
            "target_force_n"
        );
    }

    fn params(mass_g: f64, mu: f64, k: f64, dx_mm: f64) -> GraspParams {
        let e = Estimates {
            mass_g,
            friction_coefficient: mu,
            k_n_per_m: k,
            width_mm: 50.0,
            dx_mm,
            ..Estimates::PICK
        };
        GraspParams::from_estimates(&e, &GripperLimits::magpie(), &PlanConstants::default())
            .unwrap()
    }

    #[test]
    fn every_derived_plan_passes_validate_and_corruption_is_named() {
        // A stiff object's step passes the force limit; an infeasible plan asks for
        // more than the gripper has. Both are plans a log may hold.
        let stiff = params(780.0, 0.5, 100_000.0, 2.0);
        assert!(stiff.df_n > stiff.limits.max_force_n);
        let infeasible = params(5000.0, 0.1, 1000.0, 1.0);
        assert!(!infeasible.feasible);
        for p in [stiff, infeasible, params(5.0, 0.5, 20.0, 2.0)] {
            assert_eq!(p.validate(), Ok(()));
        }
        let mut p = params(5.0, 0.5, 20.0, 2.0);
        p.target_force_n = f64::INFINITY;
        assert_eq!(p.validate().unwrap_err().field, "target_force_n");
        p.limits.min_force_n = f64::NAN;
        assert_eq!(p.validate().unwrap_err().field, "limits.min_force_n");
    }

    #[test]
    fn small_forces_are_clamped_and_reported() {
        let p = params(5.0, 0.5, 20.0, 2.0);
        assert!((p.required_force_n - 0.0981).abs() < 1e-9);
        assert_eq!(p.target_force_n, 0.15);
        assert_eq!(p.df_n, 0.01);
        let fields: Vec<_> = p.clamps.iter().map(|c| c.field.as_str()).collect();
        assert_eq!(fields, ["target_force_n", "df_n"]);
        assert!(p.feasible);
    }

    #[test]
    fn unclamped_values_pass_through() {
        let p = params(150.0, 0.8, 500.0, 2.0);
        assert!((p.target_force_n - 1.839375).abs() < 1e-9);
        assert!((p.df_n - 0.1).abs() < 1e-12);
        assert!(p.clamps.is_empty());
        assert_eq!(p.start_aperture_mm, 54.0);
    }

    #[test]
    fn lift_acceleration_raises_the_minimum_force() {
        let e = Estimates {
            mass_g: 100.0,
            friction_coefficient: 0.5,
            k_n_per_m: 100.0,
            width_mm: 50.0,
            dx_mm: 2.0,
            ..Estimates::PICK
        };
        let constants = PlanConstants {
            lift_accel_m_per_s2: 1.0,
            ..Default::default()
        };
        let p = GraspParams::from_estimates(&e, &GripperLimits::magpie(), &constants).unwrap();
        assert!((p.required_force_n - 0.1 * 10.81 / 0.5).abs() < 1e-9);
    }

    #[test]
    fn start_aperture_is_clamped_to_the_gripper() {
        let e = Estimates {
            mass_g: 10.0,
            friction_coefficient: 0.5,
            k_n_per_m: 100.0,
            width_mm: 104.0,
            dx_mm: 2.0,
            ..Estimates::PICK
        };
        let p =
            GraspParams::from_estimates(&e, &GripperLimits::magpie(), &Default::default()).unwrap();
        assert_eq!(p.start_aperture_mm, 105.0);
        assert_eq!(p.clamps[0].field, "start_aperture_mm");
    }

    #[test]
    fn bad_values_name_their_field() {
        let limits = GripperLimits::magpie();
        let ok = Estimates {
            mass_g: 5.0,
            friction_coefficient: 0.5,
            k_n_per_m: 100.0,
            width_mm: 20.0,
            dx_mm: 2.0,
            ..Estimates::PICK
        };
        let cases = [
            (
                Estimates {
                    mass_g: 0.0,
                    ..ok.clone()
                },
                "mass_g",
            ),
            (
                Estimates {
                    mass_g: f64::NAN,
                    ..ok.clone()
                },
                "mass_g",
            ),
            (
                Estimates {
                    friction_coefficient: 0.0,
                    ..ok.clone()
                },
                "friction_coefficient",
            ),
            (
                Estimates {
                    friction_coefficient: 2.5,
                    ..ok.clone()
                },
                "friction_coefficient",
            ),
            (
                Estimates {
                    k_n_per_m: -1.0,
                    ..ok.clone()
                },
                "k_n_per_m",
            ),
            (
                Estimates {
                    width_mm: 120.0,
                    ..ok.clone()
                },
                "width_mm",
            ),
            (
                Estimates {
                    width_mm: 0.5,
                    ..ok.clone()
                },
                "width_mm",
            ),
            (
                Estimates {
                    dx_mm: 0.0,
                    ..ok.clone()
                },
                "dx_mm",
            ),
            (
                Estimates {
                    dx_mm: f64::INFINITY,
                    ..ok.clone()
                },
                "dx_mm",
            ),
        ];
        for (e, field) in cases {
            let err = GraspParams::from_estimates(&e, &limits, &Default::default()).unwrap_err();
            assert_eq!(err.field, field, "{e:?}");
            assert!(err.to_string().contains(field));
        }
    }

    #[test]
    fn a_step_too_small_to_move_a_servo_makes_no_plan() {
        // 1e-30 mm and 4.9e-38 mm were "feasible" plans whose grasp the step guard ended.
        let limits = GripperLimits::magpie();
        for dx_mm in [1e-30, 4.9e-38, 0.3, 0.469] {
            let e = Estimates {
                mass_g: 150.0,
                friction_coefficient: 0.8,
                k_n_per_m: 500.0,
                width_mm: 45.0,
                dx_mm,
                ..Estimates::PICK
            };
            let err = GraspParams::from_estimates(&e, &limits, &Default::default()).unwrap_err();
            assert_eq!(err.field, "dx_mm");
            assert!(err.to_string().contains("[0.47, 105) mm"), "{err}");
        }
        let e = Estimates {
            mass_g: 150.0,
            friction_coefficient: 0.8,
            k_n_per_m: 500.0,
            width_mm: 45.0,
            dx_mm: 0.47,
            ..Estimates::PICK
        };
        assert!(GraspParams::from_estimates(&e, &limits, &Default::default()).is_ok());
    }

    #[test]
    fn direct_plans_use_the_same_clamps() {
        let d = DirectEstimates {
            f_min_n: 0.1,
            df_n: 0.005,
            dx_mm: 1.0,
            width_mm: 20.0,
            complete_grasp: true,
        };
        let p =
            GraspParams::from_direct(&d, &GripperLimits::magpie(), &Default::default()).unwrap();
        assert_eq!((p.target_force_n, p.df_n), (0.15, 0.01));
        assert_eq!(p.clamps.len(), 2);
    }
}
