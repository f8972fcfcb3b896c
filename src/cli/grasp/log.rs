//! The grasp's run log as the CLI's flags set it: where it goes, what happens when it
//! cannot be written (`--log-failure`), and how its end is told.

use super::GraspArgs;
use crate::job::LogEnd;
use crate::runlog::{LogFailure, LogTarget};

/// Where the run log goes.
pub(super) fn target(args: &GraspArgs) -> LogTarget {
    match (&args.log, args.no_log) {
        (_, true) => LogTarget::Off,
        (Some(file), false) => LogTarget::File(file.clone()),
        (None, false) => LogTarget::Dir(args.log_dir.clone()),
    }
}

/// What to do when the log cannot be written.
pub(super) fn failure_policy(args: &GraspArgs) -> LogFailure {
    LogFailure::from_name(&args.log_failure).unwrap_or_default()
}

/// `log_path` and `log_error`, as every `grasp --json` document carries them.
pub(super) fn json_fields(log: &LogEnd) -> serde_json::Map<String, serde_json::Value> {
    let mut fields = serde_json::Map::new();
    let path = log.path.as_ref().map(|p| p.display().to_string());
    fields.insert("log_path".into(), path.into());
    fields.insert("log_error".into(), log.error.clone().into());
    fields
}

/// The log's line: its path on stdout, or, when it failed, why on stderr.
pub(super) fn print(log: &LogEnd, to_stdout: bool) {
    match (&log.path, &log.error) {
        (Some(path), _) if to_stdout => outln!("log     {}", path.display()),
        (Some(path), _) => errln!("log     {}", path.display()),
        (None, Some(error)) => errln!("log     not written: {error}"),
        (None, None) => {}
    }
}
