//! The mechanics every strategy shares: sending commands, waiting for the fingers to
//! settle, closing step by step, holding with slip handling, and the final verdict.

use serde::{Deserialize, Serialize};

use super::stiffness;
use super::{AbortReason, ControllerConfig, GraspReport, Outcome, Timings};
use crate::arm::ArmSample;
use crate::gripper::{Gripper, GripperCommand, GripperError, GripperState, LiftProfile};
use crate::limits::GripperLimits;

/// How far short of its goal a finger pair must stop to count as stalled, mm.
const STALL_TOLERANCE_MM: f64 = 0.25;

/// Weight of the newest sample in the smoothed contact force used for slip detection.
const SLIP_SMOOTHING: f64 = 0.3;
/// Samples averaged into the slip reference at the start of a hold and after a correction.
const REFERENCE_SAMPLES: usize = 4;

/// Which part of a grasp a command or sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The first move to where closing starts.
    Approach,
    /// Stepping closed until the contact force is reached.
    Close,
    /// Lifting, holding and setting down.
    Hold,
    /// A correction after slip was detected.
    SlipResponse,
    /// Opening again (after a check, or after a guard fired).
    Release,
}

/// One controller step: a command and the state it settled to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StepRecord {
    /// Step number within the grasp, from 0.
    pub index: u32,
    /// Which part of the grasp.
    pub phase: Phase,
    /// Gripper clock when the step settled, s.
    pub t_s: f64,
    /// Commanded aperture, mm.
    pub command_aperture_mm: f64,
    /// Commanded force limit, N.
    pub force_limit_n: f64,
    /// Measured aperture after settling, mm.
    pub aperture_mm: f64,
    /// Sensed contact force after settling, N.
    pub contact_force_n: f64,
}

/// Receives everything a controller does, as it happens (for logs and live output).
pub trait Observer {
    /// A command was sent at gripper time `t_s`.
    fn command(&mut self, _phase: Phase, _command: &GripperCommand, _t_s: f64) {}
    /// A sensor sample was read.
    fn sample(&mut self, _phase: Phase, _state: &GripperState) {}
    /// A step completed.
    fn step(&mut self, _step: &StepRecord) {}
    /// The arm carrying the gripper was read (a gripper on an arm only).
    fn arm(&mut self, _phase: Phase, _sample: &ArmSample) {}
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {}

/// How to close: where from, in what steps, until what force.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Closing {
    pub start_aperture_mm: f64,
    pub dx_mm: f64,
    pub initial_force_n: f64,
    pub df_n: f64,
    pub target_force_n: f64,
    /// Stop when the force is strictly above the target (Algorithm 1) rather than at it.
    pub strictly_above: bool,
    pub limits: GripperLimits,
    /// `(damping, floor)`: re-derive the force step from the measured stiffness.
    pub measured_k_step: Option<(f64, f64)>,
}

/// Where closing ended.
#[derive(Debug, Clone)]
pub(crate) struct ClosingEnd {
    pub guard: Option<AbortReason>,
    pub aperture_mm: f64,
    pub force_limit_n: f64,
    pub state: GripperState,
    pub stiffness: Option<stiffness::Stiffness>,
}

/// What to do when a held object slips.
#[derive(Debug, Clone, Copy)]
pub(crate) enum SlipResponse {
    /// Nothing.
    None,
    /// Close `dx` and add `dF`, at most `max_responses` times (DeliGrasp).
    Step {
        dx_mm: f64,
        df_n: f64,
        max_responses: u32,
    },
    /// Raise force and close in proportion to the force drop, every sample (In-Motion).
    Proportional {
        kp_force: f64,
        kp_aperture_mm_per_n: f64,
        initial_force_n: f64,
        deadband_n: f64,
    },
}

impl Closing {
    /// Whether the contact force `f` has reached the target.
    fn reached(&self, f: f64) -> bool {
        if self.strictly_above {
            f > self.target_force_n
        } else {
            f >= self.target_force_n
        }
    }
}

/// Where closing has got to: the command it closes with and what it has measured.
struct ClosingProgress {
    x: f64,
    force: f64,
    /// Aperture where the contact force first passed the threshold, mm.
    contact_at_mm: Option<f64>,
    /// `(compression mm, force N)` since contact, for the stiffness fit.
    samples: Vec<(f64, f64)>,
    closing_steps: u32,
    last_move_mm: f64,
    df_n: f64,
}

