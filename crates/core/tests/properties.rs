//! Safety properties of every grasp strategy (DeliGrasp, DeliGrasp-Direct and each of the
//! paper's baselines) over random plans, objects, servos (ideal, or compliant as the
//! MAGPIE's are) and gripper limits (the MAGPIE's, or narrower as a configuration may set
//! them): every run terminates; no command exceeds the limits in effect (force at most the
//! maximum, aperture within the range) or carries a number that is not finite; the outcome
//! is one of the report's kinds, infeasible only for a refused plan that moved nothing.
//! The adaptive controller also stays within its step bound and never opens while closing.
//!
//! Each case runs all eight strategies on one random setting: 8 cases (64 grasps) by
//! default, `PROPTEST_CASES=N` for more.

use deligrasp_core::baselines::Baseline;
use deligrasp_core::controller::{
    run_adaptive_observed, ControllerConfig, GraspReport, Observer, Outcome, Phase,
};
use deligrasp_core::params::{DirectEstimates, Estimates, GraspParams, PlanConstants};
use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
use deligrasp_core::{GripperCommand, GripperLimits};
use proptest::prelude::*;

/// The paper's baselines, each run as its own strategy.
const BASELINES: [Baseline; 6] = [
    Baseline::IN_PLACE_10N,
    Baseline::IN_PLACE_2N,
    Baseline::IN_MOTION_1_5N,
    Baseline::IN_MOTION_0_5N,
    Baseline::Visual,
    Baseline::ForceLimited,
];

/// The names [`Outcome::name`] gives: the report's kinds.
const OUTCOME_KINDS: [&str; 6] = [
    "held",
    "checked",
    "slipped",
    "damaged",
    "infeasible",
    "aborted",
];

#[derive(Default)]
struct Commands(Vec<(Phase, GripperCommand)>);

impl Observer for Commands {
    fn command(&mut self, phase: Phase, command: &GripperCommand, _t_s: f64) {
        self.0.push((phase, *command));
    }
}

/// The MAGPIE's limits, or narrower ones (max force below 16 N, max aperture below 105
/// mm, a larger min aperture), as a configuration may set them.
fn limits() -> impl Strategy<Value = GripperLimits> {
    (any::<bool>(), 0.5f64..15.9, 20.0f64..104.9, 1.0f64..4.0).prop_map(
        |(lowered, max_force_n, max_aperture_mm, min_aperture_mm)| {
            let magpie = GripperLimits::magpie();
            if !lowered {
                return magpie;
            }
            GripperLimits {
                max_force_n,
                max_aperture_mm,
                min_aperture_mm,
                default_force_n: magpie.default_force_n.min(max_force_n),
                ..magpie
            }
        },
    )
}

/// Ideal servos (the benchmark's) or the MAGPIE's compliance: margin 1, slope 32.
fn sim_config() -> impl Strategy<Value = SimConfig> {
    any::<bool>().prop_map(|compliant| {
        let mut config = SimConfig::default();
        if compliant {
            config.compliance_margin = 1.0;
            config.compliance_slope = 32.0;
        }
        config
    })
}

/// Estimates for `limits`: a mass from 0.1 g to 5 kg (log-uniform, so that most plans
/// are feasible), and a width anywhere in the aperture range (as a share of it).
fn estimates() -> impl Strategy<Value = (f64, f64, f64, f64, f64, bool)> {
    (
        (-1.0f64..3.7).prop_map(|log_g| 10f64.powf(log_g)),
        0.05f64..2.0,
        1.0f64..20_000.0,
        0.0f64..1.0,
        // A step finer than the servo can make is refused before planning (bounds).
        GripperLimits::magpie().min_dx_mm..10.0,
        any::<bool>(),
    )
}

fn objects() -> impl Strategy<Value = SimObject> {
    (
        0.5f64..110.0,
        0.1f64..3000.0,
        5.0f64..20_000.0,
        0.05f64..1.5,
        0.1f64..40.0,
        0.0f64..0.5,
    )
        .prop_map(|(w, m, k, mu, damage, taper)| {
            let mut o = SimObject {
                name: "random".to_string(),
                width_mm: w,
                mass_g: m,
                k_n_per_m: k,
                friction_coefficient: mu,
                ..SimObject::PLAIN
            };
            o.damage_force_n = damage;
            o.taper = taper;
            o
        })
}

/// One strategy's run: its report and every command it sent.
struct Run {
    strategy: String,
    report: GraspReport,
    commands: Vec<(Phase, GripperCommand)>,
    /// The adaptive controller's plan (`None` for a baseline).
    params: Option<GraspParams>,
}

