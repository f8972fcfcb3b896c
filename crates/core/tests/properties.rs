//! Properties of the controller over random plans and objects: it terminates within its
//! step bound, never commands more than the maximum force or less than the minimum
//! aperture, and never opens while closing.

use deligrasp_core::controller::{
    run_adaptive_observed, ControllerConfig, Observer, Outcome, Phase,
};
use deligrasp_core::params::{Estimates, GraspParams, PlanConstants};
use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
use deligrasp_core::{GripperCommand, GripperLimits};
use proptest::prelude::*;

#[derive(Default)]
struct Commands(Vec<(Phase, GripperCommand)>);

impl Observer for Commands {
    fn command(&mut self, phase: Phase, command: &GripperCommand, _t_s: f64) {
        self.0.push((phase, *command));
    }
}

fn estimates() -> impl Strategy<Value = Estimates> {
    (
        0.1f64..5000.0,
        0.05f64..2.0,
        1.0f64..20_000.0,
        1.0f64..105.0,
        0.1f64..10.0,
        any::<bool>(),
    )
        .prop_map(|(m, mu, k, w, dx, complete)| {
            let mut e = Estimates::new(m, mu, k, w, dx);
            e.complete_grasp = complete;
            e
        })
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
            let mut o = SimObject::new("random", w, m, k, mu);
            o.damage_force_n = damage;
            o.taper = taper;
            o
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(64)
    ))]

    #[test]
    fn controller_is_bounded_and_safe(
        e in estimates(),
        object in objects(),
        seed in any::<u64>(),
        max_steps in 1u32..200,
    ) {
        let limits = GripperLimits::magpie();
        let params = GraspParams::from_estimates(&e, &limits, &PlanConstants::default()).unwrap();
        let config = ControllerConfig { max_steps, hold_s: 0.2, ..Default::default() };
        let mut sim = SimGripper::new(object, SimConfig::default(), seed);
        let mut seen = Commands::default();
        let report = run_adaptive_observed(&mut sim, &params, &config, &mut seen, "dg").unwrap();

        let closing_steps = report.steps.iter().filter(|s| s.phase == Phase::Close).count();
        prop_assert!(closing_steps <= max_steps as usize);
        if !params.feasible {
            prop_assert!(seen.0.is_empty());
            prop_assert!(matches!(report.outcome, Outcome::Infeasible { .. }), "infeasible ran");
        }
        for (_, c) in &seen.0 {
            prop_assert!(c.force_limit_n <= limits.max_force_n + 1e-12, "force {}", c.force_limit_n);
            prop_assert!(c.aperture_mm >= limits.min_aperture_mm - 1e-12, "aperture {}", c.aperture_mm);
        }
        let closing: Vec<f64> = seen.0.iter()
            .take_while(|(p, _)| matches!(p, Phase::Approach | Phase::Close))
            .map(|(_, c)| c.aperture_mm)
            .collect();
        prop_assert!(closing.windows(2).all(|w| w[1] <= w[0]), "opened while closing: {closing:?}");
        prop_assert!(report.timings.total_s.is_finite() || !params.feasible);
    }
}
