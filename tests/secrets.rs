//! The API key never leaves the process: a server (or proxy) that echoes it back, plain
//! or JSON-escaped, in an error, a retried error or an answer, gets it printed nowhere:
//! not on stdout, stderr, in the `--json` document, nor in the MCAP run log.
//!
//! Mock servers on 127.0.0.1 only.

use std::path::{Path, PathBuf};
use std::process::Output;

use wiremock::matchers::{header, method, path};
use wiremock::{Mock, MockServer, ResponseTemplate};

mod isolated;

/// The key: with a `/` and a `"`, so that JSON escapes (`\/`, `\"`) change its bytes.
const KEY: &str = "sk-Tq7/Wz\"Kp9Lm3xR8vB2nY5hJ4cD6";
/// The environment variable the config names for it.
const KEY_ENV: &str = "DELIGRASP_TEST_SECRET_KEY";
/// The shortest echoed fragment that must not appear either (the documented rule).
const FRAGMENT_BYTES: usize = 8;

/// How the server writes the key inside a JSON string.
#[derive(Debug, Clone, Copy)]
enum Echo {
    /// JSON's minimal escaping: `\"` only.
    Quote,
    /// Every `/` as `\/` too, as PHP and some proxies write it.
    Slash,
    /// Every character as `\uXXXX`.
    Unicode,
}

impl Echo {
    const ALL: [Echo; 3] = [Echo::Quote, Echo::Slash, Echo::Unicode];

    /// The key as it appears between the quotes of a JSON string.
    fn json(self) -> String {
        match self {
            Echo::Quote => KEY.replace('"', "\\\""),
            Echo::Slash => KEY.replace('"', "\\\"").replace('/', "\\/"),
            Echo::Unicode => KEY
                .chars()
                .map(|c| format!("\\u{:04x}", c as u32))
                .collect(),
        }
    }
}

/// Every window of the key at least [`FRAGMENT_BYTES`] long that is found in `haystack`.
fn leaks(haystack: &[u8]) -> Vec<String> {
    let key = KEY.as_bytes();
    key.windows(FRAGMENT_BYTES)
        .filter(|w| haystack.windows(w.len()).any(|h| h == *w))
        .map(|w| String::from_utf8_lossy(w).into_owned())
        .collect()
}

fn assert_no_leak(what: &str, bytes: &[u8]) {
    let found = leaks(bytes);
    assert!(
        found.is_empty(),
        "{what} holds the key (fragments {found:?}):\n{}",
        String::from_utf8_lossy(bytes)
    );
}

/// A temporary directory with a deligrasp.toml whose `[planner]` points at `url`.
fn workdir(url: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("deligrasp.toml"),
        format!(
            "[planner]\nbase_url = \"{url}\"\nmodel = \"test-model\"\napi_key_env = \"{KEY_ENV}\"\n\
             max_retries = 1\nbackoff_initial_ms = 1.0\nbackoff_max_ms = 2.0\ncache = false\n"
        ),
    )
    .unwrap();
    dir
}

fn run_in(dir: &Path, args: &[String]) -> Output {
    isolated::command(dir)
        .args(args)
        .env(KEY_ENV, KEY)
        .output()
        .expect("the binary runs")
}

/// What one run showed: stdout, stderr and the run log's bytes, if one was written.
struct Shown {
    code: Option<i32>,
    stdout: Vec<u8>,
    stderr: Vec<u8>,
    log: Option<PathBuf>,
}

impl Shown {
    fn text(&self) -> String {
        format!(
            "exit {:?}\nstdout:\n{}\nstderr:\n{}",
            self.code,
            String::from_utf8_lossy(&self.stdout),
            String::from_utf8_lossy(&self.stderr)
        )
    }
}

