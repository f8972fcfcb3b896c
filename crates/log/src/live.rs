//! A run served live to Foxglove over its WebSocket protocol (feature `live`).
//!
//! [`LiveServer`] serves a run on the same topics, with the same schema names, schema
//! JSON and message bytes, at the same log times as its MCAP log, so one Foxglove layout
//! shows both: the controller's commands, samples, steps and arm readings as one more
//! observer of the pipeline ([`LiveServer::observer`]), next to the recorder, and what
//! the recorder encodes itself (the plan, the outcome, `/log`, perception) through the
//! recorder's mirror ([`LiveServer::mirror`]). A
//! recorded run is served again by [`LiveServer::for_recording`] and
//! [`LiveServer::play`]: every channel of the log, each message at its recorded log time,
//! paced as it was recorded (or faster, or slower).
//!
//! The control loop never waits for a viewer, nor does a viewer's work on its thread:
//! the observer only checks that someone subscribes and hands the message, unencoded, to
//! the server's forwarder thread (through the recorder's batching hand-over, at most
//! [`CLIENT_BACKLOG`] waiting, the newest dropped and counted beyond that); the forwarder
//! encodes it and logs it to foxglove, whose bounded per-client queue drops the oldest
//! message when a client falls behind. With no client subscribed to a topic, nothing is
//! encoded for it at all.
//!
//! ```no_run
//! use std::time::Duration;
//! use deligrasp_log::live::LiveServer;
//!
//! let server = LiveServer::start("127.0.0.1:8765".parse().unwrap()).unwrap();
//! // Let a viewer started first see the whole run.
//! server.wait_for_subscriber(Duration::from_secs(10), &|| false);
//! let mut observer = server.observer(deligrasp_log::recorder::unix_now_ns());
//! // ... run the grasp with `observer` (teed with the recorder's) ...
//! server.stop();
//! ```

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use deligrasp_core::arm::ArmSample;
use deligrasp_core::controller::{Observer, Phase, StepRecord};
use deligrasp_core::{GripperCommand, GripperState};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use crate::handover;
use crate::messages::{topics, CommandMessage, EmulatorMessage, SampleMessage, Time};
use crate::recorder::{arm_payloads, log_time_ns, unix_now_ns, Channel, Mirror, Payload};
use crate::recording::Recording;
use crate::schema;

/// Messages each client may have waiting before the oldest are dropped. A simulated
/// grasp logs its whole run in a burst far faster than real time (a raspberry pick is
/// about 900 messages): the foxglove default, 1024, would drop some of a long one.
pub const CLIENT_BACKLOG: usize = 16_384;

/// How long [`LiveServer::stop`] lets queued messages reach connected clients first:
/// stopping the foxglove server drops what its queues still hold.
pub const DRAIN: Duration = Duration::from_millis(300);

/// How long [`LiveServer::wait_for_subscriber`] goes on waiting after the first
/// subscription: a viewer subscribes to each of its panels' topics in turn, and the
/// grasp should not start between the first and the last.
pub const SETTLE: Duration = Duration::from_millis(200);

/// Longest a message waits for the forwarder short of a batch: the live view's added
/// delay.
const FORWARD_WAIT: Duration = Duration::from_millis(10);

/// How often a wait ([`LiveServer::wait_for_subscriber`], [`sleep_unless`]) asks
/// whether to give up.
const WAIT_POLL: Duration = Duration::from_millis(50);

/// Fastest and slowest a recording may be played ([`LiveServer::play`]): 1000 times
/// faster plays a minute's run in 60 ms; a thousandth of the speed is already a
/// still picture.
pub const SPEEDS: std::ops::RangeInclusive<f64> = 0.001..=1000.0;

/// The channels served: every channel of the log ([`Channel::ALL`]). The controller's
/// observer ([`LiveServer::observer`]) serves commands, samples, steps and arm readings;
/// the recorder's [`Mirror`] ([`LiveServer::mirror`]) the rest.
const SERVED: [Channel; Channel::COUNT] = Channel::ALL;

