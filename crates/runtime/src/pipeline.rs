//! One grasp, end to end: from a description to estimates, to controller inputs, to a
//! strategy run on a gripper.

use deligrasp_core::baselines::Baseline;
use deligrasp_core::catalog::{self, CatalogObject};
use deligrasp_core::controller::{run_adaptive_observed, GraspReport, Observer};
use deligrasp_core::params::{DirectEstimates, EstimateOverrides, Estimates, GraspParams};
use deligrasp_core::sim::{SimGripper, SimObject};
use deligrasp_core::{bounds, Gripper, GripperLimits, InputError};
use serde::Serialize;

use crate::config::Config;
use crate::reference;
use crate::strategy::{Improvements, Strategy};
use crate::Error;

/// Closing step used when the user gives estimates without one, mm.
pub const DEFAULT_DX_MM: f64 = 2.0;

/// What the user asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspRequest {
    /// The object, in words (`raspberry`, `paper cup filled with water`).
    pub description: String,
    /// What to do with it: `pick` lifts and holds; `check` or `inspect` closes to the
    /// force and opens again.
    pub verb: String,
    /// Perceived width, mm; defaults to the catalog's width.
    pub width_mm: Option<f64>,
    /// How far the perceived width may be off, mm (perception's
    /// `width_uncertainty_mm`): the fingers start that much wider. `None`: 0.
    pub width_uncertainty_mm: Option<f64>,
    /// Which catalog object to simulate, when it differs from the description.
    pub object: Option<String>,
    /// The user's estimates, each over the planned one.
    pub overrides: EstimateOverrides,
    /// Which strategy to run.
    pub strategy: Strategy,
}

impl GraspRequest {
    /// A DeliGrasp `pick` of `description` with everything else defaulted.
    pub fn new(description: &str) -> Self {
        Self {
            description: description.to_string(),
            verb: "pick".to_string(),
            width_mm: None,
            width_uncertainty_mm: None,
            object: None,
            overrides: EstimateOverrides::default(),
            strategy: Strategy::DG,
        }
    }

    /// Checks every number the user gave against its range ([`deligrasp_core::bounds`],
    /// the ranges an LLM's answer is held to too), before any prompt is built or anything
    /// moves. `plan`, `grasp` and the Python API all come through here.
    ///
    /// # Errors
    /// The first value out of range: its field (`width_mm`), the value and the range.
    ///
    /// ```
    /// let mut request = deligrasp_runtime::pipeline::GraspRequest::new("raspberry");
    /// request.width_mm = Some(f64::NAN);
    /// let e = request.validate(&Default::default()).unwrap_err();
    /// assert_eq!(e.to_string(), "invalid width_mm: NaN (expected a number in [1, 105] mm)");
    /// ```
    pub fn validate(&self, limits: &GripperLimits) -> Result<(), InputError> {
        if let Some(w) = self.width_mm {
            bounds::width_mm(limits.min_aperture_mm, limits.max_aperture_mm)
                .check("width_mm", w)?;
        }
        self.overrides.validate(limits)
    }
}

/// Where the estimates came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimateSource {
    /// The paper's DG estimates for a catalog object.
    Reference,
    /// Given by the user.
    User,
    /// The paper's estimates with some values given by the user.
    ReferenceAndUser,
    /// The property cache (an earlier LLM answer).
    Cache,
    /// The LLM, asked for this grasp.
    Llm,
    /// The cache or the LLM, with some values given by the user.
    PlannerAndUser,
}

/// A request turned into what the controller executes, and what to simulate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Planned {
    /// The object description.
    pub description: String,
    /// The grasp verb.
    pub verb: String,
    /// The strategy's name.
    pub strategy: String,
    /// The estimates used.
    pub estimates: Estimates,
    /// Where they came from.
    pub source: EstimateSource,
    /// The controller's inputs.
    pub params: GraspParams,
    /// The object a simulated run grasps.
    pub sim_object: SimObject,
    /// Catalog id of the described object, if it is one.
    pub catalog_id: Option<u32>,
    /// The LLM exchange behind the estimates, when an LLM was asked.
    #[serde(skip)]
    pub llm: Option<crate::planning::LlmExchange>,
    /// What planning noticed (a corrupt cache file, an ignored field of the answer), for
    /// the caller to show.
    #[serde(skip)]
    pub warnings: Vec<String>,
    #[serde(skip)]
    strategy_kind: Strategy,
}

