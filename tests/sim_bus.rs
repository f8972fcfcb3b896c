//! `deligrasp sim-bus` itself: what `--link` may replace, that every stop removes the
//! link, and fault injection on command (flags and stdin), read back over the pty.

#![cfg(unix)]

mod common;

use std::io::Read;
use std::process::{Command, Stdio};

use common::{read_servo_registers, wait_guarded, SimBus, BIN};
use deligrasp_core::dynamixel::protocol1::ErrorFlags;

#[test]
fn link_refuses_to_replace_a_regular_file() {
    let dir = tempfile::tempdir().unwrap();
    let precious = dir.path().join("notes.txt");
    std::fs::write(&precious, "do not delete").unwrap();
    let mut child = Command::new(BIN)
        .args(["sim-bus", "--pty", "--link"])
        .arg(&precious)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A refusal prints no path; a served pty would, so stop it to keep the test short.
    let mut out = String::new();
    let mut first = [0u8; 1];
    if child.stdout.as_mut().unwrap().read(&mut first).unwrap() > 0 {
        out.push(char::from(first[0]));
        let _ = child.kill();
    }
    let status = wait_guarded(&mut child, "sim-bus");
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(status.code(), Some(1), "stdout {out:?}, stderr {err}");
    assert!(
        err.contains(&precious.display().to_string()) && err.contains("not a symlink"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&precious).unwrap(), "do not delete");
}

#[test]
fn a_stale_link_is_replaced_and_removed_at_the_end() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("magpie");
    // What a killed run leaves behind: a link to a pty that is gone.
    std::os::unix::fs::symlink("/dev/pts/does-not-exist", &link).unwrap();
    let bus = SimBus::start(dir.path(), "raspberry");
    assert!(std::fs::read_link(&link).unwrap().starts_with("/dev/"));
    let status = bus.stop("TERM");
    assert_eq!(status.code(), Some(0));
    assert!(link.symlink_metadata().is_err(), "link left behind");
}

/// A stop on request is a server's normal end: exit 0, the link removed.
#[test]
fn every_stop_signal_removes_the_link_and_exits_0() {
    for signal in ["TERM", "HUP", "INT"] {
        let dir = tempfile::tempdir().unwrap();
        let bus = SimBus::start(dir.path(), "raspberry");
        let link = std::path::PathBuf::from(&bus.path);
        assert!(link.symlink_metadata().is_ok());
        let stderr_path = bus.stderr_path.clone();
        let status = bus.stop(signal);
        let err = std::fs::read_to_string(stderr_path).unwrap_or_default();
        assert_eq!(status.code(), Some(0), "SIG{signal}: {err}");
        assert!(
            link.symlink_metadata().is_err(),
            "SIG{signal} left the link: {err}"
        );
        assert!(err.contains("stopped after"), "SIG{signal}: {err}");
    }
}

/// Two signals at once: whether the first ends the server normally or the second ends
/// the process at once (128 + 15), the link is gone either way.
#[test]
fn a_second_signal_still_removes_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let mut bus = SimBus::start(dir.path(), "raspberry");
    let link = std::path::PathBuf::from(&bus.path);
    common::send_signal(&bus.child, "INT");
    common::send_signal(&bus.child, "TERM");
    let status = common::wait_guarded(&mut bus.child, "sim-bus");
    assert!(
        matches!(status.code(), Some(0 | 143)),
        "{status:?}: {}",
        bus.stderr()
    );
    assert!(
        link.symlink_metadata().is_err(),
        "the link is left: {}",
        bus.stderr()
    );
}

fn grasp(dir: &std::path::Path, port: &str) -> std::process::Output {
    common::grasp(dir, &["raspberry", "--no-log", "--port", port])
}

#[test]
fn an_overload_injected_mid_grasp_fails_it_and_shuts_motor_1_down() {
    let dir = tempfile::tempdir().unwrap();
    let bus = SimBus::start_with(
        dir.path(),
        "raspberry",
        &["--inject", "overload:1@sync_write=3"],
    );
    let o = grasp(dir.path(), &bus.path);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("motor 1 ") && err.contains("overload"),
        "{err}"
    );
    // sim-bus still serves: the servos, read back as the grasp left them.
    let [motor1, motor2] = read_servo_registers(&bus.path);
    assert_eq!(motor1.torque_limit, 0, "alarm shutdown: {motor1:?}");
    assert!(!motor1.has_torque(), "{motor1:?}");
    assert_eq!(motor1.error, ErrorFlags::OVERLOAD, "the overload lasts");
    assert!(motor2.is_released(), "on_fault = release: {motor2:?}");
    assert!(motor2.error.is_empty());
}

#[test]
fn faults_are_injected_and_cleared_on_command() {
    let dir = tempfile::tempdir().unwrap();
    let mut bus = SimBus::start_with(dir.path(), "raspberry", &["--commands"]);
    assert_eq!(bus.command("inject overload 2"), "ok inject overload:2");
    let o = grasp(dir.path(), &bus.path);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("motor 2 ") && err.contains("overload"),
        "{err}"
    );
    assert_eq!(
        read_servo_registers(&bus.path)[1].error,
        ErrorFlags::OVERLOAD
    );
    assert_eq!(bus.command("clear"), "ok clear");
    let o = grasp(dir.path(), &bus.path);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let registers = read_servo_registers(&bus.path);
    assert!(
        registers.iter().all(|r| r.error.is_empty()),
        "{registers:?}"
    );
    // Bad commands are answered and change nothing.
    let answer = bus.command("inject melted:1");
    assert!(
        answer.starts_with("error: ") && answer.contains("\"melted\""),
        "{answer}"
    );
    let answer = bus.command("inject overload:7");
    assert!(answer.contains("motor 7 is not on this bus"), "{answer}");
    assert!(bus.command("explode").starts_with("error: unknown command"));
}

#[test]
fn a_bad_inject_flag_is_named() {
    for (spec, problem) in [
        ("melted:1", "unknown kind \"melted\""),
        ("overload:7", "motor 7 is not on this bus"),
        ("overload:1@soon", "unknown trigger \"soon\""),
    ] {
        let o = Command::new(BIN)
            .args(["sim-bus", "--pty", "--inject", spec])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{spec}: {err}");
        assert!(err.contains(spec) && err.contains(problem), "{spec}: {err}");
        assert!(o.stdout.is_empty(), "{spec}: served anyway");
    }
}
