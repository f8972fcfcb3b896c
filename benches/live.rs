//! The control loop's rate with the run served live to Foxglove (issue 23): the time of a
//! whole simulated raspberry pick (`deligrasp grasp raspberry`'s plan on the simulated
//! MAGPIE hanging from the simulated arm) with a [`LiveServer`] observer attached (the
//! observer alone: what the recorder mirrors to the server, the plan, the outcome, `/log`,
//! is sent before and after the loop, not from it), side by side in one group as clients
//! join:
//!
//! - `no clients`: the server runs and nobody is connected;
//! - `1 client`, `3 clients`: WebSocket clients on loopback that subscribe to every
//!   advertised channel and keep reading;
//! - `3 clients + 1 stuck`: the same three, and one that subscribes to everything and then
//!   never reads its socket: its TCP window and the server's queue for it are full before
//!   the measurement starts (checked), so every message sent to it drops the oldest.
//!
//! Group `live raspberry pick` runs the simulator as fast as it goes (a pick's 3.2 s in a
//! fraction of a millisecond without clients), so it times the loop's own work and floods
//! every client. Group `live raspberry pick, real time` paces the simulator at wall-clock
//! speed, as the bus paces the real loop, for `no clients` and `3 clients + 1 stuck`: the
//! simulator sleeps to each step's deadline, so a grasp takes its simulated time unless
//! the loop falls behind (skipped when criterion only checks the benches, as `cargo test`
//! runs them: a grasp takes seconds). Each case also prints how the loop's thread spent
//! the time (on a core, waiting for one, asleep) and what its clients received.
//!
//! The clients are threads of this process: they and the server's tokio threads compete
//! with the control loop for the same cores, where a viewer on another machine would not.
//! Run with `cargo bench --bench live`.

use std::io::ErrorKind;
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use criterion::measurement::WallTime;
use criterion::{
    black_box, criterion_group, criterion_main, BenchmarkGroup, Criterion, SamplingMode,
};
use deligrasp_core::arm::{ArmSample, Mounted};
use deligrasp_core::controller::{Observer, Phase, StepRecord};
use deligrasp_core::{GripperCommand, GripperState};
use deligrasp_log::live::{LiveServer, CLIENT_BACKLOG};
use deligrasp_log::recorder::unix_now_ns;
use deligrasp_runtime::config::Config;
use deligrasp_runtime::pipeline::{self, GraspRequest, Planned};
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

/// The subprotocol the foxglove server speaks.
const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// How long a client's read waits before it looks whether to stop.
const POLL: Duration = Duration::from_millis(50);

/// How long the server is given to write what it can before a client's socket is looked
/// at again (on loopback it writes a whole grasp's messages in well under this).
const SETTLE: Duration = Duration::from_millis(30);

/// How long the stuck client, once it reads, waits for more before it takes the server's
/// queue for it to be empty.
const DRAINED: Duration = Duration::from_millis(500);

/// The stuck client's receive buffer: small, so that its window fills within a few
/// grasps (unset, Linux grows it to megabytes).
const STUCK_RECV_BUFFER: usize = 4096;

/// More than the stuck client's socket can hold, to see how much it holds.
const PEEK: usize = 1 << 22;

/// The foxglove protocol's opcode of a message's data.
const MESSAGE_DATA: u8 = 1;

/// The planned raspberry pick and what it runs with.
struct Pick {
    planned: Planned,
    config: Config,
    /// The messages one grasp serves (every grasp is the same: the same plan and seed).
    messages: u64,
    /// The samples among them: one per control cycle.
    samples: u64,
}

impl Pick {
    /// The pick, its simulator paced at wall-clock speed when `real_time`.
    fn plan(real_time: bool) -> Self {
        let config = Config::default();
        let planned = pipeline::plan_offline(&GraspRequest::new("raspberry"), &config)
            .expect("the raspberry is in the catalog");
        let mut pick = Self {
            planned,
            config,
            messages: 0,
            samples: 0,
        };
        let mut count = Count::default();
        pick.run(&mut count);
        (pick.messages, pick.samples) = (count.messages, count.samples);
        pick.config.sim.realtime = real_time;
        pick
    }

    /// One grasp, as `deligrasp grasp raspberry` runs it on the simulator.
    fn run(&self, observer: &mut dyn Observer) {
        let mut sim = pipeline::sim_gripper(&self.planned, &self.config, 0);
        let arm = sim.mount();
        let report = pipeline::run(
            &self.planned,
            &mut Mounted::new(sim, arm),
            &self.config,
            observer,
        )
        .expect("the simulated pick runs");
        black_box(report);
    }

    /// One grasp served live, as the control loop runs it; returns the messages served.
    fn served(&self, server: &LiveServer) -> u64 {
        self.run(&mut server.observer(unix_now_ns()));
        self.messages
    }
}

