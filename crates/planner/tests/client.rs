//! The LLM client and planner against wiremock servers on 127.0.0.1 only.
//!
//! Waits are checked as the client asked for them (a recording [`Sleeper`]) and
//! concurrency by a server that answers only once every request is in, never by
//! timing on the wall clock.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use deligrasp_planner::{
    ApiKey, ChatMessage, ClientConfig, LlmClient, LlmError, PlanError, PlanQuery, Planner,
    SamplingMode, SleepFuture, Sleeper,
};
use serde_json::{json, Value};
use wiremock::matchers::{header, method, path};
use wiremock::{Mock, MockServer, ResponseTemplate};

const KEY: &str = "sk-test-SECRET-0123456789";

fn reply(texts: &[&str]) -> Value {
    let choices: Vec<Value> = texts
        .iter()
        .enumerate()
        .map(|(i, t)| json!({"index": i, "message": {"role": "assistant", "content": t}, "finish_reason": "stop"}))
        .collect();
    json!({"id": "x", "object": "chat.completion", "choices": choices})
}

fn config(server: &MockServer) -> ClientConfig {
    assert!(server.uri().starts_with("http://127.0.0.1:"));
    ClientConfig {
        base_url: format!("{}/v1", server.uri()),
        model: "test-model".into(),
        connect_timeout: Duration::from_millis(500),
        timeout: Duration::from_millis(2000),
        max_retries: 3,
        backoff_initial: Duration::from_millis(5),
        backoff_max: Duration::from_millis(20),
        max_retry_after: Duration::from_secs(2),
        ..ClientConfig::default()
    }
}

/// Records every wait the client asks for and returns at once.
#[derive(Debug, Default)]
struct RecordedWaits(Mutex<Vec<Duration>>);

impl RecordedWaits {
    fn waits(&self) -> Vec<Duration> {
        self.0.lock().unwrap().clone()
    }
}

impl Sleeper for RecordedWaits {
    fn sleep(&self, duration: Duration) -> SleepFuture {
        self.0.lock().unwrap().push(duration);
        Box::pin(std::future::ready(()))
    }
}

/// A client for `server` whose waits are recorded.
fn recorded_client(config: ClientConfig) -> (LlmClient, Arc<RecordedWaits>) {
    let waits = Arc::new(RecordedWaits::default());
    let client = LlmClient::new(config, None)
        .unwrap()
        .with_sleeper(waits.clone());
    (client, waits)
}

fn descriptor(mass_g: f64) -> String {
    format!(
        "[start of description]
* This is a new grasp.
* In accordance with the user instruction, this grasp should be [a gentle pick of a mandarin].
* This is a complete grasp.
* This grasp does not contain multiple grasps.
* This grasp is for an object with medium weight.
* The object has an approximate mass of {mass_g} grams
* This grasp is for an object with low compliance.
* The object has an approximate spring constant of 500 Newtons per meter.
* The gripper and object have an approximate friction coefficient of 0.8
* This grasp should set the goal aperture to 45 mm.
* If the gripper slips, this grasp should close an additional 2 mm.
* If the gripper slips, this grasp should increase the output force by 0.1 Newtons.
[end of description]"
    )
}

fn query(samples: u32) -> PlanQuery {
    let mut q = PlanQuery::new("mandarin");
    q.width_mm = Some(50.0);
    q.samples = samples;
    q
}

/// The chat requests a mock received (not the model listing).
async fn chat_requests(server: &MockServer) -> Vec<wiremock::Request> {
    let all = server.received_requests().await.unwrap();
    all.into_iter()
        .filter(|r| r.url.path().ends_with("/chat/completions"))
        .collect()
}

fn msgs() -> Vec<ChatMessage> {
    vec![ChatMessage::user("hello")]
}

