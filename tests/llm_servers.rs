//! `deligrasp plan`, `grasp` and `ripeness` against local LLM servers from flags alone,
//! each server mocked on 127.0.0.1 as its code behaves:
//! - llama-cpp-python: one request at a time (one thread, one connection after the
//!   other), any model name served, an HTTP 500 for `response_format: json_schema`
//!   (pydantic's "Input should be 'text' or 'json_object'"), and no end to generation
//!   unless `max_tokens` is sent (it hangs, then answers at length);
//! - Ollama and vLLM: their `/v1/models` listing (`owned_by` "library", "vllm") and
//!   `json_schema` taken.
//!
//! Each run counts what the server saw: one request plus at most one discovery call,
//! and none on a second run.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::Output;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::{json, Value};
use wiremock::matchers::{body_partial_json, method, path};
use wiremock::{Mock, MockServer, ResponseTemplate};

mod isolated;
use isolated::{err, out, run_in};

/// The model alias the llama-cpp-python mock serves (`--model_alias`).
const ALIAS: &str = "smollm2";

/// What a generation without `max_tokens` costs on the mock before it answers (the
/// client's timeout ends the wait first; this only keeps a broken client from hanging).
const UNBOUNDED_GENERATION: Duration = Duration::from_secs(20);

fn json_answer() -> String {
    json!({"grasp_description": "pick a ceramic mug", "complete_grasp": true,
        "weight": "medium", "mass_g": 350, "compliance": "low", "k_n_per_m": 5000,
        "friction_coefficient": 0.5, "goal_aperture_mm": 78, "dx_mm": 1, "df_n": 0.5,
        "force_deviation": null})
    .to_string()
}

fn text_answer() -> String {
    "[start of description]
* This is a new grasp.
* In accordance with the user instruction, this grasp should be [a firm pick of a ceramic mug].
* This is a complete grasp.
* This grasp does not contain multiple grasps.
* This grasp is for an object with medium weight.
* The object has an approximate mass of 350 grams
* This grasp is for an object with low compliance.
* The object has an approximate spring constant of 5000 Newtons per meter.
* The gripper and object have an approximate friction coefficient of 0.5
* This grasp should set the goal aperture to 78 mm.
* If the gripper slips, this grasp should close an additional 1 mm.
* If the gripper slips, this grasp should increase the output force by 0.5 Newtons.
[end of description]"
        .to_string()
}

fn ripeness_answer() -> String {
    "[start of ranking]
* Ripest to least ripe: k1, k2, k3
* Item k1 should be eaten in 0 days.
* Item k2 should be eaten in 3 days.
* Item k3 should be eaten in 7 days.
[end of ranking]"
        .to_string()
}

fn completion(text: &str) -> Value {
    json!({"id": "chatcmpl-1", "object": "chat.completion", "created": 0, "model": ALIAS,
        "choices": [{"index": 0, "message": {"role": "assistant", "content": text},
        "finish_reason": "stop"}]})
}

/// The answer a mock gives a chat request: JSON when a format is asked for, the
/// ripeness ranking for that prompt, else the template.
fn answer_for(body: &Value) -> String {
    let prompt = body["messages"][0]["content"].as_str().unwrap_or("");
    if prompt.contains("[start of ranking]") {
        ripeness_answer()
    } else if body.get("response_format").is_some() || prompt.contains("single JSON object") {
        json_answer()
    } else {
        text_answer()
    }
}

/// One request the llama-cpp-python mock read.
#[derive(Debug, Clone)]
struct Seen {
    method: String,
    path: String,
    body: Value,
}

/// llama-cpp-python as its server behaves, on one thread: each connection is read,
/// "generated" for and answered before the next is accepted.
struct LlamaCppPython {
    url: String,
    seen: Arc<Mutex<Vec<Seen>>>,
}

impl LlamaCppPython {
    /// `generation`: how long answering takes even with `max_tokens` (a slow CPU).
    fn start(generation: Duration) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let url = format!("http://{}/v1", listener.local_addr().unwrap());
        let seen = Arc::new(Mutex::new(Vec::new()));
        let log = seen.clone();
        std::thread::spawn(move || {
            for stream in listener.incoming().map_while(Result::ok) {
                Self::serve(stream, &log, generation);
            }
        });
        Self { url, seen }
    }

    fn seen(&self) -> Vec<Seen> {
        self.seen.lock().unwrap().clone()
    }

    /// (listings, chat requests) seen.
    fn counts(&self) -> (usize, usize) {
        let seen = self.seen();
        let listings = seen.iter().filter(|s| s.method == "GET").count();
        (listings, seen.len() - listings)
    }

    fn serve(mut stream: TcpStream, log: &Mutex<Vec<Seen>>, generation: Duration) {
        let Some((method, path, body)) = read_request(&stream) else {
            return;
        };
        log.lock().unwrap().push(Seen {
            method: method.clone(),
            path: path.clone(),
            body: body.clone(),
        });
        let (status, reply) = if method == "GET" && path == "/v1/models" {
            (
                200,
                json!({"object": "list", "data": [{"id": ALIAS, "object": "model",
                    "owned_by": "me", "permissions": []}]}),
            )
        } else if body["response_format"]["type"] == "json_schema" {
            // llama_cpp/server/errors.py: pydantic's error, wrapped, as HTTP 500.
            (
                500,
                json!({"error": {"message": "[{'type': 'literal_error', 'loc': ('body', \
                    'response_format', 'type'), 'msg': \"Input should be 'text' or \
                    'json_object'\", 'input': 'json_schema', 'ctx': {'expected': \"'text' \
                    or 'json_object'\"}}]", "type": "internal_server_error", "param": null,
                    "code": null}}),
            )
        } else if body.get("max_tokens").is_none() {
            // Generates until the context is full.
            std::thread::sleep(UNBOUNDED_GENERATION);
            (200, completion(&"and so on ".repeat(3141)))
        } else {
            std::thread::sleep(generation);
            (200, completion(&answer_for(&body)))
        };
        let text = reply.to_string();
        let _ = write!(
            stream,
            "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\
             Connection: close\r\n\r\n{text}",
            text.len()
        );
    }
}

