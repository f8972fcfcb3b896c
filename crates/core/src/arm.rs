//! The seam between the grasp and the arm that carries the gripper: [`Arm`], and
//! [`Mounted`], a gripper on an arm, which lifts through the arm, checks the arm on every
//! reading (so an arm fault ends the grasp as a gripper fault would) and sets the object
//! down again after the hold.
//!
//! A gripper on no arm holds in place. The simulator's gripper hangs from a simulated arm
//! ([`SimGripper::mount`](crate::sim::SimGripper::mount)) and goes through the same
//! `Mounted` (a bare `SimGripper` still lifts by itself, which the benchmark uses).
//!
//! ```
//! use deligrasp_core::arm::{Arm, ArmMove, ArmState, Mounted};
//! use deligrasp_core::{catalog, sim::{SimConfig, SimGripper}, Gripper, GripperError, LiftProfile};
//!
//! /// An arm that reaches every goal at once.
//! struct Teleport { z_mm: f64 }
//! impl Arm for Teleport {
//!     fn start_move(&mut self, m: &ArmMove) -> Result<(), GripperError> { self.z_mm += m.delta_mm[2]; Ok(()) }
//!     fn state(&mut self) -> Result<ArmState, GripperError> { Ok(ArmState { position_mm: [0.0, 0.0, self.z_mm], moving: false }) }
//!     fn stop(&mut self) -> Result<(), GripperError> { Ok(()) }
//!     fn name(&self) -> String { "teleport".into() }
//! }
//!
//! let sim = SimGripper::new(catalog::find("raspberry").unwrap().sim_object(), SimConfig::default(), 0);
//! let mut mounted = Mounted::new(sim, Teleport { z_mm: 0.0 });
//! assert!(mounted.begin_lift(&LiftProfile::default()).unwrap());
//! assert_eq!(mounted.arm().z_mm, 50.0);
//! assert!(mounted.set_down().unwrap());
//! assert_eq!(mounted.arm().z_mm, 0.0);
//! ```

use crate::gripper::{
    Gripper, GripperCommand, GripperError, GripperState, GroundTruth, LiftProfile,
};

/// A straight move of the tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmMove {
    /// How far, in the arm's base frame (z up): x, y, z, mm.
    pub delta_mm: [f64; 3],
    /// Cruise speed, mm/s.
    pub speed_mm_per_s: f64,
    /// Acceleration and deceleration, m/s².
    pub accel_m_per_s2: f64,
}

impl ArmMove {
    /// Straight up by the lift's height, at its speed and acceleration.
    pub fn up(lift: &LiftProfile) -> Self {
        Self {
            delta_mm: [0.0, 0.0, lift.height_mm],
            speed_mm_per_s: lift.speed_mm_per_s,
            accel_m_per_s2: lift.accel_m_per_s2,
        }
    }

    /// Back down by the same height.
    pub fn down(lift: &LiftProfile) -> Self {
        Self {
            delta_mm: [0.0, 0.0, -lift.height_mm],
            ..Self::up(lift)
        }
    }
}

/// Where the tool is and whether it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmState {
    /// Tool position in the base frame, mm.
    pub position_mm: [f64; 3],
    /// Whether a move is under way (or the tool still coming to rest).
    pub moving: bool,
}

/// What the arm reported, and when on the gripper's clock: the tool's path through a
/// lift, for the run log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSample {
    /// Gripper clock when the arm was read, s.
    pub t_s: f64,
    /// The arm then.
    pub state: ArmState,
}

/// An arm that can move the gripper in straight lines and report faults.
///
/// Every method reports a fault (a protective stop, a lost connection) as an error:
/// [`GripperError::Arm`] naming the arm.
pub trait Arm {
    /// Starts a straight move; returns once it is under way.
    fn start_move(&mut self, m: &ArmMove) -> Result<(), GripperError>;

    /// The arm now.
    fn state(&mut self) -> Result<ArmState, GripperError>;

    /// Brings the arm to rest. Best effort; called on error paths.
    fn stop(&mut self) -> Result<(), GripperError>;

    /// A short name for messages and logs (`ur:192.168.1.10`).
    fn name(&self) -> String;
}

