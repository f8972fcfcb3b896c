//! `deligrasp grasp`: plan and execute one grasp.

use std::path::Path;

use clap::{Args, ValueEnum};

use super::llm_args::{AnswerArgs, LlmArgs};
use super::output::{self, StepPrinter};
use crate::config::Config;
use crate::gripper_model::GripperModel;
use crate::pipeline::{self, GraspRequest};
use crate::runlog::{LogFailure, LogTarget, RunContext, RunLog};
use crate::strategy::Strategy;
use crate::Error;
use deligrasp_core::controller::{GraspReport, NoObserver, Observer, Phase, StepRecord};
use deligrasp_core::magpie::{Magpie, SafeAction};
use deligrasp_core::stop::{StopRequest, Stoppable};
use deligrasp_core::{Gripper, GripperCommand, GripperError, GripperState};

#[path = "perception_py.rs"]
pub mod perception_py;

/// Which gripper executes the grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GripperKind {
    /// The simulated MAGPIE gripper (1 kHz physics, bus-timed clock).
    Sim,
    /// The real MAGPIE (two AX-12A servos) on --port, or anything that speaks like one
    /// (`deligrasp sim-bus`).
    Magpie,
}

/// Arguments of `deligrasp grasp`.
#[derive(Debug, Args)]
#[command(after_help = "\
Estimates come from the built-in catalog (the DeliGrasp paper's GPT-4 estimates for its
twelve objects; see `deligrasp objects`), overridden field by field by --mass-g, --mu,
--k and --dx-mm. For an object the catalog does not know, give all of --mass-g, --mu,
--k and --width-mm, or let an LLM estimate them: --llm-base-url URL --model M (or
[planner] base_url and model in deligrasp.toml) asks any OpenAI-compatible server
(llama.cpp, Ollama, vLLM, OpenAI; the API key, if it needs one, in OPENAI_API_KEY or the
variable --api-key-env names). Its answer is range-checked and cached; nothing it writes
is executed.

Examples:
  deligrasp grasp raspberry
  deligrasp grasp \"paper cup filled with water\" --json
  deligrasp grasp \"ceramic mug\" --mass-g 350 --mu 0.5 --k 5000 --width-mm 80
  deligrasp grasp avocado --verb \"check ripeness\"
  deligrasp grasp mug --width-mm 80 --llm-base-url http://127.0.0.1:8080/v1 --model smollm2
  deligrasp grasp raspberry --strategy in_place_2n")]
pub struct GraspArgs {
    /// The object, in words: "raspberry", "paper cup filled with water".
    pub description: String,

    /// What to do: "pick" lifts and holds; "check ..." or "inspect ..." closes to the
    /// force and opens again.
    #[arg(long, default_value = "pick")]
    pub verb: String,

    /// Perceived object width, mm [default: the catalog's width].
    #[arg(long, value_name = "W", allow_hyphen_values = true)]
    pub width_mm: Option<f64>,

    /// Which gripper runs the grasp [default: magpie with --port, else sim].
    #[arg(long, value_enum)]
    pub gripper: Option<GripperKind>,

    /// Serial port of the MAGPIE's USB adapter (/dev/ttyUSB0, /dev/ttyACM0, or a
    /// `deligrasp sim-bus` pty). Implies --gripper magpie.
    #[arg(long, value_name = "PATH")]
    pub port: Option<String>,

    /// Serial speed, baud [default: the calibration's, 1000000].
    #[arg(long, value_name = "B", allow_hyphen_values = true)]
    pub baud: Option<u32>,

    /// MAGPIE calibration file (TOML): motor IDs, linkage, force curve, the hardware's
    /// [limits] (which the config may narrow), safe state; checked before anything runs.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<std::path::PathBuf>,

    /// Which catalog object to simulate [default: the described one].
    #[arg(long, value_name = "NAME")]
    pub object: Option<String>,

    /// Estimated mass, g.
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub mass_g: Option<f64>,