/// `true` for verbs that ask to feel the object rather than pick it up.
///
/// ```
/// assert!(deligrasp_runtime::pipeline::is_check_verb("check ripeness"));
/// assert!(!deligrasp_runtime::pipeline::is_check_verb("pick"));
/// ```
pub fn is_check_verb(verb: &str) -> bool {
    deligrasp_planner::is_check_verb(verb)
}

fn catalog_object(name: &str) -> Result<&'static CatalogObject, Error> {
    catalog::find(name).ok_or_else(|| Error::UnknownObject {
        description: name.to_string(),
        known: catalog::known_descriptions(),
    })
}

/// Builds estimates and controller inputs for a request.
pub fn plan(request: &GraspRequest, config: &Config) -> Result<Planned, Error> {
    plan_with(request, config, deligrasp_planner::CachePolicy::default())
}

/// [`plan`] without ever asking an LLM, even one `config` names: estimates come from the
/// request, the catalog's seeds and the property cache (keyed by the configured model)
/// only. `replay --verify` re-plans this way.
///
/// # Errors
/// As [`plan`]; a request only an LLM could answer is [`Error::Missing`].
pub fn plan_offline(request: &GraspRequest, config: &Config) -> Result<Planned, Error> {
    let policy = deligrasp_planner::CachePolicy {
        offline: true,
        ..Default::default()
    };
    plan_with(request, config, policy)
}

fn plan_with(
    request: &GraspRequest,
    config: &Config,
    policy: deligrasp_planner::CachePolicy,
) -> Result<Planned, Error> {
    config.validate()?;
    request.validate(&config.gripper)?;
    let found = reference::lookup(&request.description);
    // Estimates come through the planning path (the property cache, seeded with the
    // paper's estimates for the catalog's objects; then the LLM when one is configured),
    // unless the user gave all three for an object the catalog does not know.
    let estimated = match found {
        None if request.overrides.gives_properties() => None,
        _ => Some(crate::planning::estimate_for_request(
            request, config, policy,
        )?),
    };
    let described = found.map(|(o, _)| o);
    let simulated = match &request.object {
        Some(name) => Some(catalog_object(name)?),
        None => described,
    };
    let planned = estimated.as_ref().map(|e| &e.estimates);
    let width_mm = grasp_width_mm(request, described.or(simulated), planned)?;
    let estimates = Estimates {
        width_mm,
        width_uncertainty_mm: request.width_uncertainty_mm.unwrap_or(0.0),
        ..base_estimates(request, planned)?.merge(&request.overrides)
    };
    let catalog_id = described.or(simulated).map(|o| o.id);
    let params = params_for(request, &estimates, catalog_id, config)?;
    let sim_object = match simulated {
        Some(o) => o.sim_object(),
        // Nothing known beyond the user's estimates: simulate an object that matches them.
        None => SimObject {
            name: request.description.to_string(),
            width_mm,
            mass_g: estimates.mass_g,
            k_n_per_m: estimates.k_n_per_m,
            friction_coefficient: estimates.friction_coefficient,
            ..SimObject::PLAIN
        },
    };
    sim_object.validate()?;
    Ok(Planned {
        description: request.description.clone(),
        verb: request.verb.clone(),
        strategy: request.strategy.name().to_string(),
        estimates,
        source: estimated.as_ref().map_or(EstimateSource::User, |e| {
            planned_source(e.source, !request.overrides.is_empty())
        }),
        params,
        sim_object,
        catalog_id: described.map(|o| o.id),
        llm: estimated.as_ref().and_then(|e| e.llm.clone()),
        warnings: estimated.map(|e| e.warnings).unwrap_or_default(),
        strategy_kind: request.strategy,
    })
}

/// What the user's estimates are merged over: the planned ones, or for an object nothing
/// else knows a base that only a complete set of the user's fills (its numbers are NaN).
fn base_estimates(request: &GraspRequest, planned: Option<&Estimates>) -> Result<Estimates, Error> {
    match planned {
        Some(e) => Ok(e.clone()),
        None if request.overrides.gives_properties() => Ok(Estimates {
            dx_mm: DEFAULT_DX_MM,
            complete_grasp: !is_check_verb(&request.verb),
            ..Estimates::PICK
        }),
        None => Err(Error::UnknownObject {
            description: request.description.clone(),
            known: catalog::known_descriptions(),
        }),
    }
}