/// Why the live server could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address could not be served on (in use, not this host's, no permission).
    #[error("cannot serve on {addr}: {detail}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The operating system's (or the server's) reason.
        detail: String,
    },
    /// A channel could not be set up (a recording with two channels on one topic; for
    /// a live run, a bug: its topics are fixed).
    #[error("cannot set up the live topic {topic}: {detail}")]
    Channel {
        /// The topic.
        topic: String,
        /// The server's reason.
        detail: String,
    },
}

/// Whether any client has subscribed to any channel, and a way to wait for it.
#[derive(Debug, Default)]
struct Subscribed {
    yes: Mutex<bool>,
    changed: Condvar,
}

impl ServerListener for Subscribed {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        // A poisoned lock only means another thread panicked holding it; the flag
        // inside is still right.
        let mut yes = self.yes.lock().unwrap_or_else(|e| e.into_inner());
        *yes = true;
        self.changed.notify_all();
    }
}

/// A Foxglove WebSocket server serving one run. Stopped by [`LiveServer::stop`], or on
/// drop, so every way a run ends stops it.
pub struct LiveServer {
    /// To the forwarder thread (dropped first when the server stops).
    tx: Option<handover::Sender<Forward>>,
    forwarder: Option<JoinHandle<()>>,
    /// Messages the forwarder had no room for.
    dropped: AtomicU64,
    handle: Option<foxglove::WebSocketServerHandle>,
    /// Held for the server's life: the server and the channels only hold it weakly, and
    /// without it a client is advertised no channel at all.
    _ctx: Arc<Context>,
    /// The served channels: [`SERVED`]'s, or a recording's in its order.
    served: Served,
    subscribed: Arc<Subscribed>,
    addr: SocketAddr,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Starts serving on `addr` (port 0: any free port; see [`LiveServer::local_addr`]).
    /// The server runs on its own threads (a tokio runtime the foxglove crate starts).
    ///
    /// # Errors
    /// [`LiveError::Bind`] when `addr` cannot be listened on (a port in use).
    pub fn start(addr: SocketAddr) -> Result<Self, LiveError> {
        let specs = SERVED.iter().map(|channel| {
            let (topic, name) = channel.topic_and_schema();
            json_spec(topic, name)
        });
        Self::serve(addr, specs)
    }

    /// Starts serving what `sim-bus` emulates on `addr`: [`topics::EMULATOR`] alone, for
    /// [`LiveServer::emulator`].
    ///
    /// # Errors
    /// [`LiveError::Bind`] as for [`LiveServer::start`].
    pub fn for_emulator(addr: SocketAddr) -> Result<Self, LiveError> {
        Self::serve(
            addr,
            std::iter::once(json_spec(topics::EMULATOR, schema::EMULATOR)),
        )
    }

    /// Serves `state` at `log_time_ns` (ns since the Unix epoch) on
    /// [`topics::EMULATOR`], on the caller's thread (a few dozen a second), encoded only
    /// while a client subscribes. Does nothing on a server that does not serve it.
    pub fn emulator(&self, state: &EmulatorMessage, log_time_ns: u64) {
        let Some(raw) = self.served.topic(topics::EMULATOR) else {
            return;
        };
        if raw.has_sinks() {
            if let Ok(bytes) = crate::json::to_vec(state) {
                log_at(raw, log_time_ns, &bytes);
            }
        }
    }

    /// Starts serving every channel of `recording` on `addr`, with its topics, schemas
    /// and encodings, for [`LiveServer::play`].
    ///
    /// # Errors
    /// [`LiveError::Bind`] as for [`LiveServer::start`]; [`LiveError::Channel`] when the
    /// recording has two channels on one topic.
    pub fn for_recording(addr: SocketAddr, recording: &Recording) -> Result<Self, LiveError> {
        let specs = recording.channels.iter().map(|c| {
            let schema = (!c.schema_name.is_empty()).then(|| {
                Schema::new(
                    c.schema_name.clone(),
                    c.schema_encoding.clone(),
                    c.schema_data.clone(),
                )
            });
            (c.topic.clone(), c.message_encoding.clone(), schema)
        });
        Self::serve(addr, specs)
    }