    /// Estimated friction coefficient between fingers and object, in [0.01, 2].
    #[arg(
        long = "friction-coefficient",
        visible_alias = "mu",
        value_name = "MU",
        allow_hyphen_values = true
    )]
    pub mu: Option<f64>,

    /// Estimated spring constant of the object, N/m.
    #[arg(
        long = "k-n-per-m",
        visible_alias = "k",
        value_name = "K",
        allow_hyphen_values = true
    )]
    pub k: Option<f64>,

    /// Closing step (and slip closure), mm [default: the reference's, else 2].
    #[arg(long, value_name = "DX", allow_hyphen_values = true)]
    pub dx_mm: Option<f64>,

    /// Strategy: dg, dg_direct, in_place_10n, in_place_2n, in_motion_1_5n,
    /// in_motion_0_5n, visual, force_limited.
    #[arg(long, default_value = "dg", value_parser = parse_strategy)]
    pub strategy: Strategy,

    /// Seed of the simulator's sensor noise (same seed, same run).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    pub seed: u64,

    /// Pace the simulation at wall-clock speed [default: the config's `[sim] realtime`,
    /// off]
    #[arg(long)]
    pub realtime: bool,

    /// How long to hold the object after lifting, s [default: config controller.hold_s].
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub hold_s: Option<f64>,

    /// Print one JSON object (plan and report) instead of text.
    #[arg(long)]
    pub json: bool,

    /// Directory of run logs: each run writes <DIR>/<UTC time>_<object>.mcap (with _2,
    /// _3, ... when runs start in the same millisecond; never over an existing file).
    #[arg(long, value_name = "DIR", default_value = crate::runlog::DEFAULT_LOG_DIR)]
    pub log_dir: std::path::PathBuf,

    /// Write the run log to FILE instead (MCAP). FILE must not exist yet; a FIFO or a
    /// device is written to as a stream.
    #[arg(long, value_name = "FILE", conflicts_with = "no_log")]
    pub log: Option<std::path::PathBuf>,

    /// Do not write a run log.
    #[arg(long)]
    pub no_log: bool,

    /// When the run log cannot be written (a full disk): `stop` the grasp at once and
    /// leave the gripper safe (exit 1), or `continue` without a log, with a warning.
    #[arg(
        long,
        value_name = "WHAT",
        default_value = "stop",
        value_parser = clap::builder::PossibleValuesParser::new(crate::runlog::LogFailure::NAMES)
    )]
    pub log_failure: String,

    /// Measure the object's width with a Python perception function called through the
    /// embedded interpreter: python:MODULE:FUNCTION, called as FUNCTION(description,
    /// depth, intrinsics) on a synthetic depth image of the simulated object (there is
    /// no camera driver yet, so also with --port), returning (N, 3) points in metres or
    /// a mask. Needs a build with `--features embed-python`.
    #[arg(long, value_name = "python:MODULE:FUNCTION")]
    pub perception: Option<String>,

    // Last: the heading they open holds every flag after them.
    #[command(flatten)]
    pub llm: LlmArgs,

    #[command(flatten)]
    pub answer: AnswerArgs,
}

/// The gripper whose limits the run keeps to: the calibration's (read and checked
/// here, before anything is planned or opened) on a real gripper, the MAGPIE's when
/// simulating (a `--calibration` given is still checked).
fn gripper_model(args: &GraspArgs) -> Result<GripperModel, Error> {
    let model = GripperModel::load(args.calibration.as_deref())?.with_baud(args.baud)?;
    Ok(match hardware_port(args)? {
        Some(_) => model,
        None => GripperModel::magpie(),
    })
}

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    s.parse()
}

/// The width the `--perception` function measures, if one is given.
fn perceive_width(args: &GraspArgs, config: &Config) -> Result<Option<f64>, Error> {
    let Some(spec) = &args.perception else {
        return Ok(None);
    };
    let seen = deligrasp_core::catalog::find(args.object.as_deref().unwrap_or(&args.description));
    let options = deligrasp_perception::GraspOptions {
        max_aperture_mm: config.gripper.max_aperture_mm,
        ..Default::default()
    };
    let sim_width_mm = seen.map_or(args.width_mm.unwrap_or(50.0), |o| o.width_mm);
    let target = perception_py::perceive(spec, &args.description, sim_width_mm, &options)?;
    errln!(
        "perceive {spec}: {} points, width {:.1} mm{}",
        target.point_count,
        target.width_mm,
        if target.feasible {
            ""
        } else {
            " (wider than the gripper opens)"
        }
    );
    Ok(Some(target.width_mm))
}

