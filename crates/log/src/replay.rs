//! Re-running a controller on a recorded sensor stream.
//!
//! [`ReplayGripper`] answers each `read_state` with the next recorded sample and keeps
//! the clock the recording kept (after a command: the time it was recorded at; after a
//! read: the sample's time; a wait adds its duration), so a deterministic controller fed
//! the same readings takes the same decisions. [`verify`] runs one and compares what it
//! commands with what was recorded.
//!
//! A run that was interrupted ([`Run::interrupted`]: killed, cut short, stopped by
//! Ctrl-C) is compared up to where its recording ends ([`Extent`]): the recorder writes
//! messages in the order they happen, so its recording is the run's stream of messages
//! cut at one point after its last sample. Everything recorded must match, nothing may
//! be missing before that point, and what the replay does after it is not compared (nor
//! is the report, which an interrupted run does not have).
//!
//! ```
//! use deligrasp_core::controller::{run_adaptive_observed, ControllerConfig};
//! use deligrasp_core::{params::{Estimates, GraspParams}, sim::{SimConfig, SimGripper, SimObject}};
//! use deligrasp_log::{replay, MemoryObserver, Run};
//! use deligrasp_log::messages::{OutcomeMessage, RunMetadata};
//!
//! let params = GraspParams::from_estimates(&Estimates { mass_g: 30.0, friction_coefficient: 0.6, k_n_per_m: 300.0, width_mm: 45.0, dx_mm: 1.0, ..Estimates::PICK },
//!     &Default::default(), &Default::default()).unwrap();
//! let config = ControllerConfig::default();
//! let mut sim = SimGripper::new(SimObject { name: "foam".to_string(), width_mm: 45.0, mass_g: 28.0, k_n_per_m: 250.0, friction_coefficient: 0.6, ..SimObject::PLAIN },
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

use deligrasp_core::controller::{GraspReport, Observer, Phase, StepRecord};
use deligrasp_core::gripper::{GroundTruth, LiftProfile};
use deligrasp_core::{Gripper, GripperCommand, GripperError, GripperState};
use serde::Serialize;
use serde_json::Value;

use crate::messages::{CommandMessage, SampleMessage};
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
    /// Whether the recorded run's arm set the object down (the report says).
    arm_sets_down: bool,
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
            arm_sets_down: run
                .outcome
                .as_ref()
                .and_then(|o| o.report.as_ref())
                .is_some_and(|r| r.set_down),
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

    fn set_down(&mut self) -> Result<bool, GripperError> {
        Ok(self.arm_sets_down)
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
    /// For an interrupted run: the gripper time its recording ends at, s, up to which
    /// the replay was compared. `None`: the run was complete, compared to its end.
    pub recorded_until_s: Option<f64>,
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

/// How much of a run its recording holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extent {
    /// All of it, to its outcome.
    Complete,
    /// Up to some point after its last recorded sample (the run was interrupted).
    Interrupted {
        /// Samples recorded.
        samples: usize,
    },
}

impl Extent {
    /// How much of `run` its recording holds.
    pub fn of(run: &Run) -> Self {
        if run.interrupted() {
            Self::Interrupted {
                samples: run.samples.len(),
            }
        } else {
            Self::Complete
        }
    }
}

/// A controller's messages, with how many samples it had read before each command and
/// step: where each falls in the run's stream of messages.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SequencedObserver {
    /// Every command, sample and step.
    pub seen: MemoryObserver,
    /// Samples read before each command.
    pub samples_before_command: Vec<usize>,
    /// Samples read before each step.
    pub samples_before_step: Vec<usize>,
}

impl Observer for SequencedObserver {
    fn command(&mut self, phase: Phase, command: &GripperCommand, t_s: f64) {
        self.samples_before_command.push(self.seen.samples.len());
        self.seen.command(phase, command, t_s);
    }
    fn sample(&mut self, phase: Phase, state: &GripperState) {
        self.seen.sample(phase, state);
    }
    fn step(&mut self, step: &StepRecord) {
        self.samples_before_step.push(self.seen.samples.len());
        self.seen.step(step);
    }
    fn arm(&mut self, phase: Phase, sample: &deligrasp_core::arm::ArmSample) {
        self.seen.arm(phase, sample);
    }
}

