//! One validation for every input: `plan`, `grasp` and `ripeness` refuse the same values
//! with the same message (the field, the value as given, the allowed range), before a
//! prompt is built or anything moves; numeric flags take `-inf`, `nan` and `-1e3` as values;
//! control characters in any text reach the terminal escaped.

use std::process::Output;

use wiremock::matchers::method;
use wiremock::{Mock, MockServer, ResponseTemplate};

mod isolated;
use isolated::run_in;

fn run(args: &[&str]) -> Output {
    let dir = tempfile::tempdir().unwrap();
    run_in(dir.path(), args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn shown(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        stderr(o)
    )
}

/// The first `error:` line on stderr.
fn error_line(o: &Output) -> String {
    stderr(o)
        .lines()
        .find(|l| l.starts_with("error:"))
        .unwrap_or_default()
        .to_string()
}

const BAD_WIDTHS: [&str; 4] = ["NaN", "inf", "-1", "1e308"];

#[test]
fn plan_refuses_the_widths_grasp_refuses_with_the_same_message() {
    for width in BAD_WIDTHS {
        let plan = run(&["plan", "raspberry", "--width-mm", width]);
        assert_eq!(plan.status.code(), Some(1), "{width}: {}", shown(&plan));
        let message = error_line(&plan);
        for part in ["width_mm", width, "[1, 105]"] {
            assert!(
                message.contains(part),
                "{width}: {part:?} not in {message:?}"
            );
        }
        let grasp = run(&["grasp", "raspberry", "--width-mm", width, "--no-log"]);
        assert_eq!(grasp.status.code(), Some(1), "{width}: {}", shown(&grasp));
        assert_eq!(error_line(&grasp), message, "one validation, one message");
        let json = run(&["plan", "raspberry", "--width-mm", width, "--json"]);
        assert_eq!(json.status.code(), Some(1));
        let doc: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
        assert_eq!(doc["ok"], false);
        assert!(doc["error"].as_str().unwrap().contains("width_mm"), "{doc}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_object_with_a_huge_width_is_refused_before_any_request() {
    let server = MockServer::start().await;
    assert!(server.uri().starts_with("http://127.0.0.1:"));
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(500))
        .mount(&server)
        .await;
    let url = format!("{}/v1", server.uri());
    let outputs = tokio::task::spawn_blocking(move || {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("deligrasp.toml"),
            format!("[planner]\nbase_url = \"{url}\"\nmax_retries = 0\ncache = false\n"),
        )
        .unwrap();
        let mut outputs = Vec::new();
        for width in BAD_WIDTHS {
            for command in ["plan", "grasp"] {
                let args = [command, "grand piano", "--width-mm", width, "--no-log"];
                // `plan` has no --no-log.
                let args = if command == "plan" {
                    &args[..4]
                } else {
                    &args[..]
                };
                outputs.push((width, run_in(dir.path(), args)));
            }
        }
        outputs
    })
    .await
    .unwrap();
    for (width, o) in &outputs {
        assert_eq!(o.status.code(), Some(1), "{width}: {}", shown(o));
        assert!(error_line(o).contains("width_mm"), "{width}: {}", shown(o));
        // 1e308 written out in full is 309 digits.
        assert!(!shown(o).contains("0000000000"), "{}", shown(o));
    }
    let requests = server.received_requests().await.unwrap();
    assert!(
        requests.is_empty(),
        "{} requests reached the server",
        requests.len()
    );
}

#[test]
fn numeric_flags_take_negative_and_non_finite_values_and_name_the_range() {
    let cases: &[(&[&str], &str, &str)] = &[
        (
            &["grasp", "raspberry", "--mass-g", "-inf", "--no-log"],
            "mass_g",
            "-inf",
        ),
        (
            &["grasp", "raspberry", "--mass-g", "-1e3", "--no-log"],
            "mass_g",
            "-1000",
        ),
        (
            &["grasp", "raspberry", "--mu", "nan", "--no-log"],
            "friction_coefficient",
            "NaN",
        ),
        (
            &["grasp", "raspberry", "--k", "-inf", "--no-log"],
            "k_n_per_m",
            "-inf",
        ),
        (
            &["grasp", "raspberry", "--dx-mm", "-inf", "--no-log"],
            "dx_mm",
            "-inf",
        ),
        (
            &["grasp", "raspberry", "--width-mm", "-inf", "--no-log"],
            "width_mm",
            "-inf",
        ),
        (
            &["grasp", "raspberry", "--hold-s", "-inf", "--no-log"],
            "hold_s",
            "-inf",
        ),
        (
            &["plan", "raspberry", "--width-mm", "-inf"],
            "width_mm",
            "-inf",
        ),
        (
            &["plan", "raspberry", "--llm-timeout-s", "-inf"],
            "timeout_s",
            "-inf",
        ),
        (
            &["ripeness", "--item", "avocado", "--k", "65", "--k", "-inf"],
            "k_n_per_m",
            "-inf",
        ),
    ];
    for (args, field, value) in cases {
        let o = run(args);
        let what = args.join(" ");
        assert_eq!(o.status.code(), Some(1), "{what}: {}", shown(&o));
        let message = error_line(&o);
        assert!(
            message.contains(field) && message.contains(value) && message.contains("expected"),
            "{what}: {message:?}"
        );
        assert!(!stderr(&o).contains("unexpected argument"), "{what}");
    }
    // Whole-number flags too: a clear error about the value, not about an argument.
    for args in [
        &["bench", "--trials", "-1"][..],
        &["plan", "raspberry", "--samples", "-3"][..],
    ] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(1), "{}", shown(&o));
        assert!(
            stderr(&o).contains("invalid value '-"),
            "{args:?}: {}",
            shown(&o)
        );
    }
}

