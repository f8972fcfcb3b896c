//! One grasp from its plan to its end, as `deligrasp grasp` and Python's
//! `deligrasp.grasp` both run it: what perception saw, the run log (started, given the
//! LLM exchange and the points, finished), the grasp on the simulator or a MAGPIE, and
//! the document that reports it.
//!
//! The caller plans first ([`crate::pipeline::plan`]), then [`start_log`] and [`run`]
//! (or [`execute`], both at once): the CLI prints the plan between the two.

use crate::arm::ArmTarget;
use deligrasp_core::arm::{Arm, Mounted};
use std::path::{Path, PathBuf};

use deligrasp_core::controller::{GraspReport, NoObserver, Observer, Phase, StepRecord};
use deligrasp_core::magpie::SafeAction;
use deligrasp_core::stop::{StopRequest, StopSource, Stoppable};
use deligrasp_core::{GripperCommand, GripperState};
use deligrasp_log::RecordingObserver;
use deligrasp_perception::{GraspOptions, GraspTarget, ObjectFiles};
use serde::Serialize;

use crate::config::Config;
use crate::gripper_model::GripperModel;
use crate::pipeline::{self, GraspRequest, Planned};
use crate::runlog::{BusMark, LogFailure, LogTarget, RunContext, RunLog};
use crate::Error;

/// The perception options of a grasp from points: approaching along `approach`, the
/// gripper opening at most `max_aperture_mm`; otherwise the defaults (strays dropped,
/// the width taken within the closing depth; no downsampling or statistical filter).
pub fn grasp_options(approach: [f64; 3], max_aperture_mm: f64) -> GraspOptions {
    GraspOptions {
        approach,
        max_aperture_mm,
        ..GraspOptions::default()
    }
}

/// A MAGPIE on a real serial port.
pub type SerialMagpie = deligrasp_core::magpie::Magpie<Box<dyn serialport::SerialPort>>;

/// What perception saw of the object: where to grasp, and the points it was found in
/// (x, y, z in metres, one point after another).
#[derive(Debug, Clone, PartialEq)]
pub struct Perceived {
    /// The grasp frame and width.
    pub target: GraspTarget,
    /// The object's points, flat.
    pub points: Vec<f64>,
}

impl Perceived {
    /// The grasp target of the object's `points` (flat x, y, z, metres), kept with them.
    ///
    /// # Errors
    /// The points cannot be grasped (too few, NaN, ...).
    pub fn from_points(points: Vec<f64>, options: &GraspOptions) -> Result<Self, Error> {
        Ok(Self {
            target: deligrasp_perception::grasp_from_xyz(&points, options)?,
            points,
        })
    }

    /// What perception sees in `files` (a point cloud, or a depth frame with its
    /// intrinsics and mask): the CLI's `--points`/`--depth` and Python's `points=PATH`/
    /// `depth=PATH` read them alike.
    ///
    /// # Errors
    /// A file cannot be read or used (the message names it), or its points cannot be
    /// grasped.
    pub fn from_files(files: &ObjectFiles, options: &GraspOptions) -> Result<Self, Error> {
        Self::from_points(files.read()?.as_flattened().to_vec(), options)
    }

    /// The simulated camera's view of catalog object `name`, with a depth camera's
    /// noise ([`CameraNoise::DEPTH_CAMERA`]): a simulated grasp without a width sees the
    /// object as a camera would. `None` for an object the catalog does not know.
    ///
    /// # Errors
    /// Perception failed on the rendered view.
    pub fn simulated_view(name: &str, options: &GraspOptions) -> Result<Option<Self>, Error> {
        let Some(object) = deligrasp_core::catalog::find(name) else {
            return Ok(None);
        };
        // Seen as a real depth camera would see it, so a simulated grasp plans from the
        // width the estimator gets under noise.
        let points = deligrasp_perception::simulated_camera_points(&object.name, object.width_mm)?;
        let target = deligrasp_perception::grasp_from_points(&points, options)?;
        Ok(Some(Self {
            target,
            points: points.as_flattened().to_vec(),
        }))
    }
}