/// Runs `plan` and `grasp` for an object the catalog does not know (so the LLM is asked),
/// as text and as `--json`.
/// The directory is returned so that the logs in it outlive the runs.
async fn run_all(url: String) -> (tempfile::TempDir, Vec<(String, Shown)>) {
    tokio::task::spawn_blocking(move || {
        let dir = workdir(&url);
        let mut shown = Vec::new();
        for json in [false, true] {
            let mut plan: Vec<String> = ["plan", "a ceramic figurine", "--width-mm", "50"]
                .map(String::from)
                .to_vec();
            plan.extend(["--llm-base-url".to_string(), url.clone()]);
            let log = dir.path().join(format!("run_{json}.mcap"));
            let mut grasp: Vec<String> = [
                "grasp",
                "a ceramic figurine",
                "--width-mm",
                "50",
                "--log",
                log.to_str().unwrap(),
            ]
            .map(String::from)
            .to_vec();
            if json {
                plan.push("--json".into());
                grasp.push("--json".into());
            }
            for (args, log) in [(plan, None), (grasp, Some(log))] {
                let o = run_in(dir.path(), &args);
                shown.push((
                    args.join(" "),
                    Shown {
                        code: o.status.code(),
                        stdout: o.stdout,
                        stderr: o.stderr,
                        log: log.filter(|l| l.exists()),
                    },
                ));
            }
        }
        (dir, shown)
    })
    .await
    .unwrap()
}

/// Asserts the key is in none of the outputs, nor anywhere in a run log: the file's bytes
/// (attachments and metadata are stored uncompressed) and every record read back.
fn assert_nothing_leaked(case: &str, runs: &[(String, Shown)]) {
    for (args, s) in runs {
        let what = format!("{case}: `deligrasp {args}`");
        assert!(
            !s.text().contains("panicked"),
            "{what} panicked\n{}",
            s.text()
        );
        assert_no_leak(&format!("{what}: stdout"), &s.stdout);
        assert_no_leak(&format!("{what}: stderr"), &s.stderr);
        if args.ends_with("--json") {
            let doc: serde_json::Value = serde_json::from_slice(&s.stdout)
                .unwrap_or_else(|e| panic!("{what}: not one JSON document ({e})\n{}", s.text()));
            assert_no_leak(
                &format!("{what}: the JSON document"),
                doc.to_string().as_bytes(),
            );
        }
        if let Some(log) = &s.log {
            assert_no_leak(
                &format!("{what}: {}", log.display()),
                &std::fs::read(log).unwrap(),
            );
            let run = deligrasp_log::Run::read_file(log).unwrap();
            for a in &run.attachments {
                assert_no_leak(&format!("{what}: attachment {}", a.name), &a.data);
            }
            for (name, map) in &run.metadata_records {
                for (k, v) in map {
                    assert_no_leak(&format!("{what}: metadata {name}.{k}"), v.as_bytes());
                }
            }
            for l in &run.logs {
                assert_no_leak(&format!("{what}: log record"), l.message.as_bytes());
            }
        }
    }
}

async fn server_answering(template: ResponseTemplate) -> MockServer {
    let server = MockServer::start().await;
    assert!(server.uri().starts_with("http://127.0.0.1:"));
    Mock::given(method("POST"))
        .and(path("/v1/chat/completions"))
        .and(header("authorization", format!("Bearer {KEY}").as_str()))
        .respond_with(template)
        .mount(&server)
        .await;
    server
}