/// Runs every strategy on a fresh simulator with the same object, servos and seed.
fn run_every_strategy(
    estimates: &Estimates,
    direct: &DirectEstimates,
    limits: &GripperLimits,
    config: &ControllerConfig,
    sim: impl Fn() -> SimGripper,
) -> Vec<Run> {
    let constants = PlanConstants::default();
    let plans = [
        (
            "dg",
            GraspParams::from_estimates(estimates, limits, &constants),
        ),
        (
            "dg_direct",
            GraspParams::from_direct(direct, limits, &constants),
        ),
    ];
    let mut runs = Vec::new();
    for (name, params) in plans {
        let params = params.unwrap();
        let mut seen = Commands::default();
        let report = run_adaptive_observed(&mut sim(), &params, config, &mut seen, name).unwrap();
        runs.push(Run {
            strategy: name.into(),
            report,
            commands: seen.0,
            params: Some(params),
        });
    }
    for baseline in BASELINES {
        let mut seen = Commands::default();
        let report = baseline
            .run_observed(&mut sim(), estimates.width_mm, limits, config, &mut seen)
            .unwrap();
        runs.push(Run {
            strategy: baseline.name(),
            report,
            commands: seen.0,
            params: None,
        });
    }
    runs
}

/// The properties every strategy keeps.
fn check_safe(run: &Run, limits: &GripperLimits) -> Result<(), TestCaseError> {
    let name = &run.strategy;
    prop_assert!(
        OUTCOME_KINDS.contains(&run.report.outcome.name()),
        "{name}: {:?}",
        run.report.outcome
    );
    let refused = run.params.as_ref().is_some_and(|p| !p.feasible);
    prop_assert_eq!(
        matches!(run.report.outcome, Outcome::Infeasible { .. }),
        refused,
        "{}: {:?}",
        name,
        run.report.outcome
    );
    if refused {
        prop_assert!(run.commands.is_empty(), "{name}: an infeasible plan moved");
    }
    for (phase, c) in &run.commands {
        prop_assert!(
            c.force_limit_n.is_finite() && c.aperture_mm.is_finite(),
            "{name} {phase:?}: {c:?}"
        );
        prop_assert!(
            c.force_limit_n <= limits.max_force_n + 1e-12,
            "{name} {phase:?}: force {} > {}",
            c.force_limit_n,
            limits.max_force_n
        );
        prop_assert!(
            c.aperture_mm >= limits.min_aperture_mm - 1e-12
                && c.aperture_mm <= limits.max_aperture_mm + 1e-12,
            "{name} {phase:?}: aperture {} outside {}..{}",
            c.aperture_mm,
            limits.min_aperture_mm,
            limits.max_aperture_mm
        );
    }
    prop_assert!(run.report.timings.total_s.is_finite() || refused, "{name}");
    Ok(())
}

/// The adaptive controller's own: the step bound, and no opening while closing.
fn check_adaptive(run: &Run, max_steps: u32) -> Result<(), TestCaseError> {
    let closing_steps = run
        .report
        .steps
        .iter()
        .filter(|s| s.phase == Phase::Close)
        .count();
    prop_assert!(closing_steps <= max_steps as usize, "{}", run.strategy);
    let closing: Vec<f64> = run
        .commands
        .iter()
        .take_while(|(p, _)| matches!(p, Phase::Approach | Phase::Close))
        .map(|(_, c)| c.aperture_mm)
        .collect();
    prop_assert!(
        closing.windows(2).all(|w| w[1] <= w[0]),
        "{}: opened while closing: {closing:?}",
        run.strategy
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(8)
    ))]

    #[test]
    fn every_strategy_is_bounded_and_safe(
        limits in limits(),
        (m, mu, k, width_share, dx, complete) in estimates(),
        (f_min_n, df_n) in ((-2.0f64..1.5).prop_map(|log_n| 10f64.powf(log_n)), 0.001f64..2.0),
        object in objects(),
        sim_config in sim_config(),
        seed in any::<u64>(),
        max_steps in 1u32..200,
    ) {
        let width_mm = limits.min_aperture_mm
            + width_share * (limits.max_aperture_mm - limits.min_aperture_mm);
        let dx_mm = dx.min(limits.max_aperture_mm);
        let mut e = Estimates { mass_g: m, friction_coefficient: mu, k_n_per_m: k, width_mm, dx_mm, ..Estimates::PICK };
        e.complete_grasp = complete;
        let direct = DirectEstimates { f_min_n, df_n, dx_mm, width_mm, complete_grasp: complete };
        let config = ControllerConfig { max_steps, hold_s: 0.2, ..Default::default() };
        let sim = || SimGripper::new(object.clone(), sim_config, seed);
        for run in run_every_strategy(&e, &direct, &limits, &config, sim) {
            check_safe(&run, &limits)?;
            if run.params.is_some() {
                check_adaptive(&run, max_steps)?;
            }
        }
    }
}
