//! The recorder: a writer thread fed by a bounded channel, so logging never blocks the
//! control loop.
//!
//! Messages on the hot path (commands, samples, steps, text events) are handed over with
//! `try_send`: when the channel is full they are counted as dropped, never waited for.
//! Everything else (plan, outcome, metadata, attachments) waits for room, since it is
//! written outside the loop. The writer thread compresses chunks with zstd and finishes
//! the current chunk at least every [`RecorderOptions::flush_interval`] (250 ms by
//! default), so a crash loses at most that much. [`Recorder::finish`] (or dropping the
//! recorder) writes the summary and closes the file.
//!
//! ```
//! use deligrasp_log::{Recorder, RecorderOptions, Run};
//! use deligrasp_core::{controller::Phase, GripperCommand};
//!
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("run.mcap");
//! let recorder = RecorderOptions::new().create(&path).unwrap();
//! recorder.command(Phase::Approach, &GripperCommand { aperture_mm: 22.0, force_limit_n: 0.15 }, 0.01);
//! let stats = recorder.finish().unwrap();
//! assert_eq!((stats.messages_written, stats.dropped_messages), (1, 0));
//! let run = Run::read_file(&path).unwrap();
//! assert_eq!(run.commands[0].aperture_mm, 22.0);
//! ```

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use deligrasp_core::arm::ArmSample;
use deligrasp_core::controller::{Phase, StepRecord};
use deligrasp_core::stop::StopRequest;
use deligrasp_core::{GripperCommand, GripperError, GripperState};
use serde::Serialize;

use crate::error::LogError;
use crate::handover;
use crate::messages::{
    topics, ArmMessage, BusCountersMessage, CommandMessage, FrameTransform, Log, LogLevel,
    OutcomeMessage, PlanMessage, PointCloud, RunMetadata, SampleMessage, ServoErrorMessage, Time,
    LLM_RESPONSE_ATTACHMENT, PROMPT_ATTACHMENT, RECORDER_METADATA, RUN_METADATA,
};
use crate::records::{Attachment, MessageHeader};
use crate::schema;
use crate::writer::{McapWriter, WriterOptions};

/// Longest a cold message (plan, outcome, attachment) waits for room in the channel.
const PUT_TIMEOUT: Duration = Duration::from_secs(2);
/// How often a waiting cold message tries again.
const PUT_POLL: Duration = Duration::from_millis(1);
/// Longest [`Recorder::sync`] waits for the writer to reach the file.
const SYNC_TIMEOUT: Duration = Duration::from_secs(5);
/// Longest [`Recorder::finish`] waits for the writer thread to write the summary and end.
const FINISH_TIMEOUT: Duration = Duration::from_secs(10);

/// How a [`Recorder`] writes: an options builder, as the mcap crate's `WriteOptions` is.
///
/// ```
/// use std::time::Duration;
/// let options = deligrasp_log::RecorderOptions::new()
///     .flush_interval(Duration::from_millis(100))
///     .channel_capacity(4096);
/// assert_eq!(options.get_flush_interval(), Duration::from_millis(100));
/// ```
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    mirror: Option<Mirror>,
    flush_interval: Duration,
    channel_capacity: usize,
    chunk_size_bytes: u64,
    compression_level: u32,
    start_unix_ns: Option<u64>,
    stop_on_failure: Option<StopRequest>,
}

/// Messages a grasp logs per second of its run, about: control samples and arm
/// readings (a simulated raspberry pick logs about 900 over 3.2 s).
pub const MESSAGES_PER_RUN_S: f64 = 300.0;

/// Fewest messages the channel holds however short the run.
pub const MIN_CHANNEL_CAPACITY: usize = 4096;

/// Most messages the channel holds however long the run.
pub const MAX_CHANNEL_CAPACITY: usize = 65_536;

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            mirror: None,
            flush_interval: Duration::from_millis(250),
            channel_capacity: MIN_CHANNEL_CAPACITY,
            chunk_size_bytes: 512 * 1024,
            compression_level: 1,
            start_unix_ns: None,
            stop_on_failure: None,
        }
    }
}

impl RecorderOptions {
    /// The defaults: flush every 250 ms, 4096 queued messages, 512 KiB chunks, each
    /// compressed in one call at zstd level 1 on the writer thread (a raspberry pick's
    /// log is 1 % larger than at level 3, for less CPU: BENCHMARKS.md), time zero taken
    /// when the recorder is created.
    pub fn new() -> Self {
        Self::default()
    }

    /// Also hand every message encoded on the caller's thread to `mirror` (see
    /// [`Mirror`]).
    pub fn mirror(mut self, mirror: Mirror) -> Self {
        self.mirror = Some(mirror);
        self
    }

    /// Longest time data may wait in an unfinished chunk (what a crash can lose).
    pub fn flush_interval(mut self, interval: Duration) -> Self {
        self.flush_interval = interval;
        self
    }

    /// The flush interval set.
    pub fn get_flush_interval(&self) -> Duration {
        self.flush_interval
    }

    /// How many messages may wait for the writer thread before new ones are dropped
    /// (memory is taken as messages wait, not for the whole capacity up front).
    pub fn channel_capacity(mut self, messages: usize) -> Self {
        self.channel_capacity = messages.max(1);
        self
    }