/// Where a plan's estimates came from, given the planner's source and whether the user
/// overrode any of them.
fn planned_source(source: deligrasp_planner::PlanSource, with_user: bool) -> EstimateSource {
    use deligrasp_planner::PlanSource;
    match (source, with_user) {
        (PlanSource::Seed, false) => EstimateSource::Reference,
        (PlanSource::Seed, true) => EstimateSource::ReferenceAndUser,
        (PlanSource::Cache, false) => EstimateSource::Cache,
        (PlanSource::Llm | PlanSource::ResponseFile, false) => EstimateSource::Llm,
        (_, true) => EstimateSource::PlannerAndUser,
    }
}

/// The width to grasp across: the user's, else the catalog object's, else the planned
/// goal aperture.
fn grasp_width_mm(
    request: &GraspRequest,
    object: Option<&CatalogObject>,
    planned: Option<&Estimates>,
) -> Result<f64, Error> {
    match (request.width_mm, object, planned) {
        (Some(w), _, _) => Ok(w),
        (None, Some(o), _) => Ok(o.width_mm),
        (None, None, Some(e)) => Ok(e.width_mm),
        (None, None, None) => Err(Error::Missing {
            field: "<width_mm>",
            hint: "the object's width is unknown; measure it or give <width_mm>".into(),
        }),
    }
}

/// The controller's inputs for the request's strategy: from the estimates, or for
/// DG-Direct from the paper's stated forces for the catalog object `catalog_id`.
fn params_for(
    request: &GraspRequest,
    estimates: &Estimates,
    catalog_id: Option<u32>,
    config: &Config,
) -> Result<GraspParams, Error> {
    let improvements = match request.strategy {
        Strategy::DgDirect => {
            let direct = catalog_id
                .and_then(reference::lookup_direct)
                .ok_or_else(|| Error::Missing {
                    field: "dg_direct inputs",
                    hint: "DG-Direct forces are known only for the catalog's objects".into(),
                })?;
            let direct = DirectEstimates {
                f_min_n: direct.f_min_n,
                df_n: direct.df_n,
                dx_mm: request.overrides.dx_mm.unwrap_or(direct.dx_mm),
                width_mm: estimates.width_mm,
                complete_grasp: estimates.complete_grasp,
            };
            return Ok(GraspParams::from_direct(
                &direct,
                &config.gripper,
                &config.plan,
            )?);
        }
        Strategy::Dg(improvements) => improvements,
        Strategy::Baseline(_) => Improvements::NONE,
    };
    let lift_accel = config.controller.lift.accel_m_per_s2;
    let constants = improvements.constants(&config.plan, lift_accel);
    Ok(GraspParams::from_estimates(
        estimates,
        &config.gripper,
        &constants,
    )?)
}

impl Planned {
    /// The strategy to run.
    pub fn strategy_kind(&self) -> Strategy {
        self.strategy_kind
    }
}

/// The report of a plan that real hardware must not start: an adaptive plan (dg,
/// dg_direct) that needs more force than the gripper has. On hardware this holds
/// whatever `controller.refuse_infeasible` says (that switch is the benchmark's
/// ablation, for the simulator); `None`: the plan may run.
pub fn refused_on_hardware(planned: &Planned) -> Option<GraspReport> {
    let adaptive = planned.strategy_kind.is_adaptive();
    (adaptive && !planned.params.feasible).then(|| {
        GraspReport::infeasible(
            &planned.strategy,
            planned.params.required_force_n,
            planned.params.limits.max_force_n,
        )
    })
}

/// Runs the planned strategy on any gripper.
pub fn run<G: Gripper>(
    planned: &Planned,
    gripper: &mut G,
    config: &Config,
    observer: &mut dyn Observer,
) -> Result<GraspReport, Error> {
    let result = match planned.strategy_kind {
        Strategy::Baseline(b) => run_baseline(b, planned, gripper, config, observer),
        adaptive => run_adaptive_observed(
            gripper,
            &planned.params,
            &adaptive.controller(&config.controller),
            observer,
            &planned.strategy,
        )
        .map_err(Error::from),
    };
    match result {
        // A fault or an interruption: leave the gripper safe. The original error is what
        // the user needs to see; a failure to reach safety is added to it.
        Err(cause) => match gripper.make_safe() {
            Ok(()) => Err(cause),
            Err(safe_state) => Err(Error::Unsafe {
                cause: Box::new(cause),
                safe_state,
            }),
        },
        ok => ok,
    }
}

