//! Recording a grasp run to MCAP: where the file goes (never over an existing file),
//! what the metadata says, and what happens when the file can no longer be written.
//!
//! ```
//! let name = deligrasp_runtime::runlog::file_name("Paper cup, filled with water!",
//!     std::time::UNIX_EPOCH + std::time::Duration::from_millis(1_700_000_000_123));
//! assert_eq!(name, "20231114T221320.123Z_paper-cup-filled-with-water.mcap");
//! ```

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use deligrasp_core::controller::GraspReport;
use deligrasp_core::stop::StopRequest;
use deligrasp_core::Gripper;
use deligrasp_log::messages::{LogLevel, OutcomeMessage, PlanMessage, RunMetadata};
use deligrasp_log::{LogError, Mirror, Recorder, RecorderOptions, RecordingObserver};

use crate::config::Config;
use crate::pipeline::{GraspRequest, Planned};
use crate::Error;

/// Default directory of run logs.
pub const DEFAULT_LOG_DIR: &str = "runs";

/// Where to write the log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LogTarget {
    /// No log.
    Off,
    /// `<dir>/<UTC time>_<slug>.mcap`, with `_2`, `_3`, ... before `.mcap` when runs
    /// started in the same millisecond.
    Dir(PathBuf),
    /// This file, which must not exist yet (a FIFO or a device is written as a stream).
    File(PathBuf),
}

/// What a run does when its log can no longer be written (a full disk, a lost share).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum LogFailure {
    /// Stop the grasp at once, leave the gripper safe, and say why: a run that cannot
    /// be recorded does not go on.
    #[default]
    Stop,
    /// Go on without a log; the caller warns and reports the failure at the end.
    Continue,
}

impl LogFailure {
    /// The names, as configuration and flags spell them.
    pub const NAMES: [&'static str; 2] = ["stop", "continue"];

    /// The policy named `name` (one of [`LogFailure::NAMES`]).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "stop" => Some(Self::Stop),
            "continue" => Some(Self::Continue),
            _ => None,
        }
    }
}

/// Most runs of one description that may start in the same millisecond in one directory.
const MAX_SAME_NAME: u32 = 10_000;

/// Creates the recorder for a new log in `dir`: the first of `<stem>.mcap`,
/// `<stem>_2.mcap`, ... that does not exist yet. Created exclusively, so runs started
/// at once never write over each other.
fn create_in_dir(
    dir: &Path,
    stem: &str,
    options: &RecorderOptions,
) -> Result<(Recorder, PathBuf), LogError> {
    let mut last = None;
    for n in 1..=MAX_SAME_NAME {
        let name = match n {
            1 => format!("{stem}.mcap"),
            n => format!("{stem}_{n}.mcap"),
        };
        let path = dir.join(name);
        match options.clone().create(&path) {
            Ok(recorder) => return Ok((recorder, path)),
            Err(e @ LogError::Exists { .. }) => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or(LogError::Exists {
        path: dir.join(format!("{stem}.mcap")),
    }))
}

/// Lower-case ASCII words joined by `-`, at most 48 characters (`run` if empty).
pub fn slug(text: &str) -> String {
    let mut out = String::new();
    for word in text
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
    {
        if !out.is_empty() {
            out.push('-');
        }
        out.push_str(&word.to_ascii_lowercase());
    }
    out.truncate(48);
    let out = out.trim_end_matches('-').to_string();
    if out.is_empty() {
        "run".into()
    } else {
        out
    }
}

/// UTC civil time of `t`: (year, month, day, hour, minute, second, millisecond).
fn utc(t: SystemTime) -> (i64, u32, u32, u32, u32, u32, u32) {
    let d = t.duration_since(SystemTime::UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's days-to-civil.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (
        year,
        month,
        day,
        (rem / 3600) as u32,
        (rem % 3600 / 60) as u32,
        (rem % 60) as u32,
        d.subsec_millis(),
    )
}

/// `t` as RFC 3339 UTC with milliseconds (`2023-11-14T22:13:20.123Z`).
pub fn rfc3339(t: SystemTime) -> String {
    let (y, mo, d, h, mi, s, ms) = utc(t);
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{ms:03}Z")
}

/// `<UTC time>_<slug>.mcap` for a run of `description` started at `t`.
pub fn file_name(description: &str, t: SystemTime) -> String {
    let (y, mo, d, h, mi, s, ms) = utc(t);
    format!(
        "{y:04}{mo:02}{d:02}T{h:02}{mi:02}{s:02}.{ms:03}Z_{}.mcap",
        slug(description)
    )
}

/// A run being recorded, with the path it is written to.
#[derive(Debug)]
pub struct RunLog {
    recorder: Recorder,
    path: PathBuf,
}

/// What the run log's metadata needs to know that the plan does not say.
#[derive(Debug, Clone, Copy)]
pub struct RunContext<'a> {
    /// The request as given on the command line.
    pub request: &'a GraspRequest,
    /// The configuration file, if one was read.
    pub config_file: Option<&'a Path>,
    /// Gripper backend name (`sim`).
    pub gripper: &'a str,
    /// Simulator seed (simulated runs).
    pub seed: Option<u64>,
    /// Gripper clock when the controller starts, s.
    pub gripper_start_s: f64,
    /// Whether an arm lifts the gripper (`Gripper::begin_lift` returns `true`).
    pub arm_lifts: bool,
    /// Where the recorder also hands what it encodes itself (a live view).
    pub mirror: Option<&'a Mirror>,
}