    /// Starts a server on `addr` for channels of (topic, message encoding, schema).
    fn serve(
        addr: SocketAddr,
        specs: impl Iterator<Item = (String, String, Option<Schema>)>,
    ) -> Result<Self, LiveError> {
        // A context of its own: nothing else in the process logs to this server.
        let ctx = Context::new();
        let mut channels = Vec::new();
        for (topic, encoding, schema) in specs {
            let raw = ctx
                .channel_builder(topic.as_str())
                .message_encoding(encoding)
                .schema(schema)
                .build_raw()
                .map_err(|e| LiveError::Channel {
                    topic,
                    detail: e.to_string(),
                })?;
            channels.push(raw);
        }
        let subscribed = Arc::new(Subscribed::default());
        let handle = WebSocketServer::new()
            .name("deligrasp")
            .bind(addr.ip().to_string(), addr.port())
            .context(&ctx)
            .message_backlog_size(CLIENT_BACKLOG)
            .listener(Arc::clone(&subscribed) as Arc<dyn ServerListener>)
            .start_blocking()
            .map_err(|e| LiveError::Bind {
                addr,
                detail: with_causes(&e),
            })?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        let served = Served::new(channels);
        let (tx, rx) = handover::channel(CLIENT_BACKLOG);
        let forwarded = served.clone();
        let forwarder = std::thread::Builder::new()
            .name("deligrasp-live".into())
            .spawn(move || forward(rx, &forwarded))
            .map_err(|e| LiveError::Bind {
                addr,
                detail: format!("cannot start the live forwarder thread: {e}"),
            })?;
        Ok(Self {
            tx: Some(tx),
            forwarder: Some(forwarder),
            dropped: AtomicU64::new(0),
            handle: Some(handle),
            _ctx: ctx,
            served,
            subscribed,
            addr,
        })
    }

    /// The address served on (with the port chosen when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Waits until a client has subscribed to a channel (and then [`SETTLE`] more, for
    /// its other subscriptions), for at most `timeout`, giving up early when `give_up`
    /// returns `true` (a stop signal); returns whether one has.
    pub fn wait_for_subscriber(&self, timeout: Duration, give_up: &dyn Fn() -> bool) -> bool {
        let started = Instant::now();
        let mut yes = self
            .subscribed
            .yes
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        loop {
            if *yes {
                drop(yes);
                std::thread::sleep(SETTLE);
                return true;
            }
            let left = timeout.saturating_sub(started.elapsed());
            if left.is_zero() || give_up() {
                return false;
            }
            yes = match self
                .subscribed
                .changed
                .wait_timeout(yes, left.min(WAIT_POLL))
            {
                Ok((guard, _)) => guard,
                Err(e) => e.into_inner().0,
            };
        }
    }

