//! The grasp's run log as the CLI handles it: where it goes, what happens when it cannot
//! be written (`--log-failure`), and how its end is told.

use deligrasp_core::controller::{GraspReport, Observer, Phase, StepRecord};
use deligrasp_core::stop::StopRequest;
use deligrasp_core::{GripperCommand, GripperState};
use deligrasp_log::RecordingObserver;

use super::GraspArgs;
use crate::config::Config;
use crate::pipeline::Planned;
use crate::runlog::{LogFailure, LogTarget, RunContext, RunLog};
use crate::Error;

/// Where the run log goes.
fn target(args: &GraspArgs) -> LogTarget {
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

/// How the run's log ended: its path, or why there is none.
#[derive(Debug, Default)]
pub(super) struct LogEnd {
    pub path: Option<std::path::PathBuf>,
    pub error: Option<String>,
}

impl LogEnd {
    /// `log_path` and `log_error`, as every `grasp --json` document carries them.
    pub fn json_fields(&self) -> serde_json::Map<String, serde_json::Value> {
        let mut fields = serde_json::Map::new();
        let path = self.path.as_ref().map(|p| p.display().to_string());
        fields.insert("log_path".into(), path.into());
        fields.insert("log_error".into(), self.error.clone().into());
        fields
    }

    /// The log's line: its path on stdout, or, when it failed, why on stderr.
    pub fn print(&self, to_stdout: bool) {
        match (&self.path, &self.error) {
            (Some(path), _) if to_stdout => outln!("log     {}", path.display()),
            (Some(path), _) => errln!("log     {}", path.display()),
            (None, Some(error)) => errln!("log     not written: {error}"),
            (None, None) => {}
        }
    }
}

/// Starts the run log; with `--log-failure continue`, a log that cannot be created is a
/// warning and the run goes on without one. Under `stop` a writer that fails later asks
/// `stop` to stop the grasp.
pub(super) fn start(
    args: &GraspArgs,
    stop: &StopRequest,
    planned: &Planned,
    config: &Config,
    ctx: &RunContext<'_>,
) -> Result<(Option<RunLog>, LogEnd), Error> {
    let policy = failure_policy(args);
    let watch = (policy == LogFailure::Stop).then_some(stop);
    match RunLog::start(&target(args), watch, planned, config, ctx) {
        Ok(log) => Ok((log, LogEnd::default())),
        Err(e) if policy == LogFailure::Continue => {
            errln!("warning: {e}; going on without a run log (--log-failure continue)");
            let end = LogEnd {
                path: None,
                error: Some(e.to_string()),
            };
            Ok((None, end))
        }
        Err(e) => Err(e),
    }
}

/// Finishes the run log, if there is one, and says how it ended.
pub(super) fn finish(
    run_log: Option<RunLog>,
    result: &Result<GraspReport, Error>,
    started: LogEnd,
) -> LogEnd {
    let Some(log) = run_log else {
        return started;
    };
    match log.finish(result) {
        Ok(finished) => {
            if finished.dropped_messages > 0 {
                errln!(
                    "warning: {}: {} log messages were dropped (the writer fell behind)",
                    finished.path.display(),
                    finished.dropped_messages
                );
            }
            LogEnd {
                path: Some(finished.path),
                error: None,
            }
        }
        Err(e) => LogEnd {
            path: None,
            error: Some(e.to_string()),
        },
    }
}

/// The recording observer. Under `--log-failure continue` it warns once, as soon as the
/// log fails, that the grasp goes on unrecorded (under `stop` the grasp itself stops).
pub(super) struct Recording<'a> {
    log: &'a RunLog,
    recording: RecordingObserver<'a>,
    /// Whether the warning is still to be given (only under `continue`).
    warn: bool,
}

impl<'a> Recording<'a> {
    pub fn new(log: &'a RunLog, policy: LogFailure) -> Self {
        Self {
            log,
            recording: log.observer(),
            warn: policy == LogFailure::Continue,
        }
    }

    fn watch(&mut self) {
        if !self.warn {
            return;
        }
        if let Some(why) = self.log.failure() {
            self.warn = false;
            errln!(
                "warning: the run log failed: {why}; the grasp goes on unrecorded \
                 (--log-failure continue)"
            );
        }
    }
}

impl Observer for Recording<'_> {
    fn command(&mut self, phase: Phase, command: &GripperCommand, t_s: f64) {
        self.watch();
        self.recording.command(phase, command, t_s);
    }
    fn sample(&mut self, phase: Phase, state: &GripperState) {
        self.watch();
        self.recording.sample(phase, state);
    }
    fn step(&mut self, step: &StepRecord) {
        self.watch();
        self.recording.step(step);
    }
}
