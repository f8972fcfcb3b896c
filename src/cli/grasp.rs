//! `deligrasp grasp`: plan and execute one grasp.

use std::path::Path;

use clap::{Args, ValueEnum};

use super::output::{self, StepPrinter};
use crate::config::Config;
use crate::pipeline::{self, GraspRequest};
use crate::strategy::Strategy;
use crate::Error;
use deligrasp_core::controller::NoObserver;

/// Which gripper executes the grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GripperKind {
    /// The simulated MAGPIE gripper (1 kHz physics, bus-timed clock).
    Sim,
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
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub width_mm: Option<f64>,

    /// Which gripper runs the grasp.
    #[arg(long, value_enum, default_value_t = GripperKind::Sim)]
    pub gripper: GripperKind,

    /// Which catalog object to simulate [default: the described one].
    #[arg(long, value_name = "NAME")]
    pub object: Option<String>,

    /// Estimated mass, g.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub mass_g: Option<f64>,

    /// Estimated friction coefficient between fingers and object, in (0, 2].
    #[arg(long, value_name = "MU", allow_negative_numbers = true)]
    pub mu: Option<f64>,

    /// Estimated spring constant of the object, N/m.
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub k: Option<f64>,

    /// Closing step (and slip closure), mm [default: the reference's, else 2].
    #[arg(long, value_name = "DX", allow_negative_numbers = true)]
    pub dx_mm: Option<f64>,

    /// Strategy: dg, dg_direct, in_place_10n, in_place_2n, in_motion_1_5n,
    /// in_motion_0_5n, visual, force_limited.
    #[arg(long, default_value = "dg", value_parser = parse_strategy)]
    pub strategy: Strategy,

    /// Seed of the simulator's sensor noise (same seed, same run).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,

    /// Pace the simulation at wall-clock speed.
    #[arg(long)]
    pub realtime: bool,

    /// How long to hold the object after lifting, s [default: config controller.hold_s].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub hold_s: Option<f64>,

    /// Print one JSON object (plan and report) instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    s.parse()
}

/// Plans, runs and prints one grasp; returns the exit code.
pub fn run(args: &GraspArgs, config_path: Option<&Path>) -> Result<u8, Error> {
    let (mut config, config_file) = Config::discover(config_path)?;
    if let Some(hold_s) = args.hold_s {
        config.controller.hold_s = hold_s;
    }
    config.sim.realtime = args.realtime;
    let request = GraspRequest {
        description: args.description.clone(),
        verb: args.verb.clone(),
        width_mm: args.width_mm,
        object: args.object.clone(),
        mass_g: args.mass_g,
        friction_coefficient: args.mu,
        spring_constant_n_per_m: args.k,
        dx_mm: args.dx_mm,
        strategy: args.strategy,
    };
    let planned = pipeline::plan(&request, &config)?;
    let report = if args.json {
        pipeline::run_sim(&planned, &config, args.seed, &mut NoObserver)?
    } else {
        output::print_plan(&planned, &config, config_file.as_deref(), args.seed);
        let mut printer = StepPrinter::default();
        let report = pipeline::run_sim(&planned, &config, args.seed, &mut printer)?;
        output::print_report(&report);
        report
    };
    if args.json {
        let doc = serde_json::json!({
            "description": planned.description,
            "verb": planned.verb,
            "gripper": "sim",
            "seed": args.seed,
            "plan": planned,
            "report": report,
            "held": report.outcome.is_success(),
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).map_err(std::io::Error::other)?
        );
    }
    Ok(if report.outcome.is_success() {
        super::EXIT_OK
    } else {
        super::EXIT_GRASP_FAILED
    })
}