/// Seconds a grasp spends besides its hold (closing, lift, set-down and opening), as
/// the recorder's channel is sized: a few, with room.
const RUN_BESIDES_HOLD_S: f64 = 10.0;

/// The recorder and the file it writes for `target` (`None`: no log), a directory
/// made first and the file named after the run's `description` and start `now`; its
/// channel sized for a run that holds `hold_s`.
fn open_recorder(
    target: &LogTarget,
    stop_on_failure: Option<&StopRequest>,
    mirror: Option<&Mirror>,
    description: &str,
    now: SystemTime,
    hold_s: f64,
) -> Result<Option<(Recorder, PathBuf)>, Error> {
    let mut options = RecorderOptions::new().channel_sized_for_run_s(hold_s + RUN_BESIDES_HOLD_S);
    if let Some(stop) = stop_on_failure {
        options = options.stop_on_failure(stop.clone());
    }
    if let Some(mirror) = mirror {
        options = options.mirror(mirror.clone());
    }
    match target {
        LogTarget::Off => Ok(None),
        LogTarget::File(path) => Ok(Some((
            options.create(path).map_err(log_error)?,
            path.clone(),
        ))),
        LogTarget::Dir(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| {
                Error::Log(format!(
                    "{}: creating the log directory: {e}",
                    dir.display()
                ))
            })?;
            let name = file_name(description, now);
            let stem = name.trim_end_matches(".mcap");
            create_in_dir(dir, stem, &options)
                .map(Some)
                .map_err(log_error)
        }
    }
}

