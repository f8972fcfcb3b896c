//! `deligrasp grasp`: plan and execute one grasp. [`run`] prepares the job (config,
//! gripper model, plan: everything refused here is refused before anything moves),
//! starts its log ([`log`]), runs it on the simulator or the MAGPIE, and reports how it
//! ended ([`end`]).

mod end;
mod log;
pub mod perception_py;

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};

use super::live::LiveArgs;
use super::output::{self, StepPrinter};
use crate::config::Config;
use crate::gripper_model::GripperModel;
use crate::job::{self, Backend, GraspJob, Perceived};
use crate::pipeline::{self, GraspRequest, Planned};
use crate::runlog::LogTarget;
use crate::strategy::{Strategy, STRATEGIES};
use crate::Error;
use deligrasp_core::controller::{NoObserver, Observer};
use deligrasp_core::params::EstimateOverrides;
use deligrasp_core::stop::StopRequest;
use deligrasp_log::live::LiveServer;
use deligrasp_perception::ObjectFiles;
use deligrasp_runtime::llm_settings::{AnswerSettings, LlmSettings};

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

    /// The arm that lifts the MAGPIE: ur:HOST, a Universal Robots arm (RTDE on 30004, the
    /// lift program sent to 30002; `deligrasp sim-arm` serves both), or sim, a simulated
    /// arm that moves nothing (the whole pick on the bench). It lifts by
    /// [controller.lift], holds, sets the object down and opens, within the [arm] limits;
    /// a protective stop or a lost connection ends the grasp as a fault. Without it the
    /// MAGPIE holds in place; the simulated gripper always hangs from a simulated arm.
    #[arg(long, value_name = "ur:HOST|sim")]
    pub arm: Option<deligrasp_runtime::arm::ArmTarget>,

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

    #[command(flatten)]
    pub live: LiveArgs,

    /// Perceive the object from a point cloud file: x, y, z in metres in the camera
    /// frame (z along the approach), by extension: .ply (ASCII or binary, either byte
    /// order; the vertex x, y, z as float or double, other properties skipped), .pcd
    /// (DATA ascii or binary; x, y, z of TYPE F) or .npy (an (N, 3) float32 or float64
    /// array, C order). Its width across the closing axis plans the grasp (unless
    /// --width-mm), and the points and the grasp pose go into the run log.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["depth", "perception"])]
    pub points: Option<PathBuf>,

    /// Perceive the object from a depth image: a 16-bit grayscale PNG (a RealSense z16
    /// frame), in units of the --intrinsics file's depth_scale_m (0 = no reading). The
    /// object is the --mask's pixels, or without one the cluster nearest the image
    /// centre standing out of the table plane.
    #[arg(
        long,
        value_name = "PNG",
        requires = "intrinsics",
        conflicts_with = "perception"
    )]
    pub depth: Option<PathBuf>,

    /// The --depth camera, a TOML file: fx, fy, cx, cy in pixels (OpenCV convention) and
    /// depth_scale_m, metres per depth unit [default 0.001].
    #[arg(long, value_name = "TOML", requires = "depth")]
    pub intrinsics: Option<PathBuf>,

    /// The object's pixels in --depth: an 8-bit grayscale PNG of the same size,
    /// non-zero = object.
    #[arg(long, value_name = "PNG", requires = "depth")]
    pub mask: Option<PathBuf>,

    /// Measure the object's width with a Python perception function called through the
    /// embedded interpreter: python:MODULE:FUNCTION, called as FUNCTION(description,
    /// depth, intrinsics) on a synthetic depth image of the simulated object (there is
    /// no camera driver yet, so also with --port), returning (N, 3) points in metres or
    /// a mask. Needs a build with `--features embed-python`.
    #[arg(long, value_name = "python:MODULE:FUNCTION")]
    pub perception: Option<String>,

    // Last: the heading they open holds every flag after them.
    #[command(flatten)]
    pub llm: LlmSettings,

    #[command(flatten)]
    pub answer: AnswerSettings,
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

