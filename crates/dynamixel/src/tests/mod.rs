//! Cross-module tests: e-manual vectors, round trips, fuzzing, bus behaviour.
//!
//! The fuzz tests (`fuzz_*`) default to 10,000 cases each; run a million with
//! `PROPTEST_CASES=1000000 cargo test --release fuzz_`.

mod bus;
mod fuzz;
mod multi;
mod roundtrip;
mod vectors;

use std::time::Duration;

use proptest::test_runner::Config;

use crate::bus::BusConfig;

/// The reply deadline the bus tests use, on the mock's clock.
pub(crate) const TIMEOUT: Duration = Duration::from_millis(20);

/// The default bus settings with [`TIMEOUT`].
pub(crate) fn config() -> BusConfig {
    BusConfig {
        reply_timeout: TIMEOUT,
        ..BusConfig::default()
    }
}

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