impl SequencedObserver {
    /// The first difference of its commands from `recorded`, in words.
    pub fn command_difference(
        &self,
        recorded: &[CommandMessage],
        extent: Extent,
    ) -> Option<String> {
        let stream = Stream {
            what: "command",
            replayed: &self.seen.commands,
            samples_before: &self.samples_before_command,
        };
        stream.difference(recorded, extent, same_command, describe)
    }

    /// The first difference of its steps from `recorded`, in words.
    pub fn step_difference(&self, recorded: &[StepRecord], extent: Extent) -> Option<String> {
        let stream = Stream {
            what: "step",
            replayed: &self.seen.steps,
            samples_before: &self.samples_before_step,
        };
        let json = |s: &StepRecord| crate::json::to_value(s).unwrap_or(Value::Null);
        let same = |a: &StepRecord, b: &StepRecord| json(a) == json(b);
        stream.difference(recorded, extent, same, |s| json(s).to_string())
    }

    /// The first difference of its samples from `recorded` (a re-simulation's), in words.
    pub fn sample_difference(&self, recorded: &[SampleMessage], extent: Extent) -> Option<String> {
        let replayed = &self.seen.samples;
        let n = match extent {
            Extent::Interrupted { samples } if replayed.len() > samples => samples,
            _ => replayed.len(),
        };
        let json = |s: &[SampleMessage]| crate::json::to_value(s).unwrap_or_default();
        first_json_difference(&json(recorded), &json(&replayed[..n]))
    }
}

/// One kind of message a replay emitted, to compare with its recording.
struct Stream<'a, T> {
    what: &'static str,
    replayed: &'a [T],
    samples_before: &'a [usize],
}

impl<T> Stream<'_, T> {
    fn difference(
        &self,
        recorded: &[T],
        extent: Extent,
        same: impl Fn(&T, &T) -> bool,
        describe: impl Fn(&T) -> String,
    ) -> Option<String> {
        let what = self.what;
        let (n_rec, n_rep) = (recorded.len(), self.replayed.len());
        if let Some(i) = (0..n_rec.min(n_rep)).find(|&i| !same(&recorded[i], &self.replayed[i])) {
            let (r, p) = (describe(&recorded[i]), describe(&self.replayed[i]));
            return Some(format!("{what} {i}: recorded {r}, replayed {p}"));
        }
        if n_rec > n_rep {
            let r = describe(&recorded[n_rep]);
            return Some(format!(
                "{what} {n_rep}: recorded {r}, the replay issued only {n_rep} {what}s"
            ));
        }
        let Extent::Interrupted { samples } = extent else {
            return (n_rep > n_rec).then(|| {
                let p = describe(&self.replayed[n_rec]);
                format!(
                    "{what} {n_rec}: the recording has only {n_rec} {what}s, the replay issued {p}"
                )
            });
        };
        // Recorded: all before the first sample past the recording; missing: none before
        // its last sample.
        let before = |i: usize| self.samples_before.get(i).copied().unwrap_or(0);
        if let Some(i) = (0..n_rec).find(|&i| before(i) > samples) {
            return Some(format!(
                "{what} {i}: recorded, but the replay issues it after sample {}, which the \
                 recording does not have",
                before(i) - 1
            ));
        }
        (n_rep > n_rec && before(n_rec) < samples).then(|| {
            let p = describe(&self.replayed[n_rec]);
            format!(
                "{what} {n_rec}: the replay issued {p} before the recording's last sample, \
                 the recording does not have it"
            )
        })
    }
}

fn same_command(r: &CommandMessage, p: &CommandMessage) -> bool {
    r.phase == p.phase
        && same(r.aperture_mm, p.aperture_mm)
        && same(r.force_limit_n, p.force_limit_n)
}

