//! Stopping a run from outside the control loop: a signal handler, or a log writer that
//! can no longer write, asks through a [`StopRequest`]; the [`Stoppable`] gripper wrapper
//! turns the request into an error at the controller's next command or read, so the
//! controller ends the way it ends on any fault and the caller leaves the gripper safe.
//!
//! ```
//! use deligrasp_core::stop::{StopRequest, Stoppable};
//! use deligrasp_core::{catalog, sim::{SimConfig, SimGripper}, Gripper, GripperError};
//!
//! let stop = StopRequest::new();
//! let berry = catalog::find("raspberry").unwrap().sim_object();
//! let mut gripper = Stoppable::new(SimGripper::new(berry, SimConfig::default(), 0), stop.clone());
//! assert!(gripper.read_state().is_ok());
//! stop.request(GripperError::Interrupted);
//! assert_eq!(gripper.read_state().unwrap_err(), GripperError::Interrupted);
//! assert!(gripper.make_safe().is_ok()); // what the stop is for still gets through
//! ```

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::gripper::{Gripper, GripperCommand, GripperError, GripperState, GroundTruth};
use crate::LiftProfile;

/// A shared request to stop a run; cheap to clone and to check from the control loop.
#[derive(Debug, Clone, Default)]
pub struct StopRequest {
    inner: Arc<Inner>,
}

#[derive(Debug, Default)]
struct Inner {
    requested: AtomicBool,
    why: Mutex<Option<GripperError>>,
    /// A [`Stoppable`] gripper is watching this request.
    armed: AtomicBool,
    /// Its [`Gripper::make_safe`] has returned since.
    safe: AtomicBool,
}

/// How often [`StopRequest::wait_until_safe`] looks.
const SAFE_POLL: Duration = Duration::from_millis(5);

impl StopRequest {
    /// A request nobody has made yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the run to stop with `why` as its error. The first request wins: a later
    /// one (a second signal, the log failing while the run stops) keeps the first reason.
    pub fn request(&self, why: GripperError) {
        // A poisoned lock only means another requester panicked; the reason still counts.
        let mut slot = self.inner.why.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            *slot = Some(why);
        }
        self.inner.requested.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was requested.
    pub fn is_requested(&self) -> bool {
        self.inner.requested.load(Ordering::SeqCst)
    }

    /// The error the run stops with, if a stop was requested.
    pub fn reason(&self) -> Option<GripperError> {
        if !self.is_requested() {
            return None;
        }
        let slot = self.inner.why.lock().unwrap_or_else(|p| p.into_inner());
        slot.clone()
    }

    /// `Err` with the stop's reason once a stop was requested.
    pub fn check(&self) -> Result<(), GripperError> {
        match self.reason() {
            Some(why) => Err(why),
            None => Ok(()),
        }
    }

    /// Waits until the gripper watching this request (if any) has been made safe, for at
    /// most `timeout`; `true` if it was (or none is watching). Whoever must end the
    /// process at once (a second Ctrl-C) waits here first, so the release already on its
    /// way reaches the servos.
    pub fn wait_until_safe(&self, timeout: Duration) -> bool {
        let started = Instant::now();
        loop {
            let i = &self.inner;
            if !i.armed.load(Ordering::SeqCst) || i.safe.load(Ordering::SeqCst) {
                return true;
            }
            if started.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(SAFE_POLL);
        }
    }
}

/// Whatever may stop a run, asked before each command, read and lift: a
/// [`StopRequest`], or a source that must poll (the Python binding checks the
/// interpreter's pending signals).
pub trait StopSource {
    /// `Err` with the reason once the run must stop.
    fn check(&mut self) -> Result<(), GripperError>;

    /// A gripper now watches this source (see [`StopRequest::wait_until_safe`]).
    fn arm(&self) {}

    /// That gripper's [`Gripper::make_safe`] has returned.
    fn made_safe(&self) {}
}

/// A source the caller keeps (to read what it saw after the run) watches as it would.
impl<S: StopSource + ?Sized> StopSource for &mut S {
    fn check(&mut self) -> Result<(), GripperError> {
        (**self).check()
    }