    /// The channel sized for a run of about `run_s` seconds: [`MESSAGES_PER_RUN_S`] a
    /// second, within [`MIN_CHANNEL_CAPACITY`]..=[`MAX_CHANNEL_CAPACITY`], so that a
    /// simulated run, which logs its whole run in a burst, drops nothing.
    ///
    /// ```
    /// let o = deligrasp_log::RecorderOptions::new().channel_sized_for_run_s(60.0);
    /// assert_eq!(o.get_channel_capacity(), 18_000);
    /// let short = deligrasp_log::RecorderOptions::new().channel_sized_for_run_s(3.0);
    /// assert_eq!(short.get_channel_capacity(), 4096);
    /// ```
    pub fn channel_sized_for_run_s(self, run_s: f64) -> Self {
        let wanted = (run_s.max(0.0) * MESSAGES_PER_RUN_S).ceil();
        let messages = if wanted.is_finite() {
            (wanted as usize).clamp(MIN_CHANNEL_CAPACITY, MAX_CHANNEL_CAPACITY)
        } else {
            MAX_CHANNEL_CAPACITY
        };
        self.channel_capacity(messages)
    }

    /// The channel capacity set, messages.
    pub fn get_channel_capacity(&self) -> usize {
        self.channel_capacity
    }

    /// Target uncompressed chunk size, bytes (a chunk is also finished at every flush).
    pub fn chunk_size_bytes(mut self, bytes: u64) -> Self {
        self.chunk_size_bytes = bytes.max(1024);
        self
    }

    /// zstd compression level (1 fastest, the default, .. 19 smallest).
    pub fn compression_level(mut self, level: u32) -> Self {
        self.compression_level = level.clamp(1, 19);
        self
    }

    /// Wall-clock time of gripper time zero, ns since the Unix epoch: message log times
    /// are this plus the gripper clock. Default: when the recorder is created.
    pub fn start_unix_ns(mut self, ns: u64) -> Self {
        self.start_unix_ns = Some(ns);
        self
    }

    /// When the file can no longer be written (a full disk, a lost network share), ask
    /// `stop` to stop the run with [`GripperError::Stopped`] naming the failure, so a
    /// grasp does not go on unrecorded. Without it the recorder only counts what it
    /// could not write and [`Recorder::failure`] says why.
    pub fn stop_on_failure(mut self, stop: StopRequest) -> Self {
        self.stop_on_failure = Some(stop);
        self
    }

    /// Creates `path`, which must not exist yet: a run log never overwrites a file
    /// ([`LogError::Exists`] if it does). An existing FIFO or character device is
    /// written to as a stream instead (a pipe to another process, `/dev/null`).
    pub fn create(self, path: &Path) -> Result<Recorder, LogError> {
        let file = create_new_or_stream(path)?;
        self.create_writer(BufWriter::with_capacity(64 * 1024, file), path)
    }

    /// Starts recording into `writer`, front to back (it need not seek); `name` names it
    /// in errors.
    pub fn create_writer<W: Write + Send + 'static>(
        self,
        writer: W,
        name: &Path,
    ) -> Result<Recorder, LogError> {
        let path = name.to_path_buf();
        let options = WriterOptions {
            chunk_size_bytes: usize::try_from(self.chunk_size_bytes).unwrap_or(usize::MAX),
            compression_level: i32::try_from(self.compression_level).unwrap_or(1),
            ..WriterOptions::default()
        };
        let mcap = McapWriter::new(writer, options).map_err(|e| LogError::Write {
            path: path.clone(),
            detail: e.to_string(),
        })?;
        let start_unix_ns = self.start_unix_ns.unwrap_or_else(unix_now_ns);
        let (tx, rx) = handover::channel(self.channel_capacity);
        let shared = Arc::new(Shared {
            stop_on_failure: self.stop_on_failure,
            ..Shared::default()
        });
        let thread_shared = Arc::clone(&shared);
        let thread_path = path.clone();
        let interval = self.flush_interval;
        let (done_tx, done) = mpsc::sync_channel(1);
        let thread = std::thread::Builder::new()
            .name("deligrasp-log".into())
            .spawn(move || {
                let writer = WriterThread::new(mcap, thread_path, interval, thread_shared);
                // Nobody waiting any more (finish timed out) is no error of the writer's.
                let _ = done_tx.send(writer.run(rx, start_unix_ns));
            })
            .map_err(|source| LogError::Io {
                path: path.clone(),
                action: "starting the log writer thread",
                source,
            })?;
        Ok(Recorder {
            tx: Some(tx),
            thread: Some(thread),
            done: Some(done),
            shared,
            path,
            start_unix_ns,
            mirror: self.mirror,
        })
    }
}

/// Where a recorder also hands the messages it encodes on the caller's thread: the plan,
/// the outcome, `/log`, perception's points and grasp pose, bus reports (not commands,
/// samples, steps or arm readings: those come from the controller's observer, which a
/// live view watches itself). It is called with the topic, the log time (ns since the
/// Unix epoch) and the bytes, exactly as the log stores them, before the message is
/// handed to the writer; it must not block.
///
/// ```
/// use std::sync::{Arc, Mutex};
/// use deligrasp_log::recorder::Mirror;
/// let seen = Arc::new(Mutex::new(Vec::new()));
/// let sink = Arc::clone(&seen);
/// let mirror = Mirror::new(move |topic, _log_time_ns, bytes| {
///     sink.lock().unwrap().push((topic.to_string(), bytes.len()));
/// });
/// let dir = tempfile::tempdir().unwrap();
/// let recorder = deligrasp_log::RecorderOptions::new().mirror(mirror)
///     .create(&dir.path().join("run.mcap")).unwrap();
/// recorder.log(deligrasp_log::messages::LogLevel::Info, "hello", Some(0.5));
/// recorder.finish().unwrap();
/// assert_eq!(seen.lock().unwrap()[0].0, "/log");
/// ```
#[derive(Clone)]
pub struct Mirror(Arc<MirrorFn>);