/// Where the grasp runs.
pub enum Backend<'a> {
    /// The simulated MAGPIE holding the planned object; `seed` seeds its sensor noise.
    Sim {
        /// The simulator's seed.
        seed: u64,
    },
    /// The MAGPIE at `port`, opened for this grasp (unless the plan is refused first)
    /// and left as its calibration's `on_fault` says however the grasp ends: the
    /// process is about to exit and cannot watch over a clamped object.
    OpenMagpie {
        /// The serial port.
        port: &'a str,
        /// Its calibration.
        model: &'a GripperModel,
    },
    /// A MAGPIE the caller keeps open across grasps: left holding when the grasp ends
    /// well, as `on_fault` says when it does not.
    Magpie(&'a mut SerialMagpie),
    /// As [`Backend::Magpie`], carried by an arm the caller gives (Python's `arm=`): it
    /// lifts within `[arm]`, and is stopped with the gripper on a fault.
    MagpieOnArm(&'a mut SerialMagpie, &'a mut dyn Arm),
}

impl Backend<'_> {
    /// `sim` or `magpie:PORT`, as the log and the document name it.
    pub fn name(&self) -> String {
        match self {
            Self::Sim { .. } => "sim".to_string(),
            Self::OpenMagpie { port, .. } => format!("magpie:{port}"),
            Self::Magpie(m) => format!("magpie:{}", m.port()),
            Self::MagpieOnArm(m, arm) => format!("magpie:{} on {}", m.port(), arm.name()),
        }
    }

    /// The simulator's seed; `None` on hardware.
    pub fn seed(&self) -> Option<u64> {
        match self {
            Self::Sim { seed } => Some(*seed),
            _ => None,
        }
    }
}

/// One grasp to run, planned.
#[derive(Debug, Clone, Copy)]
pub struct GraspJob<'a> {
    /// The request as given.
    pub request: &'a GraspRequest,
    /// Its plan.
    pub planned: &'a Planned,
    /// The configuration it was planned with.
    pub config: &'a Config,
    /// The configuration file, if one was read.
    pub config_file: Option<&'a Path>,
    /// Where the run log goes.
    pub log: &'a LogTarget,
    /// What a log that cannot be written does to the grasp.
    pub log_failure: LogFailure,
    /// What perception saw, recorded in the log and reported.
    pub perceived: Option<&'a Perceived>,
    /// Stops the grasp: a signal, or a log that fails under [`LogFailure::Stop`].
    pub stop: &'a StopRequest,
    /// The arm that lifts the gripper (a real MAGPIE's only; the simulated one hangs
    /// from a simulated arm); `None` holds in place.
    pub arm: Option<ArmTarget>,
    /// Where the run's recorder also hands the plan, the outcome, `/log` and what
    /// perception saw, as it logs them (a live view; see [`deligrasp_log::Mirror`]).
    pub mirror: Option<&'a deligrasp_log::Mirror>,
}

/// How a run's log ended: its path, or why there is none.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LogEnd {
    /// The finished log.
    pub path: Option<PathBuf>,
    /// Why there is no log (the operating system's reason, when it was one).
    pub error: Option<String>,
}

/// A run log started for a job (or the reason there is none).
#[derive(Debug)]
pub struct StartedLog {
    log: Option<RunLog>,
    end: LogEnd,
}

impl StartedLog {
    /// Wall-clock time of the log's gripper time zero, ns since the Unix epoch (what its
    /// messages' log times count from); `None` without a log.
    pub fn start_unix_ns(&self) -> Option<u64> {
        self.log.as_ref().map(|l| l.recorder().start_unix_ns())
    }
}