/// The run's metadata record: versions, what was asked and planned, the config, and
/// the context the plan does not say.
fn run_metadata(
    planned: &Planned,
    config: &Config,
    ctx: &RunContext<'_>,
    now: SystemTime,
    source: &str,
) -> RunMetadata {
    let versions = [
        ("deligrasp", env!("CARGO_PKG_VERSION")),
        ("deligrasp-log", deligrasp_log_version()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    RunMetadata {
        versions,
        started_utc: rfc3339(now),
        description: planned.description.clone(),
        verb: planned.verb.clone(),
        gripper: ctx.gripper.to_string(),
        strategy: planned.strategy.clone(),
        planner_variant: source.to_string(),
        planner_model: None,
        seed: ctx.seed,
        config: deligrasp_log::json::to_value(config).unwrap_or_default(),
        config_source: ctx
            .config_file
            .map_or("built-in defaults".into(), |p| p.display().to_string()),
        request: request_json(ctx.request),
        sim_object: (ctx.gripper == "sim").then(|| planned.sim_object.clone()),
        gripper_start_s: ctx.gripper_start_s,
        arm_lifts: ctx.arm_lifts,
    }
}

/// The request as the metadata records it; the overrides' fields sit beside the
/// others, as `replay --verify` reads them.
fn request_json(r: &GraspRequest) -> serde_json::Value {
    let mut request = serde_json::json!({
        "description": r.description,
        "verb": r.verb,
        "width_mm": r.width_mm,
        "width_uncertainty_mm": r.width_uncertainty_mm,
        "object": r.object,
        "strategy": r.strategy.name(),
    });
    if let (Some(fields), Ok(serde_json::Value::Object(overrides))) =
        (request.as_object_mut(), serde_json::to_value(r.overrides))
    {
        fields.extend(overrides);
    }
    request
}

fn log_error(e: LogError) -> Error {
    Error::Log(e.to_string())
}

/// A log that was finished: where it is and what the writer could not keep up with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FinishedLog {
    /// The file.
    pub path: PathBuf,
    /// Messages the writer thread fell behind on and dropped (0 normally).
    pub dropped_messages: u64,
}

impl RunLog {
    /// Creates the log file for `planned` and writes the metadata and the plan; `None`
    /// for [`LogTarget::Off`]. With `stop_on_failure`, a log that can no longer be
    /// written asks that request to stop the run ([`LogFailure::Stop`]).
    pub fn start(
        target: &LogTarget,
        stop_on_failure: Option<&StopRequest>,
        planned: &Planned,
        config: &Config,
        ctx: &RunContext<'_>,
    ) -> Result<Option<Self>, Error> {
        let now = SystemTime::now();
        let Some((recorder, path)) = open_recorder(
            target,
            stop_on_failure,
            ctx.mirror,
            &planned.description,
            now,
            config.controller.hold_s,
        )?
        else {
            return Ok(None);
        };
        let source = serde_json::to_value(planned.source)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        recorder.metadata(&run_metadata(planned, config, ctx, now, &source));
        recorder.plan(&PlanMessage {
            description: planned.description.clone(),
            verb: planned.verb.clone(),
            strategy: planned.strategy.clone(),
            source,
            estimates: planned.estimates.clone(),
            params: planned.params.clone(),
            catalog_id: planned.catalog_id,
            planner: None,
            warnings: Vec::new(),
        });
        recorder.log(
            LogLevel::Info,
            &format!(
                "grasp {:?} ({}), strategy {}, target {:.3} N",
                planned.description, planned.verb, planned.strategy, planned.params.target_force_n
            ),
            Some(0.0),
        );
        // Before anything moves: a disk that is already full is said now, not mid-grasp.
        recorder.sync().map_err(|e| abandon(&path, e))?;
        Ok(Some(Self { recorder, path }))
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The recorder (for the planner's prompt and response attachments).
    pub fn recorder(&self) -> &Recorder {
        &self.recorder
    }

    /// An observer that records the controller's commands, samples and steps.
    pub fn observer(&self) -> RecordingObserver<'_> {
        RecordingObserver::new(&self.recorder)
    }

    /// Why the file can no longer be written, once the writer has failed.
    pub fn failure(&self) -> Option<&str> {
        self.recorder.failure()
    }

    /// Records how the run ended and finishes the file. A file that could not be
    /// written whole is removed (it is not a run log anyone could open) and the error
    /// says so and why; a FIFO or device is left as it is.
    pub fn finish(self, result: &Result<GraspReport, Error>) -> Result<FinishedLog, Error> {
        let outcome = match result {
            Ok(report) => OutcomeMessage {
                t_s: Some(report.timings.total_s),
                report: Some(report.clone()),
                error: None,
                interrupted: false,
            },
            // The grasp ended, then the safe state was not reached: both are recorded.
            Err(e @ Error::NotLeftSafe { report, .. }) => OutcomeMessage {
                t_s: Some(report.timings.total_s),
                report: Some((**report).clone()),
                error: Some(e.to_string()),
                interrupted: false,
            },
            Err(e) => OutcomeMessage {
                t_s: None,
                report: None,
                error: Some(e.to_string()),
                interrupted: e.is_interrupted(),
            },
        };
        let text = match &outcome.report {
            Some(r) => format!("outcome {}", r.outcome.name()),
            None => format!("error: {}", outcome.error.as_deref().unwrap_or("")),
        };
        let level = if outcome.report.is_some() {
            LogLevel::Info
        } else {
            LogLevel::Error
        };
        self.recorder.log(level, &text, outcome.t_s);
        self.recorder.outcome(&outcome);
        match self.recorder.finish() {
            Ok(stats) => Ok(FinishedLog {
                path: self.path,
                dropped_messages: stats.dropped_messages,
            }),
            Err(e) => Err(abandon(&self.path, e)),
        }
    }
}

/// Gives up a log that cannot be written: the partial file at `path` is removed (a FIFO
/// or a device is left as it is), and the error says why and that it was.
fn abandon(path: &Path, e: LogError) -> Error {
    let removed = path.is_file() && std::fs::remove_file(path).is_ok();
    let what = if removed {
        "; the partial file was removed"
    } else {
        ""
    };
    Error::Log(format!("{e}{what}"))
}

fn deligrasp_log_version() -> &'static str {
    // The workspace shares one version.
    env!("CARGO_PKG_VERSION")
}

/// Where a MAGPIE's bus counters and servo faults stood before a run. The CLI opens the
/// port for each run and records from the default (zero) mark; a Python
/// `deligrasp.Magpie` serves many grasps, and the log of each holds only its own.
#[derive(Debug, Clone, Copy, Default)]
pub struct BusMark {
    counters: deligrasp_core::dynamixel::BusCounters,
    faults: usize,
}

impl BusMark {
    /// The mark now.
    pub fn of<T, C>(magpie: &deligrasp_core::magpie::Magpie<T, C>) -> Self
    where
        T: deligrasp_core::dynamixel::Transport,
        C: deligrasp_core::magpie::Clock,
    {
        Self {
            counters: magpie.counters(),
            faults: magpie.servo_faults().len(),
        }
    }
}

/// Records the bus counters and the servo faults of a run on a MAGPIE since `since` in
/// its log, so `deligrasp replay` shows them (the CLI and the Python bindings both call
/// this after a hardware run).
pub fn record_bus<T, C>(
    recorder: &Recorder,
    magpie: &deligrasp_core::magpie::Magpie<T, C>,
    port: &str,
    since: &BusMark,
) where
    T: deligrasp_core::dynamixel::Transport,
    C: deligrasp_core::magpie::Clock,
{
    let t_s = magpie.now_s();
    recorder.bus_counters(&deligrasp_log::messages::BusCountersMessage {
        t_s,
        port: port.to_string(),
        counters: magpie.counters().since(&since.counters),
    });
    for f in magpie.servo_faults().iter().skip(since.faults) {
        recorder.servo_error(&deligrasp_log::messages::ServoErrorMessage {
            t_s,
            device: format!("motor {} on {port}", f.id),
            error_flags: f.bits,
            detail: format!("{} (in reply to {})", f.flags, f.instruction),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_started_at_once_never_share_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let stem = "20261218T000000.000Z_raspberry";
        std::fs::write(dir.path().join(format!("{stem}.mcap")), b"an earlier run").unwrap();
        // Sixteen runs in the same millisecond, each creating its file at once.
        let paths: Vec<PathBuf> = std::thread::scope(|scope| {
            let workers: Vec<_> = (0..16)
                .map(|_| {
                    scope.spawn(|| {
                        let (recorder, path) =
                            create_in_dir(dir.path(), stem, &RecorderOptions::new()).unwrap();
                        recorder.finish().unwrap();
                        path
                    })
                })
                .collect();
            workers.into_iter().map(|w| w.join().unwrap()).collect()
        });
        let mut unique = paths.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), 16, "{paths:?}");
        assert!(!paths.contains(&dir.path().join(format!("{stem}.mcap"))));
        assert_eq!(
            std::fs::read(dir.path().join(format!("{stem}.mcap"))).unwrap(),
            b"an earlier run"
        );
        for path in &paths {
            assert!(
                deligrasp_log::Run::read_file(path).is_ok(),
                "{}",
                path.display()
            );
        }
    }
}