/// The serial port of a real gripper, or `None` for the simulator.
fn hardware_port(args: &GraspArgs) -> Result<Option<&str>, Error> {
    match (args.gripper, &args.port) {
        (Some(GripperKind::Sim), Some(_)) => Err(Error::Invalid {
            field: "--gripper",
            hint: "--port drives real hardware; drop --gripper sim or --port".into(),
        }),
        (Some(GripperKind::Magpie), None) => Err(Error::Missing {
            field: "--port",
            hint: "--gripper magpie needs the serial port, e.g. --port /dev/ttyUSB0".into(),
        }),
        (_, Some(port)) => Ok(Some(port.as_str())),
        (_, None) => Ok(None),
    }
}

/// Where the run log goes.
fn log_target(args: &GraspArgs) -> LogTarget {
    match (&args.log, args.no_log) {
        (_, true) => LogTarget::Off,
        (Some(file), false) => LogTarget::File(file.clone()),
        (None, false) => LogTarget::Dir(args.log_dir.clone()),
    }
}

/// What to do when the log cannot be written.
fn log_failure(args: &GraspArgs) -> LogFailure {
    LogFailure::from_name(&args.log_failure).unwrap_or_default()
}

/// How the run's log ended: its path, or why there is none.
#[derive(Debug, Default)]
struct LogEnd {
    path: Option<std::path::PathBuf>,
    error: Option<String>,
}

impl LogEnd {
    fn json_fields(&self) -> serde_json::Map<String, serde_json::Value> {
        let mut extra = serde_json::Map::new();
        let path = self.path.as_ref().map(|p| p.display().to_string());
        extra.insert("log_path".into(), path.into());
        extra.insert("log_error".into(), self.error.clone().into());
        extra
    }

    /// The log's line: its path on stdout, or, when it failed, why on stderr.
    fn print(&self, to_stdout: bool) {
        match (&self.path, &self.error) {
            (Some(path), _) if to_stdout => outln!("log     {}", path.display()),
            (Some(path), _) => errln!("log     {}", path.display()),
            (None, Some(error)) => errln!("log     not written: {error}"),
            (None, None) => {}
        }
    }
}

/// Starts the run log; with `--log-failure continue`, a log that cannot be created is a
/// warning and the run goes on without one.
fn start_log(
    args: &GraspArgs,
    stop: &StopRequest,
    planned: &pipeline::Planned,
    config: &Config,
    ctx: &RunContext<'_>,
) -> Result<(Option<RunLog>, LogEnd), Error> {
    let on_failure = log_failure(args);
    let watch = (on_failure == LogFailure::Stop).then_some(stop);
    match RunLog::start(&log_target(args), watch, planned, config, ctx) {
        Ok(log) => Ok((log, LogEnd::default())),
        Err(e) if on_failure == LogFailure::Continue => {
            errln!("warning: {e}; going on without a run log (--log-failure continue)");
            let end = LogEnd {
                path: None,
                error: Some(e.to_string()),
            };
            Ok((None, end))
        }
        Err(e) => Err(e),
    }
}

