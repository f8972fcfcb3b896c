//! Runs the `deligrasp` binary as a new user's first run would: in a directory of the
//! test's own, with the cache directory and home inside it and no API key inherited
//! from the environment. Shared by the CLI tests.

// Each test file uses its own part of this module.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output};

/// `deligrasp` set up to run in `dir`, not yet started (add arguments and variables).
pub fn command(dir: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_deligrasp"));
    command
        .current_dir(dir)
        .env("XDG_CACHE_HOME", dir.join("cache"))
        .env("HOME", dir)
        .env_remove("OPENAI_API_KEY");
    command
}

/// Runs `deligrasp ARGS` in `dir` to the end.
pub fn run_in<S: AsRef<OsStr>>(dir: &Path, args: &[S]) -> Output {
    command(dir).args(args).output().expect("the binary runs")
}

/// What the run printed on stdout.
pub fn out(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// What the run printed on stderr.
pub fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