#[tokio::test]
async fn retry_after_429_then_success() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .and(path("/v1/chat/completions"))
        .respond_with(ResponseTemplate::new(429).insert_header("Retry-After", "0.2"))
        .up_to_n_times(1)
        .with_priority(1)
        .mount(&server)
        .await;
    Mock::given(method("POST"))
        .and(path("/v1/chat/completions"))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&["ok"])))
        .mount(&server)
        .await;
    let (client, waits) = recorded_client(config(&server));
    let c = client.chat(&msgs(), 1, None).await.unwrap();
    assert_eq!(c.choices, ["ok"]);
    assert_eq!(c.attempts, 2);
    // Retry-After (200 ms) was honoured, not the 5 ms backoff.
    assert_eq!(waits.waits(), [Duration::from_millis(200)]);
}

#[tokio::test]
async fn retry_after_ms_is_honoured() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(503).insert_header("retry-after-ms", "150"))
        .up_to_n_times(1)
        .with_priority(1)
        .mount(&server)
        .await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&["ok"])))
        .mount(&server)
        .await;
    let (client, waits) = recorded_client(config(&server));
    client.chat(&msgs(), 1, None).await.unwrap();
    assert_eq!(waits.waits(), [Duration::from_millis(150)]);
}

#[tokio::test]
async fn an_absurd_retry_after_ms_is_an_error_not_a_panic() {
    // 1e30 ms does not fit a Duration; it must read as "too long", not abort the process.
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(429).insert_header("retry-after-ms", "1e30"))
        .mount(&server)
        .await;
    let client = LlmClient::new(config(&server), None).unwrap();
    let err = client.chat(&msgs(), 1, None).await.unwrap_err();
    assert!(
        matches!(err, LlmError::RetryTooLate { wait_ms, .. } if wait_ms == 86_400_000),
        "{err}"
    );
}

#[tokio::test]
async fn a_body_past_the_size_bound_is_refused() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_string("x".repeat(17 << 20)))
        .mount(&server)
        .await;
    let client = LlmClient::new(config(&server), None).unwrap();
    let err = client.chat(&msgs(), 1, None).await.unwrap_err();
    assert!(
        err.to_string().contains("longer than 16777216 bytes"),
        "{err}"
    );
}

#[tokio::test]
async fn server_errors_give_up_within_the_bound() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(
            ResponseTemplate::new(500).set_body_json(json!({"error": {"message": "boom"}})),
        )
        .expect(4)
        .mount(&server)
        .await;
    let cfg = config(&server);
    let (client, waits) = recorded_client(cfg.clone());
    let err = client.chat(&msgs(), 1, None).await.unwrap_err();
    assert!(matches!(err, LlmError::GaveUp { attempts: 4, .. }), "{err}");
    // 3 backoffs: 5 ms doubling per retry, capped at 20 ms, each with 50-100 % jitter.
    let waits = waits.waits();
    assert_eq!(waits.len(), 3, "{waits:?}");
    for (retry, wait) in waits.iter().enumerate() {
        let full = (cfg.backoff_initial * 2u32.pow(retry as u32)).min(cfg.backoff_max);
        assert!(
            *wait >= full / 2 && *wait <= full,
            "retry {retry}: {wait:?} not in {:?}..={full:?}",
            full / 2
        );
    }
    assert!(
        err.to_string().contains("HTTP 500") && err.to_string().contains("boom"),
        "{err}"
    );
}

/// A server whose every answer comes `delay` after the request.
async fn answering_late(delay: Duration) -> MockServer {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(
            ResponseTemplate::new(200)
                .set_body_json(reply(&["late"]))
                .set_delay(delay),
        )
        .mount(&server)
        .await;
    server
}

