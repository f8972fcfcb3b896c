//! Every way a grasp can end, and what each leaves behind: the exit code, the run log
//! (finished, or its failure named), and, on the serial path, the gripper as the
//! calibration's `on_fault` says, read back from the virtual servos' registers.

#![cfg(unix)]

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};

use common::{read_servo_registers, send_signal, wait_guarded, ServoRegisters, SimBus, BIN};
use deligrasp_log::Run;

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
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
    if !seen.contains(" close ") {
        let (code, err) = finish(child);
        panic!("no closing step (exit {code:?}): {seen}{err}");
    }
    // Keep draining stdout so the grasp never blocks on a full pipe.
    std::thread::spawn(move || lines.for_each(drop));
    (child, seen)
}

/// Waits for `child` to exit; its exit code and stderr.
fn finish(mut child: Child) -> (Option<i32>, String) {
    let status = wait_guarded(&mut child, "the grasp");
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
        send_signal(&child, signal);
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
    send_signal(&child, "TERM");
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

/// Runs `grasp ARGS --hold-s 30 --log FIFO` where the FIFO's reader goes away mid-grasp,
/// as a log consumer that dies would: the log's next write fails with EPIPE.
fn grasp_into_a_fifo_that_closes(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let fifo = dir.join("log.fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success(), "mkfifo");
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::File::open(fifo).unwrap())
    };
    let fifo = fifo.to_str().unwrap();
    let args = [args, &["--hold-s", "30", "--log", fifo]].concat();
    let (child, _) = grasp_until_closing(dir, &args);
    drop(reader.join().unwrap());
    finish(child)
}

#[test]
fn a_log_that_fails_mid_grasp_stops_it_at_once_and_names_the_os_error() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = grasp_into_a_fifo_that_closes(dir.path(), &["raspberry", "--realtime"]);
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

// ---- The serial path: `deligrasp sim-bus` serves two emulated AX-12A, and after each
// ---- run the test reads their registers back over the pty.

fn assert_released(bus: &SimBus, what: &str) {
    let servos = read_servo_registers(&bus.path);
    assert!(
        servos.iter().all(ServoRegisters::is_released),
        "{what}: not released: {servos:?}"
    );
}

fn assert_untouched(bus: &SimBus, what: &str) {
    let servos = read_servo_registers(&bus.path);
    assert!(
        servos.iter().all(ServoRegisters::is_untouched),
        "{what}: moved: {servos:?}"
    );
}

/// A calibration file in `dir`: the MAGPIE's, leaving the gripper as `on_fault` says, with
/// reply deadlines generous enough for a loaded test machine (many sim-bus servers and
/// grasps run at once; a starved one must not read as a silent motor).
fn calibration(dir: &Path, on_fault: &str) -> String {
    let path = dir.join(format!("{on_fault}.toml"));
    let text = format!("on_fault = \"{on_fault}\"\nreply_timeout_ms = 250\nretries = 4\n");
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// Runs `grasp ARGS --port LINK` against a fresh sim-bus serving `object` with `extra`
/// sim-bus arguments; the sim-bus stays up for the registers to be read. Without a
/// `--calibration` in ARGS, the MAGPIE's with [`calibration`]'s deadlines is used.
fn grasp_on_sim_bus(dir: &Path, object: &str, extra: &[&str], args: &[&str]) -> (SimBus, Output) {
    let bus = SimBus::start_with(dir, object, extra);
    let mut args = [args, &["--port", &bus.path]].concat();
    let tolerant = calibration(dir, "release");
    if !args.contains(&"--calibration") {
        args.extend(["--calibration", &tolerant]);
    }
    let o = common::grasp(dir, &args);
    (bus, o)
}

#[test]
fn a_held_grasp_on_the_serial_path_releases_the_gripper_and_finishes_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("held.mcap");
    let args = [
        "raspberry",
        "--hold-s",
        "0.2",
        "--log",
        log.to_str().unwrap(),
    ];
    let (bus, o) = grasp_on_sim_bus(dir.path(), "raspberry", &[], &args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("gripper released"), "{}", text(&o));
    assert_released(&bus, "held");
    let run = Run::read_file(&log).unwrap();
    assert!(!run.truncated && run.outcome.unwrap().report.is_some());
}

#[test]
fn a_failed_grasp_on_the_serial_path_releases_the_gripper() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("deligrasp.toml"),
        "[controller]\nmax_steps = 2\n",
    )
    .unwrap();
    let (bus, o) = grasp_on_sim_bus(dir.path(), "raspberry", &[], &["raspberry", "--no-log"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("ABORTED"), "{}", text(&o));
    assert_released(&bus, "aborted by a guard");
}