impl ClosingProgress {
    fn start(c: &Closing) -> Self {
        Self {
            x: c.limits.clamp_aperture_mm(c.start_aperture_mm),
            force: c.limits.clamp_force_n(c.initial_force_n),
            contact_at_mm: None,
            samples: Vec::new(),
            closing_steps: 0,
            last_move_mm: 0.0,
            df_n: c.df_n,
        }
    }

    fn command(&self) -> GripperCommand {
        GripperCommand {
            aperture_mm: self.x,
            force_limit_n: self.force,
        }
    }

    /// Notes the first contact, and the compression and force of every reading after it.
    fn note_contact(&mut self, state: &GripperState, threshold_n: f64) {
        if self.contact_at_mm.is_none() && state.contact_force_n > threshold_n {
            self.contact_at_mm = Some(state.aperture_mm);
        }
        if let Some(at_mm) = self.contact_at_mm {
            self.samples
                .push((at_mm - state.aperture_mm, state.contact_force_n));
        }
    }

    /// One step closed: `dx` narrower and `dF` more force (the step re-derived from the
    /// stiffness measured so far, where the strategy asks for that).
    fn step(&mut self, c: &Closing) {
        self.x -= c.dx_mm;
        if let Some((damping, floor)) = c.measured_k_step {
            if let Some(k) = stiffness::fit(&self.samples).map(|s| s.k_n_per_m) {
                if k > 0.0 {
                    self.df_n = crate::physics::df_n(damping, k, c.dx_mm).max(floor);
                }
            }
        }
        self.force = (self.force + self.df_n).min(c.limits.max_force_n);
        self.closing_steps += 1;
    }
}

/// The hold's running state: the command it holds with and its slip reference.
struct Holding {
    x: f64,
    force: f64,
    /// The contact force the hold started with, N.
    initial_n: f64,
    reference_n: f64,
    smoothed_n: f64,
    /// The samples the reference is the mean of (refilled after a correction).
    window: Vec<f64>,
    responses: u32,
    /// Readings in a row without contact.
    lost: u32,
}

impl Holding {
    fn start(end: &ClosingEnd) -> Self {
        let initial_n = end.state.contact_force_n;
        Self {
            x: end.aperture_mm,
            force: end.force_limit_n,
            initial_n,
            reference_n: initial_n,
            smoothed_n: initial_n,
            window: Vec::with_capacity(REFERENCE_SAMPLES),
            responses: 0,
            lost: 0,
        }
    }

    /// Takes a reading into the reference while the window fills (true), so the
    /// reference is the mean of the first samples of the hold or after a correction.
    fn fill_reference(&mut self, contact_force_n: f64) -> bool {
        if self.window.len() >= REFERENCE_SAMPLES {
            return false;
        }
        self.window.push(contact_force_n);
        self.reference_n = self.window.iter().sum::<f64>() / self.window.len() as f64;
        self.smoothed_n = self.reference_n;
        true
    }

    /// Whether contact has been gone for a few readings in a row: the object has left
    /// the fingers.
    fn contact_lost(&mut self, contact_force_n: f64, threshold_n: f64) -> bool {
        self.lost = if contact_force_n < threshold_n {
            self.lost + 1
        } else {
            0
        };
        self.lost >= 3
    }

    /// Moves the held command to `(aperture, force)`, within the gripper's limits.
    fn correct(&mut self, (x, force): (f64, f64), limits: &GripperLimits) -> GripperCommand {
        self.x = x.max(limits.min_aperture_mm);
        self.force = force.min(limits.max_force_n);
        GripperCommand {
            aperture_mm: self.x,
            force_limit_n: self.force,
        }
    }
}

/// One grasp in progress on one gripper.
pub(crate) struct Session<'a, G: Gripper> {
    gripper: &'a mut G,
    config: &'a ControllerConfig,
    observer: &'a mut dyn Observer,
    steps: Vec<StepRecord>,
    started_s: f64,
    closed_s: f64,
    last_command: GripperCommand,
    last_state: Option<GripperState>,
    slip_events: u32,
    lifted: bool,
    /// Where closing started: the fingers open to it after a set-down, mm.
    approach_mm: f64,
    /// The last reading of the hold, kept when the fingers open after a set-down: the
    /// verdict is the hold's.
    held_state: Option<GripperState>,
    set_down: bool,
}

