use super::*;
use crate::catalog;
use crate::controller::{
    run_adaptive, run_adaptive_observed, ControllerConfig, Observer, Outcome, Phase,
};
use crate::dynamixel::protocol1::ErrorFlags;
use crate::gripper::{GripperError, GripperState};
use crate::magpie::{Magpie, SafeAction};
use crate::params::{Estimates, GraspParams};
use crate::sim::{SimConfig, SimObject};
use crate::GripperLimits;

type VirtualMagpieDriver = Magpie<VirtualBus, VirtualClock>;

fn connect(
    object: SimObject,
    calibration: &Calibration,
) -> (Result<VirtualMagpieDriver, GripperError>, SharedMagpie) {
    let sim = SimGripper::new(object, SimConfig::default(), 3);
    let (bus, clock, shared) = in_memory(sim, calibration);
    let magpie = Magpie::connect(bus, calibration.clone(), GripperLimits::magpie(), clock);
    (magpie, shared)
}

fn raspberry_plan() -> GraspParams {
    let e = Estimates {
        mass_g: 5.0,
        friction_coefficient: 0.8,
        k_n_per_m: 50.0,
        width_mm: 20.0,
        dx_mm: 1.0,
        ..Estimates::PICK
    };
    GraspParams::from_estimates(&e, &GripperLimits::magpie(), &Default::default()).unwrap()
}

/// The SimObject several tests share.
fn box_object() -> SimObject {
    SimObject {
        name: "box".to_string(),
        width_mm: 40.0,
        mass_g: 50.0,
        k_n_per_m: 1000.0,
        friction_coefficient: 0.5,
        ..SimObject::PLAIN
    }
}

#[test]
fn start_up_configures_both_servos() {
    let (magpie, shared) = connect(box_object(), &Calibration::default());
    assert!(magpie.is_ok());
    let mut vm = lock(&shared);
    for finger in 0..2 {
        let m = vm.motor_mut(finger).unwrap();
        assert_eq!(m.get(ax12::RETURN_DELAY_TIME), 0);
        assert_eq!(m.get(ax12::TORQUE_ENABLE), 1);
        // Both directions, not just CW as the original driver did.
        assert_eq!(m.get(ax12::CW_COMPLIANCE_SLOPE), 32);
        assert_eq!(m.get(ax12::CCW_COMPLIANCE_SLOPE), 32);
        assert_eq!(m.get(ax12::CCW_COMPLIANCE_MARGIN), 1);
    }
}

#[test]
fn commands_and_readings_go_through_the_linkage_and_force_curve() {
    let (magpie, shared) = connect(box_object(), &Calibration::default());
    let mut magpie = magpie.unwrap();
    magpie
        .command(GripperCommand {
            aperture_mm: 30.0,
            force_limit_n: 2.0,
        })
        .unwrap();
    magpie.wait(1.0);
    let state = magpie.read_state().unwrap();
    let vm = lock(&shared);
    // Stalled against the 1000 N/m box at the 2 N limit: 2 mm of compression.
    assert!(
        (vm.sim().true_aperture_mm() - 38.0).abs() < 0.1,
        "{}",
        vm.sim().true_aperture_mm()
    );
    assert!(
        (state.aperture_mm - 38.0).abs() < 0.3,
        "{}",
        state.aperture_mm
    );
    assert!(
        (state.contact_force_n - 2.0).abs() < 0.1,
        "{}",
        state.contact_force_n
    );
    assert!(!state.moving);
}

#[test]
fn the_driver_holds_the_raspberry_over_the_virtual_bus() {
    let raspberry = catalog::find("raspberry").unwrap();
    let (magpie, shared) = connect(raspberry.sim_object(), &Calibration::default());
    let mut magpie = magpie.unwrap();
    let r = run_adaptive(&mut magpie, &raspberry_plan(), &ControllerConfig::default()).unwrap();
    assert_eq!(r.outcome, Outcome::Held, "{r:#?}");
    let vm = lock(&shared);
    let truth = vm.sim().ground_truth().unwrap();
    assert!(!truth.damaged);
    assert!(vm.sim().true_contact_force_n() > 0.15);
    assert_eq!(magpie.counters().failed, 0);
}

#[test]
fn drops_and_corrupt_replies_are_retried_and_the_grasp_completes() {
    let raspberry = catalog::find("raspberry").unwrap();
    let (magpie, shared) = connect(raspberry.sim_object(), &Calibration::default());
    let mut magpie = magpie.unwrap();
    lock(&shared).faults = Faults {
        drop_every: 23,
        corrupt_every: 7,
        ..Default::default()
    };
    let config = ControllerConfig {
        hold_s: 0.3,
        ..Default::default()
    };
    let r = run_adaptive(&mut magpie, &raspberry_plan(), &config).unwrap();
    assert_eq!(r.outcome, Outcome::Held, "{r:#?}");
    let c = magpie.counters();
    assert!(
        c.retried > 0 && c.timed_out > 0 && c.bad_checksum > 0,
        "{c:?}"
    );
    assert_eq!(c.failed, 0);
}

