//! Opt-in: against a real OpenAI-compatible server named by `DELIGRASP_LLM_TEST_URL`
//! (llama.cpp's llama-server or llama-cpp-python, Ollama or vLLM, started as the README
//! says), with the model in `DELIGRASP_LLM_TEST_MODEL` (default `smollm2`). Ignored by
//! default: `cargo test -p deligrasp-planner --test real_server -- --ignored --nocapture`.
//!
//! The planner is built as `deligrasp plan --llm-base-url URL --model M` builds it from
//! flags alone: structured output discovered (`--json-mode auto`), `max_tokens` from the
//! prompt's budget, the command line's timeout. A tiny model gives absurd values: every
//! plan must be valid or a clear error, never a panic or a hang; the time per plan is
//! printed (BENCHMARKS.md records it next to the paper's 9.98 s).

use std::time::{Duration, Instant};

use deligrasp_planner::{
    derive_llm_plan, ClientConfig, JsonMode, LlmClient, PlanError, PlanQuery, Planner,
    ResponseFormat, ServerStore, Variant,
};

#[tokio::test]
#[ignore = "needs a real OpenAI-compatible server at DELIGRASP_LLM_TEST_URL"]
async fn a_real_server_gives_a_plan_or_a_clear_error_from_flags_alone() {
    let url = std::env::var("DELIGRASP_LLM_TEST_URL").expect(
        "set DELIGRASP_LLM_TEST_URL to the server's base URL, e.g. http://127.0.0.1:8080/v1",
    );
    let model = std::env::var("DELIGRASP_LLM_TEST_MODEL").unwrap_or_else(|_| "smollm2".into());
    // What the flags leave at their defaults, as `deligrasp plan` does.
    let config = ClientConfig {
        base_url: url,
        model,
        ..ClientConfig::default()
    };
    let dir = tempfile::tempdir().expect("a temporary directory");
    let store = ServerStore::new(dir.path().join("llm_servers.json"));
    let client = LlmClient::new(config, None).expect("valid URL");
    let planner = Planner::new(Some(client), Default::default(), JsonMode::Auto)
        .with_server_store(store.clone());
    let (mut asks, mut plans) = (0u32, 0u32);
    let mut planning = Duration::ZERO;
    for (variant, format) in [
        (Variant::Dg, ResponseFormat::Json),
        (Variant::Dg, ResponseFormat::Text),
        (Variant::Cot, ResponseFormat::Text),
        (Variant::Direct, ResponseFormat::Text),
    ] {
        let mut q = PlanQuery::new("ceramic mug");
        q.width_mm = Some(80.0);
        q.variant = variant;
        q.format = format;
        let start = Instant::now();
        let asked = planner.ask(&q).await;
        let took = start.elapsed();
        // A plan's time is the same whether the tiny model's answer was usable or not.
        asks += 1;
        planning += took;
        match asked {
            Ok(answer) => {
                plans += 1;
                let plan = derive_llm_plan(
                    variant,
                    &answer.plan,
                    &Default::default(),
                    &Default::default(),
                );
                eprintln!(
                    "{variant:?}/{format:?} in {:.2} s, {:?}: {plan:?}",
                    took.as_secs_f64(),
                    answer.structured_output
                );
                for w in &answer.warnings {
                    eprintln!("  warning: {w}");
                }
            }
            Err(e @ PlanError::UnknownModel { .. }) => {
                panic!(
                    "start the server with the model's alias, or set DELIGRASP_LLM_TEST_MODEL: {e}"
                )
            }
            Err(e) => {
                let msg = e.to_string();
                eprintln!(
                    "{variant:?}/{format:?} in {:.2} s: error: {msg}",
                    took.as_secs_f64()
                );
                assert!(!msg.is_empty());
            }
        }
    }
    eprintln!(
        "time per plan: {:.2} s over {asks} plans, {plans} of them valid (the paper: 9.98 s \
         with GPT-4)",
        planning.as_secs_f64() / f64::from(asks)
    );
    // What the server takes was remembered for the next run.
    let c = planner.client().expect("configured").config();
    assert!(store.get(&c.base_url, &c.model).is_some());
}
