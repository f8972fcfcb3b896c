//! `deligrasp grasp`: plan and execute one grasp.

use std::path::Path;

use clap::{Args, ValueEnum};

use super::output::{self, StepPrinter};
use crate::config::Config;
use crate::pipeline::{self, GraspRequest};
use crate::strategy::Strategy;
use crate::Error;
use deligrasp_core::controller::{GraspReport, NoObserver};
use deligrasp_core::magpie::{Calibration, Magpie};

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
--k and --width-mm.

Examples:
  deligrasp grasp raspberry
  deligrasp grasp \"paper cup filled with water\" --json
  deligrasp grasp \"ceramic mug\" --mass-g 350 --mu 0.5 --k 5000 --width-mm 80
  deligrasp grasp avocado --verb \"check ripeness\"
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

    /// MAGPIE calibration file (TOML): motor IDs, linkage, force curve, safe state.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<std::path::PathBuf>,

    /// Which catalog object to simulate [default: the described one].
    #[arg(long, value_name = "NAME")]
    pub object: Option<String>,

    /// Estimated mass, g.
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub mass_g: Option<f64>,

    /// Estimated friction coefficient between fingers and object, in (0, 2].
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

    /// Directory of run logs: each run writes <DIR>/<UTC time>_<object>.mcap.
    #[arg(long, value_name = "DIR", default_value = crate::runlog::DEFAULT_LOG_DIR)]
    pub log_dir: std::path::PathBuf,

    /// Write the run log to FILE instead (MCAP).
    #[arg(long, value_name = "FILE", conflicts_with = "no_log")]
    pub log: Option<std::path::PathBuf>,

    /// Do not write a run log.
    #[arg(long)]
    pub no_log: bool,

    /// Measure the object's width with a Python perception function called through the
    /// embedded interpreter: python:MODULE:FUNCTION, called as FUNCTION(description,
    /// depth, intrinsics) on a synthetic depth image of the simulated object (there is
    /// no camera driver yet, so also with --port), returning (N, 3) points in metres or
    /// a mask. Needs a build with `--features embed-python`.
    #[arg(long, value_name = "python:MODULE:FUNCTION")]
    pub perception: Option<String>,
}

/// Reads a MAGPIE calibration file, or the built-in MAGPIE values.
pub fn load_calibration(path: Option<&Path>) -> Result<Calibration, Error> {
    let Some(path) = path else {
        return Ok(Calibration::default());
    };
    let text = std::fs::read_to_string(path).map_err(|e| Error::Config {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    Calibration::from_toml(&text).map_err(|message| Error::Config {
        path: path.display().to_string(),
        message,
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
fn log_target(args: &GraspArgs) -> crate::runlog::LogTarget {
    match (&args.log, args.no_log) {
        (_, true) => crate::runlog::LogTarget::Off,
        (Some(file), false) => crate::runlog::LogTarget::File(file.clone()),
        (None, false) => crate::runlog::LogTarget::Dir(args.log_dir.clone()),
    }
}

/// Runs the plan on the MAGPIE at `port`, recording its bus counters and faults.
fn run_on_magpie(
    args: &GraspArgs,
    port: &str,
    planned: &pipeline::Planned,
    config: &Config,
    run_log: Option<&crate::runlog::RunLog>,
    observer: &mut dyn deligrasp_core::controller::Observer,
) -> Result<GraspReport, Error> {
    let mut calibration = load_calibration(args.calibration.as_deref())?;
    if let Some(baud) = args.baud {
        calibration.baud = baud;
    }
    if let Some(refused) = pipeline::refused_on_hardware(planned) {
        // Nothing may move: do not even open the port.
        return Ok(refused);
    }
    let mut magpie = Magpie::open(port, calibration, config.gripper)?;
    for warning in magpie.warnings() {
        errln!("warning: {warning}");
    }
    magpie.set_interrupt_flag(crate::interrupt::flag());
    let report = pipeline::run(planned, &mut magpie, config, observer);
    if let Some(log) = run_log {
        // One run per open port: everything since it opened, as printed below.
        let since = crate::runlog::BusMark::default();
        crate::runlog::record_bus(log.recorder(), &magpie, port, &since);
    }
    if !args.json {
        output::print_bus(&magpie.counters(), magpie.servo_faults());
    }
    report
}

/// Plans, runs and prints one grasp; returns the exit code.
pub fn run(args: &GraspArgs, config_path: Option<&Path>) -> Result<u8, Error> {
    let (mut config, config_file) = Config::discover(config_path)?;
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
    let backend = gripper.map_or("sim".to_string(), |p| format!("magpie:{p}"));
    let run_log = crate::runlog::RunLog::start(
        &log_target(args),
        &planned,
        &config,
        &crate::runlog::RunContext {
            request: &request,
            config_file: config_file.as_deref(),
            gripper: &backend,
            seed: gripper.is_none().then_some(args.seed),
            gripper_start_s: 0.0,
            arm_lifts: gripper.is_none(),
        },
    )?;
    if let (Some(log), Some(llm)) = (&run_log, &planned.llm) {
        log.recorder().attach_prompt(&llm.prompt);
        for reply in &llm.replies {
            log.recorder().attach_llm_response(reply);
        }
    }
    let mut printer = StepPrinter::default();
    let mut recording = run_log.as_ref().map(|l| l.observer());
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
        None => crate::runlog::run_sim_interruptible(&planned, &config, args.seed, &mut tee),
        Some(port) => run_on_magpie(args, port, &planned, &config, run_log.as_ref(), &mut tee),
    };
    let log_path = match run_log {
        Some(log) => Some(log.finish(&result)?),
        None => None,
    };
    let report = match result {
        Ok(report) => report,
        Err(e) => {
            if let Some(path) = &log_path {
                errln!("log     {}", path.display());
            }
            // After a fault the log is what a script needs: its path is in the document.
            let mut extra = serde_json::Map::new();
            extra.insert(
                "log_path".into(),
                log_path.map(|p| p.display().to_string()).into(),
            );
            return Ok(super::fail(args.json, &e.to_string(), extra));
        }
    };
    if args.json {
        let doc = json_doc! {
            "description": planned.description,
            "verb": planned.verb,
            "gripper": backend,
            // As the log: a seed only where there is a simulator to seed.
            "seed": gripper.is_none().then_some(args.seed),
            "plan": planned,
            "report": report,
            "held": report.outcome.is_success(),
            "log_path": log_path.as_ref().map(|p| p.display().to_string()),
        };
        super::print_json(&doc)?;
    } else {
        output::print_report(&report);
        if let Some(path) = &log_path {
            outln!("log     {}", path.display());
        }
    }
    Ok(if report.outcome.is_success() {
        super::EXIT_OK
    } else {
        super::EXIT_GRASP_FAILED
    })
}
