//! The command-line interface: argument definitions and dispatch. `--help` is the manual.

/// A JSON object whose non-finite numbers survive (see [`print_json`]), in a function
/// returning `Result<_, crate::Error>`.
macro_rules! json_doc {
    ($($body:tt)*) => {
        deligrasp_log::json_object! { $($body)* }.map_err(std::io::Error::other)?
    };
}

/// `println!` that never panics: when stdout is gone (`deligrasp grasp ... | head -3`), the
/// line is dropped and the command goes on, so a grasp is never stopped halfway by its
/// reader leaving (the exit code still says how it ended). The line is shown as
/// [`write_line`] shows text: secrets redacted, control characters escaped.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_line(&mut std::io::stdout(), &format!($($arg)*))
    };
}

/// `eprintln!` as [`outln!`] is `println!`: redacted, escaped, never panicking; the
/// settings an error or warning names are spelled as flags ([`flags`]).
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::cli::write_line(
            &mut std::io::stderr(),
            &$crate::cli::flags::spelled(&format!($($arg)*)),
        )
    };
}

mod bench;
pub(crate) mod flags;
mod grasp;
mod live;
mod objects;
mod output;
mod plan;
mod progress;
mod replay;
mod ripeness;
mod scan;
mod sim_arm;
mod sim_bus;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Writes `text` and a newline to `out` as the process shows text
/// ([`for_display`](deligrasp_core::printable::for_display): secrets redacted, control
/// characters but newline and tab escaped as `\u{1b}`); a closed stream drops it.
/// Every line the CLI prints goes through here (through [`outln!`] and [`errln!`]).
pub(crate) fn write_line(out: &mut dyn std::io::Write, text: &str) {
    let _ = writeln!(out, "{}", deligrasp_core::printable::for_display(text));
}

/// Prints `value` as pretty JSON on stdout, with non-finite numbers spelled `"Infinity"`,
/// `"-Infinity"` and `"NaN"` as the run logs spell them: JSON has no number for them, and
/// serde_json's `null` would read as "absent" where it means "never damaged" or "a linear
/// spring".
pub(crate) fn print_json<T: serde::Serialize + ?Sized>(value: &T) -> Result<(), crate::Error> {
    write_json(&mut std::io::stdout(), value, true)
}

/// Writes `value` to `out` as one JSON document, as documents leave the process
/// ([`deligrasp_log::json::outgoing`]: every string redacted), with the control characters
/// serde_json leaves raw (DEL, C1) as JSON escapes; a closed stream drops it.
fn write_json<T: serde::Serialize + ?Sized>(
    out: &mut dyn std::io::Write,
    value: &T,
    pretty: bool,
) -> Result<(), crate::Error> {
    let doc = deligrasp_log::json::outgoing(value).map_err(std::io::Error::other)?;
    let text = if pretty {
        serde_json::to_string_pretty(&doc)
    } else {
        serde_json::to_string(&doc)
    }
    .map_err(std::io::Error::other)?;
    let shown = deligrasp_core::printable::escape_controls_json(&text);
    let _ = writeln!(out, "{shown}");
    Ok(())
}

/// Largest saved LLM answer `--response-file` reads: 1 MiB (an answer is a few kB).
pub const MAX_RESPONSE_FILE_BYTES: u64 = 1 << 20;

/// Reads a saved LLM answer (`--response-file`): UTF-8 text of at most
/// [`MAX_RESPONSE_FILE_BYTES`]. An endless file (`/dev/zero`) stops one byte past it.
pub(crate) fn read_response_file(path: &std::path::Path) -> Result<String, String> {
    use deligrasp_core::capped::{read_text_capped, size_text, ReadTextError};
    read_text_capped(path, MAX_RESPONSE_FILE_BYTES).map_err(|e| {
        let why = match e {
            ReadTextError::TooLarge { max_bytes } => format!(
                "larger than {}, the most a saved answer may be",
                size_text(max_bytes)
            ),
            other => other.to_string(),
        };
        format!("--response-file {}: {why}", path.display())
    })
}

/// Exit code for success: the object was held, or a check completed.
pub const EXIT_OK: u8 = 0;
/// Exit code for bad input or an error (config, gripper fault, unknown object).
pub const EXIT_ERROR: u8 = 1;
/// Exit code for a grasp that ran and failed, or a plan refused as infeasible.
pub const EXIT_GRASP_FAILED: u8 = 2;

const AFTER_HELP: &str = "\
Exit codes:
  0      done: the object was held (or a check completed)
  1      bad input or an error: a flag, config or calibration refused (before anything
         moves), a servo fault, a lost serial port, a run log that cannot be written,
         or a first SIGINT (Ctrl-C), SIGTERM or SIGHUP; for plan and ripeness, no valid
         answer; for replay, a file that fails its checks (--verify: or a difference)
  2      grasp only: the grasp failed (slipped, damaged, aborted by a guard) or the plan
         is infeasible (nothing moved)
  128+N  a second stop signal N (130 for Ctrl-C): the process ends at once (after a
         release already under way, waited for at most 1 s)