#[test]
fn a_wrong_model_number_is_reported() {
    let sim = SimGripper::new(box_object(), SimConfig::default(), 3);
    let (bus, clock, shared) = in_memory(sim, &Calibration::default());
    lock(&shared)
        .motor_mut(1)
        .unwrap()
        .set(ax12::MODEL_NUMBER_REG, 1060);
    let err =
        Magpie::connect(bus, Calibration::default(), GripperLimits::magpie(), clock).unwrap_err();
    assert_eq!(
        err,
        GripperError::WrongModel {
            device: "motor 2 on virtual-magpie".into(),
            found: 1060,
            expected: 12
        }
    );
    assert!(err.to_string().contains("1060") && err.to_string().contains("expected 12"));
}

#[test]
fn missing_motors_are_named() {
    let calibration = Calibration {
        ids: [1, 7],
        reply_timeout_ms: 5,
        retries: 1,
        ..Default::default()
    };
    let sim = SimGripper::new(box_object(), SimConfig::default(), 3);
    let (bus, clock, shared) = in_memory(sim, &Calibration::default());
    let err = Magpie::connect(bus, calibration, GripperLimits::magpie(), clock).unwrap_err();
    assert!(
        matches!(err, GripperError::Timeout { ref device, .. } if device.starts_with("motor 7")),
        "{err}"
    );
    // Both motors are checked before either is powered: motor 1 was never left holding.
    let [motor1, _] = registers(&shared);
    assert_eq!(motor1.0, 0, "motor 1 torque enable");
}

#[test]
fn an_overload_stops_the_grasp_and_releases() {
    let raspberry = catalog::find("raspberry").unwrap();
    let (magpie, shared) = connect(raspberry.sim_object(), &Calibration::default());
    let mut magpie = magpie.unwrap();
    lock(&shared).motor_mut(1).unwrap().injected_error = ErrorFlags::OVERLOAD;
    let err =
        run_adaptive(&mut magpie, &raspberry_plan(), &ControllerConfig::default()).unwrap_err();
    assert!(
        matches!(err, GripperError::Servo { ref detail, .. } if detail.contains("overload")),
        "{err}"
    );
    assert_eq!(magpie.servo_faults()[0].id, 2);
    magpie.make_safe().unwrap();
    // The healthy motor is released; the overloaded one, limp by its own Alarm Shutdown
    // (Torque Limit 0), is not powered again but has its torque turned off.
    let [left, right] = registers(&shared);
    let (released, ticks) = release_registers(&Calibration::default());
    assert_eq!((left.0, left.1), (1, released), "{left:?}");
    assert!((f64::from(left.2) - ticks[0]).abs() <= 1.0, "{left:?}");
    assert_eq!((right.0, right.1), (0, 0), "{right:?}");
}

/// What `on_fault = "release"` writes: the smallest force's Torque Limit and each
/// finger's goal at the release aperture, ticks.
fn release_registers(calibration: &Calibration) -> (u16, [f64; 2]) {
    let curve = calibration.force_curve;
    let torque_limit = curve.load_for_force_n(curve.min_finger_force_n).round() as u16;
    let ticks = calibration
        .linkage
        .ticks_for_aperture_mm(calibration.release_aperture_mm)
        .unwrap();
    (torque_limit, ticks)
}

/// Both servos' Torque Enable, Torque Limit and Goal Position, as a client reads them.
fn registers(shared: &SharedMagpie) -> [(u16, u16, u16); 2] {
    let mut vm = lock(shared);
    [0, 1].map(|finger| {
        let m = vm.motor_mut(finger).unwrap();
        (
            m.get(ax12::TORQUE_ENABLE),
            m.get(ax12::TORQUE_LIMIT),
            m.get(ax12::GOAL_POSITION),
        )
    })
}

/// The last sample the controller read.
#[derive(Default)]
struct LastSample(Option<(Phase, GripperState)>);

impl Observer for LastSample {
    fn sample(&mut self, phase: Phase, state: &GripperState) {
        self.0 = Some((phase, *state));
    }
}