/// Counts the messages the live server serves: one per command, sample and step, two per
/// arm reading (the arm's state and its `/tf` pose).
#[derive(Default)]
struct Count {
    messages: u64,
    samples: u64,
}

impl Observer for Count {
    fn command(&mut self, _: Phase, _: &GripperCommand, _: f64) {
        self.messages += 1;
    }
    fn sample(&mut self, _: Phase, _: &GripperState) {
        self.messages += 1;
        self.samples += 1;
    }
    fn step(&mut self, _: &StepRecord) {
        self.messages += 1;
    }
    fn arm(&mut self, _: Phase, _: &ArmSample) {
        self.messages += 2;
    }
}

type Socket = WebSocket<TcpStream>;

/// Whether an I/O error only says that nothing came within the read timeout.
fn timed_out(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut))
}

/// A Foxglove client on loopback, subscribed to every channel the server advertises
/// (subscription `i` to the `i`-th); `recv_buffer` caps its socket's receive buffer.
/// Its reads time out after [`POLL`].
fn subscribed_client(addr: SocketAddr, recv_buffer: Option<usize>) -> Socket {
    use socket2::{Domain, Socket, Type};
    let socket = Socket::new(Domain::IPV4, Type::STREAM, None).unwrap();
    if let Some(bytes) = recv_buffer {
        // Before connecting: the window is agreed on at the handshake.
        socket.set_recv_buffer_size(bytes).unwrap();
    }
    socket.connect(&addr.into()).unwrap();
    let mut request = format!("ws://{addr}/").into_client_request().unwrap();
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        HeaderValue::from_static(SUBPROTOCOL),
    );
    let (mut ws, response) = tungstenite::client::client(request, TcpStream::from(socket))
        .map_err(|e| e.to_string())
        .unwrap();
    assert_eq!(response.headers()["sec-websocket-protocol"], SUBPROTOCOL);
    // All channels exist before any client connects, so one advertisement holds them all
    // (the server advertises up to 100 at a time).
    let channels = loop {
        let Message::Text(text) = ws.read().unwrap() else {
            continue;
        };
        let message: serde_json::Value = serde_json::from_str(&text).unwrap();
        if message["op"] == "advertise" {
            break message["channels"].as_array().unwrap().clone();
        }
    };
    assert!(!channels.is_empty(), "the server advertised no channel");
    let subscriptions: Vec<_> = channels
        .iter()
        .enumerate()
        .map(|(i, channel)| serde_json::json!({"id": i, "channelId": channel["id"]}))
        .collect();
    let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
    ws.send(Message::text(subscribe.to_string())).unwrap();
    ws.get_ref().set_read_timeout(Some(POLL)).unwrap();
    ws
}

/// A client that keeps reading, on a thread of its own, counting the messages it receives.
struct Reader {
    received: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Reader {
    fn connect(addr: SocketAddr) -> Self {
        let mut ws = subscribed_client(addr, None);
        let received = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (received, stop) = (Arc::clone(&received), Arc::clone(&stop));
            // Named, to tell the clients from the control loop in a profile.
            std::thread::Builder::new()
                .name("reader".into())
                .spawn(move || {
                    while !stop.load(Ordering::Relaxed) {
                        match ws.read() {
                            Ok(Message::Binary(data)) if data.first() == Some(&MESSAGE_DATA) => {
                                received.fetch_add(1, Ordering::Relaxed);
                            }
                            Ok(_) => {}
                            Err(e) if timed_out(&e) => {}
                            Err(e) => panic!("a reading client lost its connection: {e}"),
                        }
                    }
                })
                .unwrap()
        };
        Self {
            received,
            stop,
            thread: Some(thread),
        }
    }

    /// Messages received so far.
    fn total(&self) -> u64 {
        self.received.load(Ordering::Relaxed)
    }
}

impl Drop for Reader {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            // A reader that panicked has said why already.
            let _ = thread.join();
        }
    }
}

/// Waits until every reader has read all the server sent it (nothing came for a while),
/// so that one case's backlog is not read during the next.
fn caught_up(readers: &[Reader]) {
    let mut before: Vec<u64> = readers.iter().map(Reader::total).collect();
    // Three quiet spells in a row, not one: a reader starved of a core by a flood can
    // pause that long with messages still queued for it.
    let mut quiet = 0;
    while quiet < 3 {
        std::thread::sleep(SETTLE);
        let now: Vec<u64> = readers.iter().map(Reader::total).collect();
        quiet = if now == before { quiet + 1 } else { 0 };
        before = now;
    }
}