#[test]
fn refusals_before_the_grasp_never_open_the_port() {
    let dir = tempfile::tempdir().unwrap();
    let calibration = dir.path().join("bad.toml");
    std::fs::write(&calibration, "ids = [1, 1]\n").unwrap();
    let log = dir.path().join("refused.mcap");
    let log_arg = log.to_str().unwrap();
    let cal_arg = calibration.to_str().unwrap();
    // (arguments, exit code, what the error names, whether a log is written)
    for (args, code, named, logged) in [
        (&["bag of rice"][..], 2, "INFEASIBLE", true),
        (&["raspberry", "--mass-g", "-1"], 1, "mass_g", false),
        (&["raspberry", "--calibration", cal_arg], 1, "ids", false),
    ] {
        let _ = std::fs::remove_file(&log);
        let args = [args, &["--log", log_arg]].concat();
        let (bus, o) = grasp_on_sim_bus(dir.path(), "raspberry", &[], &args);
        assert_eq!(o.status.code(), Some(code), "{named}: {}", text(&o));
        assert!(text(&o).contains(named), "{}", text(&o));
        assert_untouched(&bus, named);
        // An infeasible plan is a run that ended before moving, and is recorded; bad
        // input is refused before a log is started.
        assert_eq!(log.exists(), logged, "{named}");
        if logged {
            let outcome = Run::read_file(&log).unwrap().outcome.unwrap();
            assert_eq!(outcome.report.unwrap().outcome.name(), "infeasible");
        }
    }
    let (bus, o) = grasp_on_sim_bus(
        dir.path(),
        "raspberry",
        &[],
        &["raspberry", "--log", "/dev/full"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("No space left on device"), "{}", text(&o));
    assert_untouched(&bus, "a log that cannot be written");
}

#[test]
fn a_servo_fault_mid_grasp_fails_it_naming_the_motor_and_leaves_it_safe() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("fault.mcap");
    let (bus, o) = grasp_on_sim_bus(
        dir.path(),
        "raspberry",
        &["--inject", "overload:1@sync_write=3"],
        &["raspberry", "--log", log.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("motor 1") && text(&o).contains("overload"),
        "{}",
        text(&o)
    );
    let [left, right] = read_servo_registers(&bus.path);
    // The overloaded motor's Alarm Shutdown took its Torque Limit to 0 and the driver
    // turned its torque off rather than power it again; the other was released.
    assert!(left.torque_limit == 0 && !left.torque_enabled, "{left:?}");
    assert!(right.is_released(), "{right:?}");
    let run = Run::read_file(&log).unwrap();
    assert!(!run.truncated);
    assert!(run.outcome.unwrap().error.unwrap().contains("motor 1"));
    assert!(!run.servo_errors.is_empty());
}

#[test]
fn lost_replies_fail_the_grasp_and_the_release_still_reaches_the_servos() {
    let dir = tempfile::tempdir().unwrap();
    let (mut bus, o) = grasp_on_sim_bus(
        dir.path(),
        "raspberry",
        &["--commands", "--inject", "drop:1@sync_write=3"],
        &["raspberry", "--no-log"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("motor 1"), "{}", text(&o));
    // The safe command needs no reply, so it got through; now let the replies through
    // to read the registers.
    assert!(bus.command("clear").starts_with("ok"));
    assert_released(&bus, "lost replies");
}

/// Starts a long raspberry grasp on `bus` logging to `log`, leaving the gripper as
/// `on_fault` says, and returns mid-closing.
fn serial_grasp_until_closing(dir: &Path, bus: &SimBus, log: &Path, on_fault: &str) -> Child {
    let (log, calibration) = (log.to_str().unwrap(), calibration(dir, on_fault));
    let args = [
        "raspberry",
        "--hold-s",
        "30",
        "--port",
        &bus.path,
        "--log",
        log,
        "--calibration",
        &calibration,
    ];
    grasp_until_closing(dir, &args).0
}

#[test]
fn a_port_lost_mid_grasp_ends_it_with_the_log_finished() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("lost.mcap");
    let mut bus = SimBus::start(dir.path(), "raspberry");
    let child = serial_grasp_until_closing(dir.path(), &bus, &log, "release");
    bus.child.kill().unwrap();
    bus.child.wait().unwrap();
    let (code, err) = finish(child);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains(&bus.path) || err.contains("motor"), "{err}");
    // The gripper is gone with the port, and the error says its safe state was not
    // reached; the log is finished and says why the run ended.
    assert!(err.contains("making the gripper safe failed"), "{err}");
    let run = Run::read_file(&log).unwrap();
    assert!(!run.truncated);
    assert!(run.outcome.unwrap().error.is_some());
}

