//! `deligrasp sim-bus` itself: what `--link` may replace, that every stop removes the
//! link, and fault injection on command (flags and stdin), read back over the pty.

#![cfg(unix)]

mod common;

use std::io::Read;
use std::process::{Command, Stdio};

use common::{wait_guarded, SimBus, BIN};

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