/// Method, path and JSON body of one HTTP/1.1 request.
fn read_request(stream: &TcpStream) -> Option<(String, String, Value)> {
    let mut reader = BufReader::new(stream.try_clone().ok()?);
    let mut request_line = String::new();
    reader.read_line(&mut request_line).ok()?;
    let mut parts = request_line.split_whitespace();
    let (method, path) = (parts.next()?.to_string(), parts.next()?.to_string());
    let mut content_length = 0;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).ok()? == 0 || line.trim().is_empty() {
            break;
        }
        if let Some((name, value)) = line.split_once(':') {
            if name.eq_ignore_ascii_case("content-length") {
                content_length = value.trim().parse().unwrap_or(0);
            }
        }
    }
    let mut body = vec![0; content_length];
    reader.read_exact(&mut body).ok()?;
    Some((
        method,
        path,
        serde_json::from_slice(&body).unwrap_or(Value::Null),
    ))
}

/// Runs the binary off the async runtime (the mocks run on it).
async fn run(dir: &Path, args: &[&str]) -> Output {
    let dir = dir.to_path_buf();
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    tokio::task::spawn_blocking(move || {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        run_in(&dir, &refs)
    })
    .await
    .unwrap()
}

fn doc(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}{}", out(o), err(o)))
}

/// The command: a flags-only plan with a JSON answer.
fn mug(url: &str, model: &str, extra: &[&'static str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "plan",
        "ceramic mug",
        "--width-mm",
        "80",
        "--llm-base-url",
        url,
        "--model",
        model,
        "--format",
        "json",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn llama_cpp_python_plans_from_flags_in_one_request_and_one_discovery_call() {
    let server = LlamaCppPython::start(Duration::ZERO);
    let dir = tempfile::tempdir().unwrap();
    let o = run(dir.path(), &strs(&mug(&server.url, ALIAS, &[]))).await;
    assert_eq!(o.status.code(), Some(0), "{}{}", out(&o), err(&o));
    assert!(
        out(&o).contains("JSON asked as response_format json_object with the schema")
            && out(&o).contains("llama-cpp-python"),
        "{}",
        out(&o)
    );
    assert_eq!(server.counts(), (1, 1), "{:?}", server.seen());
    let chat = &server.seen()[1];
    assert_eq!(chat.path, "/v1/chat/completions");
    assert_eq!(chat.body["response_format"]["type"], "json_object");
    assert_eq!(chat.body["max_tokens"], 512);
    // A second run (asking again: the property cache has the answer) reuses the form:
    // no discovery call, no refusal.
    let o = run(
        dir.path(),
        &strs(&mug(&server.url, ALIAS, &["--refresh", "--json"])),
    )
    .await;
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let d = doc(&o);
    assert_eq!(d["structured_output"]["json_mode"], "json_object");
    assert!(
        d["structured_output"]["why"]
            .as_str()
            .unwrap()
            .contains("remembered"),
        "{d}"
    );
    assert_eq!(server.counts(), (1, 2), "{:?}", server.seen());
    assert!(dir
        .path()
        .join("cache/deligrasp/llm_servers.json")
        .is_file());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ollama_and_vllm_plan_from_flags_with_json_schema() {
    let listings = [
        (
            // docs/api/openai-compatibility.mdx: owned_by is the namespace, "library".
            json!({"object": "list", "data": [
                {"id": "llama3.2:latest", "object": "model", "created": 1_700_000_000,
                 "owned_by": "library"}]}),
            "llama3.2",
        ),
        (
            // vllm/entrypoints/openai/protocol.py: ModelCard.
            json!({"object": "list", "data": [
                {"id": "Qwen/Qwen2.5-0.5B-Instruct", "object": "model",
                 "created": 1_700_000_000, "owned_by": "vllm",
                 "root": "Qwen/Qwen2.5-0.5B-Instruct", "parent": null,
                 "max_model_len": 32768, "permission": []}]}),
            "Qwen/Qwen2.5-0.5B-Instruct",
        ),
    ];
    for (listing, model) in listings {
        let server = MockServer::start().await;
        assert!(server.uri().starts_with("http://127.0.0.1:"));
        Mock::given(method("GET"))
            .and(path("/v1/models"))
            .respond_with(ResponseTemplate::new(200).set_body_json(listing))
            .mount(&server)
            .await;
        Mock::given(method("POST"))
            .and(path("/v1/chat/completions"))
            .and(body_partial_json(
                json!({"model": model, "response_format": {"type": "json_schema"}}),
            ))
            .respond_with(ResponseTemplate::new(200).set_body_json(completion(&json_answer())))
            .mount(&server)
            .await;
        let url = format!("{}/v1", server.uri());
        let dir = tempfile::tempdir().unwrap();
        for (run_number, extra) in [(1, &[][..]), (2, &["--refresh"][..])] {
            let o = run(dir.path(), &strs(&mug(&url, model, extra))).await;
            assert_eq!(o.status.code(), Some(0), "{model}: {}{}", out(&o), err(&o));
            assert!(
                out(&o).contains("JSON asked as response_format json_schema"),
                "{}",
                out(&o)
            );
            let requests = server.received_requests().await.unwrap();
            let gets = requests
                .iter()
                .filter(|r| r.method.as_str() == "GET")
                .count();
            assert_eq!(
                (gets, requests.len() - gets),
                (1, run_number),
                "{model}, run {run_number}"
            );
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_model_is_refused_naming_the_models_the_server_has() {
    let server = LlamaCppPython::start(Duration::ZERO);
    let dir = tempfile::tempdir().unwrap();
    let o = run(
        dir.path(),
        &strs(&mug(&server.url, "no-such-model", &["--json"])),
    )
    .await;
    assert_eq!(o.status.code(), Some(1), "{}", out(&o));
    let e = err(&o);
    assert!(
        e.contains("\"no-such-model\"")
            && e.contains(&format!("\"{ALIAS}\""))
            && e.contains("--model"),
        "{e}"
    );
    assert_eq!(doc(&o)["ok"], false);
    // Nothing was asked, so nothing is cached under the wrong name.
    assert_eq!(server.counts(), (1, 0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_timeout_is_not_retried_blindly_into_the_busy_slot() {
    // Each answer takes 1 s on this server; the client waits 0.3 s.
    let server = LlamaCppPython::start(Duration::from_secs(1));
    let dir = tempfile::tempdir().unwrap();
    let o = run(
        dir.path(),
        &strs(&mug(&server.url, ALIAS, &["--llm-timeout-s", "0.3"])),
    )
    .await;
    assert_eq!(o.status.code(), Some(1), "{}", out(&o));
    let e = err(&o);
    for part in [
        "timed out 2 times",
        "not retried again",
        "max_tokens 512",
        "--llm-timeout-s",
    ] {
        assert!(e.contains(part), "{part} not in {e}");
    }
    // Two attempts, not four: the second after waiting as long as the first had.
    let (_, chats) = server.counts();
    assert!(chats <= 2, "{:?}", server.seen());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn grasp_and_ripeness_ask_the_llm_from_flags() {
    let server = LlamaCppPython::start(Duration::ZERO);
    let dir = tempfile::tempdir().unwrap();
    let o = run(
        dir.path(),
        &[
            "grasp",
            "ceramic mug",
            "--width-mm",
            "80",
            "--no-log",
            "--llm-base-url",
            &server.url,
            "--model",
            ALIAS,
        ],
    )
    .await;
    assert!(
        matches!(o.status.code(), Some(0) | Some(2)),
        "{}{}",
        out(&o),
        err(&o)
    );
    assert!(
        out(&o).contains("asked the LLM") && out(&o).contains(&format!("llm     model {ALIAS}")),
        "{}",
        out(&o)
    );
    let o = run(
        dir.path(),
        &[
            "ripeness",
            "--item",
            "avocado",
            "--k",
            "65",
            "--k",
            "143",
            "--k",
            "335",
            "--json",
            "--llm-base-url",
            &server.url,
            "--model",
            ALIAS,
        ],
    )
    .await;
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert_eq!(doc(&o)["ranking"][0]["label"], "k1");
    // One discovery call for both commands; every request bounded.
    let seen = server.seen();
    assert_eq!(
        seen.iter().filter(|s| s.method == "GET").count(),
        1,
        "{seen:?}"
    );
    let ripeness = seen.last().unwrap();
    assert_eq!(ripeness.body["max_tokens"], 192 + 3 * 48);
}

#[test]
fn grasp_help_says_how_to_configure_an_llm() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["grasp", "--help"]);
    assert_eq!(o.status.code(), Some(0));
    let help = out(&o);
    for part in [
        "--llm-base-url",
        "--model",
        "--api-key-env",
        "--json-mode",
        "--max-tokens",
        "[planner]",
        "OpenAI-compatible",
    ] {
        assert!(help.contains(part), "{part} not in {help}");
    }
}
