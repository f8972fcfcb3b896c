use super::*;
use crate::catalog;
use crate::gripper::GripperCommand;
use crate::params::{Estimates, PlanConstants};
use crate::sim::{SimConfig, SimGripper, SimObject};
use crate::GripperLimits;

fn plan(e: &Estimates) -> GraspParams {
    GraspParams::from_estimates(e, &GripperLimits::magpie(), &PlanConstants::default()).unwrap()
}

fn sim(object: SimObject) -> SimGripper {
    SimGripper::new(object, SimConfig::default(), 5)
}

#[derive(Default)]
struct Commands(Vec<(Phase, GripperCommand)>);

impl Observer for Commands {
    fn command(&mut self, phase: Phase, command: &GripperCommand, _t_s: f64) {
        self.0.push((phase, *command));
    }
}

#[test]
fn holds_the_raspberry_with_the_papers_estimates() {
    let raspberry = catalog::find("raspberry").unwrap();
    // The paper's DG row 4: 5 g, mu 0.8, k 50 N/m, dx 1 mm.
    let p = plan(&Estimates {
        mass_g: 5.0,
        friction_coefficient: 0.8,
        k_n_per_m: 50.0,
        width_mm: raspberry.width_mm,
        dx_mm: 1.0,
        ..Estimates::PICK
    });
    let mut g = sim(raspberry.sim_object());
    let r = run_adaptive(&mut g, &p, &ControllerConfig::default()).unwrap();
    assert_eq!(r.outcome, Outcome::Held, "{r:#?}");
    assert!(r.contact_force_n > p.target_force_n);
    assert!(r.applied_force_n < 0.6, "gentle: {}", r.applied_force_n);
    let k = r.measured_k_n_per_m().unwrap();
    // The simulated raspberry is 60.96 N/m; sensing is quantised and noisy.
    assert!((k - 60.96).abs() < 20.0, "measured k {k}");
}

#[test]
fn infeasible_plans_never_move() {
    let rice = catalog::find("bag of rice").unwrap();
    let p = plan(&Estimates {
        mass_g: 1000.0,
        friction_coefficient: 0.5,
        k_n_per_m: 200.0,
        width_mm: rice.width_mm,
        dx_mm: 5.0,
        ..Estimates::PICK
    });
    let mut g = sim(rice.sim_object());
    let mut seen = Commands::default();
    let r =
        run_adaptive_observed(&mut g, &p, &ControllerConfig::default(), &mut seen, "dg").unwrap();
    assert!(
        matches!(r.outcome, Outcome::Infeasible { required_force_n, max_force_n }
        if (required_force_n - 19.62).abs() < 1e-9 && max_force_n == 16.0)
    );
    assert!(seen.0.is_empty());
    assert_eq!(g.now_s(), 0.0);
}

#[test]
fn min_aperture_guard_fires_without_an_object() {
    let p = plan(&Estimates {
        mass_g: 10.0,
        friction_coefficient: 0.5,
        k_n_per_m: 100.0,
        width_mm: 10.0,
        dx_mm: 2.0,
        ..Estimates::PICK
    });
    // A 0.5 mm object: the fingers never touch it above the 1 mm minimum.
    let mut g = sim(SimObject {
        name: "speck".to_string(),
        width_mm: 0.5,
        mass_g: 10.0,
        k_n_per_m: 100.0,
        friction_coefficient: 0.5,
        ..SimObject::PLAIN
    });
    let mut seen = Commands::default();
    let r =
        run_adaptive_observed(&mut g, &p, &ControllerConfig::default(), &mut seen, "dg").unwrap();
    assert_eq!(
        r.outcome,
        Outcome::Aborted {
            reason: AbortReason::MinAperture
        }
    );
    assert!(seen.0.iter().all(|(_, c)| c.aperture_mm >= 1.0));
    // Released afterwards.
    assert_eq!(seen.0.last().unwrap().0, Phase::Release);
}

