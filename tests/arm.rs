//! The paper's pick on loopback: `sim-bus` (the MAGPIE), `sim-arm` (a UR controller) and
//! `grasp --port ... --arm ur:HOST`, which closes, lifts, holds, sets the object down and
//! opens; and each arm fault mid-lift ending the grasp with the fingers as `on_fault` says,
//! the arm at rest and the log finished.

#![cfg(unix)]

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{read_servo_registers, wait_guarded, ServoRegisters, SimArm, SimBus, BIN};
use deligrasp_core::controller::Phase;
use deligrasp_log::reader::Run;

/// One pick at a time: sim-bus's physics runs on the wall clock, so five picks sharing
/// two cores would each see the others' load as a slow gripper.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// Reply deadlines generous enough for a loaded test machine; release on a fault.
fn calibration(dir: &Path) -> String {
    let path = dir.join("release.toml");
    std::fs::write(
        &path,
        "on_fault = \"release\"\nreply_timeout_ms = 250\nretries = 4\n",
    )
    .unwrap();
    path.to_str().unwrap().to_string()
}

fn grasp_args(object: &str, bus: &SimBus, arm: &SimArm, dir: &Path, log: &Path) -> Vec<String> {
    [
        "grasp",
        object,
        "--json",
        "--hold-s",
        "0.3",
        "--port",
        &bus.path,
        "--arm",
        &format!("ur:{}", arm.host),
        "--calibration",
        &calibration(dir),
        "--log",
        log.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

#[test]
fn the_pick_lifts_holds_sets_down_and_opens() {
    let _one = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let bus = SimBus::start(dir.path(), "raspberry");
    let mut arm = SimArm::start(1);
    let (z0, _) = arm.z_m_and_moving();
    let log = dir.path().join("pick.mcap");
    let out = Command::new(BIN)
        .args(grasp_args("raspberry", &bus, &arm, dir.path(), &log))
        .output()
        .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(doc["outcome"], "held", "{doc}");
    assert_eq!(
        (
            doc["report"]["lifted"].as_bool(),
            doc["report"]["set_down"].as_bool()
        ),
        (Some(true), Some(true))
    );
    // The arm is back where it started, at rest; the fingers let go.
    let z = arm.z_m_at_rest(Duration::from_secs(1));
    assert!(z.is_some_and(|z| (z - z0).abs() < 0.001), "z {z:?} vs {z0}");
    let servos = read_servo_registers(&bus.path);
    assert!(servos.iter().all(ServoRegisters::is_released), "{servos:?}");
    // The log replays to the same commands, the set-down's opening among them.
    let run = Run::read_file(&log).unwrap();
    assert!(run.metadata.as_ref().is_some_and(|m| m.arm_lifts));
    // The arm's path is in the log: up by the lift's 50 mm, back down, each reading a
    // tool pose on /tf (in metres, in the base frame).
    let z_mm: Vec<f64> = run.arm.iter().map(|a| a.position_mm[2]).collect();
    let (first, last) = (z_mm.first().copied(), z_mm.last().copied());
    let top = z_mm.iter().copied().fold(f64::MIN, f64::max);
    let start = first.expect("the log has the arm's readings");
    assert!((top - start - 50.0).abs() < 1.0, "{start} -> {top} mm");
    assert!(last.is_some_and(|z| (z - start).abs() < 1.0), "{last:?}");
    // Read with every sample: at rest while closing, moving only while it lifts, holds
    // and sets down.
    let moving: Vec<Phase> = run
        .arm
        .iter()
        .filter(|a| a.moving)
        .map(|a| a.phase)
        .collect();
    assert!(
        !moving.is_empty() && moving.iter().all(|p| *p == Phase::Hold),
        "{moving:?}"
    );
    assert!(run.arm.iter().any(|a| a.phase == Phase::Close));
    assert_eq!(run.tool_poses.len(), run.arm.len());
    let pose = &run.tool_poses[0];
    assert_eq!(
        (pose.parent_frame_id.as_str(), pose.child_frame_id.as_str()),
        ("base", "tool")
    );
    assert!((pose.translation.z * 1000.0 - start).abs() < 1e-6);
    let summary = Command::new(BIN).arg("replay").arg(&log).output().unwrap();
    let summary = String::from_utf8_lossy(&summary.stdout);
    let rose = summary
        .split("the tool rose ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|mm| mm.parse::<f64>().ok());
    assert!(rose.is_some_and(|mm| (mm - 50.0).abs() < 1.0), "{summary}");
    let replay = Command::new(BIN)
        .args(["replay", "--verify"])
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(
        replay.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&replay.stdout)
    );
}

/// The noodles, planned as 191 g with mu 0.4 and k 16000 N/m (so each slip answer adds
/// 3.2 N), hanging from the arm with a true mu of 0.2: the lift's weight is more than the
/// planned grip's friction carries.
fn slipping_pick(respond_to_slip: bool) -> (Option<i32>, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let arm = SimArm::start(if respond_to_slip { 6 } else { 7 });
    let host = format!("ur:{}", arm.host);
    let bus = SimBus::start_with(dir.path(), "noodles", &["--arm", &host, "--mu", "0.2"]);
    let config = dir.path().join("slip.toml");
    std::fs::write(
        &config,
        format!("[controller]\nrespond_to_slip = {respond_to_slip}\n"),
    )
    .unwrap();
    let log = dir.path().join("slip.mcap");
    let mut args = grasp_args("noodles", &bus, &arm, dir.path(), &log);
    let estimates = ["--mass-g", "191", "--mu", "0.4", "--k", "16000"];
    args.extend(
        estimates
            .iter()
            .chain(&["--width-mm", "90", "--dx-mm", "2"])
            .map(|a| a.to_string()),
    );
    let out = Command::new(BIN)
        .arg("--config")
        .arg(&config)
        .args(args)
        .output()
        .unwrap();
    let doc = serde_json::from_slice(&out.stdout).unwrap_or_default();
    let servos = read_servo_registers(&bus.path);
    assert!(servos.iter().all(ServoRegisters::is_released), "{servos:?}");
    (out.status.code(), doc)
}

#[test]
fn slip_during_the_lift_is_answered_and_the_object_held() {
    let _one = one_at_a_time();
    let (code, doc) = slipping_pick(true);
    assert_eq!(
        (code, doc["outcome"].as_str()),
        (Some(0), Some("held")),
        "{doc}"
    );
    let report = &doc["report"];
    assert!(report["slip_events"].as_u64() >= Some(1), "{report}");
    let phases: Vec<&str> = report["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s["phase"].as_str())
        .collect();
    assert!(phases.contains(&"slip_response"), "{phases:?}");
    // Squeezed harder than at closing, and still holding at the end of the hold.
    let (closing, end) = (&report["contact_force_n"], &report["final_contact_force_n"]);
    assert!(end.as_f64() > closing.as_f64(), "{closing} -> {end}");
    // Unanswered, the same slip drops the noodles.
    let (code, doc) = slipping_pick(false);
    assert_eq!(
        (code, doc["outcome"].as_str()),
        (Some(2), Some("slipped")),
        "{doc}"
    );
}

#[test]
fn a_protective_stop_a_dropped_connection_or_sigterm_mid_lift_leaves_everything_safe() {
    let _one = one_at_a_time();
    for (tag, fault) in [(2, "protective_stop"), (3, "drop"), (5, "TERM")] {
        let dir = tempfile::tempdir().unwrap();
        let bus = SimBus::start(dir.path(), "raspberry");
        let mut arm = SimArm::start(tag);
        let (z0, _) = arm.z_m_and_moving();
        let log = dir.path().join("fault.mcap");
        let mut grasp = Command::new(BIN)
            .args(grasp_args("raspberry", &bus, &arm, dir.path(), &log))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Mid-lift: once the tool has risen 5 mm.
        let deadline = Instant::now() + Duration::from_secs(20);
        while arm.z_m_and_moving().0 - z0 < 0.005 {
            assert!(Instant::now() < deadline, "{fault}: the arm never lifted");
            std::thread::sleep(Duration::from_millis(5));
        }
        match fault {
            "TERM" => common::send_signal(&grasp, fault),
            _ => assert!(arm.command(fault).starts_with("ok"), "{fault}"),
        }
        let status = wait_guarded(&mut grasp, "grasp");
        let out = grasp.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(status.code(), Some(1), "{fault}: {stderr}");
        let named = match fault {
            "TERM" => "interrupted".to_string(),
            _ => format!("arm ur:{}", arm.host),
        };
        assert!(stderr.contains(&named), "{fault}: {stderr}");
        // The fingers released (on_fault), the arm at rest, the log finished with the error.
        let servos = read_servo_registers(&bus.path);
        assert!(
            servos.iter().all(ServoRegisters::is_released),
            "{fault}: {servos:?}"
        );
        let at_rest = arm.z_m_at_rest(Duration::from_secs(1));
        assert!(at_rest.is_some(), "{fault}: the arm still moves");
        let run = Run::read_file(&log).unwrap();
        let outcome = run.outcome.expect("the log has its outcome");
        let ended = match fault {
            "TERM" => outcome.interrupted,
            _ => outcome
                .error
                .as_deref()
                .is_some_and(|e| e.contains("arm ur:")),
        };
        assert!(ended, "{fault}: {outcome:?}");
    }
}

#[test]
fn a_lift_past_the_arm_limits_is_refused_before_anything_moves() {
    let _one = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let bus = SimBus::start(dir.path(), "raspberry");
    let mut arm = SimArm::start(4);
    let (z0, _) = arm.z_m_and_moving();
    let config = dir.path().join("high.toml");
    std::fs::write(&config, "[controller.lift]\nheight_mm = 150.0\n").unwrap();
    let log = dir.path().join("refused.mcap");
    let out = Command::new(BIN)
        .arg("--config")
        .arg(&config)
        .args(grasp_args("raspberry", &bus, &arm, dir.path(), &log))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("controller.lift.height_mm") && stderr.contains("[arm]"),
        "{stderr}"
    );
    assert_eq!(arm.z_m_and_moving(), (z0, false));
    // The port was never opened: the servos are as they powered up.
    let servos = read_servo_registers(&bus.path);
    assert!(
        servos.iter().all(ServoRegisters::is_untouched),
        "{servos:?}"
    );
}

#[test]
fn on_the_simulated_arm_a_real_gripper_goes_through_the_whole_pick() {
    let _one = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let bus = SimBus::start(dir.path(), "raspberry");
    let log = dir.path().join("bench.mcap");
    let calibration = calibration(dir.path());
    let out = Command::new(BIN)
        .args(["grasp", "raspberry", "--json", "--hold-s", "0.3"])
        .args([
            "--port",
            &bus.path,
            "--arm",
            "sim",
            "--calibration",
            &calibration,
        ])
        .arg("--log")
        .arg(&log)
        .output()
        .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    assert_eq!(out.status.code(), Some(0), "{doc}");
    let report = &doc["report"];
    assert_eq!(
        (report["lifted"].as_bool(), report["set_down"].as_bool()),
        (Some(true), Some(true))
    );
    let servos = read_servo_registers(&bus.path);
    assert!(servos.iter().all(ServoRegisters::is_released), "{servos:?}");
    let run = Run::read_file(&log).unwrap();
    let top = run
        .arm
        .iter()
        .map(|a| a.position_mm[2])
        .fold(f64::MIN, f64::max);
    assert!((top - 50.0).abs() < 1e-6, "{top}");
    // sim-bus has nothing to follow in a simulated arm.
    let refused = Command::new(BIN)
        .args(["sim-bus", "--pty", "--arm", "sim"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        refused.status.code() == Some(1) && stderr.contains("--arm"),
        "{stderr}"
    );
}