impl<'a, G: Gripper> Session<'a, G> {
    pub fn new(
        gripper: &'a mut G,
        config: &'a ControllerConfig,
        observer: &'a mut dyn Observer,
    ) -> Self {
        let started_s = gripper.now_s();
        Self {
            gripper,
            config,
            observer,
            steps: Vec::new(),
            started_s,
            closed_s: started_s,
            last_command: GripperCommand {
                aperture_mm: f64::NAN,
                force_limit_n: 0.0,
            },
            last_state: None,
            slip_events: 0,
            lifted: false,
            approach_mm: f64::NAN,
            held_state: None,
            set_down: false,
        }
    }

    fn elapsed_s(&self) -> f64 {
        self.gripper.now_s() - self.started_s
    }

    /// Sends `command`; returns the gripper time it was sent at, as recorded.
    pub fn send(&mut self, phase: Phase, command: GripperCommand) -> Result<f64, GripperError> {
        self.gripper.command(command)?;
        self.last_command = command;
        let sent_s = self.gripper.now_s();
        self.observer.command(phase, &command, sent_s);
        Ok(sent_s)
    }

    pub fn read(&mut self, phase: Phase) -> Result<GripperState, GripperError> {
        let read = self.gripper.read_state();
        if let Ok(state) = &read {
            self.observer.sample(phase, state);
        }
        // The arm's last report before a fault is logged too.
        self.pass_arm_samples(phase);
        let state = read?;
        self.last_state = Some(state);
        Ok(state)
    }

    /// Hands what the arm reported since the last time to the observer.
    fn pass_arm_samples(&mut self, phase: Phase) {
        for sample in self.gripper.take_arm_samples() {
            self.observer.arm(phase, &sample);
        }
    }

    /// Sends a command and polls until the fingers have stopped (two still readings in a
    /// row) or the settle timeout passes, then records the step.
    pub fn settle(
        &mut self,
        phase: Phase,
        command: GripperCommand,
    ) -> Result<GripperState, GripperError> {
        // Decisions go by the times recorded (the command's, each reading's), not by the
        // clock when the controller looks: a replay of the recording then takes them the
        // same way, however late a loaded machine got to each reading.
        let sent_s = self.send(phase, command)?;
        let deadline = sent_s + self.config.settle_timeout_s;
        let mut still = 0;
        let mut state = self.read(phase)?;
        loop {
            still = if state.moving { 0 } else { still + 1 };
            let read_s = state.t_s.max(sent_s);
            // A servo reads as still for a moment after a command, before it starts:
            // stillness counts only once the minimum settle time has passed.
            if (still >= 2 && read_s - sent_s >= self.config.min_settle_s) || read_s >= deadline {
                break;
            }
            // The next reading one poll period after this one, on the clock as it is now.
            self.wait_until(read_s + self.config.poll_period_s);
            state = self.read(phase)?;
        }
        let step = StepRecord {
            index: self.steps.len() as u32,
            phase,
            t_s: state.t_s,
            command_aperture_mm: command.aperture_mm,
            force_limit_n: command.force_limit_n,
            aperture_mm: state.aperture_mm,
            contact_force_n: state.contact_force_n,
        };
        self.observer.step(&step);
        self.steps.push(step);
        Ok(state)
    }

    /// Waits until gripper time `t_s`, looking at the clock once; no wait if it has passed.
    fn wait_until(&mut self, t_s: f64) {
        let now_s = self.gripper.now_s();
        if t_s > now_s {
            self.gripper.wait(t_s - now_s);
        }
    }

    /// Where the fingers open to after a set-down, when closing did not start from an
    /// approach (a single move to close): `aperture_mm`.
    pub fn open_after_set_down_to(&mut self, aperture_mm: f64) {
        self.approach_mm = aperture_mm;
    }

    /// Marks the end of the closing phase for the timings.
    pub fn mark_closed(&mut self) {
        self.closed_s = self.gripper.now_s();
    }