/// The grasp with an overload injected on motor 1 at its third command, then the
/// pipeline's reaction: the driver's safe action. Returns the error and the last sample.
fn overload_mid_grasp(
    calibration: &Calibration,
) -> (
    GripperError,
    GripperState,
    VirtualMagpieDriver,
    SharedMagpie,
) {
    let raspberry = catalog::find("raspberry").unwrap();
    let (magpie, shared) = connect(raspberry.sim_object(), calibration);
    let mut magpie = magpie.unwrap();
    lock(&shared)
        .inject("overload:1@sync_write=3".parse().unwrap())
        .unwrap();
    let mut last = LastSample::default();
    let config = ControllerConfig::default();
    let err = run_adaptive_observed(&mut magpie, &raspberry_plan(), &config, &mut last, "dg")
        .unwrap_err();
    magpie.make_safe().unwrap();
    let (phase, last) = last.0.expect("the grasp read the gripper before the fault");
    assert_eq!(phase, Phase::Close, "the fault comes mid-grasp");
    (err, last, magpie, shared)
}

#[test]
fn an_overload_mid_grasp_shuts_its_motor_down_and_the_other_releases() {
    let calibration = Calibration::default();
    let (err, _, magpie, shared) = overload_mid_grasp(&calibration);
    assert!(
        matches!(err, GripperError::Servo { ref device, ref detail }
            if device.starts_with("motor 1 ") && detail.contains("overload")),
        "{err}"
    );
    assert_eq!(magpie.servo_faults()[0].id, 1);
    let [overloaded, other] = registers(&shared);
    // Alarm Shutdown took motor 1's Torque Limit to 0; the driver, rather than power it
    // again, turned its torque off.
    assert_eq!(
        (overloaded.0, overloaded.1),
        (0, 0),
        "motor 1 torque enable, limit"
    );
    // on_fault = release: motor 2 opens to the release aperture at the smallest force.
    let (release_torque, release_ticks) = release_registers(&calibration);
    assert_eq!(other.0, 1, "motor 2 torque enable");
    assert_eq!(other.1, release_torque, "motor 2 torque limit");
    assert!(
        (f64::from(other.2) - release_ticks[1]).abs() <= 1.0,
        "motor 2 goal {} vs {}",
        other.2,
        release_ticks[1]
    );
    // The overload is still there: every status says so.
    let mut vm = lock(&shared);
    assert_eq!(
        vm.motor_mut(0).unwrap().injected_error,
        ErrorFlags::OVERLOAD
    );
    assert!(vm.motor_mut(0).unwrap().alarm_led());
}

#[test]
fn an_overload_mid_grasp_with_hold_on_fault_keeps_the_other_holding() {
    let calibration = Calibration {
        on_fault: SafeAction::Hold,
        ..Default::default()
    };
    let (_, last, _, shared) = overload_mid_grasp(&calibration);
    let [overloaded, other] = registers(&shared);
    assert_eq!(overloaded.0, 0, "motor 1 torque enable");
    assert_eq!(other.0, 1, "motor 2 torque enable");
    let hold_ticks = calibration
        .linkage
        .ticks_for_aperture_mm(last.aperture_mm)
        .unwrap();
    assert!(
        (f64::from(other.2) - hold_ticks[1]).abs() <= 1.0,
        "motor 2 goal {} vs {}",
        other.2,
        hold_ticks[1]
    );
}

#[test]
fn injected_drops_and_corruption_on_one_motor_are_retried() {
    let raspberry = catalog::find("raspberry").unwrap();
    let (magpie, shared) = connect(raspberry.sim_object(), &Calibration::default());
    let mut magpie = magpie.unwrap();
    {
        let mut vm = lock(&shared);
        vm.inject("drop:2x1@sync_write=2".parse().unwrap()).unwrap();
        vm.inject("corrupt:1x1@sync_write=4".parse().unwrap())
            .unwrap();
    }
    let config = ControllerConfig {
        hold_s: 0.3,
        ..Default::default()
    };
    let r = run_adaptive(&mut magpie, &raspberry_plan(), &config).unwrap();
    assert_eq!(r.outcome, Outcome::Held, "{r:#?}");
    let c = magpie.counters();
    assert_eq!((c.timed_out, c.bad_checksum, c.retried), (1, 1, 2), "{c:?}");
}

#[test]
fn an_injection_on_a_motor_not_on_the_bus_is_refused() {
    let (_, shared) = connect(box_object(), &Calibration::default());
    let err = lock(&shared)
        .inject("overload:3".parse().unwrap())
        .unwrap_err();
    assert!(
        err.to_string().contains("motor 3 is not on this bus"),
        "{err}"
    );
}

#[test]
fn a_cleared_overload_leaves_the_motor_limp_until_its_torque_limit_is_written() {
    let (magpie, shared) = connect(box_object(), &Calibration::default());
    let mut magpie = magpie.unwrap();
    lock(&shared).inject("overload:2".parse().unwrap()).unwrap();
    assert_eq!(registers(&shared)[1].1, 0, "Torque Limit");
    assert!(matches!(
        magpie.read_state(),
        Err(GripperError::Servo { ref device, .. }) if device.starts_with("motor 2 ")
    ));
    lock(&shared).clear_faults(None);
    assert!(magpie.read_state().is_ok());
    assert_eq!(registers(&shared)[1].1, 0, "still limp");
}