/// Finishes the run log, if there is one, and says how it ended.
fn finish_log(
    run_log: Option<RunLog>,
    result: &Result<GraspReport, Error>,
    started: LogEnd,
) -> LogEnd {
    let Some(log) = run_log else {
        return started;
    };
    match log.finish(result) {
        Ok(finished) => {
            if finished.dropped_messages > 0 {
                errln!(
                    "warning: {}: {} log messages were dropped (the writer fell behind)",
                    finished.path.display(),
                    finished.dropped_messages
                );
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

/// The recording observer, which with `--log-failure continue` warns once, as soon as
/// the log fails, that the grasp goes on unrecorded.
struct WatchedRecording<'a> {
    log: &'a RunLog,
    recording: deligrasp_log::RecordingObserver<'a>,
    warned: bool,
}

impl WatchedRecording<'_> {
    fn watch(&mut self) {
        if self.warned {
            return;
        }
        if let Some(why) = self.log.failure() {
            self.warned = true;
            errln!(
                "warning: the run log failed: {why}; the grasp goes on unrecorded \
                 (--log-failure continue)"
            );
        }
    }
}

impl Observer for WatchedRecording<'_> {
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
}

/// Runs the plan on the MAGPIE at `port` (described by `model`), recording its bus
/// counters and faults, and
/// leaves the gripper as the calibration's `on_fault` says however the grasp ends: the
/// process is about to exit and cannot watch over a clamped object.
fn run_on_magpie(
    args: &GraspArgs,
    (port, model): (&str, &GripperModel),
    planned: &pipeline::Planned,
    config: &Config,
    stop: &StopRequest,
    run_log: Option<&RunLog>,
    observer: &mut dyn Observer,
) -> Result<(GraspReport, Option<SafeAction>), Error> {
    if let Some(refused) = pipeline::refused_on_hardware(planned) {
        // Nothing may move: do not even open the port.
        return Ok((refused, None));
    }
    let magpie = Magpie::open(port, model.calibration.clone(), config.gripper)?;
    for warning in magpie.warnings() {
        errln!("warning: {warning}");
    }
    let mut gripper = Stoppable::new(magpie, stop.clone());
    // On an error the pipeline has already made the gripper safe.
    let report = pipeline::run(planned, &mut gripper, config, observer).and_then(|report| {
        gripper.make_safe().map_err(|e| Error::Unsafe {
            cause: Box::new(Error::Log(format!(
                "the grasp ended ({}), then leaving the gripper safe failed",
                report.outcome.name()
            ))),
            safe_state: e,
        })?;
        Ok(report)
    });
    let magpie = gripper.into_inner();
    if let Some(log) = run_log {
        // One run per open port: everything since it opened, as printed below.
        let since = crate::runlog::BusMark::default();
        crate::runlog::record_bus(log.recorder(), &magpie, port, &since);
    }
    if !args.json {
        output::print_bus(&magpie.counters(), magpie.servo_faults());
    }
    report.map(|r| (r, Some(magpie.calibration().on_fault)))
}

/// What the gripper was left doing, in words.
fn safe_state_words(action: SafeAction) -> &'static str {
    match action {
        SafeAction::Release => "released at the minimum force (on_fault = \"release\")",
        SafeAction::Hold => "left holding at the grasp's force (on_fault = \"hold\")",
        SafeAction::TorqueOff => "torque off on both servos (on_fault = \"torque_off\")",
    }
}

/// The run's error in words: an interruption names the signal.
fn error_words(e: &Error) -> String {
    match (e, crate::interrupt::received()) {
        (Error::Gripper(GripperError::Interrupted), Some(signal)) => {
            format!("interrupted by {signal}; the gripper was left safe")
        }
        (Error::Gripper(GripperError::Stopped(why)), _) => {
            format!("{why}; the grasp was stopped and the gripper left safe")
        }
        _ => e.to_string(),
    }
}