    /// An observer that serves what it sees; `start_unix_ns` is the wall-clock time of
    /// gripper time zero ([`crate::Recorder::start_unix_ns`] of the run's log), so the
    /// live messages have the log's log times.
    pub fn observer(&self, start_unix_ns: u64) -> LiveObserver<'_> {
        LiveObserver {
            server: self,
            start_unix_ns,
        }
    }

    /// A mirror for the run's recorder ([`crate::RecorderOptions::mirror`]) that serves
    /// what the recorder encodes itself (the plan, the outcome, `/log`, perception, bus
    /// reports) with the log's bytes and log times. It holds the channels, not the
    /// server: once the server stops, what it is handed goes nowhere.
    pub fn mirror(&self) -> Mirror {
        let served = self.served.clone();
        Mirror::new(move |topic, log_time, bytes| {
            if let Some(raw) = served.topic(topic).filter(|raw| raw.has_sinks()) {
                log_at(raw, log_time, bytes);
            }
        })
    }

    /// Stops serving: with a client connected, first waits [`DRAIN`] so that what the
    /// queues hold reaches it; then closes every connection and waits for the server's
    /// tasks.
    pub fn stop(mut self) {
        self.shut_down();
    }

    /// Messages of the run the forwarder had no room for (it fell [`CLIENT_BACKLOG`]
    /// behind), so no client got them.
    pub fn dropped_messages(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    fn shut_down(&mut self) {
        // The forwarder serves what it was handed, then ends.
        drop(self.tx.take());
        if let Some(forwarder) = self.forwarder.take() {
            let _ = forwarder.join();
        }
        let Some(handle) = self.handle.take() else {
            return;
        };
        // The queues cannot be asked how full they are: with a client connected, give
        // them a moment (on loopback a whole run goes out in a few milliseconds).
        if handle.client_count() > 0 {
            std::thread::sleep(DRAIN);
        }
        handle.stop().wait_blocking();
    }

    /// Plays `recording` (this server's, from [`LiveServer::for_recording`]) to its
    /// subscribers: every message at its recorded log time and with its bytes, in
    /// log-time order, `speed` times as fast as it was recorded (clamped to [`SPEEDS`]);
    /// gives up early when `give_up` returns `true` (a stop signal). Messages of
    /// channels nobody subscribes to are passed over.
    pub fn play(&self, recording: &Recording, speed: f64, give_up: &dyn Fn() -> bool) -> Played {
        let speed = if speed.is_nan() {
            1.0
        } else {
            speed.clamp(*SPEEDS.start(), *SPEEDS.end())
        };
        let started = Instant::now();
        let order = recording.in_log_time_order();
        let first_ns = order
            .first()
            .map_or(0, |&i| recording.messages[i].log_time_ns);
        let mut played = Played::default();
        for i in order {
            let message = &recording.messages[i];
            let due =
                Duration::from_secs_f64((message.log_time_ns - first_ns) as f64 * 1e-9 / speed);
            if !sleep_unless(due.saturating_sub(started.elapsed()), give_up) {
                played.stopped = true;
                break;
            }
            let Some(raw) = self.served.channels.get(message.channel) else {
                continue;
            };
            if raw.has_sinks() {
                log_at(raw, message.log_time_ns, &message.data);
                played.messages_sent += 1;
            }
        }
        played
    }

    /// Whether a client subscribes to `channel`.
    fn watched(&self, channel: Channel) -> bool {
        self.served
            .channel(channel)
            .is_some_and(RawChannel::has_sinks)
    }

    /// Hands `item` to the forwarder, never waiting; when it is [`CLIENT_BACKLOG`]
    /// behind (starved of a core), `item` is dropped and counted: refusing costs the
    /// loop one atomic add, where making room for it (dropping the oldest, as each
    /// client's queue does) would cost it the queue's lock and a free per message,
    /// more than doubling its cost when flooded (BENCHMARKS.md).
    fn hand_over(&self, item: Forward) {
        let refused = self.tx.as_ref().map(|tx| tx.try_send(item));
        if let Some(Err(std::sync::mpsc::TrySendError::Full(_))) = refused {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The served channels, and where each log channel is among them: looked up by topic
/// once, so that the loop's check per message is an index, not a search.
#[derive(Clone)]
struct Served {
    channels: Vec<Arc<RawChannel>>,
    /// By `Channel as usize`: its index in `channels`, if served.
    by_channel: [Option<usize>; Channel::COUNT],
}

impl Served {
    fn new(channels: Vec<Arc<RawChannel>>) -> Self {
        let mut by_channel = [None; Channel::COUNT];
        for channel in SERVED {
            let (topic, _) = channel.topic_and_schema();
            by_channel[channel as usize] = channels.iter().position(|raw| raw.topic() == topic);
        }
        Self {
            channels,
            by_channel,
        }
    }

    /// The served channel of `channel`, if it is served.
    fn channel(&self, channel: Channel) -> Option<&RawChannel> {
        let i = self.by_channel[channel as usize]?;
        self.channels.get(i).map(|raw| &**raw)
    }

    /// The served channel on `topic`, if any.
    fn topic(&self, topic: &str) -> Option<&RawChannel> {
        self.channels
            .iter()
            .find(|raw| raw.topic() == topic)
            .map(|raw| &**raw)
    }
}

/// A JSON channel on `topic` with our schema `name`, exactly as the MCAP log stores it
/// (`schema_json` is the one source of both).
fn json_spec(topic: &str, name: &'static str) -> (String, String, Option<Schema>) {
    let text = schema::schema_json(name).unwrap_or_default();
    let schema = Schema::new(name, "jsonschema", text.as_bytes());
    (topic.to_string(), "json".to_string(), Some(schema))
}

/// Hands `bytes` to `raw`'s subscribers at `log_time` (ns since the Unix epoch).
fn log_at(raw: &RawChannel, log_time: u64, bytes: &[u8]) {
    raw.log_with_meta(
        bytes,
        PartialMetadata {
            log_time: Some(log_time),
        },
    );
}

/// What the control loop hands the forwarder, unencoded.
enum Forward {
    Message {
        channel: Channel,
        log_time: u64,
        payload: Payload,
    },
    Arm {
        phase: Phase,
        sample: ArmSample,
        log_time: u64,
    },
}

/// The forwarder thread: encodes what it is handed and logs it to foxglove's queues,
/// until the server drops its sender.
fn forward(mut rx: handover::Receiver<Forward>, served: &Served) {
    let log = |channel: Channel, log_time: u64, bytes: &[u8]| {
        if let Some(raw) = served.channel(channel) {
            log_at(raw, log_time, bytes);
        }
    };
    loop {
        match rx.recv_timeout(FORWARD_WAIT) {
            // A message that cannot be encoded is not in the log either (the recorder
            // counts it as dropped): nothing to serve.
            Ok(Forward::Message {
                channel,
                log_time,
                payload,
            }) => {
                if let Ok(bytes) = payload.encode() {
                    log(channel, log_time, &bytes);
                }
            }
            Ok(Forward::Arm {
                phase,
                sample,
                log_time,
            }) => {
                let stamp = Time::from_unix_ns(log_time);
                for (channel, payload) in arm_payloads(phase, &sample, stamp) {
                    if let Ok(bytes) = payload.encode() {
                        log(channel, log_time, &bytes);
                    }
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return,
        }
    }
}

/// How [`LiveServer::play`] ended.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Played {
    /// Messages handed to subscribers (each once, however many subscribe).
    pub messages_sent: usize,
    /// The playback gave up before the end (a stop signal).
    pub stopped: bool,
}

/// Sleeps for `duration`, looking every 50 ms whether to give up; returns `false` if it
/// gave up (at once when `give_up` already says so), `true` if it slept the whole time.
pub fn sleep_unless(duration: Duration, give_up: &dyn Fn() -> bool) -> bool {
    let deadline = Instant::now() + duration;
    loop {
        if give_up() {
            return false;
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return true;
        }
        std::thread::sleep(left.min(WAIT_POLL));
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shut_down();
    }
}

/// Serves every command, sample, step and arm reading it sees (never blocks).
#[derive(Debug, Clone, Copy)]
pub struct LiveObserver<'a> {
    server: &'a LiveServer,
    start_unix_ns: u64,
}

impl LiveObserver<'_> {
    /// The recorder's log time for gripper time `t_s`.
    fn log_time(&self, t_s: f64) -> u64 {
        log_time_ns(self.start_unix_ns, Some(t_s)).unwrap_or_else(unix_now_ns)
    }

    /// Hands the message to the forwarder if a client subscribes to its topic.
    fn serve(&self, channel: Channel, t_s: f64, payload: impl FnOnce() -> Payload) {
        if self.server.watched(channel) {
            self.server.hand_over(Forward::Message {
                channel,
                log_time: self.log_time(t_s),
                payload: payload(),
            });
        }
    }
}

impl Observer for LiveObserver<'_> {
    fn command(&mut self, phase: Phase, command: &GripperCommand, t_s: f64) {
        self.serve(Channel::Command, t_s, || {
            Payload::Command(CommandMessage::new(phase, command, t_s))
        });
    }
    fn sample(&mut self, phase: Phase, state: &GripperState) {
        self.serve(Channel::Sample, state.t_s, || {
            Payload::Sample(SampleMessage::new(phase, state))
        });
    }
    fn step(&mut self, step: &StepRecord) {
        self.serve(Channel::Step, step.t_s, || Payload::Step(*step));
    }
    fn arm(&mut self, phase: Phase, sample: &ArmSample) {
        // Only when someone watches one of the two topics.
        if [Channel::Arm, Channel::Transform]
            .into_iter()
            .any(|c| self.server.watched(c))
        {
            self.server.hand_over(Forward::Arm {
                phase,
                sample: *sample,
                log_time: self.log_time(sample.t_s),
            });
        }
    }
}

/// An error and its causes, outermost first: a library's outer error ("failed to bind")
/// often says nothing until its source ("Address already in use") is added.
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let more = c.to_string();
        if !text.ends_with(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loopback_any_port() -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], 0))
    }

    #[test]
    fn a_port_in_use_is_a_bind_error_naming_the_address() {
        let first = LiveServer::start(loopback_any_port()).unwrap();
        let taken = first.local_addr();
        assert_ne!(taken.port(), 0);
        let err = LiveServer::start(taken).unwrap_err();
        assert!(matches!(err, LiveError::Bind { .. }), "{err}");
        assert!(err.to_string().contains(&taken.to_string()), "{err}");
        first.stop();
    }

    #[test]
    fn waiting_without_a_viewer_ends_at_the_timeout_or_when_told_to() {
        let server = LiveServer::start(loopback_any_port()).unwrap();
        let started = Instant::now();
        assert!(!server.wait_for_subscriber(Duration::from_millis(120), &|| false));
        assert!(started.elapsed() >= Duration::from_millis(120));
        let started = Instant::now();
        assert!(!server.wait_for_subscriber(Duration::from_secs(60), &|| true));
        assert!(started.elapsed() < Duration::from_secs(5));
    }

    fn a_small_recording() -> Recording {
        let (_dir, path) = crate::recording::tests::a_small_log();
        let bytes = std::fs::read(&path).unwrap();
        Recording::from_bytes(&bytes, &path).unwrap()
    }

    #[test]
    fn a_recording_is_served_on_its_own_channels_and_paced_by_its_log_times() {
        let recording = a_small_recording();
        let server = LiveServer::for_recording(loopback_any_port(), &recording).unwrap();
        let topics: Vec<&str> = server
            .served
            .channels
            .iter()
            .map(|raw| raw.topic())
            .collect();
        let recorded: Vec<&str> = recording
            .channels
            .iter()
            .map(|c| c.topic.as_str())
            .collect();
        assert_eq!(topics, recorded);
        // 0.5 s of log time, ten times as fast: at least 50 ms; nobody subscribed, so
        // nothing is sent.
        let started = Instant::now();
        let played = server.play(&recording, 10.0, &|| false);
        assert!(
            started.elapsed() >= Duration::from_millis(50),
            "{:?}",
            started.elapsed()
        );
        assert!(started.elapsed() < Duration::from_secs(5));
        assert_eq!(
            played,
            Played {
                messages_sent: 0,
                stopped: false
            }
        );
        server.stop();
    }

    #[test]
    fn a_stop_ends_a_playback_at_once() {
        let recording = a_small_recording();
        let server = LiveServer::for_recording(loopback_any_port(), &recording).unwrap();
        // At a thousandth of the speed the playback would take over 8 minutes.
        let started = Instant::now();
        let played = server.play(&recording, 0.001, &|| {
            started.elapsed() > Duration::from_millis(100)
        });
        assert!(played.stopped);
        assert!(started.elapsed() < Duration::from_secs(5));
    }

    #[test]
    fn sleeping_unless_told_otherwise_sleeps_or_gives_up() {
        let started = Instant::now();
        assert!(sleep_unless(Duration::from_millis(80), &|| false));
        assert!(started.elapsed() >= Duration::from_millis(80));
        let started = Instant::now();
        assert!(!sleep_unless(Duration::from_secs(60), &|| true));
        assert!(started.elapsed() < Duration::from_secs(5));
    }

    #[test]
    fn serving_with_nobody_subscribed_encodes_nothing_and_never_blocks() {
        let server = LiveServer::start(loopback_any_port()).unwrap();
        let mut observer = server.observer(unix_now_ns());
        let started = Instant::now();
        for i in 0..10_000 {
            let t_s = f64::from(i) * 0.001;
            observer.command(
                Phase::Close,
                &GripperCommand {
                    aperture_mm: 20.0,
                    force_limit_n: 0.2,
                },
                t_s,
            );
        }
        assert!(started.elapsed() < Duration::from_secs(5));
        // Dropped, not stopped: the drop stops it.
        drop(server);
    }
}