#[test]
fn max_steps_and_time_limit_guards_fire() {
    let p = plan(&Estimates {
        mass_g: 50.0,
        friction_coefficient: 0.5,
        k_n_per_m: 100.0,
        width_mm: 60.0,
        dx_mm: 1.0,
        ..Estimates::PICK
    });
    let object = SimObject {
        name: "soft".to_string(),
        width_mm: 40.0,
        mass_g: 50.0,
        k_n_per_m: 100.0,
        friction_coefficient: 0.5,
        ..SimObject::PLAIN
    };
    let config = ControllerConfig {
        max_steps: 3,
        ..Default::default()
    };
    let r = run_adaptive(&mut sim(object.clone()), &p, &config).unwrap();
    assert_eq!(
        r.outcome,
        Outcome::Aborted {
            reason: AbortReason::MaxSteps
        }
    );
    assert_eq!(
        r.steps.iter().filter(|s| s.phase == Phase::Close).count(),
        3
    );
    let config = ControllerConfig {
        time_limit_s: 0.05,
        ..Default::default()
    };
    let r = run_adaptive(&mut sim(object), &p, &config).unwrap();
    assert_eq!(
        r.outcome,
        Outcome::Aborted {
            reason: AbortReason::TimeLimit
        }
    );
}

/// A sensor that reads low by a fixed factor (a miscalibrated force curve).
struct ReadsLow(SimGripper, f64);

impl Gripper for ReadsLow {
    fn command(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        self.0.command(command)
    }
    fn read_state(&mut self) -> Result<crate::GripperState, GripperError> {
        let mut s = self.0.read_state()?;
        s.contact_force_n *= self.1;
        Ok(s)
    }
    fn now_s(&self) -> f64 {
        self.0.now_s()
    }
    fn wait(&mut self, duration_s: f64) {
        self.0.wait(duration_s)
    }
    fn name(&self) -> String {
        "reads-low".into()
    }
}

#[test]
fn max_force_guard_fires_when_the_sensor_never_reaches_the_target() {
    let p = plan(&Estimates {
        mass_g: 700.0,
        friction_coefficient: 0.5,
        k_n_per_m: 100_000.0,
        width_mm: 40.0,
        dx_mm: 1.0,
        ..Estimates::PICK
    });
    assert!(p.feasible && p.target_force_n > 13.0);
    let object = SimObject {
        name: "brick".to_string(),
        width_mm: 40.0,
        mass_g: 700.0,
        k_n_per_m: 100_000.0,
        friction_coefficient: 0.5,
        ..SimObject::PLAIN
    };
    let mut g = ReadsLow(sim(object), 0.8);
    let r = run_adaptive(&mut g, &p, &ControllerConfig::default()).unwrap();
    assert_eq!(
        r.outcome,
        Outcome::Aborted {
            reason: AbortReason::MaxForce
        }
    );
    assert!(r.steps.iter().all(|s| s.force_limit_n <= 16.0));
}

#[test]
fn a_compliant_servo_at_the_max_force_is_not_stalled_while_its_fingers_still_close() {
    // An AX-12A presses short of its goal: reaching the force limit command is not yet
    // pressing with it. The guard waits for the fingers to stop.
    let p = plan(&Estimates {
        mass_g: 700.0,
        friction_coefficient: 0.5,
        k_n_per_m: 2000.0,
        width_mm: 40.0,
        dx_mm: 2.0,
        ..Estimates::PICK
    });
    assert!(p.feasible && p.target_force_n > 13.0);
    let object = SimObject {
        name: "block".to_string(),
        width_mm: 40.0,
        mass_g: 700.0,
        k_n_per_m: 2000.0,
        friction_coefficient: 0.5,
        ..SimObject::PLAIN
    };
    let config = SimConfig {
        compliance_margin: 1.0,
        compliance_slope: 32.0,
        ..Default::default()
    };
    let mut g = ReadsLow(SimGripper::new(object, config, 5), 0.8);
    let r = run_adaptive(&mut g, &p, &ControllerConfig::default()).unwrap();
    assert_eq!(
        r.outcome,
        Outcome::Aborted {
            reason: AbortReason::MaxForce
        }
    );
    let at_max = r
        .steps
        .iter()
        .filter(|s| s.phase == Phase::Close && s.force_limit_n >= 16.0)
        .count();
    assert!(at_max > 1, "kept closing at the max force: {at_max} steps");
    // It stopped once the servos pushed with (nearly) their whole limit: 16 N, read
    // low by a fifth.
    assert!(r.contact_force_n > 12.0, "{} N", r.contact_force_n);
}