fn error_body(echo: Echo) -> String {
    format!(
        r#"{{"error": {{"message": "Incorrect API key provided: {}. You can find your API key at https://example.invalid/keys.", "type": "invalid_request_error", "code": "invalid_api_key"}}}}"#,
        echo.json()
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_key_echoed_in_a_401_is_shown_nowhere() {
    let mut bodies: Vec<(String, ResponseTemplate)> = Echo::ALL
        .iter()
        .map(|&e| {
            (
                format!("401 JSON {e:?}"),
                ResponseTemplate::new(401)
                    .set_body_raw(error_body(e).into_bytes(), "application/json"),
            )
        })
        .collect();
    // Truncated, as OpenAI echoes a key: its head and tail, each 8+ characters.
    let truncated = format!("{}...{}", &KEY[..12], &KEY[KEY.len() - 8..]);
    let truncated = serde_json::Value::from(truncated).to_string();
    let truncated = &truncated[1..truncated.len() - 1];
    bodies.push((
        "401 JSON truncated".into(),
        ResponseTemplate::new(401).set_body_raw(
            format!(r#"{{"error": {{"message": "Incorrect API key provided: {truncated}"}}}}"#)
                .into_bytes(),
            "application/json",
        ),
    ));
    // Not JSON at all: nothing to decode, the key as it is.
    bodies.push((
        "401 text".into(),
        ResponseTemplate::new(401).set_body_raw(
            format!("Incorrect API key provided: {KEY}").into_bytes(),
            "text/plain",
        ),
    ));
    for (case, template) in bodies {
        let server = server_answering(template).await;
        let url = format!("{}/v1", server.uri());
        let (_dir, runs) = run_all(url).await;
        for (args, s) in &runs {
            assert_eq!(s.code, Some(1), "{case}: {args}\n{}", s.text());
            let stderr = String::from_utf8_lossy(&s.stderr);
            assert!(
                stderr.contains("401") && stderr.contains("<redacted>"),
                "{case}: {args}: the error should say what happened, the key redacted\n{}",
                s.text()
            );
        }
        assert!(!server.received_requests().await.unwrap().is_empty());
        assert_nothing_leaked(&case, &runs);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_key_echoed_in_a_retried_500_is_shown_nowhere() {
    for echo in Echo::ALL {
        let case = format!("500 JSON {echo:?}");
        let server = server_answering(
            ResponseTemplate::new(500)
                .set_body_raw(error_body(echo).into_bytes(), "application/json"),
        )
        .await;
        let (_dir, runs) = run_all(format!("{}/v1", server.uri())).await;
        for (args, s) in &runs {
            assert_eq!(s.code, Some(1), "{case}: {args}\n{}", s.text());
            let stderr = String::from_utf8_lossy(&s.stderr);
            assert!(
                stderr.contains("gave up after 2 attempts") && stderr.contains("<redacted>"),
                "{case}: {args}\n{}",
                s.text()
            );
        }
        assert_nothing_leaked(&case, &runs);
    }
}

/// A descriptor answer whose grasp description quotes the key.
fn answer_with_key(echo: Echo) -> String {
    let content = "[start of description]
* This is a new grasp.
* In accordance with the user instruction, this grasp should be [a gentle pick, key KEYHERE].
* This is a complete grasp.
* This grasp does not contain multiple grasps.
* This grasp is for an object with medium weight.
* The object has an approximate mass of 150 grams
* This grasp is for an object with low compliance.
* The object has an approximate spring constant of 500 Newtons per meter.
* The gripper and object have an approximate friction coefficient of 0.8
* This grasp should set the goal aperture to 45 mm.
* If the gripper slips, this grasp should close an additional 2 mm.
* If the gripper slips, this grasp should increase the output force by 0.1 Newtons.
[end of description]";
    let message =
        serde_json::json!({"choices": [{"message": {"role": "assistant", "content": content}}]});
    message.to_string().replace("KEYHERE", &echo.json())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_key_in_the_answer_is_shown_nowhere_nor_logged() {
    for echo in Echo::ALL {
        let case = format!("200 answer {echo:?}");
        let server = server_answering(
            ResponseTemplate::new(200)
                .set_body_raw(answer_with_key(echo).into_bytes(), "application/json"),
        )
        .await;
        let (_dir, runs) = run_all(format!("{}/v1", server.uri())).await;
        for (args, s) in &runs {
            assert_eq!(s.code, Some(0), "{case}: {args}\n{}", s.text());
            if args.starts_with("plan") {
                assert!(
                    String::from_utf8_lossy(&s.stdout).contains("a gentle pick, key <redacted>"),
                    "{case}: {args}: the grasp description is shown, the key redacted\n{}",
                    s.text()
                );
            } else {
                let log = s.log.as_ref().unwrap_or_else(|| panic!("{case}: no log"));
                let run = deligrasp_log::Run::read_file(log).unwrap();
                let response = run
                    .attachments
                    .iter()
                    .find(|a| a.name == "llm_response.txt")
                    .unwrap_or_else(|| panic!("{case}: no llm_response.txt"));
                let text = String::from_utf8_lossy(&response.data);
                assert!(text.contains("a gentle pick, key <redacted>"), "{text}");
            }
        }
        assert_nothing_leaked(&case, &runs);
    }
}
