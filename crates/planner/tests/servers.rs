//! The planner against mocks of local servers on 127.0.0.1, each answering as its code
//! does: llama-cpp-python (`owned_by: "me"`, an HTTP 500 for a `json_schema`, any model
//! name served), Ollama (`owned_by: "library"`, `json_schema` since 0.5) and vLLM
//! (`owned_by: "vllm"`). What the server takes is found out once (`GET /models`) and
//! remembered; a refused form falls back to the next one without a retry.

use std::time::Duration;

use deligrasp_planner::{
    ClientConfig, JsonMode, LlmClient, LlmError, PlanError, PlanQuery, Planner, ResponseFormat,
    ServerStore, Variant,
};
use serde_json::{json, Value};
use wiremock::matchers::{body_partial_json, method, path};
use wiremock::{Mock, MockServer, ResponseTemplate};

/// llama-cpp-python's answer to a `json_schema` (errors.py wraps pydantic's error in an
/// OpenAI-style body with HTTP 500).
fn llama_cpp_python_refusal() -> Value {
    json!({"error": {
        "message": "[{'type': 'literal_error', 'loc': ('body', 'response_format', 'type'), \
                    'msg': \"Input should be 'text' or 'json_object'\", 'input': 'json_schema', \
                    'ctx': {'expected': \"'text' or 'json_object'\"}}]",
        "type": "internal_server_error",
        "param": null,
        "code": null
    }})
}

fn json_answer() -> String {
    json!({"grasp_description": "pick a ceramic mug", "complete_grasp": true,
        "weight": "medium", "mass_g": 350, "compliance": "low", "k_n_per_m": 5000,
        "friction_coefficient": 0.5, "goal_aperture_mm": 78, "dx_mm": 1, "df_n": 0.5,
        "force_deviation": null})
    .to_string()
}

