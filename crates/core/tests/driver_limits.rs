//! The MAGPIE driver writes nothing outside the hardware model, whatever it is asked:
//! limits wider than the calibration's are refused when it connects, and every register
//! read back from the virtual bus lies within the calibration's register ranges for the
//! limits in effect.

use deligrasp_core::dynamixel::ax12;
use deligrasp_core::magpie::virtual_bus::{self, SharedMagpie, VirtualBus, VirtualClock};
use deligrasp_core::magpie::{Calibration, Magpie};
use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
use deligrasp_core::{Gripper, GripperCommand, GripperError, GripperLimits};
use proptest::prelude::*;

type Driver = Magpie<VirtualBus, VirtualClock>;

fn connect(limits: GripperLimits) -> (Result<Driver, GripperError>, SharedMagpie) {
    let object = SimObject {
        name: "box".to_string(),
        width_mm: 40.0,
        mass_g: 50.0,
        k_n_per_m: 1000.0,
        friction_coefficient: 0.5,
        ..SimObject::PLAIN
    };
    let sim = SimGripper::new(object, SimConfig::default(), 3);
    let cal = Calibration::default();
    let (bus, clock, shared) = virtual_bus::in_memory(sim, &cal);
    (Magpie::connect(bus, cal, limits, clock), shared)
}

/// What one servo holds: goal position, moving speed, torque limit, torque enable.
#[derive(Debug)]
struct Servo {
    goal_ticks: u16,
    moving_speed: u16,
    torque_limit: u16,
    torque_enable: u16,
}

fn servos(shared: &SharedMagpie) -> Vec<Servo> {
    let mut vm = shared.lock().unwrap();
    (0..2)
        .map(|finger| {
            let m = vm.motor_mut(finger).unwrap();
            Servo {
                goal_ticks: m.get(ax12::GOAL_POSITION),
                moving_speed: m.get(ax12::MOVING_SPEED),
                torque_limit: m.get(ax12::TORQUE_LIMIT),
                torque_enable: m.get(ax12::TORQUE_ENABLE),
            }
        })
        .collect()
}

#[test]
fn limits_wider_than_the_calibration_are_refused() {
    let magpie = GripperLimits::magpie();
    for (field, wide) in [
        (
            "max_force_n",
            GripperLimits {
                max_force_n: 1000.0,
                ..magpie
            },
        ),
        (
            "max_force_n",
            GripperLimits {
                max_force_n: 17.0,
                ..magpie
            },
        ),
        (
            "max_aperture_mm",
            GripperLimits {
                max_aperture_mm: 1000.0,
                ..magpie
            },
        ),
    ] {
        let err = match connect(wide).0 {
            Ok(_) => panic!("{wide:?} accepted"),
            Err(e) => e.to_string(),
        };
        assert!(err.contains(field), "{err}");
        assert!(err.contains("the calibration's range"), "{err}");
    }
}

#[test]
fn a_huge_force_is_sent_as_the_maximum_force() {
    let (magpie, shared) = connect(GripperLimits::magpie());
    let mut magpie = magpie.unwrap();
    magpie
        .command(GripperCommand {
            aperture_mm: 30.0,
            force_limit_n: 1000.0,
        })
        .unwrap();
    // 16 N in all, 8 N per finger: load 361, not the curve's peak of 1016.
    for servo in servos(&shared) {
        assert_eq!(servo.torque_limit, 361, "{servo:?}");
    }
}

/// Any number, the awkward ones often.
fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-0.0),
        any::<f64>(),
        -1e6..1e6f64,
        -10.0..200.0f64,
    ]
}

/// Limits narrowed anywhere inside the MAGPIE's.
fn narrowed() -> impl Strategy<Value = GripperLimits> {
    let fraction = || 0.0..=1.0f64;
    (
        0.15..16.0f64,
        fraction(),
        1.0..104.0f64,
        0.01..=1.0f64,
        fraction(),
    )
        .prop_map(|(min_force_n, f, min_aperture_mm, a, d)| {
            let max_force_n = min_force_n + f * (16.0 - min_force_n);
            GripperLimits {
                min_force_n,
                max_force_n,
                min_aperture_mm,
                // Wider than the smallest: an aperture range, not a point.
                max_aperture_mm: min_aperture_mm + a * (105.0 - min_aperture_mm),
                default_force_n: min_force_n + d * (max_force_n - min_force_n),
                min_dx_mm: GripperLimits::magpie().min_dx_mm,
            }
        })
}

/// The servo positions, per finger, of apertures within `limits` (half a tick of
/// rounding either side).
fn goal_ranges(limits: &GripperLimits) -> [[f64; 2]; 2] {
    let linkage = Calibration::default().linkage;
    let at = |mm: f64| linkage.ticks_for_aperture_mm(mm).unwrap();
    let (lo, hi) = (at(limits.min_aperture_mm), at(limits.max_aperture_mm));
    [0, 1].map(|f| [lo[f].min(hi[f]) - 0.5, lo[f].max(hi[f]) + 0.5])
}

/// The registers within the hardware model and `limits`; the goal within their
/// apertures once a command was sent (at start-up the fingers hold where they are).
fn check(
    shared: &SharedMagpie,
    limits: &GripperLimits,
    commanded: bool,
) -> Result<(), TestCaseError> {
    let cal = Calibration::default();
    let hardware = cal.register_ranges(&GripperLimits::magpie());
    let narrowed = cal.register_ranges(limits);
    let goals = goal_ranges(limits);
    for (finger, servo) in servos(shared).iter().enumerate() {
        let [lo, hi] = hardware.goal_position_ticks[finger];
        prop_assert!((lo..=hi).contains(&servo.goal_ticks), "{servo:?}");
        let [lo, hi] = goals[finger];
        let goal = f64::from(servo.goal_ticks);
        prop_assert!(
            !commanded || (lo <= goal && goal <= hi),
            "{servo:?} outside {lo}..{hi}"
        );
        prop_assert!(
            servo.torque_limit <= narrowed.max_torque_limit_register,
            "{servo:?}"
        );
        prop_assert!(
            servo.torque_limit <= hardware.max_torque_limit_register,
            "{servo:?}"
        );
        prop_assert!(servo.moving_speed <= 1023, "{servo:?}");
        prop_assert!(servo.torque_enable <= 1, "{servo:?}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(64)
    ))]

    /// Whatever is commanded (NaN, infinite, huge, negative), the registers stay
    /// within the hardware model and the narrowed limits, also after `make_safe`.
    #[test]
    fn registers_stay_within_the_hardware_model(
        limits in narrowed(),
        commands in proptest::collection::vec((number(), number()), 1..8),
        safe in any::<bool>(),
    ) {
        let (magpie, shared) = connect(limits);
        let mut magpie = magpie.unwrap();
        check(&shared, &limits, false)?;
        let mut commanded = false;
        for (aperture_mm, force_limit_n) in commands {
            commanded |= magpie.command(GripperCommand { aperture_mm, force_limit_n }).is_ok();
            check(&shared, &limits, commanded)?;
        }
        if safe {
            let _ = magpie.read_state();
            prop_assert!(magpie.make_safe().is_ok());
            check(&shared, &limits, true)?;
        }
    }
}