/// Connects `n` more reading clients and checks that each receives every message of a
/// grasp (the observer's topics; the server's others carry what the recorder encodes).
fn join(readers: &mut Vec<Reader>, n: usize, server: &LiveServer, pick: &Pick) {
    readers.extend((0..n).map(|_| Reader::connect(server.local_addr())));
    // The subscriptions reach the server asynchronously: grasp until they all have.
    let mut grasps = 0;
    loop {
        let before: Vec<u64> = readers.iter().map(Reader::total).collect();
        let served = pick.served(server);
        caught_up(readers);
        if readers
            .iter()
            .zip(&before)
            .all(|(r, b)| r.total() - b == served)
        {
            return;
        }
        grasps += 1;
        assert!(grasps < 100, "a client never received a whole grasp");
    }
}

/// A client that subscribed to everything and then never reads its socket.
struct Stuck {
    ws: Socket,
    peek: Vec<u8>,
}

impl Stuck {
    fn connect(addr: SocketAddr) -> Self {
        let ws = subscribed_client(addr, Some(STUCK_RECV_BUFFER));
        Self {
            ws,
            peek: vec![0; PEEK],
        }
    }

    /// The bytes waiting in its socket, looked at without reading them.
    fn waiting(&mut self) -> usize {
        match self.ws.get_ref().peek(&mut self.peek) {
            Ok(n) => n,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => 0,
            Err(e) => panic!("the stuck client's socket: {e}"),
        }
    }

    /// Grasps until its socket stops filling (the server can write nothing more to it),
    /// then until more than its queue holds has been served: from then on the queue is
    /// full and each message for it drops the oldest. Returns the messages served.
    fn fill(&mut self, server: &LiveServer, pick: &Pick, readers: &[Reader]) -> u64 {
        let mut served = 0;
        let (mut before, mut unchanged) = (self.waiting(), 0);
        // Twice unchanged while grasps went on, not once: a busy server may just not have
        // written yet.
        while unchanged < 2 {
            for _ in 0..10 {
                served += pick.served(server);
            }
            std::thread::sleep(SETTLE);
            let now = self.waiting();
            unchanged = if now == before && now > 0 {
                unchanged + 1
            } else {
                0
            };
            before = now;
            assert!(
                served < 10_000_000,
                "the stuck client's socket never filled"
            );
        }
        let full_at = served;
        while served - full_at <= 2 * CLIENT_BACKLOG as u64 {
            served += pick.served(server);
        }
        caught_up(readers);
        assert_eq!(
            self.waiting(),
            before,
            "the stuck client's socket is still filling"
        );
        served
    }

    /// Reads what it was sent, after the measurement: the count of messages, checking the
    /// server kept its connection (the read ends waiting for more, not at a close).
    fn drain(mut self) -> u64 {
        // Longer than a read waits otherwise: a pause of the server's writer under load is
        // not the end of its queue.
        self.ws.get_ref().set_read_timeout(Some(DRAINED)).unwrap();
        let mut received = 0;
        loop {
            match self.ws.read() {
                Ok(Message::Binary(data)) if data.first() == Some(&MESSAGE_DATA) => received += 1,
                Ok(Message::Close(_)) => panic!("the server closed the stuck client"),
                Ok(_) => {}
                Err(e) if timed_out(&e) => return received,
                Err(e) => panic!("the stuck client lost its connection: {e}"),
            }
        }
    }
}

/// The simulator as fast as it goes: the control loop's own cost with the live server,
/// every client flooded (a pick's messages come out within a millisecond).
fn faster_than_real_time(c: &mut Criterion) {
    let pick = Pick::plan(false);
    println!(
        "a raspberry pick serves {} messages in {} control cycles",
        pick.messages, pick.samples
    );
    let server = serve();
    let mut group = c.benchmark_group("live raspberry pick");
    measure(&mut group, "no clients", &pick, &server, &[]);
    let mut readers = Vec::new();
    for (n, case) in [(1, "1 client"), (2, "3 clients")] {
        join(&mut readers, n, &server, &pick);
        measure(&mut group, case, &pick, &server, &readers);
    }
    with_stuck(
        &mut group,
        "3 clients + 1 stuck",
        [&pick, &pick],
        &server,
        &readers,
    );
    group.finish();
    drop(readers);
    server.stop();
}

/// The simulator paced at wall-clock speed, as the bus paces the real loop: the loop's
/// rate with the clients served at the run's own message rate. Skipped when criterion only
/// checks that the benches work (the test suite's run): its grasps take seconds each.
fn real_time(c: &mut Criterion) {
    if checking_only() {
        return;
    }
    let (fast, paced) = (Pick::plan(false), Pick::plan(true));
    let server = serve();
    let mut group = c.benchmark_group("live raspberry pick, real time");
    // Grasps of seconds: the fewest samples criterion takes, a grasp each.
    group.sample_size(10).sampling_mode(SamplingMode::Flat);
    measure(&mut group, "no clients", &paced, &server, &[]);
    let mut readers = Vec::new();
    join(&mut readers, 3, &server, &fast);
    with_stuck(
        &mut group,
        "3 clients + 1 stuck",
        [&fast, &paced],
        &server,
        &readers,
    );
    group.finish();
    drop(readers);
    server.stop();
}

