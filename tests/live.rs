//! `deligrasp grasp --live` and `deligrasp replay --live`, watched by a real Foxglove
//! WebSocket client: the npm package `@foxglove/ws-protocol` over `ws` under Node
//! (tests/live/client.mjs). What the client receives must be the run's MCAP log: the
//! same messages, byte for byte, at the same log times, in the same order, under the same
//! schema. And `deligrasp sim-bus --live`, whose emulated servos a grasp drives.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use deligrasp_log::messages::{topics, EmulatorMessage, SampleMessage};
use deligrasp_log::{schema, Run};

/// Longest the client and the grasp may take together.
const TIMEOUT: Duration = Duration::from_secs(90);

fn client_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live")
}

/// The client's dependencies, installed from the lock if they are missing; `None` (the
/// test is skipped, saying why) when there is no npm.
fn npm_ready() -> Option<()> {
    let dir = client_dir();
    if dir.join("node_modules/@foxglove/ws-protocol").is_dir()
        && dir.join("node_modules/ws").is_dir()
    {
        return Some(());
    }
    if Command::new("npm").arg("--version").output().is_err() {
        eprintln!("skipped: npm is not on PATH (the live test needs Node and npm)");
        return None;
    }
    let status = Command::new("npm")
        .args(["ci", "--no-audit", "--no-fund", "--prefix"])
        .arg(&dir)
        .status()
        .unwrap();
    assert!(status.success(), "npm ci --prefix tests/live failed");
    Some(())
}

/// A port nobody listens on now (the OS's pick; a race with other processes is unlikely
/// on loopback and would show as the grasp refusing the port in use, not as a pass).
fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.local_addr().unwrap().port()
}

/// Every message on `topic` of the log at `path`: (log time, bytes, schema name, schema
/// text), in log order.
fn logged_messages(path: &Path, topic: &str) -> Vec<(u64, Vec<u8>, String, String)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == topic)
        .map(|m| {
            let schema = m.channel.schema.as_ref().unwrap();
            (
                m.log_time,
                m.data.to_vec(),
                schema.name.clone(),
                String::from_utf8(schema.data.to_vec()).unwrap(),
            )
        })
        .collect()
}

/// Every topic of the log at `path` that has a message, sorted.
fn logged_topics(path: &Path) -> Vec<String> {
    let bytes = std::fs::read(path).unwrap();
    let mut topics: Vec<String> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap().channel.topic.clone())
        .collect();
    topics.sort();
    topics.dedup();
    topics
}

/// Asserts that what the client received on `topic` is `logged`, message by message:
/// the bytes, the log times, the schema name (and the schema, sent with the first).
fn assert_same_messages(
    topic: &str,
    received: &[serde_json::Value],
    logged: &[(u64, Vec<u8>, String, String)],
) {
    let live: Vec<&serde_json::Value> = received.iter().filter(|l| l["topic"] == topic).collect();
    assert_eq!(live.len(), logged.len(), "{topic}");
    for (i, (line, (log_time, bytes, name, schema))) in live.iter().zip(logged).enumerate() {
        assert_eq!(
            line["raw"].as_str().unwrap().as_bytes(),
            &bytes[..],
            "{topic} {i}"
        );
        assert_eq!(line["logTimeNs"], log_time.to_string(), "{topic} {i}");
        assert_eq!(line["schemaName"], name.as_str(), "{topic}");
        if i == 0 {
            assert_eq!(line["schema"], schema.as_str(), "{topic}");
        }
    }
}

/// What a client subscribed to `topics` received of a simulated raspberry grasp that
/// waited for it: its lines, decoded, and the run's log (in `dir`).
fn watch_a_grasp(dir: &Path, topics: &str) -> (Vec<serde_json::Value>, PathBuf) {
    let log = dir.join("run.mcap");
    let received = watch(topics, |addr| {
        Command::new(env!("CARGO_BIN_EXE_deligrasp"))
            .args([
                "grasp",
                "raspberry",
                "--live",
                addr,
                "--live-wait",
                "20",
                "--log",
            ])
            .arg(&log)
            .current_dir(dir)
            .output()
            .unwrap()
    });
    (received, log)
}