#[tokio::test]
async fn a_slow_server_hits_the_timeout() {
    let server = answering_late(Duration::from_millis(2000)).await;
    let cfg = ClientConfig {
        timeout: Duration::from_millis(100),
        max_retries: 1,
        ..config(&server)
    };
    let (client, waits) = recorded_client(cfg);
    let err = client.chat(&msgs(), 1, None).await.unwrap_err();
    // Both attempts ended at the 100 ms timeout, not with the late answer.
    assert!(matches!(err, LlmError::GaveUp { attempts: 2, .. }), "{err}");
    assert!(err.to_string().contains("timed out"), "{err}");
    assert_eq!(waits.waits().len(), 1);
}

#[tokio::test]
async fn a_non_json_body_is_a_clear_error() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_string("<html>gateway</html>"))
        .mount(&server)
        .await;
    let client = LlmClient::new(config(&server), None).unwrap();
    let err = client.chat(&msgs(), 1, None).await.unwrap_err();
    assert!(matches!(err, LlmError::InvalidBody { .. }), "{err}");
    assert!(err.to_string().contains("<html>gateway"), "{err}");
}

#[tokio::test]
async fn insufficient_quota_is_not_retried() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(429).set_body_json(
            json!({"error": {"message": "You exceeded your current quota", "type": "insufficient_quota", "code": "insufficient_quota"}}),
        ))
        .expect(1)
        .mount(&server)
        .await;
    let client = LlmClient::new(config(&server), None).unwrap();
    let err = client.chat(&msgs(), 1, None).await.unwrap_err();
    assert!(matches!(err, LlmError::InsufficientQuota { .. }), "{err}");
}

#[tokio::test]
async fn n_choices_in_one_request() {
    let server = MockServer::start().await;
    let texts: Vec<String> = [150.0, 150.0, 120.0]
        .iter()
        .map(|m| descriptor(*m))
        .collect();
    let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&refs)))
        .expect(1)
        .mount(&server)
        .await;
    let client = LlmClient::new(config(&server), None).unwrap();
    let planner = Planner::new(Some(client), Default::default(), Default::default());
    let answer = planner.ask(&query(3)).await.unwrap();
    let requests = chat_requests(&server).await;
    let body: Value = serde_json::from_slice(&requests[0].body).unwrap();
    assert_eq!(body["n"], 3);
    assert_eq!(answer.samples_valid, 3);
    let deligrasp_planner::LlmPlan::Descriptor(p) = &answer.plan else {
        panic!()
    };
    assert_eq!(p.mass_g, 150.0);
    let mass = answer
        .agreement
        .iter()
        .find(|a| a.field == "mass_g")
        .unwrap();
    assert_eq!((mass.agreeing, mass.valid), (2, 3));
}

/// A loopback server that ignores `n` (like llama.cpp), answers one choice per request,
/// and answers none until `n` requests are in at once: only a client that sends them
/// concurrently gets answers. (Should they not all come, each gets a 503 after `give_up`,
/// a hang guard.)
struct GatheringServer {
    url: String,
    arrived: Arc<(Mutex<usize>, Condvar)>,
}

impl GatheringServer {
    fn start(n: usize, give_up: Duration) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let url = format!("http://{}/v1", listener.local_addr().unwrap());
        let arrived = Arc::new((Mutex::new(0usize), Condvar::new()));
        let gate = arrived.clone();
        std::thread::spawn(move || {
            for stream in listener.incoming().map_while(Result::ok) {
                let gate = gate.clone();
                std::thread::spawn(move || Self::answer(stream, &gate, n, give_up));
            }
        });
        Self { url, arrived }
    }

    fn arrived(&self) -> usize {
        *self.arrived.0.lock().unwrap()
    }

    fn answer(mut stream: TcpStream, gate: &(Mutex<usize>, Condvar), n: usize, give_up: Duration) {
        let mut reader = BufReader::new(stream.try_clone().unwrap());
        let mut content_length = 0;
        let mut request_line = String::new();
        let _ = reader.read_line(&mut request_line);
        loop {
            let mut line = String::new();
            if reader.read_line(&mut line).unwrap_or(0) == 0 || line.trim().is_empty() {
                break;
            }
            if let Some((name, value)) = line.split_once(':') {
                if name.eq_ignore_ascii_case("content-length") {
                    content_length = value.trim().parse().unwrap_or(0);
                }
            }
        }
        let mut body = vec![0; content_length];
        let _ = reader.read_exact(&mut body);
        if request_line.starts_with("GET") {
            // The model listing: this server has none.
            let _ = write!(
                stream,
                "HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
            );
            return;
        }
        let (count, all_in) = gate;
        let mut count = count.lock().unwrap();
        *count += 1;
        all_in.notify_all();
        let (_count, wait) = all_in
            .wait_timeout_while(count, give_up, |count| *count < n)
            .unwrap();
        let (status, body) = if wait.timed_out() {
            ("503 Service Unavailable", "{}".to_string())
        } else {
            ("200 OK", reply(&[&descriptor(200.0)]).to_string())
        };
        let _ = write!(
            stream,
            "HTTP/1.1 {status}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\
             Connection: close\r\n\r\n{body}",
            body.len()
        );
    }
}

