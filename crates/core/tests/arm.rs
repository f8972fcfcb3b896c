//! A grasp on a gripper carried by an arm: the lift goes through the arm, an arm fault
//! mid-lift ends the grasp, and a held object is set down before the fingers open.

use deligrasp_core::arm::{Arm, ArmMove, ArmState, Mounted};
use deligrasp_core::controller::{run_adaptive, ControllerConfig, Outcome};
use deligrasp_core::params::{Estimates, GraspParams};
use deligrasp_core::sim::{SimConfig, SimGripper};
use deligrasp_core::{catalog, Gripper, GripperError};

/// An arm that takes `ticks` looks to finish each move, and can be told to fault.
#[derive(Default)]
struct CountingArm {
    z_mm: f64,
    moves: Vec<ArmMove>,
    ticks_left: u32,
    fault_after_looks: Option<u32>,
    looks: u32,
    stopped: bool,
}

impl Arm for CountingArm {
    fn start_move(&mut self, m: &ArmMove) -> Result<(), GripperError> {
        self.moves.push(*m);
        self.z_mm += m.delta_mm[2];
        self.ticks_left = 20;
        Ok(())
    }
    fn state(&mut self) -> Result<ArmState, GripperError> {
        // Looks counted from the lift on.
        self.looks += u32::from(!self.moves.is_empty());
        if self.fault_after_looks.is_some_and(|n| self.looks > n) {
            return Err(GripperError::Arm {
                device: "counting".into(),
                detail: "protective stop".into(),
            });
        }
        self.ticks_left = self.ticks_left.saturating_sub(1);
        Ok(ArmState {
            position_mm: [0.0, 0.0, self.z_mm],
            moving: self.ticks_left > 0,
        })
    }
    fn stop(&mut self) -> Result<(), GripperError> {
        self.stopped = true;
        Ok(())
    }
    fn name(&self) -> String {
        "counting".into()
    }
}

fn raspberry() -> (SimGripper, GraspParams) {
    let object = catalog::find("raspberry").unwrap();
    let sim = SimGripper::new(object.sim_object(), SimConfig::default(), 3);
    let estimates = Estimates {
        mass_g: 5.0,
        friction_coefficient: 0.8,
        k_n_per_m: 50.0,
        width_mm: object.width_mm,
        dx_mm: 1.0,
        ..Estimates::PICK
    };
    let params =
        GraspParams::from_estimates(&estimates, &Default::default(), &Default::default()).unwrap();
    (sim, params)
}

#[test]
fn a_held_object_is_lifted_set_down_and_let_go() {
    let (sim, params) = raspberry();
    let mut mounted = Mounted::new(sim, CountingArm::default());
    let config = ControllerConfig::default();
    let report = run_adaptive(&mut mounted, &params, &config).unwrap();
    assert_eq!(report.outcome, Outcome::Held, "{report:?}");
    assert!(report.lifted && report.set_down);
    // Up by the lift's height and down by as much, at its speed.
    let moves = &mounted.arm().moves;
    assert_eq!(moves.len(), 2);
    assert_eq!(moves[0], ArmMove::up(&config.lift));
    assert_eq!(moves[1], ArmMove::down(&config.lift));
    assert_eq!(mounted.arm().z_mm, 0.0);
    // The fingers opened to where closing began; the report keeps the hold's grip.
    let opened = mounted.gripper().read_state().unwrap();
    assert!(
        opened.aperture_mm > report.final_aperture_mm + 1.0,
        "{opened:?} vs {report:?}"
    );
    assert!(report.final_contact_force_n > config.contact_threshold_n);
}

#[test]
fn an_arm_fault_mid_lift_ends_the_grasp_as_a_fault() {
    let (sim, params) = raspberry();
    let arm = CountingArm {
        fault_after_looks: Some(5),
        ..CountingArm::default()
    };
    let mut mounted = Mounted::new(sim, arm);
    let err = run_adaptive(&mut mounted, &params, &ControllerConfig::default()).unwrap_err();
    assert_eq!(err.to_string(), "arm counting: protective stop");
    assert_eq!(mounted.arm().moves.len(), 1, "it faulted on the way up");
    // The caller makes it safe: the arm is stopped with the gripper.
    mounted.make_safe().unwrap();
    assert!(mounted.arm().stopped);
}

#[test]
fn without_an_arm_nothing_is_set_down() {
    let (mut sim, params) = raspberry();
    let report = run_adaptive(&mut sim, &params, &ControllerConfig::default()).unwrap();
    assert!(
        report.lifted && !report.set_down,
        "a bare simulator lifts by itself, and holds"
    );
}

#[test]
fn of_readings_nobody_takes_the_newest_are_kept_within_a_bound() {
    let (sim, _) = raspberry();
    let mut mounted = Mounted::new(sim, CountingArm::default());
    for _ in 0..5000 {
        mounted.read_state().unwrap();
    }
    let samples = mounted.take_arm_samples();
    assert_eq!(samples.len(), 4096);
    // The newest kept, in order: the last reading is the last sample.
    assert!(samples.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    assert_eq!(samples.last().map(|s| s.t_s), Some(mounted.now_s()));
    assert!(mounted.take_arm_samples().is_empty());
}