    fn arm(&self) {
        (**self).arm();
    }

    fn made_safe(&self) {
        (**self).made_safe();
    }
}

impl StopSource for StopRequest {
    fn check(&mut self) -> Result<(), GripperError> {
        StopRequest::check(self)
    }

    fn arm(&self) {
        self.inner.safe.store(false, Ordering::SeqCst);
        self.inner.armed.store(true, Ordering::SeqCst);
    }

    fn made_safe(&self) {
        self.inner.safe.store(true, Ordering::SeqCst);
    }
}

/// A gripper whose commands, reads and lifts fail with the stop's reason once its
/// [`StopSource`] says stop. [`Gripper::make_safe`] always goes through: it is what
/// stopping is for.
#[derive(Debug)]
pub struct Stoppable<G, S = StopRequest> {
    gripper: G,
    stop: S,
}

impl<G: Gripper, S: StopSource> Stoppable<G, S> {
    /// Wraps `gripper`, watching `stop`.
    pub fn new(gripper: G, stop: S) -> Self {
        stop.arm();
        Self { gripper, stop }
    }

    /// The stop source (to take what it saw after a run).
    pub fn source_mut(&mut self) -> &mut S {
        &mut self.stop
    }

    /// The wrapped gripper.
    pub fn inner(&self) -> &G {
        &self.gripper
    }

    /// The wrapped gripper, mutably (for its counters after a run).
    pub fn inner_mut(&mut self) -> &mut G {
        &mut self.gripper
    }

    /// Unwraps the gripper.
    pub fn into_inner(self) -> G {
        self.gripper
    }
}

impl<G: Gripper, S: StopSource> Gripper for Stoppable<G, S> {
    fn command(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        self.stop.check()?;
        self.gripper.command(command)
    }
    fn read_state(&mut self) -> Result<GripperState, GripperError> {
        self.stop.check()?;
        self.gripper.read_state()
    }
    fn now_s(&self) -> f64 {
        self.gripper.now_s()
    }
    fn wait(&mut self, duration_s: f64) {
        self.gripper.wait(duration_s)
    }
    fn begin_lift(&mut self, profile: &LiftProfile) -> Result<bool, GripperError> {
        self.stop.check()?;
        self.gripper.begin_lift(profile)
    }
    fn set_down(&mut self) -> Result<bool, GripperError> {
        self.stop.check()?;
        self.gripper.set_down()
    }
    fn ground_truth(&self) -> Option<GroundTruth> {
        self.gripper.ground_truth()
    }
    fn take_arm_samples(&mut self) -> Vec<crate::arm::ArmSample> {
        self.gripper.take_arm_samples()
    }
    fn name(&self) -> String {
        self.gripper.name()
    }
    fn make_safe(&mut self) -> Result<(), GripperError> {
        let made = self.gripper.make_safe();
        self.stop.made_safe();
        made
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_reason_wins() {
        let stop = StopRequest::new();
        assert!(stop.check().is_ok());
        stop.request(GripperError::Stopped("the log failed".into()));
        stop.request(GripperError::Interrupted);
        assert_eq!(
            stop.check(),
            Err(GripperError::Stopped("the log failed".into()))
        );
        assert!(stop.clone().is_requested());
    }

    #[test]
    fn waiting_for_the_safe_state_ends_once_the_gripper_is_safe() {
        let stop = StopRequest::new();
        // Nobody watching: nothing to wait for.
        assert!(stop.wait_until_safe(Duration::ZERO));
        let berry = crate::catalog::find("raspberry").unwrap().sim_object();
        let sim = crate::sim::SimGripper::new(berry, Default::default(), 0);
        let mut gripper = Stoppable::new(sim, stop.clone());
        assert!(!stop.wait_until_safe(Duration::ZERO), "armed, not yet safe");
        gripper.make_safe().unwrap();
        assert!(stop.wait_until_safe(Duration::ZERO));
    }
}