#[tokio::test]
async fn servers_without_n_get_concurrent_requests() {
    let server = GatheringServer::start(6, Duration::from_secs(10));
    let cfg = ClientConfig {
        base_url: server.url.clone(),
        model: "test-model".into(),
        sampling: SamplingMode::Parallel,
        // One attempt each, waiting longer than the server's guard: retries or a
        // timeout must not make up the six arrivals.
        max_retries: 0,
        timeout: Duration::from_secs(60),
        ..ClientConfig::default()
    };
    let planner = Planner::new(
        Some(LlmClient::new(cfg, None).unwrap()),
        Default::default(),
        Default::default(),
    );
    let answer = planner.ask(&query(6)).await.unwrap();
    assert_eq!(answer.samples_valid, 6);
    assert_eq!(server.arrived(), 6);
}

#[tokio::test]
async fn too_few_valid_answers_is_an_error() {
    let server = MockServer::start().await;
    let good = descriptor(150.0);
    Mock::given(method("POST"))
        .respond_with(
            ResponseTemplate::new(200).set_body_json(reply(&[&good, "no idea", "nope", "?"])),
        )
        .up_to_n_times(1)
        .with_priority(1)
        .mount(&server)
        .await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&["still no idea"])))
        .mount(&server)
        .await;
    let planner = Planner::new(
        Some(LlmClient::new(config(&server), None).unwrap()),
        Default::default(),
        Default::default(),
    );
    let err = planner.ask(&query(4)).await.unwrap_err();
    assert!(matches!(err, PlanError::Ensemble(_)), "{err}");
    assert!(err.to_string().contains("only 1 of 4"), "{err}");
}

#[tokio::test]
async fn the_repair_re_ask_shows_the_parse_error() {
    let server = MockServer::start().await;
    let bad = descriptor(150.0).replace(
        "friction coefficient of 0.8",
        "friction coefficient of [PNUM: 0.0]",
    );
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&[&bad])))
        .up_to_n_times(1)
        .with_priority(1)
        .mount(&server)
        .await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&[&descriptor(150.0)])))
        .mount(&server)
        .await;
    let planner = Planner::new(
        Some(LlmClient::new(config(&server), None).unwrap()),
        Default::default(),
        Default::default(),
    );
    let answer = planner.ask(&query(1)).await.unwrap();
    assert_eq!(answer.repairs, 1);
    let requests = chat_requests(&server).await;
    assert_eq!(requests.len(), 2);
    let body: Value = serde_json::from_slice(&requests[1].body).unwrap();
    let messages = body["messages"].as_array().unwrap();
    assert_eq!(messages.len(), 3);
    assert_eq!(messages[1]["role"], "assistant");
    let repair = messages[2]["content"].as_str().unwrap();
    assert!(
        repair.contains("friction_coefficient") && repair.contains("placeholder"),
        "{repair}"
    );
}