impl<A: Arm + ?Sized> Arm for &mut A {
    fn start_move(&mut self, m: &ArmMove) -> Result<(), GripperError> {
        (**self).start_move(m)
    }
    fn state(&mut self) -> Result<ArmState, GripperError> {
        (**self).state()
    }
    fn stop(&mut self) -> Result<(), GripperError> {
        (**self).stop()
    }
    fn name(&self) -> String {
        (**self).name()
    }
}

/// How long [`Mounted::set_down`] waits for a move to end, beyond what the lift takes, s.
const MOVE_MARGIN_S: f64 = 5.0;

/// How often [`Mounted::set_down`] looks at the arm while it moves, s.
const ARM_POLL_S: f64 = 0.01;

/// Most arm readings [`Mounted`] keeps until they are taken (a set-down polls every
/// [`ARM_POLL_S`] for well under this; a caller that never takes them keeps the newest).
const MAX_SAMPLES: usize = 4096;

/// A gripper carried by an arm.
pub struct Mounted<G, A> {
    gripper: G,
    arm: A,
    lift: Option<LiftProfile>,
    /// What the arm reported since [`Gripper::take_arm_samples`] was last called, at
    /// most [`MAX_SAMPLES`] of the newest.
    samples: std::collections::VecDeque<ArmSample>,
}

impl<G: Gripper, A: Arm> Mounted<G, A> {
    /// `gripper` on `arm`.
    pub fn new(gripper: G, arm: A) -> Self {
        Self {
            gripper,
            arm,
            lift: None,
            samples: std::collections::VecDeque::new(),
        }
    }

    /// The arm now, kept for the log.
    fn arm_state(&mut self) -> Result<ArmState, GripperError> {
        let state = self.arm.state()?;
        if self.samples.len() == MAX_SAMPLES {
            self.samples.pop_front();
        }
        self.samples.push_back(ArmSample {
            t_s: self.gripper.now_s(),
            state,
        });
        Ok(state)
    }

    /// The arm.
    pub fn arm(&mut self) -> &mut A {
        &mut self.arm
    }

    /// The gripper.
    pub fn gripper(&mut self) -> &mut G {
        &mut self.gripper
    }

    /// Waits, on the gripper's clock, until the arm is at rest, at most `limit_s`.
    fn wait_still(&mut self, limit_s: f64) -> Result<(), GripperError> {
        let start_s = self.gripper.now_s();
        while self.arm_state()?.moving {
            if self.gripper.now_s() - start_s > limit_s {
                return Err(GripperError::Arm {
                    device: self.arm.name(),
                    detail: format!("still moving after {limit_s:.1} s"),
                });
            }
            self.gripper.wait(ARM_POLL_S);
        }
        Ok(())
    }
}

impl<G: Gripper, A: Arm> Gripper for Mounted<G, A> {
    fn command(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        self.gripper.command(command)
    }

    /// The gripper's state, after checking the arm: an arm fault mid-lift ends the grasp.
    fn read_state(&mut self) -> Result<GripperState, GripperError> {
        let state = self.gripper.read_state()?;
        self.arm_state()?;
        Ok(state)
    }

    fn now_s(&self) -> f64 {
        self.gripper.now_s()
    }

    fn wait(&mut self, duration_s: f64) {
        self.gripper.wait(duration_s)
    }

    fn begin_lift(&mut self, profile: &LiftProfile) -> Result<bool, GripperError> {
        self.arm.start_move(&ArmMove::up(profile))?;
        self.lift = Some(*profile);
        Ok(true)
    }

    /// Waits for the lift to end, then lowers by as much.
    fn set_down(&mut self) -> Result<bool, GripperError> {
        let Some(lift) = self.lift.take() else {
            return Ok(false);
        };
        let limit_s = lift.duration_s() + MOVE_MARGIN_S;
        self.wait_still(limit_s)?;
        self.arm.start_move(&ArmMove::down(&lift))?;
        self.wait_still(limit_s)?;
        Ok(true)
    }

    fn ground_truth(&self) -> Option<GroundTruth> {
        self.gripper.ground_truth()
    }

    fn take_arm_samples(&mut self) -> Vec<ArmSample> {
        std::mem::take(&mut self.samples).into()
    }

    fn name(&self) -> String {
        format!("{} on {}", self.gripper.name(), self.arm.name())
    }

    /// Stops the arm and makes the gripper safe, both whatever the other does.
    fn make_safe(&mut self) -> Result<(), GripperError> {
        let arm = self.arm.stop();
        let gripper = self.gripper.make_safe();
        gripper.and(arm)
    }
}
