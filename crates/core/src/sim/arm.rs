//! The simulated arm: the lift as an [`Arm`], so a simulated grasp lifts, holds and sets
//! down through [`Mounted`](crate::arm::Mounted) as one on a real arm does.
//!
//! The arm and the gripper it carries share the tool's motion: the arm starts and stops
//! moves, the gripper's clock runs them and its object feels them.
//!
//! ```
//! use deligrasp_core::arm::{Arm, ArmMove};
//! use deligrasp_core::{catalog, sim::{SimConfig, SimGripper}, Gripper, LiftProfile};
//! let mut sim = SimGripper::new(catalog::find("raspberry").unwrap().sim_object(), SimConfig::default(), 0);
//! let mut arm = sim.mount();
//! arm.start_move(&ArmMove::up(&LiftProfile::default())).unwrap();
//! sim.wait(0.3); // half way: 25 mm up, cruising
//! let state = arm.state().unwrap();
//! assert!((state.position_mm[2] - 25.0).abs() < 0.2 && state.moving);
//! sim.wait(1.0);
//! assert!(!arm.state().unwrap().moving);
//! ```

use std::sync::{Arc, Mutex, MutexGuard};

use super::carrier::Carrier;
use crate::arm::{Arm, ArmMove, ArmState};
use crate::gripper::{GripperError, LiftProfile};

/// A simulated arm carrying a [`SimGripper`](super::SimGripper); made by
/// [`SimGripper::mount`](super::SimGripper::mount). The tool starts at the base frame's
/// origin, where the object is grasped, and moves along straight trapezoidal profiles.
#[derive(Debug, Clone)]
pub struct SimArm {
    tool: Arc<Mutex<Tool>>,
}

/// The tool's motion.
#[derive(Debug, Clone, Copy)]
struct Tool {
    /// The gripper's clock as of its last step, s.
    now_s: f64,
    /// For an arm on its own: the wall clock's start, which times it instead.
    wall: Option<std::time::Instant>,
    /// Where the current (or last) move began, mm.
    from_mm: [f64; 3],
    motion: Option<Motion>,
    /// What the object is to feel next, for the gripper to take.
    news: Option<Carrier>,
}

/// A straight move under way.
#[derive(Debug, Clone, Copy)]
struct Motion {
    delta_mm: [f64; 3],
    /// Along the path: its length as the height.
    profile: LiftProfile,
    started_s: f64,
}

impl Tool {
    fn position_mm(&self) -> [f64; 3] {
        let Some(m) = self.motion else {
            return self.from_mm;
        };
        let share = m.profile.travelled_mm_at(self.now_s - m.started_s) / m.profile.height_mm;
        let mut at = self.from_mm;
        for (p, d) in at.iter_mut().zip(m.delta_mm) {
            *p += d * share;
        }
        at
    }

    fn moving(&self) -> bool {
        self.motion
            .is_some_and(|m| self.now_s - m.started_s < m.profile.duration_s())
    }
}

impl SimArm {
    /// An arm at rest at gripper time `now_s`.
    pub(super) fn new(now_s: f64) -> Self {
        Self {
            tool: Arc::new(Mutex::new(Tool {
                now_s,
                wall: None,
                from_mm: [0.0; 3],
                motion: None,
                news: None,
            })),
        }
    }

    /// A simulated arm on its own, timed by the wall clock, for a gripper that is not
    /// simulated: a real MAGPIE with no arm goes through the whole pick (lift, hold,
    /// set down, open) while nothing rises (`grasp --port ... --arm sim`).
    ///
    /// ```
    /// use deligrasp_core::arm::{Arm, ArmMove};
    /// use deligrasp_core::{sim::SimArm, LiftProfile};
    /// let mut arm = SimArm::on_wall_clock();
    /// arm.start_move(&ArmMove::up(&LiftProfile::default())).unwrap(); // 0.6 s
    /// assert!(arm.state().unwrap().moving);
    /// std::thread::sleep(std::time::Duration::from_millis(700));
    /// let state = arm.state().unwrap();
    /// assert!(!state.moving && (state.position_mm[2] - 50.0).abs() < 1e-9);
    /// ```
    pub fn on_wall_clock() -> Self {
        let arm = Self::new(0.0);
        arm.tool().wall = Some(std::time::Instant::now());
        arm
    }

    fn tool(&self) -> MutexGuard<'_, Tool> {
        // A tool is plain numbers: one a panicking holder left is still whole.
        let mut tool = self.tool.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(start) = tool.wall {
            tool.now_s = start.elapsed().as_secs_f64();
        }
        tool
    }

    /// The gripper's clock has reached `now_s`.
    pub(super) fn set_now(&self, now_s: f64) {
        self.tool().now_s = now_s;
    }

    /// What the object is to feel since the last call, if anything changed.
    pub(super) fn take_news(&self) -> Option<Carrier> {
        self.tool().news.take()
    }

    fn refuse(&self, detail: String) -> GripperError {
        GripperError::Arm {
            device: self.name(),
            detail,
        }
    }
}

impl Arm for SimArm {
    fn start_move(&mut self, m: &ArmMove) -> Result<(), GripperError> {
        let length_mm = m.delta_mm.iter().map(|d| d * d).sum::<f64>().sqrt();
        let finite = length_mm.is_finite();
        if !(finite && m.speed_mm_per_s > 0.0 && m.accel_m_per_s2 > 0.0) {
            return Err(self.refuse(format!("cannot make the move {m:?}")));
        }
        let mut tool = self.tool();
        tool.from_mm = tool.position_mm();
        tool.motion = None;
        if length_mm == 0.0 {
            return Ok(());
        }
        let profile = LiftProfile {
            accel_m_per_s2: m.accel_m_per_s2,
            speed_mm_per_s: m.speed_mm_per_s,
            height_mm: length_mm,
        };
        let started_s = tool.now_s;
        tool.motion = Some(Motion {
            delta_mm: m.delta_mm,
            profile,
            started_s,
        });
        tool.news = Some(Carrier::Lift {
            profile,
            started_s,
            vertical: m.delta_mm[2] / length_mm,
        });
        Ok(())
    }

    fn state(&mut self) -> Result<ArmState, GripperError> {
        let tool = self.tool();
        Ok(ArmState {
            position_mm: tool.position_mm(),
            moving: tool.moving(),
        })
    }

    /// Stops at once where the tool is (a simulation may brake as hard as it likes).
    fn stop(&mut self) -> Result<(), GripperError> {
        let mut tool = self.tool();
        tool.from_mm = tool.position_mm();
        tool.motion = None;
        tool.news = Some(Carrier::at_rest(tool.now_s));
        Ok(())
    }

    fn name(&self) -> String {
        "sim arm".into()
    }
}