#[tokio::test]
async fn the_key_is_a_bearer_token_and_never_shown() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .and(header("authorization", format!("Bearer {KEY}").as_str()))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&["ok"])))
        .up_to_n_times(1)
        .with_priority(1)
        .mount(&server)
        .await;
    // A hostile proxy that echoes the key back in its error.
    Mock::given(method("POST"))
        .respond_with(
            ResponseTemplate::new(401)
                .set_body_json(json!({"error": {"message": format!("bad key {KEY}")}})),
        )
        .mount(&server)
        .await;
    let key = ApiKey::new(KEY);
    let client = LlmClient::new(config(&server), Some(key.clone())).unwrap();
    assert_eq!(client.chat(&msgs(), 1, None).await.unwrap().choices, ["ok"]);
    let err = client.chat(&msgs(), 1, None).await.unwrap_err();
    let planner = Planner::new(Some(client.clone()), Default::default(), Default::default());
    let plan_err = planner.ask(&query(1)).await.unwrap_err();
    for shown in [
        format!("{key:?}"),
        format!("{client:?}"),
        format!("{planner:?}"),
        format!("{err}"),
        format!("{err:?}"),
        format!("{plan_err}"),
        format!("{plan_err:?}"),
    ] {
        assert!(
            !shown.contains(KEY) && !shown.contains("SECRET"),
            "key leaked: {shown}"
        );
    }
    assert!(
        err.to_string().contains("401") && err.to_string().contains("<redacted>"),
        "{err}"
    );
}

#[tokio::test]
async fn json_mode_sends_the_schema() {
    let server = MockServer::start().await;
    let answer = json!({"grasp_description": "pick", "complete_grasp": true, "weight": "low", "mass_g": 5,
        "compliance": "high", "k_n_per_m": 50, "friction_coefficient": 0.8,
        "goal_aperture_mm": 18, "dx_mm": 1, "df_n": 0.01, "force_deviation": null});
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&[&answer.to_string()])))
        .mount(&server)
        .await;
    for (mode, kind) in [
        (deligrasp_planner::JsonMode::JsonSchema, "json_schema"),
        (deligrasp_planner::JsonMode::JsonObject, "json_object"),
    ] {
        let planner = Planner::new(
            Some(LlmClient::new(config(&server), None).unwrap()),
            Default::default(),
            mode,
        );
        let mut q = query(1);
        q.format = deligrasp_planner::ResponseFormat::Json;
        planner.ask(&q).await.unwrap();
        let requests = server.received_requests().await.unwrap();
        let body: Value = serde_json::from_slice(&requests.last().unwrap().body).unwrap();
        assert_eq!(body["response_format"]["type"], kind);
    }
}

/// A key with a `/` and a `"`, which JSON may write escaped.
const ESCAPABLE_KEY: &str = "sk-esc/Ap3\"Zq8Wm2Lx7Rt4Vb9";