/// Whether criterion runs each bench once to check that it works rather than to time it:
/// without `--bench` (how `cargo test` runs a bench) or with `--test`.
fn checking_only() -> bool {
    let has = |flag: &str| std::env::args().any(|a| a == flag);
    !has("--bench") || has("--test")
}

/// A live server on loopback, on a port of its own.
fn serve() -> LiveServer {
    LiveServer::start(SocketAddr::from(([127, 0, 0, 1], 0))).unwrap()
}

/// Connects a stuck client and fills its socket and its queue with `[filling, measured]`'s
/// first grasps, measures `case` with the second's, then checks that it stayed stuck
/// throughout, that its queue dropped and that the server kept its connection.
fn with_stuck(
    group: &mut BenchmarkGroup<'_, WallTime>,
    case: &str,
    [filling, measured]: [&Pick; 2],
    server: &LiveServer,
    readers: &[Reader],
) {
    let mut stuck = Stuck::connect(server.local_addr());
    let filled = stuck.fill(server, filling, readers);
    let waiting = stuck.waiting();
    let served = measure(group, case, measured, server, readers);
    assert_eq!(
        stuck.waiting(),
        waiting,
        "the stuck client's socket took more during the measurement"
    );
    let received = stuck.drain();
    println!(
        "{case}: the stuck client, after the measurement: {received} of the {} messages \
         served since it subscribed (its queue holds {CLIENT_BACKLOG})",
        filled + served
    );
    assert!(
        received < filled + served,
        "the stuck client's queue never dropped"
    );
}

/// Times grasps served live as `case`, and prints, per grasp, how the control loop's
/// thread spent the time (on a core, waiting for one, asleep) and what each reader
/// received; returns the messages served.
fn measure(
    group: &mut BenchmarkGroup<'_, WallTime>,
    case: &str,
    pick: &Pick,
    server: &LiveServer,
    readers: &[Reader],
) -> u64 {
    let before: Vec<u64> = readers.iter().map(Reader::total).collect();
    let (mut grasps, mut wall) = (0, Duration::ZERO);
    let (mut on_cpu, mut waiting) = (Duration::ZERO, Duration::ZERO);
    group.bench_function(case, |b| {
        b.iter_custom(|iters| {
            // Only the timed grasps count, not criterion's own work between samples.
            let schedule = Schedule::now();
            let started = Instant::now();
            for _ in 0..iters {
                pick.served(server);
            }
            let elapsed = started.elapsed();
            if let (Some(before), Some(after)) = (schedule, Schedule::now()) {
                on_cpu += after.on_cpu - before.on_cpu;
                waiting += after.waiting - before.waiting;
            }
            grasps += iters;
            wall += elapsed;
            elapsed
        })
    });
    if grasps == 0 {
        // Filtered out on the command line: nothing was measured.
        return 0;
    }
    let per_grasp = |d: Duration| d.as_secs_f64() * 1e6 / grasps as f64;
    println!(
        "{case}: the control loop's thread, per grasp over {grasps} grasps: {:.1} us of \
         wall time: {:.1} us on a core, {:.1} us waiting for one, {:.1} us asleep",
        per_grasp(wall),
        per_grasp(on_cpu),
        per_grasp(waiting),
        per_grasp(wall.saturating_sub(on_cpu + waiting))
    );
    let served = grasps * pick.messages;
    if !readers.is_empty() {
        caught_up(readers);
        let received: Vec<String> = readers
            .iter()
            .zip(&before)
            .map(|(r, before)| (r.total() - before).to_string())
            .collect();
        println!(
            "{case}: {served} messages served; the reading clients received {}; the \
             forwarder dropped {} so far",
            received.join(", "),
            server.dropped_messages()
        );
    }
    served
}

/// The calling thread's time so far on a core and runnable but waiting for one, from the
/// scheduler's statistics (Linux only): what a wall time is made of when the server's
/// and the clients' threads compete for the same cores. The time on a core is brought up
/// to date whenever the thread sleeps and at each scheduler tick, so a reading lags by a
/// tick at most: over a measurement of seconds, noise well under a percent.
#[derive(Clone, Copy)]
struct Schedule {
    on_cpu: Duration,
    waiting: Duration,
}

impl Schedule {
    fn now() -> Option<Self> {
        let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
        let mut ns = text.split_whitespace().map(|f| f.parse().ok());
        Some(Self {
            on_cpu: Duration::from_nanos(ns.next()??),
            waiting: Duration::from_nanos(ns.next()??),
        })
    }
}

criterion_group!(benches, faster_than_real_time, real_time);
criterion_main!(benches);
