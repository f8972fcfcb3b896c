//! `deligrasp grasp`: plan and execute one grasp. [`run`] prepares the job (config,
//! gripper model, plan: everything refused here is refused before anything moves),
//! starts its log ([`log`]), runs it on the simulator or the MAGPIE, and reports how it
//! ended ([`end`]).

mod end;
mod log;
pub mod perception_py;

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};

use super::llm_args::{AnswerArgs, LlmArgs};
use super::output::{self, StepPrinter};
use crate::config::Config;
use crate::gripper_model::GripperModel;
use crate::pipeline::{self, GraspRequest, Planned};
use crate::runlog::{RunContext, RunLog};
use crate::strategy::{Strategy, STRATEGIES};
use crate::Error;
use deligrasp_core::controller::{GraspReport, NoObserver, Observer};
use deligrasp_core::magpie::{Magpie, SafeAction};
use deligrasp_core::stop::{StopRequest, Stoppable};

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

    /// How to grasp: DeliGrasp, its Direct ablation, one of the paper's baselines, or
    /// DeliGrasp with our improvements turned on (over the config's `[controller]`).
    #[arg(long, default_value = "dg", value_parser = strategy_parser())]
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

    /// Directory of run logs: each run writes <DIR>/<UTC time>_<description>.mcap (with _2,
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