/// What a [`Mirror`] calls: topic, log time (ns), bytes.
type MirrorFn = dyn Fn(&str, u64, &[u8]) + Send + Sync;

impl Mirror {
    /// A mirror that calls `f(topic, log_time_ns, bytes)`.
    pub fn new(f: impl Fn(&str, u64, &[u8]) + Send + Sync + 'static) -> Self {
        Self(Arc::new(f))
    }
}

impl std::fmt::Debug for Mirror {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Mirror(..)")
    }
}

/// Nanoseconds since the Unix epoch, now.
pub fn unix_now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// What a recorder did, returned by [`Recorder::finish`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
pub struct RecorderStats {
    /// Messages written to the file.
    pub messages_written: u64,
    /// Messages dropped because the channel was full (or the writer had failed).
    pub dropped_messages: u64,
    /// Chunks finished by the periodic flush.
    pub flushes: u64,
}

/// Opens `path` for a new log: created if absent, refused if it is a file already,
/// opened for writing if it is a FIFO or a character device.
fn create_new_or_stream(path: &Path) -> Result<File, LogError> {
    let io = |source| LogError::Io {
        path: path.to_path_buf(),
        action: "creating the log",
        source,
    };
    match OpenOptions::new().write(true).create_new(true).open(path) {
        Ok(file) => Ok(file),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            let kind = std::fs::metadata(path).map_err(io)?.file_type();
            if is_stream(&kind) {
                open_stream(path, &kind).map_err(io)
            } else {
                Err(LogError::Exists {
                    path: path.to_path_buf(),
                })
            }
        }
        Err(e) => Err(io(e)),
    }
}

/// Opens an existing FIFO or device for writing. A FIFO nobody reads is refused at once
/// (opening it would wait for a reader forever); once open, it is written to blocking.
#[cfg(unix)]
fn open_stream(path: &Path, kind: &std::fs::FileType) -> std::io::Result<File> {
    use nix::fcntl::{fcntl, FcntlArg, OFlag};
    use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
    use std::os::unix::io::AsRawFd;
    if !kind.is_fifo() {
        return OpenOptions::new().write(true).open(path);
    }
    let file = OpenOptions::new()
        .write(true)
        .custom_flags(OFlag::O_NONBLOCK.bits())
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(code) if code == nix::errno::Errno::ENXIO as i32 => std::io::Error::new(
                e.kind(),
                "a FIFO that no process is reading (start its reader first)",
            ),
            _ => e,
        })?;
    let fd = file.as_raw_fd();
    let flags = fcntl(fd, FcntlArg::F_GETFL).map_err(std::io::Error::from)?;
    let blocking = OFlag::from_bits_truncate(flags).difference(OFlag::O_NONBLOCK);
    fcntl(fd, FcntlArg::F_SETFL(blocking)).map_err(std::io::Error::from)?;
    Ok(file)
}

#[cfg(not(unix))]
fn open_stream(path: &Path, _kind: &std::fs::FileType) -> std::io::Result<File> {
    OpenOptions::new().write(true).open(path)
}

#[cfg(unix)]
fn is_stream(kind: &std::fs::FileType) -> bool {
    use std::os::unix::fs::FileTypeExt;
    kind.is_fifo() || kind.is_char_device()
}

#[cfg(not(unix))]
fn is_stream(_kind: &std::fs::FileType) -> bool {
    false
}

#[derive(Debug, Default)]
struct Shared {
    dropped: AtomicU64,
    /// Times the writer thread waited for items (it should wait, not spin, when idle).
    waits: AtomicU64,
    /// Why the file can no longer be written, set once by the writer thread.
    failure: OnceLock<String>,
    stop_on_failure: Option<StopRequest>,
}

impl Shared {
    fn failed(&self, detail: &str) {
        if self.failure.set(detail.to_string()).is_ok() {
            if let Some(stop) = &self.stop_on_failure {
                stop.request(GripperError::Stopped(format!(
                    "the run log could not be written: {detail}"
                )));
            }
        }
    }
}

/// A channel of the log: its topic and schema (the live sink serves the same ones).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Channel {
    Plan,
    Command,
    Sample,
    Step,
    Outcome,
    BusCounters,
    ServoError,
    Log,
    Points,
    Transform,
    Arm,
}

impl Channel {
    /// Every channel, in the order the live server advertises them.
    pub(crate) const ALL: [Channel; 11] = [
        Self::Plan,
        Self::Command,
        Self::Sample,
        Self::Step,
        Self::Outcome,
        Self::BusCounters,
        Self::ServoError,
        Self::Log,
        Self::Points,
        Self::Transform,
        Self::Arm,
    ];
    pub(crate) const COUNT: usize = Self::ALL.len();