#[test]
fn each_stop_signal_on_the_serial_path_leaves_the_gripper_as_on_fault_says() {
    for (on_fault, signal) in [
        ("release", "INT"),
        ("release", "TERM"),
        ("release", "HUP"),
        ("hold", "TERM"),
        ("torque_off", "TERM"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("stopped.mcap");
        let bus = SimBus::start(dir.path(), "raspberry");
        let child = serial_grasp_until_closing(dir.path(), &bus, &log, on_fault);
        send_signal(&child, signal);
        let (code, err) = finish(child);
        let what = format!("{on_fault} on SIG{signal}");
        assert_eq!(code, Some(1), "{what}: {err}");
        assert!(
            err.contains(&format!("interrupted by SIG{signal}")),
            "{what}: {err}"
        );
        let servos = read_servo_registers(&bus.path);
        let released = ServoRegisters::is_released;
        match on_fault {
            "release" => assert!(servos.iter().all(released), "{what}: {servos:?}"),
            // Still holding the grasp's force, above the release's smallest.
            "hold" => assert!(
                servos
                    .iter()
                    .all(|s| s.torque_enabled && !released(s) && s.torque_limit > 30),
                "{what}: {servos:?}"
            ),
            _ => assert!(
                servos.iter().all(|s| !s.torque_enabled),
                "{what}: {servos:?}"
            ),
        }
        let run = Run::read_file(&log).unwrap();
        assert!(!run.truncated, "{what}");
        assert!(run.outcome.unwrap().interrupted, "{what}");
    }
}

#[test]
fn a_log_that_fails_mid_grasp_on_the_serial_path_releases_the_gripper() {
    let dir = tempfile::tempdir().unwrap();
    let bus = SimBus::start(dir.path(), "raspberry");
    let calibration = calibration(dir.path(), "release");
    let args = [
        "raspberry",
        "--port",
        &bus.path,
        "--calibration",
        &calibration,
    ];
    let (code, err) = grasp_into_a_fifo_that_closes(dir.path(), &args);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("Broken pipe"), "{err}");
    assert_released(&bus, "a log that failed mid-grasp");
}

/// The servos hold the grasp: torque on at more than the release's smallest force.
fn holding(servo: &ServoRegisters) -> bool {
    servo.torque_enabled && servo.torque_limit > 30 && !servo.is_released()
}

#[test]
fn a_held_grasp_and_a_servo_fault_end_as_each_on_fault_says() {
    for on_fault in ["hold", "torque_off"] {
        let dir = tempfile::tempdir().unwrap();
        let cal = calibration(dir.path(), on_fault);
        let args = ["raspberry", "--hold-s", "0.2", "--no-log", "--json"];
        let args = [&args[..], &["--calibration", &cal]].concat();
        let (bus, o) = grasp_on_sim_bus(dir.path(), "raspberry", &[], &args);
        assert_eq!(o.status.code(), Some(0), "{on_fault}: {}", text(&o));
        let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(doc["safe_state"], on_fault, "{doc}");
        let servos = read_servo_registers(&bus.path);
        match on_fault {
            "hold" => assert!(servos.iter().all(holding), "held, {on_fault}: {servos:?}"),
            _ => assert!(
                !servos.iter().any(|s| s.torque_enabled),
                "held, {on_fault}: {servos:?}"
            ),
        }
        // A servo fault: the error document says how the gripper was left.
        let dir = tempfile::tempdir().unwrap();
        let calibration = calibration(dir.path(), on_fault);
        let args = [
            "raspberry",
            "--no-log",
            "--json",
            "--calibration",
            &calibration,
        ];
        let inject = ["--inject", "overload:1@sync_write=3"];
        let (bus, o) = grasp_on_sim_bus(dir.path(), "raspberry", &inject, &args);
        assert_eq!(o.status.code(), Some(1), "{on_fault}: {}", text(&o));
        let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(
            (&doc["ok"], &doc["safe_state"]),
            (&false.into(), &on_fault.into())
        );
        let [left, right] = read_servo_registers(&bus.path);
        assert!(!left.has_torque(), "the overloaded motor: {left:?}");
        match on_fault {
            "hold" => assert!(holding(&right), "fault, {on_fault}: {right:?}"),
            _ => assert!(!right.torque_enabled, "fault, {on_fault}: {right:?}"),
        }
    }
}

#[test]
fn every_json_document_of_a_grasp_says_where_its_log_and_gripper_are() {
    let dir = tempfile::tempdir().unwrap();
    let refused = common::grasp(dir.path(), &["raspberry", "--mass-g", "-1", "--json"]);
    let held = common::grasp(dir.path(), &["raspberry", "--json", "--no-log"]);
    for o in [refused, held] {
        let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for key in ["log_path", "log_error", "safe_state"] {
            assert!(doc.get(key).is_some(), "no {key}: {doc}");
        }
    }
}