/// The first index where two command streams of complete runs differ, in words.
pub fn first_command_difference(
    recorded: &[CommandMessage],
    replayed: &[CommandMessage],
) -> Option<String> {
    let stream = Stream {
        what: "command",
        replayed,
        samples_before: &[],
    };
    stream.difference(recorded, Extent::Complete, same_command, describe)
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
/// issues, then its report, with the recording; for an interrupted run, its commands and
/// steps up to where the recording ends (see the [module docs](self)). The closure gets
/// the gripper and an observer to pass to the controller.
pub fn verify<F>(run: &Run, controller: F) -> Verification
where
    F: FnOnce(&mut ReplayGripper, &mut dyn Observer) -> Result<GraspReport, GripperError>,
{
    let extent = Extent::of(run);
    let mut gripper = ReplayGripper::new(run);
    let mut seen = SequencedObserver::default();
    let result = controller(&mut gripper, &mut seen);
    let first_difference = match extent {
        Extent::Complete => seen
            .command_difference(&run.commands, extent)
            .or_else(|| report_difference(run, &result, gripper.samples_used())),
        Extent::Interrupted { .. } => seen
            .command_difference(&run.commands, extent)
            .or_else(|| seen.step_difference(&run.steps, extent)),
    };
    Verification {
        commands_recorded: run.commands.len(),
        commands_replayed: seen.seen.commands.len(),
        samples_recorded: run.samples.len(),
        samples_used: gripper.samples_used(),
        first_difference,
        recorded_until_s: recorded_until(run, extent),
    }
}

/// `Some(t)`, the time an interrupted run's recording ends at; `None` for a complete run.
pub fn recorded_until(run: &Run, extent: Extent) -> Option<f64> {
    matches!(extent, Extent::Interrupted { .. }).then(|| run.recorded_until_s())
}

/// How the replayed controller's end differs from the recorded report of a complete run.
fn report_difference(
    run: &Run,
    result: &Result<GraspReport, GripperError>,
    samples_used: usize,
) -> Option<String> {
    let recorded = run.outcome.as_ref().and_then(|o| o.report.as_ref());
    match (result, recorded) {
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
        (Ok(_), None) => {
            Some("the recorded run ended without a report; the replay finished with one".into())
        }
        (Err(e), Some(_)) => Some(format!(
            "the replayed controller stopped after {samples_used} samples: {e}"
        )),
        (Err(_), None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(aperture_mm: f64) -> CommandMessage {
        let c = GripperCommand {
            aperture_mm,
            force_limit_n: 0.2,
        };
        CommandMessage::new(Phase::Close, &c, 0.0)
    }

    /// A replay that issued commands at these apertures, each after that many samples.
    fn replayed(commands: &[(f64, usize)]) -> SequencedObserver {
        let mut seen = SequencedObserver::default();
        for &(aperture_mm, samples) in commands {
            seen.seen.commands.push(command(aperture_mm));
            seen.samples_before_command.push(samples);
        }
        seen
    }

    #[test]
    fn an_interrupted_recording_is_compared_up_to_where_it_ends() {
        let recorded = [command(22.0), command(21.0)];
        let cut = Extent::Interrupted { samples: 10 };
        // The replay went on after the recording's last sample: the same up to there.
        let seen = replayed(&[(22.0, 0), (21.0, 5), (20.0, 10)]);
        assert_eq!(seen.command_difference(&recorded, cut), None);
        // A complete recording has to have that third command.
        let d = seen
            .command_difference(&recorded, Extent::Complete)
            .unwrap();
        assert!(
            d.starts_with("command 2: the recording has only 2 commands"),
            "{d}"
        );
        // Issued before the recording's last sample, yet not recorded: a difference.
        let seen = replayed(&[(22.0, 0), (21.0, 5), (20.0, 9)]);
        let d = seen.command_difference(&recorded, cut).unwrap();
        assert!(d.contains("before the recording's last sample"), "{d}");
        // Recorded, but the replay issues it only after a sample the recording lacks.
        let seen = replayed(&[(22.0, 0), (21.0, 11)]);
        let d = seen.command_difference(&recorded, cut).unwrap();
        assert!(
            d.starts_with("command 1: recorded, but the replay issues it after sample 10"),
            "{d}"
        );
        // And a recorded command the replay does not issue is always one.
        let seen = replayed(&[(22.0, 0)]);
        let d = seen.command_difference(&recorded, cut).unwrap();
        assert!(d.contains("the replay issued only 1 commands"), "{d}");
        let seen = replayed(&[(22.0, 0), (20.5, 5)]);
        let d = seen.command_difference(&recorded, cut).unwrap();
        assert!(
            d.starts_with("command 1: recorded Close aperture 21 mm"),
            "{d}"
        );
    }

    /// A gripper on a loaded machine: its clock has run on each time the controller
    /// looks at it, past the time its last reading was taken, as a wall clock does when
    /// the controller is late.
    struct Late {
        sim: deligrasp_core::sim::SimGripper,
        lag_s: std::cell::Cell<f64>,
    }

    impl Gripper for Late {
        fn command(&mut self, command: GripperCommand) -> Result<(), GripperError> {
            self.sim.command(command)
        }
        fn read_state(&mut self) -> Result<GripperState, GripperError> {
            self.sim.read_state()
        }
        fn now_s(&self) -> f64 {
            self.lag_s.set(self.lag_s.get() + 0.0007);
            self.sim.now_s() + self.lag_s.get()
        }
        fn wait(&mut self, duration_s: f64) {
            self.sim.wait(duration_s);
        }
        fn begin_lift(&mut self, profile: &LiftProfile) -> Result<bool, GripperError> {
            self.sim.begin_lift(profile)
        }
        fn name(&self) -> String {
            "late".into()
        }
    }

    /// Settling and holding are timed by what was read, so a run recorded on a clock that
    /// a loaded machine made late replays to the same commands, steps and report.
    #[test]
    fn a_run_recorded_on_a_late_clock_replays_the_same() {
        use deligrasp_core::controller::{run_adaptive_observed, ControllerConfig};
        use deligrasp_core::params::{Estimates, GraspParams};
        let raspberry = deligrasp_core::catalog::find("raspberry").unwrap();
        // Planned from the berry's own properties.
        let estimates = Estimates {
            mass_g: raspberry.mass_g,
            friction_coefficient: raspberry.friction_coefficient,
            k_n_per_m: raspberry.measured_k_n_per_m,
            width_mm: raspberry.width_mm,
            dx_mm: 1.0,
            ..Estimates::PICK
        };
        let params =
            GraspParams::from_estimates(&estimates, &Default::default(), &Default::default())
                .unwrap();
        let config = ControllerConfig::default();
        let sim =
            deligrasp_core::sim::SimGripper::new(raspberry.sim_object(), Default::default(), 1);
        let mut late = Late {
            sim,
            lag_s: std::cell::Cell::new(0.0),
        };
        let mut recorded = SequencedObserver::default();
        let report = run_adaptive_observed(&mut late, &params, &config, &mut recorded, "dg");
        let seen = recorded.seen;
        assert!(seen.steps.len() > 2, "{} steps", seen.steps.len());
        let run = Run {
            // The simulator lifts, as an arm would.
            metadata: Some(crate::messages::RunMetadata {
                arm_lifts: true,
                ..Default::default()
            }),
            commands: seen.commands,
            samples: seen.samples,
            steps: seen.steps,
            outcome: Some(crate::messages::OutcomeMessage {
                report: Some(report.unwrap()),
                ..Default::default()
            }),
            ..Run::default()
        };
        let v = verify(&run, |g, o| {
            run_adaptive_observed(g, &params, &config, o, "dg")
        });
        assert_eq!(v.first_difference, None);
        assert_eq!(v.samples_used, v.samples_recorded);
    }
}
