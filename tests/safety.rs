//! Every way a grasp can end, and what each leaves behind: the exit code, the run log
//! (finished, or its failure named), and, on the serial path, the gripper as the
//! calibration's `on_fault` says, read back from the virtual servos' registers.

#![cfg(unix)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use deligrasp_log::Run;

const BIN: &str = env!("CARGO_BIN_EXE_deligrasp");

/// Longest a run may take before the test calls it hung (not a speed claim: a broken
/// stop path would otherwise hang the suite).
const HANG_GUARD: Duration = Duration::from_secs(60);

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Sends `signal` (`TERM`, `INT`, `HUP`) to `child` with kill(1).
fn send(child: &Child, signal: &str) {
    let status = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success(), "kill -{signal}");
}

/// Starts `grasp ARGS` with stdout piped and returns once it prints a closing step, so
/// a signal sent next arrives mid-grasp.
fn grasp_until_closing(dir: &Path, args: &[&str]) -> (Child, String) {
    let mut child = Command::new(BIN)
        .arg("grasp")
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut seen = String::new();
    for line in lines.by_ref() {
        let line = line.unwrap();
        seen.push_str(&line);
        seen.push('\n');
        if line.contains(" close ") {
            break;
        }
    }
    assert!(seen.contains(" close "), "no closing step: {seen}");
    // Keep draining stdout so the grasp never blocks on a full pipe.
    std::thread::spawn(move || lines.for_each(drop));
    (child, seen)
}

/// Waits for `child` to exit; its exit code and stderr.
fn finish(mut child: Child) -> (Option<i32>, String) {
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        assert!(started.elapsed() < HANG_GUARD, "the grasp hangs");
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    (status.code(), err)
}

#[test]
fn each_stop_signal_mid_grasp_stops_it_finishes_the_log_and_exits_1() {
    for (signal, name) in [("INT", "SIGINT"), ("TERM", "SIGTERM"), ("HUP", "SIGHUP")] {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("run.mcap");
        let (child, _) = grasp_until_closing(
            dir.path(),
            &[
                "raspberry",
                "--realtime",
                "--hold-s",
                "30",
                "--log",
                log.to_str().unwrap(),
            ],
        );
        send(&child, signal);
        let (code, err) = finish(child);
        assert_eq!(code, Some(1), "{name}: {err}");
        assert!(
            err.contains(&format!("interrupted by {name}")),
            "{name}: {err}"
        );
        assert!(err.contains(&format!("log     {}", log.display())), "{err}");
        let run = Run::read_file(&log).unwrap();
        assert!(!run.truncated, "{name}: the log was not finished");
        let outcome = run.outcome.unwrap();
        assert!(outcome.interrupted, "{name}");
        assert!(outcome.report.is_none());
    }
}

#[test]
fn a_signal_while_the_llm_is_asked_stops_before_anything_moves() {
    // An LLM server that takes the connection and never answers keeps the process in
    // planning; the signal must end that wait, not the request's 600 s timeout.
    let llm = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("deligrasp.toml"),
        format!(
            "[planner]\nbase_url = \"http://{}/v1\"\ntimeout_s = 600.0\nmax_retries = 0\n",
            llm.local_addr().unwrap()
        ),
    )
    .unwrap();
    let child = Command::new(BIN)
        .args(["grasp", "wet sponge", "--width-mm", "60", "--json"])
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (_asking, _) = llm.accept().unwrap();
    send(&child, "TERM");
    let (code, err) = finish(child);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("SIGTERM: stopping"), "{err}");
    assert!(err.contains("stopped while waiting for the LLM"), "{err}");
    // Nothing was planned, so nothing was logged.
    assert!(!dir.path().join("runs").exists());
}

/// `grasp raspberry --json` with the log written to a full disk (`/dev/full`).
fn grasp_onto_a_full_disk(extra: &[&str]) -> (Option<i32>, serde_json::Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(BIN)
        .args(["grasp", "raspberry", "--json", "--log", "/dev/full"])
        .args(extra)
        .current_dir(dir.path())
        .output()
        .unwrap();
    let doc = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    (
        o.status.code(),
        doc,
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn a_log_that_cannot_be_written_stops_the_grasp_before_it_starts() {
    let (code, doc, err) = grasp_onto_a_full_disk(&[]);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(doc["ok"], false);
    assert!(doc["log_path"].is_null(), "{doc}");
    let log_error = doc["log_error"].as_str().unwrap();
    assert!(log_error.contains("No space left on device"), "{log_error}");
    assert!(
        err.contains("No space left on device") && err.contains("nothing moved"),
        "{err}"
    );
}

#[test]
fn a_log_that_fails_mid_grasp_stops_it_at_once_and_names_the_os_error() {
    // The log streams into a FIFO whose reader goes away mid-grasp, as a log consumer
    // that dies would: the next write fails with EPIPE.
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("log.fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::File::open(fifo).unwrap())
    };
    let (child, _) = grasp_until_closing(
        dir.path(),
        &[
            "raspberry",
            "--realtime",
            "--hold-s",
            "30",
            "--log",
            fifo.to_str().unwrap(),
        ],
    );
    drop(reader.join().unwrap());
    let (code, err) = finish(child);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("the run log could not be written"), "{err}");
    assert!(err.contains("Broken pipe"), "{err}");
    assert!(err.contains("the grasp was stopped"), "{err}");
    assert!(err.contains("log     not written"), "{err}");
}

#[test]
fn with_log_failure_continue_the_grasp_goes_on_without_a_log() {
    let (code, doc, err) = grasp_onto_a_full_disk(&["--log-failure", "continue"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(doc["held"], true, "{doc}");
    assert!(doc["log_path"].is_null(), "{doc}");
    assert!(
        doc["log_error"]
            .as_str()
            .unwrap()
            .contains("No space left on device"),
        "{doc}"
    );
    assert!(err.contains("warning"), "{err}");
}
