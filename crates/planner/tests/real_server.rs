//! Opt-in: against a real OpenAI-compatible server named by `DELIGRASP_LLM_TEST_URL`
//! (e.g. llama-cpp-python's server with SmolLM2-135M; see the README). Ignored by default:
//! run it with `cargo test -p deligrasp-planner --test real_server -- --ignored`. A tiny
//! model gives absurd values: the planner must return a valid plan or a clear error,
//! never panic or hang.

use std::time::Duration;

use deligrasp_planner::{
    derive_llm_plan, ClientConfig, JsonMode, LlmClient, PlanQuery, Planner, ResponseFormat, Variant,
};

#[tokio::test]
#[ignore = "needs a real OpenAI-compatible server at DELIGRASP_LLM_TEST_URL"]
async fn a_real_server_gives_a_plan_or_a_clear_error() {
    let url = std::env::var("DELIGRASP_LLM_TEST_URL").expect(
        "set DELIGRASP_LLM_TEST_URL to the server's base URL, e.g. http://127.0.0.1:8080/v1",
    );
    let model = std::env::var("DELIGRASP_LLM_TEST_MODEL").unwrap_or_else(|_| "smollm2".into());
    let config = ClientConfig {
        base_url: url,
        model,
        timeout: Duration::from_secs(120),
        max_retries: 1,
        max_tokens: Some(600),
        ..ClientConfig::default()
    };
    let client = LlmClient::new(config, None).expect("valid URL");
    let planner = Planner::new(Some(client), Default::default(), JsonMode::JsonObject);
    for (variant, format) in [
        (Variant::Dg, ResponseFormat::Json),
        (Variant::Dg, ResponseFormat::Text),
        (Variant::Direct, ResponseFormat::Text),
    ] {
        let mut q = PlanQuery::new("paper cup filled with water");
        q.width_mm = Some(75.0);
        q.variant = variant;
        q.format = format;
        q.samples = 2;
        match planner.ask(&q).await {
            Ok(answer) => {
                let plan = derive_llm_plan(
                    variant,
                    &answer.plan,
                    &Default::default(),
                    &Default::default(),
                );
                eprintln!("{variant:?}/{format:?}: {plan:?}");
            }
            Err(e) => {
                let msg = e.to_string();
                eprintln!("{variant:?}/{format:?}: error: {msg}");
                assert!(!msg.is_empty());
            }
        }
    }
}