/// The width the `--perception` function measures and its uncertainty, mm, if one is
/// given.
fn perceive_width(args: &GraspArgs, config: &Config) -> Result<Option<(f64, f64)>, Error> {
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
    print_perceived(spec, &target);
    Ok(Some((target.width_mm, target.width_uncertainty_mm)))
}

/// Says on stderr what perception found in `source`.
fn print_perceived(source: &str, target: &deligrasp_perception::GraspTarget) {
    errln!(
        "perceive {source}: {} points, width {:.1} mm{}",
        target.point_count,
        target.width_mm,
        if target.feasible {
            ""
        } else {
            " (wider than the gripper opens)"
        }
    );
}

/// The files `--points` or `--depth` (with `--intrinsics`, `--mask`) name, if any.
fn object_files(args: &GraspArgs) -> Option<ObjectFiles> {
    match (&args.points, &args.depth, &args.intrinsics) {
        (Some(points), _, _) => Some(ObjectFiles::Points(points.clone())),
        (None, Some(depth), Some(intrinsics)) => Some(ObjectFiles::Depth {
            depth: depth.clone(),
            intrinsics: intrinsics.clone(),
            mask: args.mask.clone(),
        }),
        _ => None,
    }
}

/// What perception sees in the `--points` or `--depth` files (read before anything is
/// planned or moves; a bad file is refused naming it).
fn perceive_files(args: &GraspArgs, config: &Config) -> Result<Option<Perceived>, Error> {
    let Some(files) = object_files(args) else {
        return Ok(None);
    };
    let options = job::grasp_options([0.0, 0.0, 1.0], config.gripper.max_aperture_mm);
    let perceived = Perceived::from_files(&files, &options)?;
    let source = match &files {
        ObjectFiles::Points(path) | ObjectFiles::Depth { depth: path, .. } => path.display(),
    };
    print_perceived(&source.to_string(), &perceived.target);
    Ok(Some(perceived))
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

/// A planned grasp, with everything it was planned from.
struct Job {
    model: GripperModel,
    config: Config,
    config_file: Option<PathBuf>,
    request: GraspRequest,
    planned: Planned,
    /// What perception saw: in the `--points`/`--depth` files, else the simulated
    /// camera's view (a simulated grasp given no width).
    perceived: Option<Perceived>,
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
        let from_function = perceive_width(args, &config)?;
        let from_files = perceive_files(args, &config)?;
        let perceived = from_function.or(from_files
            .as_ref()
            .map(|p| (p.target.width_mm, p.target.width_uncertainty_mm)));
        let request = GraspRequest {
            description: args.description.clone(),
            verb: args.verb.clone(),
            width_mm: args.width_mm.or(perceived.map(|(w, _)| w)),
            // A width given is taken as exact; a perceived one opens by its uncertainty.
            width_uncertainty_mm: match (args.width_mm, perceived) {
                (None, Some((_, u))) => Some(u),
                _ => None,
            },
            object: args.object.clone(),
            overrides: EstimateOverrides {
                mass_g: args.mass_g,
                friction_coefficient: args.mu,
                k_n_per_m: args.k,
                dx_mm: args.dx_mm,
            },
            strategy: args.strategy,
        };
        let port = hardware_port(args)?.map(str::to_string);
        // Files perception read are recorded and reported, and plan the grasp unless a
        // width was given. A simulated grasp given no width sees its object as a camera
        // would (recorded and reported; the catalog's measured width plans it), as
        // Python's does.
        let perceived = match (from_files, &port, request.width_mm) {
            (Some(seen), _, _) => Some(seen),
            (None, None, None) => {
                let options = job::grasp_options([0.0, 0.0, 1.0], config.gripper.max_aperture_mm);
                let name = request.object.as_deref().unwrap_or(&request.description);
                Perceived::simulated_view(name, &options)?
            }
            (None, ..) => None,
        };
        let planned = pipeline::plan(&request, &config)?;
        for w in &planned.warnings {
            errln!("warning: {w}");
        }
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
            perceived,
            port,
        })
    }

    /// The job as the shared pipeline runs it.
    fn grasp_job<'a>(
        &'a self,
        log: &'a LogTarget,
        args: &GraspArgs,
        stop: &'a StopRequest,
    ) -> GraspJob<'a> {
        GraspJob {
            request: &self.request,
            planned: &self.planned,
            config: &self.config,
            config_file: self.config_file.as_deref(),
            log,
            log_failure: log::failure_policy(args),
            perceived: self.perceived.as_ref(),
            stop,
            arm: args.arm,
            mirror: None,
        }
    }

    /// The simulator, or the MAGPIE at `--port`.
    fn backend<'a>(&'a self, args: &GraspArgs) -> Backend<'a> {
        match &self.port {
            Some(port) => Backend::OpenMagpie {
                port,
                model: &self.model,
            },
            None => Backend::Sim { seed: args.seed },
        }
    }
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

