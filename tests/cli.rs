//! End-to-end tests of the `deligrasp` binary: output, exit codes, bad input.

use std::path::Path;
use std::process::{Command, Output};

fn deligrasp_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Runs in an empty directory, so no stray deligrasp.toml is picked up.
fn deligrasp(args: &[&str]) -> Output {
    let dir = tempfile::tempdir().unwrap();
    deligrasp_in(dir.path(), args)
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn the_raspberry_is_held() {
    let o = deligrasp(&["grasp", "raspberry"]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    for expected in [
        "mass 5 g, mu 0.8, k 50 N/m",
        "F_min",
        "clamp target_force_n",
        "close",
        "HELD",
        "measured k",
    ] {
        assert!(out.contains(expected), "missing {expected:?} in\n{out}");
    }
}

#[test]
fn a_reader_that_leaves_does_not_stop_the_grasp() {
    // `deligrasp grasp raspberry | head -1`, at its worst: the reader is gone before the
    // first line, so every write to stdout fails.
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .args(["grasp", "raspberry"])
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    // The grasp goes on to its end and its log.
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    let logs: Vec<_> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .collect();
    assert_eq!(logs.len(), 1);
}

#[test]
fn json_output_describes_plan_and_report() {
    let o = deligrasp(&["grasp", "raspberry", "--json", "--seed", "3"]);
    assert_eq!(o.status.code(), Some(0));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["held"], true);
    assert_eq!(doc["report"]["outcome"]["kind"], "held");
    assert_eq!(doc["plan"]["estimates"]["mass_g"], 5.0);
    assert_eq!(doc["plan"]["params"]["target_force_n"], 0.15);
    assert!(doc["report"]["steps"].as_array().unwrap().len() > 2);
    assert!(doc["report"]["stiffness"]["k_n_per_m"].as_f64().unwrap() > 0.0);
    assert!(doc["log_path"]
        .as_str()
        .unwrap()
        .ends_with("_raspberry.mcap"));
    // Same seed, same run (the log's name carries the time, so leave it out).
    let run = |o: &Output| {
        let mut doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        doc.as_object_mut().unwrap().remove("log_path");
        doc
    };
    let again = deligrasp(&["grasp", "raspberry", "--json", "--seed", "3"]);
    assert_eq!(run(&o), run(&again));
}

#[test]
fn the_bag_of_rice_is_infeasible_and_nothing_moves() {
    let o = deligrasp(&["grasp", "bag of rice"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stdout(&o).contains("INFEASIBLE"), "{}", stdout(&o));
    let o = deligrasp(&["grasp", "bag of rice", "--json"]);
    assert_eq!(o.status.code(), Some(2));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["report"]["outcome"]["kind"], "infeasible");
    assert!(
        (doc["report"]["outcome"]["required_force_n"]
            .as_f64()
            .unwrap()
            - 19.62)
            .abs()
            < 1e-9
    );
    assert_eq!(doc["report"]["steps"].as_array().unwrap().len(), 0);
    assert_eq!(doc["report"]["timings"]["total_s"], 0.0);
}

#[test]
fn a_failed_grasp_exits_2() {
    let o = deligrasp(&["grasp", "raspberry", "--strategy", "force_limited"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stdout(&o).contains("DAMAGED"));
}

#[test]
fn bad_input_exits_1_naming_the_field() {
    let cases: &[(&[&str], &str)] = &[
        (&["grasp", "raspberry", "--mass-g", "-5"], "mass_g"),
        (&["grasp", "raspberry", "--mass-g", "0"], "mass_g"),
        (&["grasp", "raspberry", "--mass-g", "NaN"], "mass_g"),
        (&["grasp", "raspberry", "--mu", "3"], "friction_coefficient"),
        (&["grasp", "raspberry", "--mu", "0"], "friction_coefficient"),
        (&["grasp", "raspberry", "--k", "0"], "k_n_per_m"),
        (&["grasp", "raspberry", "--k", "-10"], "k_n_per_m"),
        (&["grasp", "raspberry", "--dx-mm", "0"], "dx_mm"),
        (&["grasp", "raspberry", "--width-mm", "200"], "width_mm"),
        (&["grasp", "raspberry", "--width-mm", "inf"], "width_mm"),
        (&["grasp", "raspberry", "--hold-s", "-1"], "hold_s"),
        (&["grasp", "raspberry", "--mass-g", "heavy"], "--mass-g"),
        (
            &["grasp", "raspberry", "--strategy", "yolo"],
            "[possible values: dg, dg_direct,",
        ),
        (
            &["grasp", "raspberry", "--object", "grand piano"],
            "grand piano",
        ),
    ];
    for (args, field) in cases {
        let o = deligrasp(args);
        assert_eq!(
            o.status.code(),
            Some(1),
            "{args:?}: {}{}",
            stdout(&o),
            stderr(&o)
        );
        assert!(
            stderr(&o).contains(field),
            "{args:?}: stderr lacks {field:?}: {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"), "{args:?}");
    }
}

#[test]
fn an_unknown_object_says_how_to_give_estimates() {
    let o = deligrasp(&["grasp", "grand piano"]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("--mass-g") && err.contains("--mu") && err.contains("--k"),
        "{err}"
    );
    let o = deligrasp(&[
        "grasp",
        "ceramic mug",
        "--mass-g",
        "350",
        "--mu",
        "0.5",
        "--k",
        "5000",
        "--width-mm",
        "80",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
}

#[test]
fn config_files_are_read_and_unknown_keys_named() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("deligrasp.toml"),
        "[controller]\nmax_stepz = 3\n",
    )
    .unwrap();
    let o = deligrasp_in(dir.path(), &["grasp", "raspberry"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("max_stepz"), "{}", stderr(&o));
    // A limit low enough makes the paper's noodle bag infeasible.
    std::fs::write(
        dir.path().join("strict.toml"),
        "[gripper]\nmax_force_n = 10.0\n",
    )
    .unwrap();
    let o = deligrasp_in(
        dir.path(),
        &["--config", "strict.toml", "grasp", "bag of noodles"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
    assert!(stdout(&o).contains("INFEASIBLE"));
    let o = deligrasp_in(
        dir.path(),
        &["--config", "missing.toml", "grasp", "raspberry"],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("missing.toml"));
}

#[test]
fn help_is_the_manual() {
    let o = deligrasp(&["grasp", "--help"]);
    assert_eq!(o.status.code(), Some(0));
    let out = stdout(&o);
    for expected in [
        "--mass-g",
        "--strategy",
        "--seed",
        "--realtime",
        "--hold-s",
        "Examples",
    ] {
        assert!(out.contains(expected), "missing {expected}");
    }
    let o = deligrasp(&["--help"]);
    assert!(stdout(&o).contains("Exit codes"));
    let o = deligrasp(&["objects"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("Raspberry"));
}

#[test]
fn json_errors_are_documents_on_stdout_too() {
    for args in [
        &["grasp", "wet sponge", "--json", "--no-log"][..],
        &["replay", "no-such-log.mcap", "--json"][..],
        // No LLM configured: the ranking fails after the arguments were read.
        &["ripeness", "--item", "avocado", "--k", "300", "--json"][..],
        // A usage error is a document too.
        &["grasp", "raspberry", "--strategy", "yolo", "--json"][..],
    ] {
        let o = deligrasp(args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        let doc: serde_json::Value = serde_json::from_slice(&o.stdout)
            .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", stdout(&o)));
        assert_eq!(doc["ok"], false, "{doc}");
        let message = doc["error"].as_str().unwrap();
        let first_words: String = message.chars().take(30).collect();
        assert!(
            stderr(&o).contains(&first_words),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    // Without --json, stdout stays empty on an error.
    let o = deligrasp(&["grasp", "wet sponge", "--no-log"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(o.stdout.is_empty(), "{}", stdout(&o));
}

#[test]
fn json_keeps_infinite_values_apart_from_absent_ones() {
    // A linear spring has stiffening_mm = inf: JSON spells it as the logs do, not null.
    let o = deligrasp(&["objects", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let objects = doc.as_array().unwrap();
    let spelled = |field: &str| objects.iter().filter(|x| x[field] == "Infinity").count();
    assert!(spelled("stiffening_mm") > 0, "{doc}");
    assert!(objects.iter().all(|x| !x["stiffening_mm"].is_null()));
    // The same in a grasp's document: the bag of rice is never damaged.
    let o = deligrasp(&["grasp", "bag of rice", "--json"]);
    let doc: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(
        doc["plan"]["sim_object"]["damage_force_n"], "Infinity",
        "{doc}"
    );
}

#[cfg(unix)]
#[test]
fn arguments_that_are_not_utf8_are_an_error_not_a_panic() {
    use std::ffi::OsStr;
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&OsStr]| {
        Command::new(env!("CARGO_BIN_EXE_deligrasp"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let cafe = OsStr::from_bytes(b"caf\xe9");
    let o = run(&[OsStr::new("grasp"), cafe]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("UTF-8"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    let bad_dir = OsStr::from_bytes(b"\xff");
    for json in [false, true] {
        let mut args = vec![
            OsStr::new("grasp"),
            OsStr::new("--log-dir"),
            bad_dir,
            OsStr::new("--bogus"),
        ];
        if json {
            args.push(OsStr::new("--json"));
        }
        let o = run(&args);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("--bogus"), "{}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
        if json {
            let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(doc["ok"], false);
        }
    }
}

#[test]
fn a_log_never_overwrites_an_existing_file() {
    let dir = tempfile::tempdir().unwrap();
    let earlier = dir.path().join("earlier.mcap");
    std::fs::write(&earlier, b"an earlier run").unwrap();
    let o = deligrasp_in(dir.path(), &["grasp", "raspberry", "--log", "earlier.mcap"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stderr(&o).contains("earlier.mcap") && stderr(&o).contains("exists"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&earlier).unwrap(), b"an earlier run");
    // Nothing ran: the refusal comes before the grasp.
    assert!(!stdout(&o).contains("close"), "{}", stdout(&o));
}

#[test]
fn settings_files_are_read_within_a_cap() {
    for flag in ["--config", "--calibration"] {
        let o = deligrasp(&["grasp", "raspberry", flag, "/dev/zero"]);
        assert_eq!(o.status.code(), Some(1), "{flag}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("/dev/zero") && stderr(&o).contains("larger than 1 MiB"),
            "{flag}: {}",
            stderr(&o)
        );
    }
}