/// How a grasp ended.
#[derive(Debug)]
pub struct GraspEnd {
    /// The report, or the error that ended the grasp.
    pub result: Result<GraspReport, Error>,
    /// The safe state a real gripper was left in (`None` in simulation, before a port
    /// opened, when it was left holding, or when leaving it safe failed).
    pub left: Option<SafeAction>,
    /// How the log ended.
    pub log: LogEnd,
    /// The MAGPIE a [`Backend::OpenMagpie`] opened, for its counters and faults.
    pub magpie: Option<SerialMagpie>,
}

/// The log's context for `job` on `backend`.
fn context<'a>(
    job: &GraspJob<'a>,
    backend: &'a str,
    seed: Option<u64>,
    arm: bool,
) -> RunContext<'a> {
    RunContext {
        request: job.request,
        config_file: job.config_file,
        gripper: backend,
        seed,
        gripper_start_s: 0.0,
        // `on_arm` counts the simulated gripper's simulated arm too.
        arm_lifts: arm,
        mirror: job.mirror,
    }
}

/// Starts the run log for `job` on `backend` and records what the grasp starts from:
/// the LLM's prompt and replies, the points perception saw and the grasp pose. Under
/// [`LogFailure::Continue`] a log that cannot be created is a warning (to `warn`) and
/// the run goes on without one.
///
/// # Errors
/// The log could not be created under [`LogFailure::Stop`]: the grasp must not start.
pub fn start_log(
    job: &GraspJob<'_>,
    backend: &Backend<'_>,
    warn: &dyn Fn(String),
) -> Result<StartedLog, Error> {
    let name = backend.name();
    let ctx = context(job, &name, backend.seed(), on_arm(job, backend));
    let watch = (job.log_failure == LogFailure::Stop).then_some(job.stop);
    let log = match RunLog::start(job.log, watch, job.planned, job.config, &ctx) {
        Ok(log) => log,
        Err(e) if job.log_failure == LogFailure::Continue => {
            warn(format!(
                "{e}; going on without a run log (<log_failure>=continue)"
            ));
            return Ok(StartedLog {
                log: None,
                end: LogEnd {
                    path: None,
                    error: Some(e.to_string()),
                },
            });
        }
        Err(e) => return Err(e),
    };
    if let Some(log) = &log {
        record_inputs(log, job);
    }
    Ok(StartedLog {
        log,
        end: LogEnd::default(),
    })
}

/// The LLM exchange and what perception saw, into the log.
fn record_inputs(log: &RunLog, job: &GraspJob<'_>) {
    if let Some(llm) = &job.planned.llm {
        log.recorder().attach_prompt(&llm.prompt);
        for reply in &llm.replies {
            log.recorder().attach_llm_response(reply);
        }
    }
    if let Some(perceived) = job.perceived {
        record_perception(log.recorder(), &perceived.points, &perceived.target);
    }
}

/// The points (downsampled to at most about 20,000) and the grasp pose, in the camera
/// frame, as Foxglove shows them.
fn record_perception(recorder: &deligrasp_log::Recorder, points: &[f64], target: &GraspTarget) {
    use deligrasp_log::messages::{FrameTransform, PointCloud, Quaternion, Time, Vector3};
    let n = points.len() / 3;
    let stride = n.div_ceil(20_000).max(1);
    let pts: Vec<[f32; 3]> = points
        .chunks_exact(3)
        .step_by(stride)
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    let now = Time::from_unix_ns(deligrasp_log::recorder::unix_now_ns());
    recorder.point_cloud(&PointCloud::from_xyz(now, "camera", &pts));
    let [x, y, z, w] = target.orientation;
    recorder.grasp_pose(&FrameTransform {
        timestamp: now,
        parent_frame_id: "camera".into(),
        child_frame_id: deligrasp_log::messages::GRASP_FRAME.into(),
        translation: Vector3 {
            x: target.position[0],
            y: target.position[1],
            z: target.position[2],
        },
        rotation: Quaternion { x, y, z, w },
    });
}

