//! Re-running a controller on a recorded sensor stream.
//!
//! [`ReplayGripper`] answers each `read_state` with the next recorded sample and keeps
//! the clock the recording kept (after a command: the time it was recorded at; after a
//! read: the sample's time; a wait adds its duration), so a deterministic controller fed
//! the same readings takes the same decisions. [`verify`] runs one and compares what it
//! commands with what was recorded.
//!
//! ```
//! use deligrasp_core::controller::{run_adaptive_observed, ControllerConfig};
//! use deligrasp_core::{params::{Estimates, GraspParams}, sim::{SimConfig, SimGripper, SimObject}};
//! use deligrasp_log::{replay, MemoryObserver, Run};
//! use deligrasp_log::messages::{OutcomeMessage, RunMetadata};
//!
//! let params = GraspParams::from_estimates(&Estimates::new(30.0, 0.6, 300.0, 45.0, 1.0),
//!     &Default::default(), &Default::default()).unwrap();
//! let config = ControllerConfig::default();
//! let mut sim = SimGripper::new(SimObject::new("foam", 45.0, 28.0, 250.0, 0.6),
//!     SimConfig::default(), 1);
//! let mut seen = MemoryObserver::default();
//! let report = run_adaptive_observed(&mut sim, &params, &config, &mut seen, "dg").unwrap();
//! // A run as the reader would return it.
//! let run = Run { commands: seen.commands, samples: seen.samples, steps: seen.steps,
//!     metadata: Some(RunMetadata { arm_lifts: true, ..Default::default() }),
//!     outcome: Some(OutcomeMessage { report: Some(report), ..Default::default() }),
//!     ..Default::default() };
//! let check = replay::verify(&run, |gripper, observer|
//!     run_adaptive_observed(gripper, &params, &config, observer, "dg"));
//! assert!(check.passed(), "{:?}", check.first_difference);
//! ```

use deligrasp_core::controller::{GraspReport, Observer};
use deligrasp_core::gripper::{GroundTruth, LiftProfile};
use deligrasp_core::{Gripper, GripperCommand, GripperError, GripperState};
use serde::Serialize;
use serde_json::Value;

use crate::messages::CommandMessage;
use crate::observer::MemoryObserver;
use crate::reader::Run;

/// A gripper that plays a recording back. See the [module docs](self).
#[derive(Debug, Clone)]
pub struct ReplayGripper {
    samples: Vec<GripperState>,
    next_sample: usize,
    command_times_s: Vec<f64>,
    commands: usize,
    clock_s: f64,
    arm_lifts: bool,
    ground_truth: Option<GroundTruth>,
    ran_out: bool,
}

impl ReplayGripper {
    /// A gripper replaying `run`'s samples, clock, lift and ground truth.
    pub fn new(run: &Run) -> Self {
        let meta = run.metadata.as_ref();
        Self {
            samples: run.samples.iter().map(|s| s.state()).collect(),
            next_sample: 0,
            command_times_s: run.commands.iter().map(|c| c.t_s).collect(),
            commands: 0,
            clock_s: meta.map_or(0.0, |m| m.gripper_start_s),
            arm_lifts: meta.is_some_and(|m| m.arm_lifts),
            ground_truth: run
                .outcome
                .as_ref()
                .and_then(|o| o.report.as_ref())
                .and_then(|r| r.ground_truth),
            ran_out: false,
        }
    }

    /// Samples handed out so far.
    pub fn samples_used(&self) -> usize {
        self.next_sample
    }

    /// The controller asked for a sample after the last recorded one.
    pub fn ran_out(&self) -> bool {
        self.ran_out
    }
}

impl Gripper for ReplayGripper {
    fn command(&mut self, _command: GripperCommand) -> Result<(), GripperError> {
        if let Some(&t_s) = self.command_times_s.get(self.commands) {
            self.clock_s = t_s;
        }
        self.commands += 1;
        Ok(())
    }

    fn read_state(&mut self) -> Result<GripperState, GripperError> {
        match self.samples.get(self.next_sample) {
            Some(&state) => {
                self.next_sample += 1;
                self.clock_s = state.t_s;
                Ok(state)
            }
            None => {
                self.ran_out = true;
                Err(GripperError::Connection {
                    device: "replay".into(),
                    detail: format!(
                        "the recording has no sample after the {} recorded",
                        self.samples.len()
                    ),
                })
            }
        }
    }

    fn now_s(&self) -> f64 {
        self.clock_s
    }

    fn wait(&mut self, duration_s: f64) {
        if duration_s.is_finite() && duration_s > 0.0 {
            self.clock_s += duration_s;
        }
    }

    fn begin_lift(&mut self, _profile: &LiftProfile) -> Result<bool, GripperError> {
        Ok(self.arm_lifts)
    }

    fn ground_truth(&self) -> Option<GroundTruth> {
        self.ground_truth
    }

    fn name(&self) -> String {
        "replay".into()
    }
}