/// What a client subscribed to `topics` received while `serve` (given the address to
/// serve on) ran a command that served and waited for it: its lines, decoded.
fn watch(topics: &str, serve: impl FnOnce(&str) -> std::process::Output) -> Vec<serde_json::Value> {
    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    let url = format!("ws://{addr}");

    // The client first: it retries until the server is up, and the grasp waits for it
    // to subscribe (--live-wait), so it sees the whole run.
    let mut client = Command::new("node")
        .arg(client_dir().join("client.mjs"))
        .args([url.as_str(), topics, "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("node runs");
    let client_out = client.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        BufReader::new(client_out)
            .lines()
            .map(Result::unwrap)
            .collect::<Vec<_>>()
    });

    let served = serve(&addr);
    let grasp_err = String::from_utf8_lossy(&served.stderr).into_owned();
    assert_eq!(served.status.code(), Some(0), "{grasp_err}");
    assert!(
        !grasp_err.contains("no viewer subscribed"),
        "the client did not subscribe in time: {grasp_err}"
    );

    let started = Instant::now();
    let status = loop {
        if let Some(status) = client.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > TIMEOUT {
            let _ = client.kill();
            panic!("the client did not end after the server stopped");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let lines = reader.join().unwrap();
    let mut client_err = String::new();
    if let Some(mut err) = client.stderr.take() {
        std::io::Read::read_to_string(&mut err, &mut client_err).unwrap();
    }
    assert!(status.success(), "client: {client_err}\ngrasp: {grasp_err}");
    let received: Vec<serde_json::Value> = lines
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(!received.is_empty(), "no messages: {client_err}");
    received
}

#[test]
fn a_foxglove_client_sees_the_run_as_the_log_records_it() {
    if npm_ready().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (received, log) = watch_a_grasp(dir.path(), topics::SAMPLE);

    // Every sample the log has, in order: decoded, the same values as the log's.
    let run = Run::read_file(&log).unwrap();
    let decoded: Vec<SampleMessage> = received
        .iter()
        .map(|l| deligrasp_log::json::from_slice(l["raw"].as_str().unwrap().as_bytes()).unwrap())
        .collect();
    assert_eq!(decoded.len(), run.samples.len());
    for (i, (live, logged)) in decoded.iter().zip(&run.samples).enumerate() {
        assert_eq!(live, logged, "sample {i}");
        assert_eq!(live.t_s, logged.t_s);
        assert_eq!(live.contact_force_n, logged.contact_force_n);
        assert_eq!(live.aperture_mm, logged.aperture_mm);
        assert_eq!(live.phase, logged.phase);
    }

    // And the very bytes, log times and schema of the log's channel.
    let logged = logged_messages(&log, topics::SAMPLE);
    assert_eq!(received.len(), logged.len());
    for (i, (line, (log_time, bytes, _, _))) in received.iter().zip(&logged).enumerate() {
        assert_eq!(line["topic"], topics::SAMPLE);
        assert_eq!(
            line["raw"].as_str().unwrap().as_bytes(),
            &bytes[..],
            "message {i}"
        );
        assert_eq!(line["logTimeNs"], log_time.to_string(), "message {i}");
    }
    let (_, _, schema_name, schema_text) = &logged[0];
    assert_eq!(received[0]["schemaName"], schema_name.as_str());
    assert_eq!(received[0]["schemaEncoding"], "jsonschema");
    assert_eq!(received[0]["encoding"], "json");
    assert_eq!(received[0]["schema"], schema_text.as_str());
}

#[test]
fn every_served_topic_is_the_logs_byte_for_byte() {
    if npm_ready().is_none() {
        return;
    }
    // Every topic a simulated pick logs: the loop's (commands, samples, steps, the
    // arm, the tool's poses) and what the recorder encodes itself (the plan, the
    // outcome, /log, the points and the grasp pose perception found).
    let served = [
        topics::PLAN,
        topics::COMMAND,
        topics::SAMPLE,
        topics::STEP,
        topics::OUTCOME,
        topics::LOG,
        topics::POINTS,
        topics::TF,
        topics::ARM,
    ];
    let dir = tempfile::tempdir().unwrap();
    let (received, log) = watch_a_grasp(dir.path(), &served.join(","));
    let in_log = logged_topics(&log);
    let mut expected: Vec<String> = served.iter().map(|t| t.to_string()).collect();
    expected.sort();
    assert_eq!(in_log, expected, "the topics a pick logs");
    for topic in served {
        let logged = logged_messages(&log, topic);
        assert!(!logged.is_empty(), "{topic}: nothing logged");
        assert_same_messages(topic, &received, &logged);
    }
}

#[test]
fn a_replayed_log_reaches_a_foxglove_client_as_it_was_recorded() {
    if npm_ready().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    let grasp = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .args(["grasp", "raspberry", "--json", "--log"])
        .arg(&log)
        .arg("--points")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/box.ply"))
        .output()
        .unwrap();
    assert!(
        grasp.status.success(),
        "{}",
        String::from_utf8_lossy(&grasp.stderr)
    );
    let topics = logged_topics(&log);
    // The run's plan, points, poses and outcome as well as what the loop logged.
    for topic in [
        topics::PLAN,
        topics::POINTS,
        topics::OUTCOME,
        topics::SAMPLE,
    ] {
        assert!(
            topics.iter().any(|t| t == topic),
            "{topic} not in {topics:?}"
        );
    }

    // Twenty times as fast as recorded: the whole run in a fraction of a second.
    let started = Instant::now();
    let received = watch(&topics.join(","), |addr| {
        Command::new(env!("CARGO_BIN_EXE_deligrasp"))
            .arg("replay")
            .arg(&log)
            .args(["--live", addr, "--live-wait", "20", "--speed", "20"])
            .output()
            .unwrap()
    });
    assert!(started.elapsed() < TIMEOUT);

    // Every topic, every message: its bytes, log time and schema as the log has them,
    // in log-time order (as any MCAP player plays them: the grasp pose perception found
    // is written before the first tool pose but stamped after it).
    for topic in &topics {
        let mut logged = logged_messages(&log, topic);
        logged.sort_by_key(|(log_time, ..)| *log_time);
        assert_same_messages(topic, &received, &logged);
    }

    // And decoded, the samples are the log's, field by field.
    let run = Run::read_file(&log).unwrap();
    let decoded: Vec<SampleMessage> = received
        .iter()
        .filter(|l| l["topic"] == topics::SAMPLE)
        .map(|l| deligrasp_log::json::from_slice(l["raw"].as_str().unwrap().as_bytes()).unwrap())
        .collect();
    assert_eq!(decoded, run.samples);
}

#[test]
fn replay_live_refuses_a_bad_speed_naming_the_flag() {
    for bad in ["0", "-1", "NaN", "inf", "1001", "fast"] {
        let o = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
            .args([
                "replay",
                "no-such.mcap",
                "--live",
                "127.0.0.1:0",
                "--speed",
                bad,
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{bad}: {err}");
        assert!(err.contains("--speed"), "{bad}: {err}");
    }
}

#[test]
fn a_port_in_use_is_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let o = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .args(["grasp", "raspberry", "--live"])
        .arg(format!("127.0.0.1:{port}"))
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("--live") && err.contains("in use"), "{err}");
    // Refused before the log started: no run log was written.
    assert!(!dir.path().join("runs").exists(), "{err}");
}

#[cfg(unix)]
#[test]
fn sim_bus_refuses_a_port_in_use_before_it_makes_its_link() {
    let dir = tempfile::tempdir().unwrap();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let link = dir.path().join("magpie");
    let o = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .args(["sim-bus", "--pty", "--live"])
        .arg(format!("127.0.0.1:{port}"))
        .arg("--link")
        .arg(&link)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("--live") && err.contains("in use"), "{err}");
    assert!(o.stdout.is_empty(), "no pty path was printed");
    assert!(!link.exists() && link.symlink_metadata().is_err(), "{err}");
}

#[test]
fn a_bad_address_is_refused_naming_the_flag() {
    for bad in ["localhost", "127.0.0.1", "1.2.3.4.5:80", "127.0.0.1:99999"] {
        let o = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
            .args(["grasp", "raspberry", "--no-log", "--live", bad])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{bad}: {err}");
        assert!(err.contains("--live"), "{bad}: {err}");
    }
    let o = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .args([
            "grasp",
            "raspberry",
            "--no-log",
            "--live-wait",
            "-1",
            "--live",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("--live-wait"), "{err}");
}

#[test]
fn without_a_viewer_the_run_does_not_wait_and_the_server_stops() {
    let dir = tempfile::tempdir().unwrap();
    let started = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .args(["grasp", "raspberry", "--no-log", "--live", "127.0.0.1:0"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("live    ws://127.0.0.1:"), "{err}");
    // A simulated raspberry takes well under a second; no wait, no linger.
    assert!(started.elapsed() < Duration::from_secs(20), "{err}");
}

#[cfg(unix)]
#[test]
fn sim_bus_live_shows_the_servos_a_grasp_drives_and_the_berrys_squeeze() {
    if npm_ready().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let received = watch(topics::EMULATOR, |addr| {
        let live = ["--live", addr, "--live-wait", "20"];
        let bus = common::SimBus::start_with(dir.path(), "raspberry", &live);
        let grasp = common::grasp(dir.path(), &["raspberry", "--port", &bus.path, "--no-log"]);
        let out = String::from_utf8_lossy(&grasp.stdout);
        assert_eq!(grasp.status.code(), Some(0), "{out}{}", bus.stderr());
        assert!(out.contains("HELD"), "{out}");
        let stderr = bus.stderr();
        let status = bus.stop("TERM");
        std::process::Output {
            status,
            stdout: Vec::new(),
            stderr: stderr.into_bytes(),
        }
    });
    assert_eq!(received[0]["schemaName"], schema::EMULATOR);
    assert_eq!(
        received[0]["schema"],
        schema::schema_json(schema::EMULATOR).unwrap()
    );
    let states: Vec<EmulatorMessage> = received
        .iter()
        .map(|l| deligrasp_log::json::from_slice(l["raw"].as_str().unwrap().as_bytes()).unwrap())
        .collect();
    // Served about 50 times a second through a grasp of a few seconds, in time order.
    assert!(states.len() > 50, "{} states", states.len());
    assert!(states.windows(2).all(|w| w[1].t_s > w[0].t_s));
    assert!(states.iter().all(|s| s.motors.map(|m| m.id) == [1, 2]));
    // The grasp enabled both motors and drove them: goals and positions moved.
    assert!(states
        .iter()
        .any(|s| s.motors.iter().all(|m| m.torque_enabled)));
    for finger in 0..2 {
        let goals: Vec<u16> = states
            .iter()
            .map(|s| s.motors[finger].goal_position_ticks)
            .collect();
        let positions: Vec<u16> = states
            .iter()
            .map(|s| s.motors[finger].present_position_ticks)
            .collect();
        let spread = |v: &[u16]| v.iter().max().unwrap() - v.iter().min().unwrap();
        assert!(
            spread(&goals) > 10 && spread(&positions) > 10,
            "finger {finger}"
        );
    }
    // The fingers closed on the berry (its truth: squeezed, the aperture below its
    // width) and the squeeze showed in the servos' load.
    let squeezed: Vec<&EmulatorMessage> =
        states.iter().filter(|s| s.contact_force_n > 0.05).collect();
    assert!(!squeezed.is_empty(), "no squeeze seen");
    assert!(squeezed
        .iter()
        .all(|s| s.aperture_mm < states[0].aperture_mm));
    assert!(squeezed
        .iter()
        .any(|s| s.motors.iter().all(|m| m.present_load_raw & 0x3FF > 0)));
}