#[test]
fn a_check_opens_again() {
    let avocado = catalog::find("avocado").unwrap();
    let mut e = Estimates {
        mass_g: 200.0,
        friction_coefficient: 0.5,
        k_n_per_m: 500.0,
        width_mm: avocado.width_mm,
        dx_mm: 0.5,
        ..Estimates::PICK
    };
    e.complete_grasp = false;
    e.target_force_override_n = Some(0.5);
    let p = plan(&e);
    let mut g = sim(avocado.sim_object());
    let r = run_adaptive(&mut g, &p, &ControllerConfig::default()).unwrap();
    assert_eq!(r.outcome, Outcome::Checked);
    assert!((g.true_aperture_mm() - p.start_aperture_mm).abs() < 1e-6);
    assert!(r.stiffness.is_some());
}

#[test]
fn slip_during_the_lift_is_answered_and_the_object_held() {
    // The estimate overrates friction: F_min falls short once the lift accelerates.
    let mut object = SimObject {
        name: "ball".to_string(),
        width_mm: 50.0,
        mass_g: 95.0,
        k_n_per_m: 500.0,
        friction_coefficient: 0.5,
        ..SimObject::PLAIN
    };
    object.taper = 0.2;
    object.grip_length_mm = 15.0;
    // k estimated at 2000 N/m: each response adds 0.4 N.
    let p = plan(&Estimates {
        mass_g: 95.0,
        friction_coefficient: 0.55,
        k_n_per_m: 2000.0,
        width_mm: 50.0,
        dx_mm: 2.0,
        ..Estimates::PICK
    });
    // Detection takes a few samples; what matters here is that the ball stays in hand.
    let catch = ControllerConfig {
        slip_tolerance_mm: 10.0,
        ..Default::default()
    };
    let r = run_adaptive(&mut sim(object.clone()), &p, &catch).unwrap();
    assert!(r.slip_events >= 1, "{r:#?}");
    assert!(r.steps.iter().any(|s| s.phase == Phase::SlipResponse));
    assert_eq!(r.outcome, Outcome::Held, "{:?}", r.ground_truth);
    // Without the response the same grasp drops it.
    let config = ControllerConfig {
        respond_to_slip: false,
        ..catch
    };
    let r = run_adaptive(&mut sim(object), &p, &config).unwrap();
    assert_eq!(r.outcome, Outcome::Slipped);
}

#[test]
fn same_seed_same_report() {
    let o = catalog::find("hard taco").unwrap();
    let p = plan(&Estimates {
        mass_g: 50.0,
        friction_coefficient: 0.5,
        k_n_per_m: 1000.0,
        width_mm: o.width_mm,
        dx_mm: 2.0,
        ..Estimates::PICK
    });
    let run = |seed| {
        let mut g = SimGripper::new(o.sim_object(), SimConfig::default(), seed);
        run_adaptive(&mut g, &p, &ControllerConfig::default()).unwrap()
    };
    assert_eq!(run(9), run(9));
}

#[test]
fn reports_serialise_with_snake_case_outcomes() {
    let json = serde_json::to_string(&Outcome::Aborted {
        reason: AbortReason::MinAperture,
    })
    .unwrap();
    assert_eq!(json, r#"{"kind":"aborted","reason":"min_aperture"}"#);
}