/// [`run`] on a gripper the caller will not watch over afterwards (a process about to
/// exit): however the run ends, with a report or an error, the gripper is left as its
/// [`Gripper::make_safe`] says (on the MAGPIE, the calibration's `on_fault`).
///
/// # Errors
/// As [`run`]; [`Error::NotLeftSafe`] (with the report) when the grasp ended but the
/// safe state was not reached.
pub fn run_and_leave_safe<G: Gripper>(
    planned: &Planned,
    gripper: &mut G,
    config: &Config,
    observer: &mut dyn Observer,
) -> Result<GraspReport, Error> {
    // On an error, `run` has already made the gripper safe.
    let report = run(planned, gripper, config, observer)?;
    match gripper.make_safe() {
        Ok(()) => Ok(report),
        Err(safe_state) => Err(Error::NotLeftSafe {
            report: Box::new(report),
            safe_state,
        }),
    }
}

fn run_baseline<G: Gripper>(
    baseline: Baseline,
    planned: &Planned,
    gripper: &mut G,
    config: &Config,
    observer: &mut dyn Observer,
) -> Result<GraspReport, Error> {
    Ok(baseline.run_observed(
        gripper,
        planned.params.goal_aperture_mm,
        &config.gripper,
        &config.controller,
        observer,
    )?)
}

/// Runs the planned strategy on a simulated MAGPIE holding the planned object.
pub fn run_sim(
    planned: &Planned,
    config: &Config,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<GraspReport, Error> {
    run(
        planned,
        &mut sim_gripper(planned, config, seed),
        config,
        observer,
    )
}

/// The simulated MAGPIE holding the planned object, keeping to the limits in effect.
pub fn sim_gripper(planned: &Planned, config: &Config, seed: u64) -> SimGripper {
    SimGripper::new(planned.sim_object.clone(), config.sim, seed).with_limits(config.gripper)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_estimates_for_catalog_objects() {
        let p = plan(&GraspRequest::new("Raspberry"), &Config::default()).unwrap();
        assert_eq!(p.source, EstimateSource::Reference);
        assert_eq!(p.estimates.mass_g, 5.0);
        assert_eq!(p.params.goal_aperture_mm, 20.0);
        assert_eq!(p.catalog_id, Some(4));
    }

    #[test]
    fn user_values_override_the_reference() {
        let mut r = GraspRequest::new("raspberry");
        r.overrides.mass_g = Some(7.0);
        let p = plan(&r, &Config::default()).unwrap();
        assert_eq!(p.source, EstimateSource::ReferenceAndUser);
        assert_eq!(
            (p.estimates.mass_g, p.estimates.friction_coefficient),
            (7.0, 0.8)
        );
    }

    #[test]
    fn unknown_objects_need_all_three_estimates_and_a_width() {
        let mut r = GraspRequest::new("grand piano");
        let err = plan(&r, &Config::default()).unwrap_err().to_string();
        assert!(
            err.contains("<mass_g>") && err.contains("raspberry"),
            "{err}"
        );
        r.overrides.mass_g = Some(100.0);
        r.overrides.friction_coefficient = Some(0.5);
        assert!(plan(&r, &Config::default())
            .unwrap_err()
            .to_string()
            .contains("<k_n_per_m>"));
        r.overrides.k_n_per_m = Some(500.0);
        assert!(plan(&r, &Config::default())
            .unwrap_err()
            .to_string()
            .contains("<width_mm>"));
        r.width_mm = Some(40.0);
        let p = plan(&r, &Config::default()).unwrap();
        assert_eq!(p.source, EstimateSource::User);
        assert_eq!(p.sim_object.width_mm, 40.0);
    }

    #[test]
    fn check_verbs_make_incomplete_grasps() {
        let mut r = GraspRequest::new("avocado");
        r.verb = "check ripeness".into();
        let p = plan(&r, &Config::default()).unwrap();
        assert!(!p.params.complete_grasp);
    }

    #[test]
    fn dg_direct_uses_the_stated_forces() {
        let mut r = GraspRequest::new("cup of water");
        r.strategy = Strategy::DgDirect;
        let p = plan(&r, &Config::default()).unwrap();
        assert_eq!(
            (p.params.target_force_n, p.params.df_n, p.params.dx_mm),
            (3.0, 1.0, 5.0)
        );
    }
}
