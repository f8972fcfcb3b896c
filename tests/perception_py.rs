//! `grasp --perception python:MODULE:FUNCTION` through the embedded interpreter (the
//! `embed-python` build, which `scripts/test.sh` makes and runs these with): a function
//! returning the object's points, one returning a mask, and one that raises, which ends
//! the run before anything moves with the traceback in the error.

#![cfg(all(unix, feature = "embed-python"))]

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::{read_servo_registers, ServoRegisters, SimBus, BIN};

/// A perception module as a lab would write one: the object is what is nearer than the
/// table (the farthest depth in the view).
const MODULE: &str = r#"
import numpy as np

def _object(depth):
    return depth < depth.max() - 1e-6

def points(description, depth, intrinsics):
    fx, fy, cx, cy = intrinsics
    v, u = np.nonzero(_object(depth))
    z = depth[v, u]
    print("seen", description)  # goes to stderr, not into --json's document
    return np.stack([(u - cx) * z / fx, (v - cy) * z / fy, z], axis=1)

def mask(description, depth, intrinsics):
    return _object(depth).astype(np.uint8)

def fails(description, depth, intrinsics):
    raise RuntimeError("the camera is unplugged")

def nothing(description, depth, intrinsics):
    return np.zeros((0, 3))
"#;

fn grasp(dir: &Path, function: &str, extra: &[&str]) -> Output {
    Command::new(BIN)
        .args(["grasp", "paper cup", "--json", "--no-log", "--perception"])
        .arg(format!("python:percept:{function}"))
        .args(extra)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn module_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("percept.py"), MODULE).unwrap();
    dir
}

#[test]
fn points_or_a_mask_from_python_set_the_width() {
    let dir = module_dir();
    for function in ["points", "mask"] {
        let out = grasp(dir.path(), function, &[]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{function}: {stderr}");
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        // The paper cup is 75 mm across; the synthetic camera sees it as an upright
        // cylinder, and its top rim is what both functions find.
        let width_mm = doc["plan"]["estimates"]["width_mm"].as_f64().unwrap();
        assert!((width_mm - 75.0).abs() < 1.5, "{function}: {width_mm} mm");
        assert!(
            stderr.contains(&format!("perceive python:percept:{function}: ")),
            "{stderr}"
        );
    }
}

#[test]
fn a_function_that_raises_or_finds_nothing_ends_the_run_before_anything_moves() {
    let dir = module_dir();
    let bus = SimBus::start(dir.path(), "paper cup");
    for (function, says) in [
        ("fails", "RuntimeError: the camera is unplugged"),
        ("nothing", "points"),
    ] {
        let out = grasp(dir.path(), function, &["--port", &bus.path]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{function}: {stderr}");
        assert!(
            stderr.contains("--perception") && stderr.contains(says),
            "{stderr}"
        );
        if function == "fails" {
            assert!(stderr.contains("Traceback"), "{stderr}");
        }
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(doc["ok"], false, "{doc}");
    }
    // The port was never opened: the servos are as they powered up.
    let servos = read_servo_registers(&bus.path);
    assert!(
        servos.iter().all(ServoRegisters::is_untouched),
        "{servos:?}"
    );
}
