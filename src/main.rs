//! `deligrasp`: LLM-parameterised delicate grasping from the command line.

use std::process::ExitCode;

fn main() -> ExitCode {
    deligrasp::cli::main()
}
