//! Controller observers: one that records, one that tees to two others.
//!
//! ```
//! use deligrasp_core::controller::{run_adaptive_observed, NoObserver, ControllerConfig};
//! use deligrasp_core::{params::{Estimates, GraspParams}, sim::{SimConfig, SimGripper, SimObject}};
//! use deligrasp_log::{RecorderOptions, RecordingObserver, Run, Tee};
//!
//! let params = GraspParams::from_estimates(&Estimates { mass_g: 30.0, friction_coefficient: 0.6, k_n_per_m: 300.0, width_mm: 45.0, dx_mm: 1.0, ..Estimates::PICK },
//!     &Default::default(), &Default::default()).unwrap();
//! let mut gripper = SimGripper::new(SimObject { name: "foam".to_string(), width_mm: 45.0, mass_g: 28.0, k_n_per_m: 250.0, friction_coefficient: 0.6, ..SimObject::PLAIN },
//!     SimConfig::default(), 42);
//! let dir = tempfile::tempdir().unwrap();
//! let recorder = RecorderOptions::new().create(&dir.path().join("r.mcap")).unwrap();
//! let mut printer = NoObserver; // e.g. the CLI's step printer
//! let mut recording = RecordingObserver::new(&recorder);
//! let report = run_adaptive_observed(&mut gripper, &params, &ControllerConfig::default(),
//!     &mut Tee::new(&mut printer, &mut recording), "dg").unwrap();
//! recorder.finish().unwrap();
//! let run = Run::read_file(&dir.path().join("r.mcap")).unwrap();
//! assert_eq!(run.steps, report.steps);
//! ```

use deligrasp_core::arm::ArmSample;
use deligrasp_core::controller::{Observer, Phase, StepRecord};
use deligrasp_core::{GripperCommand, GripperState};

use crate::recorder::Recorder;

/// Forwards every command, sample and step to a [`Recorder`] (never blocks).
#[derive(Debug, Clone, Copy)]
pub struct RecordingObserver<'a> {
    recorder: &'a Recorder,
}

impl<'a> RecordingObserver<'a> {
    /// An observer that records into `recorder`.
    pub fn new(recorder: &'a Recorder) -> Self {
        Self { recorder }
    }
}

impl Observer for RecordingObserver<'_> {
    fn command(&mut self, phase: Phase, command: &GripperCommand, t_s: f64) {
        self.recorder.command(phase, command, t_s);
    }
    fn sample(&mut self, phase: Phase, state: &GripperState) {
        self.recorder.sample(phase, state);
    }
    fn step(&mut self, step: &StepRecord) {
        self.recorder.step(step);
    }
    fn arm(&mut self, phase: Phase, sample: &ArmSample) {
        self.recorder.arm(phase, sample);
    }
}

/// Passes everything to two observers, first `a` then `b` (print and log at once).
pub struct Tee<'a> {
    a: &'a mut dyn Observer,
    b: &'a mut dyn Observer,
}

impl<'a> Tee<'a> {
    /// Tees to `a` and `b`.
    pub fn new(a: &'a mut dyn Observer, b: &'a mut dyn Observer) -> Self {
        Self { a, b }
    }
}

impl Observer for Tee<'_> {
    fn command(&mut self, phase: Phase, command: &GripperCommand, t_s: f64) {
        self.a.command(phase, command, t_s);
        self.b.command(phase, command, t_s);
    }
    fn sample(&mut self, phase: Phase, state: &GripperState) {
        self.a.sample(phase, state);
        self.b.sample(phase, state);
    }
    fn step(&mut self, step: &StepRecord) {
        self.a.step(step);
        self.b.step(step);
    }
    fn arm(&mut self, phase: Phase, sample: &ArmSample) {
        self.a.arm(phase, sample);
        self.b.arm(phase, sample);
    }
}

/// Keeps everything in memory (for verification and tests).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MemoryObserver {
    /// Every command.
    pub commands: Vec<crate::messages::CommandMessage>,
    /// Every sample.
    pub samples: Vec<crate::messages::SampleMessage>,
    /// Every step.
    pub steps: Vec<StepRecord>,
    /// Every reading of the arm.
    pub arm: Vec<crate::messages::ArmMessage>,
}

impl Observer for MemoryObserver {
    fn command(&mut self, phase: Phase, command: &GripperCommand, t_s: f64) {
        self.commands
            .push(crate::messages::CommandMessage::new(phase, command, t_s));
    }
    fn sample(&mut self, phase: Phase, state: &GripperState) {
        self.samples
            .push(crate::messages::SampleMessage::new(phase, state));
    }
    fn step(&mut self, step: &StepRecord) {
        self.steps.push(*step);
    }
    fn arm(&mut self, phase: Phase, sample: &ArmSample) {
        self.arm
            .push(crate::messages::ArmMessage::new(phase, sample));
    }
}