/// Plans, runs and prints one grasp; returns the exit code.
pub fn run(args: &GraspArgs, config_path: Option<&Path>) -> Result<u8, Error> {
    // Handle SIGINT, SIGTERM and SIGHUP from here on: a stop during planning is seen
    // before anything moves.
    let stop = crate::interrupt::stop_request();
    let model = gripper_model(args)?;
    let (mut config, config_file) = Config::discover_for(config_path, &model)?;
    args.llm.apply(&mut config.planner)?;
    args.answer.apply(&mut config.planner)?;
    if let Some(hold_s) = args.hold_s {
        config.controller.hold_s = hold_s;
    }
    // The flag turns real time on; without it the config file's `[sim] realtime` holds.
    config.sim.realtime |= args.realtime;
    let perceived_width_mm = perceive_width(args, &config)?;
    let request = GraspRequest {
        description: args.description.clone(),
        verb: args.verb.clone(),
        width_mm: args.width_mm.or(perceived_width_mm),
        object: args.object.clone(),
        mass_g: args.mass_g,
        friction_coefficient: args.mu,
        k_n_per_m: args.k,
        dx_mm: args.dx_mm,
        strategy: args.strategy,
    };
    let planned = pipeline::plan(&request, &config)?;
    let gripper = hardware_port(args)?;
    if stop.is_requested() {
        return Err(Error::Log(format!(
            "{}: stopped before the grasp started; nothing moved",
            crate::interrupt::received().unwrap_or("a stop signal")
        )));
    }
    let backend = gripper.map_or("sim".to_string(), |p| format!("magpie:{p}"));
    let ctx = RunContext {
        request: &request,
        config_file: config_file.as_deref(),
        gripper: &backend,
        seed: gripper.is_none().then_some(args.seed),
        gripper_start_s: 0.0,
        arm_lifts: gripper.is_none(),
    };
    let (run_log, log_started) = match start_log(args, &stop, &planned, &config, &ctx) {
        Ok(started) => started,
        Err(e) => {
            // A run that cannot be recorded does not start (--log-failure stop).
            let end = LogEnd {
                path: None,
                error: Some(e.to_string()),
            };
            let message = format!("{e}; the grasp was not started, nothing moved");
            return Ok(super::fail(args.json, &message, end.json_fields()));
        }
    };
    if let (Some(log), Some(llm)) = (&run_log, &planned.llm) {
        log.recorder().attach_prompt(&llm.prompt);
        for reply in &llm.replies {
            log.recorder().attach_llm_response(reply);
        }
    }
    let mut printer = StepPrinter::default();
    let mut recording = run_log.as_ref().map(|log| WatchedRecording {
        log,
        recording: log.observer(),
        warned: false,
    });
    let (mut no_print, mut no_log) = (NoObserver, NoObserver);
    let mut tee = deligrasp_log::Tee::new(
        if args.json {
            &mut no_print
        } else {
            &mut printer
        },
        match recording.as_mut() {
            Some(r) => r,
            None => &mut no_log,
        },
    );
    if !args.json {
        let shown = match gripper {
            Some(_) => backend.clone(),
            None => format!("sim: {} [seed {}]", planned.sim_object.name, args.seed),
        };
        output::print_plan(&planned, &config, config_file.as_deref(), &shown);
    }
    let result = match gripper {
        None => {
            let sim = pipeline::sim_gripper(&planned, &config, args.seed);
            let mut sim = Stoppable::new(sim, stop.clone());
            pipeline::run(&planned, &mut sim, &config, &mut tee).map(|r| (r, None))
        }
        Some(port) => run_on_magpie(
            args,
            (port, &model),
            &planned,
            &config,
            &stop,
            run_log.as_ref(),
            &mut tee,
        ),
    };
    let (result, left) = match result {
        Ok((report, left)) => (Ok(report), left),
        Err(e) => (Err(e), None),
    };
    let log_end = finish_log(run_log, &result, log_started);
    let end = RunEnd {
        simulated: gripper.is_none(),
        left,
        log: log_end,
    };
    report(args, &planned, &backend, result, &end)
}

/// How a run ended, beside its report: where the log is and what the gripper was left
/// doing.
struct RunEnd {
    simulated: bool,
    /// The safe state a real gripper was left in after a grasp that ended normally.
    left: Option<SafeAction>,
    log: LogEnd,
}

/// Prints how the run ended and returns the exit code: 0 held, 2 failed or refused, 1
/// an error, or a log that failed under `--log-failure stop`.
fn report(
    args: &GraspArgs,
    planned: &pipeline::Planned,
    backend: &str,
    result: Result<GraspReport, Error>,
    end: &RunEnd,
) -> Result<u8, Error> {
    let log_end = &end.log;
    let report = match result {
        Ok(report) => report,
        Err(e) => {
            // After a fault the log is what a script needs: its path is in the document.
            let code = super::fail(args.json, &error_words(&e), log_end.json_fields());
            log_end.print(false);
            return Ok(code);
        }
    };
    if args.json {
        let doc = json_doc! {
            "description": planned.description,
            "verb": planned.verb,
            "gripper": backend,
            // As the log: a seed only where there is a simulator to seed.
            "seed": end.simulated.then_some(args.seed),
            "plan": planned,
            "report": report,
            "held": report.outcome.is_success(),
            "log_path": log_end.path.as_ref().map(|p| p.display().to_string()),
            "log_error": log_end.error,
            // A real gripper's state as the process leaves it (null in simulation).
            "safe_state": end.left,
        };
        super::print_json(&doc)?;
    } else {
        output::print_report(&report);
        if let Some(action) = end.left {
            outln!("gripper {}", safe_state_words(action));
        }
        log_end.print(true);
    }
    let log_failed = log_end.error.is_some() && log_failure(args) == LogFailure::Stop;
    Ok(if log_failed {
        super::EXIT_ERROR
    } else if report.outcome.is_success() {
        super::EXIT_OK
    } else {
        super::EXIT_GRASP_FAILED
    })
}