    /// Closes step by step until the contact force reaches the target or a guard fires.
    pub fn close(&mut self, c: &Closing) -> Result<ClosingEnd, GripperError> {
        let mut p = ClosingProgress::start(c);
        self.approach_mm = p.x;
        let mut state = self.settle(Phase::Approach, p.command())?;
        let guard = loop {
            p.note_contact(&state, self.config.contact_threshold_n);
            if c.reached(state.contact_force_n) {
                break None;
            }
            if let Some(reason) = self.closing_guard(c, &p, &state) {
                break Some(reason);
            }
            p.step(c);
            let from_mm = state.aperture_mm;
            state = self.settle(Phase::Close, p.command())?;
            p.last_move_mm = (from_mm - state.aperture_mm).abs();
        };
        self.closed_s = self.gripper.now_s();
        Ok(ClosingEnd {
            guard,
            aperture_mm: p.x,
            force_limit_n: p.force,
            state,
            stiffness: stiffness::fit(&p.samples),
        })
    }

    /// The guard that stops closing short of the force, checked in this order (the time
    /// limit reads the clock only when the guards before it pass).
    fn closing_guard(
        &self,
        c: &Closing,
        p: &ClosingProgress,
        state: &GripperState,
    ) -> Option<AbortReason> {
        let limits = &c.limits;
        // At the maximum force, short of the goal and no longer moving: closing cannot
        // add force. (A compliant servo is short of its goal whenever it presses, so
        // being short alone is not a stall.)
        if p.force >= limits.max_force_n
            && p.closing_steps > 0
            && state.aperture_mm > p.x + STALL_TOLERANCE_MM
            && p.last_move_mm < STALL_TOLERANCE_MM
        {
            return Some(AbortReason::MaxForce);
        }
        if p.closing_steps >= self.config.max_steps {
            return Some(AbortReason::MaxSteps);
        }
        if self.elapsed_s() > self.config.time_limit_s {
            return Some(AbortReason::TimeLimit);
        }
        if p.x - c.dx_mm < limits.min_aperture_mm {
            return Some(AbortReason::MinAperture);
        }
        None
    }

    /// Lifts (if an arm is attached) and holds for the lift plus `hold_s`, watching the
    /// contact force for slip and answering it as `response` says.
    pub fn hold(
        &mut self,
        end: &ClosingEnd,
        response: SlipResponse,
        limits: &GripperLimits,
        lift: &LiftProfile,
        hold_s: f64,
    ) -> Result<(), GripperError> {
        let mut h = Holding::start(end);
        let lifted = self.gripper.begin_lift(lift)?;
        self.lifted = lifted;
        let duration_s = if lifted { lift.duration_s() } else { 0.0 } + hold_s;
        let period_s = 1.0 / self.config.sample_hz;
        // Timed by the readings, as settling is, so that a replay holds as long.
        let start_s = end.state.t_s;
        let mut read_s = start_s;
        let mut tick = 0u64;
        while read_s - start_s < duration_s {
            tick += 1;
            self.wait_until(start_s + tick as f64 * period_s);
            let state = self.read(Phase::Hold)?;
            read_s = state.t_s.max(read_s);
            if h.fill_reference(state.contact_force_n) {
                continue;
            }
            // Smoothing keeps load-register noise from reading as slip.
            h.smoothed_n += SLIP_SMOOTHING * (state.contact_force_n - h.smoothed_n);
            if h.contact_lost(state.contact_force_n, self.config.contact_threshold_n) {
                break;
            }
            if let Some(next) = self.slip_correction(response, &mut h, state.contact_force_n) {
                let command = h.correct(next, limits);
                self.settle_quick(Phase::SlipResponse, command)?;
            }
        }
        Ok(())
    }

