//! Cross-module tests: e-manual vectors, round trips, fuzzing, bus behaviour.
//!
//! The fuzz tests (`fuzz_*`) default to 10,000 cases each; run a million with
//! `PROPTEST_CASES=1000000 cargo test --release fuzz_`.

mod bus;
mod fuzz;
mod roundtrip;
mod vectors;

use proptest::test_runner::Config;

/// Proptest config for the fuzz tests: `PROPTEST_CASES` or 10,000 cases.
pub(crate) fn fuzz_config() -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}