/// Runs the planned grasp on `backend`, the gripper watching `source` (which must watch
/// the job's stop request too: a clone of it will do), `observer` and the log's recorder
/// both seeing every command, sample and step; then finishes the log. Warnings (a log
/// that fails under [`LogFailure::Continue`], messages the writer dropped, a MAGPIE's
/// start-up notes) go to `warn` as they happen.
pub fn run<S: StopSource>(
    job: &GraspJob<'_>,
    started: StartedLog,
    backend: Backend<'_>,
    source: S,
    observer: &mut dyn Observer,
    warn: &dyn Fn(String),
) -> GraspEnd {
    let StartedLog { log, end } = started;
    let (result, left, magpie) = {
        let mut recording = log
            .as_ref()
            .map(|l| Recording::new(l, job.log_failure, warn));
        let mut no_log = NoObserver;
        let mut tee = deligrasp_log::Tee::new(
            observer,
            match recording.as_mut() {
                Some(r) => r as &mut dyn Observer,
                None => &mut no_log,
            },
        );
        grasp_on(job, backend, source, &mut tee, log.as_ref(), warn)
    };
    let log = finish_log(log, &result, end, warn);
    GraspEnd {
        result,
        left,
        log,
        magpie,
    }
}

/// [`start_log`], then [`run`].
///
/// # Errors
/// As [`start_log`]: the log could not be created under [`LogFailure::Stop`], and
/// nothing moved.
pub fn execute<S: StopSource>(
    job: &GraspJob<'_>,
    backend: Backend<'_>,
    source: S,
    observer: &mut dyn Observer,
    warn: &dyn Fn(String),
) -> Result<GraspEnd, Error> {
    let started = start_log(job, &backend, warn)?;
    Ok(run(job, started, backend, source, observer, warn))
}

type Grasped = (
    Result<GraspReport, Error>,
    Option<SafeAction>,
    Option<SerialMagpie>,
);

/// The grasp itself on `backend`.
fn grasp_on<S: StopSource>(
    job: &GraspJob<'_>,
    backend: Backend<'_>,
    source: S,
    observer: &mut dyn Observer,
    log: Option<&RunLog>,
    warn: &dyn Fn(String),
) -> Grasped {
    let (planned, config) = (job.planned, job.config);
    let hardware = !matches!(backend, Backend::Sim { .. });
    if let Some(refused) = pipeline::refused_on_hardware(planned).filter(|_| hardware) {
        // Nothing may move: do not even open the port.
        return (Ok(refused), None, None);
    }
    if matches!(job.arm, Some(ArmTarget::Ur(_))) && !hardware {
        let hint = "the simulated gripper hangs from a simulated arm (sim, its default); \
                    a UR arm lifts the real one (<port>)";
        let refused = Error::Invalid {
            field: "<arm>",
            hint: hint.into(),
        };
        return (Err(refused), None, None);
    }
    // The arm first: a lift past its limits, or an arm out of reach, leaves the gripper
    // untouched.
    if on_arm(job, &backend) {
        if let Err(e) = config.arm.check_lift(&config.controller.lift) {
            return (Err(e.into()), None, None);
        }
    }
    let mut connected = match job
        .arm
        .filter(|_| hardware)
        .map(|target| crate::arm::connect(target, &config.arm))
        .transpose()
    {
        Ok(arm) => arm,
        Err(e) => return (Err(e.into()), None, None),
    };
    let arm = connected.as_mut().map(|a| &mut **a as &mut dyn Arm);
    match backend {
        Backend::Sim { seed } => {
            // On the simulated arm: lifted, held and set down as on a real one.
            let mut sim = pipeline::sim_gripper(planned, config, seed);
            let arm = sim.mount();
            let mut sim = Stoppable::new(Mounted::new(sim, arm), source);
            (
                pipeline::run(planned, &mut sim, config, observer),
                None,
                None,
            )
        }
        Backend::OpenMagpie { port, model } => {
            let opened = SerialMagpie::open(port, model.calibration.clone(), config.gripper);
            let mut magpie = match opened {
                Ok(magpie) => magpie,
                Err(e) => return (Err(e.into()), None, None),
            };
            magpie.warnings().iter().for_each(|w| warn(w.clone()));
            let (result, left) = on_magpie(job, &mut magpie, arm, true, source, observer, log);
            (result, left, Some(magpie))
        }
        Backend::MagpieOnArm(magpie, given) => {
            let (result, left) = on_magpie(job, magpie, Some(given), false, source, observer, log);
            (result, left, None)
        }
        Backend::Magpie(magpie) => {
            let (result, left) = on_magpie(job, magpie, arm, false, source, observer, log);
            (result, left, None)
        }
    }
}