    /// The aperture and force to correct to after this hold reading, if `response`
    /// calls for one; counts the slip events it sees.
    fn slip_correction(
        &mut self,
        response: SlipResponse,
        h: &mut Holding,
        contact_force_n: f64,
    ) -> Option<(f64, f64)> {
        // In-Motion reacts to every reading against the force it started holding with.
        let drop_n = h.initial_n - contact_force_n;
        match response {
            SlipResponse::None => None,
            SlipResponse::Step {
                dx_mm,
                df_n,
                max_responses,
            } => {
                let threshold = self
                    .config
                    .slip_drop_n
                    .max(self.config.slip_drop_fraction * h.reference_n);
                if h.reference_n - h.smoothed_n > threshold {
                    self.slip_events += 1;
                    (h.responses < max_responses).then(|| {
                        h.responses += 1;
                        h.window.clear();
                        (h.x - dx_mm, h.force + df_n)
                    })
                } else {
                    None
                }
            }
            SlipResponse::Proportional {
                kp_force,
                kp_aperture_mm_per_n,
                initial_force_n,
                deadband_n,
            } => {
                let slip_n = if drop_n > deadband_n { drop_n } else { 0.0 };
                let error = slip_n.max(initial_force_n / 2.0 - contact_force_n);
                if drop_n > deadband_n {
                    self.slip_events += 1;
                }
                (error > 0.0).then_some((
                    h.x - kp_aperture_mm_per_n * error,
                    h.force + kp_force * error,
                ))
            }
        }
    }

    /// Sends a correction while holding without waiting to settle (the hold loop keeps
    /// sampling), and records it as a step.
    fn settle_quick(&mut self, phase: Phase, command: GripperCommand) -> Result<(), GripperError> {
        let sent_s = self.send(phase, command)?;
        let (aperture_mm, contact_force_n) = self
            .last_state
            .map_or((f64::NAN, f64::NAN), |s| (s.aperture_mm, s.contact_force_n));
        let step = StepRecord {
            index: self.steps.len() as u32,
            phase,
            t_s: sent_s,
            command_aperture_mm: command.aperture_mm,
            force_limit_n: command.force_limit_n,
            aperture_mm,
            contact_force_n,
        };
        self.observer.step(&step);
        self.steps.push(step);
        Ok(())
    }

    /// After a lift and hold: sets the object down if the gripper's arm can, then opens to
    /// where closing started. The report keeps the hold's last reading.
    pub fn set_down(&mut self) -> Result<(), GripperError> {
        if !self.lifted {
            return Ok(());
        }
        let set_down = self.gripper.set_down();
        // The way down is logged as the hold's end, however it went.
        self.pass_arm_samples(Phase::Hold);
        if !set_down? {
            return Ok(());
        }
        self.held_state = self.last_state;
        self.set_down = true;
        let force_limit_n = self.last_command.force_limit_n;
        self.release(self.approach_mm, force_limit_n)
    }

    /// Opens to `aperture_mm` at `force_limit_n` and waits for the fingers to stop.
    pub fn release(&mut self, aperture_mm: f64, force_limit_n: f64) -> Result<(), GripperError> {
        self.settle(
            Phase::Release,
            GripperCommand {
                aperture_mm,
                force_limit_n,
            },
        )?;
        Ok(())
    }

    /// The verdict and the report. `planned` is what the controller believes happened;
    /// the simulator's ground truth (damage, slip) overrides it, and on hardware a hold
    /// that ended without contact counts as slipped.
    pub fn finish(self, strategy: &str, planned: Outcome, end: &ClosingEnd) -> GraspReport {
        let truth = self.gripper.ground_truth();
        let last = self.held_state.or(self.last_state).unwrap_or(end.state);
        let contact_lost = last.contact_force_n < self.config.contact_threshold_n;
        let outcome = match (planned, truth) {
            (_, Some(t)) if t.damaged => Outcome::Damaged,
            (Outcome::Held, Some(t)) if t.dropped || t.slip_mm > self.config.slip_tolerance_mm => {
                Outcome::Slipped
            }
            (Outcome::Held, None) if contact_lost => Outcome::Slipped,
            (o, _) => o,
        };
        let now_s = self.gripper.now_s();
        GraspReport {
            strategy: strategy.to_string(),
            outcome,
            final_aperture_mm: last.aperture_mm,
            applied_force_n: self.last_command.force_limit_n,
            contact_force_n: end.state.contact_force_n,
            final_contact_force_n: last.contact_force_n,
            stiffness: end.stiffness,
            steps: self.steps,
            slip_events: self.slip_events,
            lifted: self.lifted,
            set_down: self.set_down,
            timings: Timings {
                closing_s: self.closed_s - self.started_s,
                hold_s: now_s - self.closed_s,
                total_s: now_s - self.started_s,
            },
            ground_truth: truth,
        }
    }
}