    pub(crate) fn topic_and_schema(self) -> (&'static str, &'static str) {
        match self {
            Self::Plan => (topics::PLAN, schema::PLAN),
            Self::Command => (topics::COMMAND, schema::COMMAND),
            Self::Sample => (topics::SAMPLE, schema::SAMPLE),
            Self::Step => (topics::STEP, schema::STEP),
            Self::Outcome => (topics::OUTCOME, schema::OUTCOME),
            Self::BusCounters => (topics::BUS_COUNTERS, schema::BUS_COUNTERS),
            Self::ServoError => (topics::SERVO_ERROR, schema::SERVO_ERROR),
            Self::Log => (topics::LOG, schema::LOG),
            Self::Points => (topics::POINTS, schema::POINT_CLOUD),
            Self::Transform => (topics::TF, schema::FRAME_TRANSFORM),
            Self::Arm => (topics::ARM, schema::ARM),
        }
    }
}

/// A message's content before it is encoded: hot messages are encoded on the writer
/// thread, off the control loop.
pub(crate) enum Payload {
    Command(CommandMessage),
    Sample(SampleMessage),
    Step(StepRecord),
    Arm(ArmMessage),
    /// The tool's pose of an arm reading, stamped with the reading's log time.
    ToolPose(ArmMessage, Time),
    /// Already encoded (cold messages, encoded on the caller's thread).
    Json(Vec<u8>),
}

impl Payload {
    /// Appends the message's bytes as the log stores them to `out` (one encoding for
    /// the file and the live sink, so both carry the same bytes).
    pub(crate) fn append_to(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        match self {
            Self::Command(m) => crate::json::append(out, m),
            Self::Sample(m) => crate::json::append(out, m),
            Self::Step(m) => crate::json::append(out, m),
            Self::Arm(m) => crate::json::append_outgoing(out, m),
            Self::ToolPose(m, stamp) => crate::json::append_outgoing(out, &m.tool_pose(*stamp)),
            Self::Json(bytes) => {
                out.extend_from_slice(bytes);
                Ok(())
            }
        }
    }

    /// The message's bytes as the log stores them (for the live sink, which serves
    /// each message on its own).
    #[cfg(feature = "live")]
    pub(crate) fn encode(self) -> Result<Vec<u8>, serde_json::Error> {
        match self {
            Self::Json(bytes) => Ok(bytes),
            other => {
                let mut out = Vec::with_capacity(256);
                other.append_to(&mut out)?;
                Ok(out)
            }
        }
    }
}

/// A reading of the arm as the log stores it: the reading on `/arm/state` and the
/// tool's pose on `/tf`, both at gripper time `sample.t_s`; `timestamp` is the pose's
/// stamp (the reading's log time).
pub(crate) fn arm_payloads(
    phase: Phase,
    sample: &ArmSample,
    timestamp: Time,
) -> [(Channel, Payload); 2] {
    let message = ArmMessage::new(phase, sample);
    [
        (Channel::Arm, Payload::Arm(message)),
        (Channel::Transform, Payload::ToolPose(message, timestamp)),
    ]
}

enum Item {
    Message {
        channel: Channel,
        /// Gripper clock, s; `None`: no better time than "now".
        t_s: Option<f64>,
        payload: Payload,
    },
    Metadata {
        name: String,
        map: BTreeMap<String, String>,
    },
    Attachment {
        name: String,
        media_type: String,
        data: Vec<u8>,
    },
    Flush,
    /// Flush to the file, then answer: the caller waits to learn whether it can write.
    Sync(SyncSender<()>),
}

/// A run being recorded. Cheap to call from the control loop: see the
/// [module docs](self). Finish it with [`Recorder::finish`]; dropping it finishes too.
#[derive(Debug)]
pub struct Recorder {
    tx: Option<handover::Sender<Item>>,
    thread: Option<JoinHandle<()>>,
    /// What the writer thread ended with, sent as it ends.
    done: Option<mpsc::Receiver<Result<RecorderStats, LogError>>>,
    shared: Arc<Shared>,
    path: PathBuf,
    start_unix_ns: u64,
    mirror: Option<Mirror>,
}

impl Recorder {
    /// The file (or name) being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Wall-clock time of gripper time zero, ns since the Unix epoch.
    pub fn start_unix_ns(&self) -> u64 {
        self.start_unix_ns
    }

    /// Messages dropped so far because the channel was full.
    pub fn dropped_messages(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Why the file can no longer be written (with the operating system's reason), once
    /// the writer has failed; `None` while all is well. The writer notices a failure when
    /// it next writes to the file: at the latest one flush interval after it happens.
    pub fn failure(&self) -> Option<&str> {
        self.shared.failure.get().map(String::as_str)
    }

    /// Hands `item` over without waiting; counts it as dropped if there is no room.
    fn offer(&self, item: Item) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(item) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                self.shared.dropped.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => self.writer_gone(),
        }
    }

    /// Hands `item` over, waiting for room (for what is written outside the loop), for
    /// at most [`PUT_TIMEOUT`]: a writer that takes nothing for that long is stuck (a
    /// FIFO whose reader stopped reading), which is a log failure.
    fn put(&self, item: Item) {
        let Some(tx) = &self.tx else { return };
        let started = Instant::now();
        let mut item = item;
        loop {
            match tx.try_send(item) {
                Ok(()) => return,
                Err(TrySendError::Disconnected(_)) => return self.writer_gone(),
                Err(TrySendError::Full(back)) if started.elapsed() < PUT_TIMEOUT => {
                    item = back;
                    std::thread::sleep(PUT_POLL);
                }
                Err(TrySendError::Full(_)) => {
                    self.shared.dropped.fetch_add(1, Ordering::Relaxed);
                    self.shared.failed(&format!(
                        "the log writer took nothing for {} s (a reader that stopped reading?)",
                        PUT_TIMEOUT.as_secs()
                    ));
                    return;
                }
            }
        }
    }

