//! Re-verifying a recorded run: the checks behind `deligrasp replay --verify`.
//!
//! [`verify_run`] re-runs the recorded controller on the recorded samples (a
//! [`replay::ReplayGripper`]) and, for a simulated run, re-simulates it from the recorded
//! seed, config and object, re-planning too when that needs no LLM. It never reaches the
//! network, whatever the recorded config names. The CLI prints what it finds.

use std::path::Path;

use deligrasp_core::controller::{run_adaptive_observed, ControllerConfig, GraspReport};
use deligrasp_log::replay::{self, Extent, SequencedObserver, Verification};
use deligrasp_log::Run;

use crate::config::Config;
use crate::pipeline::{self, GraspRequest};
use crate::strategy::Strategy;
use crate::Error;

fn bad(path: &Path, message: String) -> Error {
    Error::Log(format!("{}: {message}", path.display()))
}

fn recorded_config(run: &Run, file: &Path) -> Result<Config, Error> {
    let meta = run
        .metadata
        .as_ref()
        .ok_or_else(|| bad(file, "no run metadata: cannot verify".into()))?;
    let config: Config = deligrasp_log::json::from_value(meta.config.clone())
        .map_err(|e| bad(file, format!("recorded config: {e}")))?;
    // A damaged or hand-edited log must not drive the simulator with values no config
    // file could give it.
    config
        .validate()
        .map_err(|e| bad(file, format!("recorded config: {e}")))?;
    if let Some(plan) = &run.plan {
        plan.params
            .validate()
            .map_err(|e| bad(file, format!("recorded plan: {e}")))?;
    }
    Ok(config)
}

/// Runs the recorded strategy with the recorded plan on `gripper`.
fn rerun<G: deligrasp_core::Gripper>(
    run: &Run,
    config: &Config,
    gripper: &mut G,
    observer: &mut dyn deligrasp_core::controller::Observer,
) -> Result<GraspReport, deligrasp_core::GripperError> {
    let (strategy, params) = match &run.plan {
        Some(p) => (p.strategy.parse().unwrap_or(Strategy::DG), &p.params),
        None => {
            return Err(deligrasp_core::GripperError::InvalidCommand(
                "the recording has no plan".into(),
            ))
        }
    };
    let controller: &ControllerConfig = &config.controller;
    match strategy {
        Strategy::Baseline(b) => b.run_observed(
            gripper,
            params.goal_aperture_mm,
            &config.gripper,
            controller,
            observer,
        ),
        adaptive => {
            let controller = adaptive.controller(controller);
            run_adaptive_observed(gripper, params, &controller, observer, adaptive.name())
        }
    }
}

/// Every check `--verify` makes, by name (`recorded samples`, `re-simulation`); an error
/// when the run cannot be verified at all (no metadata, a recorded config or plan no
/// config file could give).
pub fn verify_run(run: &Run, file: &Path) -> Result<Vec<(&'static str, Verification)>, Error> {
    let config = recorded_config(run, file)?;
    let mut checks = vec![(
        "recorded samples",
        replay::verify(run, |g, o| rerun(run, &config, g, o)),
    )];
    let meta = run.metadata.as_ref();
    if let (Some(seed), Some(object)) = (
        meta.and_then(|m| m.seed),
        meta.and_then(|m| m.sim_object.clone()),
    ) {
        object
            .validate()
            .map_err(|e| bad(file, format!("recorded sim object: {e}")))?;
        checks.push(("re-simulation", resimulate(run, &config, seed, object)));
    }
    Ok(checks)
}

/// Re-runs the simulation from the recorded seed, config, request and object and
/// compares everything: plan, commands, samples, steps and report; for an interrupted
/// run, up to where its recording ends.
fn resimulate(
    run: &Run,
    config: &Config,
    seed: u64,
    object: deligrasp_core::sim::SimObject,
) -> Verification {
    let mut config = config.clone();
    config.sim.realtime = false;
    let extent = Extent::of(run);
    let mut seen = SequencedObserver::default();
    let mut sim = deligrasp_core::sim::SimGripper::new(object, config.sim, seed);
    // On the simulated arm, unless the run was recorded before the simulator set
    // objects down (its report says so).
    let recorded_without_set_down = run
        .outcome
        .as_ref()
        .and_then(|o| o.report.as_ref())
        .is_some_and(|r| r.lifted && !r.set_down);
    let result = if recorded_without_set_down {
        rerun(run, &config, &mut sim, &mut seen)
    } else {
        let arm = sim.mount();
        let mut mounted = deligrasp_core::arm::Mounted::new(sim, arm);
        rerun(run, &config, &mut mounted, &mut seen)
    };
    let difference = replan_difference(run, &config)
        .or_else(|| seen.command_difference(&run.commands, extent))
        .or_else(|| {
            seen.sample_difference(&run.samples, extent)
                .map(|d| format!("samples (recorded vs re-simulated): {d}"))
        })
        .or_else(|| match extent {
            Extent::Complete => resimulated_report_difference(run, &result),
            Extent::Interrupted { .. } => seen.step_difference(&run.steps, extent),
        });
    Verification {
        commands_recorded: run.commands.len(),
        commands_replayed: seen.seen.commands.len(),
        samples_recorded: run.samples.len(),
        samples_used: seen.seen.samples.len(),
        first_difference: difference,
        recorded_until_s: replay::recorded_until(run, extent),
    }
}

/// Re-plans the recorded request, when it is there and needs no LLM, and compares the
/// plan with the recorded one.
fn replan_difference(run: &Run, config: &Config) -> Option<String> {
    let r = &run.metadata.as_ref()?.request;
    let s = |k: &str| r.get(k).and_then(|v| v.as_str()).map(str::to_string);
    let f = |k: &str| r.get(k).and_then(|v| v.as_f64());
    let request = GraspRequest {
        description: s("description")?,
        verb: s("verb")?,
        width_mm: f("width_mm"),
        width_uncertainty_mm: f("width_uncertainty_mm"),
        object: s("object"),
        overrides: serde_json::from_value(r.clone()).ok()?,
        strategy: s("strategy")?.parse().ok()?,
    };
    let plan = run.plan.as_ref()?;
    // Verifying a file never reaches out to the network: re-plan without asking the LLM
    // the recorded config names (its model still keys the cache). A request that cannot
    // be planned that way (an LLM answer not in this machine's cache) is not a
    // difference: the recorded plan is still re-run.
    let replanned = pipeline::plan_offline(&request, config).ok()?;
    let a = deligrasp_log::json::to_value(&plan.params).unwrap_or_default();
    let b = deligrasp_log::json::to_value(&replanned.params).unwrap_or_default();
    replay::first_json_difference(&a, &b).map(|d| format!("plan (recorded vs re-planned): {d}"))
}

/// How a complete run's recorded report differs from the re-simulation's.
fn resimulated_report_difference(
    run: &Run,
    result: &Result<GraspReport, deligrasp_core::GripperError>,
) -> Option<String> {
    let recorded = run.outcome.as_ref().and_then(|o| o.report.as_ref());
    match (recorded, result) {
        (Some(a), Ok(b)) => {
            let a = deligrasp_log::json::to_value(a).unwrap_or_default();
            let b = deligrasp_log::json::to_value(b).unwrap_or_default();
            replay::first_json_difference(&a, &b)
                .map(|d| format!("report (recorded vs re-simulated): {d}"))
        }
        (None, Ok(_)) => Some(
            "the recorded run ended without a report; the re-simulation finished with one".into(),
        ),
        (_, Err(e)) => Some(format!("the re-simulation failed: {e}")),
    }
}
