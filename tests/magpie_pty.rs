//! The real serial path end to end: `deligrasp sim-bus --pty` serves a simulated MAGPIE
//! on a pseudo-terminal, and `deligrasp grasp --port` drives it through `serialport`.

#![cfg(unix)]

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use common::{grasp, wait_guarded, SimBus, BIN};

#[test]
fn the_raspberry_is_held_through_the_serial_path() {
    let dir = tempfile::tempdir().unwrap();
    let bus = SimBus::start(dir.path(), "raspberry");
    let o = grasp(dir.path(), &["raspberry", "--port", &bus.path]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("HELD"), "{out}");
    assert!(out.contains(&format!("magpie:{}", bus.path)), "{out}");
    // Bus statistics are printed (a loaded machine may see a retried timeout or two).
    assert!(out.contains("bus ") && out.contains("retried"), "{out}");
    // The run's log holds the bus counters and replays to the same commands.
    let log = dir.path().join("run.mcap");
    let o = grasp(
        dir.path(),
        &[
            "raspberry",
            "--port",
            &bus.path,
            "--log",
            log.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(0));
    let replay = Command::new(BIN)
        .arg("replay")
        .arg(&log)
        .arg("--verify")
        .output()
        .unwrap();
    let summary = String::from_utf8_lossy(&replay.stdout);
    assert_eq!(replay.status.code(), Some(0), "{summary}");
    assert!(
        summary.contains("bus") && summary.contains("timed out 0"),
        "{summary}"
    );
    assert!(
        summary.contains("verify") && summary.contains("same"),
        "{summary}"
    );
    // The stiffness measured through the real byte protocol is the simulated berry's.
    let doc = grasp(dir.path(), &["raspberry", "--port", &bus.path, "--json"]);
    let doc: serde_json::Value = serde_json::from_slice(&doc.stdout).unwrap();
    let k = doc["report"]["stiffness"]["k_n_per_m"].as_f64().unwrap();
    assert!((k - 60.96).abs() < 20.0, "measured k {k}");
}

#[test]
fn dropped_and_corrupt_replies_are_retried_over_the_pty() {
    let dir = tempfile::tempdir().unwrap();
    let bus = SimBus::start_with(
        dir.path(),
        "raspberry",
        &["--drop-every", "23", "--corrupt-every", "7"],
    );
    let o = grasp(
        dir.path(),
        &["raspberry", "--port", &bus.path, "--json", "--no-log"],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["report"]["outcome"]["kind"], "held");
    // The text output prints the counters: the faults were seen and retried.
    let o = grasp(dir.path(), &["raspberry", "--port", &bus.path, "--no-log"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}");
    let bus_line = out.lines().find(|l| l.starts_with("bus ")).unwrap();
    assert!(!bus_line.contains(" 0 retried"), "{bus_line}");
    assert!(!bus_line.contains(" 0 bad checksums"), "{bus_line}");
}

#[test]
fn scan_finds_both_ax12a() {
    let dir = tempfile::tempdir().unwrap();
    let bus = SimBus::start(dir.path(), "mandarin");
    let o = Command::new(BIN)
        .args(["scan", "--port", &bus.path, "--ids", "0-10"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}");
    let rows: Vec<&str> = out.lines().filter(|l| l.contains("AX-12A")).collect();
    assert_eq!(rows.len(), 2, "{out}");
    assert!(rows[0].trim_start().starts_with('1') && rows[1].trim_start().starts_with('2'));
}

/// Unplugged mid-grasp, the grasp ends on the port's own error (at the first failed
/// write), not by waiting out reply deadlines and retries.
#[test]
fn an_unplugged_gripper_is_a_clear_error_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let mut bus = SimBus::start(dir.path(), "mandarin");
    let mut child = Command::new(BIN)
        .args([
            "grasp", "mandarin", "--hold-s", "10", "--no-log", "--port", &bus.path,
        ])
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Mid-grasp: the first closing step is printed (the hold lasts 10 s more).
    let stdout = BufReader::new(child.stdout.take().unwrap());
    let mut lines = stdout.lines().map_while(Result::ok);
    let step = lines.by_ref().find(|l| l.contains(" close "));
    assert!(step.is_some(), "the grasp never closed");
    bus.child.kill().unwrap();
    bus.child.wait().unwrap();
    let status = wait_guarded(&mut child, "grasp after unplugging");
    let rest: Vec<String> = lines.collect();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains(&bus.path) && err.contains("connection failed"),
        "{err}"
    );
    assert!(!err.contains("no valid reply"), "waited for replies: {err}");
    assert!(!rest.iter().any(|l| l.starts_with("outcome")), "{rest:?}");
}

#[test]
fn a_missing_port_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let o = grasp(dir.path(), &["raspberry", "--port", "/dev/ttyDOESNOTEXIST"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("/dev/ttyDOESNOTEXIST") && err.contains("plugged in"),
        "{err}"
    );
    let o = grasp(dir.path(), &["raspberry", "--gripper", "magpie"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--port"));
}

/// The Torque Limit register of both servos, read over the pty with the project's own
/// Dynamixel bus.
fn torque_limits(path: &str) -> [u16; 2] {
    use deligrasp_core::dynamixel::{ax12, transport::open_serial, Bus};
    let mut bus = Bus::new(open_serial(path, 1_000_000).expect("the pty opens"));
    [1, 2].map(|id| {
        bus.read_register(id, ax12::TORQUE_LIMIT)
            .expect("the servo answers")
    })
}

#[test]
fn a_narrowed_config_keeps_the_torque_limit_below_its_force() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("gentle.toml");
    std::fs::write(&config, "[gripper]\nmax_force_n = 2.0\n").unwrap();
    // Holding at the end, the servos keep the grasp's torque limit to be read back
    // (released, they would all be at the minimum force's).
    let hold = dir.path().join("hold.toml");
    std::fs::write(&hold, "on_fault = \"hold\"\n").unwrap();
    // The 10 N baseline asks for five times the narrowed maximum.
    let run = |bus: &SimBus, extra: &[&str]| {
        let mut args = vec!["mandarin", "--strategy", "in_place_10n", "--no-log"];
        args.extend_from_slice(&["--calibration", hold.to_str().unwrap()]);
        args.extend_from_slice(&["--port", &bus.path]);
        args.extend_from_slice(extra);
        let o = grasp(dir.path(), &args);
        assert!(
            matches!(o.status.code(), Some(0 | 2)),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        torque_limits(&bus.path)
    };
    let narrowed = run(
        &SimBus::start(dir.path(), "mandarin"),
        &["--config", config.to_str().unwrap()],
    );
    // 2 N in all, 1 N per finger: load 122 on the MAGPIE's force curve.
    for torque in narrowed {
        assert!(0 < torque && torque <= 122, "{narrowed:?}");
    }
    // Without the narrowing the same grasp leaves more: the test can tell them apart.
    let fresh = tempfile::tempdir().unwrap();
    let full = run(&SimBus::start(fresh.path(), "mandarin"), &[]);
    assert!(full.iter().all(|&t| t > 122), "{narrowed:?} then {full:?}");
}