    /// The writer thread has ended before the recorder (it panicked): nothing more can
    /// be written, which is a log failure.
    fn writer_gone(&self) {
        self.shared.dropped.fetch_add(1, Ordering::Relaxed);
        self.shared.failed("the log writer thread stopped");
    }

    fn put_json<T: Serialize>(&self, channel: Channel, t_s: Option<f64>, value: &T, wait: bool) {
        let bytes = crate::json::outgoing_vec(value);
        let mut t_s = t_s;
        if let (Some(mirror), Ok(bytes)) = (&self.mirror, &bytes) {
            // Without a gripper time the message is stamped now, here, so that the
            // mirror and the log carry the same log time.
            let t = t_s
                .unwrap_or_else(|| unix_now_ns().saturating_sub(self.start_unix_ns) as f64 * 1e-9);
            t_s = Some(t);
            (mirror.0)(channel.topic_and_schema().0, self.log_time_ns(t_s), bytes);
        }
        self.put_encoded(channel, t_s, bytes, wait);
    }

    /// Hands over a message already encoded (waiting for room if `wait`), or counts one
    /// that could not be encoded as dropped.
    fn put_encoded(
        &self,
        channel: Channel,
        t_s: Option<f64>,
        bytes: Result<Vec<u8>, serde_json::Error>,
        wait: bool,
    ) {
        match bytes {
            Ok(bytes) => {
                let item = Item::Message {
                    channel,
                    t_s,
                    payload: Payload::Json(bytes),
                };
                if wait {
                    self.put(item)
                } else {
                    self.offer(item)
                }
            }
            Err(_) => {
                self.shared.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// A gripper command sent in `phase`, at gripper time `t_s` (s). Never blocks.
    pub fn command(&self, phase: Phase, command: &GripperCommand, t_s: f64) {
        self.offer(Item::Message {
            channel: Channel::Command,
            t_s: Some(t_s),
            payload: Payload::Command(CommandMessage::new(phase, command, t_s)),
        });
    }

    /// A sensor sample read in `phase`. Never blocks.
    pub fn sample(&self, phase: Phase, state: &GripperState) {
        self.sample_message(SampleMessage::new(phase, state));
    }

    /// A sensor sample with raw servo readings. Never blocks.
    pub fn sample_message(&self, sample: SampleMessage) {
        self.offer(Item::Message {
            channel: Channel::Sample,
            t_s: Some(sample.t_s),
            payload: Payload::Sample(sample),
        });
    }

    /// A controller step. Never blocks.
    pub fn step(&self, step: &StepRecord) {
        self.offer(Item::Message {
            channel: Channel::Step,
            t_s: Some(step.t_s),
            payload: Payload::Step(*step),
        });
    }

    /// The plan (once, before the grasp).
    pub fn plan(&self, plan: &PlanMessage) {
        self.put_json(Channel::Plan, Some(0.0), plan, true);
    }

    /// How the run ended (once, after the grasp).
    pub fn outcome(&self, outcome: &OutcomeMessage) {
        self.put_json(Channel::Outcome, outcome.t_s, outcome, true);
    }

    /// Bus statistics of the real gripper. Never blocks.
    pub fn bus_counters(&self, counters: &BusCountersMessage) {
        self.put_json(Channel::BusCounters, Some(counters.t_s), counters, false);
    }

    /// A servo error report. Never blocks.
    pub fn servo_error(&self, error: &ServoErrorMessage) {
        self.put_json(Channel::ServoError, Some(error.t_s), error, false);
    }

    /// A text event at gripper time `t_s` (s), or "now" if `None`, as `foxglove.Log`.
    /// Never blocks.
    pub fn log(&self, level: LogLevel, message: &str, t_s: Option<f64>) {
        let log = Log {
            timestamp: Time::from_unix_ns(self.log_time_ns(t_s)),
            level: level as u8,
            message: message.to_string(),
            name: "deligrasp".into(),
            file: String::new(),
            line: 0,
        };
        self.put_json(Channel::Log, t_s, &log, false);
    }

    /// The object's points as `foxglove.PointCloud` (build one with
    /// [`PointCloud::from_xyz`]).
    pub fn point_cloud(&self, cloud: &PointCloud) {
        self.put_json(Channel::Points, None, cloud, true);
    }

    /// The grasp pose as `foxglove.FrameTransform`.
    pub fn grasp_pose(&self, transform: &FrameTransform) {
        self.put_json(Channel::Transform, None, transform, true);
    }

    /// A reading of the arm in `phase`, and the tool's pose then on `/tf`. Never blocks.
    pub fn arm(&self, phase: Phase, sample: &ArmSample) {
        let timestamp = Time::from_unix_ns(self.log_time_ns(Some(sample.t_s)));
        for (channel, payload) in arm_payloads(phase, sample, timestamp) {
            self.offer(Item::Message {
                channel,
                t_s: Some(sample.t_s),
                payload,
            });
        }
    }

    /// The run's metadata record (`deligrasp.run`); secrets are redacted.
    pub fn metadata(&self, metadata: &RunMetadata) {
        self.put(Item::Metadata {
            name: RUN_METADATA.to_string(),
            map: crate::redact::map(metadata.to_map()),
        });
    }

    /// Any metadata record.
    pub fn metadata_map(&self, name: &str, map: BTreeMap<String, String>) {
        self.put(Item::Metadata {
            name: name.to_string(),
            map: crate::redact::map(map),
        });
    }

    /// The rendered prompt sent to the LLM, as the attachment `prompt.txt`.
    pub fn attach_prompt(&self, prompt: &str) {
        self.attach(PROMPT_ATTACHMENT, "text/plain", prompt.as_bytes().to_vec());
    }

    /// The raw LLM response, as the attachment `llm_response.txt`.
    pub fn attach_llm_response(&self, response: &str) {
        self.attach(
            LLM_RESPONSE_ATTACHMENT,
            "text/plain",
            response.as_bytes().to_vec(),
        );
    }

    /// Any attachment.
    pub fn attach(&self, name: &str, media_type: &str, data: Vec<u8>) {
        self.put(Item::Attachment {
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: crate::redact::bytes(data),
        });
    }

    /// Asks the writer to finish the current chunk now (it also does so every flush
    /// interval). Never blocks.
    pub fn flush(&self) {
        self.offer(Item::Flush);
    }

    /// Writes everything handed over so far through to the file and waits for it: `Err`
    /// naming the operating system's reason if the file cannot be written. Call it before
    /// anything moves, so a full disk stops a run before it starts rather than mid-grasp.
    pub fn sync(&self) -> Result<(), LogError> {
        let gone = |detail: &str| LogError::WriterGone {
            path: self.path.clone(),
            detail: detail.to_string(),
        };
        let tx = self.tx.as_ref().ok_or_else(|| gone("already finished"))?;
        let (ack_tx, ack_rx) = mpsc::sync_channel(1);
        tx.send(Item::Sync(ack_tx))
            .map_err(|_| gone("the writer thread has stopped"))?;
        match ack_rx.recv_timeout(SYNC_TIMEOUT) {
            Ok(()) => {}
            Err(RecvTimeoutError::Timeout) => {
                let why = format!(
                    "the log could not be written through within {} s (a reader that \
                     stopped reading?)",
                    SYNC_TIMEOUT.as_secs()
                );
                self.shared.failed(&why);
                return Err(gone(&why));
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(gone("the writer thread has stopped"))
            }
        }
        match self.failure() {
            Some(detail) => Err(LogError::Write {
                path: self.path.clone(),
                detail: detail.to_string(),
            }),
            None => Ok(()),
        }
    }

    fn log_time_ns(&self, t_s: Option<f64>) -> u64 {
        log_time_ns(self.start_unix_ns, t_s).unwrap_or_else(unix_now_ns)
    }

    /// Writes the summary and closes the file; returns what was written and dropped.
    pub fn finish(mut self) -> Result<RecorderStats, LogError> {
        self.close()
    }

    /// Asks the writer to finish and waits for it, for at most [`FINISH_TIMEOUT`]: a
    /// writer stuck on a file that takes nothing (a FIFO whose reader stopped) is left
    /// behind rather than waited for forever.
    fn close(&mut self) -> Result<RecorderStats, LogError> {
        let gone = |detail: &str| LogError::WriterGone {
            path: self.path.clone(),
            detail: detail.to_string(),
        };
        // With the only sender gone, the writer takes what is queued, then finishes.
        drop(self.tx.take());
        let thread = self.thread.take();
        let Some(done) = self.done.take() else {
            return Err(gone("already finished"));
        };
        match done.recv_timeout(FINISH_TIMEOUT) {
            Ok(result) => {
                if let Some(thread) = thread {
                    let _ = thread.join();
                }
                result
            }
            Err(RecvTimeoutError::Timeout) => Err(gone(&format!(
                "it did not finish within {} s (a reader that stopped reading?)",
                FINISH_TIMEOUT.as_secs()
            ))),
            Err(RecvTimeoutError::Disconnected) => Err(gone("the writer thread panicked")),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.close();
        }
    }
}

/// The log time of a message at gripper time `t_s` (s) in a run whose gripper time zero
/// was `start_unix_ns`; `None` when `t_s` is no time (the caller uses "now").
pub(crate) fn log_time_ns(start_unix_ns: u64, t_s: Option<f64>) -> Option<u64> {
    let t_s = t_s.filter(|t| t.is_finite() && *t >= 0.0)?;
    Some(start_unix_ns.saturating_add((t_s * 1e9).round() as u64))
}

struct WriterThread<W: Write> {
    mcap: McapWriter<W>,
    path: PathBuf,
    interval: Duration,
    shared: Arc<Shared>,
    channel_ids: [Option<u16>; Channel::COUNT],
    sequences: [u32; Channel::COUNT],
    last_log_time_ns: u64,
    stats: RecorderStats,
    error: Option<LogError>,
    dirty: bool,
}

impl<W: Write> WriterThread<W> {
    fn new(mcap: McapWriter<W>, path: PathBuf, interval: Duration, shared: Arc<Shared>) -> Self {
        Self {
            mcap,
            path,
            interval,
            shared,
            channel_ids: [None; Channel::COUNT],
            sequences: [0; Channel::COUNT],
            last_log_time_ns: 0,
            stats: RecorderStats::default(),
            error: None,
            dirty: false,
        }
    }

    fn fail(&mut self, e: std::io::Error) {
        if self.error.is_none() {
            let detail = e.to_string();
            self.shared.failed(&detail);
            self.error = Some(LogError::Write {
                path: self.path.clone(),
                detail,
            });
        }
    }

    fn run(
        mut self,
        mut rx: handover::Receiver<Item>,
        start_unix_ns: u64,
    ) -> Result<RecorderStats, LogError> {
        self.last_log_time_ns = start_unix_ns;
        let mut last_flush = Instant::now();
        loop {
            // The flush deadline is checked between batches, not per item: a batch is
            // written in well under a millisecond, and reading the clock for each of a
            // run's thousand messages was a twentieth of this thread's time.
            let item = match rx.next_taken() {
                Some(item) => item,
                None => {
                    // Clean or not, the deadline moves on (flush does nothing to a clean
                    // log but restart the clock): a clean writer past its deadline would
                    // otherwise wait zero time, over and over, spinning on a core.
                    if last_flush.elapsed() >= self.interval {
                        self.flush(&mut last_flush);
                    }
                    self.shared.waits.fetch_add(1, Ordering::Relaxed);
                    let wait = self.interval.saturating_sub(last_flush.elapsed());
                    match rx.recv_timeout(wait) {
                        Ok(item) => item,
                        Err(RecvTimeoutError::Timeout) => continue,
                        Err(RecvTimeoutError::Disconnected) => break,
                    }
                }
            };
            match item {
                Item::Flush => self.flush(&mut last_flush),
                Item::Sync(ack) => {
                    self.flush(&mut last_flush);
                    let _ = ack.send(());
                }
                item => self.write(item, start_unix_ns),
            }
        }
        self.stats.dropped_messages = self.shared.dropped.load(Ordering::Relaxed);
        if self.error.is_none() {
            if let Err(e) = self.finish() {
                self.fail(e);
            }
        }
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.stats),
        }
    }

    /// The recorder's own metadata record, then the summary.
    fn finish(&mut self) -> std::io::Result<()> {
        let stats = self.stats;
        let map = BTreeMap::from([
            (
                "messages_written".to_string(),
                stats.messages_written.to_string(),
            ),
            (
                "dropped_messages".to_string(),
                stats.dropped_messages.to_string(),
            ),
        ]);
        self.mcap.metadata(RECORDER_METADATA, &map)?;
        self.mcap.finish()
    }

    fn flush(&mut self, last_flush: &mut Instant) {
        *last_flush = Instant::now();
        if !self.dirty || self.error.is_some() {
            return;
        }
        self.dirty = false;
        self.stats.flushes += 1;
        if let Err(e) = self.mcap.flush() {
            self.fail(e);
        }
    }

    fn channel_id(&mut self, channel: Channel) -> std::io::Result<u16> {
        if let Some(id) = self.channel_ids[channel as usize] {
            return Ok(id);
        }
        let (topic, name) = channel.topic_and_schema();
        let text = schema::schema_json(name).unwrap_or_default();
        let schema_id = self.mcap.add_schema(name, "jsonschema", text.as_bytes())?;
        let id = self.mcap.add_channel(schema_id, topic, "json")?;
        self.channel_ids[channel as usize] = Some(id);
        Ok(id)
    }

    fn write(&mut self, item: Item, start_unix_ns: u64) {
        if self.error.is_some() {
            // The file is broken; count what cannot be written and keep draining.
            if matches!(item, Item::Message { .. }) {
                self.shared.dropped.fetch_add(1, Ordering::Relaxed);
            }
            return;
        }
        let result = match item {
            Item::Message {
                channel,
                t_s,
                payload,
            } => self.write_message(channel, t_s, &payload, start_unix_ns),
            Item::Metadata { name, map } => self.mcap.metadata(&name, &map),
            Item::Attachment {
                name,
                media_type,
                data,
            } => self.mcap.attachment(&Attachment {
                log_time_ns: self.last_log_time_ns,
                create_time_ns: unix_now_ns(),
                name: &name,
                media_type: &media_type,
                data: &data,
            }),
            Item::Flush | Item::Sync(_) => Ok(()),
        };
        self.dirty = true;
        if let Err(e) = result {
            self.fail(e);
        }
    }

    /// Encodes `payload` straight into the open chunk; one that cannot be encoded is
    /// counted as dropped.
    fn write_message(
        &mut self,
        channel: Channel,
        t_s: Option<f64>,
        payload: &Payload,
        start_unix_ns: u64,
    ) -> std::io::Result<()> {
        let log_time_ns = log_time_ns(start_unix_ns, t_s)
            .unwrap_or_else(|| unix_now_ns().max(self.last_log_time_ns));
        self.last_log_time_ns = self.last_log_time_ns.max(log_time_ns);
        let channel_id = self.channel_id(channel)?;
        let sequence = self.sequences[channel as usize].wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time_ns,
        };
        if self
            .mcap
            .message(&header, |out| payload.append_to(out).is_ok())?
        {
            self.sequences[channel as usize] = sequence;
            self.stats.messages_written += 1;
        } else {
            self.shared.dropped.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{self, Cursor};

    /// A file system that is full: every write fails as a full disk does.
    struct FullDisk;

    impl Write for FullDisk {
        fn write(&mut self, _buf: &[u8]) -> io::Result<usize> {
            Err(io::Error::from_raw_os_error(28))
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    use crate::writer::FillsUp;

    #[test]
    fn the_mirror_sees_each_cold_message_with_the_logs_bytes_and_log_time() {
        type Seen = Vec<(String, u64, Vec<u8>)>;
        let seen: Arc<std::sync::Mutex<Seen>> = Arc::default();
        let sink = Arc::clone(&seen);
        let mirror = Mirror::new(move |topic, log_time, bytes| {
            let mut seen = sink.lock().unwrap();
            seen.push((topic.to_string(), log_time, bytes.to_vec()));
        });
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let recorder = RecorderOptions::new().mirror(mirror).create(&path).unwrap();
        recorder.log(LogLevel::Info, "at a gripper time", Some(0.25));
        // No gripper time: stamped once, for the mirror and the log alike.
        let cloud = PointCloud::from_xyz(
            Time::from_unix_ns(unix_now_ns()),
            "camera",
            &[[0.0, 0.0, 0.3]],
        );
        recorder.point_cloud(&cloud);
        // The loop's messages are the observer's to serve, not the mirror's.
        recorder.sample(
            Phase::Close,
            &GripperState {
                t_s: 0.5,
                aperture_mm: 20.0,
                finger_force_n: [0.1, 0.1],
                contact_force_n: 0.2,
                force_limit_n: 0.3,
                moving: false,
            },
        );
        recorder.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let recording = crate::Recording::from_bytes(&bytes, &path).unwrap();
        let logged: Seen = recording
            .messages
            .iter()
            .map(|m| {
                let topic = recording.channels[m.channel].topic.clone();
                (topic, m.log_time_ns, m.data.clone())
            })
            .filter(|(topic, ..)| topic != topics::SAMPLE)
            .collect();
        assert_eq!(recording.messages.len(), 3);
        assert_eq!(*seen.lock().unwrap(), logged);
    }

    #[test]
    fn a_full_disk_at_the_start_names_the_os_error() {
        let recorder = RecorderOptions::new().create_writer(FullDisk, Path::new("full.mcap"));
        // The header goes out when the writer is created, or at the latest at the end.
        let err = match recorder {
            Ok(r) => {
                r.flush();
                r.finish().unwrap_err()
            }
            Err(e) => e,
        };
        let text = err.to_string();
        assert!(text.contains("No space left on device"), "{text}");
        assert!(text.contains("full.mcap"), "{text}");
    }

    #[test]
    fn a_failure_mid_run_is_reported_and_stops_the_run() {
        let stop = StopRequest::new();
        let recorder = RecorderOptions::new()
            .stop_on_failure(stop.clone())
            .create_writer(FillsUp { room: 4096 }, Path::new("run.mcap"))
            .unwrap();
        assert!(recorder.failure().is_none());
        let command = GripperCommand {
            aperture_mm: 20.0,
            force_limit_n: 1.0,
        };
        for i in 0..2000 {
            recorder.command(Phase::Close, &command, f64::from(i) * 0.001);
        }
        recorder.flush();
        let err = recorder.finish().unwrap_err().to_string();
        assert!(err.contains("No space left on device"), "{err}");
        match stop.reason() {
            Some(GripperError::Stopped(why)) => {
                assert!(
                    why.contains("run log") && why.contains("No space left"),
                    "{why}"
                )
            }
            other => panic!("no stop requested: {other:?}"),
        }
    }

    #[test]
    fn sync_tells_at_once_that_the_disk_is_full() {
        let stop = StopRequest::new();
        let recorder = RecorderOptions::new()
            .stop_on_failure(stop.clone())
            .create_writer(FillsUp { room: 512 }, Path::new("run.mcap"))
            .unwrap();
        recorder.attach("prompt.txt", "text/plain", vec![b'x'; 4096]);
        let err = recorder.sync().unwrap_err().to_string();
        assert!(err.contains("No space left on device"), "{err}");
        assert!(stop.is_requested());
        let ok = RecorderOptions::new()
            .create_writer(Cursor::new(Vec::new()), Path::new("fine.mcap"))
            .unwrap();
        assert!(ok.sync().is_ok());
    }

    #[test]
    fn an_idle_writer_waits_for_its_deadline_and_does_not_spin() {
        let dir = tempfile::tempdir().unwrap();
        let options = RecorderOptions::new().flush_interval(Duration::from_millis(50));
        let recorder = options.create(&dir.path().join("idle.mcap")).unwrap();
        recorder.log(LogLevel::Info, "then nothing", Some(0.0));
        recorder.sync().unwrap();
        std::thread::sleep(Duration::from_millis(600));
        // About one wait per 50 ms interval; a writer spinning on a zero wait makes
        // hundreds of thousands in that time.
        let waits = recorder.shared.waits.load(Ordering::Relaxed);
        assert!(waits < 100, "{waits} waits in 600 ms");
        recorder.finish().unwrap();
    }

    #[test]
    fn a_log_never_overwrites_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        std::fs::write(&path, b"an earlier run").unwrap();
        let err = RecorderOptions::new().create(&path).unwrap_err();
        assert!(matches!(err, LogError::Exists { .. }), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), b"an earlier run");
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_nobody_reads_is_refused_at_once_not_waited_on() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("log.fifo");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let err = RecorderOptions::new()
            .create(&fifo)
            .unwrap_err()
            .to_string();
        assert!(err.contains("no process is reading"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn a_character_device_is_written_as_a_stream() {
        let recorder = RecorderOptions::new()
            .create(Path::new("/dev/null"))
            .unwrap();
        assert!(recorder.finish().is_ok());
    }
}