#[tokio::test]
async fn a_key_echoed_json_escaped_is_redacted_after_decoding() {
    let escaped = [
        ESCAPABLE_KEY.replace('"', "\\\""),
        ESCAPABLE_KEY.replace('"', "\\\"").replace('/', "\\/"),
        ESCAPABLE_KEY
            .chars()
            .map(|c| format!("\\u{:04x}", c as u32))
            .collect(),
    ];
    for (status, echo) in escaped.iter().flat_map(|e| [(401, e), (500, e)]) {
        let server = MockServer::start().await;
        let body = format!(r#"{{"error": {{"message": "Incorrect API key provided: {echo}"}}}}"#);
        Mock::given(method("POST"))
            .respond_with(ResponseTemplate::new(status).set_body_raw(body, "application/json"))
            .mount(&server)
            .await;
        let key = ApiKey::new(ESCAPABLE_KEY);
        let mut c = config(&server);
        c.max_retries = 1;
        let err = LlmClient::new(c, Some(key))
            .unwrap()
            .chat(&msgs(), 1, None)
            .await
            .unwrap_err();
        for shown in [err.to_string(), format!("{err:?}")] {
            let leaked = ESCAPABLE_KEY
                .as_bytes()
                .windows(8)
                .any(|w| shown.as_bytes().windows(8).any(|s| s == w));
            assert!(!leaked, "{status} {echo}: key leaked: {shown}");
        }
        assert!(err.to_string().contains("provided: <redacted>"), "{err}");
    }
}

#[tokio::test]
async fn a_width_the_gripper_cannot_open_to_never_reaches_the_server() {
    let server = MockServer::start().await;
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(200).set_body_json(reply(&[&descriptor(150.0)])))
        .mount(&server)
        .await;
    let planner = Planner::new(
        Some(LlmClient::new(config(&server), None).unwrap()),
        Default::default(),
        Default::default(),
    );
    for width_mm in [f64::NAN, f64::INFINITY, -1.0, 1e308] {
        let mut q = query(1);
        q.width_mm = Some(width_mm);
        let err = planner.ask(&q).await.unwrap_err();
        assert!(matches!(err, PlanError::Input(_)), "{err}");
        assert!(err.to_string().contains("width_mm"), "{err}");
    }
    assert!(server.received_requests().await.unwrap().is_empty());
}

#[tokio::test]
async fn could_not_connect_keeps_its_cause() {
    // A port nothing listens on: bound, then closed.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let cfg = ClientConfig {
        base_url: format!("http://127.0.0.1:{port}/v1"),
        max_retries: 0,
        ..ClientConfig::default()
    };
    let err = LlmClient::new(cfg, None)
        .unwrap()
        .chat(&msgs(), 1, None)
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("could not connect"), "{err}");
    assert!(err.to_lowercase().contains("connection refused"), "{err}");
}

#[tokio::test]
async fn a_timed_out_request_is_dropped_and_retried_once_after_waiting_as_long() {
    let server = answering_late(Duration::from_secs(5)).await;
    let cfg = ClientConfig {
        timeout: Duration::from_millis(200),
        max_retries: 3,
        max_tokens: Some(512),
        ..config(&server)
    };
    let (client, waits) = recorded_client(cfg);
    let err = client.chat(&msgs(), 1, None).await.unwrap_err();
    // Not four blind attempts into a server still busy: two, the second after a wait
    // as long as the abandoned one had (not the 5 ms backoff).
    assert!(matches!(err, LlmError::GaveUp { attempts: 2, .. }), "{err}");
    assert_eq!(waits.waits(), [Duration::from_millis(200)]);
    let shown = err.to_string();
    for part in [
        "timed out 2 times",
        "not retried again",
        "max_tokens 512",
        "<llm_timeout_s>",
    ] {
        assert!(shown.contains(part), "{part} not in {shown}");
    }
    assert_eq!(server.received_requests().await.unwrap().len(), 2);
}

#[tokio::test]
async fn a_500_that_refuses_the_response_format_is_not_retried() {
    let server = MockServer::start().await;
    let body = json!({"error": {"message": "[{'type': 'literal_error', 'loc': ('body', 'response_format', 'type'), 'msg': \"Input should be 'text' or 'json_object'\", 'input': 'json_schema'}]", "type": "internal_server_error", "param": null, "code": null}});
    Mock::given(method("POST"))
        .respond_with(ResponseTemplate::new(500).set_body_json(body))
        .expect(1)
        .mount(&server)
        .await;
    let (client, waits) = recorded_client(config(&server));
    let rf = deligrasp_planner::response_format_json_schema();
    let err = client.chat(&msgs(), 1, Some(&rf)).await.unwrap_err();
    assert!(
        matches!(&err, LlmError::FormatRefused { status: 500, form, .. } if form == "json_schema"),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("Input should be 'text' or 'json_object'"),
        "{err}"
    );
    assert!(waits.waits().is_empty());
}