However a grasp on a real gripper ends (with 0, 1 or 2), the gripper is left as its
calibration's on_fault says (release, hold or torque_off) and the run log is finished,
or its failure named.
With --json, an error also prints {\"ok\": false, \"error\": MESSAGE} on stdout.

Configuration is read from --config FILE, else ./deligrasp.toml if present, else the
built-in defaults (the MAGPIE gripper and the paper's constants).";

/// Delicate grasping with force-controlled grippers, parameterised by an LLM's
/// estimates of an object's mass, friction and stiffness (the DeliGrasp method).
#[derive(Debug, Parser)]
#[command(name = "deligrasp", version, after_help = AFTER_HELP, propagate_version = true)]
pub struct Cli {
    /// Configuration file (TOML). Default: ./deligrasp.toml if it exists.
    #[arg(long, global = true, value_name = "FILE")]
    pub config: Option<PathBuf>,

    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan and execute a grasp of an object described in words.
    Grasp(Box<grasp::GraspArgs>),
    /// List the objects the built-in catalog knows, with their reference estimates.
    Objects(objects::ObjectsArgs),
    /// Summarise, plot and re-verify a recorded run (an MCAP file from `grasp`).
    Replay(replay::ReplayArgs),
    /// Plan a grasp (estimates, forces, feasibility) from a description, without grasping.
    Plan(Box<plan::PlanArgs>),
    /// Rank items by measured stiffness and estimate the days until each is best to eat.
    Ripeness(ripeness::RipenessArgs),
    /// Run the delicate-objects benchmark in simulation, next to the paper's Table 2.
    Bench(bench::BenchArgs),
    /// Ping the Dynamixel IDs on a port and list the motors that answer.
    Scan(scan::ScanArgs),
    /// Serve a simulated MAGPIE on a pseudo-terminal, for any Dynamixel client.
    SimBus(sim_bus::SimBusArgs),
    /// Serve a virtual Universal Robots controller (RTDE) on loopback, for any RTDE client.
    SimArm(sim_arm::SimArmArgs),
}

/// Parses the command line, runs it and returns the process exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version are successes; usage errors are bad input (exit 1, since
            // exit 2 means a failed grasp).
            let code = if e.use_stderr() { EXIT_ERROR } else { EXIT_OK };
            if e.use_stderr() && std::env::args_os().any(|a| a == "--json") {
                // Asked for JSON: the usage error as the document too.
                let rendered = e.render().to_string();
                // The first paragraph (the message and what it lists), on one line.
                let paragraph: Vec<&str> = rendered
                    .lines()
                    .map(str::trim)
                    .take_while(|l| !l.is_empty())
                    .collect();
                let joined = paragraph.join(" ");
                let message = joined.strip_prefix("error: ").unwrap_or(&joined);
                print_error_doc(message, Default::default());
            }
            if e.use_stderr() {
                // As every other message: clap strips escape sequences from what it
                // quotes, not every control character (C1).
                errln!("{}", e.render().to_string().trim_end());
            } else {
                let _ = e.print();
            }
            return ExitCode::from(code);
        }
    };
    let result = match &cli.command {
        Command::Grasp(args) => grasp::run(args, cli.config.as_deref()),
        Command::Objects(args) => objects::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Plan(args) => plan::run(args, cli.config.as_deref()),
        Command::Ripeness(args) => ripeness::run(args, cli.config.as_deref()),
        Command::Scan(args) => scan::run(args),
        Command::Bench(args) => bench::run(args, cli.config.as_deref()),
        Command::SimBus(args) => sim_bus::run(args, cli.config.as_deref()),
        Command::SimArm(args) => sim_arm::run(args),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => ExitCode::from(fail(cli.command.json(), &e.to_string(), Default::default())),
    }
}

/// Reports an error and returns its exit code: the message on stderr and, with `--json`,
/// `{"ok": false, "error": MESSAGE}` plus `extra` on stdout, so a script reading stdout
/// gets one document either way.
pub fn fail(json: bool, message: &str, extra: serde_json::Map<String, serde_json::Value>) -> u8 {
    if json {
        print_error_doc(message, extra);
    }
    errln!("error: {message}");
    EXIT_ERROR
}

/// Prints the `--json` error document: `{"ok": false, "error": MESSAGE}` plus `extra`.
fn print_error_doc(message: &str, extra: serde_json::Map<String, serde_json::Value>) {
    let mut doc = serde_json::Map::new();
    doc.insert("ok".into(), false.into());
    doc.insert("error".into(), flags::spelled(message).into());
    doc.extend(extra);
    // A document of strings and booleans always serialises.
    let _ = write_json(
        &mut std::io::stdout(),
        &serde_json::Value::Object(doc),
        false,
    );
}

impl Command {
    /// Whether the subcommand was asked for JSON output.
    fn json(&self) -> bool {
        match self {
            Command::Grasp(a) => a.json,
            Command::Objects(a) => a.json,
            Command::Replay(a) => a.json,
            Command::Plan(a) => a.json,
            Command::Ripeness(a) => a.json,
            Command::Bench(a) => a.json,
            Command::Scan(_) | Command::SimBus(_) | Command::SimArm(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: &str = "sk-cLi-5ink/7Hq2\"Wv9Xe4Zr";

    #[test]
    fn printed_lines_are_redacted_and_escaped() {
        deligrasp_core::secret::register(KEY);
        let mut out = Vec::new();
        write_line(&mut out, &format!("\u{1b}[2Jkey {KEY} ({KEY:?})\tend"));
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "\\u{1b}[2Jkey <redacted> (\"<redacted>\")\tend\n"
        );
    }

    #[test]
    fn json_documents_are_redacted_and_escaped_and_stay_valid() {
        deligrasp_core::secret::register(KEY);
        let value = serde_json::json!({
            "error": format!("echo {KEY}"),
            "text": "\u{1b}[31m\u{7f}\u{9b}",
            "n": 1234567890.5,
        });
        for pretty in [false, true] {
            let mut out = Vec::new();
            write_json(&mut out, &value, pretty).unwrap();
            let text = String::from_utf8(out).unwrap();
            assert!(
                !text
                    .chars()
                    .any(|c| c.is_control() && c != '\n' && c != ' '),
                "{text:?}"
            );
            let back: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(back["error"], "echo <redacted>");
            assert_eq!(back["text"], value["text"]);
            assert_eq!(back["n"], value["n"]);
        }
    }
}