/// The grasp on a MAGPIE: its bus counters and servo faults go into the log, and it is
/// left as `on_fault` says on a fault (and, with `leave_safe`, however it ends).
fn on_magpie<S: StopSource>(
    job: &GraspJob<'_>,
    magpie: &mut SerialMagpie,
    arm: Option<&mut dyn Arm>,
    leave_safe: bool,
    source: S,
    observer: &mut dyn Observer,
    log: Option<&RunLog>,
) -> (Result<GraspReport, Error>, Option<SafeAction>) {
    // A MAGPIE kept open serves many grasps: the log of each holds only its own traffic.
    // One opened for this grasp counts from its opening, as the CLI prints it.
    let since = if leave_safe {
        BusMark::default()
    } else {
        BusMark::of(magpie)
    };
    let result = match arm {
        None => run_on(
            job,
            Stoppable::new(&mut *magpie, source),
            leave_safe,
            observer,
        ),
        Some(arm) => {
            let mounted = Mounted::new(&mut *magpie, arm);
            run_on(job, Stoppable::new(mounted, source), leave_safe, observer)
        }
    };
    if let Some(log) = log {
        crate::runlog::record_bus(log.recorder(), magpie, magpie.port(), &since);
    }
    let made_safe = leave_safe || result.is_err();
    let left = match &result {
        Err(e) if e.left_unsafe() => None,
        _ => made_safe.then_some(magpie.calibration().on_fault),
    };
    (result, left)
}

/// The grasp on `gripper`, left safe afterwards with `leave_safe` (on a fault always).
fn run_on<G: deligrasp_core::Gripper>(
    job: &GraspJob<'_>,
    mut gripper: G,
    leave_safe: bool,
    observer: &mut dyn Observer,
) -> Result<GraspReport, Error> {
    let (planned, config) = (job.planned, job.config);
    if leave_safe {
        pipeline::run_and_leave_safe(planned, &mut gripper, config, observer)
    } else {
        pipeline::run(planned, &mut gripper, config, observer)
    }
}

/// Whether the gripper is carried by an arm: one the job names, one the caller gave, or
/// the simulated gripper's simulated one.
fn on_arm(job: &GraspJob<'_>, backend: &Backend<'_>) -> bool {
    job.arm.is_some() || matches!(backend, Backend::MagpieOnArm(..) | Backend::Sim { .. })
}

/// Finishes the log, if there is one, and says how it ended.
fn finish_log(
    log: Option<RunLog>,
    result: &Result<GraspReport, Error>,
    started: LogEnd,
    warn: &dyn Fn(String),
) -> LogEnd {
    let Some(log) = log else {
        return started;
    };
    match log.finish(result) {
        Ok(finished) => {
            if finished.dropped_messages > 0 {
                warn(format!(
                    "{}: {} log messages were dropped (the writer fell behind)",
                    finished.path.display(),
                    finished.dropped_messages
                ));
            }
            LogEnd {
                path: Some(finished.path),
                error: None,
            }
        }
        Err(e) => LogEnd {
            path: None,
            error: Some(e.to_string()),
        },
    }
}