/// `--strategy`'s values and their help, from the strategy table.
pub(crate) fn strategy_parser() -> impl clap::builder::TypedValueParser<Value = Strategy> {
    use clap::builder::TypedValueParser;
    let values = STRATEGIES
        .iter()
        .map(|e| clap::builder::PossibleValue::new(e.name).help(e.help));
    clap::builder::PossibleValuesParser::new(values).try_map(|name| name.parse::<Strategy>())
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

/// A grasp ready to run: everything checked, nothing moved, nothing recorded yet.
struct Job {
    model: GripperModel,
    config: Config,
    config_file: Option<PathBuf>,
    request: GraspRequest,
    planned: Planned,
    /// The real gripper's serial port; `None` for the simulator.
    port: Option<String>,
}

impl Job {
    /// Reads the gripper model and config, perceives and plans; refuses before anything
    /// moves, also when a stop signal came while planning.
    fn prepare(
        args: &GraspArgs,
        config_path: Option<&Path>,
        stop: &StopRequest,
    ) -> Result<Self, Error> {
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
        for w in &planned.warnings {
            errln!("warning: {w}");
        }
        let port = hardware_port(args)?.map(str::to_string);
        if stop.is_requested() {
            return Err(Error::Log(format!(
                "{}: stopped before the grasp started; nothing moved",
                crate::interrupt::received().unwrap_or("a stop signal")
            )));
        }
        Ok(Self {
            model,
            config,
            config_file,
            request,
            planned,
            port,
        })
    }

    /// `sim` or `magpie:PORT`, as the log and the JSON document name the backend.
    fn backend(&self) -> String {
        self.port
            .as_ref()
            .map_or("sim".to_string(), |p| format!("magpie:{p}"))
    }

    fn simulated(&self) -> bool {
        self.port.is_none()
    }
}

/// How the grasp itself ended, before the log is finished.
struct GraspEnd {
    result: Result<GraspReport, Error>,
    /// The safe state a real gripper was left in (`None` in simulation, before the port
    /// opened, or when leaving it safe failed).
    left: Option<SafeAction>,
}

/// Plans, runs and prints one grasp; returns the exit code.
pub fn run(args: &GraspArgs, config_path: Option<&Path>) -> Result<u8, Error> {
    // Handle SIGINT, SIGTERM and SIGHUP from here on: a stop during planning is seen
    // before anything moves.
    let stop = crate::interrupt::stop_request();
    match Job::prepare(args, config_path, &stop) {
        Ok(job) => execute(args, &job, &stop),
        Err(e) => Ok(end::refused(args, &e)),
    }
}

/// Starts the log, runs the job and reports how it ended.
fn execute(args: &GraspArgs, job: &Job, stop: &StopRequest) -> Result<u8, Error> {
    let backend = job.backend();
    let ctx = RunContext {
        request: &job.request,
        config_file: job.config_file.as_deref(),
        gripper: &backend,
        seed: job.simulated().then_some(args.seed),
        gripper_start_s: 0.0,
        arm_lifts: job.simulated(),
    };
    let (run_log, log_started) = match log::start(args, stop, &job.planned, &job.config, &ctx) {
        Ok(started) => started,
        Err(e) => return Ok(end::log_refused(args, &e)),
    };
    if let (Some(log), Some(llm)) = (&run_log, &job.planned.llm) {
        log.recorder().attach_prompt(&llm.prompt);
        for reply in &llm.replies {
            log.recorder().attach_llm_response(reply);
        }
    }
    if !args.json {
        let shown = match &job.port {
            Some(_) => backend.clone(),
            None => format!("sim: {} [seed {}]", job.planned.sim_object.name, args.seed),
        };
        output::print_plan(
            &job.planned,
            &job.config,
            job.config_file.as_deref(),
            &shown,
        );
    }
    let grasped = grasp(args, job, stop, run_log.as_ref());
    let log_end = log::finish(run_log, &grasped.result, log_started);
    end::report(args, job, grasped, &log_end)
}

/// Runs the job's grasp with the step printer and the recorder watching.
fn grasp(args: &GraspArgs, job: &Job, stop: &StopRequest, run_log: Option<&RunLog>) -> GraspEnd {
    let mut printer = StepPrinter::default();
    let mut recording = run_log.map(|log| log::Recording::new(log, log::failure_policy(args)));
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
    let (planned, config) = (&job.planned, &job.config);
    match &job.port {
        None => {
            let sim = pipeline::sim_gripper(planned, config, args.seed);
            let mut sim = Stoppable::new(sim, stop.clone());
            GraspEnd {
                result: pipeline::run(planned, &mut sim, config, &mut tee),
                left: None,
            }
        }
        Some(port) => run_on_magpie(args, (port, &job.model), job, stop, run_log, &mut tee),
    }
}

/// Runs the plan on the MAGPIE at `port` (described by `model`), recording its bus
/// counters and faults, and leaves the gripper as the calibration's `on_fault` says
/// however the grasp ends: the process is about to exit and cannot watch over a
/// clamped object.
fn run_on_magpie(
    args: &GraspArgs,
    (port, model): (&str, &GripperModel),
    job: &Job,
    stop: &StopRequest,
    run_log: Option<&RunLog>,
    observer: &mut dyn Observer,
) -> GraspEnd {
    let (planned, config) = (&job.planned, &job.config);
    if let Some(refused) = pipeline::refused_on_hardware(planned) {
        // Nothing may move: do not even open the port.
        return GraspEnd {
            result: Ok(refused),
            left: None,
        };
    }
    let magpie = match Magpie::open(port, model.calibration.clone(), config.gripper) {
        Ok(magpie) => magpie,
        Err(e) => {
            return GraspEnd {
                result: Err(e.into()),
                left: None,
            }
        }
    };
    for warning in magpie.warnings() {
        errln!("warning: {warning}");
    }
    let mut gripper = Stoppable::new(magpie, stop.clone());
    let result = pipeline::run_and_leave_safe(planned, &mut gripper, config, observer);
    let magpie = gripper.into_inner();
    if let Some(log) = run_log {
        // One run per open port: everything since it opened, as printed below.
        let since = crate::runlog::BusMark::default();
        crate::runlog::record_bus(log.recorder(), &magpie, port, &since);
    }
    if !args.json {
        output::print_bus(&magpie.counters(), magpie.servo_faults());
    }
    let left_safe = !matches!(&result, Err(e) if e.left_unsafe());
    GraspEnd {
        result,
        left: left_safe.then_some(magpie.calibration().on_fault),
    }
}