#[test]
fn hold_on_fault_keeps_the_fingers_where_they_are() {
    let calibration = Calibration {
        on_fault: SafeAction::Hold,
        ..Default::default()
    };
    let (magpie, shared) = connect(box_object(), &calibration);
    let mut magpie = magpie.unwrap();
    magpie
        .command(GripperCommand {
            aperture_mm: 30.0,
            force_limit_n: 2.0,
        })
        .unwrap();
    magpie.wait(1.0);
    let state = magpie.read_state().unwrap();
    magpie.make_safe().unwrap();
    let goal = lock(&shared).sim().goal_aperture_mm();
    assert!(
        (goal - state.aperture_mm).abs() < 0.5,
        "{goal} vs {}",
        state.aperture_mm
    );
}

#[test]
fn an_unplugged_port_is_a_connection_error_at_once() {
    let (magpie, shared) = connect(box_object(), &Calibration::default());
    let mut magpie = magpie.unwrap();
    let now = lock(&shared).sim().now_s();
    lock(&shared).faults.unplug_at_s = Some(now + 0.05);
    let err =
        run_adaptive(&mut magpie, &raspberry_plan(), &ControllerConfig::default()).unwrap_err();
    assert!(matches!(err, GripperError::Connection { .. }), "{err}");
    // At once: the first write to the gone port ends it, with no reply waited for
    // and nothing retried.
    let c = magpie.counters();
    assert_eq!((c.timed_out, c.retried, c.failed), (0, 0, 0), "{c:?}");
}

#[test]
fn a_stop_request_ends_the_grasp_and_the_release_still_goes_out() {
    let (magpie, shared) = connect(box_object(), &Calibration::default());
    let stop = crate::stop::StopRequest::new();
    let mut magpie = crate::stop::Stoppable::new(magpie.unwrap(), stop.clone());
    stop.request(GripperError::Interrupted);
    let err =
        run_adaptive(&mut magpie, &raspberry_plan(), &ControllerConfig::default()).unwrap_err();
    assert_eq!(err, GripperError::Interrupted);
    assert!(magpie.make_safe().is_ok());
    // Released: both motors at the smallest force's torque limit.
    let curve = Calibration::default().force_curve;
    let released = curve.load_for_force_n(curve.min_finger_force_n).round() as u16;
    for (torque_enable, torque_limit, _) in registers(&shared) {
        assert_eq!((torque_enable, torque_limit), (1, released));
    }
}

#[test]
fn stream_serving_handles_split_and_garbled_input() {
    let sim = SimGripper::new(box_object(), SimConfig::default(), 3);
    let mut vm = VirtualMagpie::new(sim, &Calibration::default());
    let mut buf = [0u8; 16];
    let n = protocol1::ping(&mut buf, 1).unwrap();
    let mut input = vec![0x00, 0x13];
    input.extend_from_slice(&buf[..3]);
    assert!(vm.serve_stream(&mut input).is_empty());
    input.extend_from_slice(&buf[3..n]);
    assert_eq!(
        vm.serve_stream(&mut input),
        [0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]
    );
    assert!(input.is_empty());
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(2000)
        ))]

        /// Whatever a client sends, the emulation answers or ignores it, never panics,
        /// and consumes its input.
        #[test]
        fn arbitrary_streams_never_panic(chunks in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..40), 0..8)) {
            let sim = SimGripper::new(box_object(), SimConfig::default(), 3);
            let mut vm = VirtualMagpie::new(sim, &Calibration::default());
            let mut input = Vec::new();
            for chunk in chunks {
                input.extend(chunk);
                let _ = vm.serve_stream(&mut input);
                prop_assert!(input.len() <= 300);
            }
        }

        /// Valid instructions with arbitrary parameters never panic the servos.
        #[test]
        fn arbitrary_instructions_never_panic(id in prop_oneof![Just(1u8), Just(2u8), Just(0xFE)], address in any::<u8>(), data in proptest::collection::vec(any::<u8>(), 1..20)) {
            let sim = SimGripper::new(box_object(), SimConfig::default(), 3);
            let mut vm = VirtualMagpie::new(sim, &Calibration::default());
            let mut buf = [0u8; 64];
            for n in [
                protocol1::write(&mut buf, id, address, &data).ok(),
                protocol1::reg_write(&mut buf, id, address, &data).ok(),
                protocol1::action(&mut buf, id).ok(),
                protocol1::read(&mut buf, if id == 0xFE { 1 } else { id }, address, data.len() as u8).ok(),
            ].into_iter().flatten() {
                let _ = vm.handle_packet(&buf[..n]);
            }
        }
    }
}