/// The recording observer. Under [`LogFailure::Continue`] it warns once, as soon as the
/// log fails, that the grasp goes on unrecorded (under `stop` the grasp itself stops).
struct Recording<'a, 'w> {
    log: &'a RunLog,
    recording: RecordingObserver<'a>,
    /// Where the warning goes; `None` once given (or under `stop`).
    warn: Option<&'w dyn Fn(String)>,
}

impl<'a, 'w> Recording<'a, 'w> {
    fn new(log: &'a RunLog, policy: LogFailure, warn: &'w dyn Fn(String)) -> Self {
        Self {
            log,
            recording: log.observer(),
            warn: (policy == LogFailure::Continue).then_some(warn),
        }
    }

    fn watch(&mut self) {
        let Some(why) = self.log.failure() else {
            return;
        };
        if let Some(warn) = self.warn.take() {
            warn(format!(
                "the run log failed: {why}; the grasp goes on unrecorded \
                 (<log_failure>=continue)"
            ));
        }
    }
}

impl Observer for Recording<'_, '_> {
    fn command(&mut self, phase: Phase, command: &GripperCommand, t_s: f64) {
        self.watch();
        self.recording.command(phase, command, t_s);
    }
    fn sample(&mut self, phase: Phase, state: &GripperState) {
        self.watch();
        self.recording.sample(phase, state);
    }
    fn step(&mut self, step: &StepRecord) {
        self.watch();
        self.recording.step(step);
    }
    fn arm(&mut self, phase: Phase, sample: &deligrasp_core::arm::ArmSample) {
        self.watch();
        self.recording.arm(phase, sample);
    }
}

/// What a grasp that ran reports: `deligrasp grasp --json` prints it and Python's
/// `deligrasp.grasp` returns it, the same fields from the same values.
#[derive(Debug, Serialize)]
pub struct GraspDocument<'a> {
    /// The object description.
    pub description: &'a str,
    /// The grasp verb.
    pub verb: &'a str,
    /// `sim` or `magpie:PORT`.
    pub gripper: String,
    /// The simulator's seed (`None` on hardware, where there is none to seed).
    pub seed: Option<u64>,
    /// The plan that ran.
    pub plan: &'a Planned,
    /// The controller's report.
    pub report: &'a GraspReport,
    /// Whether the object was held (or a check completed).
    pub held: bool,
    /// How it ended: `held`, `checked`, `slipped`, `damaged`, `infeasible`, `aborted`.
    pub outcome: &'static str,
    /// The run log written, if one was.
    pub log_path: Option<String>,
    /// Why no log was written, if none was.
    pub log_error: Option<String>,
    /// The safe state a real gripper was left in.
    pub safe_state: Option<SafeAction>,
    /// What perception saw.
    pub target: Option<&'a GraspTarget>,
}

impl<'a> GraspDocument<'a> {
    /// The document of `job` on the backend named `gripper` (seeded `seed`), which
    /// ended with `report`.
    pub fn new(
        job: &GraspJob<'a>,
        (gripper, seed): (String, Option<u64>),
        report: &'a GraspReport,
        left: Option<SafeAction>,
        log: &LogEnd,
    ) -> Self {
        Self {
            description: &job.planned.description,
            verb: &job.planned.verb,
            gripper,
            seed,
            plan: job.planned,
            report,
            held: report.outcome.is_success(),
            outcome: report.outcome.name(),
            log_path: log.path.as_ref().map(|p| p.display().to_string()),
            log_error: log.error.clone(),
            safe_state: left,
            target: job.perceived.map(|p| &p.target),
        }
    }

    /// As JSON, non-finite numbers spelled as the logs spell them (`"Infinity"`).
    ///
    /// # Errors
    /// A value serde cannot write.
    pub fn to_json(&self) -> Result<serde_json::Value, serde_json::Error> {
        deligrasp_log::json::to_value(self)
    }
}
