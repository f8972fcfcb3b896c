//! How a grasp ended, told the user: the outcome or the error, what the gripper was left
//! doing, where the log is; and the exit code. Every `--json` document, success or error,
//! carries `log_path`, `log_error` and `safe_state`.

use deligrasp_core::magpie::SafeAction;
use deligrasp_core::GripperError;

use super::log::{self, failure_policy};
use super::{output, GraspArgs};
use crate::job::{GraspDocument, GraspEnd, GraspJob, LogEnd};
use crate::runlog::LogFailure;
use crate::Error;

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
    let signal = crate::interrupt::received();
    match (e, signal) {
        (Error::Gripper(GripperError::Interrupted), Some(signal)) => {
            format!("interrupted by {signal}; the gripper was left safe")
        }
        (Error::Unsafe { cause, safe_state }, Some(signal)) if cause.is_interrupted() => {
            format!("interrupted by {signal}; and making the gripper safe failed: {safe_state}")
        }
        (Error::Gripper(GripperError::Stopped(why)), _) => {
            format!("{why}; the grasp was stopped and the gripper left safe")
        }
        _ => e.to_string(),
    }
}

/// The fields every `--json` document of a grasp has beside its own.
fn common_fields(
    log: &LogEnd,
    left: Option<SafeAction>,
) -> serde_json::Map<String, serde_json::Value> {
    let mut fields = log::json_fields(log);
    let left = serde_json::to_value(left).unwrap_or_default();
    fields.insert("safe_state".into(), left);
    fields
}

/// A grasp refused before its log started (bad input, a config, a calibration, a stop
/// during planning): nothing moved. Returns the exit code, 1.
pub(super) fn refused(args: &GraspArgs, e: &Error) -> u8 {
    let fields = common_fields(&LogEnd::default(), None);
    super::super::fail(args.json, &error_words(e), fields)
}

/// A grasp whose log could not be started (under `--log-failure stop`): it does not
/// start. Returns the exit code, 1.
pub(super) fn log_refused(args: &GraspArgs, e: &Error) -> u8 {
    let log = LogEnd {
        path: None,
        error: Some(e.to_string()),
    };
    let message = format!("{e}; the grasp was not started, nothing moved");
    super::super::fail(args.json, &message, common_fields(&log, None))
}

/// Prints how the run ended and returns the exit code: 0 held, 2 failed or refused, 1
/// an error, or a log that failed under `--log-failure stop`.
pub(super) fn report(
    args: &GraspArgs,
    job: &GraspJob<'_>,
    backend: (String, Option<u64>),
    ended: GraspEnd,
) -> Result<u8, Error> {
    let report = match ended.result {
        Ok(report) => report,
        Err(e) => return Ok(failed(args, &e, ended.left, &ended.log)),
    };
    if args.json {
        let doc = GraspDocument::new(job, backend, &report, ended.left, &ended.log);
        super::super::print_json(&doc.to_json().map_err(std::io::Error::other)?)?;
    } else {
        output::print_report(&report);
        if let Some(action) = ended.left {
            outln!("gripper {}", safe_state_words(action));
        }
        log::print(&ended.log, true);
    }
    let log_failed = ended.log.error.is_some() && failure_policy(args) == LogFailure::Stop;
    Ok(if log_failed {
        super::super::EXIT_ERROR
    } else if report.outcome.is_success() {
        super::super::EXIT_OK
    } else {
        super::super::EXIT_GRASP_FAILED
    })
}

/// A grasp that ended on an error: the message, what the gripper was left doing and the
/// log; with `--json`, the error document (with the report, when the grasp had ended
/// before leaving the gripper safe failed). Returns the exit code, 1.
fn failed(args: &GraspArgs, e: &Error, left: Option<SafeAction>, log: &LogEnd) -> u8 {
    let mut fields = common_fields(log, left);
    if let Error::NotLeftSafe { report, .. } = e {
        if let Ok(report) = deligrasp_log::json::to_value(report) {
            fields.insert("report".into(), report);
        }
    }
    let code = super::super::fail(args.json, &error_words(e), fields);
    if let Some(action) = left {
        errln!("gripper {}", safe_state_words(action));
    }
    log::print(log, false);
    code
}