/// ESC, a CSI sequence, DEL and the C1 control CSI (U+009B).
const HOSTILE: &str = "\u{1b}[31mred\u{1b}[0m \u{7f} \u{9b}2J";

fn assert_no_raw_controls(what: &str, o: &Output) {
    for (stream, bytes) in [("stdout", &o.stdout), ("stderr", &o.stderr)] {
        let text = String::from_utf8_lossy(bytes);
        let raw: Vec<char> = text
            .chars()
            .filter(|&c| c.is_control() && c != '\n' && c != '\t')
            .collect();
        assert!(
            raw.is_empty(),
            "{what}: raw control characters {raw:?} on {stream}:\n{text}"
        );
    }
}

#[test]
fn control_characters_in_text_reach_the_terminal_escaped() {
    let dir = tempfile::tempdir().unwrap();
    // The LLM's text: a saved answer whose grasp description carries escape codes.
    let answer = dir.path().join("answer.txt");
    std::fs::write(
        &answer,
        format!(
            "[start of description]
* This is a new grasp.
* In accordance with the user instruction, this grasp should be [{HOSTILE}].
* This is a complete grasp.
* This grasp does not contain multiple grasps.
* This grasp is for an object with medium weight.
* The object has an approximate mass of 150 grams
* This grasp is for an object with low compliance.
* The object has an approximate spring constant of 500 Newtons per meter.
* The gripper and object have an approximate friction coefficient of 0.8
* This grasp should set the goal aperture to 45 mm.
* If the gripper slips, this grasp should close an additional 2 mm.
* If the gripper slips, this grasp should increase the output force by {HOSTILE} Newtons.
[end of description]"
        ),
    )
    .unwrap();
    let answer = answer.to_str().unwrap();
    let runs: Vec<Vec<&str>> = vec![
        vec!["plan", HOSTILE],
        vec!["plan", "raspberry", "--verb", HOSTILE],
        vec!["plan", "x", "--width-mm", "50", "--response-file", answer],
        vec!["plan", "x", "--width-mm", "50", "--response-file", HOSTILE],
        vec!["grasp", HOSTILE, "--no-log"],
        vec!["grasp", "raspberry", "--verb", HOSTILE, "--no-log"],
        vec!["grasp", "raspberry", "--object", HOSTILE, "--no-log"],
        vec!["grasp", "raspberry", "--log-dir", HOSTILE],
        vec!["grasp", "raspberry", "--strategy", HOSTILE],
        vec![
            "ripeness",
            "--item",
            HOSTILE,
            "--k",
            "5",
            "--response-file",
            answer,
        ],
        vec!["bench", "--objects", HOSTILE],
        vec!["replay", HOSTILE],
        vec![HOSTILE],
    ];
    for args in &runs {
        let o = run_in(dir.path(), args);
        let what = format!("{args:?}");
        assert!(!shown(&o).contains("panicked"), "{what}: {}", shown(&o));
        assert_no_raw_controls(&what, &o);
    }
    // The escaped form is readable: ESC as \u{1b}.
    let o = run_in(
        dir.path(),
        &["grasp", "raspberry", "--verb", HOSTILE, "--no-log"],
    );
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("\\u{1b}[31mred"),
        "{}",
        shown(&o)
    );
    // JSON documents: every control character as a JSON escape, the text intact.
    for args in [
        vec!["plan", "raspberry", "--verb", HOSTILE, "--json"],
        vec![
            "grasp",
            "raspberry",
            "--verb",
            HOSTILE,
            "--no-log",
            "--json",
        ],
        vec!["plan", HOSTILE, "--json"],
    ] {
        let o = run_in(dir.path(), &args);
        assert_no_raw_controls(&format!("{args:?}"), &o);
        let doc: serde_json::Value = serde_json::from_slice(&o.stdout)
            .unwrap_or_else(|e| panic!("{args:?}: {e}\n{}", shown(&o)));
        // The text survives the escaping: decoded, it is what was given.
        if doc.get("ok") != Some(&serde_json::Value::Bool(false)) {
            assert_eq!(doc["verb"], HOSTILE, "{args:?}");
        }
    }
}
