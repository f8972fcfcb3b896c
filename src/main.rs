//! `deligrasp`: LLM-parameterised delicate grasping from the command line. The runtime
//! ([`deligrasp_runtime`]) does the work; this binary spells the flags, prints, handles
//! the stop signals and chooses the exit codes.

#[macro_use]
mod cli;
mod interrupt;

use std::process::ExitCode;

// The runtime's modules, under the names the CLI's code uses.
use deligrasp_runtime::{
    bench, config, gripper_model, job, pipeline, planning, reference, runlog, sim_bus, strategy,
    verify, Error,
};

fn main() -> ExitCode {
    // A stop signal also ends a wait for the LLM (nothing has moved yet).
    planning::set_stop_check(interrupt::pending);
    cli::main()
}
