//! Limits the hardware cannot exceed, end to end: a config that widens the gripper's
//! limits and a calibration that describes a gripper that cannot be are refused with
//! exit 1, naming the file and the field, before anything is planned or any port opened.

use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_deligrasp");

/// A port that is not there: an error naming it means the port was tried.
const NO_PORT: &str = "/dev/ttyDOESNOTEXIST";

fn grasp(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(["grasp", "raspberry", "--no-log"])
        .args(args)
        .current_dir(dir)
        .output()
        .expect("grasp runs")
}

/// Runs a grasp that must be refused with exit 1 and returns its stderr.
fn refused(dir: &Path, args: &[&str]) -> String {
    let o = grasp(dir, args);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {out}{err}");
    // Refused before planning: no plan, nothing moved.
    assert!(!out.contains("target"), "{args:?}: planned anyway: {out}");
    err
}

#[test]
fn a_config_that_widens_the_magpie_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (line, field, range) in [
        ("max_force_n = 17.0", "gripper.max_force_n", "[0.15, 16] N"),
        (
            "max_force_n = 1000.0",
            "gripper.max_force_n",
            "[0.15, 16] N",
        ),
        (
            "max_aperture_mm = 1000.0",
            "gripper.max_aperture_mm",
            "[1, 105] mm",
        ),
    ] {
        let file = dir.path().join("wide.toml");
        std::fs::write(&file, format!("[gripper]\n{line}\n")).unwrap();
        let config = file.to_str().unwrap();
        // Simulated and on a real gripper alike (the port is never tried).
        for port in [&[][..], &["--port", NO_PORT][..]] {
            let mut args = vec!["--config", config];
            args.extend_from_slice(port);
            let err = refused(dir.path(), &args);
            for part in [config, field, range, "the MAGPIE's range", "narrow"] {
                assert!(err.contains(part), "{line} {port:?}: {part:?} not in {err}");
            }
            assert!(!err.contains(NO_PORT), "{line}: the port was tried: {err}");
        }
    }
}

#[test]
fn a_bad_calibration_is_refused_before_the_port_is_opened() {
    let dir = tempfile::tempdir().unwrap();
    let same_signs = "[[linkage.fingers]]\nzero_deg = 150.0\nsign = 1.0\n\
                      [[linkage.fingers]]\nzero_deg = 155.0\nsign = 1.0\n";
    for (text, field) in [
        ("[linkage]\ncrank_mm = 1000.0\n", "linkage.crank_mm"),
        ("[linkage]\ncrank_mm = 1e-9\n", "linkage.crank_mm"),
        (
            "[linkage]\nservo_x_offset_mm = 1000.0\n",
            "linkage.servo_x_offset_mm",
        ),
        (same_signs, "linkage.fingers.sign"),
        (
            "finger_angle_limits_deg = [[150.0, 150.0], [155.0, 155.0]]\n",
            "finger_angle_limits_deg",
        ),
        ("ids = [1, 2, 3]\n", "ids"),
        ("[limits]\nmax_force_n = 40.0\n", "limits.max_force_n"),
    ] {
        let file = dir.path().join("bad-calibration.toml");
        std::fs::write(&file, text).unwrap();
        let calibration = file.to_str().unwrap();
        let err = refused(
            dir.path(),
            &["--port", NO_PORT, "--calibration", calibration],
        );
        assert!(err.contains(calibration), "{text}: {err}");
        assert!(err.contains(field), "{text}: {field:?} not in {err}");
        assert!(
            err.contains("expected"),
            "{text}: no allowed range in {err}"
        );
        assert!(!err.contains(NO_PORT), "{text}: the port was tried: {err}");
    }
}

#[test]
fn a_config_may_not_widen_the_calibrations_limits() {
    let dir = tempfile::tempdir().unwrap();
    let calibration = dir.path().join("gentle.toml");
    std::fs::write(&calibration, "[limits]\nmax_force_n = 8.0\n").unwrap();
    let config = dir.path().join("deligrasp.toml");
    std::fs::write(&config, "[gripper]\nmax_force_n = 10.0\n").unwrap();
    let err = refused(
        dir.path(),
        &[
            "--port",
            NO_PORT,
            "--calibration",
            calibration.to_str().unwrap(),
        ],
    );
    for part in [
        "deligrasp.toml",
        "gripper.max_force_n",
        "[0.15, 8] N",
        "gentle.toml",
    ] {
        assert!(err.contains(part), "{part:?} not in {err}");
    }
    assert!(!err.contains(NO_PORT), "the port was tried: {err}");
}