/// What [`verify`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verification {
    /// Commands in the recording.
    pub commands_recorded: usize,
    /// Commands the replayed controller issued.
    pub commands_replayed: usize,
    /// Samples in the recording.
    pub samples_recorded: usize,
    /// Samples the replayed controller read.
    pub samples_used: usize,
    /// The first difference, in words; `None` when the replay matches.
    pub first_difference: Option<String>,
}

impl Verification {
    /// The replay issued the same commands and reached the same report.
    pub fn passed(&self) -> bool {
        self.first_difference.is_none()
    }
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

fn describe(c: &CommandMessage) -> String {
    format!(
        "{:?} aperture {} mm, force limit {} N at t {:.4} s",
        c.phase, c.aperture_mm, c.force_limit_n, c.t_s
    )
}

/// The first index where two command streams differ, in words.
pub fn first_command_difference(
    recorded: &[CommandMessage],
    replayed: &[CommandMessage],
) -> Option<String> {
    for (i, (r, p)) in recorded.iter().zip(replayed).enumerate() {
        if r.phase != p.phase
            || !same(r.aperture_mm, p.aperture_mm)
            || !same(r.force_limit_n, p.force_limit_n)
        {
            return Some(format!(
                "command {i}: recorded {}, replayed {}",
                describe(r),
                describe(p)
            ));
        }
    }
    match recorded.len().cmp(&replayed.len()) {
        std::cmp::Ordering::Greater => Some(format!(
            "command {}: recorded {}, the replay issued only {} commands",
            replayed.len(),
            describe(&recorded[replayed.len()]),
            replayed.len()
        )),
        std::cmp::Ordering::Less => Some(format!(
            "command {}: the recording has only {} commands, the replay issued {}",
            recorded.len(),
            recorded.len(),
            describe(&replayed[recorded.len()])
        )),
        std::cmp::Ordering::Equal => None,
    }
}

/// The path of the first difference between two JSON trees (`outcome.kind`,
/// `steps[3].contact_force_n`), with both values.
pub fn first_json_difference(a: &Value, b: &Value) -> Option<String> {
    fn walk(a: &Value, b: &Value, path: &str) -> Option<String> {
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                for (k, va) in x {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    match y.get(k) {
                        Some(vb) => {
                            if let Some(d) = walk(va, vb, &p) {
                                return Some(d);
                            }
                        }
                        None => return Some(format!("{p}: {va} vs missing")),
                    }
                }
                y.keys()
                    .find(|k| !x.contains_key(*k))
                    .map(|k| format!("{path}.{k}: missing vs {}", y[k]))
            }
            (Value::Array(x), Value::Array(y)) => {
                for (i, (va, vb)) in x.iter().zip(y).enumerate() {
                    if let Some(d) = walk(va, vb, &format!("{path}[{i}]")) {
                        return Some(d);
                    }
                }
                (x.len() != y.len()).then(|| format!("{path}: {} items vs {}", x.len(), y.len()))
            }
            _ => (a != b).then(|| format!("{path}: {a} vs {b}")),
        }
    }
    walk(a, b, "")
}

/// Runs `controller` on a [`ReplayGripper`] of `run` and compares the commands it
/// issues, then its report, with the recording. The closure gets the gripper and an
/// observer to pass to the controller.
pub fn verify<F>(run: &Run, controller: F) -> Verification
where
    F: FnOnce(&mut ReplayGripper, &mut dyn Observer) -> Result<GraspReport, GripperError>,
{
    let mut gripper = ReplayGripper::new(run);
    let mut seen = MemoryObserver::default();
    let result = controller(&mut gripper, &mut seen);
    let mut first_difference = first_command_difference(&run.commands, &seen.commands);
    if first_difference.is_none() {
        let recorded = run.outcome.as_ref().and_then(|o| o.report.as_ref());
        first_difference = match (&result, recorded) {
            (Ok(replayed), Some(recorded)) => {
                // Timings come from reading the clock between samples, which on hardware
                // a replay cannot reproduce; every decision is in the rest of the report.
                let without_timings = |r: &GraspReport| {
                    let mut v = crate::json::to_value(r).unwrap_or(Value::Null);
                    if let Some(map) = v.as_object_mut() {
                        map.remove("timings");
                    }
                    v
                };
                let a = without_timings(recorded);
                let b = without_timings(replayed);
                first_json_difference(&a, &b).map(|d| format!("report (recorded vs replayed): {d}"))
            }
            (Ok(_), None) if run.outcome.is_some() => {
                Some("the recorded run ended without a report; the replay finished with one".into())
            }
            (Err(e), Some(_)) => Some(format!(
                "the replayed controller stopped after {} samples: {e}",
                gripper.samples_used()
            )),
            _ => None,
        };
    }
    Verification {
        commands_recorded: run.commands.len(),
        commands_replayed: seen.commands.len(),
        samples_recorded: run.samples.len(),
        samples_used: gripper.samples_used(),
        first_difference,
    }
}
