//! Planner benchmarks: parse time per response, and planning overhead over the LLM's
//! own latency against a loopback mock that answers after a fixed delay (one query, and
//! ensembles of 10 as one `n = 10` request or 10 concurrent requests).
//!
//! `cargo bench -p deligrasp-planner --bench planner`; after criterion's report it prints
//! each planning time as a ratio to the fixed delay measured side by side.

use std::time::{Duration, Instant};

use criterion::{criterion_group, Criterion};
use deligrasp_planner::{
    parse_descriptor, parse_json_response, ApertureRange, ClientConfig, LlmClient, PlanQuery,
    Planner, SamplingMode,
};
use serde_json::json;
use wiremock::matchers::method;
use wiremock::{Mock, MockServer, ResponseTemplate};

/// The mock LLM's latency.
const DELAY: Duration = Duration::from_millis(50);

fn fixture(name: &str) -> String {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_default()
}

fn bench_parse(c: &mut Criterion) {
    let apertures = ApertureRange::default();
    let mut g = c.benchmark_group("parse");
    for name in ["plain.txt", "cot.txt", "think_block.txt", "ranges.txt"] {
        let text = fixture(name);
        g.bench_function(name, |b| b.iter(|| parse_descriptor(&text, &apertures)));
    }
    let json = fixture("json_fenced.json");
    g.bench_function("json_fenced.json", |b| {
        b.iter(|| parse_json_response(&json, &apertures))
    });
    g.finish();
}

struct Mock10 {
    rt: tokio::runtime::Runtime,
    single: Planner,
    choices: Planner,
    parallel: Planner,
    _servers: Vec<MockServer>,
}

fn reply(n: usize) -> serde_json::Value {
    let text = fixture("plain.txt");
    let choices: Vec<_> = (0..n)
        .map(|i| json!({"index": i, "message": {"role": "assistant", "content": text}}))
        .collect();
    json!({"choices": choices})
}

fn setup() -> Mock10 {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap_or_else(|e| panic!("runtime: {e}"));
    let (one, ten) = rt.block_on(async {
        let one = MockServer::start().await;
        Mock::given(method("POST"))
            .respond_with(
                ResponseTemplate::new(200)
                    .set_body_json(reply(1))
                    .set_delay(DELAY),
            )
            .mount(&one)
            .await;
        let ten = MockServer::start().await;
        Mock::given(method("POST"))
            .respond_with(
                ResponseTemplate::new(200)
                    .set_body_json(reply(10))
                    .set_delay(DELAY),
            )
            .mount(&ten)
            .await;
        (one, ten)
    });
    let planner = |server: &MockServer, sampling| {
        let config = ClientConfig {
            base_url: server.uri(),
            sampling,
            ..ClientConfig::default()
        };
        let client = LlmClient::new(config, None).unwrap_or_else(|e| panic!("{e}"));
        Planner::new(Some(client), Default::default(), Default::default())
    };
    Mock10 {
        single: planner(&one, SamplingMode::Auto),
        choices: planner(&ten, SamplingMode::Choices),
        parallel: planner(&one, SamplingMode::Parallel),
        rt,
        _servers: vec![one, ten],
    }
}

fn query(samples: u32) -> PlanQuery {
    let mut q = PlanQuery::new("raspberry");
    q.width_mm = Some(20.0);
    q.samples = samples;
    q
}

fn bench_overhead(c: &mut Criterion) {
    let m = setup();
    let mut g = c.benchmark_group("plan_vs_llm_delay_50ms");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    g.bench_function("delay_only", |b| {
        b.to_async(&m.rt).iter(|| tokio::time::sleep(DELAY))
    });
    let (q1, q10) = (query(1), query(10));
    g.bench_function("single", |b| b.to_async(&m.rt).iter(|| m.single.ask(&q1)));
    g.bench_function("ensemble10_n_choices", |b| {
        b.to_async(&m.rt).iter(|| m.choices.ask(&q10))
    });
    g.bench_function("ensemble10_parallel", |b| {
        b.to_async(&m.rt).iter(|| m.parallel.ask(&q10))
    });
    g.finish();
}

/// Median wall time of `runs` runs of `f`, ms.
fn median_ms<F: FnMut()>(runs: usize, mut f: F) -> f64 {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1000.0
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t.get(runs / 2).copied().unwrap_or(f64::NAN)
}

fn summary() {
    let m = setup();
    let runs = 30;
    let delay = median_ms(runs, || {
        m.rt.block_on(async { tokio::time::sleep(DELAY).await })
    });
    println!("\nplanning time as a ratio to the mock LLM's fixed {DELAY:?} delay (median of {runs}, side by side):");
    println!("  delay alone          {delay:7.2} ms  ratio 1.000");
    for (name, planner, n) in [
        ("single", &m.single, 1),
        ("ensemble10 n=10", &m.choices, 10),
        ("ensemble10 parallel", &m.parallel, 10),
    ] {
        let t = median_ms(runs, || {
            let _ = m.rt.block_on(planner.ask(&query(n)));
        });
        println!(
            "  {name:<20} {t:7.2} ms  ratio {:.3}  overhead {:+.2} ms",
            t / delay,
            t - delay
        );
    }
}

criterion_group!(benches, bench_parse, bench_overhead);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    summary();
}