/// Starts the live server and the log, prints the plan, runs the job and reports how
/// it ended; the live server stops on every way out (on drop, where not sooner).
fn execute(args: &GraspArgs, job: &Job, stop: &StopRequest) -> Result<u8, Error> {
    let server = match args.live.start(LiveServer::start) {
        Ok(server) => server,
        Err(e) => return Ok(end::refused(args, &e)),
    };
    // Before the log starts: its time zero (the live messages' too) is then when the
    // grasp starts, not when the wait did.
    if let Some(server) = &server {
        args.live.wait(server, &|| stop.is_requested());
    }
    let target = log::target(args);
    let mut grasp_job = job.grasp_job(&target, args, stop);
    // What the recorder encodes itself (the plan, the outcome, perception, /log) is
    // served as it is logged; the controller's observer serves the rest.
    let mirror = server.as_ref().map(LiveServer::mirror);
    grasp_job.mirror = mirror.as_ref();
    let backend = job.backend(args);
    let warn = |w: String| errln!("warning: {w}");
    let started = match job::start_log(&grasp_job, &backend, &warn) {
        Ok(started) => started,
        Err(e) => return Ok(end::log_refused(args, &e)),
    };
    let name = backend.name();
    if !args.json {
        let shown = match &job.port {
            Some(_) => name.clone(),
            None => format!("sim: {} [seed {}]", job.planned.sim_object.name, args.seed),
        };
        output::print_plan(
            &job.planned,
            &job.config,
            job.config_file.as_deref(),
            &shown,
        );
    }
    let seed = backend.seed();
    let (mut printer, mut quiet) = (StepPrinter::default(), NoObserver);
    let observer: &mut dyn Observer = if args.json { &mut quiet } else { &mut printer };
    // The live messages' log times count from the log's time zero (now, without a log).
    let start_unix_ns = started
        .start_unix_ns()
        .unwrap_or_else(deligrasp_log::recorder::unix_now_ns);
    let ended = match &server {
        Some(server) => {
            let mut live = server.observer(start_unix_ns);
            let mut tee = deligrasp_log::Tee::new(observer, &mut live);
            job::run(&grasp_job, started, backend, stop.clone(), &mut tee, &warn)
        }
        None => job::run(&grasp_job, started, backend, stop.clone(), observer, &warn),
    };
    if let (Some(magpie), false) = (&ended.magpie, args.json) {
        output::print_bus(&magpie.counters(), magpie.servo_faults());
    }
    // The outcome is told first, then the server lingers (--live-linger) and stops; on
    // an early return (a report that cannot be printed) it stops as it is dropped.
    let code = end::report(args, &grasp_job, (name, seed), ended);
    args.live.finish(server, &|| stop.is_requested());
    code
}