fn completion(text: &str) -> Value {
    json!({"id": "x", "object": "chat.completion", "choices": [
        {"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}
    ]})
}

fn listing(models: &[(&str, &str)]) -> Value {
    let data: Vec<Value> = models
        .iter()
        .map(|(id, owner)| json!({"id": id, "object": "model", "owned_by": owner, "created": 0}))
        .collect();
    json!({"object": "list", "data": data})
}

async fn mount_listing(server: &MockServer, models: &[(&str, &str)]) {
    Mock::given(method("GET"))
        .and(path("/v1/models"))
        .respond_with(ResponseTemplate::new(200).set_body_json(listing(models)))
        .mount(server)
        .await;
}

/// Answers a chat request with the JSON answer (lower priority than a refusal).
async fn mount_answer(server: &MockServer) {
    Mock::given(method("POST"))
        .and(path("/v1/chat/completions"))
        .respond_with(ResponseTemplate::new(200).set_body_json(completion(&json_answer())))
        .with_priority(5)
        .mount(server)
        .await;
}

/// llama-cpp-python refuses a json_schema (HTTP 500).
async fn mount_json_schema_refusal(server: &MockServer) {
    Mock::given(method("POST"))
        .and(path("/v1/chat/completions"))
        .and(body_partial_json(
            json!({"response_format": {"type": "json_schema"}}),
        ))
        .respond_with(ResponseTemplate::new(500).set_body_json(llama_cpp_python_refusal()))
        .with_priority(1)
        .mount(server)
        .await;
}

fn planner(server: &MockServer, model: &str, store: &ServerStore, mode: JsonMode) -> Planner {
    let config = ClientConfig {
        base_url: format!("{}/v1", server.uri()),
        model: model.into(),
        timeout: Duration::from_secs(5),
        backoff_initial: Duration::from_millis(1),
        backoff_max: Duration::from_millis(2),
        ..ClientConfig::default()
    };
    Planner::new(
        Some(LlmClient::new(config, None).unwrap()),
        Default::default(),
        mode,
    )
    .with_server_store(store.clone())
}

fn json_query() -> PlanQuery {
    let mut q = PlanQuery::new("ceramic mug");
    q.width_mm = Some(80.0);
    q.format = ResponseFormat::Json;
    q
}

/// (model listings, chat requests) the server saw, and the last chat body.
async fn seen(server: &MockServer) -> (usize, usize, Value) {
    let requests = server.received_requests().await.unwrap();
    let listings = requests
        .iter()
        .filter(|r| r.method.as_str() == "GET")
        .count();
    let chats: Vec<_> = requests
        .iter()
        .filter(|r| r.method.as_str() == "POST")
        .collect();
    let last = chats
        .last()
        .map(|r| serde_json::from_slice(&r.body).unwrap())
        .unwrap_or(Value::Null);
    (listings, chats.len(), last)
}

fn store_in(dir: &tempfile::TempDir) -> ServerStore {
    ServerStore::new(dir.path().join("llm_servers.json"))
}

/// llama-cpp-python: its listing (or, with `None`, a listing that fails), a 500 for a
/// json_schema, the answer for anything else.
async fn llama_cpp_python(listing: Option<&[(&str, &str)]>) -> MockServer {
    let server = MockServer::start().await;
    match listing {
        Some(models) => mount_listing(&server, models).await,
        None => {
            Mock::given(method("GET"))
                .respond_with(ResponseTemplate::new(503))
                .mount(&server)
                .await
        }
    }
    mount_json_schema_refusal(&server).await;
    mount_answer(&server).await;
    server
}

#[tokio::test]
async fn llama_cpp_python_gets_json_object_at_once_and_is_remembered() {
    let server = llama_cpp_python(Some(&[("smollm2", "me")])).await;
    let dir = tempfile::tempdir().unwrap();
    let store = store_in(&dir);
    let answer = planner(&server, "smollm2", &store, JsonMode::Auto)
        .ask(&json_query())
        .await
        .unwrap();
    let form = answer.structured_output.unwrap();
    assert_eq!(form.json_mode, JsonMode::JsonObject);
    assert!(form.why.contains("llama-cpp-python"), "{}", form.why);
    let (listings, chats, body) = seen(&server).await;
    assert_eq!(
        (listings, chats),
        (1, 1),
        "one request plus one discovery call"
    );
    assert_eq!(body["response_format"]["type"], "json_object");
    assert!(body["response_format"]["schema"]["properties"]["mass_g"].is_object());
    // A second planner (a second run) asks nothing but the question.
    let answer = planner(&server, "smollm2", &store, JsonMode::Auto)
        .ask(&json_query())
        .await
        .unwrap();
    assert_eq!(
        answer.structured_output.unwrap().json_mode,
        JsonMode::JsonObject
    );
    let (listings, chats, _) = seen(&server).await;
    assert_eq!((listings, chats), (1, 2), "no second discovery call");
}

#[tokio::test]
async fn a_refused_json_schema_falls_back_without_a_retry_and_the_fallback_is_remembered() {
    // A llama-cpp-python whose listing cannot be had: json_schema is tried first.
    let server = llama_cpp_python(None).await;
    let dir = tempfile::tempdir().unwrap();
    let store = store_in(&dir);
    let answer = planner(&server, "anything", &store, JsonMode::Auto)
        .ask(&json_query())
        .await
        .unwrap();
    assert_eq!(
        answer.structured_output.unwrap().json_mode,
        JsonMode::JsonObject
    );
    let said = answer.warnings.join("\n");
    assert!(said.contains("could not list the models"), "{said}");
    assert!(
        said.contains("refused response_format json_schema"),
        "{said}"
    );
    // The 500 naming response_format is not retried: one refused, one answered.
    let (listings, chats, body) = seen(&server).await;
    assert_eq!((listings, chats), (1, 2));
    assert_eq!(body["response_format"]["type"], "json_object");
    planner(&server, "anything", &store, JsonMode::Auto)
        .ask(&json_query())
        .await
        .unwrap();
    let (listings, chats, body) = seen(&server).await;
    assert_eq!(
        (listings, chats),
        (1, 3),
        "remembered: no listing, no refusal"
    );
    assert_eq!(body["response_format"]["type"], "json_object");
}

#[tokio::test]
async fn a_configured_form_that_is_refused_says_which_to_try() {
    let server = llama_cpp_python(Some(&[("smollm2", "me")])).await;
    let dir = tempfile::tempdir().unwrap();
    let err = planner(&server, "smollm2", &store_in(&dir), JsonMode::JsonSchema)
        .ask(&json_query())
        .await
        .unwrap_err();
    assert!(
        matches!(
            &err,
            PlanError::FormRefused {
                error: LlmError::FormatRefused { status: 500, .. },
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("<json_mode>=json_object"), "{err}");
}

#[tokio::test]
async fn ollama_and_vllm_get_json_schema_and_untagged_ollama_names_are_known() {
    for (models, model) in [
        (
            vec![("llama3.2:latest", "library"), ("qwen2.5:0.5b", "library")],
            "llama3.2",
        ),
        (
            vec![("Qwen/Qwen2.5-0.5B-Instruct", "vllm")],
            "Qwen/Qwen2.5-0.5B-Instruct",
        ),
    ] {
        let server = MockServer::start().await;
        mount_listing(&server, &models).await;
        mount_answer(&server).await;
        let dir = tempfile::tempdir().unwrap();
        let answer = planner(&server, model, &store_in(&dir), JsonMode::Auto)
            .ask(&json_query())
            .await
            .unwrap();
        let form = answer.structured_output.unwrap();
        assert_eq!(form.json_mode, JsonMode::JsonSchema, "{model}");
        let (listings, chats, body) = seen(&server).await;
        assert_eq!((listings, chats), (1, 1), "{model}");
        assert_eq!(body["response_format"]["type"], "json_schema");
        assert_eq!(body["model"], model);
    }
}

#[tokio::test]
async fn an_unknown_model_is_refused_naming_the_models_and_nothing_is_asked() {
    let server = MockServer::start().await;
    mount_listing(
        &server,
        &[("llama3.2:latest", "library"), ("qwen2.5:0.5b", "library")],
    )
    .await;
    mount_answer(&server).await;
    let dir = tempfile::tempdir().unwrap();
    let store = store_in(&dir);
    let err = planner(&server, "no-such-model", &store, JsonMode::Auto)
        .ask(&json_query())
        .await
        .unwrap_err();
    assert!(matches!(err, PlanError::UnknownModel { .. }), "{err}");
    let shown = err.to_string();
    for part in [
        "\"no-such-model\"",
        "\"llama3.2:latest\"",
        "\"qwen2.5:0.5b\"",
        "<model>",
    ] {
        assert!(shown.contains(part), "{part} not in {shown}");
    }
    let (_, chats, _) = seen(&server).await;
    assert_eq!(chats, 0);
    // Nothing is remembered for a model the server does not have.
    assert_eq!(
        store.get(&format!("{}/v1", server.uri()), "no-such-model"),
        None
    );
}

#[tokio::test]
async fn every_request_is_bounded_by_the_prompt_s_token_budget() {
    let server = MockServer::start().await;
    mount_listing(&server, &[("m", "vllm")]).await;
    mount_answer(&server).await;
    let dir = tempfile::tempdir().unwrap();
    let store = store_in(&dir);
    let p = planner(&server, "m", &store, JsonMode::Auto);
    p.ask(&json_query()).await.unwrap();
    let (_, _, body) = seen(&server).await;
    assert_eq!(body["max_tokens"], 512, "JSON answers");
    let mut text = json_query();
    text.format = ResponseFormat::Text;
    text.variant = Variant::Direct;
    // The answer does not parse as DG-D; what matters is the limit sent.
    let _ = p.ask(&text).await;
    let (_, _, body) = seen(&server).await;
    assert_eq!(body["max_tokens"], 512, "DG-D answers");
}

#[tokio::test]
async fn a_listing_that_may_work_next_time_is_asked_for_again_and_a_missing_one_is_not() {
    for (status, listings_after_two_runs) in [(503, 2), (404, 1)] {
        let server = MockServer::start().await;
        Mock::given(method("GET"))
            .respond_with(ResponseTemplate::new(status))
            .mount(&server)
            .await;
        mount_answer(&server).await;
        let dir = tempfile::tempdir().unwrap();
        let store = store_in(&dir);
        for _ in 0..2 {
            planner(&server, "m", &store, JsonMode::Auto)
                .ask(&json_query())
                .await
                .unwrap();
        }
        let (listings, chats, _) = seen(&server).await;
        assert_eq!(
            (listings, chats),
            (listings_after_two_runs, 2),
            "HTTP {status}"
        );
    }
}
